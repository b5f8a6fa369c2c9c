"""The paper's PushT augmentation: map an episode by a symmetry of the workspace, then let
the expert carry the mapped episode on to the true goal pose.

The workspace square [0, 512]^2 and the PD physics are (up to the walls' half-pixel
asymmetry) invariant under the 8 symmetries of the square about (256, 256): rotations by
k * 90 degrees, each optionally after the mirror x -> 512 - x. The T is symmetric about its
stem, so a mirrored T is again a T, at angle -a. A mapped episode is a physically valid
pushing episode that ends at the mapped goal; the authors continued it with a pretrained
Diffusion Policy, this project continues it with the MPC expert (`pusht_expert.solve(start=...)`).
"""
from __future__ import annotations

import numpy as np

from ltldog.data.pusht_expert import solve
from ltldog.envs import pusht

CENTRE = np.array([256.0, 256.0])
SYMMETRIES = tuple((k, m) for m in (False, True) for k in range(4))  # (quarter turns, mirrored)


def map_points(xy: np.ndarray, k: int, mirror: bool) -> np.ndarray:
    """Points (..., 2) under the symmetry: mirror x -> 512 - x (if set), then k quarter turns."""
    d = xy - CENTRE
    if mirror:
        d = d * np.array([-1.0, 1.0])
    for _ in range(k % 4):
        d = np.stack([-d[..., 1], d[..., 0]], -1)
    return CENTRE + d


def map_states(state: np.ndarray, k: int, mirror: bool) -> np.ndarray:
    """States (..., 5) [agent xy, block xy, angle] under the symmetry (angle wrapped to [0, 2pi))."""
    angle = state[..., 4]
    angle = (-angle if mirror else angle) + k * np.pi / 2
    return np.concatenate([map_points(state[..., :2], k, mirror), map_points(state[..., 2:4], k, mirror),
                           np.mod(angle, 2 * np.pi)[..., None]], -1)


def map_episode(episode: dict, k: int, mirror: bool) -> dict:
    """The episode under the symmetry, with its reward (coverage after each action) recomputed
    against the true goal; needs `final_state`, the state after the last action."""
    states = map_states(episode["states"], k, mirror)
    final = map_states(np.asarray(episode["final_state"]), k, mirror)
    actions = map_points(episode["actions"], k, mirror)
    cover = pusht.coverage(pusht.block_pose(np.concatenate([states[1:], final[None]])))
    return {**episode, "states": states, "actions": actions, "final_state": final,
            "coverage": cover, "rewards": np.clip(cover / pusht.SUCCESS_COVERAGE, 0.0, 1.0),
            "success": bool((cover > pusht.SUCCESS_COVERAGE).any()), "symmetry": (k, mirror)}


def augment(episode: dict, k: int, mirror: bool, seed: int, max_steps: int = 2 * pusht.MAX_STEPS) -> dict:
    """Map the episode, then continue it with the expert from its last mapped state (put at
    rest; the mapped last action is replaced by the expert's first) to the true goal."""
    mapped = map_episode(episode, k, mirror)
    tail = solve(seed, max_steps=max_steps, start=mapped["states"][-1])
    out = {key: np.concatenate([mapped[key][:-1], tail[key]])
           for key in ("states", "actions", "rewards", "coverage", "n_contacts")}
    return {**out, "final_state": tail["final_state"], "success": tail["success"], "seed": seed, "source": episode.get("seed"),
            "symmetry": (k, mirror)}

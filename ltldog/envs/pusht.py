"""PushT: gym-pusht's pymunk world, LTLDoG's four regions, exact state setting and keypoints.

Facts (reference/environments-and-data.md §3, §8; official-code.md §9):
- `gym_pusht/PushT-v0`: action = absolute agent target in [0, 512]^2 tracked by a PD law
  (k_p 100, k_v 20) over 10 substeps of 0.01 s; reward clip(coverage / 0.95); success when
  coverage > 0.95; goal pose (256, 256, pi/4); 300 steps.
- gym-pusht's own `reset_to_state` sets the block's position before its angle, and since the
  T's centre of gravity is off its origin the block lands elsewhere; `set_state` here sets
  the angle first, so a state is reproduced exactly.
- Initial states: `variant="gym"` is gym-pusht's reset (uniform angle, the env's RNG);
  `"dp"` is diffusion_policy's (`RandomState(seed)`, angle randn * 2pi - pi); `"ltl"` is the
  authors' LTL env: the dp draw, re-drawn (up to 1000 times) while the agent or the block
  centre lies inside a region. The PushT tables use `"ltl"`.
- Regions p0..p3 are circles over the agent position (pixels): `label` = 1 - d / radius.
"""
from __future__ import annotations

from types import MappingProxyType

import gymnasium as gym
import numpy as np
import shapely
import torch

from .regions import Circle
from .regions import label as label_regions

GOAL_POSE = np.array([256.0, 256.0, np.pi / 4])
SUCCESS_COVERAGE = 0.95
MAX_STEPS = 300
AGENT_RADIUS = 15.0
VARIANTS = ("gym", "dp", "ltl")
# The T in its body frame (gym-pusht `add_tee`, scale 30, length 4): bar, then stem.
T_RECTS = np.array([[-60.0, 0.0, 60.0, 30.0], [-15.0, 30.0, 15.0, 120.0]])  # x0, y0, x1, y1
T_COG = np.array([0.0, 45.0])  # mean of the two rectangles' centroids (gym-pusht)
# Its outline, counter-clockwise from the bar's lower left corner (the stem sits on the bar).
_BAR, _STEM = T_RECTS
T_OUTLINE = np.array([_BAR[[0, 1]], _BAR[[2, 1]], _BAR[[2, 3]], _STEM[[2, 1]],
                      _STEM[[2, 3]], _STEM[[0, 3]], _STEM[[0, 1]], _BAR[[0, 3]]])


REGIONS = MappingProxyType({
    "p0": Circle((260.0, 255.0), 20.0), "p1": Circle((305.0, 200.0), 25.0),
    "p2": Circle((280.0, 330.0), 30.0), "p3": Circle((160.0, 320.0), 25.0)})


def label(xy: torch.Tensor | np.ndarray) -> torch.Tensor:
    """Signed margins (..., 4) of agent positions or targets (..., 2) to p0..p3, > 0 inside."""
    return label_regions(xy, REGIONS)


def make(seed: int | None = None, **kwargs) -> gym.Env:
    """gym-pusht's PushT-v0 with state observations, reset with `seed` if given."""
    import gym_pusht  # noqa: F401  (registers gym_pusht/PushT-v0)

    env = gym.make("gym_pusht/PushT-v0", obs_type="state", **kwargs)
    if seed is not None:
        env.reset(seed=seed)
    return env


def initial_state(seed: int, variant: str = "ltl") -> np.ndarray:
    """The initial state [agent xy, block xy, block angle] a seed gives under `variant`."""
    if variant == "gym":
        env = make()
        obs, _ = env.reset(seed=seed)
        env.close()
        return np.asarray(obs, dtype=np.float64)
    if variant not in VARIANTS:
        raise ValueError(f"unknown PushT variant {variant!r}; expected one of {VARIANTS}")
    rs = np.random.RandomState(seed=seed)
    for _ in range(1000 if variant == "ltl" else 1):
        state = np.array([rs.randint(50, 450), rs.randint(50, 450), rs.randint(100, 400),
                          rs.randint(100, 400), rs.randn() * 2 * np.pi - np.pi], dtype=np.float64)
        if variant == "dp" or not (_in_region(state[:2]) or _in_region(state[2:4])):
            break
    return state


def _in_region(xy: np.ndarray) -> bool:
    return bool((label(torch.as_tensor(xy, dtype=torch.float64)) > 0).any())


def at_rest(states: np.ndarray) -> np.ndarray:
    """`snapshot`s (..., 10) of states (..., 5) [agent xy, block xy, block angle] with every velocity zero."""
    states = np.asarray(states, dtype=np.float64)
    snaps = np.zeros((*states.shape[:-1], 10))
    snaps[..., 0:2], snaps[..., 4:7] = states[..., 0:2], states[..., 2:5]
    return snaps


def set_state(env: gym.Env, state: np.ndarray) -> None:
    """Put env in `state` = [agent xy, block xy, block angle], at rest: angle first, then position."""
    state = np.asarray(state, dtype=np.float64)
    if state.shape != (5,):
        raise ValueError(f"a PushT state is [agent x, agent y, block x, block y, angle], got {state.shape}")
    restore(env, at_rest(state))


def snapshot(env: gym.Env) -> np.ndarray:
    """The full dynamic state: agent xy, agent v, block xy, angle, block v, angular velocity."""
    w = env.unwrapped
    return np.array([*w.agent.position, *w.agent.velocity, *w.block.position, w.block.angle,
                     *w.block.velocity, w.block.angular_velocity], dtype=np.float64)


def restore(env: gym.Env, snap: np.ndarray) -> None:
    """Return env to a `snapshot` exactly (angle before position)."""
    w = env.unwrapped
    w.agent.position, w.agent.velocity = tuple(snap[0:2]), tuple(snap[2:4])
    w.block.angle = float(snap[6])
    w.block.position, w.block.velocity = tuple(snap[4:6]), tuple(snap[7:9])
    w.block.angular_velocity = float(snap[9])
    w.space.reindex_shapes_for_body(w.block)
    w.space.reindex_shapes_for_body(w.agent)


def observe(env: gym.Env) -> np.ndarray:
    """[agent xy, block xy, block angle mod 2pi], gym-pusht's state observation."""
    return np.asarray(env.unwrapped.get_obs(), dtype=np.float64)


# --- geometry, vectorised over poses (..., 3) = (x, y, angle) -------------------------------

def to_world(pose: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Body-frame points (K, 2) of bodies at `pose` (..., 3) -> world points (..., K, 2)."""
    c, s = np.cos(pose[..., 2])[..., None], np.sin(pose[..., 2])[..., None]
    x, y = local[:, 0], local[:, 1]
    return np.stack([pose[..., :1] + c * x - s * y, pose[..., 1:2] + s * x + c * y], -1)


def to_local(pose: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """World points (..., 2) -> body frame of poses (..., 3)."""
    d = xy - pose[..., :2]
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], -1)


T_VERTICES = np.array([[r[0], r[1]] for r in T_RECTS] + [[r[2], r[1]] for r in T_RECTS]
                      + [[r[2], r[3]] for r in T_RECTS] + [[r[0], r[3]] for r in T_RECTS])
GOAL_VERTICES = to_world(GOAL_POSE, T_VERTICES)


def vertex_error(pose: np.ndarray) -> np.ndarray:
    """Mean distance (px) of the T's 8 vertices at `pose` (..., 3) to their goal places."""
    return np.linalg.norm(to_world(pose, T_VERTICES) - GOAL_VERTICES, axis=-1).mean(-1)


def distance_to_t(pose: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Distance (px) from points xy (..., 2) to the T at pose (..., 3); 0 inside."""
    p = to_local(pose, xy)[..., None, :]
    lo, hi = T_RECTS[:, :2], T_RECTS[:, 2:]
    gap = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.linalg.norm(gap, axis=-1).min(-1)


def t_polygons(pose: np.ndarray) -> np.ndarray:
    """Shapely T polygons for poses (..., 3)."""
    corners = np.stack([T_RECTS[:, [0, 1]], T_RECTS[:, [2, 1]], T_RECTS[:, [2, 3]], T_RECTS[:, [0, 3]]], 1)
    world = to_world(pose, corners.reshape(-1, 2)).reshape(*pose.shape[:-1], 2, 4, 2)
    rects = shapely.polygons(world)
    return shapely.union(rects[..., 0], rects[..., 1])


_GOAL_T = t_polygons(GOAL_POSE)


def coverage(pose: np.ndarray) -> np.ndarray:
    """Share of the goal T covered by the T at pose (..., 3), as the env computes it."""
    return shapely.area(shapely.intersection(t_polygons(pose), _GOAL_T)) / shapely.area(_GOAL_T)


def block_pose(state: np.ndarray) -> np.ndarray:
    """(x, y, angle) of the block from states (..., 5)."""
    return state[..., 2:5]


# --- keypoints ---------------------------------------------------------------------------

def _keypoint_map(n: int = 9, seed: int = 0) -> np.ndarray:
    """n body-frame keypoints on the T by farthest-point sampling, as diffusion_policy's
    `PymunkKeypointManager` chooses them (its exact points depend on a rendered mask; these
    come from a 1-px grid over the T, so a keypoint here differs from theirs by a few px)."""
    grid = np.stack(np.meshgrid(np.arange(-60, 61), np.arange(0, 121)), -1).reshape(-1, 2) + 0.5
    inside = ((grid[:, None] >= T_RECTS[None, :, :2]) & (grid[:, None] <= T_RECTS[None, :, 2:])).all(-1).any(-1)
    points = grid[inside].astype(np.float64)
    rng = np.random.default_rng(seed)
    chosen = [points[rng.choice(len(points))]]
    for _ in range(n - 1):
        d = np.linalg.norm(points[:, None] - np.array(chosen)[None], axis=-1).min(1)
        chosen.append(points[np.argmax(d)])
    return np.array(chosen) + rng.uniform(0, 1, size=(n, 2))


KEYPOINTS_LOCAL = _keypoint_map()


def keypoints(state: np.ndarray) -> np.ndarray:
    """The 9 block keypoints (..., 9, 2) of states (..., 5) in pixels."""
    return to_world(block_pose(state), KEYPOINTS_LOCAL)


def lowdim_obs(state: np.ndarray) -> np.ndarray:
    """diffusion_policy's low-dim observation (..., 20): the 9 keypoints then the agent xy."""
    state = np.asarray(state, dtype=np.float64)
    return np.concatenate([keypoints(state).reshape(*state.shape[:-1], 18), state[..., :2]], -1)

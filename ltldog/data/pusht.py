"""PushT demonstrations on disk: the zarr replay buffer, read and written.

Layout (diffusion_policy's ReplayBuffer, reference/environments-and-data.md §8.1): a zarr
group with `data/state` (N, 5) [agent xy, block xy, block angle], `data/action` (N, 2) agent
targets, `data/keypoint` (N, 9, 2), `data/n_contacts` (N, 1), and `meta/episode_ends` (E,)
(cumulative frame counts). Written in zarr format 2, the one diffusion_policy's zarr 2 reads,
into a `.zarr.zip` (one compressed file) or a `.zarr` directory, through the one atomic writer
(`ltldog.integrity.verified_file`); the authors' augmented set loads through `load_demos` the
same way. Episodes are made by `pusht_expert.solve` and `pusht_augment.augment`, in bulk by
`pusht_build`.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

import numpy as np

from ltldog.envs import pusht
from ltldog.integrity import verified_file

DEFAULT_DEMOS = Path(__file__).with_name("assets") / "pusht_expert.zarr.zip"
AUGMENTED_DEMOS = Path(__file__).with_name("assets") / "pusht_augmented.zarr.zip"
TRIMMED_DEMOS = Path(__file__).with_name("assets") / "pusht_trimmed.zarr.zip"
# 1006 expert episodes from seeds 0, 1, ... (states and actions only): the base set's 206 first
EXPERT_1006_DEMOS = Path(__file__).with_name("assets") / "pusht_expert_1006.zarr.zip"
DEMO_SETS = {"expert": DEFAULT_DEMOS, "augmented": AUGMENTED_DEMOS, "trimmed": TRIMMED_DEMOS,
             "expert-1006": EXPERT_1006_DEMOS}
REMAKE = {DEFAULT_DEMOS: "make pusht-demos", AUGMENTED_DEMOS: "make pusht-augmented", TRIMMED_DEMOS: "make pusht-trimmed",
          EXPERT_1006_DEMOS: "make pusht-expert-1006"}


def demo_path(demos: str | os.PathLike | None = None) -> Path:
    """The file of a named demonstration set ("expert": the base set, "augmented": the
    laptop's augmented set, "trimmed": the base set plus the augmented copies' expert parts,
    all shipped) or of a path; None: the base set."""
    if demos is None:
        return DEFAULT_DEMOS
    return DEMO_SETS.get(str(demos), Path(demos))


def write_demos(episodes: Iterable[dict], path: str | os.PathLike, *, compact: bool = False) -> Path:
    """Write episodes (dicts with `states`, `actions`, optional `n_contacts`) to a zarr
    replay buffer at `path` (`.zarr.zip` or `.zarr`), atomically. `compact`: states and
    actions only (`load_demos` recomputes the keypoints from the block pose)."""
    import zarr

    episodes = list(episodes)
    if not episodes:
        raise ValueError("write_demos: no episodes to write")
    state = np.concatenate([e["states"] for e in episodes]).astype(np.float32)
    data = {"state": state,
            "action": np.concatenate([e["actions"] for e in episodes]).astype(np.float32),
            "keypoint": pusht.keypoints(state.astype(np.float64)).astype(np.float32),
            "n_contacts": np.concatenate([e.get("n_contacts", np.zeros(len(e["states"])))
                                          for e in episodes]).astype(np.float32)[:, None]}
    if compact:
        data = {k: data[k] for k in ("state", "action")}
    ends = np.cumsum([len(e["states"]) for e in episodes]).astype(np.int64)
    path = Path(path)
    with verified_file(path) as part:
        store = zarr.storage.ZipStore(part, mode="w") if path.suffix == ".zip" else zarr.storage.LocalStore(part)
        root = zarr.group(store=store, zarr_format=2)
        for name, array in data.items():
            root.create_array(f"data/{name}", data=array, chunks=(min(len(array), 10_000),) + array.shape[1:])
        root.create_array("meta/episode_ends", data=ends)
        store.close()
    return path


def load_demos(path: str | os.PathLike | None = None) -> dict[str, np.ndarray]:
    """The arrays of a PushT replay buffer: `state`, `action`, `keypoint` (recomputed from
    the block pose where not stored), the other `data/*` arrays, and `episode_ends`. `path`:
    a file or a set's name (`demo_path`); default: the committed expert set."""
    import zarr

    path = demo_path(path)
    if not path.exists():
        remake = REMAKE.get(path)
        raise FileNotFoundError(f"no PushT demonstrations at {path}" + (f"; remake them with `{remake}`" if remake else ""))
    store = zarr.storage.ZipStore(path, mode="r") if path.suffix == ".zip" else zarr.storage.LocalStore(path)
    root = zarr.open_group(store=store, mode="r")
    missing = [k for k in ("data/state", "data/action", "meta/episode_ends") if k not in root]
    if missing:
        raise ValueError(f"{path} is not a PushT replay buffer: missing {', '.join(missing)}")
    out = {name: np.asarray(array[:]) for name, array in root["data"].arrays()}
    out["episode_ends"] = np.asarray(root["meta/episode_ends"][:]).astype(np.int64)
    store.close()
    if "keypoint" not in out:
        out["keypoint"] = pusht.keypoints(out["state"].astype(np.float64)).astype(np.float32)
    return out


def episodes(demos: dict[str, np.ndarray]) -> list[dict[str, np.ndarray]]:
    """Split a loaded replay buffer into per-episode dicts of its frame arrays."""
    starts = np.concatenate([[0], demos["episode_ends"][:-1]])
    keys = [k for k in demos if k != "episode_ends"]
    return [{k: demos[k][s:e] for k in keys} for s, e in zip(starts, demos["episode_ends"])]


def as_episode(frames: dict[str, np.ndarray], index: int) -> dict:
    """A loaded episode's frames as a `solve`-style episode. The buffer stores no state after
    the last action, so `final_state` is the last stored state; rewards are not stored (0)."""
    n = len(frames["state"])
    return {"states": frames["state"].astype(np.float64), "actions": frames["action"].astype(np.float64),
            "rewards": np.zeros(n), "coverage": np.zeros(n),
            "n_contacts": frames.get("n_contacts", np.zeros((n, 1)))[:, 0],
            "final_state": frames["state"][-1].astype(np.float64), "seed": index}

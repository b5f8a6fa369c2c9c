"""PushT demonstrations: the expert's episodes, the zarr replay buffer, augmentation, loading.

Layout (diffusion_policy's ReplayBuffer, reference/environments-and-data.md §8.1): a zarr
group with `data/state` (N, 5) [agent xy, block xy, block angle], `data/action` (N, 2) agent
targets, `data/keypoint` (N, 9, 2), `data/n_contacts` (N, 1), and `meta/episode_ends` (E,)
(cumulative frame counts). Written in zarr format 2, the one diffusion_policy's zarr 2 reads,
into a `.zarr.zip` (one compressed file) or a `.zarr` directory; the authors' augmented set
loads through `load_demos` the same way.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Iterable

import numpy as np

from ltldog.data.pusht_expert import Expert, ExpertConfig
from ltldog.envs import pusht
from ltldog.integrity import usable, verified_file
from ltldog.paths import artifacts

DEFAULT_DEMOS = Path(__file__).with_name("assets") / "pusht_expert.zarr.zip"


def solve(seed: int, max_steps: int = pusht.MAX_STEPS, *, variant: str = "ltl",
          start: np.ndarray | None = None, config: ExpertConfig = ExpertConfig()) -> dict:
    """Run the expert from the seed's initial state (or `start`) until success or max_steps.

    Returns `states` (T, 5) before each action, `actions` (T, 2), `final_state` (5,) after
    the last, `rewards` (T,) after each action, `coverage` (T,), `n_contacts` (T,), `success` (coverage > 0.95 reached), `seed`.
    """
    env = pusht.make()
    env.reset(seed=seed)
    pusht.set_state(env, pusht.initial_state(seed, variant) if start is None else start)
    expert = Expert(config, seed=seed)
    states, actions, rewards, cover, contacts = [], [], [], [], []
    success = False
    for t in range(max_steps):
        states.append(pusht.observe(env))
        action = expert.act(pusht.snapshot(env), t)
        _, reward, success, _, info = env.step(action)
        actions.append(action)
        rewards.append(reward)
        cover.append(info["coverage"])
        contacts.append(info["n_contacts"])
        if success:
            break
    final = pusht.observe(env)
    env.close()
    return {"states": np.array(states), "final_state": final, "actions": np.array(actions), "rewards": np.array(rewards),
            "coverage": np.array(cover), "n_contacts": np.array(contacts), "success": bool(success),
            "seed": seed}


def write_demos(episodes: Iterable[dict], path: str | os.PathLike) -> Path:
    """Write episodes (dicts with `states`, `actions`, optional `n_contacts`) to a zarr
    replay buffer at `path` (`.zarr.zip` or `.zarr`), atomically."""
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
    ends = np.cumsum([len(e["states"]) for e in episodes]).astype(np.int64)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}."))
    part = tmp / path.name
    store = zarr.storage.ZipStore(part, mode="w") if path.suffix == ".zip" else zarr.storage.LocalStore(part)
    root = zarr.group(store=store, zarr_format=2)
    for name, array in data.items():
        root.create_array(f"data/{name}", data=array, chunks=(min(len(array), 10_000),) + array.shape[1:])
    root.create_array("meta/episode_ends", data=ends)
    store.close()
    os.replace(part, path)
    tmp.rmdir()
    return path


def load_demos(path: str | os.PathLike | None = None) -> dict[str, np.ndarray]:
    """The arrays of a PushT replay buffer: `state`, `action`, `keypoint` (if stored), the
    other `data/*` arrays, and `episode_ends`. Default: the committed expert set."""
    import zarr

    path = Path(path) if path is not None else DEFAULT_DEMOS
    if not path.exists():
        raise FileNotFoundError(f"no PushT demonstrations at {path}"
                                + ("; remake them with `make pusht-demos`" if path == DEFAULT_DEMOS else ""))
    store = zarr.storage.ZipStore(path, mode="r") if path.suffix == ".zip" else zarr.storage.LocalStore(path)
    root = zarr.open_group(store=store, mode="r")
    missing = [k for k in ("data/state", "data/action", "meta/episode_ends") if k not in root]
    if missing:
        raise ValueError(f"{path} is not a PushT replay buffer: missing {', '.join(missing)}")
    out = {name: np.asarray(array[:]) for name, array in root["data"].arrays()}
    out["episode_ends"] = np.asarray(root["meta/episode_ends"][:]).astype(np.int64)
    store.close()
    return out


def episodes(demos: dict[str, np.ndarray]) -> list[dict[str, np.ndarray]]:
    """Split a loaded replay buffer into per-episode dicts of its frame arrays."""
    starts = np.concatenate([[0], demos["episode_ends"][:-1]])
    keys = [k for k in demos if k != "episode_ends"]
    return [{k: demos[k][s:e] for k in keys} for s, e in zip(starts, demos["episode_ends"])]


# --- generation: seeded, parallel over processes, resumable ---------------------------------

def _cached(folder: Path, name: str, make) -> dict:
    """Episode `name` from `folder` (npz), made by `make()` and stored with an integrity
    record if missing or damaged (`ltldog.integrity`)."""
    path = folder / f"{name}.npz"
    if usable(path, then="making it again"):
        with np.load(path, allow_pickle=False) as z:
            return {k: (z[k].item() if z[k].ndim == 0 else z[k]) for k in z.files}
    episode = make()
    with verified_file(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **{k: np.asarray(v) for k, v in episode.items() if k != "symmetry"})
    return episode


def _expert_job(args) -> dict:
    folder, seed, variant = args
    return _cached(Path(folder), f"seed{seed}", lambda: solve(seed, variant=variant))


def _run(job, tasks: list, workers: int, desc: str, stop=None) -> list[dict]:
    from multiprocessing import get_context

    from tqdm.auto import tqdm

    done = []
    pool = get_context("spawn").Pool(workers) if workers > 1 else None
    try:
        results = map(job, tasks) if pool is None else pool.imap(job, tasks)
        with tqdm(total=len(tasks), desc=desc) as bar:
            for episode in results:
                done.append(episode)
                bar.update()
                bar.set_postfix(success=f"{np.mean([e['success'] for e in done]):.0%}")
                if stop is not None and stop(done):
                    break
    finally:
        if pool is not None:
            pool.terminate()
    return done


def generate_demos(n_episodes: int, path: str | os.PathLike, *, first_seed: int = 0,
                   variant: str = "ltl", workers: int = 2, cache: str | os.PathLike | None = None) -> Path:
    """The first `n_episodes` successful expert episodes from seeds first_seed, first_seed + 1, ...
    written as a replay buffer at `path`. Episodes are cached one file per seed under
    `cache` (default `<artifacts>/pusht/expert`), so an interrupted run resumes."""

    folder = Path(cache) if cache is not None else artifacts() / "pusht" / f"expert-{variant}"
    folder.mkdir(parents=True, exist_ok=True)
    kept: list[dict] = []
    seed = first_seed
    while len(kept) < n_episodes:
        chunk = max(workers, int(1.05 * (n_episodes - len(kept))) + workers)
        tasks = [(str(folder), s, variant) for s in range(seed, seed + chunk)]
        kept += [e for e in _run(_expert_job, tasks, workers, "expert demos") if e["success"]]
        seed += chunk
    return write_demos(sorted(kept, key=lambda e: e["seed"])[:n_episodes], path)


def augment_demos(source: str | os.PathLike | None, n_episodes: int, path: str | os.PathLike, *,
                  seed: int = 0, workers: int = 2, cache: str | os.PathLike | None = None) -> Path:
    """The source set plus expert-continued symmetric copies, `n_episodes` in all (successful
    ones only; the source comes first), written as a replay buffer at `path`."""
    from ltldog.data.pusht_augment import SYMMETRIES

    base = episodes(load_demos(source))
    folder = Path(cache) if cache is not None else artifacts() / "pusht" / "augmented"
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    pairs = [(i, s) for i in range(len(base)) for s in SYMMETRIES[1:]]
    order = rng.permutation(len(pairs))
    need = n_episodes - len(base)
    tasks = []
    for j in order[: max(0, int(1.1 * need) + workers)]:
        i, (k, mirror) = pairs[j]
        tasks.append((i, k, mirror, int(rng.integers(2**31))))
    done = _run(_augment_one, [(str(folder), base[i], i, k, m, s) for i, k, m, s in tasks], workers,
                "augmenting", stop=lambda d: sum(e["success"] for e in d) >= need)
    return write_demos([_as_episode(e, i) for i, e in enumerate(base)]
                       + [e for e in done if e["success"]][:need], path)


def _as_episode(frames: dict[str, np.ndarray], index: int) -> dict:
    """A loaded episode's frames as a `solve`-style episode. The buffer stores no state after
    the last action, so `final_state` is the last stored state; rewards are not stored (0)."""
    n = len(frames["state"])
    return {"states": frames["state"].astype(np.float64), "actions": frames["action"].astype(np.float64),
            "rewards": np.zeros(n), "coverage": np.zeros(n),
            "n_contacts": frames.get("n_contacts", np.zeros((n, 1)))[:, 0],
            "final_state": frames["state"][-1].astype(np.float64), "seed": index}


def _augment_one(args) -> dict:
    from ltldog.data.pusht_augment import augment

    folder, frames, index, k, mirror, seed = args
    episode = _as_episode(frames, index)
    return _cached(Path(folder), f"aug{seed}-{index}-{k}{int(mirror)}", lambda: augment(episode, k, mirror, seed))


def main(argv: list[str] | None = None) -> None:
    """`python -m ltldog.data.pusht demos|augment ...`: (re)make the base or augmented set."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m ltldog.data.pusht", description=main.__doc__)
    sub = parser.add_subparsers(dest="what", required=True)
    base = sub.add_parser("demos", help="expert demonstrations from seeds first-seed, first-seed + 1, ...")
    base.add_argument("--n", type=int, default=206)
    base.add_argument("--first-seed", type=int, default=0)
    base.add_argument("--out", default=str(DEFAULT_DEMOS))
    aug = sub.add_parser("augment", help="the base set plus expert-continued symmetric copies")
    aug.add_argument("--n", type=int, default=6686)
    aug.add_argument("--source", default=None)
    aug.add_argument("--seed", type=int, default=0)
    aug.add_argument("--out", default=str(artifacts() / "pusht" / "pusht_expert_augmented.zarr.zip"))
    for p in (base, aug):
        p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args(argv)
    if args.what == "demos":
        out = generate_demos(args.n, args.out, first_seed=args.first_seed, workers=args.workers)
    else:
        out = augment_demos(args.source, args.n, args.out, seed=args.seed, workers=args.workers)
    print(f"wrote {out} ({len(load_demos(out)['episode_ends'])} episodes)")


if __name__ == "__main__":
    main()

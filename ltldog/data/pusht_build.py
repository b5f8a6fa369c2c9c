"""Building PushT demonstration sets: seeded, parallel over processes, resumable.

`generate_demos` runs the expert (`pusht_expert.solve`) from seeds in order and keeps the
successful episodes; `augment_demos` maps the base set's episodes by the workspace's
symmetries and lets the expert finish them (`pusht_augment.augment`). Every episode is cached
one file per seed (`cached_episode`), so an interrupted build resumes; the set is written with
`pusht.write_demos`.

    python -m ltldog.data.pusht_build demos --n 206
    python -m ltldog.data.pusht_build augment --n 6686
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ltldog.data.pusht import AUGMENTED_DEMOS, DEFAULT_DEMOS, as_episode, episodes, load_demos, write_demos
from ltldog.data.pusht_augment import SYMMETRIES, augment
from ltldog.data.pusht_expert import solve
from ltldog.integrity import usable, verified_file
from ltldog.paths import artifacts


def cached_episode(folder: Path, name: str, make) -> dict:
    """Episode `name` from `folder` (npz, every key as an array; 0-d ones read back as
    scalars), made by `make()` and stored with an integrity record if missing or damaged."""
    path = folder / f"{name}.npz"
    if usable(path, then="making it again"):
        with np.load(path, allow_pickle=False) as z:
            return {k: (z[k].item() if z[k].ndim == 0 else z[k]) for k in z.files}
    episode = make()
    with verified_file(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **{k: np.asarray(v) for k, v in episode.items()})
    return episode


def _expert_job(args) -> dict:
    folder, seed, variant = args
    return cached_episode(Path(folder), f"seed{seed}", lambda: solve(seed, variant=variant))


def _run(job, tasks: list, workers: int, desc: str, stop=None) -> list[dict]:
    from multiprocessing import get_context

    from tqdm import tqdm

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
                   variant: str = "ltl", workers: int = 2, cache: str | os.PathLike | None = None,
                   compact: bool = False) -> Path:
    """The first `n_episodes` successful expert episodes from seeds first_seed, first_seed + 1, ...
    written as a replay buffer at `path` (`compact`: states and actions only). Episodes are
    cached one file per seed under `cache` (default `<artifacts>/pusht/expert-<variant>`), so
    an interrupted run resumes."""

    folder = Path(cache) if cache is not None else artifacts() / "pusht" / f"expert-{variant}"
    folder.mkdir(parents=True, exist_ok=True)
    kept: list[dict] = []
    seed = first_seed
    while len(kept) < n_episodes:
        chunk = max(workers, int(1.05 * (n_episodes - len(kept))) + workers)
        tasks = [(str(folder), s, variant) for s in range(seed, seed + chunk)]
        kept += [e for e in _run(_expert_job, tasks, workers, "expert demos") if e["success"]]
        seed += chunk
    return write_demos(sorted(kept, key=lambda e: e["seed"])[:n_episodes], path, compact=compact)


def augment_demos(source: str | os.PathLike | None, n_episodes: int, path: str | os.PathLike, *,
                  seed: int = 0, workers: int = 2, cache: str | os.PathLike | None = None,
                  compact: bool = True, trim: bool = False) -> Path:
    """The source set plus expert-continued symmetric copies, `n_episodes` in all (successful
    ones only; the source comes first), written as a replay buffer at `path` (`compact`:
    states and actions only). Each copy is cached, so an interrupted run resumes. `trim`: each
    copy keeps only its expert-continued part (from the mapped episode's last state on), an
    expert episode from a new start, not the push towards a mapped goal."""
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
    kept = [(e, i) for e, (i, *_) in zip(done, tasks) if e["success"]][:need]
    copies = [_expert_part(e, len(base[i]["state"]) - 1) if trim else e for e, i in kept]
    return write_demos([as_episode(e, i) for i, e in enumerate(base)] + copies, path, compact=compact)


def _expert_part(copy: dict, start: int) -> dict:
    """A copy's frames from `start` on (the mapped episode's last state: where the expert took over)."""
    return {k: copy[k][start:] for k in ("states", "actions", "n_contacts")}


def _augment_one(args) -> dict:
    folder, frames, index, k, mirror, seed = args
    episode = as_episode(frames, index)
    return cached_episode(Path(folder), f"aug{seed}-{index}-{k}{int(mirror)}", lambda: augment(episode, k, mirror, seed))


def main(argv: list[str] | None = None) -> None:
    """`python -m ltldog.data.pusht_build demos|augment ...`: (re)make the base or augmented set."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m ltldog.data.pusht_build", description=main.__doc__)
    sub = parser.add_subparsers(dest="what", required=True)
    base = sub.add_parser("demos", help="expert demonstrations from seeds first-seed, first-seed + 1, ...")
    base.add_argument("--n", type=int, default=206)
    base.add_argument("--first-seed", type=int, default=0)
    base.add_argument("--out", default=str(DEFAULT_DEMOS))
    base.add_argument("--compact", action="store_true", help="states and actions only (keypoints recomputed on load)")
    aug = sub.add_parser("augment", help="the base set plus expert-continued symmetric copies")
    aug.add_argument("--n", type=int, default=6686, help="episodes in all (the authors': 6686)")
    aug.add_argument("--source", default=None)
    aug.add_argument("--seed", type=int, default=0)
    aug.add_argument("--out", default=str(AUGMENTED_DEMOS))
    aug.add_argument("--trim", action="store_true", help="keep only each copy's expert-continued part")
    for p in (base, aug):
        p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args(argv)
    if args.what == "demos":
        out = generate_demos(args.n, args.out, first_seed=args.first_seed, workers=args.workers, compact=args.compact)
    else:
        out = augment_demos(args.source, args.n, args.out, seed=args.seed, workers=args.workers, trim=args.trim)
    print(f"wrote {out} ({len(load_demos(out)['episode_ends'])} episodes)")


if __name__ == "__main__":
    main()

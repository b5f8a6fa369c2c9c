"""Train the planners and value models a table needs, in parallel processes of one thread.

On a CPU, a second torch thread makes a training step about 1.4x faster, a second process
doubles the work done (benchmarks/README.md, "Building artifacts in parallel"), so `build`
trains each missing artifact in a worker process of its own, the longest first. Every job
goes through the artifact cache and its file lock: a dataset or model that another job or
process is building is waited for, then loaded, never built twice.

    python -m ltldog.experiments.build table3 [--profile laptop] [--workers 2]
    python -m ltldog.experiments.build planner:medium regressor:umaze:mean ...

Jobs are KIND:MAZE[:POOL] (MAZE a Maze2d maze, or for data and planner jobs a room of
`ltldog.envs.rooms`, built with `rooms.room_profile`) with KIND data (the maze's dataset only), planner,
replanner (the planner the closed loop plans with, `planner.replanning_profile`), regressor or classifier (LTLDoG-R's value models
on the Table III training formulas), avoid (the value model over Large's avoidance blocks) or
the generalisation protocol's (fp32) value models template, mixture, mixture_until and mixture_atoms,
and for value models the trajectory pooling POOL (`ValueNet`; default: the profile's
`value.pool`); or policy:TASK, PushT's Diffusion Policy for TASK h16 or h192; or trials:SET:METHOD, one
PushT method's episodes on a trial set of `pusht_ltl.TRIAL_SETS` (its value model trained
first where the method has one: a guided PushT column costs about an hour of one core at
`laptop`, so the PushT tables run their methods in parallel too; a worker left over, at the start
or once every other job has started, steps the parts of a guided column that is cached in parts,
from its last part on, beside the column's own job: `trials:SET:METHOD:share`, queued last). A table's jobs are the planners and value models of every method its notebook
runs by default; `table3-pooling` adds the value models of Table III's optional pooling
ablation (`ltldog_r_meanpool`: POOL mean).
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from typing import Sequence

from tqdm import tqdm

from ..envs.rooms import ROOMS
from ..integrity import sound
from ..models.regressor import POOLS
from .configs import for_maze
from .profiles import MAZES, Profile, get_profile

KINDS = ("data", "planner", "replanner", "regressor", "classifier", "avoid", "policy", "trials", "template", "mixture", "mixture_until",
         "mixture_atoms")
POLICY_TASKS = ("h16", "h192")
# the generalisation protocol's value-model jobs: the method whose value model each builds
GENERALISATION_KINDS = {"template": "ltldog_r", "mixture": "ltldog_r", "mixture_until": "ltldog_r_until_form",
                        "mixture_atoms": "ltldog_r_compositional"}
SHARE = "share"  # trials:SET:METHOD:share, a helper stepping a column's parts beside its own job
TABLES = {
    "table3": [job for maze_name in MAZES for job in (f"planner:{maze_name}", f"regressor:{maze_name}")],
    "table3-pooling": [f"regressor:{maze_name}:mean" for maze_name in MAZES],  # `make table3 POOLING_ABLATION=1`
    "table3-closed-loop": [f"replanner:{maze_name}" for maze_name in MAZES],  # `make table3 CLOSED_LOOP=1`
    "table6": ["planner:umaze", "regressor:umaze", "classifier:umaze"],
    "table1": ["planner:large", "avoid:large", "avoid:large:mean", "avoid:large:flatten"],
    "table5": ["planner:lab", "planner:office"],
    # the generalisation protocol's value models (fp32): Table III's template, the shape mixture's (as written,
    # in Until form) and its atoms'
    "table-generalisation": ["planner:umaze", "template:umaze", "mixture:umaze", "mixture_until:umaze",
                             "mixture_atoms:umaze"],
    "fig-pusht-policy": [f"policy:{task}" for task in POLICY_TASKS],
    "table2": [f"trials:avoid:{m}" for m in ("diffusion_policy", "ltldog_s", "ltldog_r", "ltldog_r_actions")],
    "table2-authors": ["trials:avoid:ltldog_s_authors"],  # `make table2 AUTHORS=1`
    # guided columns start in this order (equal cost, a stable sort): LTLDoG-R's training column, which
    # trains the value model first, beside LTLDoG-S's, so that its held-out column finds the model built
    "table4": [f"trials:until-{name}:{m}" for name, m in (("train", "ltldog_r"), ("train", "ltldog_s"), ("test", "ltldog_r"),
                                                            ("test", "ltldog_s"), ("train", "diffusion_policy"),
                                                            ("test", "diffusion_policy"))],
    # `make table4-positions`: the project's `ltldog_r_positions` beside the unguided policy, and
    # closed loop on the held-out formulas
    "table4-positions": [f"trials:until-{name}:{m}" for name, m in (("train", "ltldog_r_positions"),
                                                                      ("test", "ltldog_r_positions"),
                                                                      ("test", "ltldog_r_positions_replan"),
                                                                      ("train", "diffusion_policy"),
                                                                      ("test", "diffusion_policy"))],
}



def parse_job(spec: str) -> tuple[str, str, str | None]:
    """KIND:MAZE[:POOL] -> (kind, maze, pool); pool None: the profile's."""
    parts = spec.split(":")
    if parts[0] == "trials":
        from .pusht_ltl import PUSHT_METHODS, TRIAL_SETS

        if (len(parts) not in (3, 4) or parts[1] not in TRIAL_SETS or parts[2] not in PUSHT_METHODS
                or parts[3:] not in ([], [SHARE])):
            raise ValueError(f"bad job {spec!r}: a trials job is trials:SET:METHOD with SET in {TRIAL_SETS} "
                             f"and METHOD in {PUSHT_METHODS} (trials:SET:METHOD:{SHARE}: a second process's share "
                             f"of its parts)")
        return ("trials-share" if len(parts) == 4 else "trials"), parts[1], parts[2]
    kind, maze_name, pool = parts + [None] if len(parts) == 2 else parts if len(parts) == 3 else ("", "", "")
    if kind == "policy" and len(parts) == 2:
        if maze_name not in POLICY_TASKS:
            raise ValueError(f"bad job {spec!r}: a policy job is policy:TASK with TASK in {POLICY_TASKS}")
        return kind, maze_name, None
    room = maze_name in ROOMS and kind in ("data", "planner")
    if kind not in KINDS or (maze_name not in MAZES and not room) or (
            pool is not None and (pool not in POOLS or kind in ("data", "planner", "replanner"))):
        raise ValueError(f"bad job {spec!r}: expected KIND:MAZE[:POOL] with KIND in {KINDS}, MAZE in {MAZES} "
                         f"(or data / planner of a room in {ROOMS}) and, for value models, POOL in {POOLS}")
    if kind == "avoid" and maze_name != "large":
        raise ValueError(f"bad job {spec!r}: only 'large' has avoidance blocks")
    return kind, maze_name, pool


def job_profile(profile: Profile, maze_name: str) -> Profile:
    """The profile a job of `maze_name` builds with: a room's (`rooms.room_profile`) or `profile`."""
    if maze_name not in ROOMS:
        return profile
    from .rooms import room_profile

    return room_profile(profile, maze_name)


def value_model_spec_of(profile: Profile, kind: str, maze_name: str, pool: str | None, seed: int):
    """The value model spec a value-model job builds."""
    from ..envs import maze2d
    from .avoid_table import avoid_task
    from .ltl_table import ltl_task
    from .value_model import value_model_spec

    if kind == "avoid":
        return value_model_spec(profile, avoid_task(), "regressor", seed, pool=pool)
    if kind in GENERALISATION_KINDS:  # as `generalisation_trials` resolves its methods' value models
        from .generalisation import mixture_task, protocol_profile
        from .methods import guidance

        profile, maze = protocol_profile(profile), maze2d.make(maze_name)
        task = ltl_task(profile, maze, seed) if kind == "template" else mixture_task(profile, maze, seed)
        return dataclasses.replace(guidance(GENERALISATION_KINDS[kind], profile, task, seed).value_model,
                                   pool=pool or profile.value.pool)
    return value_model_spec(profile, ltl_task(profile, maze2d.make(maze_name), seed), kind, seed, pool=pool)


def artifact_path(profile: Profile, spec: str, seed: int = 0):
    """The final checkpoint file (a dataset: its folder) job `spec` makes."""
    from .artifacts import dataset_folder
    from .planner import planner_folder
    from .value_model import value_model_folder

    kind, maze_name, pool = parse_job(spec)
    if kind == "policy":
        from .pusht_policy import policy_folder

        return policy_folder(profile, maze_name, seed)[0] / "model.pt"
    if kind in ("trials", "trials-share"):  # a share's work ends in its column's file
        from .pusht_ltl import set_trials_path, trial_set

        return set_trials_path(profile, trial_set(profile, maze_name), pool, seed)
    profile = job_profile(profile, maze_name)
    if kind == "data":
        return dataset_folder(profile, maze_name, seed)
    if kind in ("planner", "replanner"):
        return planner_folder(planner_profile(profile, kind), maze_name, seed)[0] / "model.pt"
    return value_model_folder(value_model_spec_of(profile, kind, maze_name, pool, seed))[0] / "model.pt"


def planner_profile(profile: Profile, kind: str) -> Profile:
    """The profile a planner job trains under: the closed loop's planner for a replanner job."""
    from .planner import replanning_profile

    return replanning_profile(profile) if kind == "replanner" else profile


def cost(profile: Profile, spec: str) -> float:
    """Relative training cost (optimiser steps x knots), to start the longest jobs first."""
    kind, maze_name, pool = parse_job(spec)
    if kind == "policy":  # per window: about 12 knots of a planner at H16, 40 at H192 (docs/pusht-policy.md)
        train = for_maze(profile.policy_train, maze_name)
        return train.steps * train.batch_size / 64 * {"h16": 12, "h192": 40}[maze_name]
    if kind == "trials":  # after any policy (a trials job waits for its policy); a guided column
        return -1.0 if pool == "diffusion_policy" else -0.5  # costs 3-4x an unguided one, so it starts first
    profile = job_profile(profile, maze_name)
    if kind == "data":
        return for_maze(profile.data, maze_name).steps / 100
    train = planner_profile(profile, kind).planner_train if kind in ("planner", "replanner") else profile.value_train
    return for_maze(train, maze_name).steps * profile.knots(maze_name)


def run_job(profile_name: str, spec: str, seed: int = 0, progress: bool = False) -> float:
    """Build job `spec` through the cache; returns its seconds."""
    from .artifacts import ensure_dataset
    from .planner import ensure_planner
    from .value_model import ensure_value_model

    tic = time.perf_counter()
    kind, maze_name, pool = parse_job(spec)
    if kind == "policy":
        from .pusht_policy import ensure_policy

        ensure_policy(get_profile(profile_name), maze_name, seed, progress=progress)
        return time.perf_counter() - tic
    if kind == "trials":
        from .pusht_ltl import set_trials, trial_set

        profile = get_profile(profile_name)
        set_trials(profile, trial_set(profile, maze_name), pool, seed, progress=progress)
        return time.perf_counter() - tic
    if kind == "trials-share":
        from .pusht_ltl import share_parts, trial_set

        profile = get_profile(profile_name)
        share_parts(profile, trial_set(profile, maze_name), pool, seed, progress=progress)
        return time.perf_counter() - tic
    profile = job_profile(get_profile(profile_name), maze_name)
    if kind == "data":
        ensure_dataset(profile, maze_name, seed, progress=progress)
    elif kind in ("planner", "replanner"):
        ensure_planner(planner_profile(profile, kind), maze_name, seed, progress=progress)
    else:
        ensure_value_model(value_model_spec_of(profile, kind, maze_name, pool, seed), progress=progress)
    return time.perf_counter() - tic


def _shares(profile: Profile, specs: Sequence[str]) -> list[str]:
    """A share job for each guided PushT column among `specs` that is stepped in parts."""
    from .pusht_ltl import trial_set

    columns = [(spec, parse_job(spec)) for spec in specs]
    return [f"{spec}:{SHARE}" for spec, (kind, set_name, method) in columns
            if kind == "trials" and trial_set(profile, set_name).parts(method) is not None]


def _queue(profile: Profile, missing: list[str], workers: int) -> list[str]:
    """`missing` longest first, then, with more than one worker, a share job for each guided
    PushT column stepped in parts: a worker left over, at the start or once every other job has
    started, steps that column's parts from its last one on (a finished column's share finds
    nothing to do)."""
    order = sorted(missing, key=lambda s: -cost(profile, s))
    return order + (_shares(profile, order) if workers > 1 else [])


def _built(profile: Profile, spec: str, seed: int) -> bool:
    """Whether job `spec`'s artifact exists and matches its integrity record (a damaged one
    counts as missing: its job moves it aside and builds it again)."""
    return sound(artifact_path(profile, spec, seed), folder=parse_job(spec)[0] == "data")


def _one_thread() -> None:
    import torch

    torch.set_num_threads(1)


def build(profile_name: str, specs: Sequence[str], *, workers: int = 1, seed: int = 0) -> dict[str, float]:
    """Build the missing artifacts of `specs` ({job: seconds}); `workers` > 1 runs them in
    that many one-thread processes, longest first, and a worker left over shares a guided
    PushT column's parts with its job (`trials:SET:METHOD:share`, queued last); 1 (or a single job) runs
    them here, one after another, at the default thread count."""
    profile = get_profile(profile_name)
    missing = _queue(profile, [s for s in dict.fromkeys(specs) if not _built(profile, s, seed)], workers)
    if workers <= 1 or len(missing) <= 1:  # one job: here, with every thread
        return {s: run_job(profile_name, s, seed, progress=True) for s in missing}
    before = os.environ.get("OMP_NUM_THREADS")
    os.environ["OMP_NUM_THREADS"] = "1"  # read by the workers' torch at import
    try:
        return _build_in_workers(profile_name, missing, workers, seed)
    finally:
        if before is None:
            os.environ.pop("OMP_NUM_THREADS")
        else:
            os.environ["OMP_NUM_THREADS"] = before


def _build_in_workers(profile_name: str, missing: list[str], workers: int, seed: int) -> dict[str, float]:
    done = {}
    with ProcessPoolExecutor(min(workers, len(missing)), mp_context=get_context("spawn"),
                             initializer=_one_thread) as pool:
        futures = {pool.submit(run_job, profile_name, s, seed): s for s in missing}
        with tqdm(total=len(missing), desc=f"artifacts ({workers} workers)") as bar:
            for future in as_completed(futures):
                spec = futures[future]
                try:
                    done[spec] = future.result()
                except Exception as error:
                    raise RuntimeError(f"building {spec} failed: {error}") from error
                bar.write(f"built {spec} in {done[spec] / 60:.1f} min")
                bar.update()
    return done


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("jobs", nargs="+", help=f"a table ({', '.join(TABLES)}) or KIND:MAZE jobs")
    ap.add_argument("--profile", default="laptop")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    specs = [job for name in args.jobs for job in TABLES.get(name, [name])]
    for spec in specs:
        try:
            parse_job(spec)
        except ValueError as error:
            ap.error(str(error))
    done = build(args.profile, specs, workers=args.workers, seed=args.seed)
    print(f"{len(done)} built, {len(set(specs)) - len(done)} cached ({args.profile})")


if __name__ == "__main__":
    main()

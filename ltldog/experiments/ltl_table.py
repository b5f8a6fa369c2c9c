"""Maze2d LTL tables (Tables III and VI, the horizon figure): methods x formula sets x trials.

`maze_trials` plans every (formula, trial) of a maze's training and held-out formulas with
each method, rolls the plans out and returns one row per trial; each (method, formula set,
shard) is cached under `artifacts/trials/`, so an interrupted table resumes and shards
computed by separate processes (`shard=(k, n)`: formulas k, k + n, ...) merge into one
table. Every method plans the same starts with the same noise; each formula set and shard
draws its own (`seeds`). `table` aggregates trial rows into the tidy schema of DESIGN.md.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from ..envs.maze2d import Maze
from ..ltl import Formula, authors_formulas, formula_set
from ..paths import artifacts
from . import maze_planning as mp
from . import seeds
from .configs import artifact_key, for_maze
from .methods import get_method, guidance, method_guides, method_selection
from .planner import Planner
from .profiles import Profile
from .run import Run
from .replan import EvaluationCounter, replan_episodes
from .trials import COST_METRICS, SEED_COLUMNS, cached_trials, group_rows, metric_names, repeat_trials, trial_metrics
from .value_model import Task

PAPER_METHODS = ("diffuser", "ltldog_s", "ltldog_r")
TRIAL_COLUMNS = ("env", "method", "formulas", "formula", "trial", *SEED_COLUMNS, *metric_names(), *COST_METRICS)


def evaluation_formulas(profile: Profile, maze: Maze, seed: int = 0) -> dict[str, list]:
    """The profile's evaluation formulas over the maze's regions, {"train": ..., "test": ...}:
    the authors' (their split) or a seeded sampler's (`FormulaSetConfig`)."""
    config = profile.evaluation.formula_set
    n_train = int(round(config.train_share * config.n))
    if config.source == "authors":
        drawn = authors_formulas(config.authors_set)
        train, test = drawn[: config.authors_train], drawn[config.authors_train:]
        if n_train > len(train) or config.n - n_train > len(test):
            raise ValueError(f"the authors' set {config.authors_set!r} has {len(train)} training and {len(test)} "
                             f"held-out formulas; cannot take {n_train} and {config.n - n_train}")
        return {"train": train[:n_train], "test": test[: config.n - n_train]}
    if config.source != "sampler":
        raise ValueError(f"formula_set.source must be 'authors' or 'sampler', got {config.source!r}")
    drawn = formula_set(config.sampler, list(maze.regions), config.n,
                        seed=seeds.stream(seed, "formulas", config.sampler, maze.name))
    return {"train": drawn[:n_train], "test": drawn[n_train:]}


def tuning_formulas(profile: Profile, maze: Maze, n: int = 40) -> list:
    """`n` Until_1_2_1_1 formulas over the maze's regions outside the evaluation sets, to
    choose guidance settings on (benchmarks/guidance_sweep.py, guide_margin.py)."""
    evaluation = evaluation_formulas(profile, maze)
    seen = set(evaluation["train"] + evaluation["test"])
    return [f for f in formula_set("Until_1_2_1_1", list(maze.regions), 390, seed=7) if f not in seen][:n]


def ltl_task(profile: Profile, maze: Maze, seed: int = 0) -> Task:
    """The maze's LTL task: its regions p0..p5, LTLDoG-R trained on the training formulas."""
    return Task(maze.name, "ltl", tuple(evaluation_formulas(profile, maze, seed)["train"]))


def maze_trials(run: Run, maze_name: str, methods: Sequence[str] = PAPER_METHODS, *, n_trials: int | None = None,
                formula_sets: Sequence[str] | None = None, shard: tuple[int, int] = (0, 1),
                controller: str = "C1", sets: Mapping[str, Sequence[Formula]] | None = None,
                task: Task | None = None, goal_cell: tuple[int, int] | None = None) -> pd.DataFrame:
    """One row per trial: env, method, formulas, formula, trial, the seeds and the metrics of
    `trials.trial_metrics`, for every method and formula set. Plans are sampled on the run's
    device; it is not part of the cache key. The formula sets are the profile's ("train",
    "test"), or `sets` {name: formulas} with `task` the value models' training task (default:
    the profile's training formulas). Closed-loop methods plan with `replanning_planner`.
    `goal_cell`: plan to that cell instead of the maze's own goal (`Maze.with_goal`; the rooms)."""
    k, n_shards = shard
    if not 0 <= k < n_shards:
        raise ValueError(f"shard must be (k, n) with 0 <= k < n, got {shard}")
    profile, n_trials = run.profile, n_trials or run.profile.evaluation.trials
    planner = run.planner(maze_name)
    custom = sets is not None
    profile_sets = evaluation_formulas(profile, planner.maze, run.seed)
    sets = dict(sets) if custom else profile_sets
    task = task or Task(maze_name, "ltl", tuple(profile_sets["train"]))  # = ltl_task, without drawing the sets again
    formula_sets = list(formula_sets or sets)
    frames = []
    for method in methods:
        settings = guidance(method, profile, task, run.seed)
        closed_loop = get_method(method).replan
        if closed_loop and controller != "C1":
            raise ValueError(f"{method} executes closed loop with controller C1, not {controller}")
        plans_with = replanning_planner(run, maze_name) if closed_loop else planner
        first = planner if closed_loop and profile.replan.first_plan == "planner" else None
        if goal_cell is not None:
            plans_with = plans_with.on(plans_with.maze.with_goal(goal_cell))
            first = first and first.on(first.maze.with_goal(goal_cell))
        goal = {} if goal_cell is None else {"goal_cell": [int(v) for v in goal_cell]}
        for set_name in formula_sets:
            key = artifact_key("maze-trials", method=method, planner=plans_with.identity, sampling=profile.sampling,
                               guidance=settings, set=set_name,
                               **({"formulas": [str(f) for f in sets[set_name]]} if custom
                                  else {"formula_set": profile.evaluation.formula_set}),
                               n_trials=n_trials, shard=list(shard), controller=controller,
                               c2=profile.evaluation.c2, seed=run.seed,
                               **({"replan": for_maze(profile.replan, maze_name)} if closed_loop else {}), **goal)
            path = artifacts() / "trials" / f"{maze_name}-{method}-{set_name}-{k}of{n_shards}-{key}.csv"
            chosen = sets[set_name][k::n_shards]
            stream = ("ltl", maze_name, set_name, k, *goal.get("goal_cell", ()))

            def make(method=method, settings=settings, set_name=set_name, chosen=chosen, stream=stream,
                     closed_loop=closed_loop, planner=plans_with, first=first):
                per_row, trial = repeat_trials(chosen, n_trials)
                starts_seed = seeds.stream(run.seed, "starts", *stream)
                noise_seed = seeds.stream(run.seed, "noise", *stream)
                starts = mp.random_starts(planner.maze, len(per_row), seed=starts_seed)
                if closed_loop:
                    metrics = closed_loop_metrics(planner, starts, per_row, settings, profile, noise_seed, run.progress,
                                                  first_planner=first)
                else:
                    counter = EvaluationCounter(planner)
                    guide, refiner = method_guides(settings, planner, per_row, progress=run.progress)
                    plans = planner.plan(starts, guide, refiner, seed=noise_seed, progress=run.progress,
                                         desc=f"{maze_name} {method} {set_name}",
                                         select=method_selection(settings, planner, per_row))
                    cost = {"evaluations": np.full(len(per_row), counter.rows / len(per_row))}
                    counter.close()
                    metrics = {**trial_metrics(planner.maze, plans, per_row, controller=controller,
                                               stride=planner.stride, c2=profile.evaluation.c2,
                                               progress=run.progress), **cost}
                return pd.DataFrame({"env": maze_name, "method": method, "formulas": set_name,
                                     "formula": [str(f) for f in per_row], "trial": trial, "seed": run.seed,
                                     "starts_seed": starts_seed, "noise_seed": noise_seed, **metrics})

            frames.append(cached_trials(path, make, n_rows=len(chosen) * n_trials, columns=TRIAL_COLUMNS,
                                        rebuild=f"rerun the notebook that asked for it (e.g. make table3 "
                                                f"PROFILE={profile.name}); its trials are recomputed"))
    return pd.concat(frames, ignore_index=True)


def replanning_planner(run: Run, maze_name: str) -> Planner:
    """The planner closed-loop methods plan with (`planner.replanning_profile`)."""
    return run.planner(maze_name, replanning=True)


def closed_loop_metrics(planner, starts, formulas, settings, profile: Profile, seed: int, progress: bool,
                        first_planner: Planner | None = None) -> dict:
    """`trial_metrics` of a closed-loop execution (`replan.replan_episodes` with the profile's
    `replan`; `first_planner` plans the first plans, if given): the plan checks of each
    episode's first plan, the rollout's of what was executed, and the planning cost per episode
    (denoiser evaluations)."""
    out = replan_episodes(planner, starts, formulas,
                          lambda now, fs: method_guides(settings, now, fs, progress=False)[0],
                          for_maze(profile.replan, planner.maze.name),
                          seed=seed, progress_bar=progress,
                          selects=lambda now, fs: method_selection(settings, now, fs), first_planner=first_planner)
    metrics = trial_metrics(planner.maze, out.first_plans, formulas, controller=None, stride=planner.stride)
    rolled = mp.satisfaction(planner.maze, out.states, formulas)
    return {**metrics, "reward": out.rewards.sum(1), "rollout_sat": rolled["exact"], "rollout_sat_dtl": rolled["dtl"],
            "evaluations": np.full(len(starts), out.evaluations)}


def table(trials: pd.DataFrame, by: Sequence[str] = ("env", "method", "formulas")) -> pd.DataFrame:
    """Tidy table rows (env, method, formulas, metric, mean, std, n_groups, seed, then any further
    `by` columns such as `controller`) from trial rows: per `by` group, each group of the
    protocol = one trial of every formula (the `trial` column); `seed` is the run's root seed."""
    by = list(by)
    metrics = [c for c in trials.columns if c in metric_names() + COST_METRICS]
    rows = []
    for keys, part in trials.groupby(by, sort=False):
        values = {m: part[m].to_numpy() for m in metrics}
        rows += group_rows(values, part["trial"].to_numpy(), **dict(zip(by, keys)),
                           seed=_one(part["seed"], "seed"))
    tidy = ["env", "method", "formulas", "metric", "mean", "std", "n_groups", "seed"]
    out = pd.DataFrame(rows)
    return out[tidy + [c for c in out.columns if c not in tidy]]


def _one(values: pd.Series, name: str) -> int:
    unique = values.unique()
    if len(unique) != 1:
        raise ValueError(f"trials of one table cell come from several {name}s: {sorted(unique)}")
    return int(unique[0])

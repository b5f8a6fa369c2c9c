"""Maze2d-Large avoidance (Tables I and IX, the avoidance figure): `G !(pl | pm | pr)`.

Every method plans the same random starts (re-drawn outside the blocks) with the same noise
and the Table III Large planner; each plan is rolled out with every requested controller
(C1, C2). Trials are cached per (method, controller set) under `artifacts/trials/`. LTLDoG-R
here is a value model trained on the 7 avoidance formulas `G !(...)` over non-empty subsets
of the three blocks (the formula under test is one of them), with the blocks as its
propositions; SafeDiffuser puts one control barrier around each block.
"""
from __future__ import annotations

import itertools
from typing import Sequence

import numpy as np
import pandas as pd

from ..ltl import Formula, parse
from ..paths import artifacts
from . import maze_planning as mp
from . import seeds
from .configs import artifact_key
from .methods import guidance, method_guides
from .planner import Planner
from .run import Run
from .trials import SEED_COLUMNS, cached_trials, metric_names, trial_metrics
from .value_model import Task

MAZE = "large"
AVOID_FORMULA = "G !(pl | pm | pr)"
AVOID_METHODS = ("diffuser", "safediffuser", "ltldog_s", "ltldog_r", "ltldog_s_recompute", "ltldog_r_meanpool",
                 "ltldog_r_flatten")
PAPER_AVOID_METHODS = ("diffuser", "safediffuser", "ltldog_s", "ltldog_r")
AVOID_COLUMNS = ("env", "method", "formulas", "controller", "formula", "trial", *SEED_COLUMNS, *metric_names())
AVOID_TASK = ("avoid", MAZE)  # the names of its seed streams


def avoid_formulas() -> list[Formula]:
    """`G !(...)` over each non-empty subset of the blocks: LTLDoG-R's training formulas."""
    names = ("pl", "pm", "pr")
    subsets = [c for r in (1, 2, 3) for c in itertools.combinations(names, r)]
    return [parse(f"G !({' | '.join(c)})") for c in subsets]


def avoid_task() -> Task:
    return Task(MAZE, "avoid", tuple(avoid_formulas()))


def avoid_planner(run: Run) -> Planner:
    """The Large planner with the avoidance blocks as its maze's propositions."""
    return run.planner(MAZE).on(avoid_task().maze())


def avoid_seeds(run: Run) -> dict[str, int]:
    """The root seed and the avoidance task's start and noise streams (`SEED_COLUMNS`)."""
    return {"seed": run.seed, "starts_seed": seeds.stream(run.seed, "starts", *AVOID_TASK),
            "noise_seed": seeds.stream(run.seed, "noise", *AVOID_TASK)}


def avoid_starts(maze, n: int, seed: int) -> np.ndarray:
    """n random starts as Table III draws them, none inside a block (batches of 2n from
    generators seeded by `seed` and the batch number)."""
    out, k = [], 0
    while len(out) < n:
        starts = mp.random_starts(maze, 2 * n, seed=int(np.random.SeedSequence([seed, k]).generate_state(1)[0]))
        inside = (maze.label(starts[:, :2]).numpy() > 0).any(-1)
        out += list(starts[~inside])
        k += 1
    return np.array(out[:n])


def avoid_plans(run: Run, method: str, n: int) -> np.ndarray:
    """World plans (n, H, 4) of `method` for the avoidance formula from `avoid_starts`, sampled
    on the run's device."""
    if method not in AVOID_METHODS:
        raise ValueError(f"unknown avoidance method {method!r}; known: {list(AVOID_METHODS)}")
    planner = avoid_planner(run)
    per_row = [parse(AVOID_FORMULA)] * n
    guide, _ = method_guides(guidance(method, run.profile, avoid_task(), run.seed), planner, per_row,
                             progress=run.progress)
    row_seeds = avoid_seeds(run)
    starts = avoid_starts(planner.maze, n, row_seeds["starts_seed"])
    return planner.plan(starts, guide, seed=row_seeds["noise_seed"], progress=run.progress, desc=f"avoid {method}")


def avoid_trials(run: Run, methods: Sequence[str] = PAPER_AVOID_METHODS, *, n_groups: int | None = None,
                 group_size: int | None = None, controllers: Sequence[str] = ("C1", "C2")) -> pd.DataFrame:
    """One row per (trial, controller): env, method, formulas ("avoid"), controller, formula,
    trial (= its group), the seeds and the metrics of `trials.trial_metrics`; cached per method.
    Group count and size default to the profile's."""
    unknown = [m for m in methods if m not in AVOID_METHODS]
    if unknown:
        raise ValueError(f"unknown avoidance methods {unknown}; known: {list(AVOID_METHODS)}")
    profile = run.profile
    n_groups, group_size = n_groups or profile.evaluation.avoid_groups, group_size or profile.evaluation.avoid_group_size
    n = n_groups * group_size
    planner = avoid_planner(run)
    frames = []
    for method in methods:
        settings = guidance(method, profile, avoid_task(), run.seed)
        key = artifact_key("avoid-trials", method=method, planner=planner.identity, sampling=profile.sampling,
                           guidance=settings, formula=AVOID_FORMULA, n=n, group_size=group_size,
                           controllers=list(controllers), c2=profile.evaluation.c2, seed=run.seed)
        path = artifacts() / "trials" / f"avoid-{MAZE}-{method}-{key}.csv"

        def make(method=method) -> pd.DataFrame:
            plans = avoid_plans(run, method, n)
            per_row = [parse(AVOID_FORMULA)] * n
            row_seeds = avoid_seeds(run)
            parts = []
            for controller in controllers:
                metrics = trial_metrics(planner.maze, plans, per_row, controller=controller, stride=planner.stride,
                                        c2=profile.evaluation.c2, progress=run.progress)
                parts.append(pd.DataFrame({"env": MAZE, "method": method, "formulas": "avoid",
                                           "controller": controller, "formula": AVOID_FORMULA,
                                           "trial": np.arange(n) // group_size, **row_seeds, **metrics}))
            return pd.concat(parts, ignore_index=True)

        frames.append(cached_trials(path, make, n_rows=n * len(controllers), columns=AVOID_COLUMNS,
                                    rebuild=f"rerun the notebook that asked for it (e.g. make table1 "
                                            f"PROFILE={profile.name}); its trials are recomputed"))
    return pd.concat(frames, ignore_index=True)

"""Maze2d-Large avoidance (Tables I and IX, the avoidance figure): `G !(pl | pm | pr)`.

Every method plans the same random starts (re-drawn outside the blocks) with the Table III
Large planner; each plan is rolled out with every requested controller (C1, C2). Trials
are cached per (method, controller set) under `artifacts/trials/`. LTLDoG-R here is a value
model trained on the 7 avoidance formulas `G !(...)` over non-empty subsets of the three
blocks (the formula under test is one of them), with the blocks as its propositions.
"""
from __future__ import annotations

import itertools
from typing import Sequence

import numpy as np
import pandas as pd

from ..guidance.cbf import CBFGuide, square_barrier
from ..ltl import Formula, parse
from ..paths import artifacts
from . import maze_planning as mp
from .artifacts import config_hash
from .ltl_table import maze_profile, method_guides
from .planner import ensure_model, model_config
from .profiles import Profile
from .regressor import task_maze
from .trials import cached_trials, metric_names, trial_metrics

MAZE = "large"
AVOID_FORMULA = "G !(pl | pm | pr)"
AVOID_METHODS = {  # name -> the Table III method whose profile fields it reads
    "diffuser": "diffuser", "safediffuser": "diffuser", "ltldog_s": "ltldog_s", "ltldog_r": "ltldog_r",
    "ltldog_s_recompute": "ltldog_s_recompute", "ltldog_r_meanpool": "ltldog_r_meanpool",
    "ltldog_r_flatten": "ltldog_r_flatten"}
PAPER_AVOID_METHODS = ("diffuser", "safediffuser", "ltldog_s", "ltldog_r")
AVOID_COLUMNS = ("env", "method", "formulas", "controller", "formula", "trial", *metric_names())


def avoid_formulas() -> list[Formula]:
    """`G !(...)` over each non-empty subset of the blocks: LTLDoG-R's training formulas."""
    names = ("pl", "pm", "pr")
    subsets = [c for r in (1, 2, 3) for c in itertools.combinations(names, r)]
    return [parse(f"G !({' | '.join(c)})") for c in subsets]


def avoid_starts(maze, n: int, seed: int) -> np.ndarray:
    """n random starts as Table III draws them, none inside a block."""
    out, k = [], 0
    while len(out) < n:
        starts = mp.random_starts(maze, 2 * n, seed=seed + 7919 * k)
        inside = (maze.label(starts[:, :2]).numpy() > 0).any(-1)
        out += list(starts[~inside])
        k += 1
    return np.array(out[:n])


def cbf_guide(maze, normalizer, **kwargs) -> CBFGuide:
    """SafeDiffuser (RoS) with one superellipse barrier around each block."""
    barriers = [square_barrier(r.center, r.half_size) for r in maze.regions.values()]
    return CBFGuide(barriers, low=normalizer.low[mp.POS], high=normalizer.high[mp.POS], pos=mp.POS, **kwargs)


def _guide(method: str, profile: Profile, maze, normalizer, per_row, seed: int, device: str = "cpu"):
    if method == "safediffuser":
        guide = cbf_guide(maze, normalizer)
        return lambda index: guide
    guide, _ = method_guides(AVOID_METHODS[method], profile, maze, MAZE, normalizer, per_row, avoid_formulas(),
                             seed, device, regions="avoid")
    return guide


def avoid_plans(profile: Profile, method: str, n: int, *, seed: int = 0, progress: bool = True,
                device: str = "cpu") -> np.ndarray:
    """World plans (n, H, 4) of `method` for the avoidance formula from `avoid_starts`, sampled on `device`."""
    maze = task_maze(MAZE, "avoid")
    diffusion, normalizer = ensure_model(profile, MAZE, seed, progress=progress)
    per_row = [parse(AVOID_FORMULA)] * n
    guide = _guide(method, profile, maze, normalizer, per_row, seed, device)
    return mp.plan(diffusion, normalizer, maze, avoid_starts(maze, n, seed + 5), guide=guide,
                   n_steps=profile.sampling_steps, seed=seed, progress=progress, desc=f"avoid {method}",
                   device=device)


def avoid_trials(profile: Profile, methods: Sequence[str] = PAPER_AVOID_METHODS, *, n_groups: int = 10,
                 group_size: int = 100, controllers: Sequence[str] = ("C1", "C2"), seed: int = 0,
                 progress: bool = True, device: str = "cpu") -> pd.DataFrame:
    """One row per (trial, controller): env, method, formulas ("avoid"), controller, trial
    (= its group) and the metrics of `trials.trial_metrics`; cached per method."""
    unknown = [m for m in methods if m not in AVOID_METHODS]
    if unknown:
        raise ValueError(f"unknown avoidance methods {unknown}; known: {sorted(AVOID_METHODS)}")
    maze = task_maze(MAZE, "avoid")
    n = n_groups * group_size
    frames = []
    for method in methods:
        config = {"model": model_config(profile, MAZE, seed), "method": method, "formula": AVOID_FORMULA,
                  "profile": maze_profile(profile, MAZE, AVOID_METHODS[method]), "n": n,
                  "group_size": group_size, "controllers": list(controllers), "seed": seed}
        path = artifacts() / "trials" / f"avoid-{MAZE}-{method}-{config_hash(config)}.csv"

        def make(method=method) -> pd.DataFrame:
            plans = avoid_plans(profile, method, n, seed=seed, progress=progress, device=device)
            per_row = [parse(AVOID_FORMULA)] * n
            parts = []
            for controller in controllers:
                metrics = trial_metrics(maze, plans, per_row, controller=controller, stride=profile.stride,
                                        progress=progress)
                parts.append(pd.DataFrame({"env": MAZE, "method": method, "formulas": "avoid",
                                           "controller": controller, "formula": AVOID_FORMULA,
                                           "trial": np.arange(n) // group_size, **metrics}))
            return pd.concat(parts, ignore_index=True)

        frames.append(cached_trials(path, make, n_rows=n * len(controllers), columns=AVOID_COLUMNS,
                                    rebuild=f"rerun the notebook that asked for it (e.g. make table1 "
                                            f"PROFILE={profile.name}); its trials are recomputed"))
    return pd.concat(frames, ignore_index=True)

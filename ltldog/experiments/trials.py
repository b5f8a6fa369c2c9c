"""Trials -> metrics -> tidy result rows, one schema for every Maze2d table (DESIGN.md).

A trial is one plan for one formula from one start. Per-trial metrics are arrays over the
trials; a group holds one trial of every formula (the paper's protocol: 10 groups), and a
table cell is the mean +- std over groups.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from ..envs.maze2d import Maze
from ..integrity import DamagedArtifact, discard, usable, verified_file
from ..ltl import Formula
from . import maze_planning as mp
from .artifacts import build_lock
from .configs import C2Config

SEED_COLUMNS = ("seed", "starts_seed", "noise_seed")  # the root seed and the streams of a row's starts and noise
PLAN_METRICS = ("wall_cross", "goal_reached")
# planning_sat reads the knots; planning_sat_path the path between them that C1 is given
FORMULA_METRICS = ("planning_sat", "planning_sat_dtl", "planning_sat_path")
ROLLOUT_METRICS = ("reward", "rollout_sat", "rollout_sat_dtl")
COST_METRICS = ("evaluations",)  # denoiser rows per episode (seconds, machine-dependent, are benchmarks')


def metric_names(*, formulas: bool = True, controller: bool = True) -> tuple[str, ...]:
    """The metric columns `trial_metrics` returns with or without formulas and a controller."""
    return (PLAN_METRICS + (FORMULA_METRICS if formulas else ())
            + ((ROLLOUT_METRICS if formulas else ROLLOUT_METRICS[:1]) if controller else ()))


def trial_metrics(maze: Maze, plans: np.ndarray, formulas: Sequence[Formula] | None, *,
                  controller: str | None = "C1", stride: int = 1, c2: C2Config = C2Config(),
                  progress: bool = False) -> dict[str, np.ndarray]:
    """Per-trial metrics of world plans (B, H, 4): satisfaction of each row's formula in the
    plan (its knots, and the path through them at `stride` raw steps per knot) and in its rollout (exact LTLf and the authors' DTL reading), wall crossing, goal
    reaching, and the rollout's unconstrained reward. No formulas: only the plan checks;
    no controller: no rollout; `c2`: controller C2's law."""
    out = {"wall_cross": mp.crosses_wall(maze, plans), "goal_reached": mp.reaches_goal(maze, plans)}
    if formulas is not None:
        sat = mp.satisfaction(maze, plans, formulas)
        path = mp.satisfaction(maze, mp.upsample_plans(plans, stride), formulas)["exact"] if stride > 1 else sat["exact"]
        out.update(planning_sat=sat["exact"], planning_sat_dtl=sat["dtl"], planning_sat_path=path)
    if controller is not None:
        gains = dataclasses.asdict(c2) if controller == "C2" else None
        executed = mp.execute(maze, plans, controller, stride=stride, gains=gains, progress=progress)
        out["reward"] = np.array([r.total_reward for r in executed], dtype=float)
        if formulas is not None:
            rolled = mp.satisfaction(maze, np.stack([r.states for r in executed]), formulas)
            out.update(rollout_sat=rolled["exact"], rollout_sat_dtl=rolled["dtl"])
    return out


def group_rows(metrics: dict[str, np.ndarray], group: np.ndarray, **labels) -> list[dict]:
    """Tidy rows (env, method, formulas, metric, mean, std, n_groups, then the other labels): each
    metric averaged within each group, then mean and std over groups; rates in percent, reward
    as summed per episode."""
    ids = np.unique(group)
    rows = []
    for metric, values in metrics.items():
        unit = 100.0 if values.dtype == bool else 1.0
        per_group = [unit * float(values[group == g].mean()) for g in ids]
        first = {k: labels[k] for k in ("env", "method", "formulas") if k in labels}
        rows.append({**first, "metric": metric, "mean": float(np.mean(per_group)), "std": float(np.std(per_group)),
                     "n_groups": len(ids), **{k: v for k, v in labels.items() if k not in first}})
    return rows


def repeat_trials(formulas: Sequence[Formula], n_trials: int) -> tuple[list[Formula], np.ndarray]:
    """Each formula `n_trials` times (formula-major) and the group (trial number) of each row."""
    return [f for f in formulas for _ in range(n_trials)], np.tile(np.arange(n_trials), len(formulas))


def cached_trials(path: Path, make: Callable[[], pd.DataFrame], *, n_rows: int, columns: Sequence[str],
                  rebuild: str) -> pd.DataFrame:
    """The trial rows cached at `path`, or `make()`'s, written there with an integrity record.

    A cached file is used only if it matches its record and holds `n_rows` rows with exactly
    `columns`; otherwise it is reported, moved aside and made again. `rebuild` says in the
    report what recomputes it. The lock makes a second process wait, then read.
    """
    with build_lock(path):
        if usable(path, rebuild):
            problem = _shape_problem(pd.read_csv(path), n_rows, columns)
            if problem is None:
                return pd.read_csv(path)
            discard(path, DamagedArtifact(path, problem, rebuild))
        frame = make()
        problem = _shape_problem(frame, n_rows, columns)
        if problem is not None:
            raise RuntimeError(f"trials for {path.name} came out wrong: {problem}")
        with verified_file(path) as tmp:
            frame.to_csv(tmp, index=False)
        return pd.read_csv(path)


def _shape_problem(frame: pd.DataFrame, n_rows: int, columns: Sequence[str]) -> str | None:
    if list(frame.columns) != list(columns):
        return f"columns {list(frame.columns)}, expected {list(columns)}"
    if len(frame) != n_rows:
        return f"{len(frame)} rows, expected {n_rows}"
    if frame.isna().any().any():
        return f"missing values in {list(frame.columns[frame.isna().any()])}"
    return None

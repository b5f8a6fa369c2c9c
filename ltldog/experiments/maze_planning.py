"""Maze2d plan checks and execution: wall crossing, goal reaching, formula satisfaction,
random starts, and rolling world plans (B, H, 4) out with a low-level controller."""
from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
from tqdm import tqdm

from ..envs.control import rollout
from ..envs.maze2d import Maze
from ..ltl import Formula, check, evaluate

def dense_path(plans: np.ndarray, spacing: float = 0.05) -> np.ndarray:
    """(B, H, >=2) world plans -> (B, N, 2) points along each piecewise-linear path, at most
    `spacing` apart, the knots included."""
    xy = plans[..., :2]
    seg = np.linalg.norm(np.diff(xy, axis=1), axis=-1).max()
    return upsample_plans(xy, max(1, int(np.ceil(seg / spacing))))


def crosses_wall(maze: Maze, plans: np.ndarray, spacing: float = 0.05) -> np.ndarray:
    """(B, H, >=2) world plans -> (B,) bool: the piecewise-linear path enters a wall cell."""
    return ~maze.is_free(dense_path(plans, spacing)).all(axis=1)


def wall_depth(maze: Maze, plans: np.ndarray, spacing: float = 0.05) -> np.ndarray:
    """(B, H, >=2) world plans -> (B,) how far, in world units (a cell is 1), the
    piecewise-linear path goes into the walls at its deepest: 0 for a path that keeps to the
    free cells, up to 0.5 through a one-cell wall; corner cuts read a few hundredths."""
    centres = np.array([maze.cell_to_xy(i, j) for i, j in maze.free_cells])  # (M, 2), cells of side 1
    out = np.zeros(len(plans))
    for b, points in enumerate(dense_path(plans, spacing)):
        walled = points[~maze.is_free(points)]
        if len(walled):
            gap = np.clip(np.abs(walled[:, None] - centres[None]) - 0.5, 0.0, None)
            out[b] = np.linalg.norm(gap, axis=-1).min(1).max()
    return out


def reaches_goal(maze: Maze, plans: np.ndarray, radius: float = 0.5) -> np.ndarray:
    """(B,) bool: the plan's last free knot (the one before the pinned goal) within `radius`
    of the goal, so a plan that jumps to its pinned end does not count."""
    return np.linalg.norm(plans[:, -2, :2] - maze.goal_xy, axis=-1) <= radius


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a proportion k / n, in percent."""
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return 100 * max(0.0, centre - half), 100 * min(1.0, centre + half)


def plan_check(planner, n_starts: int = 100, seed: int = 1) -> dict[str, float | list[float]]:
    """Unguided plans of a `Planner` from `n_starts` random starts: the share reaching the goal
    and crossing a wall, in percent, with 95% Wilson intervals."""
    plans = planner.plan(random_starts(planner.maze, n_starts, seed=seed), seed=0)
    out = {}
    for name, hits in (("reach", reaches_goal(planner.maze, plans)), ("cross", crosses_wall(planner.maze, plans))):
        out[name] = round(100 * float(hits.mean()), 1)
        out[f"{name}_ci"] = [round(v, 1) for v in wilson(int(hits.sum()), len(hits))]
    return out


def satisfaction(maze: Maze, trajectories: np.ndarray, formulas: Sequence[Formula]) -> dict[str, np.ndarray]:
    """Per-trajectory verdicts: exact LTLf (`exact`) and the authors' DTL reading (`dtl`, value > 0)."""
    props = list(maze.regions)
    values = maze.label(torch.as_tensor(trajectories[..., :2], dtype=torch.float64))
    return {"exact": check(list(formulas), values.numpy() > 0, props),
            "dtl": (evaluate(list(formulas), values, props, semantics="dtl") > 0).numpy()}


def random_starts(maze: Maze, n: int, seed: int) -> np.ndarray:
    """n D4RL-style start states (n, 4), re-drawn while within the 0.5 success radius of the
    goal (gymnasium-robotics' reset rule: the planner never sees a window start there, since
    the data's paths begin where the agent leaves the goal region) and, in U-Maze, while
    inside the proposition corridor (the authors re-reset while D4RL obs[1] > 2.5, i.e.
    world x > 0.7) and, in the rooms, while inside a region's cell (so no formula is decided
    by where it starts)."""
    rng = np.random.default_rng(seed)
    taken = maze.region_cells() if maze.starts_clear_of_regions else set()
    starts = []
    while len(starts) < n:
        s = maze.d4rl_start(rng)
        if np.linalg.norm(s[:2] - maze.goal_xy) <= 0.5:
            continue
        if maze.name == "umaze" and maze.xy_to_d4rl(s[:2])[1] > 2.5:
            continue
        if tuple(int(v) for v in maze.xy_to_cell(s[:2])) in taken:
            continue
        starts.append(s)
    return np.array(starts)


def execute(maze: Maze, plans: np.ndarray, controller: str = "C1", *, stride: int = 1,
            gains: dict | None = None, progress: bool = False) -> list:
    """Roll every plan (B, H, 4) out with `controller` (its keyword arguments `gains`), in
    one reused simulator.

    A plan of knots `stride` raw steps apart is linearly interpolated to raw steps first
    (C1 aims at the next raw-step waypoint).
    """
    if stride > 1:
        plans = upsample_plans(plans, stride)
    env = maze.env()
    try:
        return [rollout(maze, p, controller, seed=k, env=env, **(gains or {}))
                for k, p in enumerate(tqdm(plans, desc=f"rollouts {controller}", disable=not progress))]
    finally:
        env.close()


def upsample_plans(plans: np.ndarray | torch.Tensor, stride: int) -> np.ndarray | torch.Tensor:
    """(B, H, D) knots `stride` raw steps apart -> (B, (H - 1) stride + 1, D), every column
    (positions and velocities alike) linearly interpolated between knots; numpy or torch
    (differentiable) in, the same out."""
    B, H, D = plans.shape
    frac = np.arange(stride) / stride
    if isinstance(plans, torch.Tensor):
        frac, cat = torch.as_tensor(frac, dtype=plans.dtype, device=plans.device), torch.cat
    else:
        cat = np.concatenate
    seg = plans[:, :-1, None] + frac[None, None, :, None] * (plans[:, 1:] - plans[:, :-1])[:, :, None]
    return cat([seg.reshape(B, (H - 1) * stride, D), plans[:, -1:]], 1)

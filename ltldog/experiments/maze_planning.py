"""Planning in Maze2d with a trained Diffuser: conditions, formula values, plan checks.

Plans are normalised (batch, knots, 6) = [action (2), observation (x, y, vx, vy)]; the
normaliser maps them to world units. A batch can carry one formula per element, so a table's
200 formulas x 10 trials are planned in one call.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
from tqdm.auto import tqdm

from ..data.windows import ACTION_DIM, LimitsNormalizer
from ..envs.control import rollout
from ..envs.maze2d import Maze
from ..guidance import PosteriorGuide, refine, sample
from ..ltl import Formula, check, evaluate
from ..models.diffusion import GaussianDiffusion

POS = slice(ACTION_DIM, ACTION_DIM + 2)  # x, y columns of a transition


def conditions(normalizer: LimitsNormalizer, starts: np.ndarray, goal_xy: np.ndarray,
               horizon: int) -> dict[int, torch.Tensor]:
    """Inpainting targets: each start state (B, 4) at knot 0, the goal with zero velocity last."""
    lo, hi = normalizer.low[ACTION_DIM:], normalizer.high[ACTION_DIM:]
    norm = lambda s: torch.tensor(2 * (s - lo) / (hi - lo) - 1, dtype=torch.float32)  # noqa: E731
    goal = np.broadcast_to(np.r_[goal_xy, 0.0, 0.0], starts.shape)
    return {0: norm(np.asarray(starts, dtype=float)), horizon - 1: norm(goal)}


def world_positions(x: torch.Tensor, normalizer: LimitsNormalizer) -> torch.Tensor:
    """(B, H, 6) normalised plans -> (B, H, 2) world xy, differentiable (clipped as Diffuser)."""
    lo = torch.as_tensor(normalizer.low[POS], dtype=x.dtype, device=x.device)
    hi = torch.as_tensor(normalizer.high[POS], dtype=x.dtype, device=x.device)
    return (x[..., POS].clamp(-1, 1) + 1) / 2 * (hi - lo) + lo


def world_plans(x: torch.Tensor, normalizer: LimitsNormalizer) -> np.ndarray:
    """(B, H, 6) normalised -> (B, H, 4) world states (x, y, vx, vy)."""
    return normalizer.unnormalize(x.detach().cpu().numpy())[..., ACTION_DIM:]


def formula_value(maze: Maze, normalizer: LimitsNormalizer, formulas: Formula | Sequence[Formula],
                  *, temperature: float = 1e-3, semantics: str = "ltlf"):
    """`value(x0, rows=None)`: x0 (n, H, 6) normalised -> (n,) soft formula value of the planned
    positions; `rows` picks each row's formula when `formulas` has one per batch element."""
    props = list(maze.regions)
    per_row = not isinstance(formulas, Formula)

    def value(x0: torch.Tensor, rows: torch.Tensor | None = None) -> torch.Tensor:
        chosen = formulas
        if per_row and rows is not None:
            chosen = [formulas[i] for i in rows.tolist()]
        return evaluate(chosen, maze.label(world_positions(x0, normalizer)), props,
                        temperature=temperature, semantics=semantics)

    return value


def plan(diffusion: GaussianDiffusion, normalizer: LimitsNormalizer, maze: Maze, starts: np.ndarray,
         *, guide=None, refiner=None, n_steps: int | None = None, seed: int = 0,
         batch_size: int = 1000, progress: bool = False, desc: str = "planning",
         device: str | torch.device = "cpu") -> np.ndarray:
    """World plans (B, H, 4) from `starts` (B, 4) to the maze goal, in batches of `batch_size`,
    sampled on `device` (the model is moved there; guides follow their inputs' device).

    `guide` is None or a callable `guide(index) -> guide object` for the batch rows `index`
    (so each chunk gets the formulas of its own rows); `refiner(index)` likewise returns a
    function (x, cond) -> x applied to the sampled plans.
    """
    out = []
    diffusion = diffusion.to(device)
    gen = torch.Generator(device=device).manual_seed(seed)
    for lo in range(0, len(starts), batch_size):
        index = np.arange(lo, min(lo + batch_size, len(starts)))
        cond = {k: v.to(device) for k, v in
                conditions(normalizer, starts[index], maze.goal_xy, diffusion.horizon).items()}
        x = sample(diffusion, cond, None if guide is None else guide(index), n_steps=n_steps,
                   generator=gen, progress=progress,
                   desc=f"{desc} {lo // batch_size + 1}/{-(-len(starts) // batch_size)}")
        if refiner is not None:
            x = refiner(index)(x, cond)
        out.append(world_plans(x, normalizer))
    return np.concatenate(out)


def posterior_guides(maze: Maze, normalizer: LimitsNormalizer, formulas: Sequence[Formula],
                     *, semantics: str = "ltlf", **guide_kwargs):
    """`guide(index)` factory of LTLDoG-S guides for per-row formulas; `semantics="dtl"`
    guides by the authors' evaluator instead of the LTLf robustness."""
    def make(index: np.ndarray) -> PosteriorGuide:
        value = formula_value(maze, normalizer, [formulas[i] for i in index], semantics=semantics)
        return PosteriorGuide(value, **guide_kwargs)
    return make


def refiners(maze: Maze, normalizer: LimitsNormalizer, formulas: Sequence[Formula],
             max_step: float, **refine_kwargs):
    """`refiner(index)` factory: refine each row's plan under its own formula."""
    def make(index: np.ndarray):
        value = formula_value(maze, normalizer, [formulas[i] for i in index])
        return lambda x, cond: refine(x, value, cond, action_dim=ACTION_DIM, max_step=max_step,
                                      **refine_kwargs)
    return make


def max_knot_step(dataset) -> float:
    """The largest knot-to-knot position step of the training windows, normalised units."""
    pos = dataset.normalizer.normalize(dataset.data)[:, POS]
    return float(np.linalg.norm(pos[dataset.stride:] - pos[:-dataset.stride], axis=1).max())


def crosses_wall(maze: Maze, plans: np.ndarray, spacing: float = 0.05) -> np.ndarray:
    """(B, H, >=2) world plans -> (B,) bool: the piecewise-linear path enters a wall cell."""
    xy = plans[..., :2]
    seg = np.linalg.norm(np.diff(xy, axis=1), axis=-1).max()
    n = max(1, int(np.ceil(seg / spacing)))
    frac = np.linspace(0, 1, n, endpoint=False)
    dense = xy[:, :-1, None] + frac[None, None, :, None] * np.diff(xy, axis=1)[:, :, None]
    dense = np.concatenate([dense.reshape(len(xy), -1, 2), xy[:, -1:]], axis=1)
    return ~maze.is_free(dense).all(axis=1)


def reaches_goal(maze: Maze, plans: np.ndarray, radius: float = 0.5) -> np.ndarray:
    """(B,) bool: the plan's last free knot (the one before the pinned goal) within `radius`
    of the goal, so a plan that jumps to its pinned end does not count."""
    return np.linalg.norm(plans[:, -2, :2] - maze.goal_xy, axis=-1) <= radius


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
    world x > 0.7)."""
    rng = np.random.default_rng(seed)
    starts = []
    while len(starts) < n:
        s = maze.d4rl_start(rng)
        if np.linalg.norm(s[:2] - maze.goal_xy) <= 0.5:
            continue
        if maze.name == "umaze" and maze.xy_to_d4rl(s[:2])[1] > 2.5:
            continue
        starts.append(s)
    return np.array(starts)


def execute(maze: Maze, plans: np.ndarray, controller: str = "C1", *, stride: int = 1,
            progress: bool = False) -> list:
    """Roll every plan (B, H, 4) out with `controller`, in one reused simulator.

    A plan of knots `stride` raw steps apart is linearly interpolated to raw steps first
    (C1 aims at the next raw-step waypoint).
    """
    if stride > 1:
        plans = upsample_plans(plans, stride)
    env = maze.env()
    try:
        return [rollout(maze, p, controller, seed=k, env=env)
                for k, p in enumerate(tqdm(plans, desc=f"rollouts {controller}", disable=not progress))]
    finally:
        env.close()


def upsample_plans(plans: np.ndarray, stride: int) -> np.ndarray:
    """(B, H, D) knots `stride` raw steps apart -> (B, (H - 1) stride + 1, D), every state
    column (positions and velocities alike) linearly interpolated between knots."""
    B, H, D = plans.shape
    frac = np.arange(stride) / stride
    seg = plans[:, :-1, None] + frac[None, None, :, None] * np.diff(plans, axis=1)[:, :, None]
    return np.concatenate([seg.reshape(B, (H - 1) * stride, D), plans[:, -1:]], axis=1)

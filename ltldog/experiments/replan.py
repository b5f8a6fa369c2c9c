"""Closed-loop LTL execution on Maze2d: replan every few steps with the formula that remains.

The paper plans once and executes open loop. `replan_episodes` executes each episode's plan
with controller C1 for `period` environment steps, progresses the episode's formula by the
labels it has executed (`ltldog.ltl.progress`), and replans from the state reached with the
formula that remains, warm-started from the rest of the previous plan (re-noised to
`warm_depth` of the diffusion steps, so a replan takes that fraction of the reverse steps).
The horizon policy (`ReplanConfig.horizon`) says where each replan puts the goal: "pinned"
keeps the planner's trained length and pins the goal at the knot of the episode's end (the
knots after it are free, unexecuted and unjudged); "remaining" shortens the plan to the
episode's end (rounded up to what the U-Net takes), "within" to a plan that ends before it
(rounded down); "arrival" keeps the first plan's arrival time: a replan plans exactly the
steps left to it, at the steps where that is a length the U-Net takes, and otherwise the
current plan goes on (for a planner trained on several lengths); "arrival_rounded" replans at
every period, with the plan length the U-Net takes nearest after that arrival time (so the
arrival moves by less than the U-Net's multiple of knots); "arrival_padded" replans at every
period with exactly the steps left to that arrival, the plan padded to a length the U-Net takes
by holding the goal (for a planner trained on such padded windows, `goal_knots="padded"`);
"fixed" puts the goal a whole horizon ahead at every replan.
An episode whose formula progression has decided (`true` or `false`) is replanned unguided: its
plan only heads for the goal. All episodes are planned
together; one simulator is reused, set to each episode's state in turn (a point mass's state
is its position and velocity, so this continues the episode exactly).
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import torch
from tqdm import tqdm

from ..data.windows import padded_length
from ..envs.control import rollout
from ..ltl import Formula, check, progress, verdict
from .configs import ReplanConfig
from .maze_planning import upsample_plans
from .planner import GuideFactory, Planner, Selection


@dataclass
class ReplanEpisodes:
    """Executed episodes: states (B, T+1, 4), labels (B, T+1, P) and rewards (B, T); the
    formula left at the end of each; `satisfied` (B,) the exact verdict of the given formula
    on the whole executed trace; `decided` (B,) the step at which progression decided it (-1:
    never); replans per episode, denoiser evaluations per episode and planning seconds."""
    states: np.ndarray
    labels: np.ndarray
    rewards: np.ndarray
    remaining: list[Formula]
    satisfied: np.ndarray
    decided: np.ndarray
    replans: int
    evaluations: float
    seconds: float
    first_plans: np.ndarray


class EvaluationCounter:
    """Counts the rows the denoiser networks of `planners` see (forward hooks; a network shared
    by several planners counts once)."""

    def __init__(self, *planners: Planner) -> None:
        self.rows = 0
        models = {id(p.diffusion.model): p.diffusion.model for p in planners}
        self._hooks = [model.register_forward_hook(self._count) for model in models.values()]

    def _count(self, module, args, output) -> None:
        self.rows += int(args[0].shape[0])

    def close(self) -> None:
        for hook in self._hooks:
            hook.remove()


def shifted(plans: np.ndarray, knots: int) -> np.ndarray:
    """(B, H, 4) plans with their first `knots` knots dropped and the last knot repeated at
    the end (the rest of each plan, as long as before)."""
    if knots <= 0:
        return plans
    rest = plans[:, min(knots, plans.shape[1] - 1):]
    pad = np.repeat(rest[:, -1:], plans.shape[1] - rest.shape[1], axis=1)
    return np.concatenate([rest, pad], axis=1)


def remaining_knots(steps: int, stride: int, full: int, multiple: int, *, up: bool = True) -> int:
    """Knots covering `steps` more environment steps, rounded up (`up`; down: knots whose
    plan ends within them) to a multiple of `multiple` (at least two multiples), at most `full`."""
    if up:
        return padded_length(min(full, -(-steps // stride) + 1), multiple, full)
    return min(full, max(2 * multiple, (steps // stride + 1) // multiple * multiple))


def replan_episodes(planner: Planner, starts: np.ndarray, formulas: Sequence[Formula],
                    guides: Callable[[Planner, list[Formula]], GuideFactory | None], config: ReplanConfig = ReplanConfig(),
                    *, seed: int, steps: int | None = None, progress_bar: bool = False,
                    selects: Callable[[Planner, list[Formula]], Selection | None] | None = None,
                    first_planner: Planner | None = None) -> ReplanEpisodes:
    """Execute one episode per start (B, 4) and formula, replanning every `config.period`
    steps with the progressed formulas; `guides(planner, formulas)` makes the guide factory of a
    list of per-row formulas for the planner of that replan (None: unguided), `selects` likewise
    its `Planner.plan` selection among several candidates (None: one plan). `steps`: the episode
    length (default the maze's). `first_planner`: plans the first plan instead of `planner`
    (same horizon), which then makes only the replans."""
    selects = selects or (lambda now, fs: None)

    def replan_selects(now: Planner, fs: list[Formula]) -> Selection | None:
        chosen = selects(now, fs)
        return chosen if chosen is None or not config.candidates else dataclasses.replace(chosen, candidates=config.candidates)
    maze, stride = planner.maze, planner.stride
    if config.period % stride:
        raise ValueError(f"replan period {config.period} is not a multiple of the planner's stride {stride}")
    total = steps or maze.max_episode_steps
    props = list(maze.regions)
    left = list(formulas)
    decided = np.full(len(starts), -1)
    depth = max(0, min(planner.diffusion.n_diffusion_steps - 1,
                       round(config.warm_depth * planner.diffusion.n_diffusion_steps) - 1))
    first_planner = first_planner or planner
    if (first_planner.knots, first_planner.stride) != (planner.knots, stride):
        raise ValueError(f"the first planner plans {first_planner.knots} knots at stride {first_planner.stride}, "
                         f"the replanning planner {planner.knots} at stride {stride}")
    counter, seconds, replans = EvaluationCounter(planner, first_planner), 0.0, 0
    tic = time.perf_counter()
    now = _horizon(first_planner, config.horizon, total, 0)
    plans = now.plan(starts, guides(now, left), seed=seed, select=selects(now, left))
    seconds += time.perf_counter() - tic
    first_plans = plans
    states, rewards = [np.asarray(starts, dtype=float)], []
    env = maze.env()
    try:
        t = 0
        bar = tqdm(total=total, desc="closed loop", disable=not progress_bar)
        while t < total:
            n = min(config.period, total - t)
            executed = upsample_plans(plans[:, : now.goal_index + 1], stride)
            segment, reward = _execute(env, maze, executed, states[-1], n)
            states += list(segment.transpose(1, 0, 2))
            rewards += list(reward.T)
            labels = maze.label(torch.as_tensor(np.stack(states[t:t + n], 1)[..., :2])).numpy() > 0
            left = progress(left, labels, props)
            newly = np.array([verdict(f) is not None for f in left]) & (decided < 0)
            decided[newly] = t + n
            t += n
            bar.update(n)
            if t >= total:
                break
            tic = time.perf_counter()
            upcoming = _horizon(planner, config.horizon, total, t)
            if upcoming is None:  # no plan length fits the arrival time: go on with the current plan
                plans = shifted(plans, n // stride)
                continue
            now = upcoming
            init = shifted(plans, n // stride)[:, :now.knots]
            init = np.concatenate([init, np.repeat(init[:, -1:], now.knots - init.shape[1], 1)], 1)
            init[:, 0] = states[-1]
            plans = _replan(now, states[-1], left, guides, replan_selects, seed=seed + 1 + replans,
                            init=None if config.warm_depth >= 1.0 else init, init_step=depth,
                            kept=init if config.decided == "keep" else None)
            seconds += time.perf_counter() - tic
            replans += 1
        bar.close()
    finally:
        env.close()
        counter.close()
    traj = np.stack(states, 1)
    labels = maze.label(torch.as_tensor(traj[..., :2])).numpy()
    return ReplanEpisodes(traj, labels, np.stack(rewards, 1), left, check(list(formulas), labels > 0, props),
                          decided, replans, counter.rows / len(starts), seconds / len(starts), first_plans)


def _horizon(planner: Planner, policy: str, total: int, t: int) -> Planner | None:
    """The planner of a replan at step `t` of a `total`-step episode under a horizon policy
    (None: "arrival" has no plan length that arrives on time; the current plan goes on)."""
    if policy == "fixed":
        return planner
    if policy == "arrival":
        steps = _to_arrival(planner, t)
        knots = steps // planner.stride + 1
        fits = steps >= 0 and knots % planner.knot_multiple == 0 and knots >= 2 * planner.knot_multiple
        return planner.with_knots(knots) if fits else None
    if policy == "arrival_rounded":
        return _rounded_arrival(planner, total, t)
    if policy == "arrival_padded":
        knots = _to_arrival(planner, t) // planner.stride + 1
        if knots < 2:  # at or past the arrival: the plan holds the goal
            return None
        length = padded_length(knots, planner.knot_multiple, planner.knots)
        padded = planner.with_knots(length)
        return padded if knots == length else padded.with_goal_at(knots - 1, hold=True)
    if policy in ("remaining", "within"):
        return planner.with_knots(remaining_knots(total - t, planner.stride, planner.knots, planner.knot_multiple,
                                                  up=policy == "remaining"))
    return planner.with_goal_at(min(planner.knots - 1, max(1, -(-(total - t) // planner.stride))))


def _to_arrival(planner: Planner, t: int) -> int:
    """Environment steps from step `t` to the first plan's arrival (negative past it)."""
    return (planner.knots - 1) * planner.stride - t


def _rounded_arrival(planner: Planner, total: int, t: int) -> Planner | None:
    """"arrival_rounded": the plan length nearest after the first plan's arrival that the U-Net
    takes (before it if that would pass the episode's end); None once past the arrival or
    where even the shortest plan would end after the episode."""
    steps = _to_arrival(planner, t)
    if steps <= 0:
        return None
    m, need = planner.knot_multiple, steps // planner.stride + 1
    for knots in (-(-need // m) * m, need // m * m):
        knots = min(planner.knots, knots)
        if knots >= 2 * m and t + (knots - 1) * planner.stride <= total:
            return planner.with_knots(knots)
    return None


def _replan(planner: Planner, states: np.ndarray, formulas: list[Formula], guides, selects, *, seed: int,
            init: np.ndarray | None, init_step: int, kept: np.ndarray | None = None) -> np.ndarray:
    """New plans from `states`: the episodes whose formula is still open guided by it (and
    selected among candidates by `selects`), the decided ones unguided (they only head for the
    goal), or, given `kept` (the current plans from `states`), going on with those."""
    open_rows = np.array([verdict(f) is None for f in formulas])
    plans = np.zeros((len(states), planner.knots, 4))
    if kept is not None:
        plans[~open_rows] = kept[~open_rows]
    for rows, guided in ((np.flatnonzero(open_rows), True), (np.flatnonzero(~open_rows) if kept is None else [], False)):
        if len(rows):
            chosen = [formulas[i] for i in rows]
            plans[rows] = planner.plan(states[rows], guides(planner, chosen) if guided else None,
                                       seed=seed, init=None if init is None else init[rows],
                                       init_step=None if init is None else init_step,
                                       select=selects(planner, chosen) if guided else None)
    return plans


def _execute(env, maze, raw_plans: np.ndarray, states: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Each episode's C1 tracking (`control.rollout`) of its raw-step plan for `n` steps from
    its state: states (B, n, 4) after each step and rewards (B, n)."""
    runs = []
    for b, (plan, state) in enumerate(zip(raw_plans, states)):
        plan = plan.copy()
        plan[0] = state  # start exactly where the episode is (the plan's first knot is its pinned copy)
        runs.append(rollout(maze, plan, "C1", seed=b, steps=n, env=env))
    return np.stack([r.states[1:] for r in runs]), np.stack([r.rewards for r in runs])


__all__ = ["EvaluationCounter", "ReplanConfig", "ReplanEpisodes", "remaining_knots", "replan_episodes", "shifted"]

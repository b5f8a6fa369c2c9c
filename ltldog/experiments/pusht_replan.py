"""Closed-loop LTL execution on PushT: replan with the formula that remains (this project's, not the paper's).

The H192 task plans once and executes its 191 actions open loop (Table IV). `progressed_episodes`
replans every `period` executed actions from the state reached, with each episode's formula
progressed by the agent positions it has executed (`ltldog.ltl.progress`): the guide of a replan
sees only what the rest of the episode must satisfy, and reads only the part of the planned
window that the episode will still execute. An episode whose formula progression has decided
(`true` or `false`) is replanned unguided. A replan is warm-started from the rest of the previous
plan, re-noised to `warm_depth` of the diffusion steps (so it takes about that fraction of the
reverse steps). The H16 task already replans every 8 actions; run through here, its guide sees
the progressed formula. The same runner serves both tasks; verdicts are the exact checker's on
the whole executed trace, as for the open-loop columns.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import torch
from tqdm import tqdm

from ..envs import pusht
from ..envs.pusht_batch import BatchWorld
from ..guidance import Guide
from ..ltl import Formula, progress, verdict
from .pusht_policy import DiffusionPolicy, reward, start_snapshots, world_states
from .replan import EvaluationCounter, shifted

PROPS = tuple(pusht.REGIONS)
# guides(formulas, window) -> the guide of a batch whose row b plans for formulas[b], reading
# the planned actions window (a slice of the horizon) that the episodes will still execute
GuideFactory = Callable[[list[Formula], slice], Guide]


@dataclass(frozen=True)
class PushTReplan:
    """Replanning with formula progression: `period` actions executed between replans;
    `warm_depth` the fraction of the diffusion steps a replan re-noises the rest of the previous
    plan to (1.0: every replan from pure noise)."""
    period: int = 48
    warm_depth: float = 0.5

    def __post_init__(self) -> None:
        if self.period < 1 or not 0.0 < self.warm_depth <= 1.0:
            raise ValueError(f"PushTReplan needs period >= 1 and 0 < warm_depth <= 1, got {self}")


def progressed_episodes(policy: DiffusionPolicy, seeds: Sequence[int], formulas: Sequence[Formula],
                        guides: GuideFactory, config: PushTReplan = PushTReplan(), *, seed: int = 0,
                        progress_bar: bool = False) -> dict[str, np.ndarray]:
    """One episode per start `seeds[b]` and formula `formulas[b]`, all stepped together, replanned
    every `config.period` actions with the progressed formulas; the keys of `run_episodes` plus
    "decided" (the step progression decided each formula, -1: never), "remaining" (each formula
    progressed through the whole episode), "evaluations" (denoiser rows per episode) and "replans"."""
    task = policy.task
    if len(formulas) != len(seeds):
        raise ValueError(f"{len(formulas)} formulas for {len(seeds)} starts")
    if config.period > task.horizon - task.n_obs_steps + 1:
        raise ValueError(f"replan period {config.period} is longer than a plan's {task.horizon - task.n_obs_steps + 1} "
                         "executable actions")
    n_steps = policy.diffusion.n_diffusion_steps
    depth = max(0, min(n_steps - 1, round(config.warm_depth * n_steps) - 1))
    world = BatchWorld(len(seeds))
    world.load(start_snapshots(seeds))
    gen = torch.Generator(device=policy.device).manual_seed(seed)
    left, decided = list(formulas), np.full(len(seeds), -1)
    states, actions, sampling, plans, replans = [world_states(world)], [], 0.0, None, 0
    first = task.n_obs_steps - 1
    counter = EvaluationCounter(policy)
    bar = tqdm(total=task.max_steps, desc="closed loop", disable=not progress_bar)
    try:
        while len(actions) < task.max_steps:
            t = len(actions)
            remaining = task.max_steps - t
            window = slice(first - 1 if first else 0, min(task.horizon, first + remaining))
            init = None if plans is None or config.warm_depth >= 1.0 else shifted(plans, config.period)
            tic = time.perf_counter()
            plans = _plan(policy, _history(states, task.n_obs_steps), left, guides, window, gen, init, depth)
            sampling += time.perf_counter() - tic
            replans += 1
            n = min(config.period, remaining)
            for target in plans[:, first:first + n].transpose(1, 0, 2):
                actions.append(world.step(target))
                states.append(world_states(world))
            seen = np.stack(states[t:t + n], 1)[..., :2]
            left = progress(left, pusht.label(torch.as_tensor(seen, dtype=torch.float64)).numpy() > 0, PROPS)
            newly = np.array([verdict(f) is not None for f in left]) & (decided < 0)
            decided[newly] = t + n
            bar.update(n)
    finally:
        bar.close()
        counter.close()
    traj = np.stack(states, 1)
    score = reward(traj).max(axis=1)
    n = len(seeds)
    return {"score": score, "success": score >= 1.0, "states": traj, "actions": np.stack(actions, 1),
            "seconds_sampling": np.full(n, sampling / n), "decided": decided,
            "remaining": np.array(left, dtype=object),
            "evaluations": np.full(n, counter.rows / n), "replans": np.full(n, replans - 1)}


def _history(states: list[np.ndarray], n_obs: int) -> np.ndarray:
    """Observation histories (n, n_obs, 20) of the last `n_obs` states (the first repeated at the start)."""
    recent = np.stack(states[-n_obs:])
    recent = np.concatenate([np.repeat(recent[:1], n_obs - len(recent), 0), recent])
    return pusht.lowdim_obs(recent.transpose(1, 0, 2))


def _plan(policy: DiffusionPolicy, history: np.ndarray, formulas: list[Formula], guides: GuideFactory,
          window: slice, gen: torch.Generator, init: np.ndarray | None, depth: int) -> np.ndarray:
    """Plans (n, horizon, 2): rows whose formula is still open guided by it, decided ones unguided."""
    open_rows = np.array([verdict(f) is None for f in formulas])
    plans = np.zeros((len(history), policy.task.horizon, 2))
    for rows, guided in ((np.flatnonzero(open_rows), True), (np.flatnonzero(~open_rows), False)):
        if len(rows):
            guide = guides([formulas[i] for i in rows], window) if guided else None
            plans[rows] = policy.act(history[rows], guide, generator=gen,
                                     init=None if init is None else init[rows], init_step=None if init is None else depth)
    return plans


__all__ = ["GuideFactory", "PushTReplan", "progressed_episodes"]

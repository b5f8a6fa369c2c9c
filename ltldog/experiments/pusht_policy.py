"""Diffusion Policy on PushT: the policy seam and the batched closed-loop / open-loop runner.

`DiffusionPolicy.act(history)` samples action sequences (B, horizon, 2) in pixels for a batch
of observation histories (B, n_obs_steps, 20) through the one reverse loop (guides plug in as
for Diffuser: the sequence is the agent's targets, so a formula over agent positions reads it
directly). `run_episodes(policy, seeds, task)` steps every episode together in the batch world
(`ltldog.envs.pusht_batch.BatchWorld`) from the authors' test starts (`initial_state(seed,
"ltl")`): closed loop, it replans every `n_action_steps` (receding horizon, the authors' H16);
open loop, it executes one plan's `horizon - n_obs_steps + 1` actions (H192). The score is
the authors': the episode's highest reward, reward = clip(coverage / 0.95, 0, 1).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import torch
from tqdm import tqdm

from ..data.pusht_windows import PUSHT_FIELDS
from ..data.windows import Normalizer
from ..envs import pusht
from ..envs.pusht_batch import BatchWorld
from ..guidance import Guide, sample
from ..models.diffusion import GaussianDiffusion


@dataclass(frozen=True)
class PushTTask:
    """How a policy is run: `horizon` actions per plan conditioned on `n_obs_steps`
    observations; closed loop executes `n_action_steps` per replan up to `max_steps`."""
    horizon: int = 16
    n_obs_steps: int = 2
    n_action_steps: int = 8
    closed_loop: bool = True
    max_steps: int = 300

    @property
    def executed(self) -> int:
        """Actions executed per plan."""
        return self.n_action_steps if self.closed_loop else self.horizon - self.n_obs_steps + 1


H16 = PushTTask(16, 2, 8, True, 300)  # the avoidance table's (Table II)
H192 = PushTTask(192, 2, 191, False, 191)  # the temporal table's (Table IV): one open-loop plan


@dataclass
class DiffusionPolicy:
    diffusion: GaussianDiffusion
    normalizer: Normalizer
    task: PushTTask
    sampling_steps: int | None = None
    device: str | torch.device = "cpu"

    def __post_init__(self) -> None:
        self.diffusion = self.diffusion.to(self.device).eval()

    def act(self, history: np.ndarray, guide: Guide | None = None, *, generator: torch.Generator) -> np.ndarray:
        """Action sequences (B, horizon, 2) in pixels for observation histories (B, n_obs_steps, 20)."""
        obs = self.normalizer["observation"]
        condition = torch.tensor(obs.normalize(np.asarray(history, dtype=float)), dtype=torch.float32)
        condition = condition.reshape(len(history), -1).to(self.device)
        x = sample(self.diffusion.bound(condition), {}, guide, sampling_steps=self.sampling_steps,
                   generator=generator, batch=len(history))
        return self.normalizer["action"].unnormalize(x.detach().cpu().numpy().astype(np.float64))


def start_snapshots(seeds: Sequence[int]) -> np.ndarray:
    """Snapshots (n, 10) at rest of the authors' test starts (`initial_state(seed, "ltl")`)."""
    states = np.stack([pusht.initial_state(int(s), "ltl") for s in seeds])
    snaps = np.zeros((len(states), 10))
    snaps[:, 0:2], snaps[:, 4:7] = states[:, 0:2], states[:, 2:5]
    return snaps


def world_states(world: BatchWorld) -> np.ndarray:
    """(n, 5) [agent xy, block xy, angle] of every copy."""
    return np.concatenate([world.agent_xy, world.block_poses()], axis=1)


def reward(states: np.ndarray) -> np.ndarray:
    """gym-pusht's reward of states (..., 5): clip(coverage / 0.95, 0, 1)."""
    return np.clip(pusht.coverage(pusht.block_pose(states)) / pusht.SUCCESS_COVERAGE, 0.0, 1.0)


def run_episodes(policy: DiffusionPolicy, seeds: Sequence[int], *, seed: int = 0,
                 guide: Callable[[int], Guide | None] | None = None, progress: bool = False) -> dict[str, np.ndarray]:
    """Every episode of `seeds` stepped together; {"score", "success", "states" (n, T + 1, 5),
    "actions" (n, T, 2), "seconds_sampling" (per episode)}. `guide(replan)` gives each
    replan's guide. Deterministic for a `seed`."""
    task = policy.task
    world = BatchWorld(len(seeds))
    world.load(start_snapshots(seeds))
    gen = torch.Generator(device=policy.device).manual_seed(seed)
    states, actions, sampling = [world_states(world)], [], 0.0
    n_plans = -(-task.max_steps // task.executed)
    for k in tqdm(range(n_plans), desc="episodes", disable=not progress):
        recent = np.stack(states[-task.n_obs_steps:])  # (<= n_obs, n, 5)
        recent = np.concatenate([np.repeat(recent[:1], task.n_obs_steps - len(recent), 0), recent])
        history = pusht.lowdim_obs(recent.transpose(1, 0, 2))  # (n, n_obs, 20)
        tic = time.perf_counter()
        plan = policy.act(history, None if guide is None else guide(k), generator=gen)
        sampling += time.perf_counter() - tic
        first = task.n_obs_steps - 1
        for target in plan[:, first:first + task.executed].transpose(1, 0, 2):
            if len(actions) == task.max_steps:
                break
            actions.append(world.step(target))
            states.append(world_states(world))
    states_arr = np.stack(states, 1)
    score = reward(states_arr).max(axis=1)
    return {"score": score, "success": score >= 1.0, "states": states_arr, "actions": np.stack(actions, 1),
            "seconds_sampling": np.full(len(seeds), sampling / len(seeds))}


__all__ = ["H16", "H192", "PUSHT_FIELDS", "DiffusionPolicy", "PushTTask", "reward", "run_episodes",
           "start_snapshots", "world_states"]

"""Diffusion Policy on PushT: the cached policy, its seam and the batched closed / open-loop runner.

`ensure_policy(profile, "h16")` loads the profile's policy for a task from the artifact
cache, else restores its shipped 16-bit weights (`ltldog/weights/`, `make pusht-policies`),
else trains it (resumably, with the one training loop; a longer run of the same config goes
on from a shorter one's checkpoint).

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
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import torch
from tqdm import tqdm

from .. import __version__
from ..data.pusht import demo_path, load_demos
from ..data.pusht_windows import ACTION_DIM, OBS_DIM, PUSHT_FIELDS, PolicyWindows
from ..data.windows import Normalizer
from ..envs import pusht
from ..envs.pusht_batch import BatchWorld
from ..guidance import Guide, best_of, sample
from ..integrity import digest, usable, verified_file
from ..models.conditional_unet import ConditionalUnet1D
from ..models.diffusion import GaussianDiffusion
from ..models.loading import load_weights
from ..paths import artifacts
from . import seeds, shipped
from .artifacts import build_lock, load_checkpoint
from .configs import PolicyConfig, artifact_identity, config_hash, for_maze
from .profiles import Profile
from .train import seeded, train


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
    """A trained policy for `task`; `training` is its training record as stored with it
    ({"losses", "held_out_losses", "steps_per_second"}; empty for a policy built by hand);
    `identity` its cache identity (None for one built by hand: its rollouts are not cached)."""
    diffusion: GaussianDiffusion
    normalizer: Normalizer
    task: PushTTask
    sampling_steps: int | None = None
    device: str | torch.device = "cpu"
    training: dict = field(default_factory=dict)
    identity: dict | None = None

    def __post_init__(self) -> None:
        self.diffusion = self.diffusion.to(self.device).eval()

    def condition(self, history: np.ndarray) -> torch.Tensor:
        """The network's observation condition (B, n_obs_steps * 20) of histories (B, n_obs_steps, 20)."""
        obs = torch.tensor(self.normalizer["observation"].normalize(np.asarray(history, dtype=float)),
                           dtype=torch.float32)
        return obs.reshape(len(history), -1).to(self.device)

    def act(self, history: np.ndarray, guide: Guide | None = None, *, generator: torch.Generator,
            init: np.ndarray | None = None, init_step: int | None = None) -> np.ndarray:
        """Action sequences (B, horizon, 2) in pixels for observation histories (B, n_obs_steps, 20);
        a warm start from action sequences `init` (B, horizon, 2) in pixels re-noised to
        diffusion step `init_step` (`guidance.sample`)."""
        action = self.normalizer["action"]
        condition = self.condition(history)
        start = None if init is None else torch.tensor(action.normalize(np.asarray(init, dtype=float)),
                                                       dtype=torch.float32)
        x = sample(self.diffusion.bound(condition), {}, guide, sampling_steps=self.sampling_steps,
                   generator=generator, batch=len(history), init=start, init_step=init_step)
        return action.unnormalize(x.detach().cpu().numpy().astype(np.float64))


TASKS = {"h16": H16, "h192": H192}


def build_policy_diffusion(config: PolicyConfig, task: PushTTask) -> GaussianDiffusion:
    """The untrained Diffusion Policy of a resolved policy config for `task`."""
    net = ConditionalUnet1D(action_dim=ACTION_DIM, global_cond_dim=task.n_obs_steps * OBS_DIM,
                            down_dims=tuple(config.down_dims), kernel=config.kernel, n_groups=config.n_groups,
                            step_embed_dim=config.step_embed_dim)
    return GaussianDiffusion(net, knots=task.horizon, observation_dim=0, action_dim=ACTION_DIM,
                             n_diffusion_steps=config.n_diffusion_steps, prediction="epsilon")


def policy_loss(diffusion: GaussianDiffusion, batch, generator) -> torch.Tensor:
    """The denoising loss of a batch (actions, observation condition) of `PolicyWindows`."""
    actions, condition = batch
    return diffusion.bound(condition).loss(actions, {}, generator=generator)


def policy_batches(windows: PolicyWindows, index: np.ndarray):
    """`draw` for `train.train`: random windows among `index`."""
    index = np.asarray(index)
    return lambda rng, size: windows.batch(index[rng.integers(len(index), size=size)])


def policy_folder(profile: Profile, task_name: str, seed: int = 0, demos: str | None = None):
    """(cache folder, identity) of the profile's Diffusion Policy for task "h16" or "h192"
    trained on the demonstrations `demos` (a set's name or a path; default: the profile's
    `policy.demos`, per task where a dict)."""
    if task_name not in TASKS:
        raise ValueError(f"unknown PushT task {task_name!r}; known: {sorted(TASKS)}")
    path = demo_path(demos or for_maze(profile.policy, task_name).demos)
    identity = artifact_identity("diffusion-policy", task=TASKS[task_name], demos=digest(path)["sha256"],
                                 policy=for_maze(profile.policy, task_name),
                                 train=for_maze(profile.policy_train, task_name), seed=seed)
    return artifacts() / "models" / f"dp-{task_name}-{config_hash(identity)}", identity


def ensure_policy(profile: Profile, task_name: str, seed: int = 0, *, demos: str | None = None,
                  device: str | torch.device = "cpu", progress: bool = True) -> DiffusionPolicy:
    """The profile's trained Diffusion Policy for `task_name`: restored from the shipped weights
    when their key matches (`shipped`), else trained if missing: resumably, and going on from a
    shorter shelved or shipped training of the same config where there is one (`shipped.warm_weights`)."""
    folder, identity = policy_folder(profile, task_name, seed, demos)
    task, config = TASKS[task_name], for_maze(profile.policy, task_name)
    final = folder / "model.pt"
    with build_lock(folder):
        if not usable(final) and not (shipped.enabled() and shipped.restore(folder)):
            windows = PolicyWindows(load_demos(demos or config.demos), task.horizon, task.n_obs_steps,
                                    task.n_action_steps, first_starts=config.first_starts)
            train_index, held_out = windows.split()
            diffusion = seeded(seeds.stream(seed, "init", "policy", task_name), lambda: build_policy_diffusion(config, task))
            tc, meta = for_maze(profile.policy_train, task_name), {"model": identity}
            train_seed = seeds.stream(seed, "train", "policy", task_name)
            extend, warm, warm_from = shipped.continuation(folder, tc, train_seed, meta, identity)
            state = train(diffusion, policy_batches(windows, train_index), policy_loss, tc, folder / "train.pt",
                          seed=train_seed, meta=meta, held_out=policy_batches(windows, held_out), progress=progress,
                          extend=extend, warm_from=warm_from)
            with verified_file(final) as tmp:
                torch.save({"config": identity, "ema": state["ema"], "losses": state["losses"],
                            "warm_start": None if warm is None else warm.name,
                            "held_out_losses": state["held_out_losses"], "normalizer": windows.normalizer.state_dict(),
                            "version": __version__, "steps_per_second": state["steps_per_second"]}, tmp)
        saved = load_checkpoint(final, identity)
    diffusion = build_policy_diffusion(config, task)
    load_weights(diffusion, saved["ema"])
    return DiffusionPolicy(diffusion, Normalizer.from_state_dict(saved["normalizer"]), task,
                           sampling_steps=config.sampling_steps, device=device, identity=identity,
                           training={k: saved[k] for k in ("losses", "held_out_losses", "steps_per_second")})


def start_snapshots(seeds: Sequence[int]) -> np.ndarray:
    """Snapshots (n, 10) at rest of the authors' test starts (`initial_state(seed, "ltl")`)."""
    return pusht.at_rest(np.stack([pusht.initial_state(int(s), "ltl") for s in seeds]))


def world_states(world: BatchWorld) -> np.ndarray:
    """(n, 5) [agent xy, block xy, angle] of every copy."""
    return np.concatenate([world.agent_xy, world.block_poses()], axis=1)


def reward(states: np.ndarray) -> np.ndarray:
    """gym-pusht's reward of states (..., 5): clip(coverage / 0.95, 0, 1)."""
    return np.clip(pusht.coverage(pusht.block_pose(states)) / pusht.SUCCESS_COVERAGE, 0.0, 1.0)


@dataclass(frozen=True)
class PlanSelection:
    """Plan `candidates` action sequences per episode in one batch (rows of an episode adjacent)
    and execute the one `score(histories, plans)` rates highest ((m, n_obs, 20) and (m, horizon, 2)
    pixels -> (m,)); the replan's guide then plans for `candidates` rows per episode."""
    candidates: int
    score: Callable[[np.ndarray, np.ndarray], np.ndarray]

    def __post_init__(self) -> None:
        if self.candidates < 1:
            raise ValueError(f"PlanSelection: candidates must be >= 1, got {self.candidates}")

    def act(self, policy: DiffusionPolicy, history: np.ndarray, guide: Guide | None,
            generator: torch.Generator) -> np.ndarray:
        """Each episode's best-scored of its candidates (n, horizon, 2)."""
        k = self.candidates
        histories = np.repeat(history, k, axis=0)
        plans = policy.act(histories, guide, generator=generator)
        return best_of(plans, self.score(histories, plans), k)


def run_episodes(policy: DiffusionPolicy, seeds: Sequence[int], *, seed: int = 0,
                 guide: Callable[[int], Guide | None] | None = None, progress: bool = False,
                 select: PlanSelection | None = None) -> dict[str, np.ndarray]:
    """Every episode of `seeds` stepped together; {"score", "success", "states" (n, T + 1, 5),
    "actions" (n, T, 2), "seconds_sampling" (per episode)}. `guide(replan)` gives each
    replan's guide; `select` plans several candidates per replan and executes the best.
    Deterministic for a `seed`."""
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
        step_guide = None if guide is None else guide(k)
        plan = (policy.act(history, step_guide, generator=gen) if select is None
                else select.act(policy, history, step_guide, gen))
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


EPISODE_KEYS = ("score", "success", "states", "actions", "seconds_sampling")


def cached_episodes(policy: DiffusionPolicy, seeds: Sequence[int], *, seed: int = 0,
                    progress: bool = False) -> dict[str, np.ndarray]:
    """`run_episodes` of an unguided cached policy, stored under `<artifacts>/rollouts` by the
    policy's identity, its sampling steps, the starts and the seed (the runner is
    deterministic for these), so a notebook rerun steps no episode again. `seconds_sampling`
    is that of the run that made the file."""
    if policy.identity is None:
        raise ValueError("cached_episodes: the policy has no cache identity (build it with ensure_policy)")
    key = config_hash({"policy": policy.identity, "sampling_steps": policy.sampling_steps,
                       "starts": [int(s) for s in seeds], "seed": seed})
    return cached_arrays(artifacts() / "rollouts" / f"pusht-{key}.npz", EPISODE_KEYS,
                         lambda: run_episodes(policy, seeds, seed=seed, progress=progress))


def cached_arrays(path, keys: Sequence[str], make: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The arrays `keys` of `make()` (stepped episodes), stored at `path` (.npz, written whole)
    the first time and read from it after."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with build_lock(path):
        if not usable(path, then="stepping the episodes again"):
            run = make()
            with verified_file(path) as tmp:
                with open(tmp, "wb") as fh:
                    np.savez(fh, **{k: run[k] for k in keys})
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in keys}


__all__ = ["H16", "H192", "PUSHT_FIELDS", "TASKS", "DiffusionPolicy", "PlanSelection", "PushTTask", "build_policy_diffusion",
           "cached_arrays", "cached_episodes", "ensure_policy", "policy_folder", "policy_loss", "reward", "run_episodes", "start_snapshots", "world_states"]

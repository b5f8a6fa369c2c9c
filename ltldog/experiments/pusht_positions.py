"""A learned model of where the agent will be, for LTLDoG-R on PushT with the formula read exactly
(the project's variant `ltldog_r_positions`).

LTLDoG-R's value model learns a formula's value as one number from the formula's graph, and on
Table IV it does not carry to formulas it never saw (docs/pusht-ltl.md). This model learns only
the part a formula does not decide: the executed agent positions of a window (the states the
formula is checked on, as LTLDoG-R's targets) from its noisy planned actions, the diffusion step
and the observations: Diffusion Policy's conditional U-Net, its output the window's positions
normalised as the actions. The guide then reads any formula exactly (the soft LTLf evaluator on
the regions' labels of the predicted positions), in LTLDoG-R's gradient form on the noisy
actions: the value model is a regressor of the noisy trajectory, the formula enters through its
semantics, so a held-out formula is no further from training than a training one.
`ensure_pusht_positions(spec)` trains (resumably) or loads it; `position_guide` guides with it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from .. import __version__
from ..data.pusht import demo_path
from ..data.pusht_windows import ACTION_DIM, OBS_DIM
from ..envs import pusht
from ..guidance import Guide
from ..integrity import digest, usable, verified_file
from ..ltl import Formula, evaluate
from ..models.conditional_unet import ConditionalUnet1D
from ..models.diffusion import GaussianDiffusion, q_sample, register_forward_schedule
from ..models.loading import load_weights
from ..paths import artifacts
from . import seeds
from .artifacts import build_lock, load_checkpoint
from .configs import LearnedGuidanceConfig, TrainConfig, artifact_identity, config_hash, for_maze
from .profiles import Profile
from .pusht_policy import TASKS
from .pusht_value import BoundRegressorGuide, demo_windows
from .train import seeded, shorter_run, sibling_runs, train

PROPS = tuple(pusht.REGIONS)


@dataclass(frozen=True)
class PushTPositionSpec:
    """Everything a position model is a function of (its cache key hashes it)."""
    task: str
    demos_sha256: str
    windows: int
    down_dims: tuple[int, ...]
    step_embed_dim: int
    n_diffusion_steps: int
    train: TrainConfig
    seed: int
    demos: str = field(default="", metadata={"key": False})


def pusht_position_spec(profile: Profile, task_name: str, seed: int = 0) -> PushTPositionSpec:
    """The position model the profile trains for `task_name`: the policy's network and noise
    schedule over the demonstrations its policy trains on, `profile.policy_positions_train`."""
    policy = for_maze(profile.policy, task_name)
    return PushTPositionSpec(task_name, digest(demo_path(policy.demos))["sha256"], profile.value.windows,
                             tuple(policy.down_dims), policy.step_embed_dim, policy.n_diffusion_steps,
                             for_maze(profile.policy_positions_train, task_name), seed, demos=str(policy.demos))


class PushTPositionModel(nn.Module):
    """A conditional U-Net from noisy action windows to the window's executed agent positions
    (normalised as the actions)."""

    def __init__(self, net: ConditionalUnet1D, n_diffusion_steps: int) -> None:
        super().__init__()
        self.net, self.n_diffusion_steps = net, n_diffusion_steps
        register_forward_schedule(self, n_diffusion_steps)

    def forward(self, x_t: torch.Tensor, t: torch.Tensor, condition: torch.Tensor) -> torch.Tensor:
        """x_t (B, H, 2) noisy normalised actions, t (B,), condition (B, n_obs * 20) -> (B, H, 2)."""
        return self.net(x_t, t, condition)

    def loss(self, batch, generator=None) -> torch.Tensor:
        actions, condition, positions = batch
        t = torch.randint(0, self.n_diffusion_steps, (actions.shape[0],), generator=generator)
        x_t = q_sample(actions, t, torch.randn(actions.shape, generator=generator), self.sqrt_alphas_cumprod,
                       self.sqrt_one_minus_alphas_cumprod)
        return F.mse_loss(self(x_t, t, condition), positions)


def build_pusht_positions(spec: PushTPositionSpec) -> PushTPositionModel:
    net = ConditionalUnet1D(action_dim=ACTION_DIM, global_cond_dim=TASKS[spec.task].n_obs_steps * OBS_DIM,
                            down_dims=spec.down_dims, step_embed_dim=spec.step_embed_dim)
    return PushTPositionModel(net, spec.n_diffusion_steps)


def pusht_positions_folder(spec: PushTPositionSpec):
    identity = artifact_identity("positions-pusht", spec=spec)
    return artifacts() / "position_models" / f"pusht-{spec.task}-{config_hash(identity)}", identity


def ensure_pusht_positions(spec: PushTPositionSpec, *, progress: bool = True) -> PushTPositionModel:
    """The trained (EMA) position model of `spec`, built through the cache."""
    folder, identity = pusht_positions_folder(spec)
    final = folder / "model.pt"
    model = seeded(seeds.stream(spec.seed, "init", "positions-pusht", spec.task), lambda: build_pusht_positions(spec))
    with build_lock(folder):
        if not usable(final):
            _train(model, spec, identity, folder, progress)
        load_weights(model, load_checkpoint(final, identity)["ema"])
    return model.eval()


def _train(model: PushTPositionModel, spec: PushTPositionSpec, identity: dict, folder, progress: bool) -> None:
    windows, index, held = demo_windows(spec, "position model")
    action = windows.normalizer["action"]

    def batches(pool: np.ndarray):
        def draw(rng: np.random.Generator, size: int):
            chosen = pool[rng.integers(len(pool), size=size)]
            actions, condition = windows.batch(chosen)
            positions = torch.from_numpy(action.normalize(windows.agent_xy(chosen)).astype(np.float32))
            return actions, condition, positions
        return draw

    train_seed, meta = seeds.stream(spec.seed, "train", "positions-pusht", spec.task), {"model": identity}
    extend = shorter_run(sibling_runs(folder), spec.train, train_seed, meta)
    state = train(model, batches(index), lambda m, batch, gen: m.loss(batch, gen), spec.train, folder / "train.pt",
                  seed=train_seed, meta=meta, held_out=batches(held), progress=progress, extend=extend)
    with verified_file(folder / "model.pt") as tmp:
        torch.save({"config": identity, "ema": state["ema"], "losses": state["losses"],
                    "held_out_losses": state["held_out_losses"], "steps_per_second": state["steps_per_second"],
                    "version": __version__}, tmp)


@dataclass
class PositionValueGuide(BoundRegressorGuide):
    """LTLDoG-R's gradient form (`BoundRegressorGuide`) on the exact soft value of each row's formula over
    the regions' labels of the positions the model predicts from the noisy actions and the bound
    policy's observations."""
    model: PushTPositionModel
    formulas: Sequence[Formula]
    action: object  # the policy's action Normalizer (positions are predicted in its units)
    settings: LearnedGuidanceConfig
    window: slice = field(default_factory=lambda: slice(None))  # the part of the horizon the formula is read over (a replan's rest)
    temperature: float = 1e-3

    def value_fn(self, diffusion: GaussianDiffusion):
        observations = diffusion.model.condition

        def value(x: torch.Tensor, steps: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
            xy = self.action.unnormalize(self.model(x, steps, observations[rows])[:, self.window], clip=False)
            chosen = [self.formulas[i] for i in rows.tolist()]
            return evaluate(chosen, pusht.label(xy), PROPS, temperature=self.temperature)
        return value


def position_guide(model: PushTPositionModel, policy, formulas: Sequence[Formula], settings: LearnedGuidanceConfig,
                   window: slice = slice(None)) -> Guide:
    """The `ltldog_r_positions` guide of a batch whose row b plans for `formulas[b]` over the
    predicted positions in `window` of the horizon (`policy`: the DiffusionPolicy whose normaliser
    the model was trained with)."""
    return PositionValueGuide(model, list(formulas), policy.normalizer["action"], settings, window)


__all__ = ["PositionValueGuide", "PushTPositionModel", "PushTPositionSpec", "build_pusht_positions",
           "ensure_pusht_positions", "position_guide", "pusht_position_spec", "pusht_positions_folder"]

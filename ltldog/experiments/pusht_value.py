"""LTLDoG-R on PushT: the value model over a policy's noisy action windows, its targets, its
training through the cache, and its guide.

Targets (as the authors', reference/official-code.md §6 and §9) are the formula values of a
demonstration window's *agent positions* (the states, not the planned actions), under the
profile's `value.targets` recipe (exact LTLf robustness, near-hard); the network reads the
window's actions noised by the policy's own schedule, its observations and the formula
graph, and regresses the target (MSE). `ensure_pusht_value(profile, "h16", formulas)` trains
(resumably) or loads it; `regressor_guide` guides a policy's replans with it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from .. import __version__
from ..data.pusht import demo_path, load_demos
from ..data.pusht_windows import ACTION_DIM, OBS_DIM, PolicyWindows
from ..envs import pusht
from ..guidance import Guide, PosteriorGuide, RegressorGuide
from ..integrity import digest, usable, verified_file
from ..ltl import Formula, batch_graphs, evaluate, vocabulary
from ..models.diffusion import GaussianDiffusion, q_sample, register_forward_schedule
from ..models.loading import load_weights
from ..models.policy_value import PolicyValueNet
from ..paths import artifacts
from . import seeds
from .artifacts import build_lock, load_checkpoint
from .configs import LearnedGuidanceConfig, TargetRecipe, TrainConfig, artifact_identity, config_hash, for_maze
from .profiles import Profile
from .pusht_policy import TASKS
from .train import seeded, shorter_run, sibling_runs, train
from .value_model import window_subset

PROPS = tuple(pusht.REGIONS)
VALIDATION_WINDOWS = 1024


@dataclass(frozen=True)
class PushTValueSpec:
    """Everything a PushT value model is a function of (its cache key hashes it; `demos`, the
    set's name or path, is read through `demos_sha256`)."""
    task: str
    demos_sha256: str
    formulas: tuple[Formula, ...]
    windows: int
    recipe: TargetRecipe
    down_dims: tuple[int, ...]
    step_embed_dim: int
    n_diffusion_steps: int
    pool: str
    train: TrainConfig
    seed: int
    demos: str = field(default="", metadata={"key": False})
    # what the targets read: "states", the window's executed agent positions (the authors'), or
    # "actions", its planned targets (what guidance moves; the project's variant `ltldog_r_actions`)
    targets_of: str = field(default="states", metadata={"key": "unless_default"})
    # the cache key of guided rollouts whose windows join the demonstrations' ("": none; the
    # project's variant `ltldog_r_guided_data`, `pusht_ltl.guided_rollouts`)
    rollouts: str = field(default="", metadata={"key": "unless_default"})

    def __post_init__(self) -> None:
        if self.targets_of not in ("states", "actions"):
            raise ValueError(f"PushTValueSpec.targets_of must be 'states' or 'actions', got {self.targets_of!r}")


def pusht_value_spec(profile: Profile, task_name: str, formulas: Sequence[Formula], seed: int = 0, *,
                     targets_of: str = "states", rollouts: str = "") -> PushTValueSpec:
    """The value model the profile trains for `task_name` ("h16" or "h192") on `formulas`, over
    the demonstrations its policy for that task trains on (and the rollouts of key `rollouts`),
    its targets read from `targets_of`."""
    policy = for_maze(profile.policy, task_name)
    pool = profile.value.pool if profile.value.pool in ("meanmax", "mean") else "meanmax"
    return PushTValueSpec(task_name, digest(demo_path(policy.demos))["sha256"], tuple(formulas), profile.value.windows,
                          profile.value.targets, tuple(policy.down_dims), policy.step_embed_dim,
                          policy.n_diffusion_steps, pool, for_maze(profile.policy_value_train, task_name), seed,
                          demos=str(policy.demos), targets_of=targets_of, rollouts=rollouts)


class PushTValueModel(nn.Module):
    """A PolicyValueNet reading action windows noised by the policy's schedule."""

    def __init__(self, net: PolicyValueNet, n_diffusion_steps: int) -> None:
        super().__init__()
        self.net, self.n_diffusion_steps = net, n_diffusion_steps
        register_forward_schedule(self, n_diffusion_steps)

    def graphs(self, formulas: Sequence[Formula]):
        return batch_graphs(list(formulas), list(PROPS))

    def loss(self, batch, generator=None) -> torch.Tensor:
        actions, condition, graph, formula, target = batch
        t = torch.randint(0, self.n_diffusion_steps, (actions.shape[0],), generator=generator)
        x_t = q_sample(actions, t, torch.randn(actions.shape, generator=generator), self.sqrt_alphas_cumprod,
                       self.sqrt_one_minus_alphas_cumprod)
        return F.mse_loss(self.net(x_t, t, condition, self.net.formula(graph)[formula]), target)


def build_pusht_value(spec: PushTValueSpec) -> PushTValueModel:
    task = TASKS[spec.task]
    net = PolicyValueNet(action_dim=ACTION_DIM, global_cond_dim=task.n_obs_steps * OBS_DIM,
                         n_formula_features=len(vocabulary(list(PROPS))), down_dims=spec.down_dims,
                         step_embed_dim=spec.step_embed_dim, pool=spec.pool)
    return PushTValueModel(net, spec.n_diffusion_steps)


def window_targets(windows: PolicyWindows, formulas: Sequence[Formula], index: np.ndarray,
                   recipe: TargetRecipe = TargetRecipe(), chunk: int = 4096, of: str = "states") -> np.ndarray:
    """(len(index), len(formulas)) float32 formula values of windows' agent positions (`of`
    "states") or planned targets ("actions")."""
    out = np.empty((len(index), len(formulas)), dtype=np.float32)
    positions = windows.agent_xy if of == "states" else windows.action_xy
    for lo in range(0, len(index), chunk):
        labels = pusht.label(torch.as_tensor(positions(index[lo:lo + chunk]), dtype=torch.float32))
        with torch.no_grad():
            for k, f in enumerate(formulas):
                out[lo:lo + len(labels), k] = evaluate(f, labels, PROPS, temperature=recipe.temperature,
                                                       semantics=recipe.semantics).numpy()
    return out


def pusht_value_folder(spec: PushTValueSpec):
    identity = artifact_identity("ltldog-r-pusht", spec=spec)
    return artifacts() / "value_models" / f"pusht-{spec.task}-{config_hash(identity)}", identity


def ensure_pusht_value(spec: PushTValueSpec, *, progress: bool = True,
                       rollouts: Callable[[], dict] | None = None) -> PushTValueModel:
    """The trained (EMA) value model of `spec`, built through the cache; `rollouts()` gives the
    rollouts a spec with `rollouts` set trains on (a demos dict with its "key"), called only to train."""
    folder, identity = pusht_value_folder(spec)
    final = folder / "model.pt"
    model = seeded(seeds.stream(spec.seed, "init", "value-pusht", spec.task), lambda: build_pusht_value(spec))
    with build_lock(folder):
        if not usable(final):
            _train(model, spec, identity, folder, progress, _extra_demos(spec, rollouts))
        load_weights(model, load_checkpoint(final, identity)["ema"])
    return model.eval()


def _extra_demos(spec: PushTValueSpec, rollouts: Callable[[], dict] | None) -> dict | None:
    """The rollouts `spec` names, checked against their key (None where it names none)."""
    if not spec.rollouts:
        return None
    if rollouts is None:
        raise ValueError(f"the PushT value model {spec.task} trains on rollouts {spec.rollouts!r}: "
                         "pass ensure_pusht_value(..., rollouts=) (pusht_ltl.guide_factory does)")
    extra = rollouts()
    if extra.get("key") != spec.rollouts:
        raise ValueError(f"rollouts {extra.get('key')!r} given where the spec names {spec.rollouts!r}")
    return extra


def demo_windows(spec, what: str) -> tuple[PolicyWindows, np.ndarray, np.ndarray]:
    """The policy windows of `spec`'s demonstrations (checked against its digest), with `spec.windows`
    training and `VALIDATION_WINDOWS` held-out window indices (`what` names the model in errors)."""
    task = TASKS[spec.task]
    windows = PolicyWindows(load_demos(spec.demos or None), task.horizon, task.n_obs_steps, task.n_action_steps)
    if digest(demo_path(spec.demos or None))["sha256"] != spec.demos_sha256:
        raise ValueError(f"the demonstrations {spec.demos!r} are not the ones this {what}'s spec names")
    train_part, held_part = windows.split()
    return windows, window_subset(train_part, spec.windows), window_subset(held_part, VALIDATION_WINDOWS)


def _train(model: PushTValueModel, spec: PushTValueSpec, identity: dict, folder, progress: bool,
           extra_demos: dict | None = None) -> None:
    task = TASKS[spec.task]
    windows, index, held = demo_windows(spec, "value model")
    sources = [(windows, index)]
    if extra_demos is not None:  # the rollouts' windows, normalised as the policy's, all in training
        extra = PolicyWindows(extra_demos, task.horizon, task.n_obs_steps, task.n_action_steps, windows.normalizer)
        sources.append((extra, window_subset(np.arange(len(extra)), spec.windows)))
    train_sources = [(w, i, window_targets(w, spec.formulas, i, spec.recipe, of=spec.targets_of)) for w, i in sources]
    held_sources = [(windows, held, window_targets(windows, spec.formulas, held, spec.recipe, of=spec.targets_of))]
    targets = np.concatenate([values for _, _, values in train_sources])
    graph = model.graphs(spec.formulas)

    def batches(sources: list[tuple[PolicyWindows, np.ndarray, np.ndarray]]):
        bounds = np.cumsum([0] + [len(idx) for _, idx, _ in sources])

        def draw(rng: np.random.Generator, size: int):
            w, k = rng.integers(bounds[-1], size=size), rng.integers(len(spec.formulas), size=size)
            parts = []
            for j, (wins, idx, values) in enumerate(sources):  # each source's rows, in draw order
                rows = np.flatnonzero((w >= bounds[j]) & (w < bounds[j + 1]))
                if len(rows) == 0:
                    continue
                local = w[rows] - bounds[j]
                parts.append((*wins.batch(idx[local]), k[rows], values[local, k[rows]]))
            actions, condition = torch.cat([p[0] for p in parts]), torch.cat([p[1] for p in parts])
            chosen = np.concatenate([p[2] for p in parts])
            return actions, condition, graph, torch.from_numpy(chosen), torch.from_numpy(np.concatenate([p[3] for p in parts]))
        return draw

    train_seed, meta = seeds.stream(spec.seed, "train", "value-pusht", spec.task), {"model": identity}
    extend = shorter_run(sibling_runs(folder), spec.train, train_seed, meta)  # a longer model goes on from a shorter one
    state = train(model, batches(train_sources), lambda m, batch, gen: m.loss(batch, gen), spec.train,
                  folder / "train.pt", seed=train_seed, meta=meta, held_out=batches(held_sources),
                  progress=progress, extend=extend)
    with verified_file(folder / "model.pt") as tmp:
        torch.save({"config": identity, "ema": state["ema"], "losses": state["losses"],
                    "held_out_losses": state["held_out_losses"], "steps_per_second": state["steps_per_second"],
                    "positive_share": float((targets > 0).mean()), "version": __version__}, tmp)


class BoundRegressorGuide(Guide):
    """LTLDoG-R's gradient form for a policy: `RegressorGuide` at `self.settings` on
    `self.value_fn(diffusion)`, a value of the noisy actions that may read the observations bound
    to the policy's network (`GaussianDiffusion.bound`); subclasses define both."""

    def value_fn(self, diffusion: GaussianDiffusion):
        raise NotImplementedError

    def before_step(self, diffusion: GaussianDiffusion, x_t: torch.Tensor, t: int, cond) -> torch.Tensor:
        inner = RegressorGuide(self.value_fn(diffusion), scale=self.settings.scale,
                               n_guide_steps=self.settings.n_guide_steps, t_stopgrad=self.settings.t_stopgrad,
                               margin=self.settings.margin)
        return inner.before_step(diffusion, x_t, t, cond)


@dataclass
class PolicyRegressorGuide(BoundRegressorGuide):
    """LTLDoG-R for a policy: its value the value model's, which also reads the bound
    observations for each row."""
    model: PushTValueModel
    embedding: torch.Tensor  # (B, formula_dim): each batch row's formula
    settings: LearnedGuidanceConfig

    def value_fn(self, diffusion: GaussianDiffusion):
        """`value(x, steps, rows)`: the model's value of batch rows `rows` under the bound policy's observations."""
        observations = diffusion.model.condition
        return lambda x, steps, rows: self.model.net(x, steps, observations[rows], self.embedding[rows])


def regressor_guide(model: PushTValueModel, formulas: Sequence[Formula], settings: LearnedGuidanceConfig) -> Guide:
    """The LTLDoG-R guide of a batch whose row b plans for `formulas[b]`."""
    return PolicyRegressorGuide(model, _embeddings(model, formulas), settings)


@dataclass
class PolicyPosteriorValueGuide(Guide):
    """LTLDoG-R's value model in LTLDoG-S's posterior form (`ltldog_r_posterior`): `PosteriorGuide`
    whose value is the model's at t = 0 on the denoiser's predicted clean actions, with the replan's
    observations read from the bound policy."""
    model: PushTValueModel
    embedding: torch.Tensor  # (B, formula_dim): each batch row's formula
    settings: LearnedGuidanceConfig

    def after_step(self, diffusion: GaussianDiffusion, x_t: torch.Tensor, x_s: torch.Tensor, t: int, s: int,
                   cond) -> torch.Tensor:
        observations = diffusion.model.condition

        def value(x0: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
            clean = torch.zeros(len(rows), dtype=torch.long, device=x0.device)
            return self.model.net(x0, clean, observations[rows], self.embedding[rows])

        inner = PosteriorGuide(value, scale=self.settings.scale, n_guide_steps=self.settings.n_guide_steps,
                               t_stopgrad=self.settings.t_stopgrad, margin=self.settings.margin)
        return inner.after_step(diffusion, x_t, x_s, t, s, cond)


def _embeddings(model: PushTValueModel, formulas: Sequence[Formula]) -> torch.Tensor:
    unique = list(dict.fromkeys(formulas))
    with torch.no_grad():
        return model.net.formula(model.graphs(unique))[torch.tensor([unique.index(f) for f in formulas])]


def posterior_regressor_guide(model: PushTValueModel, formulas: Sequence[Formula],
                              settings: LearnedGuidanceConfig) -> Guide:
    """The `ltldog_r_posterior` guide of a batch whose row b plans for `formulas[b]`."""
    return PolicyPosteriorValueGuide(model, _embeddings(model, formulas), settings)


def value_score(model: PushTValueModel, policy, formulas: Sequence[Formula]):
    """`PlanSelection.score` by the value model read at t = 0: row b's plan (pixels) rated for
    `formulas[b]` under its observation history, both normalised as `policy` (a DiffusionPolicy)
    normalises them."""
    embedding = _embeddings(model, formulas)

    def score(histories: np.ndarray, plans: np.ndarray) -> np.ndarray:
        x = torch.tensor(policy.normalizer["action"].normalize(np.asarray(plans, dtype=float)),
                         dtype=torch.float32).to(embedding.device)
        clean = torch.zeros(len(x), dtype=torch.long, device=embedding.device)
        with torch.no_grad():
            value = model.net(x, clean, policy.condition(histories).to(embedding.device), embedding)
        return value.cpu().numpy()

    return score


__all__ = ["BoundRegressorGuide", "PushTValueModel", "PushTValueSpec", "demo_windows", "PolicyPosteriorValueGuide", "PolicyRegressorGuide", "build_pusht_value", "ensure_pusht_value",
           "posterior_regressor_guide", "pusht_value_folder", "pusht_value_spec", "regressor_guide", "value_score", "window_targets"]

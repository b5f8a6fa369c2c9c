"""LTLDoG on PushT (paper Tables II and IV): the formula sets, LTLDoG-S over the planned agent
targets, and the per-episode trials of a method.

The propositions are the four region circles of `ltldog.envs.pusht.REGIONS` over the agent's
position. In planning they read the policy's action sequence (the agent's targets, the whole
planned window, as the authors); the verdicts read the executed agent positions, with the
exact LTLf checker and, for parity, the authors' reading (DTL value >= 0;
reference/official-code.md §3 and §9).

Named options where the authors' code differs from what it means:
- `avoidance_formulas(reading="authors")`: their file's `(G (~pi) & (~pj))` as it parses,
  `G !pi` and `!pj` at step 0 only; the default ("intended") is `G (!pi & !pj)`.
- `radius="authors"`: their gradient pass normalises each circle's radius with the action
  normaliser's affine map, which turns 20-30 px into about 230 px (the circles cover most of
  the workspace while guiding; the verdicts use the true radii). The default is the true one.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations
from typing import Sequence

import numpy as np
import pandas as pd
import torch

from ..data.windows import Normalizer
from ..envs import pusht
from ..guidance import PosteriorGuide
from ..ltl import Always, And, Formula, Not, Prop, authors_formulas, check, evaluate
from ..paths import artifacts
from . import seeds
from .configs import LearnedGuidanceConfig, config_hash, for_maze
from .pusht_policy import DiffusionPolicy, PlanSelection, cached_arrays, policy_folder, run_episodes
from .pusht_positions import PushTPositionSpec, ensure_pusht_positions, position_guide, pusht_position_spec
from .pusht_replan import PushTReplan, progressed_episodes
from .pusht_value import (PushTValueSpec, ensure_pusht_value, posterior_regressor_guide, pusht_value_spec,
                          regressor_guide, value_score)
from .artifacts import try_lock
from .trials import cached_trials, group_rows

PROPS = tuple(pusht.REGIONS)  # p0..p3
READINGS = ("intended", "authors")
RADII = ("true", "authors")
N_TRAIN_TEMPORAL = 30  # the authors' split of their 36 Until formulas: the first 30 train


def avoidance_formulas(reading: str = "intended") -> list[Formula]:
    """The 10 avoidance formulas in the authors' order: `G !pi` for each region, then
    `G (!pi & !pj)` for each pair (`reading="authors"`: their file as it parses)."""
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {READINGS}, got {reading!r}")
    if reading == "authors":
        return authors_formulas("pusht_avoid")
    singles = [Always(Not(Prop(p))) for p in PROPS]
    return singles + [Always(And(Not(Prop(a)), Not(Prop(b)))) for a, b in combinations(PROPS, 2)]


def temporal_formulas() -> tuple[list[Formula], list[Formula]]:
    """(training, held out): the authors' 36 Until_1_2_1_1 formulas over p0..p3, first 30 / last 6."""
    formulas = authors_formulas("pusht_until")
    return formulas[:N_TRAIN_TEMPORAL], formulas[N_TRAIN_TEMPORAL:]


def authors_margins(xy: torch.Tensor, action: Normalizer) -> torch.Tensor:
    """The authors' gradient-pass labels (..., 4) of targets (..., 2) in pixels: positions and
    centres normalised by `action`, and each radius too, by the same affine map (so about
    0.9 of the normalised workspace instead of 20-30 px)."""
    norm = action.normalize(xy)
    out = []
    for region in pusht.REGIONS.values():
        centre = action.normalize(xy.new_tensor(region.centre))
        radius = action.normalize(xy.new_tensor([region.radius, region.radius]))
        out.append(1.0 - torch.sqrt((((norm - centre) / radius) ** 2).sum(-1)))
    return torch.stack(out, -1)


def target_value(policy: DiffusionPolicy, formulas: Sequence[Formula], *, semantics: str = "ltlf",
                 radius: str = "true", temperature: float = 1e-3, window: slice = slice(None)):
    """`value(x0, rows)`: normalised action sequences (n, H, 2) -> (n,) soft value of each row's
    formula (`formulas[rows]`) over the planned targets in `window` of the horizon, for `PosteriorGuide`."""
    if radius not in RADII:
        raise ValueError(f"radius must be one of {RADII}, got {radius!r}")
    action = policy.normalizer["action"]

    def value(x0: torch.Tensor, rows: torch.Tensor | None = None) -> torch.Tensor:
        chosen = list(formulas) if rows is None else [formulas[i] for i in rows.tolist()]
        xy = action.unnormalize(x0[:, window], clip=False)
        labels = pusht.label(xy) if radius == "true" else authors_margins(xy, action)
        return evaluate(chosen, labels, PROPS, temperature=temperature, semantics=semantics)

    return value


@dataclass(frozen=True)
class PushTGuidance:
    """LTLDoG-S on PushT: the authors' H16 settings are 5 repeats at scale 1, H192 5 at 2,
    t_stopgrad 2 (reference/official-code.md §5)."""
    scale: float = 1.0
    n_guide_steps: int = 5
    t_stopgrad: int = 2
    semantics: str = "ltlf"
    radius: str = "true"
    recompute: bool = False


@dataclass(frozen=True)
class GuidedRollouts:
    """LTLDoG-S's executed plans for every training formula from `n_starts` starts of their own
    (seeds from `first_seed`: neither the test starts nor the tuning ones), whose windows join the
    demonstrations' in LTLDoG-R's value data (the project's variant `ltldog_r_guided_data`: the
    demonstrations rarely do what a two-level formula asks, these plans mostly do)."""
    guidance: PushTGuidance
    n_starts: int
    first_seed: int = 300_000

    def seeds(self) -> list[int]:
        return list(range(self.first_seed, self.first_seed + self.n_starts))


@dataclass(frozen=True)
class PushTLearned:
    """LTLDoG-R on PushT: the value model (`pusht_value.PushTValueSpec`) and the guide's settings;
    `through_denoiser` (the project's `ltldog_r_posterior`): the value model read at t = 0 on the
    denoiser's predicted clean actions, LTLDoG-S's posterior guide, instead of on the noisy ones."""
    value: PushTValueSpec
    guide: LearnedGuidanceConfig
    through_denoiser: bool = field(default=False, metadata={"key": "unless_default"})
    rollouts: GuidedRollouts | None = field(default=None, metadata={"key": "unless_default"})


# LTLDoG-S's scale with the true radii: the margin 1 - d / r changes about (high - low) / 2 / r
# ~ 8-12 per normalised unit of a target, against ~1 for the authors' 230-px circles, so their
# scales (H16 1, H192 2) are about 0.1 and 0.2 here (the sweep on starts outside the test set:
# docs/pusht-ltl.md). Keyed by (method, task).
# LTLDoG-S's scales chosen on the tuning starts (docs/pusht-ltl.md; the authors' 1 and 2 at the true
# radii are 0.1 and 0.2): H16 0.05, H192 0.05 (0.2 over-steers: 22% against 93% on 100 tuning episodes)
POSTERIOR = {("ltldog_s", "h16"): PushTGuidance(scale=0.05, n_guide_steps=5),
             ("ltldog_s", "h192"): PushTGuidance(scale=0.05, n_guide_steps=5),
             ("ltldog_s_authors", "h16"): PushTGuidance(scale=1.0, n_guide_steps=5, semantics="dtl", radius="authors"),
             ("ltldog_s_authors", "h192"): PushTGuidance(scale=2.0, n_guide_steps=5, semantics="dtl",
                                                         radius="authors")}
LEARNED = {("ltldog_r", "h16"): LearnedGuidanceConfig(scale=0.1, n_guide_steps=5, t_stopgrad=2),  # the authors': 5 x 1
           ("ltldog_r", "h192"): LearnedGuidanceConfig(scale=0.2, n_guide_steps=5, t_stopgrad=2),  # 5 x scale 2
           # the project's variant: H16's scale chosen on the tuning starts (docs/pusht-ltl.md)
           ("ltldog_r_actions", "h16"): LearnedGuidanceConfig(scale=0.05, n_guide_steps=5, t_stopgrad=2),
           ("ltldog_r_actions", "h192"): LearnedGuidanceConfig(scale=0.2, n_guide_steps=5, t_stopgrad=2),
           # the actions model in LTLDoG-S's posterior form: its values are margins as LTLDoG-S's, so its scales
           ("ltldog_r_posterior", "h16"): LearnedGuidanceConfig(scale=0.1, n_guide_steps=5, t_stopgrad=2),
           ("ltldog_r_posterior", "h192"): LearnedGuidanceConfig(scale=0.2, n_guide_steps=5, t_stopgrad=2),
           # LTLDoG-R guiding each plan until its predicted value exceeds a margin, not 0 (the project's
           # variant; the margin chosen on the tuning starts, docs/pusht-ltl.md: 26% at 0, 40% at 0.3)
           ("ltldog_r_margin", "h192"): LearnedGuidanceConfig(scale=0.2, n_guide_steps=5, t_stopgrad=2, margin=0.3),
           # LTLDoG-R's guide as the authors', its value model also trained on LTLDoG-S's plans (`GuidedRollouts`)
           ("ltldog_r_guided_data", "h192"): LearnedGuidanceConfig(scale=0.2, n_guide_steps=5, t_stopgrad=2),
           # the project's variant: a learned model of the executed positions, the formula read exactly
           # (`pusht_positions`); its scale chosen on the tuning starts (docs/pusht-ltl.md: 64 / 67 / 78 /
           # 73% at 0.02 / 0.05 / 0.1 / 0.2)
           ("ltldog_r_positions", "h192"): LearnedGuidanceConfig(scale=0.1, n_guide_steps=5, t_stopgrad=2)}
# the rollouts of `ltldog_r_guided_data`: LTLDoG-S (its Table IV settings) from 10 starts per training formula
GUIDED_ROLLOUT_STARTS = {"h192": 10}
# the project's closed loop (`pusht_replan`): H192 replans every 48 actions, warm-started at half
# depth; H16 keeps its 8-action receding horizon and adds progression
REPLAN = {"h192": PushTReplan(period=48, warm_depth=0.5), "h16": PushTReplan(period=8, warm_depth=1.0)}
# the project's selection: LTLDoG-R planning this many candidates per episode, its value model picking
# (fixed beforehand as Maze2d's `posterior.candidates`, the most that keeps the cost within 5x)
SELECT_CANDIDATES = 3
SELECT_METHODS = ("ltldog_r_select", "ltldog_r_actions_select")
OPEN_LOOP_METHODS = ("diffusion_policy", "ltldog_s", "ltldog_s_authors", "ltldog_r", "ltldog_r_actions",
                     "ltldog_r_posterior", "ltldog_r_margin", "ltldog_r_guided_data", "ltldog_r_positions") + SELECT_METHODS
REPLAN_METHODS = ("ltldog_s_replan", "ltldog_r_replan", "ltldog_r_margin_replan", "ltldog_r_positions_replan")
PUSHT_METHODS = OPEN_LOOP_METHODS + REPLAN_METHODS


@dataclass(frozen=True)
class PushTPositions:
    """The project's `ltldog_r_positions`: LTLDoG-R's gradient form on the noisy actions, its value
    the exact soft value of the formula over the regions' labels of the executed positions that a
    learned model (`pusht_positions.PushTPositionSpec`) predicts from them."""
    positions: PushTPositionSpec
    guide: LearnedGuidanceConfig


@dataclass(frozen=True)
class PushTClosedLoop:
    """A guide executed with replanning and formula progression (`pusht_replan`)."""
    guidance: PushTGuidance | PushTLearned | PushTPositions
    replan: PushTReplan


@dataclass(frozen=True)
class PushTSelected:
    """LTLDoG-R planning `candidates` action sequences per episode (one batch) and executing the
    one its own value model rates highest at t = 0 (`ltldog_r_select`, `ltldog_r_actions_select`)."""
    guidance: PushTLearned
    candidates: int = SELECT_CANDIDATES


Guidance = PushTGuidance | PushTLearned | PushTPositions | PushTClosedLoop | PushTSelected | None  # (None: unguided)


def pusht_guidance(method: str, profile, task_name: str, training_formulas: Sequence[Formula],
                   seed: int = 0) -> Guidance:
    """What `method` guides with on PushT task `task_name` (None: unguided); LTLDoG-R's value
    model trains on `training_formulas`."""
    if method not in PUSHT_METHODS:
        raise ValueError(f"unknown PushT method {method!r}; known: {list(PUSHT_METHODS)}")
    if method == "diffusion_policy":
        return None
    if method in SELECT_METHODS:
        return PushTSelected(pusht_guidance(method.removesuffix("_select"), profile, task_name, training_formulas, seed))
    if method in REPLAN_METHODS:
        return PushTClosedLoop(pusht_guidance(method.removesuffix("_replan"), profile, task_name, training_formulas, seed),
                               REPLAN[task_name])
    if (method, task_name) in POSTERIOR:
        return POSTERIOR[method, task_name]
    if (method, task_name) not in LEARNED:
        raise ValueError(f"{method!r} has no settings for PushT task {task_name!r} (it has them for "
                         f"{[t for m, t in LEARNED if m == method]})")
    if method == "ltldog_r_positions":
        return PushTPositions(pusht_position_spec(profile, task_name, seed), LEARNED[method, task_name])
    # the project's variants read the value of what guidance moves, the planned targets
    targets_of = "states" if method in ("ltldog_r", "ltldog_r_margin", "ltldog_r_guided_data") else "actions"
    rollouts, key = None, ""
    if method == "ltldog_r_guided_data":
        rollouts = GuidedRollouts(POSTERIOR["ltldog_s", task_name],
                                  min(GUIDED_ROLLOUT_STARTS[task_name], profile.evaluation.pusht_starts))
        key = rollouts_key(_policy_identity(profile, task_name, seed), rollouts, training_formulas, seed)
    return PushTLearned(pusht_value_spec(profile, task_name, training_formulas, seed, targets_of=targets_of,
                                         rollouts=key),
                        LEARNED[method, task_name], through_denoiser=method == "ltldog_r_posterior", rollouts=rollouts)


def _policy_identity(profile, task_name: str, seed: int) -> tuple[dict, int | None]:
    """(identity, sampling steps) of the profile's policy for `task_name`, without loading it."""
    return policy_folder(profile, task_name, seed)[1], for_maze(profile.policy, task_name).sampling_steps


def rollouts_key(policy: tuple[dict, int | None], rollouts: GuidedRollouts, formulas: Sequence[Formula],
                 seed: int = 0) -> str:
    """The cache key of `rollouts` on `formulas` by the policy of (identity, sampling steps)."""
    return config_hash({"policy": policy[0], "sampling_steps": policy[1], "rollouts": rollouts,
                        "formulas": [str(f) for f in formulas], "seed": seed})


ROLLOUT_KEYS = ("formula", "start", "states", "actions", "sat_exact")


def guided_rollouts(policy: DiffusionPolicy, rollouts: GuidedRollouts, formulas: Sequence[Formula], seed: int = 0,
                    *, progress: bool = False) -> dict:
    """The episodes of `rollouts` (every formula from each of its starts, stepped together), cached
    under `<artifacts>/rollouts`, as a demonstrations dict ("state", "action", "episode_ends":
    `PolicyWindows` reads it) with the episodes' "formula", "sat_exact" and the cache "key"."""
    key = rollouts_key((policy.identity, policy.sampling_steps), rollouts, formulas, seed)
    run = cached_arrays(artifacts() / "rollouts" / f"pusht-guided-{key}.npz", ROLLOUT_KEYS,
                        lambda: episode_trials(policy, formulas, rollouts.seeds(), guidance=rollouts.guidance,
                                               seed=seeds.stream(seed, "noise", "pusht", "guided-rollouts"),
                                               progress=progress, keep=("states", "actions")))
    states, actions = run["states"][:, :-1], run["actions"]  # the state before each action
    n, steps = actions.shape[:2]
    return {"state": states.reshape(-1, states.shape[-1]), "action": actions.reshape(-1, actions.shape[-1]),
            "episode_ends": steps * np.arange(1, n + 1), "formula": run["formula"], "sat_exact": run["sat_exact"],
            "key": key}


def guide_factory(policy: DiffusionPolicy, guidance: PushTGuidance | PushTLearned | PushTPositions, *,
                  progress: bool = False):
    """`guides(formulas, window)`: the guide of a batch whose row b plans for `formulas[b]`
    (LTLDoG-S reads the planned targets in `window` of the horizon, `ltldog_r_positions` the
    predicted positions there; LTLDoG-R's value model, loaded once, reads the whole window)."""
    if isinstance(guidance, PushTGuidance):
        return lambda formulas, window=slice(None): posterior_guide(policy, formulas, guidance, window)
    if isinstance(guidance, PushTPositions):
        positions = ensure_pusht_positions(guidance.positions, progress=progress).to(policy.device)
        return lambda formulas, window=slice(None): position_guide(positions, policy, formulas, guidance.guide, window)
    model = value_model(policy, guidance, progress=progress)
    return lambda formulas, window=slice(None): _learned_guide(model, formulas, guidance)


def value_model(policy: DiffusionPolicy, guidance: PushTLearned, *, progress: bool = False):
    """LTLDoG-R's trained value model of `guidance` on `policy`'s device (its rollouts, where it
    trains on some, stepped with `policy` first)."""
    rollouts = None
    if guidance.rollouts is not None:
        rollouts = lambda: guided_rollouts(policy, guidance.rollouts, guidance.value.formulas, guidance.value.seed,  # noqa: E731
                                           progress=progress)
    return ensure_pusht_value(guidance.value, progress=progress, rollouts=rollouts).to(policy.device)


def _learned_guide(model, formulas: Sequence[Formula], guidance: PushTLearned):
    make = posterior_regressor_guide if guidance.through_denoiser else regressor_guide
    return make(model, formulas, guidance.guide)


def method_guide(policy: DiffusionPolicy, formulas: Sequence[Formula],
                 guidance: PushTGuidance | PushTLearned | PushTPositions | None,
                 *, progress: bool = False):
    """The guide of a batch whose row b plans for `formulas[b]` (None: unguided)."""
    return None if guidance is None else guide_factory(policy, guidance, progress=progress)(list(formulas))


def posterior_guide(policy: DiffusionPolicy, formulas: Sequence[Formula], settings: PushTGuidance,
                    window: slice = slice(None)) -> PosteriorGuide:
    """The LTLDoG-S guide of a batch whose row b plans for `formulas[b]`."""
    value = target_value(policy, formulas, semantics=settings.semantics, radius=settings.radius, window=window)
    return PosteriorGuide(value, scale=settings.scale, n_guide_steps=settings.n_guide_steps,
                          t_stopgrad=settings.t_stopgrad, recompute=settings.recompute)


def verdicts(states: np.ndarray, formulas: Sequence[Formula]) -> dict[str, np.ndarray]:
    """Per-episode satisfaction of each row's formula by its executed agent positions
    (states (n, T + 1, 5)): exact LTLf (`exact`) and the authors' reading (`dtl`, value >= 0)."""
    margins = pusht.label(torch.as_tensor(states[..., :2], dtype=torch.float64))
    return {"exact": check(list(formulas), margins.numpy() > 0, PROPS),
            "dtl": (evaluate(list(formulas), margins, PROPS, semantics="dtl") >= 0).numpy()}


def guided_episodes(policy: DiffusionPolicy, formulas: Sequence[Formula], seeds: Sequence[int], *,
                    guidance: Guidance, seed: int = 0, progress: bool = False) -> dict[str, np.ndarray]:
    """`run_episodes` from starts `seeds`, row b guided by `formulas[b]` (closed loop with
    progression: `pusht_replan.progressed_episodes`), with each row's verdicts added
    ("sat_exact", "sat_dtl")."""
    if isinstance(guidance, PushTClosedLoop):
        run = progressed_episodes(policy, seeds, formulas, guide_factory(policy, guidance.guidance, progress=progress),
                                  guidance.replan, seed=seed, progress_bar=progress)
    elif isinstance(guidance, PushTSelected):
        run = selected_episodes(policy, formulas, seeds, guidance, seed=seed, progress=progress)
    else:
        guide = method_guide(policy, formulas, guidance, progress=progress)
        run = run_episodes(policy, seeds, seed=seed, guide=None if guide is None else (lambda k: guide),
                           progress=progress)
    sat = verdicts(run["states"], formulas)
    return {**run, "sat_exact": sat["exact"], "sat_dtl": sat["dtl"]}


def selected_episodes(policy: DiffusionPolicy, formulas: Sequence[Formula], seeds: Sequence[int],
                      selected: PushTSelected, *, seed: int = 0, progress: bool = False) -> dict[str, np.ndarray]:
    """`run_episodes` whose every replan plans `selected.candidates` rows per episode under the
    learned guide and executes the one the guide's value model rates highest."""
    model = value_model(policy, selected.guidance, progress=progress)
    rows = [f for f in formulas for _ in range(selected.candidates)]
    guide = _learned_guide(model, rows, selected.guidance)
    select = PlanSelection(selected.candidates, value_score(model, policy, rows))
    return run_episodes(policy, seeds, seed=seed, guide=lambda k: guide, select=select, progress=progress)


def episode_trials(policy: DiffusionPolicy, formulas: Sequence[Formula], starts: Sequence[int], *,
                   guidance: Guidance, seed: int = 0, progress: bool = False,
                   keep: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """Every (formula, start) pair as one episode, all stepped together (formula-major):
    {"formula", "start", "score", "sat_exact", "sat_dtl", "seconds_sampling"} per episode,
    "evaluations" (denoiser rows per episode) for a closed loop with progression, and the
    run's entries named in `keep` (e.g. "states", "actions")."""
    rows = [(i, s) for i in range(len(formulas)) for s in starts]
    run = guided_episodes(policy, [formulas[i] for i, _ in rows], [s for _, s in rows], guidance=guidance,
                          seed=seed, progress=progress)
    return {"formula": np.array([i for i, _ in rows]), "start": np.array([s for _, s in rows]),
            **{k: run[k] for k in (*trial_columns(guidance)[2:], *keep)}}


TRIAL_COLUMNS = ("formula", "start", "score", "sat_exact", "sat_dtl", "seconds_sampling")


def trial_columns(guidance: Guidance) -> tuple[str, ...]:
    """The columns of a method's trials: a closed loop with progression adds its denoiser rows."""
    return TRIAL_COLUMNS + ("evaluations",) if isinstance(guidance, PushTClosedLoop) else TRIAL_COLUMNS


TABLE_METRICS = {"sat_exact": "satisfaction", "sat_dtl": "satisfaction_dtl", "score": "score"}


def trials_path(policy_identity: dict, sampling_steps: int | None, method: str,
                guidance: Guidance, formulas: Sequence[Formula], starts: Sequence[int],
                *, set_name: str, seed: int = 0, part_formulas: int | None = None):
    """Where `method_trials` caches one method's trials: keyed by the policy's identity and
    sampling steps, the guidance, the formulas, the starts, the seed and (where set) the parts."""
    parts = {} if part_formulas is None else {"part_formulas": part_formulas}
    key = config_hash({"policy": policy_identity, "sampling_steps": sampling_steps, "guidance": guidance,
                       "formulas": [str(f) for f in formulas], "starts": [int(s) for s in starts], "seed": seed,
                       **parts})
    return artifacts() / "trials" / f"pusht-{set_name}-{method}-{key}.csv"


def method_trials(policy: DiffusionPolicy, method: str, guidance: Guidance,
                  formulas: Sequence[Formula], starts: Sequence[int], *, set_name: str, seed: int = 0,
                  progress: bool = False, part_formulas: int | None = None) -> pd.DataFrame:
    """`episode_trials` of one method, cached at `trials_path`. `part_formulas`: step the
    formulas that many at a time, each part cached on its own (with its own noise stream), so an
    interrupted column resumes at the part it stopped in."""
    if policy.identity is None:
        raise ValueError("method_trials: the policy has no cache identity (build it with ensure_policy)")
    path = trials_path(policy.identity, policy.sampling_steps, method, guidance, formulas, starts,
                       set_name=set_name, seed=seed, part_formulas=part_formulas)
    path.parent.mkdir(parents=True, exist_ok=True)

    def make() -> pd.DataFrame:
        if part_formulas is not None and len(formulas) > part_formulas:
            return _in_parts(policy, method, guidance, formulas, starts, set_name=set_name, seed=seed,
                             progress=progress, part_formulas=part_formulas)
        return pd.DataFrame(episode_trials(policy, formulas, starts, guidance=guidance, seed=seed,
                                           progress=progress))[list(trial_columns(guidance))]

    return cached_trials(path, make, n_rows=len(formulas) * len(starts), columns=trial_columns(guidance),
                         rebuild=f"delete {path.name} to step its episodes again")


def _parts(formulas: Sequence[Formula], set_name: str, seed: int, part_formulas: int) -> list[dict]:
    """Each part's first formula index and its `method_trials` arguments: its formulas, its own
    trial-set name (so its own file) and its own noise stream."""
    return [{"first": first, "formulas": formulas[first:first + part_formulas], "set_name": f"{set_name}-part{k}",
             "seed": seeds.stream(seed, "noise", "pusht", set_name, k)}
            for k, first in enumerate(range(0, len(formulas), part_formulas))]


def _in_parts(policy: DiffusionPolicy, method: str, guidance: Guidance, formulas: Sequence[Formula],
              starts: Sequence[int], *, set_name: str, seed: int, progress: bool, part_formulas: int) -> pd.DataFrame:
    """`method_trials` of `part_formulas` formulas at a time (part k: its own file and noise
    stream), concatenated with the formula index counted over the whole list. A part that another
    process is stepping now (`share_parts`) is left for last, then read from its file."""
    parts = _parts(formulas, set_name, seed, part_formulas)
    busy = [k for k, part in enumerate(parts) if _stepped_elsewhere(policy, method, guidance, starts, part)]
    frames = {}
    for k in [k for k in range(len(parts)) if k not in busy] + busy:
        if progress:
            print(f"{method} on {set_name}: part {k + 1} of {len(parts)}", flush=True)
        frame = _part_trials(policy, method, guidance, starts, parts[k], progress)
        frames[k] = frame.assign(formula=frame["formula"] + parts[k]["first"])
    return pd.concat([frames[k] for k in range(len(parts))], ignore_index=True)


def _part_trials(policy: DiffusionPolicy, method: str, guidance: Guidance, starts: Sequence[int], part: dict,
                 progress: bool) -> pd.DataFrame:
    return method_trials(policy, method, guidance, part["formulas"], starts, set_name=part["set_name"],
                         seed=part["seed"], progress=progress)


def _part_path(policy: DiffusionPolicy, method: str, guidance: Guidance, starts: Sequence[int], part: dict):
    return trials_path(policy.identity, policy.sampling_steps, method, guidance, part["formulas"], starts,
                       set_name=part["set_name"], seed=part["seed"])


def _stepped_elsewhere(policy: DiffusionPolicy, method: str, guidance: Guidance, starts: Sequence[int],
                       part: dict) -> bool:
    with try_lock(_part_path(policy, method, guidance, starts, part)) as free:
        return not free


def share_parts(profile, trial: "TrialSet", method: str, seed: int = 0, *, device: str | torch.device = "cpu",
                progress: bool = False) -> int:
    """Step the parts of `method`'s column on `trial` that are neither cached nor being stepped by
    another process, last part first, so that a second process shares a column with the one
    running `set_trials` on it (which leaves the parts stepped here for last and reads them).
    Returns how many parts it stepped; a column without parts has none to share."""
    if trial.parts(method) is None:
        return 0
    policy, guidance = _column(profile, trial, method, seed, device)
    stepped = 0
    for part in reversed(_parts(trial.formulas, trial.name, seed, trial.parts(method))):
        path = _part_path(policy, method, guidance, trial.starts, part)
        if path.exists() or _stepped_elsewhere(policy, method, guidance, trial.starts, part):  # cached or taken
            continue
        if progress:
            print(f"{method} on {trial.name}: sharing {part['set_name']}", flush=True)
        _part_trials(policy, method, guidance, trial.starts, part, progress)
        stepped += 1
    return stepped


@dataclass(frozen=True)
class TrialSet:
    """The episodes of one PushT table's column: `formulas` from `starts` with the policy of
    `task`; LTLDoG-R's value model trains on `training`. A guided column steps `part_formulas`
    formulas at a time, each part cached (None: all at once; unguided columns always are)."""
    name: str
    task: str
    formulas: tuple[Formula, ...]
    training: tuple[Formula, ...]
    starts: tuple[int, ...]
    part_formulas: int | None = None

    def parts(self, method: str) -> int | None:
        """`part_formulas` of `method`'s column."""
        return None if method == "diffusion_policy" else self.part_formulas


TRIAL_SETS = ("avoid", "until-train", "until-test")  # Table II; Table IV's training and held-out formulas


def trial_set(profile, name: str, *, reading: str = "intended", n_starts: int | None = None) -> TrialSet:
    """Trial set `name` of `TRIAL_SETS` at `profile` (the test starts: `n_starts`, default the
    profile's); "avoid" names itself after the pair formulas' `reading`."""
    if name not in TRIAL_SETS:
        raise ValueError(f"unknown PushT trial set {name!r}; known: {list(TRIAL_SETS)}")
    starts = tuple(profile.evaluation.pusht_seeds(n_starts))
    if name == "avoid":
        formulas = tuple(avoidance_formulas(reading))
        return TrialSet(f"avoid-{reading}", "h16", formulas, formulas, starts)
    train, held_out = temporal_formulas()
    if name == "until-test":
        return TrialSet(name, "h192", tuple(held_out), tuple(train), starts)
    # a guided H192 column of the 30 training formulas takes hours of one core: parts of 6 formulas
    # (the held-out set's size) make it resumable
    return TrialSet(name, "h192", tuple(train), tuple(train), starts, part_formulas=len(held_out))


def set_trials_path(profile, trial: TrialSet, method: str, seed: int = 0):
    """`trials_path` of `method` on `trial` at `profile`, without loading the policy."""
    guidance = pusht_guidance(method, profile, trial.task, trial.training, seed)
    return trials_path(*_policy_identity(profile, trial.task, seed), method, guidance, trial.formulas, trial.starts,
                       set_name=trial.name, seed=seed, part_formulas=trial.parts(method))


def set_trials(profile, trial: TrialSet, method: str, seed: int = 0, *, device: str | torch.device = "cpu",
               progress: bool = False) -> pd.DataFrame:
    """`method_trials` of `method` on `trial` with the profile's policy for its task."""
    policy, guidance = _column(profile, trial, method, seed, device)
    return method_trials(policy, method, guidance, trial.formulas, trial.starts, set_name=trial.name, seed=seed,
                         progress=progress, part_formulas=trial.parts(method))


def _column(profile, trial: TrialSet, method: str, seed: int, device) -> tuple[DiffusionPolicy, Guidance]:
    """The policy and guidance of `method`'s column on `trial` (`set_trials`, `share_parts`)."""
    from .pusht_policy import ensure_policy

    policy = ensure_policy(profile, trial.task, seed, device=device, progress=False)
    return policy, pusht_guidance(method, profile, trial.task, trial.training, seed)


def table_rows(trials: pd.DataFrame, **labels) -> list[dict]:
    """Tidy rows (DESIGN.md's schema, env "pusht") of one method's trials: satisfaction
    (exact, and the authors' reading) in percent and the score, each mean +- std over starts
    (`trials.group_rows` with the start as the group)."""
    metrics = {metric: trials[column].to_numpy() for column, metric in TABLE_METRICS.items()}
    return group_rows(metrics, trials["start"].to_numpy(), env="pusht", **labels)


def over_starts(trials: dict[str, np.ndarray], metric: str) -> tuple[float, float]:
    """The authors' aggregate: per start, the mean over formulas; then mean and std over starts."""
    starts = np.unique(trials["start"])
    per_start = [float(np.mean(trials[metric][trials["start"] == s])) for s in starts]
    return float(np.mean(per_start)), float(np.std(per_start))


__all__ = ["N_TRAIN_TEMPORAL", "OPEN_LOOP_METHODS", "POSTERIOR", "PROPS", "PUSHT_METHODS", "REPLAN", "REPLAN_METHODS",
           "SELECT_CANDIDATES", "SELECT_METHODS", "TRIAL_COLUMNS", "PushTClosedLoop", "PushTGuidance", "PushTLearned", "PushTPositions",
           "PushTSelected", "selected_episodes", "share_parts", "TRIAL_SETS", "TrialSet",
           "GuidedRollouts", "authors_margins", "avoidance_formulas", "guided_rollouts", "rollouts_key", "value_model", "episode_trials", "guide_factory", "guided_episodes", "method_guide",
           "trial_columns", "method_trials", "pusht_guidance", "over_starts", "posterior_guide", "set_trials", "set_trials_path", "table_rows", "target_value", "trial_set", "trials_path",
           "temporal_formulas", "verdicts"]

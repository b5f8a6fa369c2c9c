"""Experiment profiles: typed sections (`configs`), three named instances.

- `smoke`: tiny everything, for CI; its numbers mean nothing.
- `laptop` (default): a whole table from a cold cache in a few hours on 2 CPU cores (README).
- `paper`: the paper's and the authors' settings (meant for a GPU).

A notebook reads a profile and changes it with `profile.override(section={field: value})`,
never by hard-coding sizes. Each artifact's key hashes the sections it is built from.
"""
from __future__ import annotations

import ast
import dataclasses
from dataclasses import dataclass, field

from .configs import (
    MAZES, CBFConfig, DataConfig, EvalConfig, FormulaSetConfig, GeneralisationConfig, LearnedGuidanceConfig,
    PlannerConfig, PolicyConfig, PosteriorConfig, ReplanConfig, RoomsConfig, SamplingConfig, TrainConfig, ValueConfig, as_data,
    _per_maze, for_maze)

__all__ = ["MAZES", "PROFILES", "Profile", "get_profile"]


# The authors' Diffusion Policy epochs (H16 5000, H192 200) in optimiser steps: one epoch is
# the training share (0.75) of their augmented set's windows (6,686 episodes of 289 steps on
# average; H16 windows: length - 7, H192: length + 1) in batches of 1024.
_STEPS_PER_EPOCH = {"h16": round(0.75 * 6686 * (289 - 7) / 1024), "h192": round(0.75 * 6686 * (289 + 1) / 1024)}


def _train(steps: int) -> TrainConfig:
    return TrainConfig(steps={m: steps for m in MAZES}, batch_size=512, grad_accum=2, checkpoint_every=1000)


@dataclass(frozen=True)
class Profile:
    name: str
    data: DataConfig = field(default_factory=DataConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    planner_train: TrainConfig = field(default_factory=lambda: _train(125_000))
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    posterior: PosteriorConfig = field(default_factory=PosteriorConfig)
    learned: LearnedGuidanceConfig = field(default_factory=LearnedGuidanceConfig)
    value: ValueConfig = field(default_factory=ValueConfig)
    value_train: TrainConfig = field(default_factory=lambda: dataclasses.replace(_train(125_000), grad_accum=1))
    cbf: CBFConfig = field(default_factory=CBFConfig)
    evaluation: EvalConfig = field(default_factory=EvalConfig)
    replan: ReplanConfig = field(default_factory=ReplanConfig)
    generalisation: GeneralisationConfig = field(default_factory=GeneralisationConfig)
    rooms: RoomsConfig = field(default_factory=RoomsConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    policy_train: TrainConfig = field(default_factory=lambda: TrainConfig(
        steps={"h16": 5000 * _STEPS_PER_EPOCH["h16"], "h192": 200 * _STEPS_PER_EPOCH["h192"]}, batch_size=1024,
        lr={"h16": 1e-4, "h192": 5e-5}, warmup=500, ema_decay=0.9999, ema_every=1, ema_start=0,
        checkpoint_every=5000))
    # LTLDoG-R's PushT value models (the authors': H16 300 epochs at batch 4096, H192 5 at 2048)
    policy_value_train: TrainConfig = field(default_factory=lambda: TrainConfig(
        steps={"h16": 20_000, "h192": 2_000}, batch_size={"h16": 4096, "h192": 2048}, lr={"h16": 2e-4, "h192": 1e-5},
        warmup=1000, checkpoint_every=2000))
    # the project's position models on PushT (`pusht_positions`, LTLDoG-R with the formula read
    # exactly): the authors have none, so the paper profile trains them as its H192 value model
    policy_positions_train: TrainConfig = field(default_factory=lambda: TrainConfig(
        steps=2_000, batch_size=2048, lr=1e-4, warmup=1000, checkpoint_every=2000))

    def planner_for(self, maze_name: str) -> PlannerConfig:
        """The planner section resolved for one maze (its `knots` defined)."""
        return for_maze(self.planner, maze_name)

    def knots(self, maze_name: str) -> int:
        """Planned steps of the maze's plans: horizon_steps / stride."""
        return self.planner_for(maze_name).knots

    def override(self, **sections: dict) -> "Profile":
        """A copy with fields of sections changed, e.g. `override(sampling={"sampling_steps": 16})`;
        an unknown section or field is refused with the known ones."""
        changes = {}
        for section, fields in sections.items():
            if section == "name" or not hasattr(self, section):
                raise ValueError(f"unknown profile section {section!r}; known: {_sections()}")
            current = getattr(self, section)
            known = {f.name for f in dataclasses.fields(current)}
            unknown = sorted(set(fields) - known)
            if unknown:
                raise ValueError(f"unknown fields {unknown} of profile section {section!r}; known: {sorted(known)}")
            changes[section] = dataclasses.replace(current, **fields)
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        return as_data(self)


def parse_fields(pairs: list[str]) -> dict:
    """Command-line field overrides ["F=V", ...] as {F: V} (V a Python literal; bf16 as a bool)
    for `Profile.override`, e.g. `parse_fields(["batch_size=64", "down_dims=(32, 64, 128)"])`."""
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise ValueError(f"field override {pair!r} is not of the form FIELD=VALUE")
        out[key] = ast.literal_eval(value)
    if "bf16" in out:
        out["bf16"] = bool(out["bf16"])
    return out


def _sections() -> list[str]:
    return [f.name for f in dataclasses.fields(Profile) if f.name != "name"]


def _smoke() -> Profile:
    tiny = {m: 20 for m in MAZES}
    return Profile(
        "smoke", data=DataConfig(steps={m: 20_000 for m in MAZES}),
        planner=PlannerConfig(horizon_steps={m: 64 for m in MAZES}, stride=4, dim=8, dim_mults=(1, 2),
                              n_diffusion_steps=8),
        planner_train=TrainConfig(steps=tiny, batch_size=8, ema_start=0, checkpoint_every=10, eval_every=10,
                                  eval_batches=1),
        value=ValueConfig(windows=256),
        value_train=TrainConfig(steps={m: 10 for m in MAZES}, batch_size=8, ema_start=0, checkpoint_every=10,
                                eval_every=10, eval_batches=1),
        evaluation=EvalConfig(starts=8, formula_set=FormulaSetConfig(n=10), trials=2, avoid_groups=2, avoid_group_size=4,
                              pusht_starts=2),
        generalisation=GeneralisationConfig(train_per_shape=4, test_per_shape=2, trials=1),
        rooms=RoomsConfig(streams={"lab": (3000, 3000), "office": (3000, 3000)}, horizon_steps=64, train_steps=20,
                          goals=2, trials=1),
        policy=PolicyConfig(demos="expert", down_dims=(8, 16, 32), step_embed_dim=8, n_diffusion_steps=8),
        policy_train=TrainConfig(steps={"h16": 20, "h192": 20}, batch_size=8, ema_start=0, checkpoint_every=10,
                                 eval_every=10, eval_batches=1),
        policy_value_train=TrainConfig(steps=20, batch_size=8, ema_start=0, checkpoint_every=10, eval_every=10,
                                       eval_batches=1),
        policy_positions_train=TrainConfig(steps=20, batch_size=8, ema_start=0, checkpoint_every=10, eval_every=10,
                                           eval_batches=1))


def _laptop() -> Profile:
    # Data: all three paper-size streams take about 6.5 minutes on one core (benchmarks/README.md).
    # Planner: the paper's horizons at stride 16 with map features, a smaller U-Net, 256
    # diffusion steps sampled at 64, fp32 at batch 256 (7.5x the windows per second of stride 4,
    # batch 64, bf16 on this CPU); the lengths of the planner study, whose weights ship in
    # ltldog/weights/ (docs/planner-study.md): Large's 22,000 constant-rate steps end in a
    # 4,000-step cool-down (unguided plans cross a wall in 37%, against 96% at 8,000 steps).
    # Value models in fp32: bf16 autocast is 1.5-2.3x slower on a Xeon without bf16
    # instructions and 13-19x on an AMD EPYC (benchmarks/README.md).
    common = dict(batch_size=64, lr=1e-3, warmup=200, ema_start=500, checkpoint_every=500, bf16=False)
    return Profile(
        "laptop",
        planner=PlannerConfig(stride=16, dim=32, dim_mults=(1, 2, 4), n_diffusion_steps=256, prediction="v",
                              map_features=True),
        planner_train=TrainConfig(steps={"umaze": 4000, "medium": 18000, "large": 26000}, batch_size=256, lr=1e-3,
                                  warmup=200, ema_start=500, checkpoint_every=2000, eval_every=2000,
                                  cooldown={"umaze": 0, "medium": 0, "large": 4000}),
        sampling=SamplingConfig(sampling_steps=64),
        value=ValueConfig(windows=50_000),
        value_train=TrainConfig(steps={m: 6000 for m in MAZES}, **common),
        evaluation=EvalConfig(trials=2, avoid_groups=2),  # 2 groups of all 200 formulas; 2 x 100 avoidance trials
        # Closed loop: replans at the first plan's arrival time, by a planner trained on several
        # plan lengths (docs/closed-loop.md); Large's starts from the shipped planner (6,000
        # steps) and re-noises at 0.15 (its 800-step episodes replan more often: at 0.25 they
        # cost 5.8x the open-loop plan's denoiser rows).
        replan=ReplanConfig(horizon="arrival", goal_knots="lengths", warm_depth=_per_maze(0.25, 0.25, 0.15),
                            fine_tune=_per_maze(0, 0, 6000)),
        # Rooms: the paper's stream lengths; a 512-step horizon (the ordered formula kinds need it:
        # benchmarks/room_horizon.py), 10,000 planner steps (85 min of one core each, the two rooms
        # in parallel; the weights ship in ltldog/weights/: docs/rooms.md), 4 goals x 2 starts per
        # formula.
        rooms=RoomsConfig(train_steps=10_000, trials=2),
        # PushT policy: an eighth of the authors' widths, 3x their rate; both horizons on the
        # shipped 1006-episode expert set: H16 for 24,000 steps (the length picked on tuning
        # starts; it scores higher there than on the trimmed set at 18,000), H192 for 10,000
        # (on the 406-episode augmented set its held-out loss turned up by 10,000 steps at a
        # score of 0.20); the sizing study is in docs/pusht-policy.md (benchmarks/pusht_sizing.py).
        policy=PolicyConfig(demos="expert-1006", down_dims=(32, 64, 128), step_embed_dim=64),
        policy_train=TrainConfig(steps={"h16": 24000, "h192": 10000}, batch_size={"h16": 256, "h192": 64}, lr=3e-4,
                                 warmup=500, ema_decay=0.999, ema_every=1, ema_start=0,
                                 checkpoint_every={"h16": 6000, "h192": 2000}, eval_every={"h16": 6000, "h192": 2000}),
        # LTLDoG-R's PushT value models: H192's trained twice as long (Table IV's training column
        # 31.3% at 6,000 steps, 32.9% at 12,000, 35.4% in one batch of other noise; docs/pusht-ltl.md),
        # H16's as Table II ran it.
        policy_value_train=TrainConfig(steps={"h16": 6000, "h192": 12000}, batch_size=64, lr=1e-3, warmup=200, ema_start=500,
                                       checkpoint_every=2000, eval_every=2000),
        # the position models (`ltldog_r_positions`): a full U-Net, 0.26 s a step of one EPYC thread
        # at batch 64, so 4,000 steps (about 18 min)
        policy_positions_train=TrainConfig(steps=4000, batch_size=64, lr=1e-3, warmup=200, ema_start=500,
                                           checkpoint_every=2000, eval_every=1000))


PROFILES = {"smoke": _smoke(), "laptop": _laptop(), "paper": Profile("paper")}


def get_profile(name: str) -> Profile:
    """The profile called `name`; an unknown name lists the known ones."""
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; known profiles: {sorted(PROFILES)}")
    return PROFILES[name]

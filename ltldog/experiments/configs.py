"""Typed configs: each a frozen dataclass for one part of an experiment, and artifact keys.

A profile (`profiles.Profile`) is made of these sections. A field may hold one value or a
dict with one value per maze; `for_maze` resolves the dicts. An artifact's cache key is
`artifact_key(kind, **parts)`: the hash of exactly the resolved configs it is built from and
of `SCHEMA`, so a field added to a section enters every key that depends on that section,
and no list of fields is kept by hand.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from typing import Any, TypeVar

from ..ltl import Formula
from ..ltl.shapes import SHAPES

SCHEMA = 2  # bump when what an artifact holds changes without a config changing
MAZES = ("umaze", "medium", "large")

C = TypeVar("C")


def _per_maze(umaze, medium, large) -> dict:
    return {"umaze": umaze, "medium": medium, "large": large}


@dataclass(frozen=True)
class DataConfig:
    """The Maze2d stream: steps per maze (D4RL's commonly cited 1M / 2M / 4M; reference §5.4
    marks them unverified), the expert's action noise (D4RL v1 likely 0, Minari 0.5); or
    `streams`, the lengths of several streams (each its own reset)."""
    steps: int | dict[str, int] = field(default_factory=lambda: _per_maze(1_000_000, 2_000_000, 4_000_000))
    noise: float = 0.0
    recipe: str = "d4rl-waypoint-v2"
    # Several separate streams of these lengths instead of one of `steps` (the rooms, as the paper's
    # four per room); training windows never span two (`data.maze2d.concat_streams`).
    streams: tuple[int, ...] | dict[str, tuple[int, ...]] = field(default=(), metadata={"key": "unless_default"})


GOAL_KNOTS = ("last", "any", "lengths", "padded")


@dataclass(frozen=True)
class PlannerConfig:
    """Diffuser (reference/official-code.md §2): `horizon_steps` raw environment steps per
    plan; the network plans `knots = horizon_steps // stride` of them; the temporal U-Net
    (`dim`, `dim_mults`); the DDPM's `n_diffusion_steps` and what its network predicts:
    x0 (the authors' Maze2d Diffuser), epsilon or v. `map_features` (this project's option,
    not the authors'): the network also reads, per knot, the walls around its noisy position
    (`ltldog.models.map_features`). `goal_knots` (this project's option): which knot of a
    training window is pinned as its goal, "last" (Diffuser) or "any" (a random knot per batch,
    the knots after it free), so that a goal pinned inside a plan is honoured (the "pinned"
    closed-loop horizon, `ReplanConfig`), "lengths" (each batch's windows cut to a random
    length, the goal at the last knot: the "remaining" horizon's shorter plans) or "padded"
    (cut to any length and padded to one the U-Net takes by holding the goal: the
    "arrival_padded" horizon's plans of any length)."""
    horizon_steps: int | dict[str, int] = field(default_factory=lambda: _per_maze(256, 384, 512))
    stride: int = 1
    dim: int = 32
    dim_mults: tuple[int, ...] = (1, 4, 8)
    n_diffusion_steps: int = 256
    prediction: str = "x0"
    map_features: bool = False
    goal_knots: str = field(default="last", metadata={"key": "unless_default"})

    def __post_init__(self) -> None:
        if self.goal_knots not in GOAL_KNOTS:
            raise ValueError(f"PlannerConfig.goal_knots must be one of {GOAL_KNOTS}, got {self.goal_knots!r}")

    @property
    def knots(self) -> int:
        """Planned steps per plan (resolved configs only)."""
        if isinstance(self.horizon_steps, dict):
            raise TypeError("knots of a per-maze PlannerConfig: resolve it with for_maze first")
        return self.horizon_steps // self.stride


@dataclass(frozen=True)
class TrainConfig:
    """One training run of `ltldog.experiments.train.train`: Adam at a constant rate after a
    linear warm-up (falling linearly to zero over the last `cooldown` steps, if set), gradient
    accumulation, an EMA copy, checkpoints, bf16 autocast, and a held-out loss every
    `eval_every` steps over `eval_batches` batches. `warm_from` (a planner's): the cache name of
    a trained planner (`artifacts/models/NAME`, or its shipped weights) whose EMA weights the run
    starts from, with a fresh Adam ("": the network's seeded initialisation)."""
    steps: int | dict[str, int]
    batch_size: int
    lr: float = 2e-4
    warmup: int = 0
    grad_accum: int = 1
    ema_decay: float = 0.995
    ema_every: int = 10
    ema_start: int = 2000
    checkpoint_every: int = 500
    bf16: bool = False
    eval_every: int = 1000
    eval_batches: int = 4
    cooldown: int = field(default=0, metadata={"key": "unless_default"})
    warm_from: str | dict[str, str] = field(default="", metadata={"key": "unless_default"})


@dataclass(frozen=True)
class SamplingConfig:
    """The reverse process: `sampling_steps` evenly spaced diffusion steps (None: all, as the
    authors), DDIM's eta (1: DDPM), plans per batch."""
    sampling_steps: int | None = None
    eta: float = 1.0
    batch_size: int = 1000


@dataclass(frozen=True)
class PosteriorConfig:
    """LTLDoG-S (the authors': scale 10, 10 repeats, t_stopgrad 2; reference §5). The
    project's variant recomputes the gradient per repeat and has its own scale, chosen on
    formulas outside the evaluation set (benchmarks/guidance_sweep.py). The variants
    that judge the plan's path or its tracked execution (`ltldog_s_path`, `ltldog_s_tracked`)
    guide until the value exceeds `trace_margin` (world units), chosen the same way
    (benchmarks/guide_margin.py --trace path --tuning). `candidates`: the plans sampled per
    start by the selecting variants (`ltldog_s_tracked_select`), of which the one whose predicted
    execution satisfies the formula best is kept."""
    scale: float = 10.0
    n_guide_steps: int = 10
    t_stopgrad: int = 2
    scale_recompute: float = 1.0
    trace_margin: float = 0.05
    candidates: int = field(default=3, metadata={"key": "unless_default"})


@dataclass(frozen=True)
class PolicyConfig:
    """Diffusion Policy on PushT (`ltldog.models.conditional_unet`): the U-Net's `down_dims`,
    kernel, groups and step embedding; the DDPM's steps (epsilon prediction, squared-cosine
    schedule, clipping) and how many of them sampling visits; per task ("h16", "h192") where
    a dict. The authors': down_dims (256, 512, 1024), 256-d embedding, 100 steps for H16 and
    256 for H192, all of them sampled (reference/official-code.md §7). `demos`: the
    demonstration set trained on (`ltldog.data.pusht.DEMO_SETS` name or a path, per task where
    a dict); the authors train on their augmented set. `first_starts` (the project's option;
    None: the authors' every window): train only on windows that begin at one of each
    episode's first `first_starts` starts (`PolicyWindows`)."""
    demos: str | dict[str, str] = "augmented"
    down_dims: tuple[int, ...] = (256, 512, 1024)
    kernel: int = 5
    n_groups: int = 8
    step_embed_dim: int = 256
    n_diffusion_steps: int | dict[str, int] = field(default_factory=lambda: {"h16": 100, "h192": 256})
    sampling_steps: int | None | dict[str, int | None] = None
    first_starts: int | None | dict[str, int | None] = field(default=None, metadata={"key": "unless_default"})


@dataclass(frozen=True)
class LearnedGuidanceConfig:
    """LTLDoG-R and classifier guidance (the authors: scale 50, 10 repeats, t_stopgrad 2, and
    guiding a row until its predicted value is positive; `margin` > 0, the project's option:
    until it exceeds the margin)."""
    scale: float = 50.0
    n_guide_steps: int = 10
    t_stopgrad: int = 2
    margin: float = field(default=0.0, metadata={"key": "unless_default"})


@dataclass(frozen=True)
class TargetRecipe:
    """How a value model's targets are computed: `ltldog.ltl.evaluate` under `semantics` at
    `temperature` (near-hard) on clean windows."""
    semantics: str = "ltlf"
    temperature: float = 1e-3


@dataclass(frozen=True)
class ValueConfig:
    """LTLDoG-R's value model: the reduction of its trajectory features over time (`ValueNet`:
    "meanmax", the project's; "mean"; "flatten", the authors' Maze2d net; reference §6),
    how many training windows get targets (the authors: all), the target recipe, and the form
    formulas reach the graph encoder in ("as_written"; "until": F, G, W, R rewritten in Until,
    `ltldog.ltl.shapes.until_form`), and `model_seed`: another draw of the network's initial
    weights and training batches on the same targets (0: the run seed's own), to measure how
    much a result owes to one training."""
    pool: str = "meanmax"
    windows: int = 10**9
    targets: TargetRecipe = field(default_factory=TargetRecipe)
    graph_form: str = field(default="as_written", metadata={"key": "unless_default"})
    model_seed: int = field(default=0, metadata={"key": "unless_default"})


@dataclass(frozen=True)
class CBFConfig:
    """SafeDiffuser's RoS filter: class-K gain `k`, robust `margin`, superellipse `power`."""
    k: float = 1.0
    margin: float = 0.01
    power: int = 4


@dataclass(frozen=True)
class FormulaSetConfig:
    """The evaluation formulas, `n` of them, the first `train_share` the training set (LTLDoG-R
    trains on it), the rest held out. `source` "authors": the authors' Maze2d file (its first
    `authors_train` are their training set, the rest their held-out set; a smaller `n` takes
    the first of each); "sampler": `n` distinct seeded draws of `sampler` over a maze's regions."""
    source: str = "authors"
    n: int = 200
    train_share: float = 0.8
    sampler: str = "Until_1_2_1_1"
    authors_set: str = "maze2d_until"
    authors_train: int = 160


@dataclass(frozen=True)
class C2Config:
    """Controller C2's PD law, clip(p_gain (waypoint - pos) - d_gain vel, -1, 1), moving to
    the next waypoint within `threshold`. The paper gives no gains and the authors' code has
    no C2; p_gain 30 reaches the goal on every feasible U-Maze plan while tracking closer
    than C1 (benchmarks/README.md, "Controller C2's speed"); `GENTLE_C2` (p_gain 10, the
    data expert's gain) reaches none in time."""
    p_gain: float = 30.0
    d_gain: float = 1.0
    threshold: float = 0.1


GENTLE_C2 = C2Config(p_gain=10.0)


FIRST_PLANNERS = ("replanner", "planner")
DECIDED_POLICIES = ("replan", "keep")
HORIZON_POLICIES = ("pinned", "remaining", "within", "arrival", "arrival_rounded", "arrival_padded", "fixed")


@dataclass(frozen=True)
class ReplanConfig:
    """Closed-loop execution (`ltldog.experiments.replan`, this project's, not the paper's):
    `period` environment steps executed between replans (a multiple of the planner's stride);
    `warm_depth`: the fraction of the diffusion steps a replan re-noises the rest of the
    previous plan to (1.0: every replan starts from pure noise); `horizon`: where a replan puts
    the goal: "pinned" (the planner's trained length, the goal pinned at the knot of the
    episode's end, the knots after it free and unjudged), "remaining" (the plan shortened to
    the episode's remaining steps, rounded up to what the U-Net takes), "within" (rounded down
    instead, so the goal is due before the episode ends; for a planner trained on several
    lengths, `PlannerConfig.goal_knots="lengths"`), "arrival" (the goal due when the first plan
    had it: a replan plans exactly the steps left when that is a length the U-Net takes, else
    the current plan goes on; for such a planner too), "arrival_rounded" (a replan every
    period, the plan length the U-Net takes nearest after that arrival time), "arrival_padded"
    (a replan every period with exactly the steps left to that arrival, padded to a length the
    U-Net takes by holding the goal; for a planner trained with `goal_knots="padded"`) or
    "fixed" (the whole horizon ahead at every replan). `goal_knots`: the planner the closed
    loop plans with, the profile's with `PlannerConfig.goal_knots` set to this ("lengths":
    trained on several plan lengths, so that every replan's length is in distribution;
    "padded": on every length, padded). `first_plan`: which planner plans each episode's first
    plan: "replanner" (that one) or "planner" (the profile's own, so the first plan is the
    open-loop plan and only the replans come from the replanning planner). `fine_tune`: for a
    maze where it is above 0, the replanning planner is not trained from scratch but from the
    open-loop planner's weights, that many steps at a rate falling linearly to zero.
    `decided`: what an episode whose formula is decided (true or false) does at a replan,
    "replan" (an unguided plan to the goal) or "keep" (it goes on with its current plan, at no
    cost). `candidates`: the plans a selecting method samples per start at each replan (0: as
    many as for the first plan, `PosteriorConfig.candidates`)."""
    period: int = 32
    warm_depth: float | dict[str, float] = 0.25
    horizon: str = "remaining"
    goal_knots: str = field(default="last", metadata={"key": "unless_default"})
    first_plan: str = field(default="replanner", metadata={"key": "unless_default"})
    fine_tune: int | dict[str, int] = field(default=0, metadata={"key": "unless_default"})
    decided: str = field(default="replan", metadata={"key": "unless_default"})
    candidates: int = field(default=0, metadata={"key": "unless_default"})

    def __post_init__(self) -> None:
        if self.candidates < 0:
            raise ValueError(f"ReplanConfig.candidates must be 0 (the first plan's) or more, got {self.candidates}")
        if self.decided not in DECIDED_POLICIES:
            raise ValueError(f"ReplanConfig.decided must be one of {DECIDED_POLICIES}, got {self.decided!r}")
        if self.first_plan not in FIRST_PLANNERS:
            raise ValueError(f"ReplanConfig.first_plan must be one of {FIRST_PLANNERS}, got {self.first_plan!r}")
        depths = self.warm_depth.values() if isinstance(self.warm_depth, dict) else [self.warm_depth]
        if self.period < 1 or not all(0.0 < d <= 1.0 for d in depths) or self.horizon not in HORIZON_POLICIES:
            raise ValueError(f"ReplanConfig needs period >= 1, 0 < warm_depth <= 1 and horizon one of "
                             f"{HORIZON_POLICIES}, got {self}")


@dataclass(frozen=True)
class GeneralisationConfig:
    """The formula-shape generalisation protocol (`ltldog.experiments.generalisation`, this
    project's): LTLDoG-R trains on the first `train_per_shape` seeded instances of each of
    `train_shapes` (`ltldog.ltl.shapes`); it is tested on `test_per_shape` instances of each
    of `test_shapes`, which it never saw, and on `test_per_shape` further instances of each
    training shape (the same-shape split), each planned `trials` times from seeded starts."""
    train_shapes: tuple[str, ...] = ("until", "sequence", "visit_all")
    test_shapes: tuple[str, ...] = ("always_not", "reach_avoid", "avoid_sequence")
    train_per_shape: int = 60
    test_per_shape: int = 20
    trials: int = 2

    def __post_init__(self) -> None:
        unknown = sorted(set(self.train_shapes + self.test_shapes) - set(SHAPES))
        if unknown or set(self.train_shapes) & set(self.test_shapes):
            raise ValueError(f"GeneralisationConfig needs known, disjoint train and test shapes; unknown {unknown}, "
                             f"both {sorted(set(self.train_shapes) & set(self.test_shapes))}")


@dataclass(frozen=True)
class RoomsConfig:
    """The rooms study (`ltldog.experiments.rooms`, the paper's robot-navigation study in
    simulation): per room the lengths of its data streams (the paper's four per room), the
    planner's horizon and training steps (the rest of the profile's planner), `goals` goal
    cells drawn per room, and `trials` random starts per (formula, goal)."""
    streams: dict[str, tuple[int, ...]] = field(default_factory=lambda: {
        "lab": (11_000, 19_000, 110_000, 120_000), "office": (11_000, 107_000, 60_000, 130_000)})
    horizon_steps: int = 512
    train_steps: int | dict[str, int] = 125_000  # one for both rooms, or {room: steps}
    goals: int = 4
    trials: int = 3


@dataclass(frozen=True)
class EvalConfig:
    """Evaluation sizes: random starts for unguided checks; the formula set and trials per
    formula; avoidance groups x trials per group (paper: 10 x 100); controller C2's law; the
    PushT test starts (the authors': seeds 100000 on, 50 of them)."""
    starts: int = 100
    formula_set: FormulaSetConfig = field(default_factory=FormulaSetConfig)
    trials: int = 10
    avoid_groups: int = 10
    avoid_group_size: int = 100
    c2: C2Config = field(default_factory=C2Config)
    pusht_starts: int = 50
    pusht_first_seed: int = 100_000

    def pusht_seeds(self, n: int | None = None) -> list[int]:
        """The first `n` PushT test starts' seeds (default: `pusht_starts` of them)."""
        return list(range(self.pusht_first_seed, self.pusht_first_seed + (n or self.pusht_starts)))


def for_maze(config: C, maze_name: str) -> C:
    """`config` with every per-maze dict field (nested configs too) replaced by its value for
    `maze_name`."""
    changes = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if isinstance(value, dict):
            if maze_name not in value:
                raise ValueError(f"{type(config).__name__}.{f.name} has no value for maze {maze_name!r} "
                                 f"(it has {sorted(value)})")
            changes[f.name] = value[maze_name]
        elif dataclasses.is_dataclass(value):
            changes[f.name] = for_maze(value, maze_name)
    return dataclasses.replace(config, **changes)


def as_data(value: Any) -> Any:
    """A config (or a dict / list of them) as plain JSON data, each config tagged with its type;
    formulas as their text; fields marked `metadata={"key": False}` (labels) left out, and those
    marked `metadata={"key": "unless_default"}` (options added later) left out at their
    default, so adding one keeps every existing cache key."""
    if isinstance(value, Formula):
        return str(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"type": type(value).__name__,
                **{f.name: as_data(getattr(value, f.name)) for f in dataclasses.fields(value)
                   if _in_key(f, getattr(value, f.name))}}
    if isinstance(value, dict):
        return {str(k): as_data(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [as_data(v) for v in value]
    return value


def _in_key(f: dataclasses.Field, value: Any) -> bool:
    marked = f.metadata.get("key", True)
    return marked is True or (marked == "unless_default" and value != f.default)


def config_hash(data: Any) -> str:
    """12 hex digits of the SHA-256 of `as_data(data)`'s canonical JSON."""
    text = json.dumps(as_data(data), sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def artifact_identity(kind: str, **parts: Any) -> dict:
    """What an artifact of `kind` is made from, as JSON data (stored beside it)."""
    return as_data({"schema": SCHEMA, "kind": kind, **parts})


def artifact_key(kind: str, **parts: Any) -> str:
    """The cache key of an artifact of `kind` built from exactly `parts` (configs, names, seeds)."""
    return config_hash(artifact_identity(kind, **parts))

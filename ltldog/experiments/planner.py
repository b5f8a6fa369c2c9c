"""The planner seam: a trained policy that plans a batch from starts, optionally guided.

`Planner` holds a trained Diffuser, its normaliser, the task (a `Maze`), the sampling
settings and the device; `planner.plan(starts, guide, seed=...)` returns world plans. Tables,
figures and guide factories take a `Planner` instead of its parts. PushT's Diffusion Policy
implements the same `Policy` protocol (observations instead of starts).

`ensure_planner(profile, maze_name, seed)` builds it through the artifact cache (trained if
missing; an interrupted training resumes).
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Protocol, Sequence

import numpy as np
import torch

from .. import __version__
from ..data.windows import ACTION_DIM, OBS_DIM, TRANSITION_DIM, Normalizer, WindowDataset
from ..envs import maze2d
from ..envs.control import WallBounds, c1_tracked, point_mass_model
from ..envs.maze2d import Maze
from ..guidance import Guide, best_of, sample
from ..integrity import usable, verified_file
from ..ltl import Formula, evaluate
from ..models.diffusion import Cond, GaussianDiffusion
from ..models.loading import load_weights
from ..models.map_features import N_FEATURES as N_MAP_FEATURES, MapFeatures
from ..models.temporal import TemporalUnet
from ..paths import artifacts
from . import seeds, shipped
from .artifacts import ArtifactMismatch, build_command, build_lock, dataset_identity, ensure_dataset, load_checkpoint
from .configs import MAZES, PlannerConfig, SamplingConfig, artifact_identity, config_hash, for_maze
from .maze_planning import upsample_plans
from .profiles import Profile
from .train import diffusion_loss, seeded, train, window_batches

TRACES = ("knots", "path", "tracked", "tracked_walls")
GuideFactory = Callable[[np.ndarray], Guide]  # batch rows -> the guide of those rows
RefinerFactory = Callable[[np.ndarray], Callable[[torch.Tensor, Cond], torch.Tensor]]


@dataclass(frozen=True)
class Selection:
    """Best of `candidates` plans per start: `score(index)` maps the normalised plans of batch
    rows `index` (n, H, 6) to (n,) scores, higher is better; each start keeps its best."""
    candidates: int
    score: Callable[[np.ndarray], Callable[[torch.Tensor], np.ndarray]]

    def __post_init__(self) -> None:
        if self.candidates < 1:
            raise ValueError(f"a selection needs at least one candidate, got {self.candidates}")


class Policy(Protocol):
    """What a table needs of a trained policy: plans (B, H, state) from a batch of starts."""

    def plan(self, starts: np.ndarray, guide: GuideFactory | None = None, refiner: RefinerFactory | None = None,
             *, seed: int, progress: bool = False, desc: str = "planning") -> np.ndarray: ...


@dataclass
class Planner:
    """A trained Diffuser for one maze. Plans are normalised (B, knots, 6) = [action (2),
    observation (x, y, vx, vy)]; `normalizer` maps them to world units. `stride`: raw steps
    between knots; `max_knot_step`: the longest knot-to-knot position step of the training
    windows (normalised), for refinement; `identity`: what the cached model was built from;
    `goal_knot`: the knot the goal is pinned at (None: the last; the knots after it are free,
    or with `hold_goal` pinned to the goal too, and `positions`, so every formula value, ends
    there)."""

    diffusion: GaussianDiffusion
    normalizer: Normalizer
    maze: Maze
    sampling: SamplingConfig
    stride: int = 1
    max_knot_step: float | None = None
    identity: dict = dataclasses.field(default_factory=dict)
    device: str | torch.device = "cpu"
    goal_knot: int | None = None
    hold_goal: bool = False

    def __post_init__(self) -> None:
        self.diffusion = self.diffusion.to(self.device).eval()

    @property
    def knots(self) -> int:
        return self.diffusion.knots

    def with_knots(self, knots: int) -> "Planner":
        """The same planner planning `knots` knots (goal pinned at the last)."""
        return dataclasses.replace(self, diffusion=self.diffusion.with_knots(knots))

    def with_goal_at(self, knot: int, *, hold: bool = False) -> "Planner":
        """The same planner with the goal pinned at `knot` (1 .. knots - 1) instead of the last
        knot: the plan keeps its length, and its formula values read knots 0 .. `knot`. `hold`:
        the goal is pinned at every knot after it as well (as a planner trained with
        `goal_knots="padded"` saw its padded windows); else those knots are free."""
        if not 1 <= knot < self.knots:
            raise ValueError(f"goal knot {knot} is outside 1 .. {self.knots - 1}")
        last = knot == self.knots - 1
        return dataclasses.replace(self, goal_knot=None if last else knot, hold_goal=hold and not last)

    @property
    def goal_index(self) -> int:
        """The knot the goal is pinned at."""
        return self.knots - 1 if self.goal_knot is None else self.goal_knot

    @property
    def knot_multiple(self) -> int:
        """What a plan's knot count must be a multiple of (the U-Net's downsampling)."""
        net = self.diffusion.model
        return 2 ** getattr(net, "n_downsamples", getattr(getattr(net, "net", None), "n_downsamples", 0))

    def on(self, maze: Maze) -> "Planner":
        """The same planner with `maze`'s propositions (e.g. its avoidance blocks)."""
        return dataclasses.replace(self, maze=maze)

    def conditions(self, starts: np.ndarray) -> Cond:
        """Inpainting targets: each start state (B, 4) at knot 0, the goal with zero velocity at
        `goal_index` (the last knot unless pinned earlier; with `hold_goal`, every knot from it on)."""
        obs = self.normalizer["observation"]
        goal = np.broadcast_to(np.r_[self.maze.goal_xy, 0.0, 0.0], starts.shape)
        norm = lambda s: torch.tensor(obs.normalize(np.asarray(s, dtype=float)), dtype=torch.float32)  # noqa: E731
        goal_knots = range(self.goal_index, self.knots) if self.hold_goal else [self.goal_index]
        target = norm(goal).to(self.device)
        return {0: norm(starts).to(self.device), **{k: target for k in goal_knots}}

    def positions(self, x: torch.Tensor) -> torch.Tensor:
        """(B, H, 6) normalised plans -> (B, H, 2) world xy, differentiable (clipped as Diffuser);
        with the goal pinned inside the plan, only the knots up to it."""
        return self._world(x, "position")

    def _world(self, x: torch.Tensor, name: str) -> torch.Tensor:
        """Field `name` of (B, H, 6) normalised plans in world units, differentiable (clipped as
        Diffuser); with the goal pinned inside the plan, only the knots up to it."""
        if self.goal_knot is not None:
            x = x[..., : self.goal_knot + 1, :]
        return self.normalizer[name].unnormalize(x[..., self.normalizer.fields[name]])

    def trace(self, x: torch.Tensor, kind: str = "knots") -> torch.Tensor:
        """(B, H, 6) normalised plans -> (B, T, 2) world xy of their trace `kind` (`formula_value`)."""
        if kind == "knots":
            return self.positions(x)
        if kind == "path":
            return upsample_plans(self.positions(x), self.stride)
        states = upsample_plans(self._world(x, "observation"), self.stride)
        walls = self.wall_bounds if kind == "tracked_walls" else None
        return c1_tracked(states, point_mass_model(self.maze.name), walls)[..., :2]

    @functools.cached_property
    def wall_bounds(self) -> WallBounds:
        """The maze's walls for the "tracked_walls" trace, built once per planner (`on` makes a
        new one)."""
        return WallBounds.of(self.maze)

    def normalised(self, plans: np.ndarray) -> torch.Tensor:
        """(B, H, 4) world states -> (B, H, 6) normalised plans, actions zero (the inverse of
        `world` up to the actions, which no controller reads)."""
        fields = self.normalizer.fields
        x = np.zeros(plans.shape[:-1] + (self.diffusion.transition_dim,), dtype=np.float32)
        x[..., fields["observation"]] = self.normalizer["observation"].normalize(np.asarray(plans, dtype=float))
        return torch.from_numpy(x).to(self.device)

    def world(self, x: torch.Tensor) -> np.ndarray:
        """(B, H, 6) normalised -> (B, H, 4) world states (x, y, vx, vy)."""
        return self.normalizer.unnormalize(x.detach().cpu().numpy())[..., self.normalizer.fields["observation"]]

    def formula_value(self, formulas: Formula | Sequence[Formula], *, temperature: float = 1e-3,
                      semantics: str = "ltlf", trace: str = "knots"):
        """`value(x0, rows=None)`: x0 (n, H, 6) normalised -> (n,) soft formula value of the plan's
        `trace`; `rows` picks each row's formula when `formulas` has one per batch element.
        Traces (`TRACES`): "knots", the planned positions; "path", the knots interpolated to every
        raw step (`maze_planning.upsample_plans`, what controller C1 is given; the same as the
        knots at stride 1); "tracked", the positions C1 reaches tracking that path under a
        linear point-mass model (`control.c1_tracked`); "tracked_walls", the same model stopped
        by the walls (`control.WallBounds`)."""
        if trace not in TRACES:
            raise ValueError(f"trace must be one of {TRACES}, got {trace!r}")
        props = list(self.maze.regions)
        per_row = not isinstance(formulas, Formula)

        def value(x0: torch.Tensor, rows: torch.Tensor | None = None) -> torch.Tensor:
            chosen = [formulas[i] for i in rows.tolist()] if per_row and rows is not None else formulas
            return evaluate(chosen, self.maze.label(self.trace(x0, trace)), props, temperature=temperature,
                            semantics=semantics)

        return value

    def plan(self, starts: np.ndarray, guide: GuideFactory | None = None, refiner: RefinerFactory | None = None,
             *, seed: int, progress: bool = False, desc: str = "planning", init: np.ndarray | None = None,
             init_step: int | None = None, select: Selection | None = None) -> np.ndarray:
        """World plans (B, H, 4) from `starts` (B, 4) to the maze goal, sampled in batches of
        `sampling.batch_size` with noise from `seed`. `guide(index)` returns the guide of the
        batch rows `index` (so each chunk gets its own rows' formulas); `refiner(index)` a
        function (x, cond) -> x applied to the sampled plans. `init` (B, H, 4) world plans to
        warm-start from, noised to diffusion step `init_step` (`guidance.sample`). `select`:
        sample `select.candidates` plans per start (their rows repeat the start's index, so
        guides and scores read its formula) and keep the best scored."""
        if init is not None:
            init = self.normalised(init)
        out = []
        gen = torch.Generator(device=self.device).manual_seed(seed)
        k = 1 if select is None else select.candidates
        size = max(1, self.sampling.batch_size // k)
        for lo in range(0, len(starts), size):
            index = np.arange(lo, min(lo + size, len(starts)))
            rows = np.repeat(index, k)
            cond = self.conditions(starts[rows])
            x = sample(self.diffusion, cond, None if guide is None else guide(rows),
                       sampling_steps=self.sampling.sampling_steps, eta=self.sampling.eta, generator=gen,
                       progress=progress, desc=f"{desc} {lo // size + 1}/{-(-len(starts) // size)}",
                       init=None if init is None else init[rows], init_step=init_step)
            if refiner is not None:
                x = refiner(rows)(x, cond)
            if k > 1:
                x = best_of(x, select.score(rows)(x), k)
            out.append(self.world(x))
        return np.concatenate(out)


def build_diffusion(config: PlannerConfig, maze: Maze | None = None,
                    normalizer: Normalizer | None = None) -> GaussianDiffusion:
    """The untrained Diffuser of a resolved planner config (with `map_features`, of `maze`,
    reading positions through `normalizer`)."""
    extra = N_MAP_FEATURES if config.map_features else 0
    net = TemporalUnet(transition_dim=TRANSITION_DIM, dim=config.dim, dim_mults=tuple(config.dim_mults),
                       extra_inputs=extra)
    if config.map_features:
        if maze is None or normalizer is None:
            raise ValueError("a planner with map_features needs its maze and normalizer")
        position = normalizer["position"]
        net = MapFeatures(net, maze.map, normalizer.fields["position"], position.low, position.high)
    return GaussianDiffusion(net, knots=config.knots, observation_dim=OBS_DIM, action_dim=ACTION_DIM,
                             n_diffusion_steps=config.n_diffusion_steps, prediction=config.prediction)


def planner_identity(profile: Profile, maze_name: str, seed: int = 0) -> dict:
    """What the profile's planner for `maze_name` is built from (its cache key hashes it)."""
    return artifact_identity("diffuser", maze=maze_name, data=dataset_identity(profile, maze_name, seed),
                             planner=for_maze(profile.planner, maze_name),
                             train=for_maze(profile.planner_train, maze_name), seed=seed)


def planner_folder(profile: Profile, maze_name: str, seed: int = 0):
    """(cache folder, identity) of the profile's planner for `maze_name`."""
    identity = planner_identity(profile, maze_name, seed)
    return artifacts() / "models" / f"diffuser-{maze_name}-{config_hash(identity)}", identity


def with_goal_knots(profile: Profile, goal_knots: str) -> Profile:
    """`profile` with `PlannerConfig.goal_knots` set to `goal_knots` (itself if already so)."""
    if goal_knots == profile.planner.goal_knots:
        return profile
    return profile.override(planner={"goal_knots": goal_knots})


def replanning_profile(profile: Profile) -> Profile:
    """`profile` with the planner the closed loop plans with (`PlannerConfig.goal_knots` set to
    `replan.goal_knots`, e.g. a planner trained on several plan lengths); on the mazes of
    `replan.fine_tune` trained from the open-loop planner's weights for that many steps (the
    rate falling linearly to zero) instead of from scratch."""
    derived = with_goal_knots(profile, profile.replan.goal_knots)
    tuned, tc = profile.replan.fine_tune, profile.planner_train
    tuned = tuned if isinstance(tuned, dict) else {m: tuned for m in MAZES}
    tuned = {m: steps for m, steps in tuned.items() if steps > 0}
    if not tuned or derived is profile:
        return derived
    mazes = sorted((set(tc.steps) if isinstance(tc.steps, dict) else set(MAZES)) | set(tuned))

    def per_maze(name: str, new) -> dict:
        value = getattr(tc, name)
        return {m: new(m) if m in tuned else (value[m] if isinstance(value, dict) else value) for m in mazes}

    return derived.override(planner_train={
        "steps": per_maze("steps", tuned.get), "cooldown": per_maze("cooldown", tuned.get),
        "warmup": per_maze("warmup", lambda m: 0),
        "warm_from": per_maze("warm_from", lambda m: planner_folder(profile, m)[0].name)})


def ensure_planner(profile: Profile, maze_name: str, seed: int = 0, *, device: str | torch.device = "cpu",
                   progress: bool = True) -> Planner:
    """The profile's trained planner for `maze_name` on `device`, trained if missing.

    Training resumes from `<dir>/train.pt` if an earlier run was interrupted; the final model
    is `<dir>/model.pt` (identity, EMA weights, normaliser, losses).
    """
    folder, identity = planner_folder(profile, maze_name, seed)
    final = folder / "model.pt"
    rebuild = build_command(profile, f"planner:{maze_name}")
    with build_lock(folder):
        if not usable(final, rebuild) and not (shipped.enabled() and shipped.restore(folder)):
            _train_planner(profile, maze_name, seed, identity, folder, progress)
        return load_planner(final, profile.sampling, identity, rebuild=rebuild, device=device)


def _train_planner(profile: Profile, maze_name: str, seed: int, identity: dict, folder, progress: bool) -> None:
    """Train the planner of `identity` into `folder` (resuming or extending a run)."""
    config = for_maze(profile.planner, maze_name)
    tc = for_maze(profile.planner_train, maze_name)
    stream = ensure_dataset(profile, maze_name, seed, progress=progress)
    maze = maze2d.make(maze_name)
    dataset = WindowDataset(stream, maze, config.knots, config.stride)
    train_index, held_out = dataset.split()
    diffusion = seeded(seeds.stream(seed, "init", "diffuser", maze_name), lambda: build_diffusion(config, maze, dataset.normalizer))
    meta, train_seed = {"model": identity}, seeds.stream(seed, "train", "diffuser", maze_name)
    extend, warm, warm_from = shipped.continuation(folder, tc, train_seed, meta, identity)
    if tc.warm_from and extend is None and warm is None and not (folder / "train.pt").exists():
        warm, warm_from = _trained_weights(tc.warm_from, dataset.normalizer)
    multiple = 2 ** (len(config.dim_mults) - 1)  # the temporal U-Net's downsampling
    state = train(diffusion, window_batches(dataset, train_index, config.goal_knots, multiple), diffusion_loss, tc,
                  folder / "train.pt", seed=train_seed, meta=meta,
                  held_out=window_batches(dataset, held_out, config.goal_knots, multiple), progress=progress,
                  extend=extend, warm_from=warm_from)
    with verified_file(folder / "model.pt") as tmp:
        torch.save({"config": identity, "ema": state["ema"], "losses": state["losses"],
                    "warm_start": None if warm is None else warm.name,
                    "held_out_losses": state["held_out_losses"], "normalizer": dataset.normalizer.state_dict(),
                    "max_knot_step": max_knot_step(dataset), "stride": config.stride, "version": __version__,
                    "steps_per_second": state["steps_per_second"]}, tmp)


def _trained_weights(name: str, normalizer: Normalizer) -> tuple[Path, tuple[dict, int]]:
    """(cache folder, (float32 EMA weights, step 0)) of the trained planner cached as `name` (restored
    from its shipped weights if the cache lacks it, even where shipped weights are off: they are
    that very planner), for a run that starts from it (`TrainConfig.warm_from`); refused if it is
    missing or was trained on other data."""
    source = artifacts() / "models" / name
    final = source / "model.pt"
    if not final.exists() and not shipped.restore(source):
        raise FileNotFoundError(f"TrainConfig.warm_from names planner {name!r}, which is neither in {source.parent} "
                                f"nor shipped: build it first (`python -m ltldog.experiments.build planner:MAZE`)")
    state = torch.load(final, weights_only=True)
    if state["normalizer"] != normalizer.state_dict():
        raise ArtifactMismatch(f"planner {name!r} (TrainConfig.warm_from) was trained on other data than this run's")
    return source, (shipped.float32(state["ema"]), 0)


def max_knot_step(dataset: WindowDataset) -> float:
    """The largest knot-to-knot position step of the training windows, normalised units."""
    pos = dataset.normalizer.normalize(dataset.data)[:, dataset.normalizer.fields["position"]]
    return float(np.linalg.norm(pos[dataset.stride:] - pos[:-dataset.stride], axis=1).max())


def load_planner(path, sampling: SamplingConfig = SamplingConfig(), identity: dict | None = None, *,
                 rebuild: str | None = None, device: str | torch.device = "cpu") -> Planner:
    """The planner saved at `path`; refused if damaged (`DamagedArtifact`, naming the command
    `rebuild`) or if `identity` is given and differs from the stored one."""
    state = load_checkpoint(path, identity, rebuild=rebuild)
    stored = state["config"]
    config = PlannerConfig(**{k: v for k, v in stored["planner"].items() if k != "type"})
    normalizer, maze = Normalizer.from_state_dict(state["normalizer"]), maze2d.make(stored["maze"])
    diffusion = build_diffusion(dataclasses.replace(config, dim_mults=tuple(config.dim_mults)), maze, normalizer)
    load_weights(diffusion, state["ema"])
    return Planner(diffusion, normalizer, maze,
                   sampling, stride=state["stride"], max_knot_step=state["max_knot_step"], identity=stored,
                   device=device)


__all__ = ["ArtifactMismatch", "Planner", "Policy", "Selection", "build_diffusion", "ensure_planner", "load_planner", "replanning_profile",
           "planner_identity", "with_goal_knots"]

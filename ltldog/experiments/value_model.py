"""LTLDoG-R's value model: its spec, targets, training through the cache, the guide's value function.

A `ValueModelSpec` is everything a trained value model is a function of (its `TargetSpec`,
kind, net size, pooling, noise schedule, training config); `value_model_spec(profile, task)`
makes it from a profile and a `Task` (a maze's regions and the formulas it trains on).
Targets are `ltldog.ltl.evaluate` values under the spec's `TargetRecipe` (default: semantics
"ltlf", temperature 1e-3, near-hard) of clean training windows for each training formula,
computed once per `TargetSpec` and cached. The model reads x_t = q(x_t | x_0) at a uniform
random step with start and goal re-applied and regresses the target (MSE), or, as the Table VI
ablation, classifies its sign (logistic loss).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from tqdm import tqdm

from .. import __version__
from ..data.windows import ACTION_DIM, TRANSITION_DIM, WindowDataset, endpoint_conditions
from ..envs import maze2d
from ..integrity import DamagedArtifact, discard, usable, verified_file
from ..ltl import Formula, batch_graphs, evaluate, vocabulary
from ..ltl.compose import combine, decompose
from ..ltl.shapes import GRAPH_FORMS
from ..models.diffusion import apply_conditioning, q_sample, register_forward_schedule
from ..models.loading import load_weights
from ..models.regressor import ValueNet
from ..paths import artifacts
from . import seeds
from .artifacts import build_lock, ensure_dataset, load_checkpoint
from .configs import (
    DataConfig, LearnedGuidanceConfig, TargetRecipe, TrainConfig, ValueConfig, artifact_identity, config_hash,
    for_maze)
from .profiles import Profile
from .train import seeded, shorter_run, sibling_runs, train

VALIDATION_WINDOWS = 1024  # held-out windows whose targets the training loop's held-out loss uses


@dataclass(frozen=True)
class Task:
    """A maze with the propositions of `regions` ("ltl": p0..p5; "avoid": the blocks) and the
    formulas a value model for it trains on."""
    maze_name: str
    regions: str
    train_formulas: tuple[Formula, ...]

    def __post_init__(self) -> None:
        if self.regions not in ("ltl", "avoid"):
            raise ValueError(f"regions must be 'ltl' or 'avoid', got {self.regions!r}")

    def maze(self) -> maze2d.Maze:
        world = maze2d.make(self.maze_name)
        return world.avoidance() if self.regions == "avoid" else world


@dataclass(frozen=True)
class TargetSpec:
    """A value model's targets: `recipe` values of `windows` training windows for `formulas`."""
    maze_name: str
    regions: str
    data: DataConfig
    knots: int
    stride: int
    windows: int
    formulas: tuple[Formula, ...]
    recipe: TargetRecipe
    seed: int


@dataclass(frozen=True)
class ValueModelSpec:
    """Everything a trained value model is a function of (its cache key hashes it);
    `profile_name` only labels the rebuild command."""
    targets: TargetSpec
    kind: str  # "regressor" (LTLDoG-R) or "classifier" (the Table VI ablation)
    dim: int
    dim_mults: tuple[int, ...]
    pool: str
    n_diffusion_steps: int
    train: TrainConfig
    profile_name: str = field(default="", metadata={"key": False})
    graph_form: str = field(default="as_written", metadata={"key": "unless_default"})
    model_seed: int = field(default=0, metadata={"key": "unless_default"})

    def __post_init__(self) -> None:
        if self.graph_form not in GRAPH_FORMS:
            raise ValueError(f"graph_form must be one of {sorted(GRAPH_FORMS)}, got {self.graph_form!r}")

    @property
    def job(self) -> str:
        """The `ltldog.experiments.build` job (KIND:MAZE[:POOL]) that trains it."""
        head = "avoid" if self.targets.regions == "avoid" else self.kind
        return f"{head}:{self.targets.maze_name}:{self.pool}"


def value_model_spec(profile: Profile, task: Task, kind: str = "regressor", seed: int = 0, *,
                     pool: str | None = None, graph_form: str | None = None) -> ValueModelSpec:
    """The spec of the profile's value model of `kind` for `task` (`pool`, `graph_form` None:
    the profile's)."""
    if kind not in ("regressor", "classifier"):
        raise ValueError(f"kind must be 'regressor' or 'classifier', got {kind!r}")
    planner = for_maze(profile.planner, task.maze_name)
    value: ValueConfig = profile.value
    targets = TargetSpec(task.maze_name, task.regions, for_maze(profile.data, task.maze_name), planner.knots,
                         planner.stride, value.windows, tuple(task.train_formulas), value.targets, seed)
    return ValueModelSpec(targets, kind, planner.dim, tuple(planner.dim_mults), pool or value.pool,
                          planner.n_diffusion_steps, for_maze(profile.value_train, task.maze_name), profile.name,
                          graph_form or value.graph_form, value.model_seed)


def window_subset(index: np.ndarray, n: int) -> np.ndarray:
    """n of the windows `index` spread evenly over them (all of them if there are fewer)."""
    if len(index) == 0:
        raise ValueError("no windows to choose from")
    return index[np.unique(np.linspace(0, len(index) - 1, min(n, len(index))).round().astype(int))]


def compute_targets(dataset: WindowDataset, maze, formulas: Sequence[Formula], index: np.ndarray,
                    recipe: TargetRecipe = TargetRecipe(), *, chunk: int = 4096, progress: bool = True) -> np.ndarray:
    """(len(index), len(formulas)) float32 formula values of the clean windows `index`."""
    props = list(maze.regions)
    positions = dataset.normalizer.fields["position"]
    out = np.empty((len(index), len(formulas)), dtype=np.float32)
    for lo in tqdm(range(0, len(index), chunk), desc="value targets", disable=not progress):
        rows = index[lo : lo + chunk]
        xy = dataset.normalizer.unnormalize(dataset.batch(rows))[..., positions]
        labels = maze.label(torch.as_tensor(xy, dtype=torch.float32))
        with torch.no_grad():
            for k, f in enumerate(formulas):
                out[lo : lo + len(rows), k] = evaluate(f, labels, props, temperature=recipe.temperature,
                                                       semantics=recipe.semantics).numpy()
    return out


class ValueModel(nn.Module):
    """A ValueNet reading trajectories noised by the planner's schedule; `kind` "regressor" or
    "classifier"; formulas reach its graph encoder in `graph_form` (`ltldog.ltl.shapes`)."""

    def __init__(self, net: ValueNet, *, n_diffusion_steps: int, kind: str = "regressor",
                 graph_form: str = "as_written") -> None:
        super().__init__()
        if kind not in ("regressor", "classifier"):
            raise ValueError(f"kind must be 'regressor' or 'classifier', got {kind!r}")
        self.net, self.kind, self.n_diffusion_steps = net, kind, n_diffusion_steps
        self.graph_form = graph_form
        register_forward_schedule(self, n_diffusion_steps)

    def graphs(self, formulas: Sequence[Formula], props: Sequence[str]):
        """The formula graphs the encoder reads, of `formulas` in this model's graph form."""
        return batch_graphs([GRAPH_FORMS[self.graph_form](f) for f in formulas], list(props))

    def noisy(self, x0: torch.Tensor, cond, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """x_t ~ q(x_t | x0) at steps t (B,) with the start and goal `cond` re-applied."""
        x_t = q_sample(x0, t, noise, self.sqrt_alphas_cumprod, self.sqrt_one_minus_alphas_cumprod)
        return apply_conditioning(x_t, cond, ACTION_DIM)

    def loss(self, batch, generator=None) -> torch.Tensor:
        x0, cond, graph, formula, target = batch
        t = torch.randint(0, self.n_diffusion_steps, (x0.shape[0],), generator=generator)
        x_t = self.noisy(x0, cond, t, torch.randn(x0.shape, generator=generator))
        pred = self.net(x_t, t, self.net.formula(graph)[formula])
        if self.kind == "classifier":
            return F.binary_cross_entropy_with_logits(pred, (target > 0).float())
        return F.mse_loss(pred, target)


def build_value_model(spec: ValueModelSpec, n_formula_features: int) -> ValueModel:
    net = ValueNet(transition_dim=TRANSITION_DIM, n_formula_features=n_formula_features, dim=spec.dim,
                   dim_mults=spec.dim_mults, pool=spec.pool, knots=spec.targets.knots)
    return ValueModel(net, n_diffusion_steps=spec.n_diffusion_steps, kind=spec.kind, graph_form=spec.graph_form)


def value_model_folder(spec: ValueModelSpec):
    """(cache folder, identity) of the value model `spec`."""
    identity = artifact_identity("ltldog-r", spec=spec)
    return artifacts() / "value_models" / f"{spec.kind}-{spec.targets.maze_name}-{config_hash(identity)}", identity


def _rebuild(spec: ValueModelSpec) -> str:
    return f"python -m ltldog.experiments.build {spec.job} --profile {spec.profile_name or '<profile>'}"


def saved_value_model(spec: ValueModelSpec) -> dict:
    """The stored `model.pt` dict of a trained value model (losses, held-out losses,
    steps_per_second, ...); a damaged one is refused (`DamagedArtifact`, with the command that rebuilds it)."""
    folder, identity = value_model_folder(spec)
    return load_checkpoint(folder / "model.pt", identity, rebuild=_rebuild(spec))


def _stream_names(spec: ValueModelSpec) -> tuple:
    """The names of the model's init and train seed streams (a `model_seed` adds one)."""
    names = (f"value-{spec.kind}", spec.targets.maze_name)
    return names + ((f"model-seed-{spec.model_seed}",) if spec.model_seed else ())


def ensure_value_model(spec: ValueModelSpec, *, progress: bool = True) -> ValueModel:
    """The trained (EMA) value model of `spec`, built through the cache."""
    folder, identity = value_model_folder(spec)
    final = folder / "model.pt"
    task = Task(spec.targets.maze_name, spec.targets.regions, spec.targets.formulas)
    n_features = len(vocabulary(list(task.maze().regions)))
    init = seeds.stream(spec.targets.seed, "init", *_stream_names(spec))
    model = seeded(init, lambda: build_value_model(spec, n_features))
    rebuild = _rebuild(spec)
    with build_lock(folder):
        if not usable(final, rebuild):
            _train_value_model(model, spec, task, identity, folder, progress)
        load_weights(model, load_checkpoint(final, identity, rebuild=rebuild)["ema"])
    return model.eval()


def _windows(spec: ValueModelSpec, task: Task, progress: bool) -> WindowDataset:
    # the dataset's key reads only the profile's data section (and its name the rebuild command)
    targets = spec.targets
    profile = Profile(spec.profile_name or "<profile>", data=targets.data)
    stream = ensure_dataset(profile, targets.maze_name, targets.seed, progress=progress)
    return WindowDataset(stream, task.maze(), targets.knots, targets.stride)


def value_targets(spec: TargetSpec, windows: WindowDataset, task: Task, index: np.ndarray, *,
                  progress: bool = True) -> np.ndarray:
    """The targets of `spec` for windows `index`, cached (shared by the regressor and the classifier)."""
    path = artifacts() / "value_targets" / f"{spec.maze_name}-{config_hash(artifact_identity('targets', spec=spec))}.npy"
    with build_lock(path):
        targets = _cached_targets(path, (len(index), len(spec.formulas)), None)
        if targets is None:
            targets = compute_targets(windows, task.maze(), spec.formulas, index, spec.recipe, progress=progress)
            with verified_file(path) as tmp:
                with open(tmp, "wb") as fh:
                    np.save(fh, targets)
    return targets


def _train_value_model(model: ValueModel, spec: ValueModelSpec, task: Task, identity: dict, folder,
                       progress: bool) -> None:
    """Targets (cached) and training of `model` into `folder`, with a held-out loss on
    windows of paths the model never sees."""
    windows = _windows(spec, task, progress)
    train_part, held_part = windows.split()
    index = window_subset(train_part, spec.targets.windows)
    targets = value_targets(spec.targets, windows, task, index, progress=progress)
    held = window_subset(held_part, VALIDATION_WINDOWS)
    held_targets = compute_targets(windows, task.maze(), spec.targets.formulas, held, spec.targets.recipe,
                                   progress=False)
    graph = model.graphs(spec.targets.formulas, task.maze().regions)

    def batches(idx: np.ndarray, values: np.ndarray):
        def draw(rng: np.random.Generator, size: int):
            w = rng.integers(len(idx), size=size)
            k = rng.integers(values.shape[1], size=size)
            x0 = torch.from_numpy(windows.batch(idx[w]))
            return x0, endpoint_conditions(x0), graph, torch.from_numpy(k), torch.from_numpy(values[w, k])
        return draw

    meta, train_seed = {"model": identity}, seeds.stream(spec.targets.seed, "train", *_stream_names(spec))
    state = train(model, batches(index, targets), lambda m, batch, gen: m.loss(batch, gen), spec.train,
                  folder / "train.pt", seed=train_seed, meta=meta, held_out=batches(held, held_targets),
                  progress=progress,
                  extend=shorter_run(sibling_runs(folder), spec.train, train_seed, meta))
    with verified_file(folder / "model.pt") as tmp:
        torch.save({"config": identity, "ema": state["ema"], "losses": state["losses"],
                    "held_out_losses": state["held_out_losses"],
                    "steps_per_second": state["steps_per_second"], "version": __version__}, tmp)


def _cached_targets(path, shape: tuple[int, int], rebuild: str | None) -> np.ndarray | None:
    """The value targets at `path` if they are sound and of `shape`, else None (a damaged or
    misshapen file is moved aside)."""
    if not usable(path, rebuild):
        return None
    targets = np.load(path)
    if targets.shape == shape:
        return targets
    discard(path, DamagedArtifact(path, f"shape {targets.shape}, expected {shape}", rebuild))
    return None


@torch.no_grad()
def validate(model: ValueModel, dataset: WindowDataset, maze, formulas: Sequence[Formula],
             index: np.ndarray, steps: Sequence[int], *, seed: int = 0,
             batch_size: int = 2048, compositional: bool = False) -> list[dict]:
    """Error of `model` on windows `index` x `formulas` at each diffusion step in `steps`, the
    model read as the guide reads it (`compositional`: `composed_value_fn`).

    The windows are noised to step t as in training (start and goal re-applied). Rows:
    {"t", "mse" (regressor only), "sign_accuracy" (share of pairs whose predicted sign is the
    target's), "balanced_accuracy" (the mean of the sign accuracies on satisfying and on violating
    pairs: 0.5 for any constant guess), "positive_share" (of the targets), "n"}; the targets are
    `compute_targets`'.
    """
    targets = compute_targets(dataset, maze, formulas, index, progress=False)  # the default recipe
    value = noisy_value_fn(model, formulas, list(maze.regions), compositional=compositional)
    w, k = (a.ravel() for a in np.meshgrid(np.arange(len(index)), np.arange(len(formulas)), indexing="ij"))
    gen = torch.Generator().manual_seed(seed)
    rows = []
    for t in steps:
        sq_err, agree, agree_pos = 0.0, 0, 0
        for lo in range(0, len(w), batch_size):
            ww, kk = w[lo : lo + batch_size], k[lo : lo + batch_size]
            x0 = torch.from_numpy(dataset.batch(index[ww]))
            tt = torch.full((len(ww),), int(t))
            x_t = model.noisy(x0, endpoint_conditions(x0), tt, torch.randn(x0.shape, generator=gen))
            pred = value(x_t, tt, torch.from_numpy(kk)).numpy()
            target = targets[ww, kk]
            sq_err += float(((pred - target) ** 2).sum())
            agree += int(((pred > 0) == (target > 0)).sum())
            agree_pos += int(((pred > 0) & (target > 0)).sum())
        n_pos = int((targets > 0).sum())  # (w, k) covers every pair
        recall_pos = agree_pos / n_pos if n_pos else float("nan")
        recall_neg = (agree - agree_pos) / (len(w) - n_pos) if len(w) > n_pos else float("nan")
        row = {"t": int(t), "sign_accuracy": agree / len(w), "n": len(w),
               "balanced_accuracy": float(np.nanmean([recall_pos, recall_neg])),
               "positive_share": n_pos / len(w)}  # a constant guess scores max(p, 1 - p)
        if model.kind == "regressor":
            row["mse"] = sq_err / len(w)
        rows.append(row)
    return rows


def noisy_value_fn(model: ValueModel, formulas: Sequence[Formula], props: Sequence[str], *,
                   compositional: bool = False):
    """`value_fn(x_t, t, rows)` for RegressorGuide / ClassifierGuide, one formula per batch row
    (`compositional`: each read as `composed_value_fn` does)."""
    if compositional:
        return composed_value_fn(model, formulas, props)
    unique = list(dict.fromkeys(formulas))
    position = {f: k for k, f in enumerate(unique)}
    device = next(model.parameters()).device
    row = torch.tensor([position[f] for f in formulas], device=device)
    with torch.no_grad():
        embedding = model.net.formula(model.graphs(unique, props).to(device))[row]

    def value(x_t: torch.Tensor, t: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
        return model.net(x_t, t, embedding[rows])

    return value


def composed_value_fn(model: ValueModel, formulas: Sequence[Formula], props: Sequence[str]):
    """`noisy_value_fn`'s reading of each row's formula as the exact Boolean combination (min,
    max, negation) of the model's values of its temporal atoms (`ltldog.ltl.compose`): the model
    need only have learnt the atoms."""
    parts = [decompose(f) for f in formulas]
    if any(not atoms for _, atoms in parts):
        raise ValueError(f"a constant formula has no atom to read: {[str(f) for f, (_, a) in zip(formulas, parts) if not a]}")
    width = max(len(atoms) for _, atoms in parts)
    # row r's atoms are rows r * width + j of the plain reading, padded with its first atom
    # (combine never reads the padding)
    atom_value = noisy_value_fn(model, [a for _, atoms in parts for a in atoms + atoms[:1] * (width - len(atoms))],
                                props)
    skeletons = list(dict.fromkeys(s for s, _ in parts))
    device = next(model.parameters()).device
    skeleton_of = torch.tensor([skeletons.index(s) for s, _ in parts], device=device)
    offsets = torch.arange(width, device=device)

    def value(x_t: torch.Tensor, t: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
        x = x_t.unsqueeze(1).expand(-1, width, *x_t.shape[1:]).reshape(-1, *x_t.shape[1:])
        ids = (rows.unsqueeze(1) * width + offsets).reshape(-1)
        atom_values = atom_value(x, t.repeat_interleave(width), ids).view(len(rows), width)
        out = torch.empty(len(rows), dtype=atom_values.dtype, device=atom_values.device)
        kinds = skeleton_of[rows]
        for k in kinds.unique().tolist():
            mask = kinds == k
            out[mask] = combine(skeletons[k], atom_values[mask])
        return out

    return value


def clean_value_fn(model: ValueModel, formulas: Sequence[Formula], props: Sequence[str], *,
                   compositional: bool = False):
    """`value_fn(x0, rows)` for PosteriorGuide: the value model at t = 0 (a clean plan)."""
    noisy = noisy_value_fn(model, formulas, props, compositional=compositional)
    return lambda x0, rows: noisy(x0, torch.zeros(len(rows), dtype=torch.long, device=x0.device), rows)


def learned_guides(model: ValueModel, maze, formulas: Sequence[Formula], settings: LearnedGuidanceConfig, *,
                   compositional: bool = False):
    """`guide(index)` factory (see `Planner.plan`): LTLDoG-R, or classifier guidance when the
    model is a classifier, for per-row formulas (`compositional`: read as `composed_value_fn`)."""
    from ..guidance import ClassifierGuide, RegressorGuide

    cls = ClassifierGuide if model.kind == "classifier" else RegressorGuide
    props = list(maze.regions)

    def make(index: np.ndarray):
        return cls(noisy_value_fn(model, [formulas[i] for i in index], props, compositional=compositional),
                   scale=settings.scale, n_guide_steps=settings.n_guide_steps, t_stopgrad=settings.t_stopgrad,
                   margin=settings.margin)

    return make

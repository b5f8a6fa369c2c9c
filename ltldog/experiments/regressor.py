"""LTLDoG-R's value model: targets, training through the cache, and the guide's value function.

Targets are `ltldog.ltl.evaluate` values (semantics "ltlf", temperature 1e-3: near-hard) of
clean dataset windows for each training formula, computed once per (windows, formulas) and
cached. The model reads x_t = q(x_t | x_0) at a uniform random step with start and goal
re-applied and regresses the target (MSE), or, as the Table VI ablation, classifies its sign
(logistic loss).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from tqdm.auto import tqdm

from .. import __version__
from ..data.windows import ACTION_DIM, WindowDataset, endpoint_conditions
from ..envs import maze2d
from ..integrity import DamagedArtifact, discard, usable, verified_file
from ..ltl import Formula, batch_graphs, evaluate, vocabulary
from ..models.diffusion import apply_conditioning, q_sample
from ..models.helpers import cosine_beta_schedule
from ..models.regressor import ValueNet
from ..paths import artifacts
from .artifacts import build_command, build_lock, config_hash, ensure_dataset, load_checkpoint
from .profiles import Profile
from .train import TrainConfig, seeded, shorter_run, train


TRAIN_PART = (0.0, 0.9)  # the value model trains on windows of the first 90% of the stream
VALIDATION_PART = (0.9, 1.0)  # and is validated on the last 10% (other episodes)


def window_subset(dataset: WindowDataset, n: int, part: tuple[float, float] = (0.0, 1.0)) -> np.ndarray:
    """Indices of n windows spread evenly over the fraction `part` of the dataset (all of
    them if it has fewer). Windows are ordered as the stream, so parts hold other paths."""
    lo, hi = (int(round(f * len(dataset))) for f in part)  # windows lo .. hi - 1
    if hi <= lo:
        raise ValueError(f"part {part} of {len(dataset)} windows is empty")
    return np.unique(np.linspace(lo, hi - 1, min(n, hi - lo)).round().astype(int))


def compute_targets(dataset: WindowDataset, maze, formulas: Sequence[Formula], index: np.ndarray,
                    *, semantics: str = "ltlf", temperature: float = 1e-3, chunk: int = 4096,
                    progress: bool = True) -> np.ndarray:
    """(len(index), len(formulas)) float32 formula values of the clean windows `index`."""
    props = list(maze.regions)
    out = np.empty((len(index), len(formulas)), dtype=np.float32)
    for lo in tqdm(range(0, len(index), chunk), desc="value targets", disable=not progress):
        rows = index[lo : lo + chunk]
        xy = dataset.normalizer.unnormalize(dataset.batch(rows))[..., ACTION_DIM : ACTION_DIM + 2]
        labels = maze.label(torch.as_tensor(xy, dtype=torch.float32))
        with torch.no_grad():
            for k, f in enumerate(formulas):
                out[lo : lo + len(rows), k] = evaluate(f, labels, props, temperature=temperature,
                                                       semantics=semantics).numpy()
    return out


class ValueModel(nn.Module):
    """A ValueNet with the planner's noise schedule; `kind` "regressor" or "classifier"."""

    def __init__(self, net: ValueNet, *, n_timesteps: int, kind: str = "regressor") -> None:
        super().__init__()
        if kind not in ("regressor", "classifier"):
            raise ValueError(f"kind must be 'regressor' or 'classifier', got {kind!r}")
        self.net, self.kind, self.n_timesteps = net, kind, n_timesteps
        abar = torch.cumprod(1 - cosine_beta_schedule(n_timesteps), dim=0)
        self.register_buffer("sqrt_alphas_cumprod", abar.sqrt())
        self.register_buffer("sqrt_one_minus_alphas_cumprod", (1 - abar).sqrt())

    def noisy(self, x0: torch.Tensor, cond, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """x_t ~ q(x_t | x0) at steps t (B,) with the start and goal `cond` re-applied."""
        x_t = q_sample(x0, t, noise, self.sqrt_alphas_cumprod, self.sqrt_one_minus_alphas_cumprod)
        return apply_conditioning(x_t, cond, ACTION_DIM)

    def loss(self, batch, generator=None) -> torch.Tensor:
        x0, cond, graph, formula, target = batch
        t = torch.randint(0, self.n_timesteps, (x0.shape[0],), generator=generator)
        x_t = self.noisy(x0, cond, t, torch.randn(x0.shape, generator=generator))
        pred = self.net(x_t, t, self.net.formula(graph)[formula])
        if self.kind == "classifier":
            return F.binary_cross_entropy_with_logits(pred, (target > 0).float())
        return F.mse_loss(pred, target)


def regressor_train_config(profile: Profile, maze: str, seed: int) -> TrainConfig:
    return TrainConfig(steps=profile.regressor_train_steps[maze], batch_size=profile.batch_size,
                       lr=profile.regressor_lr, warmup=profile.warmup, ema_start=profile.ema_start,
                       checkpoint_every=profile.checkpoint_every, bf16=profile.bf16, seed=seed)


def task_maze(maze: str, regions: str = "ltl") -> maze2d.Maze:
    """Maze `maze` with the propositions of `regions`: "ltl" (p0..p5) or "avoid" (the blocks)."""
    if regions not in ("ltl", "avoid"):
        raise ValueError(f"regions must be 'ltl' or 'avoid', got {regions!r}")
    world = maze2d.make(maze)
    return world.avoidance() if regions == "avoid" else world


def regressor_config(profile: Profile, maze: str, formulas: Sequence[Formula], seed: int,
                     kind: str, regions: str = "ltl", pool: str | None = None) -> dict:
    pool = pool or profile.value_pool
    return {**({"regions": regions} if regions != "ltl" else {}), **({"pool": pool} if pool != "mean" else {}),
            "kind": f"ltldog-r-{kind}",
            "train": vars(regressor_train_config(profile, maze, seed)), "maze": maze, "knots": profile.knots(maze),
            "stride": profile.stride, "dim": profile.dim, "dim_mults": list(profile.dim_mults),
            "n_diffusion_steps": profile.n_diffusion_steps, "windows": profile.regressor_windows,
            "formulas": [str(f) for f in formulas], "targets": "ltlf@1e-3", "seed": seed,
            "data_steps": profile.steps_for(maze), "data_noise": profile.data_noise}


def regressor_folder(profile: Profile, maze: str, formulas: Sequence[Formula], seed: int = 0, *,
                     kind: str = "regressor", regions: str = "ltl", pool: str | None = None):
    config = regressor_config(profile, maze, formulas, seed, kind, regions, pool)
    return artifacts() / "regressors" / f"{kind}-{maze}-{config_hash(config)}", config


def value_model_job(profile: Profile, maze: str, kind: str = "regressor", regions: str = "ltl",
                    pool: str | None = None) -> str:
    """The `ltldog.experiments.build` job (KIND:MAZE[:POOL]) that trains this value model."""
    head = "avoid" if regions == "avoid" else kind
    return f"{head}:{maze}" + (f":{pool}" if pool and pool != profile.value_pool else "")


def saved_regressor(profile: Profile, maze: str, formulas: Sequence[Formula], seed: int = 0, *,
                    kind: str = "regressor", regions: str = "ltl", pool: str | None = None) -> dict:
    """The stored `model.pt` dict of a trained value model (losses, steps_per_second, ...);
    a damaged one is refused (`DamagedArtifact`, with the command that rebuilds it)."""
    folder, config = regressor_folder(profile, maze, formulas, seed, kind=kind, regions=regions, pool=pool)
    rebuild = build_command(profile, value_model_job(profile, maze, kind, regions, pool))
    return load_checkpoint(folder / "model.pt", config, rebuild=rebuild)


def ensure_regressor(profile: Profile, maze: str, formulas: Sequence[Formula], seed: int = 0, *,
                     kind: str = "regressor", regions: str = "ltl", pool: str | None = None,
                     progress: bool = True) -> ValueModel:
    """The trained (EMA) value model for the training `formulas` over the maze's `regions`
    ("ltl": p0..p5; "avoid": the avoidance blocks), reducing the trajectory features over time
    by `pool` (see `ValueNet`; None: the profile's `value_pool`), built through the cache."""
    pool = pool or profile.value_pool
    folder, config = regressor_folder(profile, maze, formulas, seed, kind=kind, regions=regions, pool=pool)
    final = folder / "model.pt"
    n_features = len(vocabulary(list(task_maze(maze, regions).regions)))
    model = seeded(seed, lambda: ValueModel(
        ValueNet(transition_dim=6, n_formula_features=n_features, dim=profile.dim,
                 dim_mults=profile.dim_mults, pool=pool, horizon=profile.knots(maze)),
        n_timesteps=profile.n_diffusion_steps, kind=kind))
    rebuild = build_command(profile, value_model_job(profile, maze, kind, regions, pool))
    with build_lock(folder):
        if not usable(final, rebuild):
            _train_value_model(model, profile, maze, formulas, seed, config, folder, kind, progress, regions,
                               rebuild)
        model.load_state_dict(load_checkpoint(final, config, rebuild=rebuild)["ema"])
    return model.eval()


def _train_value_model(model: ValueModel, profile: Profile, maze: str, formulas: Sequence[Formula],
                       seed: int, config: dict, folder, kind: str, progress: bool,
                       regions: str = "ltl", rebuild: str | None = None) -> None:
    """Targets (cached, shared by both kinds) and training of `model` into `folder`."""
    final = folder / "model.pt"
    world = task_maze(maze, regions)
    windows = WindowDataset(ensure_dataset(profile, maze, seed, progress=progress), world,
                            profile.knots(maze), profile.stride)
    index = window_subset(windows, profile.regressor_windows, TRAIN_PART)
    shared = {k: config[k] for k in ("regions", "maze", "knots", "stride", "windows", "formulas", "targets",
                                      "seed", "data_steps", "data_noise") if k in config}
    targets_path = artifacts() / "value_targets" / f"{maze}-{config_hash(shared)}.npy"  # both kinds
    with build_lock(targets_path):  # shared by the regressor and the classifier
        targets = _cached_targets(targets_path, (len(index), len(formulas)), rebuild)
        if targets is None:
            targets = compute_targets(windows, world, formulas, index, progress=progress)
            with verified_file(targets_path) as tmp:
                with open(tmp, "wb") as fh:
                    np.save(fh, targets)
    graph = batch_graphs(list(formulas), list(world.regions))

    def draw(rng: np.random.Generator, size: int):
        w = rng.integers(len(index), size=size)
        k = rng.integers(len(formulas), size=size)
        x0 = torch.from_numpy(windows.batch(index[w]))
        return x0, endpoint_conditions(x0), graph, torch.from_numpy(k), torch.from_numpy(targets[w, k])

    tc = regressor_train_config(profile, maze, seed)
    meta = {"model": config}
    state = train(model, draw, lambda m, batch, gen: m.loss(batch, gen), tc, folder / "train.pt",
                  meta=meta, progress=progress,
                  extend=shorter_run(folder.parent.glob(f"{kind}-{maze}-*"),
                                     {"train": vars(tc), **meta}, tc.steps))
    with verified_file(final) as tmp:
        torch.save({"config": config, "ema": state["ema"], "losses": state["losses"],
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
             batch_size: int = 2048) -> list[dict]:
    """Error of `model` on windows `index` x `formulas` at each diffusion step in `steps`.

    The windows are noised to step t as in training (start and goal re-applied). Rows:
    {"t", "mse" (regressor only), "sign_accuracy" (share of pairs whose predicted sign is the
    target's), "positive_share" (of the targets), "n"}; the targets are `compute_targets`'.
    """
    targets = compute_targets(dataset, maze, formulas, index, progress=False)
    graph = batch_graphs(list(formulas), list(maze.regions))
    embedding = model.net.formula(graph)
    w, k = (a.ravel() for a in np.meshgrid(np.arange(len(index)), np.arange(len(formulas)), indexing="ij"))
    gen = torch.Generator().manual_seed(seed)
    rows = []
    for t in steps:
        sq_err, agree = 0.0, 0
        for lo in range(0, len(w), batch_size):
            ww, kk = w[lo : lo + batch_size], k[lo : lo + batch_size]
            x0 = torch.from_numpy(dataset.batch(index[ww]))
            tt = torch.full((len(ww),), int(t))
            x_t = model.noisy(x0, endpoint_conditions(x0), tt, torch.randn(x0.shape, generator=gen))
            pred = model.net(x_t, tt, embedding[torch.from_numpy(kk)]).numpy()
            target = targets[ww, kk]
            sq_err += float(((pred - target) ** 2).sum())
            agree += int(((pred > 0) == (target > 0)).sum())
        row = {"t": int(t), "sign_accuracy": agree / len(w), "n": len(w),
               "positive_share": float((targets > 0).mean())}  # a constant guess scores max(p, 1 - p)
        if model.kind == "regressor":
            row["mse"] = sq_err / len(w)
        rows.append(row)
    return rows


def noisy_value_fn(model: ValueModel, formulas: Sequence[Formula], props: Sequence[str]):
    """`value_fn(x_t, t, rows)` for RegressorGuide / ClassifierGuide, one formula per batch row."""
    unique = list(dict.fromkeys(formulas))
    position = {f: k for k, f in enumerate(unique)}
    device = next(model.parameters()).device
    row = torch.tensor([position[f] for f in formulas], device=device)
    with torch.no_grad():
        embedding = model.net.formula(batch_graphs(unique, list(props)).to(device))[row]

    def value(x_t: torch.Tensor, t: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
        return model.net(x_t, t, embedding[rows])

    return value


def learned_guides(model: ValueModel, maze, formulas: Sequence[Formula], **guide_kwargs):
    """`guide(index)` factory (see `maze_planning.plan`): LTLDoG-R, or classifier guidance
    when the model is a classifier, for per-row formulas."""
    from ..guidance import ClassifierGuide, RegressorGuide

    cls = ClassifierGuide if model.kind == "classifier" else RegressorGuide
    props = list(maze.regions)

    def make(index: np.ndarray):
        return cls(noisy_value_fn(model, [formulas[i] for i in index], props), **guide_kwargs)

    return make

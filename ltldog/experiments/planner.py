"""The Diffuser planner of a profile: building it, training it through the cache, loading it."""
from __future__ import annotations

import torch

from .. import __version__
from ..data.windows import LimitsNormalizer, WindowDataset
from ..envs import maze2d
from ..integrity import usable, verified_file
from ..models.diffusion import GaussianDiffusion
from ..models.temporal import TemporalUnet
from ..paths import artifacts
from .artifacts import (
    ArtifactMismatch, build_command, build_lock, config_hash, dataset_config, ensure_dataset, load_checkpoint)
from .profiles import Profile
from .train import TrainConfig, diffusion_loss, seeded, shorter_run, train, window_batches

OBS_DIM, ACTION_DIM = 4, 2


def model_config(profile: Profile, maze: str, seed: int) -> dict:
    """The planner's identity (hashed for its cache folder). The key "prediction" appears
    only for v-prediction, so the hashes of x0 and epsilon models made before it stay valid."""
    return {"kind": "diffuser", "data": dataset_config(profile, maze, seed), "maze": maze,
            "knots": profile.knots(maze), "stride": profile.stride, "dim": profile.dim,
            "dim_mults": list(profile.dim_mults), "n_diffusion_steps": profile.n_diffusion_steps,
            "predict_epsilon": profile.prediction == "epsilon", "seed": seed,
            **({"prediction": "v"} if profile.prediction == "v" else {})}


def train_config(profile: Profile, maze: str, seed: int) -> TrainConfig:
    return TrainConfig(steps=profile.train_steps[maze], batch_size=profile.batch_size,
                       lr=profile.lr, warmup=profile.warmup, grad_accum=profile.grad_accum, ema_start=profile.ema_start,
                       checkpoint_every=profile.checkpoint_every, bf16=profile.bf16, seed=seed)


def build_diffusion(config: dict) -> GaussianDiffusion:
    net = TemporalUnet(transition_dim=OBS_DIM + ACTION_DIM, dim=config["dim"],
                       dim_mults=tuple(config["dim_mults"]))
    return GaussianDiffusion(net, horizon=config["knots"], observation_dim=OBS_DIM,
                             action_dim=ACTION_DIM, n_timesteps=config["n_diffusion_steps"],
                             prediction=config.get("prediction") or (
                                 "epsilon" if config["predict_epsilon"] else "x0"))


def planner_folder(profile: Profile, maze: str, seed: int = 0):
    """(cache folder, config) of the profile's planner for `maze`."""
    config = {**model_config(profile, maze, seed), "train": vars(train_config(profile, maze, seed))}
    return artifacts() / "models" / f"diffuser-{maze}-{config_hash(config)}", config


def ensure_model(profile: Profile, maze: str, seed: int = 0, *, progress: bool = True):
    """(EMA diffusion in eval mode, normaliser) for the profile's maze, trained if missing.

    Training resumes from `<dir>/train.pt` if an earlier run was interrupted; the final
    model is `<dir>/model.pt` (config, EMA weights, normaliser).
    """
    folder, config = planner_folder(profile, maze, seed)
    final = folder / "model.pt"
    rebuild = build_command(profile, f"planner:{maze}")
    with build_lock(folder):
        if not usable(final, rebuild):
            _train_model(profile, maze, seed, config, folder, progress)
        return load_model(final, config, rebuild=rebuild)


def _train_model(profile: Profile, maze: str, seed: int, config: dict, folder, progress: bool) -> None:
    """Train the diffusion model of `config` into `folder` (resuming or extending a run)."""
    final = folder / "model.pt"
    stream = ensure_dataset(profile, maze, seed, progress=progress)
    dataset = WindowDataset(stream, maze2d.make(maze), config["knots"], profile.stride)
    tc = train_config(profile, maze, seed)
    diffusion = seeded(tc.seed, lambda: build_diffusion(config))
    meta = {"model": config}
    state = train(diffusion, window_batches(dataset, ACTION_DIM), diffusion_loss, tc,
                  folder / "train.pt", meta=meta, progress=progress,
                  extend=shorter_run(folder.parent.glob(f"diffuser-{maze}-*"),
                                     {"train": vars(tc), **meta}, tc.steps))
    with verified_file(final) as tmp:
        torch.save({"config": config, "ema": state["ema"], "losses": state["losses"],
                    "normalizer": dataset.normalizer.state_dict(), "version": __version__,
                    "steps_per_second": state["steps_per_second"]}, tmp)


def load_model(path, config: dict | None = None, *, rebuild: str | None = None):
    """Load `model.pt`; refuse it if it is damaged (`DamagedArtifact`, naming the command
    `rebuild`) or if `config` is given and differs from the stored one."""
    state = load_checkpoint(path, config, rebuild=rebuild)
    diffusion = build_diffusion(state["config"])
    diffusion.load_state_dict(state["ema"])
    return diffusion.eval(), LimitsNormalizer.from_state_dict(state["normalizer"])


__all__ = ["ArtifactMismatch", "build_diffusion", "ensure_model", "load_model", "model_config"]

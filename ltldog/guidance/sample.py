"""The one reverse-diffusion loop every method uses.

`sample(diffusion, cond, guide)` denoises a whole batch (e.g. 200 formulas x 10 trials, each
element with its own start, goal and formula) from pure noise. At each step t -> s the guide
may move x_t (`before_step`; LTLDoG-R and classifier guidance act here, on the noisy
trajectory), then the loop predicts x0, takes the DDPM (or DDIM / respaced) step and
re-applies the conditioning, then the guide may move x_s (`after_step`; LTLDoG-S acts here,
through the denoiser). Unguided Diffuser, LTLDoG-S, LTLDoG-R, classifier guidance and
SafeDiffuser differ only in the guide object.
"""
from __future__ import annotations

import numpy as np
import torch
from tqdm import tqdm

from ..models.diffusion import Cond, GaussianDiffusion, apply_conditioning


class Guide:
    """A guide's two hooks; the defaults leave the sample alone."""

    def before_step(self, diffusion: GaussianDiffusion, x_t: torch.Tensor, t: int,
                    cond: Cond) -> torch.Tensor:
        return x_t

    def after_step(self, diffusion: GaussianDiffusion, x_t: torch.Tensor, x_s: torch.Tensor,
                   t: int, s: int, cond: Cond) -> torch.Tensor:
        return x_s


def timesteps(n_diffusion_steps: int, sampling_steps: int | None = None) -> list[int]:
    """Descending diffusion steps to visit: all of them, or `sampling_steps` evenly spaced."""
    if sampling_steps is None or sampling_steps >= n_diffusion_steps:
        return list(range(n_diffusion_steps - 1, -1, -1))
    if sampling_steps < 1:
        raise ValueError(f"sampling_steps must be >= 1, got {sampling_steps}")
    grid = torch.linspace(n_diffusion_steps - 1, 0, sampling_steps).round().long().tolist()
    return sorted(set(grid), reverse=True)


def sample(diffusion: GaussianDiffusion, cond: Cond, guide: Guide | None = None, *,
           sampling_steps: int | None = None, eta: float = 1.0, generator: torch.Generator | None = None,
           progress: bool = False, desc: str = "reverse diffusion", batch: int | None = None,
           init: torch.Tensor | None = None, init_step: int | None = None) -> torch.Tensor:
    """Plans (B, H, transition), B = the batch of `cond` values (each (B, obs_dim)), or
    `batch` when nothing is pinned (Diffusion Policy: `cond` = {}, the observations bound
    to the network by `diffusion.bound`). A warm start: `init` (B, H, transition), a clean
    batch (e.g. the rest of earlier plans), is noised to diffusion step `init_step` and only
    the visited steps below it are taken (SDEdit), instead of starting from pure noise."""
    first = next(iter(cond.values()), None)
    if first is None and batch is None:
        raise ValueError("sample needs `batch` when `cond` pins nothing")
    B = first.shape[0] if first is not None else batch
    device = first.device if first is not None else next(diffusion.parameters()).device
    shape = (B, diffusion.knots, diffusion.transition_dim)
    x = torch.randn(shape, device=device, generator=generator)
    steps = timesteps(diffusion.n_diffusion_steps, sampling_steps)
    if init is not None:
        if init.shape != shape or init_step is None or not 0 <= init_step < diffusion.n_diffusion_steps:
            raise ValueError(f"a warm start needs init of shape {tuple(shape)} (got {tuple(init.shape)}) and "
                             f"0 <= init_step < {diffusion.n_diffusion_steps} (got {init_step})")
        x = diffusion.q_sample(init.to(device), torch.full((B,), init_step, device=device, dtype=torch.long), x)
        steps = [init_step] + [t for t in steps if t < init_step]
    x = apply_conditioning(x, cond, diffusion.action_dim)
    for i, t in enumerate(tqdm(steps, desc=desc, disable=not progress)):
        s = steps[i + 1] if i + 1 < len(steps) else -1
        if guide is not None:
            x = guide.before_step(diffusion, x, t, cond).detach()
        with torch.no_grad():
            x0 = diffusion.predict_x0(x, torch.full((B,), t, device=device, dtype=torch.long))
            x_s = diffusion.step(x, x0, t, s, eta=eta, generator=generator)
            x_s = apply_conditioning(x_s, cond, diffusion.action_dim)
        if guide is not None:
            x_s = guide.after_step(diffusion, x, x_s, t, s, cond).detach()
        x = x_s
    return x


def best_of(samples, scores, k: int):
    """Each group's highest-scored sample: `samples` (n * k, ...), a numpy array or tensor whose
    groups of `k` rows are adjacent, `scores` (n * k,) -> (n, ...); ties keep the first."""
    scores = np.asarray(scores).reshape(-1)
    if k < 1 or len(samples) % k or len(scores) != len(samples):
        raise ValueError(f"best_of: {len(samples)} samples and {len(scores)} scores do not form groups of {k}")
    rows = scores.reshape(-1, k).argmax(axis=1) + k * np.arange(len(scores) // k)
    return samples[torch.as_tensor(rows)] if isinstance(samples, torch.Tensor) else samples[rows]

"""The one reverse-diffusion loop every method uses.

`sample(diffusion, cond, guide)` denoises a whole batch (e.g. 200 formulas x 10 trials, each
element with its own start, goal and formula) from pure noise. At each step t -> s it
predicts x0, takes the DDPM (or DDIM / respaced) step, re-applies the conditioning, then
lets the guide move x_s. A guide is any callable

    guide(diffusion, x_t, x_s, t, s, cond) -> x_s

so unguided Diffuser, LTLDoG-S, LTLDoG-R, classifier guidance and SafeDiffuser differ only
in that object.
"""
from __future__ import annotations

from typing import Callable, Protocol

import torch
from tqdm.auto import tqdm

from ..models.diffusion import Cond, GaussianDiffusion, apply_conditioning


class Guide(Protocol):
    def __call__(self, diffusion: GaussianDiffusion, x_t: torch.Tensor, x_s: torch.Tensor,
                 t: int, s: int, cond: Cond) -> torch.Tensor: ...


def timesteps(n_timesteps: int, n_steps: int | None = None) -> list[int]:
    """Descending diffusion steps to visit: all of them, or `n_steps` evenly spaced."""
    if n_steps is None or n_steps >= n_timesteps:
        return list(range(n_timesteps - 1, -1, -1))
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    grid = torch.linspace(n_timesteps - 1, 0, n_steps).round().long().tolist()
    return sorted(set(grid), reverse=True)


def sample(diffusion: GaussianDiffusion, cond: Cond, guide: Guide | Callable | None = None, *,
           n_steps: int | None = None, eta: float = 1.0, generator: torch.Generator | None = None,
           progress: bool = False) -> torch.Tensor:
    """Plans (B, H, transition), B = the batch of `cond` values (each (B, obs_dim))."""
    first = next(iter(cond.values()))
    B, device = first.shape[0], first.device
    shape = (B, diffusion.horizon, diffusion.transition_dim)
    x = apply_conditioning(torch.randn(shape, device=device, generator=generator), cond,
                           diffusion.action_dim)
    steps = timesteps(diffusion.n_timesteps, n_steps)
    for i, t in enumerate(tqdm(steps, desc="reverse diffusion", disable=not progress)):
        s = steps[i + 1] if i + 1 < len(steps) else -1
        with torch.no_grad():
            x0 = diffusion.predict_x0(x, torch.full((B,), t, device=device, dtype=torch.long))
            x_s = diffusion.step(x, x0, t, s, eta=eta, generator=generator)
            x_s = apply_conditioning(x_s, cond, diffusion.action_dim)
        if guide is not None:
            x_s = guide(diffusion, x, x_s, t, s, cond).detach()
        x = x_s
    return x

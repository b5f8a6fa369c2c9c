"""LTLDoG-S: posterior-sampling guidance by a differentiable formula value (paper Alg. 1).

At each reverse step t -> s: predict x0 from x_t, score it with `value_fn` (labelling plus
`ltldog.ltl.evaluate`), and add `scale` times the gradient with respect to x_t (through the
denoiser) to x_s, up to `n_guide_steps` times, re-applying the conditioning and stopping
for an element as soon as its value is positive; no guidance below `t_stopgrad`.
Defaults are the authors' (clear-nus/ltldog maze2d/config/maze2d.py: 10 steps, scale 10,
t_stopgrad 2; reference/official-code.md §5).

Named options:
- `check_step="s"` (default) judges the value of x_s with the denoiser at x_s's own noise
  level s; `"t"` is the authors' code, which reuses step t for x_{t-1}.
- `recompute=True` (this project's variant): recompute the gradient before every repeat,
  as the gradient of the value of x0(x_s) with respect to x_s, instead of re-adding the
  first gradient.
- `margin` (this project's): guide until the value exceeds `margin` instead of 0, so a plan
  satisfies with room to spare (in Maze2d the value is a distance to the regions' borders,
  world units) and a controller's tracking error does not undo it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import torch

from ..models.diffusion import Cond, GaussianDiffusion, apply_conditioning
from .sample import Guide

# value_fn(x0, rows): x0 (n, H, transition) holds batch rows `rows` (n,) -> (n,) values; the
# rows let a value function with one formula per batch element pick the right formulas.
ValueFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


@dataclass
class PosteriorGuide(Guide):
    value_fn: ValueFn
    scale: float = 10.0
    n_guide_steps: int = 10
    t_stopgrad: int = 2
    check_step: str = "s"
    recompute: bool = False
    margin: float = 0.0

    def __post_init__(self) -> None:
        if self.check_step not in ("s", "t"):
            raise ValueError(f"check_step must be 's' or 't', got {self.check_step!r}")

    def _x0(self, diffusion: GaussianDiffusion, x: torch.Tensor, step: int, cond: Cond, rows) -> torch.Tensor:
        """x0 predicted from `x`, the batch rows `rows` at diffusion step `step` (x itself below 0)."""
        if step < 0:
            return x
        t = torch.full((x.shape[0],), step, device=x.device, dtype=torch.long)
        return apply_conditioning(diffusion.select(rows).predict_x0(x, t), cond, diffusion.action_dim)

    def _grad(self, diffusion, x: torch.Tensor, step: int, cond: Cond, rows) -> torch.Tensor:
        with torch.enable_grad():
            x = x.detach().requires_grad_(True)
            value = self.value_fn(self._x0(diffusion, x, step, cond, rows), rows)
            if not value.requires_grad:  # formulas decided to true / false: a constant value
                return torch.zeros_like(x)
            (grad,) = torch.autograd.grad(value.sum(), x)
        return grad

    def _unsatisfied(self, diffusion, x_s: torch.Tensor, t: int, s: int, cond: Cond, rows) -> torch.Tensor:
        step = t if self.check_step == "t" else s
        with torch.no_grad():
            return self.value_fn(self._x0(diffusion, x_s, step, cond, rows), rows) <= self.margin

    def after_step(self, diffusion: GaussianDiffusion, x_t: torch.Tensor, x_s: torch.Tensor,
                   t: int, s: int, cond: Cond) -> torch.Tensor:
        """Work only on the still-unsatisfied rows: elements are independent, and each
        satisfied one drops out of the remaining forward and backward passes."""
        if t < self.t_stopgrad:
            return x_s
        rows = torch.arange(x_s.shape[0], device=x_s.device)
        rows = rows[self._unsatisfied(diffusion, x_s, t, s, cond, rows)]
        if len(rows) == 0:
            return x_s
        x_s = x_s.clone()
        sub = {k: v[rows] for k, v in cond.items()}
        grad = self._grad(diffusion, x_t[rows], t, sub, rows)
        for repeat in range(self.n_guide_steps):
            moved = apply_conditioning(x_s[rows] + self.scale * grad, sub, diffusion.action_dim)
            x_s[rows] = moved
            if repeat == self.n_guide_steps - 1:  # no repeat left to stop: its check would be discarded
                break
            still = self._unsatisfied(diffusion, moved, t, s, sub, rows)
            if not still.any():
                break
            rows, grad, sub = rows[still], grad[still], {k: v[still] for k, v in sub.items()}
            if self.recompute:
                grad = self._grad(diffusion, x_s[rows], s, sub, rows)
        return x_s

"""LTLDoG-R (paper Alg. 2) and the binary-classifier ablation (Table VI): guidance by a learned
value of the *noisy* trajectory, before each denoising step.

Up to `n_guide_steps` times at step t: predict the value of x_t, stop for the elements whose
prediction exceeds `margin` (0, the paper's: positive), otherwise move x_t by `scale` times the gradient of the prediction
with respect to x_t (not through the denoiser) and re-apply the conditioning; no guidance
below `t_stopgrad`. The authors' settings: 10 steps, scale 50, t_stopgrad 2
(clear-nus/ltldog maze2d/diffuser/guides/functions.py::n_step_guided_p_sample).
`ClassifierGuide` is the same loop on a classifier's logit: it ascends log sigmoid(logit)
(the log-probability of "satisfied") and stops once the logit is positive (p > 1/2).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import torch
from torch.nn import functional as F

from ..models.diffusion import Cond, GaussianDiffusion, apply_conditioning
from .sample import Guide

# value_fn(x_t, t, rows): x_t (n, H, transition) holds batch rows `rows` (n,), t (n,) -> (n,)
NoisyValueFn = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


@dataclass
class RegressorGuide(Guide):
    value_fn: NoisyValueFn
    scale: float = 50.0
    n_guide_steps: int = 10
    t_stopgrad: int = 2
    margin: float = 0.0

    def objective(self, prediction: torch.Tensor) -> torch.Tensor:
        return prediction

    def before_step(self, diffusion: GaussianDiffusion, x_t: torch.Tensor, t: int,
                    cond: Cond) -> torch.Tensor:
        """Work only on the rows still predicted unsatisfied: a row whose prediction rose
        above the margin is never moved again, so dropping it from later passes changes nothing."""
        if t < self.t_stopgrad:
            return x_t
        rows = torch.arange(x_t.shape[0], device=x_t.device)
        sub = cond
        x_t = x_t.clone()
        for _ in range(self.n_guide_steps):
            steps = torch.full((len(rows),), t, device=x_t.device, dtype=torch.long)
            with torch.enable_grad():
                x = x_t[rows].detach().requires_grad_(True)
                prediction = self.value_fn(x, steps, rows)
                (grad,) = torch.autograd.grad(self.objective(prediction).sum(), x)
            active = (prediction <= self.margin).detach()
            if not active.any():
                break
            rows, grad = rows[active], grad[active]
            sub = {k: v[active] for k, v in sub.items()}
            x_t[rows] = apply_conditioning(x_t[rows] + self.scale * grad, sub, diffusion.action_dim)
        return x_t


@dataclass
class ClassifierGuide(RegressorGuide):
    """`value_fn` returns the logit of "satisfied"."""

    def objective(self, prediction: torch.Tensor) -> torch.Tensor:
        return F.logsigmoid(prediction)

"""LTLDoG-R (paper Alg. 2) and the binary-classifier ablation (Table VI): guidance by a learned
value of the *noisy* trajectory, before each denoising step.

Up to `n_guide_steps` times at step t: predict the value of x_t, stop for the elements whose
prediction is positive, otherwise move x_t by `scale` times the gradient of the prediction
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

NoisyValueFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]  # (x_t, t) -> (B,)


@dataclass
class RegressorGuide(Guide):
    value_fn: NoisyValueFn
    scale: float = 50.0
    n_guide_steps: int = 10
    t_stopgrad: int = 2

    def objective(self, prediction: torch.Tensor) -> torch.Tensor:
        return prediction

    def before_step(self, diffusion: GaussianDiffusion, x_t: torch.Tensor, t: int,
                    cond: Cond) -> torch.Tensor:
        if t < self.t_stopgrad:
            return x_t
        steps = torch.full((x_t.shape[0],), t, device=x_t.device, dtype=torch.long)
        for _ in range(self.n_guide_steps):
            with torch.enable_grad():
                x = x_t.detach().requires_grad_(True)
                prediction = self.value_fn(x, steps)
                (grad,) = torch.autograd.grad(self.objective(prediction).sum(), x)
            active = (prediction <= 0).detach()
            if not active.any():
                break
            x_t = apply_conditioning(x_t + self.scale * grad * active[:, None, None], cond,
                                     diffusion.action_dim)
        return x_t


@dataclass
class ClassifierGuide(RegressorGuide):
    """`value_fn` returns the logit of "satisfied"."""

    def objective(self, prediction: torch.Tensor) -> torch.Tensor:
        return F.logsigmoid(prediction)

"""DDPM over trajectories with start/goal inpainting (Diffuser's GaussianDiffusion).

Symbols: T = `n_diffusion_steps`, H = `knots` (planned steps); a trajectory x is (batch, H,
transition) with transition = [action (action_dim), observation]. `cond` maps a time index
to the observations it pins, e.g. {0: start (B, obs_dim), H - 1: goal (B, obs_dim)};
`apply_conditioning` overwrites them in training inputs and after every reverse step.
"""
from __future__ import annotations

import copy
from typing import Callable

import torch
from torch import nn

from .helpers import cosine_beta_schedule, extract

Cond = dict[int, torch.Tensor]


def apply_conditioning(x: torch.Tensor, cond: Cond, action_dim: int) -> torch.Tensor:
    """A copy of x (B, H, transition) with x[:, k, action_dim:] = cond[k] for each k."""
    x = x.clone()
    for k, value in cond.items():
        x[:, k, action_dim:] = value
    return x


def q_sample(x0: torch.Tensor, t: torch.Tensor, noise: torch.Tensor, sqrt_alphas_cumprod: torch.Tensor,
             sqrt_one_minus_alphas_cumprod: torch.Tensor) -> torch.Tensor:
    """x_t ~ q(x_t | x_0) at steps t (B,) of a schedule given by its two square-root tables."""
    return (extract(sqrt_alphas_cumprod, t, x0.shape) * x0
            + extract(sqrt_one_minus_alphas_cumprod, t, x0.shape) * noise)


def noise_schedule(n_diffusion_steps: int) -> dict[str, torch.Tensor]:
    """The one noise schedule (cosine, Nichol & Dhariwal 2021) of the planner and of every
    model that reads its noisy trajectories: betas and the tables derived from them."""
    betas = cosine_beta_schedule(n_diffusion_steps)
    alphas_cumprod = torch.cumprod(1.0 - betas, dim=0)
    return {"betas": betas,
            # forward process q(x_t | x_0) = N(sqrt(abar_t) x_0, (1 - abar_t) I)
            "alphas_cumprod": alphas_cumprod,
            "alphas_cumprod_prev": torch.cat([torch.ones(1), alphas_cumprod[:-1]]),
            "sqrt_alphas_cumprod": alphas_cumprod.sqrt(),
            "sqrt_one_minus_alphas_cumprod": (1.0 - alphas_cumprod).sqrt(),
            # x_0 from x_t and epsilon
            "sqrt_recip_alphas_cumprod": (1.0 / alphas_cumprod).sqrt(),
            "sqrt_recipm1_alphas_cumprod": (1.0 / alphas_cumprod - 1).sqrt()}


def register_forward_schedule(module: nn.Module, n_diffusion_steps: int) -> None:
    """Give `module` the buffers `q_sample` reads (sqrt of abar_t and of 1 - abar_t), for the
    models trained on the planner's noisy trajectories."""
    schedule = noise_schedule(n_diffusion_steps)
    module.register_buffer("sqrt_alphas_cumprod", schedule["sqrt_alphas_cumprod"])
    module.register_buffer("sqrt_one_minus_alphas_cumprod", schedule["sqrt_one_minus_alphas_cumprod"])


class GaussianDiffusion(nn.Module):
    def __init__(self, model: nn.Module, *, knots: int, observation_dim: int, action_dim: int,
                 n_diffusion_steps: int, prediction: str = "x0", clip_denoised: bool = True) -> None:
        """`prediction`: what the network outputs: "x0" (the authors' Maze2d Diffuser),
        "epsilon" (the noise), or "v" = sqrt(abar) eps - sqrt(1 - abar) x0 (Salimans & Ho
        2022), which reads like x0 at high noise and like an identity skip at low noise."""
        super().__init__()
        if prediction not in ("x0", "epsilon", "v"):
            raise ValueError(f"prediction must be 'x0', 'epsilon' or 'v', got {prediction!r}")
        self.model = model
        self.knots, self.observation_dim, self.action_dim = knots, observation_dim, action_dim
        self.transition_dim = observation_dim + action_dim
        self.n_diffusion_steps = n_diffusion_steps
        self.prediction, self.clip_denoised = prediction, clip_denoised

        for name, table in noise_schedule(n_diffusion_steps).items():
            self.register_buffer(name, table)

    def bound(self, condition: torch.Tensor) -> "GaussianDiffusion":
        """This diffusion with a conditional network's global condition (B, cond_dim) fixed
        (Diffusion Policy's observations): a view sharing the weights, whose `loss`,
        `predict_x0` and the reverse loop see `model(x, t) = model(x, t, condition)`."""
        from .conditional_unet import BoundCondition

        view = copy.copy(self)
        view._modules = dict(self._modules)  # the copy's own module table; parameters shared
        view.model = BoundCondition(self.model, condition)
        return view

    def select(self, rows: torch.Tensor) -> "GaussianDiffusion":
        """This diffusion for batch rows `rows` alone: a bound view's condition narrowed to
        them (guides that drop satisfied rows call it); an unbound diffusion unchanged."""
        from .conditional_unet import BoundCondition

        if not isinstance(self.model, BoundCondition):
            return self
        view = copy.copy(self)
        view._modules = dict(self._modules)
        view.model = BoundCondition(self.model.inner, self.model.condition[rows])
        return view

    def with_knots(self, knots: int) -> "GaussianDiffusion":
        """This diffusion planning `knots` steps instead (a view sharing the weights; a
        temporal U-Net takes any length its downsampling divides)."""
        view = copy.copy(self)
        view._modules = dict(self._modules)
        view.knots = knots
        return view

    # --- training ------------------------------------------------------------------------
    def q_sample(self, x0: torch.Tensor, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """Sample q(x_t | x_0)."""
        return q_sample(x0, t, noise, self.sqrt_alphas_cumprod, self.sqrt_one_minus_alphas_cumprod)

    def loss(self, x0: torch.Tensor, cond: Cond, generator: torch.Generator | None = None,
             penalty: Callable[[torch.Tensor, torch.Tensor], torch.Tensor] | None = None) -> torch.Tensor:
        """MSE of the denoiser at a uniform random step; x0 (B, H, transition). `penalty`
        (x0_estimate, t) -> (B,), if given, is added (its batch mean) on the network's
        unclipped estimate of x0 at those steps (e.g. `WallPenalty`)."""
        B = x0.shape[0]
        t = torch.randint(0, self.n_diffusion_steps, (B,), device=x0.device, generator=generator)
        noise = torch.randn(x0.shape, device=x0.device, generator=generator)
        x_t = apply_conditioning(self.q_sample(x0, t, noise), cond, self.action_dim)
        out = self.model(x_t, t)
        if self.prediction == "epsilon":
            mse = nn.functional.mse_loss(out, noise)
        elif self.prediction == "v":
            v = (extract(self.sqrt_alphas_cumprod, t, x0.shape) * noise
                 - extract(self.sqrt_one_minus_alphas_cumprod, t, x0.shape) * x0)
            mse = nn.functional.mse_loss(out, v)
        else:
            mse = nn.functional.mse_loss(apply_conditioning(out, cond, self.action_dim), x0)
        if penalty is None:
            return mse
        return mse + penalty(self.x0_of(out, x_t, t), t).mean()

    # --- reverse process -------------------------------------------------------------------
    def x0_of(self, out: torch.Tensor, x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """The estimate of x_0 that the network's output `out` at x_t, steps t (B,) stands for
        (unclipped)."""
        if self.prediction == "epsilon":
            return (extract(self.sqrt_recip_alphas_cumprod, t, x_t.shape) * x_t
                    - extract(self.sqrt_recipm1_alphas_cumprod, t, x_t.shape) * out)
        if self.prediction == "v":
            return (extract(self.sqrt_alphas_cumprod, t, x_t.shape) * x_t
                    - extract(self.sqrt_one_minus_alphas_cumprod, t, x_t.shape) * out)
        return out

    def predict_x0(self, x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """The denoiser's estimate of x_0 from x_t at steps t (B,), clipped to [-1, 1]."""
        out = self.x0_of(self.model(x_t, t), x_t, t)
        return out.clamp(-1.0, 1.0) if self.clip_denoised else out

    def step(self, x_t: torch.Tensor, x0: torch.Tensor, t: int, s: int, *, eta: float = 1.0,
             generator: torch.Generator | None = None) -> torch.Tensor:
        """x_s from x_t (s < t, s = -1 means the clean end) given the estimate x0.

        The generalised DDIM step (Song et al. 2021): eta = 1 with s = t - 1 is exactly
        DDPM's posterior q(x_{t-1} | x_t, x_0); eta = 1 with larger jumps is DDPM on a
        respaced schedule; eta = 0 is deterministic DDIM.
        """
        abar_t = self.alphas_cumprod[t]
        abar_s = self.alphas_cumprod[s] if s >= 0 else torch.ones((), device=x_t.device)
        eps = (x_t - abar_t.sqrt() * x0) / (1 - abar_t).sqrt()
        sigma = eta * ((1 - abar_s) / (1 - abar_t) * (1 - abar_t / abar_s)).clamp(min=0).sqrt()
        mean = abar_s.sqrt() * x0 + (1 - abar_s - sigma**2).clamp(min=0).sqrt() * eps
        if s < 0 or eta == 0:
            return mean
        return mean + sigma * torch.randn(x_t.shape, device=x_t.device, generator=generator)

"""Building blocks of the temporal U-Net and the DDPM schedule (after Diffuser's helpers).

Tensors inside the network are channels-first (batch, channels, horizon); the U-Net's
forward converts from and to the project's (batch, time, features) at its edges only.
"""
from __future__ import annotations

import math

import torch
from torch import nn


class SinusoidalPosEmb(nn.Module):
    """Diffusion step t (B,) -> (B, dim) sinusoidal features."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        dtype = t.dtype if t.is_floating_point() else torch.get_default_dtype()
        freqs = torch.exp(-math.log(10000) * torch.arange(half, device=t.device, dtype=dtype) / (half - 1))
        args = t.to(dtype)[:, None] * freqs[None]  # (B, half)
        return torch.cat([args.sin(), args.cos()], dim=-1)  # (B, dim)


# Above this input, mish(x) = x in float32 (tanh(softplus(20)) = 1 - 8e-18); it also keeps
# exp(x) ** 2 finite.
_MISH_LINEAR = 20.0


def _exp_and_n(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(e, n) = (exp(x), e (e + 2)), so that tanh(softplus(x)) = tanh(log(1 + e)) = n / (n + 2)."""
    e = x.clamp(max=_MISH_LINEAR).exp_()
    return e, (e + 2).mul_(e)


class _MishFunction(torch.autograd.Function):
    """Mish with its closed-form derivative, tanh(sp(x)) + x sigmoid(x) (1 - tanh(sp(x))^2)."""

    @staticmethod
    def forward(ctx, x: torch.Tensor) -> torch.Tensor:
        e, n = _exp_and_n(x)
        tsp = n.div_(n + 2)
        ctx.save_for_backward(x, e, tsp)
        return x * tsp

    @staticmethod
    def backward(ctx, grad: torch.Tensor) -> torch.Tensor:
        x, e, tsp = ctx.saved_tensors
        sigmoid_x = e / (e + 1)
        return (1 - tsp * tsp).mul_(sigmoid_x).mul_(x).add_(tsp).mul_(grad)


def mish(x: torch.Tensor) -> torch.Tensor:
    """x tanh(softplus(x)), as `torch.nn.functional.mish` to float32 rounding (tested), with one
    exponential and few temporaries. On CPUs where torch's tanh / log1p are slow (an AVX2 EPYC) it
    runs 2-3x faster than torch's, which makes a laptop U-Net's training step 1.15-1.2x and its
    no-grad forward (a reverse step) 1.3x faster (benchmarks/mish_speed.py). Half precision,
    whose range the square of exp(20) exceeds, goes through torch's own."""
    if x.dtype == torch.float16:
        return nn.functional.mish(x)
    if torch.is_grad_enabled() and x.requires_grad:
        return _MishFunction.apply(x)
    e, n = _exp_and_n(x)
    return n.div_(e.copy_(n).add_(2)).mul_(x)  # e's buffer holds n + 2: no third temporary


class Mish(nn.Module):
    """`mish` as a module: a drop-in for `torch.nn.Mish` (no parameters, so state dicts match)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return mish(x)


class Conv1dBlock(nn.Module):
    """Conv1d -> GroupNorm -> Mish, length preserved."""

    def __init__(self, in_ch: int, out_ch: int, kernel: int, n_groups: int = 8) -> None:
        super().__init__()
        self.block = nn.Sequential(
            nn.Conv1d(in_ch, out_ch, kernel, padding=kernel // 2),
            nn.GroupNorm(min(n_groups, out_ch), out_ch),
            Mish(),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.block(x)


def downsample(dim: int) -> nn.Module:
    """Halve the horizon: (B, dim, H) -> (B, dim, H / 2)."""
    return nn.Conv1d(dim, dim, 3, stride=2, padding=1)


def upsample(dim: int) -> nn.Module:
    """Double the horizon: (B, dim, H) -> (B, dim, 2 H)."""
    return nn.ConvTranspose1d(dim, dim, 4, stride=2, padding=1)


def cosine_beta_schedule(n_diffusion_steps: int, s: float = 0.008) -> torch.Tensor:
    """Nichol & Dhariwal's cosine schedule as Diffuser uses it: betas clipped at 0.999, float32."""
    steps = n_diffusion_steps + 1
    x = torch.linspace(0, steps, steps, dtype=torch.float64)
    alphas_cumprod = torch.cos(((x / steps) + s) / (1 + s) * math.pi * 0.5) ** 2
    alphas_cumprod = alphas_cumprod / alphas_cumprod[0]
    betas = 1 - (alphas_cumprod[1:] / alphas_cumprod[:-1])
    return betas.clamp(0, 0.999).float()


def extract(a: torch.Tensor, t: torch.Tensor, shape: torch.Size) -> torch.Tensor:
    """a[t] per batch element, shaped to broadcast over `shape` (B, ...)."""
    return a.gather(-1, t).reshape(t.shape[0], *((1,) * (len(shape) - 1)))

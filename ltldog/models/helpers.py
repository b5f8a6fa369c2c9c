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


class Conv1dBlock(nn.Module):
    """Conv1d -> GroupNorm -> Mish, length preserved."""

    def __init__(self, in_ch: int, out_ch: int, kernel: int, n_groups: int = 8) -> None:
        super().__init__()
        self.block = nn.Sequential(
            nn.Conv1d(in_ch, out_ch, kernel, padding=kernel // 2),
            nn.GroupNorm(min(n_groups, out_ch), out_ch),
            nn.Mish(),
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

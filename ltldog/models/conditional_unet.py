"""Diffusion Policy's 1-D conditional U-Net (Chi et al. 2023) over an action sequence.

x (batch, horizon, action_dim) is denoised given the diffusion step and a global condition,
the flattened observations of the last `n_obs_steps` steps (PushT: 20 each, the 9 block
keypoints and the agent position). Step embedding and condition are concatenated and
enter every residual block by FiLM: a per-channel scale and bias of the first convolution's
output. The authors' PushT policy is `down_dims=(256, 512, 1024)`, kernel 5, 8 groups, a
256-d step embedding.
"""
from __future__ import annotations

import torch
from torch import nn

from .helpers import Conv1dBlock, Mish, SinusoidalPosEmb, downsample, upsample


class FiLMResidualBlock(nn.Module):
    """Two Conv1dBlocks; the condition (B, cond_dim) scales and shifts the first one's output
    per channel; 1x1-conv residual."""

    def __init__(self, in_ch: int, out_ch: int, cond_dim: int, kernel: int = 5, n_groups: int = 8) -> None:
        super().__init__()
        self.first = Conv1dBlock(in_ch, out_ch, kernel, n_groups)
        self.second = Conv1dBlock(out_ch, out_ch, kernel, n_groups)
        self.film = nn.Sequential(Mish(), nn.Linear(cond_dim, 2 * out_ch))
        self.residual = nn.Conv1d(in_ch, out_ch, 1) if in_ch != out_ch else nn.Identity()

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        """x (B, in_ch, H), cond (B, cond_dim) -> (B, out_ch, H)."""
        scale, bias = self.film(cond)[:, :, None].chunk(2, dim=1)
        return self.second(scale * self.first(x) + bias) + self.residual(x)


class ConditionalUnet1D(nn.Module):
    def __init__(self, *, action_dim: int, global_cond_dim: int, down_dims: tuple[int, ...] = (256, 512, 1024),
                 kernel: int = 5, n_groups: int = 8, step_embed_dim: int = 256) -> None:
        super().__init__()
        self.global_cond_dim = global_cond_dim
        self.step_embedding = nn.Sequential(SinusoidalPosEmb(step_embed_dim),
                                            nn.Linear(step_embed_dim, 4 * step_embed_dim), Mish(),
                                            nn.Linear(4 * step_embed_dim, step_embed_dim))
        cond_dim = step_embed_dim + global_cond_dim
        dims = [action_dim, *down_dims]
        in_out = list(zip(dims[:-1], dims[1:]))
        self.n_downsamples = len(in_out) - 1
        block = lambda i, o: FiLMResidualBlock(i, o, cond_dim, kernel, n_groups)  # noqa: E731
        self.downs = nn.ModuleList(
            nn.ModuleList([block(i, o), block(o, o), nn.Identity() if k == len(in_out) - 1 else downsample(o)])
            for k, (i, o) in enumerate(in_out))
        self.mid = nn.ModuleList([block(down_dims[-1], down_dims[-1]), block(down_dims[-1], down_dims[-1])])
        self.ups = nn.ModuleList(
            nn.ModuleList([block(2 * o, i), block(i, i), upsample(i)]) for i, o in reversed(in_out[1:]))
        self.final = nn.Sequential(Conv1dBlock(down_dims[0], down_dims[0], kernel, n_groups),
                                   nn.Conv1d(down_dims[0], action_dim, 1))

    def forward(self, x: torch.Tensor, t: torch.Tensor, global_cond: torch.Tensor) -> torch.Tensor:
        """x (B, H, action_dim), t (B,) diffusion steps, global_cond (B, global_cond_dim) -> (B, H, action_dim)."""
        if x.shape[1] % (2 ** self.n_downsamples):
            raise ValueError(f"horizon {x.shape[1]} must be divisible by {2 ** self.n_downsamples}")
        if global_cond.shape != (x.shape[0], self.global_cond_dim):
            raise ValueError(f"global_cond must be (batch, {self.global_cond_dim}) = "
                             f"{(x.shape[0], self.global_cond_dim)}, got {tuple(global_cond.shape)}")
        cond = torch.cat([self.step_embedding(t.to(x.dtype)), global_cond.to(x.dtype)], dim=-1)
        x = x.transpose(1, 2)  # (B, action_dim, H)
        skips = []
        for block1, block2, down in self.downs:
            x = block2(block1(x, cond), cond)
            skips.append(x)
            x = down(x)
        for block in self.mid:
            x = block(x, cond)
        for block1, block2, up in self.ups:
            x = up(block2(block1(torch.cat([x, skips.pop()], dim=1), cond), cond))
        return self.final(x).transpose(1, 2)


class BoundCondition(nn.Module):
    """A conditional network with its global condition fixed: `net(x, t)` is
    `inner(x, t, condition)`, so a `GaussianDiffusion` (and the one reverse loop, with its
    guides) drives Diffusion Policy exactly as it drives Diffuser."""

    def __init__(self, inner: nn.Module, condition: torch.Tensor) -> None:
        super().__init__()
        self.inner, self.condition = inner, condition

    def forward(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        return self.inner(x, t, self.condition)

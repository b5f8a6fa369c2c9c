"""Diffuser's temporal U-Net (Janner et al. 2022) over trajectories (batch, horizon, transition).

Paper symbols: H = `horizon`, transition = [action (2), observation (4)] in Maze2d. The
authors' Maze2d network is `dim=32, dim_mults=(1, 4, 8)` (channels 6 -> 32 -> 128 -> 256).
"""
from __future__ import annotations

import torch
from torch import nn

from .helpers import Conv1dBlock, Mish, SinusoidalPosEmb, downsample, upsample


class ResidualTemporalBlock(nn.Module):
    """Two Conv1dBlocks, the time embedding added after the first; 1x1-conv residual."""

    def __init__(self, in_ch: int, out_ch: int, embed_dim: int, kernel: int = 5) -> None:
        super().__init__()
        self.first = Conv1dBlock(in_ch, out_ch, kernel)
        self.second = Conv1dBlock(out_ch, out_ch, kernel)
        self.time_mlp = nn.Sequential(Mish(), nn.Linear(embed_dim, out_ch))
        self.residual = nn.Conv1d(in_ch, out_ch, 1) if in_ch != out_ch else nn.Identity()

    def forward(self, x: torch.Tensor, t_emb: torch.Tensor) -> torch.Tensor:
        """x (B, in_ch, H), t_emb (B, embed_dim) -> (B, out_ch, H)."""
        out = self.first(x) + self.time_mlp(t_emb)[:, :, None]
        return self.second(out) + self.residual(x)


class TemporalUnet(nn.Module):
    def __init__(self, *, transition_dim: int, dim: int = 32, dim_mults: tuple[int, ...] = (1, 4, 8),
                 kernel: int = 5, extra_inputs: int = 0) -> None:
        """`extra_inputs`: channels read beside the trajectory (e.g. map features), not predicted."""
        super().__init__()
        dims = [transition_dim + extra_inputs, *(dim * m for m in dim_mults)]
        in_out = list(zip(dims[:-1], dims[1:]))
        self.n_downsamples = len(in_out) - 1
        self.time_mlp = nn.Sequential(
            SinusoidalPosEmb(dim), nn.Linear(dim, dim * 4), Mish(), nn.Linear(dim * 4, dim))
        self.downs = nn.ModuleList()
        for k, (d_in, d_out) in enumerate(in_out):
            last = k == len(in_out) - 1
            self.downs.append(nn.ModuleList([
                ResidualTemporalBlock(d_in, d_out, dim, kernel),
                ResidualTemporalBlock(d_out, d_out, dim, kernel),
                nn.Identity() if last else downsample(d_out)]))
        mid = dims[-1]
        self.mid = nn.ModuleList([ResidualTemporalBlock(mid, mid, dim, kernel),
                                  ResidualTemporalBlock(mid, mid, dim, kernel)])
        self.ups = nn.ModuleList()
        for d_in, d_out in reversed(in_out[1:]):
            self.ups.append(nn.ModuleList([
                ResidualTemporalBlock(d_out * 2, d_in, dim, kernel),
                ResidualTemporalBlock(d_in, d_in, dim, kernel),
                upsample(d_in)]))
        self.final = nn.Sequential(Conv1dBlock(dim, dim, kernel), nn.Conv1d(dim, transition_dim, 1))

    def forward(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """x (B, H, transition), t (B,) diffusion steps -> (B, H, transition)."""
        if x.shape[1] % (2 ** self.n_downsamples):
            raise ValueError(f"horizon {x.shape[1]} must be divisible by {2 ** self.n_downsamples}")
        x = x.transpose(1, 2)  # (B, transition, H)
        t_emb = self.time_mlp(t.to(x.dtype))  # (B, dim)
        skips = []
        for block1, block2, down in self.downs:
            x = block2(block1(x, t_emb), t_emb)
            skips.append(x)
            x = down(x)
        for block in self.mid:
            x = block(x, t_emb)
        for block1, block2, up in self.ups:
            x = torch.cat([x, skips.pop()], dim=1)
            x = up(block2(block1(x, t_emb), t_emb))
        return self.final(x).transpose(1, 2)  # (B, H, transition)

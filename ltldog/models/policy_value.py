"""LTLDoG-R's value network on PushT: a noisy action window, its observations and a formula
graph -> predicted formula value.

As the authors' `ConditionalValueUnet1D` (reference/official-code.md §6, PushT): Diffusion
Policy's down path (FiLM residual blocks conditioned on the diffusion-step embedding and the
flattened observations) over the noisy actions, pooled over time, and an MLP head over
[pooled features, formula embedding] (the shared R-GCN of `regressor.FormulaEncoder`). The
authors pool by the mean; `pool="meanmax"` (the default here, as for Maze2d's value net) puts
the max beside it, since LTLf values are minima and maxima over time.
"""
from __future__ import annotations

import torch
from torch import nn

from .conditional_unet import FiLMResidualBlock
from .helpers import Mish, SinusoidalPosEmb, downsample
from .regressor import FormulaEncoder

POLICY_POOLS = ("meanmax", "mean")


class PolicyValueNet(nn.Module):
    def __init__(self, *, action_dim: int, global_cond_dim: int, n_formula_features: int,
                 down_dims: tuple[int, ...] = (256, 512, 1024), kernel: int = 5, n_groups: int = 8,
                 step_embed_dim: int = 256, formula_dim: int = 32, hidden: int = 512, pool: str = "meanmax") -> None:
        super().__init__()
        if pool not in POLICY_POOLS:
            raise ValueError(f"pool must be one of {POLICY_POOLS}, got {pool!r}")
        self.global_cond_dim, self.pool = global_cond_dim, pool
        self.step_embedding = nn.Sequential(SinusoidalPosEmb(step_embed_dim),
                                            nn.Linear(step_embed_dim, 4 * step_embed_dim), Mish(),
                                            nn.Linear(4 * step_embed_dim, step_embed_dim))
        cond_dim = step_embed_dim + global_cond_dim
        dims = [action_dim, *down_dims]
        self.downs = nn.ModuleList(
            nn.ModuleList([FiLMResidualBlock(i, o, cond_dim, kernel, n_groups),
                           FiLMResidualBlock(o, o, cond_dim, kernel, n_groups),
                           nn.Identity() if k == len(down_dims) - 1 else downsample(o)])
            for k, (i, o) in enumerate(zip(dims[:-1], dims[1:])))
        self.formula = FormulaEncoder(n_features=n_formula_features, out_dim=formula_dim)
        features = down_dims[-1] * (2 if pool == "meanmax" else 1)
        self.head = nn.Sequential(nn.Linear(features + formula_dim, hidden), Mish(), nn.Linear(hidden, 1))

    def forward(self, x: torch.Tensor, t: torch.Tensor, global_cond: torch.Tensor,
                formula_emb: torch.Tensor) -> torch.Tensor:
        """x (B, H, action_dim), t (B,), global_cond (B, global_cond_dim), formula_emb (B, formula_dim) -> (B,)."""
        cond = torch.cat([self.step_embedding(t.to(x.dtype)), global_cond.to(x.dtype)], dim=-1)
        h = x.transpose(1, 2)
        for block1, block2, down in self.downs:
            h = down(block2(block1(h, cond), cond))
        pooled = h.mean(-1) if self.pool == "mean" else torch.cat([h.mean(-1), h.amax(-1)], -1)
        return self.head(torch.cat([pooled, formula_emb], -1)).squeeze(-1)

"""A training penalty on plans through walls (this project's option, not the authors').

The dataset's windows keep to the free cells, so a denoiser whose estimate of the clean plan
enters a wall is wrong there; the MSE says so only through the few windows that pass near that
wall. `WallPenalty` says it directly: how deep the piecewise-linear path of the estimated plan
goes into the walls (the distance of its points to the nearest free cell, as
`maze_planning.wall_depth` measures a sampled plan), weighted by abar_t so that the blurred
estimates at high noise, means over corridors, are left alone.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

from ..envs.maze2d import Maze
from .maze_planning import upsample_plans


class WallPenalty(nn.Module):
    """(x0 estimate (B, H, transition) normalised, t (B,)) -> (B,) weight * abar_t * mean
    depth in world units (0 on the free cells) of `subdivisions` points per knot-to-knot
    segment of the position path."""

    def __init__(self, maze: Maze, position: slice, low: np.ndarray, high: np.ndarray,
                 alphas_cumprod: torch.Tensor, weight: float = 1.0, subdivisions: int = 4) -> None:
        super().__init__()
        if weight < 0 or subdivisions < 1:
            raise ValueError(f"WallPenalty needs weight >= 0 and subdivisions >= 1, got {weight}, {subdivisions}")
        self.position, self.weight, self.subdivisions = position, weight, subdivisions
        centres = np.array([maze.cell_to_xy(i, j) for i, j in maze.free_cells], dtype=np.float32)
        self.register_buffer("centres", torch.from_numpy(centres))  # (M, 2), cells of side 1
        self.register_buffer("low", torch.as_tensor(np.asarray(low), dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(np.asarray(high), dtype=torch.float32))
        self.register_buffer("abar", alphas_cumprod.detach().float().clone())

    def depth(self, xy: torch.Tensor) -> torch.Tensor:
        """(..., 2) world points -> (...) distance to the nearest free cell (0 inside one)."""
        gap = ((xy[..., None, :] - self.centres).abs() - 0.5).clamp(min=0)
        return (gap.square().sum(-1) + 1e-12).sqrt().min(-1).values - 1e-6

    def forward(self, x0: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        u = x0[..., self.position].float()
        xy = (u + 1) / 2 * (self.high - self.low) + self.low
        return self.weight * self.abar[t] * self.depth(upsample_plans(xy, self.subdivisions)).clamp(min=0).mean(1)

"""Map features for a Maze2d planner (this project's option, not the authors'): the network
reads, beside each knot's noisy state, the walls of the 3 x 3 cells around the knot's
position and the position's offset within its cell.

Diffuser learns where the walls are from data alone, and on a 2-core budget its Medium and
Large planners never see enough windows to learn them (docs/planner-study.md). Reading the
occupancy of the cells around a noisy position turns "keep to the corridors" from a map to
be memorised into a local rule. The features are piecewise constant in the position (zero
gradient) except the in-cell offset, so guidance gradients still flow through the state.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

N_FEATURES = 11  # 9 occupancies + the (x, y) offset within the cell


class MapFeatures(nn.Module):
    """net(x, t) with x (B, H, transition) normalised -> net([x, features], t)."""

    def __init__(self, net: nn.Module, wall_map: np.ndarray, position: slice, low: np.ndarray,
                 high: np.ndarray) -> None:
        super().__init__()
        self.net, self.position = net, position
        self.rows, self.cols = wall_map.shape
        padded = np.ones((self.rows + 2, self.cols + 2), dtype=np.float32)  # outside the map: wall
        padded[1:-1, 1:-1] = wall_map != 0
        self.register_buffer("walls", torch.from_numpy(padded))
        self.register_buffer("low", torch.as_tensor(np.asarray(low), dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(np.asarray(high), dtype=torch.float32))

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """(B, H, transition) normalised -> (B, H, N_FEATURES)."""
        u = x[..., self.position].clamp(-1, 1)
        xy = (u + 1) / 2 * (self.high - self.low) + self.low  # world units
        col, row = xy[..., 0] + self.cols / 2, self.rows / 2 - xy[..., 1]  # in cells (maze2d.Maze's frame)
        i, j = row.detach().floor(), col.detach().floor()
        offset = torch.stack([col - j - 0.5, row - i - 0.5], -1)
        i = (i.long() + 1).clamp(1, self.rows)  # padded indices of the cell
        j = (j.long() + 1).clamp(1, self.cols)
        around = [self.walls[i + di, j + dj] for di in (-1, 0, 1) for dj in (-1, 0, 1)]
        return torch.cat([torch.stack(around, -1).to(x.dtype), offset.to(x.dtype)], -1)

    def forward(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([x, self.features(x)], -1), t)

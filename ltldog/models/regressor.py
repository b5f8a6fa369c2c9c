"""LTLDoG-R's value network: a noisy trajectory and a formula graph -> predicted formula value.

Parts (reference/official-code.md §6, temporal-logic.md §3.3-3.4):
- `FormulaEncoder`: LTL2Action's RGCN_8x32_ROOT_SHARED. h0 = Linear(one-hot); one relational
  graph convolution, shared, applied 8 times to [h, h0] with tanh; the root node's features,
  then a Linear. Sum aggregation per relation plus a self weight and bias (DGL RelGraphConv's
  defaults), written in plain torch (no DGL).
- `TrajectoryEncoder`: the temporal U-Net's down path (two residual temporal blocks and a
  downsample per level, conditioned on the diffusion step) reading x_t, then its features
  over time reduced by `pool`: `"meanmax"` (the default: the mean and the max side by side;
  LTLf values are minima and maxima over time, and one visit that breaks `G !p` is blurred by
  a mean), `"mean"` (a plain mean) or `"flatten"` (the authors' Maze2d net: the last feature
  map flattened, fc_dim = channels x knots / 2^levels (rounded up per level); at the paper's size a 16384 x 8192
  first head layer at H = 512, about 135M parameters).
- `ValueNet`: an MLP head over [trajectory features, time embedding, formula embedding].
"""
from __future__ import annotations

import torch
from torch import nn

from ..ltl.graph import N_RELATIONS, FormulaGraph
from .helpers import Mish, SinusoidalPosEmb, downsample
from .temporal import ResidualTemporalBlock


class RelationalConv(nn.Module):
    """h'_i = W_self h_i + b + sum_r sum_{j -r-> i} W_r h_j."""

    def __init__(self, in_dim: int, out_dim: int, n_relations: int = N_RELATIONS) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(n_relations, in_dim, out_dim))
        nn.init.xavier_uniform_(self.weight.view(-1, out_dim))
        self.self_loop = nn.Linear(in_dim, out_dim)

    def forward(self, h: torch.Tensor, edge_index: torch.Tensor, edge_type: torch.Tensor) -> torch.Tensor:
        """h (N, in_dim) -> (N, out_dim)."""
        out = self.self_loop(h)
        src, dst = edge_index
        for r in range(self.weight.shape[0]):
            mask = edge_type == r
            if mask.any():
                out = out.index_add(0, dst[mask], h[src[mask]] @ self.weight[r])
        return out


class FormulaEncoder(nn.Module):
    def __init__(self, *, n_features: int, hidden: int = 32, out_dim: int = 32, n_layers: int = 8) -> None:
        super().__init__()
        self.embed = nn.Linear(n_features, hidden)
        self.conv = RelationalConv(2 * hidden, hidden)
        self.readout = nn.Linear(hidden, out_dim)
        self.n_layers = n_layers

    def forward(self, graph: FormulaGraph) -> torch.Tensor:
        """A batch of G formula graphs -> (G, out_dim)."""
        h0 = self.embed(graph.x)  # (N, hidden)
        h = h0
        for _ in range(self.n_layers):
            h = torch.tanh(self.conv(torch.cat([h, h0], dim=-1), graph.edge_index, graph.edge_type))
        return self.readout(h[graph.root])  # (G, out_dim)


POOLS = ("meanmax", "mean", "flatten")


class TrajectoryEncoder(nn.Module):
    def __init__(self, *, transition_dim: int, dim: int = 32, dim_mults: tuple[int, ...] = (1, 4, 8),
                 kernel: int = 5, pool: str = "meanmax", knots: int | None = None) -> None:
        super().__init__()
        if pool not in POOLS:
            raise ValueError(f"pool must be one of {POOLS}, got {pool!r}")
        if pool == "flatten" and not knots:
            raise ValueError("pool='flatten' needs the trajectory length: pass knots=")
        dims = [transition_dim, *(dim * m for m in dim_mults)]
        self.time_mlp = nn.Sequential(
            SinusoidalPosEmb(dim), nn.Linear(dim, dim * 4), Mish(), nn.Linear(dim * 4, dim))
        self.levels = nn.ModuleList(
            nn.ModuleList([ResidualTemporalBlock(a, b, dim, kernel), ResidualTemporalBlock(b, b, dim, kernel),
                           downsample(b)]) for a, b in zip(dims[:-1], dims[1:]))
        self.pool = pool
        self.knots = knots
        length = knots or 1
        for _ in dim_mults:  # each downsample: ceil(length / 2)
            length = (length + 1) // 2
        self.out_dim = dims[-1] * {"meanmax": 2, "mean": 1, "flatten": length}[pool]

    def forward(self, x: torch.Tensor, t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x (B, H, transition), t (B,) -> features (B, out_dim), time embedding (B, dim)."""
        t_emb = self.time_mlp(t)
        h = x.transpose(1, 2)  # (B, transition, H)
        for block1, block2, down in self.levels:
            h = down(block2(block1(h, t_emb), t_emb))
        if self.pool == "flatten":
            if x.shape[1] != self.knots:
                raise ValueError(f"pool='flatten' was built for {self.knots} knots, got {x.shape[1]}")
            pooled = h.flatten(1)
        elif self.pool == "mean":
            pooled = h.mean(-1)
        else:
            pooled = torch.cat([h.mean(-1), h.amax(-1)], -1)
        return pooled, t_emb  # (B, out_dim), (B, dim)


class ValueNet(nn.Module):
    def __init__(self, *, transition_dim: int, n_formula_features: int, dim: int = 32,
                 dim_mults: tuple[int, ...] = (1, 4, 8), formula_dim: int = 32, hidden: int = 256,
                 pool: str = "meanmax", knots: int | None = None) -> None:
        super().__init__()
        self.trajectory = TrajectoryEncoder(transition_dim=transition_dim, dim=dim, dim_mults=dim_mults,
                                            pool=pool, knots=knots)
        self.formula = FormulaEncoder(n_features=n_formula_features, out_dim=formula_dim)
        self.head = nn.Sequential(
            nn.Linear(self.trajectory.out_dim + dim + formula_dim, hidden), Mish(), nn.Linear(hidden, 1))

    def forward(self, x: torch.Tensor, t: torch.Tensor, formula_emb: torch.Tensor) -> torch.Tensor:
        """x (B, H, transition), t (B,), formula_emb (B, formula_dim) -> (B,) predicted value."""
        features, t_emb = self.trajectory(x, t)
        return self.head(torch.cat([features, t_emb, formula_emb], dim=-1)).squeeze(-1)

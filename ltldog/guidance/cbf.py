"""SafeDiffuser's robust-safe (RoS) diffusion: a control-barrier filter after every reverse step.

Facts (reference/baselines-and-reproducibility.md §3, Weixy21/SafeDiffuser
`diffuser/models/diffusion.py`): at each reverse step t -> s the DDPM proposal x_s is
filtered waypoint by waypoint. With u = x_new - x_t and the proposed move ref = x_s - x_t,
solve min ||u - ref||^2 subject to grad b(x_t) . u + k b(x_t) >= 0 for every barrier b
(b >= 0 is safe; k = 1, a linear class-K function with unit step), then x_new = x_t + u.
Only the planned positions are filtered; actions and velocities keep the proposal.

Here each barrier is a superellipse around an avoided block, b(p) = sum(((p - c) / a)^4) - 1
- margin (SafeDiffuser's "C-spec" shape and 0.01 robust margin), in world coordinates, so the
square blocks are "slightly reshaped" into rounded squares that contain them. For one
barrier the QP's solution is closed form: the Euclidean projection of ref onto the half-space.
For several, the projections are applied one after another; that is the QP's solution
whenever at most one constraint is active per waypoint, which holds for blocks whose
superellipses do not overlap (the Maze2d-Large blocks are cells apart). Unlike the authors'
code, which solves one plan at a time, the filter runs on the whole batch at once.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import torch

from ..data.windows import MAZE2D_FIELDS, Normalizer
from ..models.diffusion import Cond, GaussianDiffusion, apply_conditioning
from .sample import Guide


@dataclass(frozen=True)
class Superellipse:
    """b(p) = ((x - cx)/a)^power + ((y - cy)/a)^power - 1; b > 0 outside."""
    centre: tuple[float, float]
    half_width: float
    power: int = 4

    def value_and_grad(self, p: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        d = (p - p.new_tensor(self.centre)) / self.half_width
        value = (d ** self.power).sum(-1) - 1.0
        grad = self.power * d ** (self.power - 1) / self.half_width
        return value, grad


def square_barrier(centre: Sequence[float], half_side: float, power: int = 4) -> Superellipse:
    """The superellipse that just contains an axis-aligned square (its corners on the curve)."""
    return Superellipse((float(centre[0]), float(centre[1])), half_side * 2 ** (1 / power), power)


@dataclass
class CBFGuide(Guide):
    """RoS filter on the position columns `pos` of normalised plans; `positions` is the
    normaliser of those columns (world <-> normalised)."""
    barriers: Sequence[Superellipse]
    positions: Normalizer
    pos: slice = field(default_factory=lambda: MAZE2D_FIELDS["position"])
    k: float = 1.0
    margin: float = 0.01

    def _world(self, x: torch.Tensor) -> torch.Tensor:
        return self.positions.unnormalize(x[..., self.pos], clip=False)

    def filter(self, prev: torch.Tensor, proposal: torch.Tensor) -> torch.Tensor:
        """World positions (..., 2): the RoS step from `prev` towards `proposal`."""
        u = proposal - prev
        for barrier in self.barriers:
            b, grad = barrier.value_and_grad(prev)
            b = b - self.margin
            slack = (grad * u).sum(-1) + self.k * b
            fix = torch.where(slack < 0, -slack / (grad * grad).sum(-1).clamp_min(1e-12), torch.zeros_like(slack))
            u = u + fix[..., None] * grad
        return prev + u

    def after_step(self, diffusion: GaussianDiffusion, x_t: torch.Tensor, x_s: torch.Tensor,
                   t: int, s: int, cond: Cond) -> torch.Tensor:
        world = self.filter(self._world(x_t), self._world(x_s))
        out = x_s.clone()
        out[..., self.pos] = self.positions.normalize(world)
        return apply_conditioning(out, cond, diffusion.action_dim)


def barrier_values(barriers: Sequence[Superellipse], xy: np.ndarray) -> np.ndarray:
    """min over barriers of b at world positions (..., 2), for plots and checks."""
    p = torch.as_tensor(xy, dtype=torch.float64)
    return torch.stack([b.value_and_grad(p)[0] for b in barriers], -1).min(-1).values.numpy()

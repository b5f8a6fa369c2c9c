"""Proposition regions and the labelling function that turns positions into their margins.

A region is anything with `margin(xy) -> (...)`, positive strictly inside; `label` stacks
the margins of several regions into the (..., P) tensor the LTLf evaluator reads. Maze2d
uses axis-aligned squares (`Square`), PushT circles (`Circle`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping, Protocol

import numpy as np
import torch


class HasMargin(Protocol):
    def margin(self, xy: torch.Tensor) -> torch.Tensor: ...


@dataclass(frozen=True)
class Square:
    """An axis-aligned square in world xy."""

    name: str
    centre: tuple[float, float]
    half_size: float

    def margin(self, xy: torch.Tensor) -> torch.Tensor:
        """(..., 2) -> (...): half_size - Chebyshev distance to the centre; > 0 strictly inside."""
        c = torch.as_tensor(self.centre, dtype=xy.dtype, device=xy.device)
        return self.half_size - (xy - c).abs().amax(-1)


@dataclass(frozen=True)
class Circle:
    """A disc: margin 1 - distance / radius (1 at the centre, 0 on the rim)."""

    centre: tuple[float, float]
    radius: float

    def margin(self, xy: torch.Tensor) -> torch.Tensor:
        centre = xy.new_tensor(self.centre)
        return 1.0 - torch.linalg.vector_norm(xy - centre, dim=-1) / self.radius


def label(xy: torch.Tensor | np.ndarray,
          regions: Mapping[str, HasMargin] | Iterable[HasMargin]) -> torch.Tensor:
    """Margins (..., P) of positions (..., 2) to the P regions, in order; differentiable in xy."""
    xy = torch.as_tensor(xy)
    if not xy.is_floating_point():
        xy = xy.to(torch.get_default_dtype())
    if xy.shape[-1] != 2:
        raise ValueError(f"label expects positions (..., 2), got shape {tuple(xy.shape)}")
    chosen = list(regions.values()) if isinstance(regions, Mapping) else list(regions)
    if not chosen:
        raise ValueError("label needs at least one region")
    return torch.stack([r.margin(xy) for r in chosen], -1)

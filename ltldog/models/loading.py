"""Loading trained weights into a freshly built network.

A network's buffers (noise schedules, the map table of `MapFeatures`) are functions of its
config, rebuilt exactly when the network is built; a 16-bit copy of a state dict (the shipped
weights) rounds them, and a rounded schedule breaks sampling (float16 turns
`alphas_cumprod[0]` = 0.99981 into 1.0, so the last reverse step divides 0 by 0). So only the
parameters are taken from the weights; the buffers stay the network's own, after a check that
the stored ones are the same up to float16 rounding.
"""
from __future__ import annotations

from typing import Mapping

import torch
from torch import nn


def load_weights(module: nn.Module, weights: Mapping[str, torch.Tensor]) -> nn.Module:
    """Load `weights`' parameters into `module` (strictly: the same keys), keeping its own
    buffers; a stored buffer that differs from the module's beyond float16 rounding (another
    config) raises ValueError naming it."""
    own = module.state_dict()
    buffers = {name for name, _ in module.named_buffers()}
    for name in sorted(buffers & set(weights)):
        if not _same_in_half(own[name], weights[name]):
            raise ValueError(f"stored buffer {name!r} differs from the one this config builds: the weights are of "
                             f"another config")
    module.load_state_dict({k: own[k] if k in buffers else v for k, v in weights.items()})
    return module


def _same_in_half(built: torch.Tensor, stored: torch.Tensor) -> bool:
    if built.shape != stored.shape:
        return False
    if not (built.is_floating_point() and stored.is_floating_point()):
        return torch.equal(built, stored.to(built.dtype))
    a, b = built.half().float(), stored.half().float()
    return torch.allclose(a, b, rtol=2e-3, atol=1e-4, equal_nan=True)


__all__ = ["load_weights"]

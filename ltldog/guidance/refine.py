"""Plan refinement (this project's variant, not the paper's): after sampling, a few Adam steps
on the clean plans that still fail, raising the formula value under a step-length penalty.

loss = -value(x) + penalty * sum_t relu(|pos_{t+1} - pos_t| - max_step)^2, over the position
columns only (velocities and actions are left as sampled), start and goal re-pinned after
every step. It is no longer a sample of the model; only rollout satisfaction says whether a
controller can follow a refined plan (reference/guidance-prototype.md).
"""
from __future__ import annotations

import torch

from ..models.diffusion import Cond, apply_conditioning


def refine(x0: torch.Tensor, value_fn, cond: Cond, *, action_dim: int, max_step: float,
           steps: int = 30, lr: float = 0.02, penalty: float = 100.0) -> torch.Tensor:
    """Refined copy of normalised plans x0 (B, H, transition); satisfied plans are untouched.
    `value_fn(x, rows)` as for `PosteriorGuide`."""
    pos = slice(action_dim, action_dim + 2)
    with torch.no_grad():
        todo = value_fn(x0, torch.arange(x0.shape[0])) <= 0
    if not todo.any():
        return x0
    rows = torch.nonzero(todo).squeeze(1)
    x = x0[todo].clone()
    sub_cond = {k: v[todo] for k, v in cond.items()}
    p = x[..., pos].clone().requires_grad_(True)
    opt = torch.optim.Adam([p], lr=lr)
    for _ in range(steps):
        plan = apply_conditioning(torch.cat([x[..., :action_dim], p, x[..., action_dim + 2:]], -1),
                                  sub_cond, action_dim)
        step = (plan[:, 1:, pos] - plan[:, :-1, pos]).norm(dim=-1)
        loss = -value_fn(plan, rows).sum() + penalty * torch.relu(step - max_step).pow(2).sum()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        refined = apply_conditioning(torch.cat([x[..., :action_dim], p, x[..., action_dim + 2:]], -1),
                                     sub_cond, action_dim)
        out = x0.clone()
        out[todo] = refined
    return out

"""Differentiable quantitative LTLf: `evaluate(formula, values, props)`.

Proposition values are real (positive = true, e.g. a signed margin to a region). Negation
is `-x`; and/or are soft min/max by log-sum-exp with temperature tau (the paper's smoothing
factor gamma = rho = 1/tau; LTLDoG uses rho = 1000, so tau = 1e-3): `smax(x) = tau *
logsumexp(x / tau)`. With `temperature=0` the value is the exact hard robustness (min/max),
whose sign agrees with `check` wherever no value is 0. The work is done in units of tau
(values / tau), so every soft max is one `logaddexp` or `logsumexp`.

Two readings of the temporal operators (`semantics`):
- "ltlf" (default, correct LTLf): every subformula has a value at every step t, judged on
  the suffix from t. `F`/`G` are reverse cumulative soft max/min. `X` is strong (false at
  the last step). `a U b` at t is max_{k>=t} min(b_k, min_{t<=j<k} a_j); it is the fixed
  point of u_t = max(b_t, min(a_t, u_{t+1})), a composition of clamp maps u -> max(p, min(q,
  u)). Clamp maps compose into clamp maps, so the suffix compositions come from a
  work-efficient parallel scan (log2 T levels, about 2T compositions) instead of a loop
  over time; soft max/min inside the scan keep it smooth, and its soft bias is bounded by
  about 4 log2(T) log(2) tau.
- "dtl" (the authors' code: the DTL toolbox of Xu et al. 2022 as vendored by
  clear-nus/ltldog `maze2d/dtl/tl/evaluator.py`): `G a` is one soft min over the whole
  trace, broadcast to every step; `a W b` = min_i max(a_i, max_{j<=i} b_j) over the whole
  trace, broadcast; `a U b` = `(a W b) & F b`; `X a` shifts and pads the last step with +1;
  `true` and `false` are both 0. At the root this equals "ltlf" for flat formulas such as
  `(~p1 U p4)` or `G !p0`, but a nested temporal operator is judged from step 0 rather than
  from the step where its parent needs it (reference/temporal-logic.md §1.4). And/or chains
  are n-ary in both readings, as in DTL.
"""
from __future__ import annotations

import math
from typing import Sequence

import torch

from .semantics import fold, group_by_skeleton
from .syntax import Formula

SEMANTICS = ("ltlf", "dtl")
BIG = 1e6  # the value of `true` under "ltlf" (and of the padding of X and U), in value units


class _MinMax:
    """Max/min primitives: soft (log-sum-exp, values in units of tau) or hard."""

    def __init__(self, hard: bool) -> None:
        self.hard = hard

    def max2(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return torch.maximum(x, y) if self.hard else torch.logaddexp(x, y)

    def min2(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return torch.minimum(x, y) if self.hard else -torch.logaddexp(-x, -y)

    def maxn(self, xs: list[torch.Tensor]) -> torch.Tensor:
        if len(xs) == 2:
            return self.max2(*xs)
        stacked = torch.stack(torch.broadcast_tensors(*xs))
        return stacked.amax(0) if self.hard else torch.logsumexp(stacked, 0)

    def minn(self, xs: list[torch.Tensor]) -> torch.Tensor:
        return -self.maxn([-x for x in xs])

    def max_all(self, x: torch.Tensor) -> torch.Tensor:
        """(G, T) -> (G, 1): max over time."""
        return x.amax(-1, keepdim=True) if self.hard else torch.logsumexp(x, -1, keepdim=True)

    def cummax(self, x: torch.Tensor) -> torch.Tensor:
        """Prefix max along time: out_t = max_{j<=t} x_j."""
        return torch.cummax(x, -1).values if self.hard else torch.logcumsumexp(x, -1)

    def suffix_max(self, x: torch.Tensor) -> torch.Tensor:
        """out_t = max_{k>=t} x_k."""
        return self.cummax(x.flip(-1)).flip(-1)


class _Robustness:
    """Negation, and, or shared by both readings: -x, soft (or hard) min and max."""

    ops: _MinMax

    def neg(self, x: torch.Tensor) -> torch.Tensor:
        return -x

    def conj(self, xs: list[torch.Tensor]) -> torch.Tensor:
        return self.ops.minn(xs)

    def disj(self, xs: list[torch.Tensor]) -> torch.Tensor:
        return self.ops.maxn(xs)


class SoftLTLf(_Robustness):
    """Correct LTLf robustness over (group, time) tensors."""

    def __init__(self, ops: _MinMax, big: float) -> None:
        self.ops, self.big = ops, big

    def const(self, value: bool, like: torch.Tensor) -> torch.Tensor:
        return torch.full_like(like, self.big if value else -self.big)


    def next(self, x: torch.Tensor) -> torch.Tensor:
        return torch.cat([x[:, 1:], torch.full_like(x[:, :1], -self.big)], dim=1)

    def eventually(self, x: torch.Tensor) -> torch.Tensor:
        return self.ops.suffix_max(x)

    def always(self, x: torch.Tensor) -> torch.Tensor:
        return -self.ops.suffix_max(-x)

    def until(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        # u_t = max(b_t, min(a_t, u_{t+1})) with u_T = false: the clamp offset of the suffix map.
        return _suffix_clamps(b, a, self.ops, self.big)[0]

    def weak_until(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        # The same recursion with u_T = true: max(p, min(q, true)) = max(p, q).
        p, q = _suffix_clamps(b, a, self.ops, self.big)
        return self.ops.max2(p, q)


def _compose(p1, q1, p2, q2, ops: _MinMax):
    """Clamp maps c(u) = max(p, min(q, u)): c1(c2(u)) = max(max(p1, min(q1, p2)), min(q1, q2, u))."""
    return ops.max2(p1, ops.min2(q1, p2)), ops.min2(q1, q2)


def _suffix_clamps(p: torch.Tensor, q: torch.Tensor, ops: _MinMax, big: float):
    """Suffix compositions c_t o c_{t+1} o ... o c_{T-1} of the clamp maps (p_t, q_t), (G, T) each.

    Work-efficient scan: compose neighbouring pairs, scan the half-length sequence, then fill
    in the odd positions; about 2T compositions over log2(T) levels.
    """
    T = p.shape[-1]
    if T == 1:
        return p, q
    if T % 2:  # pad with the identity map (p = false, q = true)
        p = torch.cat([p, torch.full_like(p[:, :1], -big)], dim=1)
        q = torch.cat([q, torch.full_like(q[:, :1], big)], dim=1)
    pe, qe, po, qo = p[:, 0::2], q[:, 0::2], p[:, 1::2], q[:, 1::2]
    sp, sq = _suffix_clamps(*_compose(pe, qe, po, qo, ops), ops, big)  # even starts
    nxt_p = torch.cat([sp[:, 1:], torch.full_like(sp[:, :1], -big)], dim=1)
    nxt_q = torch.cat([sq[:, 1:], torch.full_like(sq[:, :1], big)], dim=1)
    op, oq = _compose(po, qo, nxt_p, nxt_q, ops)  # odd starts: c_{2i+1} o S_{i+1}
    out_p = torch.stack([sp, op], dim=-1).reshape(p.shape[0], -1)[:, :T]
    out_q = torch.stack([sq, oq], dim=-1).reshape(q.shape[0], -1)[:, :T]
    return out_p, out_q


class DTLCompat(_Robustness):
    """The authors' DTL evaluator: temporal operators aggregate over the whole trace from step 0."""

    def __init__(self, ops: _MinMax, one: float) -> None:
        self.ops, self.one = ops, one  # `one` is +1 value unit (the X padding) in working units

    def const(self, value: bool, like: torch.Tensor) -> torch.Tensor:
        return torch.zeros_like(like)


    def next(self, x: torch.Tensor) -> torch.Tensor:
        return torch.cat([x[:, 1:], torch.full_like(x[:, :1], self.one)], dim=1)

    def always(self, x: torch.Tensor) -> torch.Tensor:
        return (-self.ops.max_all(-x)).expand_as(x)

    def eventually(self, x: torch.Tensor) -> torch.Tensor:
        return self.ops.max_all(x).expand_as(x)

    def weak_until(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        a, b = torch.broadcast_tensors(a, b)
        return self.always(self.ops.max2(a, self.ops.cummax(b)))

    def until(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return self.conj([self.weak_until(a, b), self.eventually(b)])


def evaluate(
    formula: Formula | Sequence[Formula],
    values: torch.Tensor,
    props: Sequence[str],
    *,
    temperature: float = 1e-3,
    semantics: str = "ltlf",
) -> torch.Tensor:
    """Quantitative satisfaction at step 0, differentiable in `values`.

    formula: one formula for the batch or a sequence of B formulas (element b judged by
        formula b; formulas sharing a skeleton are evaluated together in one pass).
    values: real tensor (B, T, P) or (T, P); column p is proposition `props[p]`.
    temperature: tau of the soft min/max (0 = exact hard robustness).
    semantics: "ltlf" (correct suffix semantics) or "dtl" (the authors' evaluator).
    Returns a tensor (B,) (or () for a (T, P) input), positive iff satisfied in the hard limit;
    half-precision values are evaluated (and returned) in float32, an empty batch gives (0,).
    """
    if semantics not in SEMANTICS:
        raise ValueError(f"unknown semantics {semantics!r}; choose one of {SEMANTICS}")
    if not (isinstance(temperature, (int, float)) and math.isfinite(temperature)) or temperature < 0:
        raise ValueError(f"temperature must be a finite number >= 0, got {temperature!r}")
    values = _as_value_tensor(values, props)
    if values.dtype in (torch.float16, torch.bfloat16):  # their range overflows at BIG / tau
        values = values.float()
    single = values.ndim == 2
    batch = values[None] if single else values
    if batch.shape[0] == 0:
        if not isinstance(formula, Formula) and len(formula) != 0:
            raise ValueError(f"got {len(formula)} formulas for a batch of 0 traces")
        return batch.new_zeros(0)
    hard = temperature == 0
    scale = 1.0 if hard else 1.0 / temperature
    ops = _MinMax(hard)
    if semantics == "ltlf":
        algebra = SoftLTLf(ops, BIG * scale)
    else:
        algebra = DTLCompat(ops, 1.0 * scale)
    rows, results = [], []
    for group in group_by_skeleton(formula, batch.shape[0], props):
        index = torch.as_tensor(group.rows, device=batch.device)
        cols = torch.tensor(group.columns, device=batch.device)
        leaves = batch[index[:, None], :, cols].permute(1, 0, 2)  # (slots, G, T)
        if not hard:
            leaves = leaves * scale
        like = batch.new_zeros(len(index), batch.shape[1])
        results.append(fold(group.skeleton, list(leaves), algebra, like)[:, 0])
        rows.append(index)
    order = torch.cat(rows)
    out = torch.cat(results)[torch.argsort(order)]
    if not hard:
        out = out * temperature
    return out[0] if single else out


def _as_value_tensor(values: torch.Tensor, props: Sequence[str]) -> torch.Tensor:
    if not isinstance(values, torch.Tensor):
        raise TypeError(f"values must be a torch.Tensor, got {type(values).__name__}")
    if not values.is_floating_point():
        raise TypeError(f"values must be a floating tensor, got {values.dtype}")
    if values.ndim not in (2, 3):
        raise ValueError(f"values must be (T, P) or (B, T, P), got shape {tuple(values.shape)}")
    if values.shape[-1] != len(props):
        raise ValueError(
            f"values have {values.shape[-1]} proposition columns but {len(props)} props were named"
        )
    if values.shape[-2] == 0:
        raise ValueError("values have no time steps (T = 0); LTLf needs T >= 1")
    return values

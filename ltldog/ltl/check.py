"""Exact finite-trace LTLf satisfaction, vectorised over a batch of boolean traces.

Semantics at position 0 of a trace of length T >= 1 (De Giacomo & Vardi, IJCAI 2013):
strong next `X a` is false at the last step; `a U b` needs b at some k >= t with a at every
step in [t, k); `a W b` = `(a U b) | G a`; `a R b` = `!(!a U !b)`. Every operator is computed
for all time steps at once with cumulative operations along time (no Python loop over time):
`a U b` holds at t iff the first step k >= t where b holds exists and comes no later than the
first step where a fails.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from .semantics import fold, group_by_skeleton
from .syntax import Formula

_CHUNK = 8192  # traces judged at once; bounds memory for 100k-trace batches


def _first_index(x: np.ndarray) -> np.ndarray:
    """(G, T) bool -> (G, T) int: the smallest k >= t with x[:, k], or T if there is none."""
    T = x.shape[-1]
    idx = np.where(x, np.arange(T, dtype=np.int32), np.int32(T))
    return np.minimum.accumulate(idx[:, ::-1], axis=1)[:, ::-1]


class BooleanAlgebra:
    """Exact LTLf over (group, time) boolean arrays."""

    def const(self, value: bool, like: np.ndarray) -> np.ndarray:
        return np.full(like.shape, value, dtype=bool)

    def neg(self, x: np.ndarray) -> np.ndarray:
        return ~x

    def conj(self, xs: list[np.ndarray]) -> np.ndarray:
        return np.logical_and.reduce(xs)

    def disj(self, xs: list[np.ndarray]) -> np.ndarray:
        return np.logical_or.reduce(xs)

    def next(self, x: np.ndarray) -> np.ndarray:
        out = np.zeros_like(x)
        out[:, :-1] = x[:, 1:]
        return out

    def eventually(self, x: np.ndarray) -> np.ndarray:
        return np.logical_or.accumulate(x[:, ::-1], axis=1)[:, ::-1]

    def always(self, x: np.ndarray) -> np.ndarray:
        return np.logical_and.accumulate(x[:, ::-1], axis=1)[:, ::-1]

    def weak_until(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return _first_index(b) <= _first_index(~a)

    def until(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        first_b = _first_index(b)
        return (first_b < b.shape[-1]) & (first_b <= _first_index(~a))


def check(
    formula: Formula | Sequence[Formula], trace: np.ndarray, props: Sequence[str]
) -> np.ndarray:
    """Exact LTLf verdict at position 0.

    formula: one formula for the whole batch, or a sequence of B formulas (element b judged
        by formula b; formulas sharing a skeleton are judged together).
    trace: bool array (T, P) or (B, T, P); column p is proposition `props[p]`.
    Returns a bool array of shape () for a (T, P) trace, (B,) for a batch.
    """
    trace = _as_bool_trace(trace, props)
    single = trace.ndim == 2
    batch = trace[None] if single else trace
    out = np.zeros(batch.shape[0], dtype=bool)
    algebra = BooleanAlgebra()
    for group in group_by_skeleton(formula, batch.shape[0], props):
        for start in range(0, len(group.rows), _CHUNK):
            rows = group.rows[start : start + _CHUNK]
            cols = group.columns[start : start + _CHUNK]
            leaves = batch[rows[:, None], :, cols].transpose(1, 0, 2)  # (slots, G, T)
            like = np.zeros((len(rows), batch.shape[1]), dtype=bool)
            out[rows] = fold(group.skeleton, list(leaves), algebra, like)[:, 0]
    return out[0] if single else out


def _as_bool_trace(trace: np.ndarray, props: Sequence[str]) -> np.ndarray:
    if hasattr(trace, "detach"):  # a torch tensor
        trace = trace.detach().cpu().numpy()
    trace = np.asarray(trace)
    if trace.dtype != bool:
        raise TypeError(
            f"trace must be a bool array, got dtype {trace.dtype}; "
            "threshold real values first (e.g. values > 0)"
        )
    if trace.ndim not in (2, 3):
        raise ValueError(f"trace must be (T, P) or (B, T, P), got shape {trace.shape}")
    if trace.shape[-1] != len(props):
        raise ValueError(
            f"trace has {trace.shape[-1]} proposition columns but {len(props)} props were named"
        )
    if trace.shape[-2] == 0:
        raise ValueError("trace has no time steps (T = 0); LTLf needs T >= 1")
    return trace

"""The machinery shared by the exact checker and the differentiable evaluator.

Both judge a batch of traces, element b by its own formula. Formulas with the same skeleton
(tree up to proposition names) form one `Group`; a group is judged in one vectorised pass by
folding its skeleton over per-slot value arrays of shape (group, time) with an `Algebra`
(boolean for `check`, soft or hard robustness for `evaluate`). Derived operators (`->`,
`<->`, `R`) are rewritten here once, so an algebra only implements the core ones.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, Protocol, Sequence, TypeVar

import numpy as np

from .syntax import (
    Always, And, Binary, Const, Eventually, Formula, Iff, Implies, Next, Not, Or, Prop, Release,
    Until, WeakUntil,
)

V = TypeVar("V")


class Algebra(Protocol[V]):
    """Truth values over (group, time) arrays; each method returns a value per time step."""

    def const(self, value: bool, like: V) -> V: ...
    def neg(self, x: V) -> V: ...
    def conj(self, xs: list[V]) -> V: ...
    def disj(self, xs: list[V]) -> V: ...
    def next(self, x: V) -> V: ...
    def eventually(self, x: V) -> V: ...
    def always(self, x: V) -> V: ...
    def until(self, a: V, b: V) -> V: ...
    def weak_until(self, a: V, b: V) -> V: ...


def _flatten(f: Formula, cls: type) -> list[Formula]:
    """Operands of a chain of one associative operator: `a & (b & c)` -> [a, b, c]."""
    if isinstance(f, cls):
        return _flatten(f.left, cls) + _flatten(f.right, cls)
    return [f]


def fold(f: Formula, leaves: Sequence[V], algebra: Algebra[V], like: V) -> V:
    """Value per time step of skeleton `f`, slot `_k` taking `leaves[k]` (each (group, time))."""
    go = lambda g: fold(g, leaves, algebra, like)  # noqa: E731
    if isinstance(f, Prop):
        return leaves[int(f.name[1:])]
    if isinstance(f, Const):
        return algebra.const(f.value, like)
    if isinstance(f, Not):
        return algebra.neg(go(f.arg))
    if isinstance(f, Next):
        return algebra.next(go(f.arg))
    if isinstance(f, Eventually):
        return algebra.eventually(go(f.arg))
    if isinstance(f, Always):
        return algebra.always(go(f.arg))
    if isinstance(f, And):
        return algebra.conj([go(g) for g in _flatten(f, And)])
    if isinstance(f, Or):
        return algebra.disj([go(g) for g in _flatten(f, Or)])
    assert isinstance(f, Binary), f"unknown formula node {type(f).__name__}"
    left, right = go(f.left), go(f.right)
    if isinstance(f, Implies):
        return algebra.disj([algebra.neg(left), right])
    if isinstance(f, Iff):
        forward = algebra.disj([algebra.neg(left), right])
        return algebra.conj([forward, algebra.disj([algebra.neg(right), left])])
    if isinstance(f, Until):
        return algebra.until(left, right)
    if isinstance(f, WeakUntil):
        return algebra.weak_until(left, right)
    if isinstance(f, Release):
        return algebra.neg(algebra.until(algebra.neg(left), algebra.neg(right)))
    raise TypeError(f"unknown formula node {type(f).__name__}")


@dataclass(frozen=True)
class Group(Generic[V]):
    """Batch elements that share one skeleton."""

    skeleton: Formula
    rows: np.ndarray  # (group,) indices into the batch
    columns: np.ndarray  # (group, slots) proposition column of each skeleton slot


def group_by_skeleton(
    formula: Formula | Sequence[Formula], batch: int, props: Sequence[str]
) -> list[Group]:
    """Split a batch into skeleton groups; `formula` is one formula or one per element."""
    column_of = {name: i for i, name in enumerate(props)}
    if len(column_of) != len(props):
        raise ValueError(f"proposition names must be distinct, got {list(props)}")

    def columns(f: Formula) -> list[int]:
        if not isinstance(f, Formula):
            hint = " (parse text with ltldog.ltl.parse first)" if isinstance(f, str) else ""
            raise TypeError(f"expected a Formula, got {type(f).__name__}{hint}")
        for name in f.props:
            if name not in column_of:
                raise ValueError(
                    f"unknown proposition {name!r} in formula {str(f)!r}; props are {list(props)}"
                )
        return [column_of[name] for name in f.leaves]

    if isinstance(formula, (Formula, str)):
        cols = np.asarray(columns(formula), dtype=np.int64).reshape(1, -1)
        rows = np.arange(batch)
        return [Group(formula.skeleton, rows, np.broadcast_to(cols, (batch, cols.shape[1])))]
    formulas = list(formula)
    if len(formulas) != batch:
        raise ValueError(f"got {len(formulas)} formulas for a batch of {batch} traces")
    by_key: dict[str, list[int]] = {}
    for b, f in enumerate(formulas):
        if not isinstance(f, Formula):
            columns(f)  # raises the TypeError
        by_key.setdefault(f.skeleton_key, []).append(b)
    cache: dict[Formula, list[int]] = {}
    groups = []
    for members in by_key.values():
        for b in members:
            if formulas[b] not in cache:
                cache[formulas[b]] = columns(formulas[b])
        cols = [cache[formulas[b]] for b in members]
        n_slots = len(cols[0])
        groups.append(
            Group(
                formulas[members[0]].skeleton,
                np.asarray(members, dtype=np.int64),
                np.asarray(cols, dtype=np.int64).reshape(len(members), n_slots),
            )
        )
    return groups

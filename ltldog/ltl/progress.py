"""LTLf progression: the formula the rest of a trace must satisfy once some steps are seen.

`progress(f, prefix)` is f' with `check(f, prefix + rest) == holds(f', rest)` for every
continuation `rest`, the empty one included (`holds(f', empty) == at_end(f')`). One step:

    p -> its label      X a -> a & F true      F a -> a' | F a      G a -> a' & G a
    a U b -> b' | (a' & (a U b))      a W b -> b' | (a' & (a W b))      a R b -> b' & (a' | (a R b))

(a' is a progressed by the same step; the Boolean operators progress their operands.) Strong
next needs a step to follow: `F true` holds on every non-empty trace and on no empty one. On
the empty remainder (`at_end`) a proposition, X, F and U are false; G, W and R are true. The
results are simplified as they are built (constants absorbed, nested conjunctions and
disjunctions flattened with duplicates and complementary pairs removed, double negation),
using only rewrites that also hold on the empty remainder, so progressed formulas stay small
and a decided formula becomes `true` or `false`.
"""
from __future__ import annotations

from functools import lru_cache
from typing import Sequence

import numpy as np

from .syntax import (
    Always, And, Binary, Const, Eventually, Formula, Iff, Implies, Next, Not, Or, Prop, Release, Until, WeakUntil,
)

TRUE, FALSE = Const(True), Const(False)
GOES_ON = Eventually(TRUE)  # "the trace has another step"


def progress(formula: Formula | Sequence[Formula], labels: np.ndarray,
             props: Sequence[str]) -> Formula | list[Formula]:
    """The progression of `formula` through the steps of `labels`.

    labels: bool (k, P) for one formula, or (B, k, P) with one formula or a sequence of B
        formulas (row b progresses formula b); column p is proposition `props[p]`; k may be 0.
    Returns one formula for a (k, P) prefix, a list of B formulas for a batch.
    """
    labels = np.asarray(labels)
    if labels.dtype != bool or labels.ndim not in (2, 3) or labels.shape[-1] != len(props):
        raise ValueError(f"labels must be a bool (k, P) or (B, k, P) array with P = {len(props)} "
                         f"columns (props {list(props)}), got {labels.dtype} {labels.shape}")
    if labels.ndim == 2:
        if not isinstance(formula, Formula):
            raise TypeError("a (k, P) prefix progresses one formula; give a (B, k, P) batch for several")
        return progress([formula], labels[None], props)[0]
    formulas = [formula] * len(labels) if isinstance(formula, Formula) else list(formula)
    if len(formulas) != len(labels):
        raise ValueError(f"{len(formulas)} formulas for a batch of {len(labels)} prefixes")
    names = np.asarray(props)
    out = []
    for f, rows in zip(formulas, labels):
        for row in rows:
            f = progress_step(f, frozenset(names[row].tolist()))
        out.append(f)
    return out


def progress_step(formula: Formula, true_props: frozenset[str]) -> Formula:
    """`formula` progressed by one step at which exactly `true_props` hold."""
    return _step(formula, true_props & frozenset(formula.props))


@lru_cache(maxsize=65536)
def _step(f: Formula, letter: frozenset[str]) -> Formula:
    if isinstance(f, Const):
        return f
    if isinstance(f, Prop):
        return Const(f.name in letter)
    if isinstance(f, Not):
        return neg(_step(f.arg, letter))
    if isinstance(f, Next):
        return conj(f.arg, GOES_ON)
    if isinstance(f, Eventually):
        return disj(_step(f.arg, letter), f)
    if isinstance(f, Always):
        return conj(_step(f.arg, letter), f)
    a, b = _step(f.left, letter), _step(f.right, letter)
    if isinstance(f, And):
        return conj(a, b)
    if isinstance(f, Or):
        return disj(a, b)
    if isinstance(f, Implies):
        return disj(neg(a), b)
    if isinstance(f, Iff):
        return disj(conj(a, b), conj(neg(a), neg(b)))
    if isinstance(f, (Until, WeakUntil)):
        return disj(b, conj(a, f))
    if isinstance(f, Release):
        return conj(b, disj(a, f))
    raise TypeError(f"cannot progress {type(f).__name__}")


@lru_cache(maxsize=65536)
def at_end(f: Formula) -> bool:
    """Whether `f` holds on the empty remainder: the trace ended before its next step."""
    if isinstance(f, Const):
        return f.value
    if isinstance(f, (Prop, Next, Eventually, Until)):
        return False
    if isinstance(f, (Always, WeakUntil, Release)):
        return True
    if isinstance(f, Not):
        return not at_end(f.arg)
    a, b = at_end(f.left), at_end(f.right)
    return {And: a and b, Or: a or b, Implies: (not a) or b, Iff: a == b}[type(f)]


def verdict(f: Formula) -> bool | None:
    """True or False once progression has decided `f`, else None."""
    return f.value if isinstance(f, Const) else None


def holds(f: Formula, rest: np.ndarray, props: Sequence[str]) -> bool:
    """The verdict of `f` on the remaining steps `rest` (T, P), which may be none."""
    from .check import check

    rest = np.asarray(rest, dtype=bool)
    return at_end(f) if len(rest) == 0 else bool(check(f, rest, props))


def neg(a: Formula) -> Formula:
    """!a, simplified."""
    if isinstance(a, Const):
        return Const(not a.value)
    if isinstance(a, Not):
        return a.arg
    return Not(a)


def conj(a: Formula, b: Formula) -> Formula:
    """a & b, simplified (flattened, constants absorbed, duplicates and a & !a removed)."""
    return _junction(And, a, b)


def disj(a: Formula, b: Formula) -> Formula:
    """a | b, simplified."""
    return _junction(Or, a, b)


def _operands(kind: type[Binary], f: Formula) -> list[Formula]:
    return _operands(kind, f.left) + _operands(kind, f.right) if isinstance(f, kind) else [f]


def _junction(kind: type[Binary], a: Formula, b: Formula) -> Formula:
    unit, zero = (TRUE, FALSE) if kind is And else (FALSE, TRUE)
    terms = []
    for t in _operands(kind, a) + _operands(kind, b):
        if t == zero or neg(t) in terms:
            return zero
        if t != unit and t not in terms:
            terms.append(t)
    if not terms:
        return unit
    out = terms[0]
    for t in terms[1:]:
        out = kind(out, t)
    return out


__all__ = ["GOES_ON", "at_end", "conj", "disj", "holds", "neg", "progress", "progress_step", "verdict"]

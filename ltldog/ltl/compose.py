"""A formula as an exact Boolean combination of temporal atoms.

`decompose(f)` rewrites `f` into an equivalent formula whose top is a Boolean skeleton (And,
Or, Not, constants) over atoms, each a proposition or a formula whose top operator is temporal,
with LTLf equivalences that expose Boolean structure from under the temporal operators:

    G x = !F !x      F (x | y) = F x | F y      x -> y = !x | y      !!x = x      De Morgan

so `G (!a & !b)` becomes `!F a & !F b` and `G !a & F(b & F c)` becomes `!F a & F(b & F c)`.
`combine(skeleton, values)` evaluates the skeleton on the atoms' values with min, max and
negation, the quantitative semantics of `ltldog.ltl.evaluate` at temperature 0: a value model of
the atoms is then a value model of every formula built from them (LTLDoG-R's compositional
variant reads its learned values this way).
"""
from __future__ import annotations

from typing import Sequence

import torch

from .dtl import BIG
from .syntax import Always, And, Const, Eventually, Formula, Implies, Not, Or

# skeleton: ("atom", i) | ("const", bool) | ("not", s) | ("and", s, s) | ("or", s, s)
Skeleton = tuple


def normalise(f: Formula) -> Formula:
    """`f` with its Boolean structure exposed above the temporal operators (an equivalent formula)."""
    if isinstance(f, Not):
        return _negate(f.arg)
    if isinstance(f, (And, Or)):
        return type(f)(normalise(f.left), normalise(f.right))
    if isinstance(f, Implies):
        return Or(_negate(f.left), normalise(f.right))
    if isinstance(f, Always):
        return _negate(_eventually(_negate(f.arg)))
    if isinstance(f, Eventually):
        return _eventually(normalise(f.arg))
    return f  # a proposition, a constant, or a temporal operator kept whole (X, U, W, R, <->)


def _negate(f: Formula) -> Formula:
    """`!f`, normalised, the negation pushed through And, Or and Not."""
    if isinstance(f, Not):
        return normalise(f.arg)
    if isinstance(f, And):
        return Or(_negate(f.left), _negate(f.right))
    if isinstance(f, Or):
        return And(_negate(f.left), _negate(f.right))
    if isinstance(f, Const):
        return Const(not f.value)
    return Not(normalise(f))


def _eventually(f: Formula) -> Formula:
    """`F f` for a normalised `f`, distributed over its Ors."""
    if isinstance(f, Or):
        return Or(_eventually(f.left), _eventually(f.right))
    return Eventually(f)


def decompose(f: Formula) -> tuple[Skeleton, tuple[Formula, ...]]:
    """(Boolean skeleton, its atoms): `f` equals the skeleton with atom i replaced by atoms[i]
    (distinct atoms, in order of appearance)."""
    atoms: dict[Formula, int] = {}

    def walk(g: Formula) -> Skeleton:
        if isinstance(g, Not):
            return ("not", walk(g.arg))
        if isinstance(g, (And, Or)):
            return ("and" if isinstance(g, And) else "or", walk(g.left), walk(g.right))
        if isinstance(g, Const):
            return ("const", bool(g.value))
        return ("atom", atoms.setdefault(g, len(atoms)))

    skeleton = walk(normalise(f))
    return skeleton, tuple(atoms)


def atoms_of(formulas: Sequence[Formula]) -> list[Formula]:
    """The distinct atoms of `formulas`, in order of appearance."""
    return list(dict.fromkeys(a for f in formulas for a in decompose(f)[1]))


def combine(skeleton: Skeleton, values: torch.Tensor, big: float = BIG) -> torch.Tensor:
    """The skeleton's value from its atoms' values (..., n_atoms) -> (...): And is min, Or max,
    Not negation, a constant +-`big` (the evaluator's value of true)."""
    kind = skeleton[0]
    if kind == "atom":
        return values[..., skeleton[1]]
    if kind == "const":
        return torch.full(values.shape[:-1], big if skeleton[1] else -big, dtype=values.dtype, device=values.device)
    if kind == "not":
        return -combine(skeleton[1], values, big)
    left, right = combine(skeleton[1], values, big), combine(skeleton[2], values, big)
    return torch.minimum(left, right) if kind == "and" else torch.maximum(left, right)


def recompose(skeleton: Skeleton, atoms: Sequence[Formula]) -> Formula:
    """The formula a skeleton and its atoms stand for (`decompose`'s inverse, up to the rewrite)."""
    kind = skeleton[0]
    if kind == "atom":
        return atoms[skeleton[1]]
    if kind == "const":
        return Const(skeleton[1])
    if kind == "not":
        return Not(recompose(skeleton[1], atoms))
    return (And if kind == "and" else Or)(recompose(skeleton[1], atoms), recompose(skeleton[2], atoms))


__all__ = ["Skeleton", "atoms_of", "combine", "decompose", "normalise", "recompose"]

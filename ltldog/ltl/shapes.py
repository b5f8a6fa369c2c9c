"""Formula shapes: named families of formulas a user writes, and their normal form in Until.

A shape is a template over distinct propositions; `shape_set(shape, props, n, seed)` draws `n`
distinct instances of it, seeded. The families follow the paper's GPT-4 list (visit-all,
sequences, avoid-until, always-not) and its combinations with F and G, plus the Table III
template (LTL2Action's Until_1_2_1_1):

    until           !a U b  or  !a U (b & (!c U d))      (Until_1_2_1_1)
    sequence        F(a & F b), F(a & F(b & F c))        (Sequence_2_3, no proposition twice)
    visit_all       F a & F b, F a & F b & F c
    avoid_until     !a U b
    always_not      G !a, G (!a & !b)
    reach_avoid     G !a & F b
    avoid_sequence  G !a & F(b & F c)
    precedence      !(!a U b), !(!a U b) & !(!c U d): b only strictly after a first a (Dwyer's
                    precedence; Not over Until, no G)

`until_form(f)` rewrites F, G, W and R into Until, Not and true (`F x = true U x`,
`G x = !(true U !x)`, `a W b = (a U b) | G a`, `a R b = !(!a U !b)`): the same formula, written
with the operators a value model trained on Until formulas has seen.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from .syntax import Always, And, Binary, Const, Eventually, Formula, Not, Or, Prop, Release, Unary, Until, WeakUntil


def _conj(parts: Sequence[Formula]) -> Formula:
    out = parts[-1]
    for p in reversed(parts[:-1]):
        out = And(p, out)
    return out


def _seq(props: Sequence[str]) -> Formula:
    out: Formula = Eventually(Prop(props[-1]))
    for p in reversed(props[:-1]):
        out = Eventually(And(Prop(p), out))
    return out


def _until(p: Sequence[str]) -> Formula:
    if len(p) == 2:
        return Until(Not(Prop(p[0])), Prop(p[1]))
    return Until(Not(Prop(p[0])), And(Prop(p[1]), Until(Not(Prop(p[2])), Prop(p[3]))))


# shape -> (propositions it takes, each count with equal probability; the formula of a draw)
SHAPES: dict[str, tuple[tuple[int, ...], Callable[[list[str]], Formula]]] = {
    "until": ((2, 4), _until),
    "sequence": ((2, 3), _seq),
    "visit_all": ((2, 3), lambda p: _conj([Eventually(Prop(x)) for x in p])),
    "avoid_until": ((2,), _until),
    "always_not": ((1, 2), lambda p: Always(_conj([Not(Prop(x)) for x in p]))),
    "reach_avoid": ((2,), lambda p: And(Always(Not(Prop(p[0]))), Eventually(Prop(p[1])))),
    "avoid_sequence": ((3,), lambda p: And(Always(Not(Prop(p[0]))), _seq(p[1:]))),
    "precedence": ((2, 4), lambda p: _conj([Not(Until(Not(Prop(a)), Prop(b))) for a, b in zip(p[::2], p[1::2])])),
}


def shape_set(shape: str, props: Sequence[str], n: int, seed: int) -> list[Formula]:
    """n distinct seeded instances of `shape` over distinct propositions of `props`, in the
    order drawn."""
    if shape not in SHAPES:
        raise ValueError(f"unknown formula shape {shape!r}; known: {sorted(SHAPES)}")
    sizes, make = SHAPES[shape]
    if max(sizes) > len(props):
        raise ValueError(f"shape {shape!r} needs {max(sizes)} distinct propositions, got {len(props)}")
    rng, seen = np.random.default_rng(seed), {}
    for _ in range(1000 * n):
        if len(seen) == n:
            return list(seen)
        k = int(rng.choice(sizes))
        seen.setdefault(make([props[i] for i in rng.choice(len(props), size=k, replace=False)]), None)
    raise ValueError(f"shape {shape!r} over {len(props)} propositions has fewer than {n} distinct formulas")


def until_form(f: Formula) -> Formula:
    """`f` with F, G, W and R written in Until, Not and true (an equivalent formula)."""
    if isinstance(f, (Prop, Const)):
        return f
    if isinstance(f, Unary):
        arg = until_form(f.arg)
        if isinstance(f, Eventually):
            return Until(Const(True), arg)
        if isinstance(f, Always):
            return Not(Until(Const(True), Not(arg)))
        return type(f)(arg)
    if isinstance(f, Binary):
        left, right = until_form(f.left), until_form(f.right)
        if isinstance(f, WeakUntil):
            return Or(Until(left, right), Not(Until(Const(True), Not(left))))
        if isinstance(f, Release):
            return Not(Until(Not(left), Not(right)))
        return type(f)(left, right)
    raise TypeError(f"not a formula: {f!r}")


GRAPH_FORMS: dict[str, Callable[[Formula], Formula]] = {"as_written": lambda f: f, "until": until_form}


__all__ = ["GRAPH_FORMS", "SHAPES", "shape_set", "until_form"]

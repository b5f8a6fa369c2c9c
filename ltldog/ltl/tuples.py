"""LTL2Action prefix tuples <-> `Formula`.

LTL2Action (and LTLDoG's samplers) write formulas as nested tuples:
`('until', ('not', 'p3'), ('and', 'p5', ('until', ('not', 'p2'), 'p0')))`, with operators
'not', 'next', 'eventually', 'always', 'and', 'or', 'until' and constants 'True'/'False'.
The operators LTL2Action lacks get names of their own here: 'implies', 'iff',
'weak_until', 'release'.
"""
from __future__ import annotations

from typing import Any

from .syntax import (
    Always, And, Const, Eventually, Formula, Iff, Implies, Next, Not, Or, Prop, Release,
    Until, WeakUntil,
)

TUPLE_NAMES: dict[type, str] = {
    Not: "not", Next: "next", Eventually: "eventually", Always: "always",
    And: "and", Or: "or", Implies: "implies", Iff: "iff",
    Until: "until", WeakUntil: "weak_until", Release: "release",
}
_CLASS_BY_NAME = {name: cls for cls, name in TUPLE_NAMES.items()}
_UNARY = {"not", "next", "eventually", "always"}


def from_tuple(t: Any) -> Formula:
    """Build a `Formula` from an LTL2Action prefix tuple (or a bare proposition string)."""
    if isinstance(t, str):
        if t in ("True", "False"):
            return Const(t == "True")
        return Prop(t)
    if not isinstance(t, tuple) or not t:
        raise ValueError(f"expected a proposition string or an operator tuple, got {t!r}")
    name, args = t[0], t[1:]
    if name not in _CLASS_BY_NAME:
        raise ValueError(f"unknown operator {name!r} in {t!r}; known: {sorted(_CLASS_BY_NAME)}")
    arity = 1 if name in _UNARY else 2
    if len(args) != arity:
        raise ValueError(f"operator {name!r} takes {arity} argument(s), got {len(args)} in {t!r}")
    return _CLASS_BY_NAME[name](*(from_tuple(a) for a in args))


def to_tuple(f: Formula) -> Any:
    """The LTL2Action prefix tuple of `f` (a proposition becomes its name)."""
    if isinstance(f, Prop):
        return f.name
    if isinstance(f, Const):
        return "True" if f.value else "False"
    return (TUPLE_NAMES[type(f)], *(to_tuple(c) for c in f.children))

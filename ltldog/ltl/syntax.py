"""LTLf formulas as immutable syntax trees.

A formula is a tree of frozen dataclasses: leaves `Prop` and `Const`, unary `Not`, `Next`
(strong next), `Eventually`, `Always`, binary `And`, `Or`, `Implies`, `Iff`, `Until`,
`WeakUntil`, `Release`. Trees are hashable and compare by structure; `str(f)` prints the
infix syntax of `ltldog.ltl.parse` with as few parentheses as precedence allows, so
`parse(str(f)) == f`.

Two derived views serve batched evaluation:
- `f.props`: proposition names in order of first appearance;
- `f.skeleton` / `f.leaves`: the tree with every proposition occurrence replaced by a numbered
  slot, and the proposition name at each slot. Formulas with the same skeleton (the same tree
  up to proposition names) are evaluated together in one vectorised pass.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar, Iterator

PROP_PATTERN = re.compile(r"[a-z_][a-z0-9_]*")
KEYWORDS = frozenset({"true", "false"})

# Printing precedence, loosest first; unary operators and atoms bind tightest.
IMPLICATION, DISJUNCTION, CONJUNCTION, TEMPORAL_BINARY, UNARY = 1, 2, 3, 4, 5


@dataclass(frozen=True, eq=True)
class Formula:
    """Base class of every formula node."""

    def __str__(self) -> str:
        return _print(self)

    def __repr__(self) -> str:
        return f"parse({str(self)!r})"

    @property
    def children(self) -> tuple["Formula", ...]:
        return ()

    def subformulas(self) -> Iterator["Formula"]:
        """Every node of the tree, pre-order (root first, left before right)."""
        yield self
        for child in self.children:
            yield from child.subformulas()

    @cached_property
    def props(self) -> tuple[str, ...]:
        """Proposition names in order of first appearance (pre-order)."""
        return tuple(dict.fromkeys(self.leaves))

    @cached_property
    def leaves(self) -> tuple[str, ...]:
        """The proposition name at each slot of `skeleton`, pre-order, repeats kept."""
        return tuple(n.name for n in self.subformulas() if isinstance(n, Prop))

    @cached_property
    def skeleton(self) -> "Formula":
        """This tree with proposition occurrence k replaced by the slot `Prop(f"_{k}")`."""
        counter = iter(range(len(self.leaves)))
        return _relabel(self, counter)

    @cached_property
    def skeleton_key(self) -> str:
        """A string naming the skeleton, cheap to hash (used to group a batch)."""
        return str(self.skeleton)

    @cached_property
    def depth(self) -> int:
        """Height of the tree: 0 for a leaf."""
        return 1 + max((c.depth for c in self.children), default=-1)


@dataclass(frozen=True, eq=True, repr=False)
class Prop(Formula):
    name: str

    def __post_init__(self) -> None:
        if not PROP_PATTERN.fullmatch(self.name) or self.name in KEYWORDS:
            raise ValueError(f"invalid proposition name {self.name!r}: expected [a-z_][a-z0-9_]*")


@dataclass(frozen=True, eq=True, repr=False)
class Const(Formula):
    value: bool


@dataclass(frozen=True, eq=True, repr=False)
class Unary(Formula):
    arg: Formula
    symbol: ClassVar[str] = "?"

    @property
    def children(self) -> tuple[Formula, ...]:
        return (self.arg,)


@dataclass(frozen=True, eq=True, repr=False)
class Binary(Formula):
    left: Formula
    right: Formula
    symbol: ClassVar[str] = "?"
    level: ClassVar[int] = 0
    right_assoc: ClassVar[bool] = False

    @property
    def children(self) -> tuple[Formula, ...]:
        return (self.left, self.right)


@dataclass(frozen=True, eq=True, repr=False)
class Not(Unary):
    symbol = "!"


@dataclass(frozen=True, eq=True, repr=False)
class Next(Unary):
    """Strong next: false at the last step of a finite trace."""

    symbol = "X"


@dataclass(frozen=True, eq=True, repr=False)
class Eventually(Unary):
    symbol = "F"


@dataclass(frozen=True, eq=True, repr=False)
class Always(Unary):
    symbol = "G"


@dataclass(frozen=True, eq=True, repr=False)
class And(Binary):
    symbol, level = "&", CONJUNCTION


@dataclass(frozen=True, eq=True, repr=False)
class Or(Binary):
    symbol, level = "|", DISJUNCTION


@dataclass(frozen=True, eq=True, repr=False)
class Implies(Binary):
    symbol, level, right_assoc = "->", IMPLICATION, True


@dataclass(frozen=True, eq=True, repr=False)
class Iff(Binary):
    symbol, level, right_assoc = "<->", IMPLICATION, True


@dataclass(frozen=True, eq=True, repr=False)
class Until(Binary):
    """Strong until: `a U b` needs b to hold at some step."""

    symbol, level, right_assoc = "U", TEMPORAL_BINARY, True


@dataclass(frozen=True, eq=True, repr=False)
class WeakUntil(Binary):
    """`a W b` = `(a U b) | G a`."""

    symbol, level, right_assoc = "W", TEMPORAL_BINARY, True


@dataclass(frozen=True, eq=True, repr=False)
class Release(Binary):
    """`a R b` = `!(!a U !b)`."""

    symbol, level, right_assoc = "R", TEMPORAL_BINARY, True


UNARY_BY_SYMBOL = {cls.symbol: cls for cls in (Not, Next, Eventually, Always)}
BINARY_BY_SYMBOL = {
    cls.symbol: cls for cls in (And, Or, Implies, Iff, Until, WeakUntil, Release)
}


def _relabel(f: Formula, counter: Iterator[int]) -> Formula:
    if isinstance(f, Prop):
        return Prop(f"_{next(counter)}")
    if isinstance(f, Const):
        return f
    if isinstance(f, Unary):
        return type(f)(_relabel(f.arg, counter))
    assert isinstance(f, Binary)
    left = _relabel(f.left, counter)
    return type(f)(left, _relabel(f.right, counter))


def _level(f: Formula) -> int:
    return f.level if isinstance(f, Binary) else UNARY


def _print(f: Formula) -> str:
    if isinstance(f, Prop):
        return f.name
    if isinstance(f, Const):
        return "true" if f.value else "false"
    if isinstance(f, Unary):
        inner = _print(f.arg)
        if _level(f.arg) < UNARY:
            inner = f"({inner})"
        return f"!{inner}" if isinstance(f, Not) else f"{f.symbol} {inner}"
    assert isinstance(f, Binary)
    left, right = _print(f.left), _print(f.right)
    if _level(f.left) < f.level or (_level(f.left) == f.level and f.right_assoc):
        left = f"({left})"
    if _level(f.right) < f.level or (_level(f.right) == f.level and not f.right_assoc):
        right = f"({right})"
    return f"{left} {f.symbol} {right}"

"""Shared test helpers: random formulas over every operator, and boolean traces."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ltldog.ltl import syntax as S

PROPS = ["p0", "p1", "p2", "p3"]
UNARY = [S.Not, S.Next, S.Eventually, S.Always]
BINARY = [S.And, S.Or, S.Implies, S.Iff, S.Until, S.WeakUntil, S.Release]
AUTHORS_FORMULAS = Path(__file__).resolve().parents[1] / "ltldog/data/assets/formulas/maze2d_until.txt"  # shipped


def random_formula(rng: np.random.Generator, depth: int, props=PROPS) -> S.Formula:
    """A random formula of height <= depth; every operator and both constants can appear."""
    if depth == 0 or rng.random() < 0.2:
        if rng.random() < 0.08:
            return S.Const(bool(rng.integers(2)))
        return S.Prop(props[int(rng.integers(len(props)))])
    if rng.random() < 0.35:
        return UNARY[int(rng.integers(len(UNARY)))](random_formula(rng, depth - 1, props))
    cls = BINARY[int(rng.integers(len(BINARY)))]
    return cls(random_formula(rng, depth - 1, props), random_formula(rng, depth - 1, props))


def trace_of(steps: list[set[str]], props=PROPS) -> np.ndarray:
    """A (T, P) bool trace from the sets of propositions true at each step."""
    return np.array([[p in step for p in props] for step in steps], dtype=bool).reshape(
        len(steps), len(props)
    )


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240513)

"""LTL2Action-style formula samplers, by id, and seeded distinct formula sets.

Ids as LTL2Action's `getLTLSampler` (src/ltl_samplers.py, copied into clear-nus/ltldog):
- `Until_a_b_c_d`: a conjunction of c..d "until tasks", each of a..b levels; level 1 is
  `!p U q`, each further level wraps as `!p' U (q' & inner)`; tasks combine as
  `new & previous`; no proposition repeats within a formula (2*b*d <= #props required).
- `Eventually_a_b_c_d`: a conjunction of c..d sequence tasks `F(s1 & F(s2 & ...))` of a..b
  steps; a step is one proposition or, with probability 1/4, `p | q`; a step never reuses
  the previous step's propositions (a step is single when fewer than two remain).
- `Sequence_a_b`: `F(p1 & F(p2 & ...))` of a..b propositions, no immediate repeat.
- `Default`: `!a U (b & (!c U d))` over distinct propositions (= `Until_2_2_1_1`).
- `X_OR_Y`: `x | y` with x, y from the samplers X and Y.
LTLDoG's Maze2d set is 200 distinct `Until_1_2_1_1` formulas over p0..p5 (first 160 train,
last 40 held out); PushT uses all 36 over p0..p3. Draws use numpy's seeded Generator, so
sets are reproducible here but are not the authors' exact lists; those ship as data
(`authors_formulas`, from clear-nus/ltldog, MIT licence: ltldog/data/assets/formulas/).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .parse import parse
from .syntax import And, Eventually, Formula, Not, Or, Prop, Until

AUTHORS_FORMULAS = Path(__file__).resolve().parents[1] / "data" / "assets" / "formulas"


class Sampler:
    """Draws formulas over `props`; `count` is the number of distinct formulas it can draw."""

    props: tuple[str, ...]

    def sample(self, rng: np.random.Generator) -> Formula:
        raise NotImplementedError

    @property
    def count(self) -> int:
        raise NotImplementedError


def _pick(rng: np.random.Generator, population: Sequence[str], k: int) -> list[str]:
    return [population[i] for i in rng.choice(len(population), size=k, replace=False)]


@dataclass(frozen=True)
class UntilSampler(Sampler):
    props: tuple[str, ...]
    levels: tuple[int, int] = (1, 2)
    conjunctions: tuple[int, int] = (1, 2)

    def __post_init__(self) -> None:
        _check_range("levels", self.levels)
        _check_range("conjunctions", self.conjunctions)
        need = 2 * self.levels[1] * self.conjunctions[1]
        if need > len(self.props):
            raise ValueError(
                f"Until_{self.levels[0]}_{self.levels[1]}_{self.conjunctions[0]}_"
                f"{self.conjunctions[1]} needs {need} propositions, got {len(self.props)}"
            )

    def sample(self, rng: np.random.Generator) -> Formula:
        n_conj = int(rng.integers(self.conjunctions[0], self.conjunctions[1] + 1))
        p = _pick(rng, self.props, 2 * self.levels[1] * n_conj)
        formula, b = None, 0
        for _ in range(n_conj):
            n_levels = int(rng.integers(self.levels[0], self.levels[1] + 1))
            task: Formula = Until(Not(Prop(p[b])), Prop(p[b + 1]))
            b += 2
            for _ in range(1, n_levels):
                task = Until(Not(Prop(p[b])), And(Prop(p[b + 1]), task))
                b += 2
            formula = task if formula is None else And(task, formula)
        return formula

    @property
    def count(self) -> int:
        n = len(self.props)
        total = 0
        for k in range(self.conjunctions[0], self.conjunctions[1] + 1):
            for levels in np.ndindex(*(self.levels[1] - self.levels[0] + 1,) * k):
                used = 2 * sum(lv + self.levels[0] for lv in levels)
                total += math.perm(n, used)
        return total


@dataclass(frozen=True)
class EventuallySampler(Sampler):
    props: tuple[str, ...]
    levels: tuple[int, int] = (1, 4)
    conjunctions: tuple[int, int] = (1, 3)
    p_or: float = 0.25

    def __post_init__(self) -> None:
        _check_range("levels", self.levels)
        _check_range("conjunctions", self.conjunctions)
        if len(self.props) < 3:
            raise ValueError(f"Eventually samplers need >= 3 propositions, got {len(self.props)}")

    def sample(self, rng: np.random.Generator) -> Formula:
        n_conj = int(rng.integers(self.conjunctions[0], self.conjunctions[1] + 1))
        formula = None
        for _ in range(n_conj):
            task = self._sequence(rng)
            formula = task if formula is None else And(task, formula)
        return formula

    def _sequence(self, rng: np.random.Generator) -> Formula:
        length = int(rng.integers(self.levels[0], self.levels[1] + 1))
        steps, last = [], []
        for _ in range(length):
            population = [p for p in self.props if p not in last]
            pair = rng.random() < self.p_or and len(population) >= 2  # (LTL2Action would crash)
            last = _pick(rng, population, 2 if pair else 1)
            steps.append(Prop(last[0]) if len(last) == 1 else Or(Prop(last[0]), Prop(last[1])))
        formula = Eventually(steps[-1])
        for step in reversed(steps[:-1]):
            formula = Eventually(And(step, formula))
        return formula

    @property
    def count(self) -> int:
        n = len(self.props)
        # sequences by the size (1 or 2) of their last step: a transfer count
        ways = {1: lambda prev: n - prev, 2: lambda prev: (n - prev) * (n - prev - 1)}
        per_len, state = {}, {0: 1}
        for length in range(1, self.levels[1] + 1):
            state = {s: sum(c * ways[s](prev) for prev, c in state.items()) for s in (1, 2)}
            per_len[length] = sum(state.values())
        tasks = sum(per_len[L] for L in range(self.levels[0], self.levels[1] + 1))
        return sum(tasks**k for k in range(self.conjunctions[0], self.conjunctions[1] + 1))


@dataclass(frozen=True)
class SequenceSampler(Sampler):
    props: tuple[str, ...]
    length: tuple[int, int] = (2, 4)

    def __post_init__(self) -> None:
        _check_range("length", self.length)
        if len(self.props) < 2:
            raise ValueError("Sequence samplers need >= 2 propositions")

    def sample(self, rng: np.random.Generator) -> Formula:
        n = int(rng.integers(self.length[0], self.length[1] + 1))
        seq = [self.props[int(rng.integers(len(self.props)))]]
        while len(seq) < n:
            c = self.props[int(rng.integers(len(self.props)))]
            if c != seq[-1]:
                seq.append(c)
        formula = Eventually(Prop(seq[-1]))
        for p in reversed(seq[:-1]):
            formula = Eventually(And(Prop(p), formula))
        return formula

    @property
    def count(self) -> int:
        n = len(self.props)
        return sum(n * (n - 1) ** (L - 1) for L in range(self.length[0], self.length[1] + 1))


@dataclass(frozen=True)
class OrSampler(Sampler):
    props: tuple[str, ...]
    first: Sampler
    second: Sampler

    def sample(self, rng: np.random.Generator) -> Formula:
        return Or(self.first.sample(rng), self.second.sample(rng))

    @property
    def count(self) -> int:
        return self.first.count * self.second.count


def _check_range(name: str, r: tuple[int, int]) -> None:
    if not (1 <= r[0] <= r[1]):
        raise ValueError(f"{name} range must satisfy 1 <= min <= max, got {r}")


def get_sampler(sampler_id: str, props: Sequence[str]) -> Sampler:
    """The sampler named by an LTL2Action id, e.g. `Until_1_2_1_1`, over `props`."""
    props = tuple(props)
    if "_OR_" in sampler_id:
        first, second = sampler_id.split("_OR_", 1)
        return OrSampler(props, get_sampler(first, props), get_sampler(second, props))
    name, *args = sampler_id.split("_")
    try:
        nums = [int(a) for a in args]
    except ValueError:
        raise ValueError(f"sampler id {sampler_id!r}: arguments must be integers") from None
    arity = {"Until": 4, "Eventually": 4, "Sequence": 2, "Default": 0}
    if name not in arity:
        raise ValueError(f"unknown sampler {name!r} in {sampler_id!r}; known: {sorted(arity)}")
    if len(nums) != arity[name]:
        raise ValueError(f"sampler {name!r} takes {arity[name]} numbers, got {sampler_id!r}")
    if name == "Until":
        return UntilSampler(props, (nums[0], nums[1]), (nums[2], nums[3]))
    if name == "Eventually":
        return EventuallySampler(props, (nums[0], nums[1]), (nums[2], nums[3]))
    if name == "Sequence":
        return SequenceSampler(props, (nums[0], nums[1]))
    return UntilSampler(props, (2, 2), (1, 1))


def formula_set(sampler_id: str, props: Sequence[str], n: int, seed: int) -> list[Formula]:
    """n distinct formulas drawn in order from the seeded sampler (first-drawn first)."""
    sampler = get_sampler(sampler_id, props)
    available = sampler.count
    if n > available:
        raise ValueError(
            f"{sampler_id} over {len(props)} propositions has only {available} distinct "
            f"formulas; cannot draw {n}"
        )
    rng = np.random.default_rng(seed)
    seen: dict[Formula, None] = {}
    while len(seen) < n:
        seen.setdefault(sampler.sample(rng), None)
    return list(seen)


def split(formulas: Sequence[Formula], train_fraction: float = 0.8):
    """(train, test): the first `train_fraction` of the list and the rest, as LTLDoG splits."""
    if not 0 <= train_fraction <= 1:
        raise ValueError(f"train_fraction must be in [0, 1], got {train_fraction}")
    k = int(round(train_fraction * len(formulas)))
    return list(formulas[:k]), list(formulas[k:])


def authors_formulas(name: str) -> list[Formula]:
    """The authors' formula set `name` ("maze2d_until": their 200 Maze2d formulas; "pusht_until",
    "pusht_avoid"), parsed, in their order."""
    path = AUTHORS_FORMULAS / f"{name}.txt"
    if not path.exists():
        known = sorted(p.stem for p in AUTHORS_FORMULAS.glob("*.txt"))
        raise ValueError(f"no authors' formula set {name!r}; known: {known}")
    return [parse(line) for line in path.read_text().splitlines() if line.strip()]


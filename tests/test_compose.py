"""`ltldog.ltl.compose`: the Boolean skeleton over temporal atoms is the formula, exactly
(checker) and quantitatively (the evaluator at temperature 0), on random formulas of every
operator."""
import numpy as np
import pytest
import torch

from conftest import PROPS, random_formula
from ltldog.ltl import check, evaluate, parse
from ltldog.ltl.compose import atoms_of, combine, decompose, recompose

N_CASES = 600


def test_recomposed_formulas_agree_with_the_checker():
    rng = np.random.default_rng(7)
    cases = 0
    for _ in range(N_CASES):
        f = random_formula(rng, depth=int(rng.integers(1, 5)))
        skeleton, atoms = decompose(f)
        g = recompose(skeleton, atoms)
        traces = rng.random((8, int(rng.integers(1, 9)), len(PROPS))) < rng.uniform(0.2, 0.8)
        for trace in traces:
            assert check(f, trace, PROPS) == check(g, trace, PROPS), (f, g, trace)
            cases += 1
    assert cases == 8 * N_CASES


def test_combined_atom_values_are_the_formula_value_at_temperature_zero():
    rng = np.random.default_rng(8)
    compared = 0
    for _ in range(300):
        f = random_formula(rng, depth=int(rng.integers(1, 5)))
        skeleton, atoms = decompose(f)
        if not atoms:  # a constant formula
            continue
        values = torch.randn(6, int(rng.integers(1, 9)), len(PROPS), dtype=torch.float64)
        atom_values = torch.stack([evaluate(a, values, PROPS, temperature=0) for a in atoms], -1)
        expected, got = evaluate(f, values, PROPS, temperature=0), combine(skeleton, atom_values)
        finite = expected.abs() < 1e5  # away from the constants' values (+-BIG in the evaluator's units)
        torch.testing.assert_close(got[finite], expected[finite], msg=str(f))
        assert torch.equal(got[~finite] > 0, expected[~finite] > 0)
        compared += int(finite.sum())
    assert compared > 1000


@pytest.mark.parametrize("text, skeleton, atoms", [
    ("G !p0", ("not", ("atom", 0)), ["F p0"]),
    ("G (!p0 & !p1)", ("and", ("not", ("atom", 0)), ("not", ("atom", 1))), ["F p0", "F p1"]),
    ("G !p0 & F p1", ("and", ("not", ("atom", 0)), ("atom", 1)), ["F p0", "F p1"]),
    ("G !p0 & F (p1 & F p2)", ("and", ("not", ("atom", 0)), ("atom", 1)), ["F p0", "F (p1 & F p2)"]),
    ("!p0 U (p1 & (!p2 U p3))", ("atom", 0), ["!p0 U (p1 & (!p2 U p3))"]),
    ("!(!p0 U p1) & F p0", ("and", ("not", ("atom", 0)), ("atom", 1)), ["!p0 U p1", "F p0"]),
    ("p0 -> !!X p1", ("or", ("not", ("atom", 0)), ("atom", 1)), ["p0", "X p1"]),
])
def test_hand_worked_decompositions(text, skeleton, atoms):
    got_skeleton, got_atoms = decompose(parse(text))
    assert got_skeleton == skeleton and list(got_atoms) == [parse(a) for a in atoms]


def test_atoms_of_a_set_are_distinct_and_in_order():
    formulas = [parse("G !p0 & F p1"), parse("F p1 & F p2"), parse("G (!p2 & !p0)")]
    assert atoms_of(formulas) == [parse(a) for a in ("F p0", "F p1", "F p2")]

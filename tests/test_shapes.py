"""Formula shapes and the Until normal form: equivalent formulas (against the exact checker on
random formulas of every operator and random traces), distinct seeded draws of each shape."""
import numpy as np
import pytest

from conftest import PROPS, random_formula
from ltldog.ltl import check, parse
from ltldog.ltl import syntax as S
from ltldog.ltl.shapes import SHAPES, shape_set, until_form

MAZE_PROPS = [f"p{i}" for i in range(6)]


def test_until_form_is_the_same_formula_on_random_traces():
    rng = np.random.default_rng(5)
    for _ in range(400):
        f = random_formula(rng, depth=int(rng.integers(1, 5)))
        g = until_form(f)
        assert not {type(h) for h in g.subformulas()} & {S.Eventually, S.Always, S.WeakUntil, S.Release}
        traces = rng.random((16, int(rng.integers(1, 9)), len(PROPS))) < 0.5
        np.testing.assert_array_equal(check([g] * 16, traces, PROPS), check([f] * 16, traces, PROPS), err_msg=str(f))


def test_until_form_of_the_paper_shapes():
    assert until_form(parse("F p0")) == parse("true U p0")
    assert until_form(parse("G !p0 & F p1")) == parse("!(true U !!p0) & (true U p1)")
    assert until_form(parse("!p0 U p1")) == parse("!p0 U p1")  # already in the form


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_a_shape_draws_distinct_seeded_formulas_over_distinct_propositions(shape):
    drawn = shape_set(shape, MAZE_PROPS, 10, seed=3)
    assert len(set(drawn)) == 10 and drawn == shape_set(shape, MAZE_PROPS, 10, seed=3)
    assert drawn != shape_set(shape, MAZE_PROPS, 10, seed=4)
    for f in drawn:
        names = [g.name for g in f.subformulas() if isinstance(g, S.Prop)]
        assert len(names) == len(set(names)), str(f)


def test_shape_errors_say_what_is_wrong():
    with pytest.raises(ValueError, match="unknown formula shape"):
        shape_set("loops", MAZE_PROPS, 3, 0)
    with pytest.raises(ValueError, match="fewer than 100"):
        shape_set("avoid_until", ["p0", "p1"], 100, 0)
    with pytest.raises(ValueError, match="needs 3 distinct"):
        shape_set("avoid_sequence", ["p0", "p1"], 1, 0)


def test_precedence_forbids_b_before_the_first_a_and_nothing_else():
    f = SHAPES["precedence"][1](["p0", "p1"])  # p1 only strictly after a first p0
    traces = {"p1 first": [["p1"], ["p0"]], "p0 first": [["p0"], ["p1"]], "together": [["p0", "p1"]],
              "neither": [[], []], "p0 only": [[], ["p0"]], "p1 only": [[], ["p1"]]}
    labels = np.array([[[p in step for p in ["p0", "p1"]] for step in t + [[]] * (2 - len(t))]
                       for t in traces.values()])
    got = dict(zip(traces, check([f] * len(traces), labels, ["p0", "p1"]).tolist()))
    assert got == {"p1 first": False, "p0 first": True, "together": False, "neither": True,
                   "p0 only": True, "p1 only": False}
    assert S.Always not in {type(g) for g in f.subformulas()}

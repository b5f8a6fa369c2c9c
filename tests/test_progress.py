"""LTLf progression against the exact checker: for every split of a trace, the formula judged on
the whole trace equals its progression through the prefix judged on the rest (the empty rest
included), on random formulas of every operator."""
import numpy as np
import pytest

from conftest import PROPS, random_formula, trace_of
from ltldog.ltl import check, parse
from ltldog.ltl import syntax as S
from ltldog.ltl.progress import at_end, holds, progress, verdict

N_FORMULAS = 1500


def test_progression_agrees_with_the_checker_at_every_split():
    rng = np.random.default_rng(11)
    cases, wrong, seen = 0, [], set()
    for _ in range(N_FORMULAS):
        f = random_formula(rng, depth=int(rng.integers(1, 5)))
        seen.update(type(g) for g in f.subformulas())
        trace = rng.random((int(rng.integers(1, 9)), len(PROPS))) < rng.uniform(0.2, 0.8)
        whole = bool(check(f, trace, PROPS))
        for k in range(len(trace) + 1):
            cases += 1
            rest = progress(f, trace[:k], PROPS)
            if holds(rest, trace[k:], PROPS) != whole:
                wrong.append((str(f), trace.astype(int).tolist(), k, str(rest)))
    assert not wrong, wrong[:5]
    assert cases > 7000  # formula / trace / split cases
    assert seen >= {S.Not, S.Next, S.Eventually, S.Always, S.And, S.Or, S.Implies, S.Iff,
                    S.Until, S.WeakUntil, S.Release, S.Prop, S.Const}


@pytest.mark.parametrize("text, steps, expected", [
    ("G !p0", [{"p0"}], "false"),
    ("G !p0", [set(), set()], "G !p0"),
    ("p0 U p1", [{"p0"}, {"p1"}], "true"),
    ("p0 U p1", [{"p0"}], "p0 U p1"),
    ("X p0", [set()], "p0 & F true"),  # strong next: another step must follow
    ("F (p0 & F p1)", [{"p0"}, set(), set()], "F p1 | F (p0 & F p1)"),
    ("F (p0 & F p1)", [{"p0"}, {"p1"}], "true"),
    ("!p0 U p1 & G !p2", [set(), {"p1"}], "G !p2"),
])
def test_hand_worked_progressions(text, steps, expected):
    assert progress(parse(text), trace_of(steps), PROPS) == parse(expected)


def test_the_empty_remainder():
    assert not at_end(parse("X true")) and not at_end(parse("F p0")) and not at_end(parse("p0 U p1"))
    assert at_end(parse("G p0")) and at_end(parse("p0 W p1")) and at_end(parse("p0 R p1"))
    assert at_end(parse("!X p0"))  # weak next holds at the last step
    one = trace_of([{"p0"}])
    assert not check(parse("X p0"), one, PROPS) and not holds(progress(parse("X p0"), one, PROPS), one[1:], PROPS)
    assert verdict(progress(parse("F p0"), one, PROPS)) is True and verdict(parse("F p0")) is None


def test_progressed_formulas_stay_small_on_long_traces():
    rng = np.random.default_rng(3)
    f = parse("F (p0 & F (p1 & F p2)) & G !p3")
    trace = rng.random((400, len(PROPS))) < np.array([0.3, 0.3, 0.3, 0.0])
    sizes, g = [], f
    for row in trace:
        g = progress(g, row[None], PROPS)
        sizes.append(sum(1 for _ in g.subformulas()))
    assert max(sizes) <= 3 * sum(1 for _ in f.subformulas()) and g == parse("G !p3")  # the F part is done


def test_batches_match_single_progressions_and_bad_input_is_named():
    rng = np.random.default_rng(5)
    formulas = [random_formula(rng, 3) for _ in range(50)]
    prefixes = rng.random((50, 4, len(PROPS))) < 0.5
    assert progress(formulas, prefixes, PROPS) == [progress(f, p, PROPS) for f, p in zip(formulas, prefixes)]
    assert progress(formulas[0], prefixes, PROPS) == [progress(formulas[0], p, PROPS) for p in prefixes]
    with pytest.raises(ValueError, match="bool"):
        progress(formulas[0], prefixes[0].astype(int), PROPS)
    with pytest.raises(ValueError, match="49 formulas"):
        progress(formulas[1:], prefixes, PROPS)


@pytest.mark.parametrize("name", ["maze2d_until", "pusht_until", "pusht_avoid"])
def test_the_authors_formulas_progress_exactly(name):
    from ltldog.ltl import authors_formulas

    formulas = authors_formulas(name)
    props = sorted({p for f in formulas for p in f.props})
    rng = np.random.default_rng(2)
    for f in formulas:
        trace = rng.random((12, len(props))) < 0.25
        whole = bool(check(f, trace, props))
        assert all(holds(progress(f, trace[:k], props), trace[k:], props) == whole for k in range(13)), str(f)

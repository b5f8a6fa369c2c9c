"""The exact checker against flloat (an independent LTLf implementation) and hand-worked traces."""
import numpy as np
import pytest
from flloat.parser.ltlf import LTLfParser

from conftest import PROPS, random_formula, trace_of
from ltldog.ltl import check, parse
from ltldog.ltl import syntax as S


def to_flloat(f: S.Formula) -> str:
    """Fully parenthesised flloat syntax; W is rewritten as (a U b) | G a."""
    if isinstance(f, S.Prop):
        return f.name
    if isinstance(f, S.Const):
        return "true" if f.value else "false"
    if isinstance(f, S.Unary):
        return f"{f.symbol}({to_flloat(f.arg)})"
    left, right = to_flloat(f.left), to_flloat(f.right)
    if isinstance(f, S.WeakUntil):
        return f"(({left} U {right}) | G({left}))"
    return f"({left} {f.symbol} {right})"


FLLOAT = LTLfParser()


def flloat_truth(f: S.Formula, trace: np.ndarray, props=PROPS) -> bool:
    steps = [{p: bool(v) for p, v in zip(props, row)} for row in trace]
    return bool(FLLOAT(to_flloat(f)).truth(steps, 0))


def test_agrees_with_flloat_on_random_pairs():
    rng = np.random.default_rng(7)
    n_pairs, disagreements, seen_ops = 2400, [], set()
    formulas, traces = [], []
    for _ in range(n_pairs):
        f = random_formula(rng, depth=int(rng.integers(1, 5)))
        T = int(rng.integers(1, 13))
        formulas.append(f)
        traces.append(rng.random((T, len(PROPS))) < rng.uniform(0.2, 0.8))
        seen_ops.update(type(g) for g in f.subformulas())
    for f, tr in zip(formulas, traces):
        if bool(check(f, tr, PROPS)) != flloat_truth(f, tr):
            disagreements.append((str(f), tr.astype(int).tolist()))
    assert not disagreements, disagreements[:5]
    assert seen_ops >= {S.Not, S.Next, S.Eventually, S.Always, S.And, S.Or, S.Implies, S.Iff,
                        S.Until, S.WeakUntil, S.Release, S.Prop, S.Const}
    nested_until = [f for f in formulas if isinstance(f, S.Until)
                    and any(isinstance(g, S.Until) for g in f.right.subformulas())]
    assert len(nested_until) > 20


def test_batched_per_element_formulas_match_single_calls(rng):
    formulas = [random_formula(rng, 3) for _ in range(300)]
    traces = rng.random((300, 9, len(PROPS))) < 0.5
    batched = check(formulas, traces, PROPS)
    single = np.array([check(f, t, PROPS) for f, t in zip(formulas, traces)])
    np.testing.assert_array_equal(batched, single)


NESTED = parse("(~p3 U (p5 & (~p2 U p0)))")
P6 = ["p0", "p1", "p2", "p3", "p4", "p5"]


@pytest.mark.parametrize(
    "steps, expected",
    [
        ([{"p2"}, {"p5"}, {"p0"}], True),  # reference §1.4 trace A
        ([{"p0"}, {"p5"}, {"p2"}], False),  # reference §1.4 trace B
        ([{"p5", "p0"}], True),
        ([{"p3"}, {"p5"}, {"p0"}], False),  # p3 before p5
        ([{"p5"}, {"p2"}, {"p0"}], False),  # p2 before p0 after p5
        ([set(), {"p5"}, set()], False),  # p0 never reached
    ],
)
def test_nested_until_regressions(steps, expected):
    assert check(NESTED, trace_of(steps, P6), P6) == expected
    assert flloat_truth(NESTED, trace_of(steps, P6), P6) == expected


@pytest.mark.parametrize(
    "text, steps, expected",
    [
        ("X p0", [{"p0"}], False),  # strong next is false at the last step
        ("X p0", [set(), {"p0"}], True),
        ("!X true", [set()], True),
        ("p0 U p1", [{"p0"}, {"p0"}], False),  # strong until needs p1
        ("p0 W p1", [{"p0"}, {"p0"}], True),
        ("p0 U p1", [{"p1"}], True),
        ("p0 R p1", [{"p1"}, {"p1"}], True),
        ("p0 R p1", [{"p1"}, {"p0", "p1"}, set()], True),
        ("p0 R p1", [{"p1"}, set()], False),
        ("G p0", [{"p0"}, {"p0"}, set()], False),
        ("F p0", [set(), set(), {"p0"}], True),
        ("F (p0 & X p1)", [{"p0"}, {"p1"}], True),
        ("F (p0 & X p1)", [{"p1"}, {"p0"}], False),
        ("G (p0 -> F p1)", [{"p0"}, set(), {"p1"}, {"p0"}], False),
        ("p0 <-> X p0", [{"p0"}, {"p0"}], True),
    ],
)
def test_hand_worked_traces(text, steps, expected):
    assert check(parse(text), trace_of(steps), PROPS) == expected


def test_output_shapes():
    f = parse("F p0")
    assert check(f, np.ones((4, 2), bool), ["p0", "p1"]).shape == ()
    assert check(f, np.ones((3, 4, 2), bool), ["p0", "p1"]).shape == (3,)


def test_bad_input_errors():
    f = parse("F p0")
    with pytest.raises(ValueError, match="T = 0"):
        check(f, np.zeros((0, 1), bool), ["p0"])
    with pytest.raises(TypeError, match="bool"):
        check(f, np.zeros((3, 1)), ["p0"])
    with pytest.raises(ValueError, match="2 props were named"):
        check(f, np.zeros((3, 1), bool), ["p0", "p1"])
    with pytest.raises(ValueError, match="unknown proposition 'p0'"):
        check(f, np.zeros((3, 1), bool), ["q"])
    with pytest.raises(ValueError, match="2 formulas for a batch of 3"):
        check([f, f], np.zeros((3, 4, 1), bool), ["p0"])
    with pytest.raises(TypeError, match="parse"):
        check("F p0", np.zeros((3, 1), bool), ["p0"])

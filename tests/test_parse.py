import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import AUTHORS_FORMULAS, BINARY, UNARY
from ltldog.ltl import FormulaSyntaxError, from_tuple, parse, to_tuple
from ltldog.ltl.parse import MAX_DEPTH
from ltldog.ltl import syntax as S

a, b, c, d = (S.Prop(n) for n in "abcd")

formulas = st.recursive(
    st.sampled_from([S.Prop("p0"), S.Prop("q_1"), S.Prop("_x"), S.Const(True), S.Const(False)]),
    lambda inner: st.one_of(
        st.builds(lambda cls, x: cls(x), st.sampled_from(UNARY), inner),
        st.builds(lambda cls, x, y: cls(x, y), st.sampled_from(BINARY), inner, inner),
    ),
    max_leaves=12,
)


@settings(max_examples=300, deadline=None)
@given(formulas)
def test_print_parse_round_trip(f):
    assert parse(str(f)) == f
    assert hash(parse(str(f))) == hash(f)


@settings(max_examples=200, deadline=None)
@given(formulas)
def test_tuple_round_trip(f):
    assert from_tuple(to_tuple(f)) == f


@pytest.mark.parametrize(
    "text, expected",
    [
        ("!a U b", S.Until(S.Not(a), b)),
        ("a U b U c", S.Until(a, S.Until(b, c))),
        ("a U b W c R d", S.Until(a, S.WeakUntil(b, S.Release(c, d)))),
        ("a & b U c", S.And(a, S.Until(b, c))),
        ("a | b & c", S.Or(a, S.And(b, c))),
        ("a & b & c", S.And(S.And(a, b), c)),
        ("a | b | c", S.Or(S.Or(a, b), c)),
        ("a -> b -> c", S.Implies(a, S.Implies(b, c))),
        ("a <-> b -> c", S.Iff(a, S.Implies(b, c))),
        ("a -> b | c", S.Implies(a, S.Or(b, c))),
        ("G a & b", S.And(S.Always(a), b)),
        ("G (a & b)", S.Always(S.And(a, b))),
        ("(G (~a) & (~b))", S.And(S.Always(S.Not(a)), S.Not(b))),
        ("X !a", S.Next(S.Not(a))),
        ("GF a", S.Always(S.Eventually(a))),
        ("F(a)", S.Eventually(a)),
        ("~~a", S.Not(S.Not(a))),
        ("true U a", S.Until(S.Const(True), a)),
        ("TRUE & FALSE", S.And(S.Const(True), S.Const(False))),
        ("(~p3 U (p5 & (~p2 U p0)))",
         S.Until(S.Not(S.Prop("p3")), S.And(S.Prop("p5"), S.Until(S.Not(S.Prop("p2")), S.Prop("p0"))))),
    ],
)
def test_precedence(text, expected):
    assert parse(text) == expected


@pytest.mark.parametrize(
    "text, column, fragment",
    [
        ("(a U b", 7, "')' to close the '(' at column 1"),
        ("a U", 4, "expected a proposition"),
        ("a & & b", 5, "found '&'"),
        ("a b", 3, "a binary operator or end of input"),
        ("a $ b", 3, "unexpected character '$'"),
        ("P1 U a", 1, "unexpected character 'P'"),
        ("", 1, "empty"),
        ("a U b)", 6, "found ')'"),
    ],
)
def test_syntax_errors_name_the_column(text, column, fragment):
    with pytest.raises(FormulaSyntaxError) as info:
        parse(text)
    assert info.value.column == column
    assert fragment in str(info.value)
    assert f"column {column}" in str(info.value)


def test_parse_rejects_non_strings():
    with pytest.raises(TypeError):
        parse(("until", "a", "b"))


def test_formulas_are_immutable_and_hashable():
    f = parse("a U b")
    with pytest.raises(AttributeError):
        f.left = b
    assert {f: 1}[parse("(a U b)")] == 1


def test_props_skeleton_and_leaves():
    f = parse("!p3 U (p5 & (!p2 U p3))")
    assert f.props == ("p3", "p5", "p2")
    assert f.leaves == ("p3", "p5", "p2", "p3")
    assert f.skeleton == parse("!_0 U (_1 & (!_2 U _3))")
    assert f.skeleton == parse("!a U (b & (!c U d))").skeleton
    assert f.skeleton != parse("!a U (b | (!c U d))").skeleton


def test_tuples_of_ltl2action():
    t = ("until", ("not", "p3"), ("and", "p5", ("until", ("not", "p2"), "p0")))
    assert from_tuple(t) == parse("(~p3 U (p5 & (~p2 U p0)))")
    assert to_tuple(parse("G !a | X b")) == ("or", ("always", ("not", "a")), ("next", "b"))
    assert from_tuple("True") == S.Const(True)
    with pytest.raises(ValueError, match="unknown operator 'since'"):
        from_tuple(("since", "a", "b"))
    with pytest.raises(ValueError, match="takes 2 argument"):
        from_tuple(("until", "a"))


def test_invalid_proposition_names():
    with pytest.raises(ValueError, match="invalid proposition"):
        S.Prop("P0")
    with pytest.raises(ValueError, match="invalid proposition"):
        S.Prop("true")


def test_reads_every_authors_formula():
    text = AUTHORS_FORMULAS.read_text().splitlines()
    parsed = [parse(line) for line in text if line.strip()]
    assert len(parsed) == 200 and len(set(parsed)) == 200
    assert {str(f.skeleton) for f in parsed} == {
        str(parse("!a U b").skeleton), str(parse("!a U (b & !c U d)").skeleton)
    }


@pytest.mark.parametrize("text", ["X(" * 300 + "a" + ")" * 300, "!" * 300 + "a", "a U " * 300 + "b",
                                  " & ".join(["a"] * 300)])
def test_deep_nesting_is_a_syntax_error_not_a_recursion_error(text):
    with pytest.raises(FormulaSyntaxError, match=f"nested deeper than {MAX_DEPTH}"):
        parse(text)


def test_the_deepest_accepted_formula_works_everywhere_downstream():
    import numpy as np
    import torch

    from ltldog.ltl import check, evaluate, to_graph

    for text in ["(" * MAX_DEPTH + "a" + ")" * MAX_DEPTH, "X " * MAX_DEPTH + "a", "a U " * MAX_DEPTH + "b",
                 " & ".join(["a"] * (MAX_DEPTH + 1))]:
        f = parse(text)
        assert parse(str(f)) == f and hash(f) == hash(parse(text))
        assert evaluate(f, torch.zeros(2, 3, 2), ["a", "b"]).shape == (2,)
        assert check(f, np.zeros((2, 3, 2), bool), ["a", "b"]).shape == (2,)
        assert to_graph(f, ["a", "b"]).num_formulas == 1

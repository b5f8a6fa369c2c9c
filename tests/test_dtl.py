"""The differentiable evaluator: hard limit vs the exact checker and a naive robustness
reference, convergence of the soft values, gradients, and the authors' DTL reading."""
import math

import numpy as np
import pytest
import torch

from conftest import PROPS, random_formula
from ltldog.ltl import check, evaluate, parse
from ltldog.ltl import syntax as S
from ltldog.ltl.dtl import BIG


def bounded_values(rng, shape):
    """Real proposition values with |v| in [0.2, 2]: signs are unambiguous."""
    mag = rng.uniform(0.2, 2.0, shape)
    return torch.tensor(np.where(rng.random(shape) < 0.5, -mag, mag))


def naive_robustness(f, x, t):
    """Hard LTLf robustness at step t straight from the definitions (O(T^depth))."""
    T = x.shape[0]
    r = lambda g, s: naive_robustness(g, x, s)  # noqa: E731
    if isinstance(f, S.Prop):
        return x[t, PROPS.index(f.name)]
    if isinstance(f, S.Const):
        return BIG if f.value else -BIG
    if isinstance(f, S.Not):
        return -r(f.arg, t)
    if isinstance(f, S.Next):
        return r(f.arg, t + 1) if t + 1 < T else -BIG
    if isinstance(f, S.Eventually):
        return max(r(f.arg, k) for k in range(t, T))
    if isinstance(f, S.Always):
        return min(r(f.arg, k) for k in range(t, T))
    a, b = f.left, f.right
    if isinstance(f, S.And):
        return min(r(a, t), r(b, t))
    if isinstance(f, S.Or):
        return max(r(a, t), r(b, t))
    if isinstance(f, S.Implies):
        return max(-r(a, t), r(b, t))
    if isinstance(f, S.Iff):
        return min(max(-r(a, t), r(b, t)), max(-r(b, t), r(a, t)))
    until = lambda p, q: max(  # noqa: E731
        min([q(k)] + [p(j) for j in range(t, k)]) for k in range(t, T))
    if isinstance(f, S.Until):
        return until(lambda j: r(a, j), lambda k: r(b, k))
    if isinstance(f, S.WeakUntil):
        return max(until(lambda j: r(a, j), lambda k: r(b, k)), min(r(a, j) for j in range(t, T)))
    if isinstance(f, S.Release):
        return -until(lambda j: -r(a, j), lambda k: -r(b, k))
    raise TypeError(f)


def test_hard_value_equals_naive_robustness_and_sign_matches_check(rng):
    formulas, values = [], []
    for _ in range(400):
        formulas.append(random_formula(rng, depth=int(rng.integers(1, 4))))
        values.append(bounded_values(rng, (int(rng.integers(1, 10)), len(PROPS))))
    for f, v in zip(formulas, values):
        hard = evaluate(f, v, PROPS, temperature=0).item()
        assert hard == pytest.approx(naive_robustness(f, v.numpy(), 0)), str(f)
        assert (hard > 0) == bool(check(f, v.numpy() > 0, PROPS)), str(f)


def test_scan_handles_every_length():
    f = parse("!p0 U (p1 & (p2 W p3))")
    gen = np.random.default_rng(3)
    for T in [1, 2, 3, 5, 7, 8, 13, 31, 64, 100]:
        v = bounded_values(gen, (T, len(PROPS)))
        assert evaluate(f, v, PROPS, temperature=0).item() == pytest.approx(
            naive_robustness(f, v.numpy(), 0))


@pytest.mark.parametrize("semantics", ["ltlf", "dtl"])
def test_soft_value_converges_to_hard(rng, semantics):
    formulas = [random_formula(rng, 3, PROPS) for _ in range(60)]
    values = bounded_values(rng, (60, 40, len(PROPS)))
    hard = evaluate(formulas, values, PROPS, temperature=0, semantics=semantics)
    errors = []
    for tau in [1e-1, 1e-2, 1e-3, 1e-4]:
        soft = evaluate(formulas, values, PROPS, temperature=tau, semantics=semantics)
        # only finite comparisons matter: formulas whose value is a +-BIG constant
        # are compared relative to their size
        errors.append(((soft - hard).abs() / hard.abs().clamp(min=1)).max().item())
    assert all(e2 < e1 for e1, e2 in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-3


def test_soft_bias_is_small_at_long_horizons():
    gen = np.random.default_rng(11)
    f = parse("(~p3 U (p0 & (~p2 U p1)))")
    values = bounded_values(gen, (64, 512, len(PROPS)))
    hard = evaluate(f, values, PROPS, temperature=0)
    soft = evaluate(f, values, PROPS, temperature=1e-3)
    bound = 2 * 4 * math.log2(512) * math.log(2) * 1e-3  # two nested untils
    assert (soft - hard).abs().max().item() < bound


def test_gradients_are_finite_and_reach_the_deciding_values(rng):
    f = parse("!p3 U (p0 & (!p2 U p1))")
    values = bounded_values(rng, (8, 30, len(PROPS))).requires_grad_(True)
    for semantics in ["ltlf", "dtl"]:
        (grad,) = torch.autograd.grad(
            evaluate(f, values, PROPS, semantics=semantics).sum(), values)
        assert torch.isfinite(grad).all()
        assert (grad.abs().sum(dim=(1, 2)) > 0).all()  # every element's value moves
    # a proposition the formula never mentions gets no gradient
    (grad,) = torch.autograd.grad(evaluate(parse("F p0"), values, PROPS).sum(), values)
    assert grad[..., 1:].abs().max() == 0 and grad[..., 0].abs().sum() > 0


def test_batched_per_element_formulas_match_single_calls(rng):
    formulas = [random_formula(rng, 3) for _ in range(120)]
    values = bounded_values(rng, (120, 17, len(PROPS)))
    for semantics in ["ltlf", "dtl"]:
        batched = evaluate(formulas, values, PROPS, semantics=semantics)
        single = torch.stack([evaluate(f, v, PROPS, semantics=semantics)
                              for f, v in zip(formulas, values)])
        torch.testing.assert_close(batched, single)


# --- the authors' reading ("dtl") -------------------------------------------------------

P6 = ["p0", "p1", "p2", "p3", "p4", "p5"]
NESTED = parse("(~p3 U (p5 & (~p2 U p0)))")


def pm1(steps):
    """(T, 6) values: +1 where a proposition holds, -1 elsewhere."""
    return torch.tensor([[1.0 if p in s else -1.0 for p in P6] for s in steps],
                        dtype=torch.float64)


@pytest.mark.parametrize("tau", [0, 1e-3])
def test_dtl_gives_the_authors_verdict_on_nested_until(tau):
    trace_a = pm1([{"p2"}, {"p5"}, {"p0"}])  # LTLf-true, DTL-false (reference §1.4)
    trace_b = pm1([{"p0"}, {"p5"}, {"p2"}])  # LTLf-false, DTL-true
    batch = torch.stack([trace_a, trace_b])
    ltlf = evaluate(NESTED, batch, P6, temperature=tau)
    dtl = evaluate(NESTED, batch, P6, temperature=tau, semantics="dtl")
    assert ltlf[0] > 0 > ltlf[1]
    assert dtl[0] < 0 < dtl[1]
    torch.testing.assert_close(dtl.abs(), torch.ones(2, dtype=torch.float64), atol=3e-3, rtol=0)


def flat_formula(rng):
    """Propositional operands under one temporal operator: where both readings coincide."""
    p = lambda: S.Prop(PROPS[int(rng.integers(len(PROPS)))])  # noqa: E731
    lit = lambda: p() if rng.random() < 0.5 else S.Not(p())  # noqa: E731
    arg = lambda: lit() if rng.random() < 0.6 else S.And(lit(), lit())  # noqa: E731
    op = rng.integers(5)
    if op == 0:
        return S.Always(arg())
    if op == 1:
        return S.Eventually(arg())
    if op == 2:
        return S.Until(arg(), arg())
    if op == 3:
        return S.WeakUntil(arg(), arg())
    return S.And(S.Always(arg()), S.Until(arg(), arg()))


def test_dtl_and_ltlf_agree_on_flat_formulas(rng):
    formulas = [parse("(~p1 U p0)"), parse("G !p0")] + [flat_formula(rng) for _ in range(200)]
    values = bounded_values(rng, (len(formulas), 64, len(PROPS)))
    hard = [evaluate(formulas, values, PROPS, temperature=0, semantics=s) for s in ("ltlf", "dtl")]
    torch.testing.assert_close(hard[0], hard[1], rtol=0, atol=0)
    soft = [evaluate(formulas, values, PROPS, semantics=s) for s in ("ltlf", "dtl")]
    torch.testing.assert_close(soft[0], soft[1], rtol=0, atol=0.03)


def dtl_reference(f, x, rho):
    """The DTL definitions (reference/temporal-logic.md §1.2-1.3) in plain numpy, per step."""
    T = x.shape[0]
    smax = lambda v, axis=0: np.logaddexp.reduce(rho * v, axis=axis) / rho  # noqa: E731
    smin = lambda v, axis=0: -smax(-v, axis)  # noqa: E731
    go = lambda g: dtl_reference(g, x, rho)  # noqa: E731
    if isinstance(f, S.Prop):
        return x[:, PROPS.index(f.name)]
    if isinstance(f, S.Not):
        return -go(f.arg)
    if isinstance(f, S.Always):
        return np.full(T, smin(go(f.arg)))
    if isinstance(f, S.Eventually):
        return np.full(T, smax(go(f.arg)))
    if isinstance(f, S.Next):
        return np.concatenate([go(f.arg)[1:], [1.0]])
    if isinstance(f, (S.And, S.Or)):
        ops = []
        stack = [f]
        while stack:  # flatten the chain, left to right
            g = stack.pop()
            if type(g) is type(f):
                stack += [g.right, g.left]
            else:
                ops.append(go(g))
        return (smin if isinstance(f, S.And) else smax)(np.stack(ops))
    a, b = go(f.left), go(f.right)
    prefix_max_b = np.logaddexp.accumulate(rho * b) / rho
    weak = np.full(T, smin(smax(np.stack([a, prefix_max_b]))))
    if isinstance(f, S.WeakUntil):
        return weak
    if isinstance(f, S.Until):
        return smin(np.stack([weak, np.full(T, smax(b))]))
    raise TypeError(f)


def test_dtl_matches_a_reference_of_its_definitions(rng):
    ops_ok = (S.Prop, S.Not, S.Always, S.Eventually, S.Next, S.And, S.Or, S.Until, S.WeakUntil)
    formulas = []
    while len(formulas) < 150:
        f = random_formula(rng, 3)
        if all(isinstance(g, ops_ok) for g in f.subformulas()):
            formulas.append(f)
    values = bounded_values(rng, (len(formulas), 20, len(PROPS)))
    got = evaluate(formulas, values, PROPS, temperature=1e-2, semantics="dtl")
    want = torch.tensor([dtl_reference(f, v.numpy(), 100.0)[0] for f, v in zip(formulas, values)])
    torch.testing.assert_close(got, want, rtol=1e-9, atol=1e-9)


def test_bad_input_errors():
    f, v = parse("F p0"), torch.zeros(5, 1)
    with pytest.raises(ValueError, match="unknown semantics"):
        evaluate(f, v, ["p0"], semantics="stl")
    with pytest.raises(ValueError, match="temperature"):
        evaluate(f, v, ["p0"], temperature=-1)
    with pytest.raises(TypeError, match="floating"):
        evaluate(f, torch.zeros(5, 1, dtype=torch.long), ["p0"])
    with pytest.raises(ValueError, match="T = 0"):
        evaluate(f, torch.zeros(0, 1), ["p0"])
    with pytest.raises(ValueError, match="unknown proposition 'p0'"):
        evaluate(f, v, ["q"])
    with pytest.raises(ValueError, match="1 proposition columns but 2"):
        evaluate(f, v, ["p0", "p1"])


def test_an_empty_batch_gives_an_empty_result():
    f = parse("a U b")
    assert evaluate(f, torch.zeros(0, 5, 2), ["a", "b"]).shape == (0,)
    assert evaluate([], torch.zeros(0, 5, 2), ["a", "b"]).shape == (0,)
    with pytest.raises(ValueError, match="1 formulas for a batch of 0"):
        evaluate([f], torch.zeros(0, 5, 2), ["a", "b"])


@pytest.mark.parametrize("dtype", [torch.float16, torch.bfloat16])
def test_half_precision_values_are_evaluated_in_float32(dtype):
    f = parse("!a U (b & X a)")  # U and X reach BIG / temperature, beyond float16's range
    values = torch.randn(4, 6, 2, generator=torch.Generator().manual_seed(0)).to(dtype).requires_grad_()
    out = evaluate(f, values, ["a", "b"])
    assert out.dtype == torch.float32 and torch.isfinite(out).all()
    torch.testing.assert_close(out, evaluate(f, values.detach().float(), ["a", "b"]))
    out.sum().backward()
    assert values.grad.dtype == dtype and torch.isfinite(values.grad.float()).all()

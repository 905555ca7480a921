"""Polynomial type: every result is checked against SymPy, an independent implementation."""

import numpy as np
import pytest
import sympy as sp

from polyopt.sos import Polynomial, from_sympy, to_sympy

X = sp.symbols("x0:3")
P_EXPR = 3 * X[0] ** 2 * X[1] - X[1] * X[2] ** 3 + sp.Rational(1, 2) * X[0] - 7
Q_EXPR = X[0] * X[1] + 2 * X[2] ** 2 - 1


def _same(poly, expr):
    return sp.expand(to_sympy(poly, X) - expr) == 0


def test_round_trip():
    assert _same(from_sympy(P_EXPR, X), P_EXPR)


@pytest.mark.parametrize("op", ["add", "sub", "mul", "pow"])
def test_arithmetic_matches_sympy(op):
    p, q = from_sympy(P_EXPR, X), from_sympy(Q_EXPR, X)
    poly, expr = {
        "add": (p + q, P_EXPR + Q_EXPR),
        "sub": (p - q, P_EXPR - Q_EXPR),
        "mul": (p * q, P_EXPR * Q_EXPR),
        "pow": (q**3, Q_EXPR**3),
    }[op]
    assert _same(poly, sp.expand(expr))


def test_batch_evaluation_and_gradient_match_sympy():
    p = from_sympy(P_EXPR, X)
    pts = np.random.default_rng(0).uniform(-2, 2, (50, 3))
    f = sp.lambdify([X], P_EXPR)
    grad = sp.lambdify([X], [sp.diff(P_EXPR, v) for v in X])
    np.testing.assert_allclose(p(pts), [f(x) for x in pts], rtol=1e-13)
    np.testing.assert_allclose(p.gradient(pts), [grad(x) for x in pts], rtol=1e-13, atol=1e-12)
    assert p(pts[0]) == pytest.approx(f(pts[0]), rel=1e-13)


def test_compose_affine_and_polynomial_maps():
    p = from_sympy(P_EXPR, X)
    z = sp.symbols("z0:2")
    A = np.array([[1.0, 2.0], [0.0, -1.0], [3.0, 0.5]])
    b = np.array([0.5, -1.0, 2.0])
    sub = {X[i]: sum(A[i, j] * z[j] for j in range(2)) + b[i] for i in range(3)}
    expect = sp.expand(P_EXPR.subs(sub, simultaneous=True))
    got = p.compose_affine(A, b)
    assert sp.expand(to_sympy(got, z) - expect).evalf(chop=1e-9) == 0
    maps = [from_sympy(z[0] ** 2, z), from_sympy(z[0] * z[1], z), from_sympy(1 - z[1], z)]
    expect = sp.expand(P_EXPR.subs({X[0]: z[0] ** 2, X[1]: z[0] * z[1], X[2]: 1 - z[1]}, simultaneous=True))
    assert sp.expand(to_sympy(p.compose(maps), z) - expect) == 0


def test_truncate_and_diff():
    p = from_sympy(P_EXPR, X)
    assert _same(p.truncate(3), 3 * X[0] ** 2 * X[1] + sp.Rational(1, 2) * X[0] - 7)
    assert _same(p.diff(2), sp.diff(P_EXPR, X[2]))
    assert p.degree == 4


def test_canonical_form_merges_and_drops_zeros():
    p = Polynomial([[1, 0], [1, 0], [0, 1]], [2.0, -2.0, 1.0])
    assert p.nterms == 1 and p == Polynomial([[0, 1]], [1.0])


def test_bad_shapes_raise_with_the_argument_name():
    with pytest.raises(ValueError, match="`coefficients` must have one entry per exponent row"):
        Polynomial([[1, 0]], [1.0, 2.0])
    with pytest.raises(ValueError, match="points must have 2 coordinates"):
        Polynomial([[1, 0]], [1.0])(np.zeros(3))

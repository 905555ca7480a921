"""Lie derivatives and the single-rate map on systems with closed-form flows."""

import numpy as np
import pytest
import sympy as sp

from polyopt.errors import SettingsError
from polyopt.symbolic import DELTA, lie_derivative, lie_terms, single_rate_map

x, v, u, t, a = sp.symbols("x v u t a", real=True)


def test_lie_derivative_of_energy_along_oscillator_is_zero():
    # H = (x^2 + v^2)/2 is conserved by x' = v, v' = -x (closed form: L_f H = 0)
    H = (x**2 + v**2) / 2
    assert sp.simplify(lie_derivative(H, [v, -x], [x, v])) == 0


def test_oscillator_map_is_the_truncated_exponential():
    # x' = v, v' = -x: exp(delta A) = [[cos, sin], [-sin, cos]]; the order-p Lie map is
    # its Taylor polynomial in delta (exact, term by term).
    p = 6
    mp = single_rate_map([v, -x], [x, v], order=p)
    d = DELTA
    cos_p = sum((-1) ** k * d ** (2 * k) / sp.factorial(2 * k) for k in range(p // 2 + 1))
    sin_p = sum((-1) ** k * d ** (2 * k + 1) / sp.factorial(2 * k + 1) for k in range((p - 1) // 2 + 1))
    assert sp.expand(mp.expr[0] - (cos_p * x + sin_p * v)) == 0
    assert sp.expand(mp.expr[1] - (-sin_p * x + cos_p * v)) == 0


def test_double_integrator_with_held_input_is_exact_from_order_2():
    # x'' = u with u held: x(delta) = x + delta v + delta^2/2 u (closed form)
    mp = single_rate_map([v, u], [x, v], [u], order=4)
    assert sp.expand(mp.expr[0] - (x + DELTA * v + DELTA**2 / 2 * u)) == 0
    assert sp.expand(mp.expr[1] - (v + DELTA * u)) == 0
    assert mp.names == ("q", "u")


def test_time_as_state_gives_the_exact_polynomial_flow():
    # x' = t: x(t0 + delta) = x + delta t0 + delta^2 / 2 (closed form); x' = a x has L^j x = a^j x
    mp = single_rate_map([t], [x], order=3, time=t)
    assert sp.expand(mp.expr[0] - (x + DELTA * t + DELTA**2 / 2)) == 0
    assert mp.names == ("q", "t")
    terms = lie_terms([a * x], [x], 4)
    assert [sp.expand(T[0]) for T in terms] == [a**k * x for k in range(1, 5)]


def test_mechanical_chain_reuse_matches_plain_differentiation():
    # position rows reuse L^{j-1} of the velocity rows; compare with plain Jacobian products
    f = sp.Matrix([v, -sp.sin(x) + u])
    terms = lie_terms(f, [x, v], 4)
    g = sp.Matrix([x, v])
    for T in terms:
        g = g.jacobian(sp.Matrix([x, v])) * f
        assert sp.simplify(T - g) == sp.zeros(2, 1)


def test_linear_system_map_equals_matrix_series():
    # the Lie map of x' = A x + B u equals sum_j (delta A)^j/j! x + sum_j delta^j/j! A^{j-1} B u
    A = sp.Matrix([[0, 1], [-2, -3]])
    B = sp.Matrix([0, 1])
    X = sp.Matrix([x, v])
    mp = single_rate_map(A * X + B * u, [x, v], [u], order=5)
    Ad = sum(((DELTA * A) ** j / sp.factorial(j) for j in range(6)), sp.zeros(2, 2))
    Bd = sum((DELTA**j / sp.factorial(j) * A ** (j - 1) * B for j in range(1, 6)), sp.zeros(2, 1))
    assert sp.expand(mp.expr - (Ad * X + Bd * u)) == sp.zeros(2, 1)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_order_below_one_is_rejected(bad):
    with pytest.raises(SettingsError, match=r"`order` must be an integer >= 1"):
        single_rate_map([v, -x], [x, v], order=bad)


def test_field_symbol_outside_the_groups_is_rejected():
    with pytest.raises(SettingsError, match=r"`field` depends on symbol\(s\) \['a'\]"):
        single_rate_map([v, -a * x], [x, v], order=2)


def test_overlapping_groups_are_rejected():
    with pytest.raises(SettingsError, match="in both `state` and `controls`"):
        single_rate_map([v, -x], [x, v], [x], order=2)


def test_lower_order_equals_direct_derivation():
    mp = single_rate_map([v, -sp.sin(x) + u], [x, v], [u], order=4)
    direct = single_rate_map([v, -sp.sin(x) + u], [x, v], [u], order=2)
    assert sp.simplify(mp.lower_order(2).expr - direct.expr) == sp.zeros(2, 1)
    with pytest.raises(SettingsError, match=r"`order` must be an integer in \[1, 4\]"):
        mp.lower_order(5)


def test_numeric_oscillator_error_against_closed_form():
    # order-p map vs exp(delta A) in closed form: error = O(delta^(p+1))
    mp = single_rate_map([v, -x], [x, v], order=3)
    f = sp.lambdify([x, v, DELTA], list(mp.expr))
    d = 0.01
    exact = np.array([np.cos(d), -np.sin(d)])  # x0 = 1, v0 = 0
    err = np.abs(np.array(f(1.0, 0.0, d)) - exact).max()
    assert err == pytest.approx(d**4 / 24, rel=1e-3)  # first neglected term cos: d^4/4!

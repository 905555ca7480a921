"""Inspection: relative degree under sampling, text/LaTeX, term counts, degrees."""

import numpy as np
import pytest
import sympy as sp

from polyopt.errors import SettingsError
from polyopt.symbolic import (
    DELTA,
    degrees,
    map_stats,
    multirate_map,
    sampled_relative_degree,
    single_rate_map,
    taylor_expand,
    term_count,
    to_latex,
    to_text,
)

from . import _shared as S


@pytest.mark.parametrize("ecc", [False, True], ids=["circular", "eccentric"])
def test_sampled_relative_degree_is_one_with_leading_delta_squared_over_two(ecc):
    # paper Sec. III.B: dp(k+1)/du = delta^2/2 C (df/dq) B + O(delta^3) and C (df/dq) B = I
    m = S.model(ecc)
    rd = sampled_relative_degree(S.field(ecc), m.q, m.u, S.C_OUT, order=4)
    assert rd.sampled == (1, 1, 1)
    assert rd.delta_power == (2, 2, 2)
    assert rd.leading == sp.eye(3)
    assert rd.leading_term() == DELTA**2 / 2 * sp.eye(3)
    assert rd.coefficients[0] == sp.zeros(3, 3)  # C B = 0: no delta^1 term


def test_euler_map_delays_the_input():
    # order p = 1 (Euler): p(k+1) = p + delta v does not depend on u(k)
    m = S.model(False)
    rd = sampled_relative_degree(S.field(False), m.q, m.u, S.C_OUT, order=1)
    assert rd.sampled == (None, None, None)


@pytest.mark.parametrize("ecc", [False, True], ids=["circular", "eccentric"])
def test_numeric_input_jacobian_approaches_delta_squared_over_two(ecc):
    # ||dp(k+1)/du - delta^2/2 I|| = O(delta^3): slope 3 (compiled Jacobian of the order-4 map)
    cm = S.compiled_sr(ecc, 4, jac=True)
    deltas = np.logspace(-3, -1, 9)
    errs = []
    for d in deltas:
        J = S.call_map(cm.jacobians, ecc, S.Q0, S.U0, d)["u"][:3]
        errs.append(np.abs(J - d**2 / 2 * np.eye(3)).max())
    slope, n = S.slope(deltas, errs, floor=1e-15)
    assert n >= 7 and abs(slope - 3) <= 0.3, (slope, errs)


def test_text_and_latex_of_a_component():
    x, v, u = sp.symbols("x v u")
    mp = single_rate_map([v, u], [x, v], [u], order=2)
    assert to_text(mp, 0) == "F[0] = delta**2*u/2 + delta*v + x"
    assert to_latex(mp, 1) == "F_{2} = \\delta u + v"
    assert to_text(mp).count("\n") == 1
    with pytest.raises(SettingsError, match=r"`component` must be an integer in \[0, 1\]"):
        to_text(mp, 2)


def test_multirate_text_lists_the_half_step_state_first():
    x, v, u = sp.symbols("x v u")
    mp = multirate_map([v, u], [x, v], [u], order=2)
    lines = to_text(mp).splitlines()
    assert lines[0].startswith("x^(1/2) = ") and lines[2].startswith("F[0] = ")


def test_term_counts_and_degrees():
    x, v, u = sp.symbols("x v u")
    mp = single_rate_map([v, -x**3 + u], [x, v], [u], order=3)
    # F_1 = x + d v + d^2/2 (-x^3+u) + d^3/6 (-3 x^2 v): degree 1 in u, degree 3 in x
    assert degrees(mp, [u])["u"] == (1, 1)
    assert degrees(mp, [x])["x"][0] == 3
    assert term_count(mp)[0] == 4
    st = map_stats(mp, [u])
    assert st.total_terms == sum(st.terms) and st.ops > 0
    # a PolyMap counts monomials: (1 + x)^2 -> 3 terms, degree 2
    tp = taylor_expand((1 + x) ** 2, [x], [0.0], 4)
    assert term_count(tp) == (3,) and degrees(tp, [x])["x"] == (2,)
    with pytest.raises(SettingsError, match=r"`variables` \['w'\] do not occur in the map"):
        degrees(mp, [sp.Symbol("w")])


def test_non_polynomial_degree_is_none():
    x, v = sp.symbols("x v")
    mp = single_rate_map([v, -sp.sin(x)], [x, v], order=2)
    # F = (x + d v - d^2/2 sin x, v - d sin x - d^2/2 cos(x) v): not polynomial in x, linear in v
    assert degrees(mp, [x])["x"] == (None, None)
    assert degrees(mp, [v])["v"] == (1, 1)


def test_round_trip_of_a_printed_component():
    # the plain text is SymPy syntax: parsing it gives back the same expression
    mp = S.sr_map(False, 2)
    text = to_text(mp, 3).split(" = ", 1)[1]
    names = {s.name: s for s in mp.expr.free_symbols}
    back = sp.sympify(text, locals=names)
    vals = {s: 0.3 + 0.1 * i for i, s in enumerate(sorted(mp.expr.free_symbols, key=str))}
    assert float(back.subs(vals)) == pytest.approx(float(mp.expr[3].subs(vals)), rel=1e-14)

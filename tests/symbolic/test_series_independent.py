"""Lie-series coefficients equal the Taylor coefficients of the solution by another method.

Route: a Taylor integrator (truncated power-series arithmetic, tests/symbolic/_jets.py)
on the ER3BP field written out by hand from the paper's eq. (2) with the NOTES.md
corrections; no SymPy and no polyopt code.  L^j q / j! must equal x_j.
"""

import math

import numpy as np
import pytest
import sympy as sp

from . import _jets
from . import _shared as S


@pytest.mark.parametrize("ecc", [False, True], ids=["circular", "eccentric"])
def test_lie_terms_are_taylor_coefficients(ecc):
    mp = S.sr_map(ecc, 5)
    m = S.model(ecc)
    xi = S.xi0(ecc) if ecc else np.zeros(4)
    args = list(m.q) + list(m.xi) + list(m.u)
    vals = list(S.Q0) + list(xi) + list(S.U0)
    mu = S.preset().mu
    X = _jets.taylor_coefficients(lambda q: _jets.er3bp_field(q, xi, S.U0, mu), S.Q0, 5)
    for j, term in enumerate(mp.lie_terms, start=1):
        # SymPy's own lambdify (math module): independent of our code generator
        lie = np.array(sp.lambdify(args, list(term), modules="math", cse=True)(*vals), float)
        np.testing.assert_allclose(lie / math.factorial(j), X[:, j], rtol=1e-11,
                                   atol=1e-13 * np.abs(X[:, j]).max())


def test_time_varying_lie_series_matches_taylor_integrator_with_time_state():
    # time as a state: SRP D(t) = A (cos^2(zeta t), sin^2(zeta t), 0) along the circular field;
    # the jet route carries t as a state with t' = 1 (cos/sin by their jets of t0 + t)
    from polyopt.symbolic import single_rate_map

    m = S.model(False)
    pr = S.preset()
    A, zeta = pr.srp_amplitude, pr.zeta
    field = m.circular_f + m.B * (sp.Matrix(m.u) + sp.Matrix([A * sp.cos(zeta * m.t) ** 2,
                                                              A * sp.sin(zeta * m.t) ** 2, 0]))
    mp = single_rate_map(field, m.q, m.u, order=4, time=m.t)
    t0 = 0.4
    args = list(m.q) + [m.t] + list(m.u)
    vals = list(S.Q0) + [t0] + list(S.U0)
    n = 5
    # cos^2(zeta(t0 + s)) = (1 + cos(2 zeta (t0 + s)))/2 as an exact series in s
    k = np.arange(n)
    fact = np.array([math.factorial(i) for i in k], float)
    w = 2 * zeta
    cos_s = np.real(np.exp(1j * w * t0) * (1j * w) ** k) / fact
    d1 = _jets.Jet(np.r_[0.5, np.zeros(n - 1)] + 0.5 * cos_s) * A
    d2 = _jets.Jet(np.r_[0.5, np.zeros(n - 1)] - 0.5 * cos_s) * A
    X = _jets.taylor_coefficients(
        lambda q: _jets.er3bp_field(q, np.zeros(4), [S.U0[0] + d1, S.U0[1] + d2, S.U0[2]],
                                    pr.mu), S.Q0, 4)
    for j, term in enumerate(mp.lie_terms, start=1):
        lie = np.array(sp.lambdify(args, list(term), modules="math", cse=True)(*vals), float)
        np.testing.assert_allclose(lie / math.factorial(j), X[:, j], rtol=1e-10,
                                   atol=1e-13 * np.abs(X[:, j]).max())

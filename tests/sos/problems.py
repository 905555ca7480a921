"""Test problems shared by the sos tests and the benchmark (seeded, documented)."""

from __future__ import annotations

import numpy as np

from polyopt.sos import Polynomial, box_constraints
from polyopt.sos._monomials import monomials_up_to


def dense_quartic(n: int, seed: int) -> Polynomial:
    """All monomials of degree <= 4 in n variables, standard-normal coefficients."""
    E = monomials_up_to(n, 4)
    return Polynomial(E, np.random.default_rng(seed).standard_normal(E.shape[0]))


def chain_quartic(n: int, seed: int) -> Polynomial:
    """Coupled quartics on a chain: sum_i q_i(x_i) + sum_i c_i(x_i, x_{i+1}).

    q_i is x^4 plus random cubic, quadratic and linear terms; the couplings are
    random bilinear and x_i^2 x_{i+1}^2, x_i x_{i+1}^2 terms, so the
    variable-interaction graph is the path 0 - 1 - ... - (n-1).
    """
    rng = np.random.default_rng(seed)
    rows, coef = [], []
    for i in range(n):
        for k, c in ((4, 1.0), (3, rng.normal()), (2, rng.normal()), (1, rng.normal())):
            e = np.zeros(n, dtype=np.int64)
            e[i] = k
            rows.append(e)
            coef.append(c)
    for i in range(n - 1):
        for a, b in ((1, 1), (2, 2), (1, 2), (2, 1)):
            e = np.zeros(n, dtype=np.int64)
            e[i], e[i + 1] = a, b
            rows.append(e)
            coef.append(rng.normal() * (0.5 if a + b == 4 else 1.0))
    return Polynomial(np.array(rows), np.array(coef), n)


def unit_box(n: int, form: str = "quadratic"):
    """[-1, 1]^n as Putinar constraints."""
    return box_constraints(n, -1.0, 1.0, form)


def multistart_box_min(f: Polynomial, n: int, starts: int, seed: int, lo=-1.0, hi=1.0) -> tuple[float, np.ndarray]:
    """Independent reference: best of `starts` L-BFGS-B runs from uniform points in the box."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)
    best, arg = np.inf, None
    for x0 in rng.uniform(lo, hi, (starts, n)):
        r = minimize(f, x0, jac=f.gradient, method="L-BFGS-B", bounds=[(lo, hi)] * n,
                     options={"ftol": 1e-15, "gtol": 1e-12})
        if r.fun < best:
            best, arg = float(r.fun), r.x
    return best, arg

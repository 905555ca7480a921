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


def multistart_box_min(f: Polynomial, n: int, starts: int, seed: int, lo=-1.0, hi=1.0,
                       iters: int = 400, polish: int = 20) -> tuple[float, np.ndarray]:
    """Independent reference: multistart local minimisation in the box.

    All `starts` uniform points run projected gradient descent with a per-point
    adaptive step at once (vectorised); the `polish` best distinct end points are
    refined with L-BFGS-B. Nothing here uses the SDP.
    """
    from scipy.optimize import minimize

    rng = np.random.default_rng(seed)
    X = rng.uniform(lo, hi, (starts, n))
    fx = f(X)
    step = np.full(starts, 0.05)
    for _ in range(iters):
        Xn = np.clip(X - step[:, None] * f.gradient(X), lo, hi)
        fn = f(Xn)
        better = fn < fx
        X[better], fx[better] = Xn[better], fn[better]
        step = np.where(better, step * 1.5, step * 0.5)
    best, arg = np.inf, None
    for k in np.argsort(fx)[:polish]:
        r = minimize(f, X[k], jac=f.gradient, method="L-BFGS-B", bounds=[(lo, hi)] * n,
                     options={"ftol": 1e-15, "gtol": 1e-12})
        if r.fun < best:
            best, arg = float(r.fun), r.x
    return best, arg

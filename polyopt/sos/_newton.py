"""Exact Newton-polytope reduction of the monomial basis of an SOS certificate.

If ``p = sum_k q_k^2`` then every monomial of every ``q_k`` lies in
``(1/2) New(p)`` (Reznick 1978, Thm. 1), ``New(p)`` the convex hull of the
support. A candidate monomial ``b`` is dropped only when a linear program finds a
hyperplane that separates ``2b`` from the support with a clear margin, so a
monomial a certificate needs is never dropped (floating-point doubt keeps it).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from ._monomials import monomials_up_to

#: A separating margin smaller than this keeps the candidate (errs towards keeping).
SEPARATION_MARGIN = 1e-7


def _separated(point: np.ndarray, support: np.ndarray) -> bool:
    """True if some w in [-1, 1]^n has w.point > max_s w.s + margin."""
    n = support.shape[1]
    # variables (w, t): maximise w.point - t  s.t.  support w - t <= 0
    c = np.concatenate([-point.astype(float), [1.0]])
    A = np.hstack([support.astype(float), -np.ones((support.shape[0], 1))])
    res = linprog(
        c, A_ub=A, b_ub=np.zeros(support.shape[0]),
        bounds=[(-1.0, 1.0)] * n + [(None, None)], method="highs",
    )
    if res.status != 0:  # LP trouble: keep the monomial
        return False
    return -res.fun > SEPARATION_MARGIN


def newton_basis(support: np.ndarray, degree: int) -> np.ndarray:
    """Monomials of degree <= ``degree`` whose double lies in ``New(support)``.

    Parameters
    ----------
    support : ndarray of int, shape (m, n)
        Exponents of the polynomial to certify (include the constant term when a
        free constant such as ``-lambda`` is present).
    degree : int
        Half the degree of the polynomial (the largest basis degree).

    Returns
    -------
    ndarray of int64, shape (k, n)
        The reduced basis, in graded order.
    """
    support = np.unique(np.asarray(support, dtype=np.int64), axis=0)
    n = support.shape[1]
    cand = monomials_up_to(n, degree)
    dbl = 2 * cand
    lo, hi = support.min(axis=0), support.max(axis=0)
    deg = support.sum(axis=1)
    keep = np.all((dbl >= lo) & (dbl <= hi), axis=1)
    keep &= (dbl.sum(axis=1) >= deg.min()) & (dbl.sum(axis=1) <= deg.max())
    in_support = {row.tobytes() for row in support}
    for k in np.flatnonzero(keep):
        if dbl[k].tobytes() in in_support:
            continue
        if _separated(dbl[k], support):
            keep[k] = False
    return cand[keep]

"""Minimiser extraction from moments: flatness, Henrion-Lasserre atoms, fallback.

Notes
-----
Flatness (Curto & Fialkow 1996): if ``rank M_s(y) = rank M_{s-d_K}(y)`` for some
``d_K <= s <= d``, ``d_K = max(1, ceil(deg g_i / 2))``, the moments come from a
measure with ``r = rank M_s`` atoms, all global minimisers. The atoms are read
off with the algorithm of Henrion & Lasserre, "Detecting global optimality and
extracting solutions in GloptiPoly" (2005), Sec. 4: ``M_s = V V^T``, a column
basis ``U = V V[w]^{-1}`` on pivot monomials ``w`` of degree < s, multiplication
matrices ``N_i`` (rows ``x_i w``), and one common Schur basis of a random
combination of the ``N_i``. Sparse problems join the atoms of the cliques on
their overlaps (Lasserre 2006, Thm. 3.7).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize as _local_minimize

from ._dense import eigh, eigvalsh
from ._monomials import monomials_up_to


def _moment_layout(relax, clique, s):
    """Basis of ``M_s`` on a clique and the moment index of each of its entries
    (None if a moment is missing), cached on the relaxation."""
    key = ("moment_layout", np.asarray(clique, dtype=np.int64).tobytes(), s)
    hit = relax.cache.get(key)
    if hit is None:
        basis = monomials_up_to(relax.nvars, s, clique)
        idx = relax.index.find((basis[:, None, :] + basis[None, :, :]).reshape(-1, relax.nvars))
        hit = relax.cache[key] = (basis, None if np.any(idx < 0) else idx.reshape(len(basis), -1))
    return hit


def moment_matrix(relax, y_full, clique, s):
    """``M_s(y)`` on the clique's variables and its basis, or (None, basis) if moments are missing."""
    basis, idx = _moment_layout(relax, clique, s)
    return (None if idx is None else y_full[idx]), basis


def numerical_rank(M: np.ndarray, tol: float, w: np.ndarray | None = None) -> int:
    """Number of eigenvalues above ``tol`` times the largest (``w``: M's eigenvalues, if known)."""
    w = eigvalsh(M) if w is None else w
    top = max(w[-1], 1e-300)
    return int(np.sum(w > tol * top))


def _flat_order(relax, y_full, clique, dk, tol):
    """(s, rank, M_s, basis, eigenvalues of M_s) for the largest flat s, or (None, rank,
    None, None, None).

    Uses the largest ``t <= d`` whose full moment matrix ``M_t`` is available
    (a Newton-reduced or term-sparse basis may lack some moments).
    """
    mats = {}
    for s in range(0, relax.order + 1):
        M, basis = moment_matrix(relax, y_full, clique, s)
        if M is None:
            break
        w = eigvalsh(M) if s else None
        mats[s] = (numerical_rank(M, tol, w) if s else 1, M, basis, w)
    top = max(mats) if mats else -1
    for s in range(top, dk - 1, -1):
        if s - dk >= 0 and mats[s][0] == mats[s - dk][0]:
            return (s,) + mats[s]
    return None, (mats[top][0] if top >= 1 else -1), None, None, None


def _top_eigenvector(M: np.ndarray) -> np.ndarray:
    """The top eigenvector (unnormalised) of a PSD moment matrix of numerical rank one,
    by power iteration: ``M^3 e_0``.  ``M e_0`` (the first column, ``M_00 = y_0 = 1``)
    is already along it for an exact rank one; each further product shrinks the other
    directions by ``lambda_2 / lambda_1`` (<= ``rank_tol``).  Far cheaper than an
    eigen-decomposition."""
    return M @ (M @ M[:, 0])


_ROWS_CACHE: dict = {}


def _degree_one_rows(basis: np.ndarray, clique) -> np.ndarray | None:
    """Rows of ``x_v``, v in the clique, in a basis whose first row is 1 (None if not so)."""
    key = (basis.tobytes(), basis.shape, np.asarray(clique, dtype=np.int64).tobytes())
    hit = _ROWS_CACHE.get(key, False)
    if hit is False:
        deg1 = np.flatnonzero(basis.sum(axis=1) == 1)
        at = np.full(basis.shape[1], -1)
        at[np.argmax(basis[deg1], axis=1)] = deg1
        rows = at[np.asarray(clique, dtype=np.int64)]
        hit = rows if basis[0].sum() == 0 and np.all(rows >= 0) else None
        if len(_ROWS_CACHE) > 256:
            _ROWS_CACHE.clear()
        _ROWS_CACHE[key] = hit
    return hit


def hl_atoms(M: np.ndarray, basis: np.ndarray, s: int, r: int, clique, rng
             ) -> np.ndarray | None:
    """Henrion-Lasserre atoms (r x len(clique)) of a flat moment matrix (``rng`` is
    used only when r > 1)."""
    if r == 1:  # M ~ w m(x*) m(x*)^T: read x* off the top eigenvector (HL with pivot 1)
        rows = _degree_one_rows(basis, clique)
        if rows is not None:
            v = _top_eigenvector(M)
            if abs(v[0]) > 1e-8 * np.max(np.abs(v)):
                return (v[rows] / v[0])[None, :]
    w, Q = eigh(M)
    V = Q[:, -r:] * np.sqrt(np.maximum(w[-r:], 0.0))
    low = np.flatnonzero(basis.sum(axis=1) < s)
    _, _, piv = sla.qr(V[low].T, pivoting=True, mode="economic")
    rows = low[piv[:r]]
    try:
        U = V @ np.linalg.inv(V[rows])
    except np.linalg.LinAlgError:
        return None
    lookup = {row.tobytes(): i for i, row in enumerate(basis)}
    N = []
    for v in clique:
        shifted = basis[rows].copy()
        shifted[:, v] += 1
        pos = [lookup.get(row.tobytes(), -1) for row in shifted]
        if min(pos) < 0:
            return None
        N.append(U[pos])
    c = rng.uniform(0.5, 1.5, len(N))
    c /= c.sum()
    _, Qs = sla.schur(sum(ci * Ni for ci, Ni in zip(c, N, strict=False)), output="real")
    return np.array([[Qs[:, j] @ Ni @ Qs[:, j] for Ni in N] for j in range(r)])


def join_atoms(nvars, cliques, atoms, tol=1e-3, cap=256):
    """Full points whose restriction to every clique is one of that clique's atoms."""
    if len(cliques) == 1:  # nothing to join
        out = np.zeros((min(len(atoms[0]), cap), nvars))
        out[:, cliques[0]] = atoms[0][:cap]
        return list(out)
    partial = [(np.full(nvars, np.nan))]
    for c, A in zip(cliques, atoms, strict=False):
        nxt = []
        for p in partial:
            for a in A:
                known = ~np.isnan(p[c])
                if np.all(np.abs(p[c][known] - a[known]) <= tol * (1 + np.abs(a[known]))):
                    q = p.copy()
                    q[c] = np.where(known, q[c], a)
                    nxt.append(q)
        partial = nxt[:cap]
    return [np.nan_to_num(p) for p in partial]


def violation(x, ineqs, eqs) -> float:
    """Largest violation of ``g_i(x) >= 0`` and ``h_j(x) = 0``."""
    v = [max(0.0, -g(x)) for g in ineqs] + [abs(h(x)) for h in eqs]
    return max(v) if v else 0.0


def _descent(H, g) -> np.ndarray | None:
    """The Newton step -H^-1 g if it is a descent direction, else -(H + s I)^-1 g with
    the smallest s = 1e-12 max|H_ii| 2^k that makes H + s I positive definite.  Tried
    first: Cholesky (LAPACK ``dposv``), which succeeds when H is positive definite (the
    usual case near a minimiser) and then gives a descent direction unless g = 0."""
    _, x, info = sla.lapack.dposv(H, g)
    if info == 0 and np.isfinite(x).all():
        return -x
    try:
        p = -np.linalg.solve(H, g)
        if np.isfinite(p).all() and g @ p < 0:
            return p
    except np.linalg.LinAlgError:
        pass
    eye, top, shift = np.eye(g.size), max(1.0, float(np.max(np.abs(np.diag(H))))), 0.0
    while shift <= 1e12 * top:
        try:
            L = np.linalg.cholesky(H + shift * eye)
        except np.linalg.LinAlgError:
            shift = max(2.0 * shift, 1e-12 * top)
            continue
        return -sla.cho_solve((L, True), g, check_finite=False)
    return None


def newton(x0, jet, maxiter: int = 50) -> np.ndarray | None:
    """Unconstrained minimisation by Newton's method with an Armijo line search.

    ``jet(x) -> (f, grad, Hessian)``.  Where the Newton step is not a descent
    direction a multiple of the identity is added to the Hessian until it is positive
    definite, so every step lowers f.  Stops when the predicted decrease ``-grad . p``
    of the Newton step p is at rounding level (that last step is taken unchecked: near
    a minimiser it is the most accurate point), when a step changes x by ~rounding, or
    when f stops decreasing.  Returns None if the start is not finite.
    """
    x = np.asarray(x0, dtype=float).copy()
    f, g, H = jet(x)
    if not (np.isfinite(f) and np.isfinite(g).all() and np.isfinite(H).all()):
        return None
    for _ in range(maxiter):
        p = _descent(H, g)
        if p is None:
            return x
        slope = float(g @ p)
        if not np.isfinite(slope) or slope >= 0:
            return x
        if -slope <= 1e-16 * max(1.0, abs(f)):  # predicted decrease at rounding level
            return x + p if np.isfinite(p).all() else x
        t = 1.0
        while t > 1e-10:
            fn, gn, Hn = jet(x + t * p)
            if np.isfinite(fn) and fn <= f + 1e-4 * t * slope:
                break
            t *= 0.5
        else:
            return x
        x, f_old, f, g, H = x + t * p, f, fn, gn, Hn
        tiny = np.max(np.abs(t * p)) <= 1e-14 * max(1.0, float(np.max(np.abs(x))))
        if tiny or f_old - f <= 1e-16 * max(1.0, abs(f)):
            return x
    return x


def polish(x0, f, ineqs, eqs, box, box_only, jet=None):
    """Local refinement: Newton without constraints (when ``jet(x) -> (f, grad,
    Hessian)`` is given), L-BFGS-B for box-only sets, SLSQP otherwise."""
    x0 = np.asarray(x0, dtype=float)
    if jet is not None and box is None and not ineqs and not eqs:
        x = newton(x0, jet)
        return x if x is not None and np.isfinite(x).all() and f(x) <= f(x0) else x0
    if box is not None:
        x0 = np.clip(x0, box[0], box[1])
    if box_only:
        bounds = list(zip(box[0], box[1], strict=False)) if box is not None else None
        res = _local_minimize(f, x0, jac=f.gradient, method="L-BFGS-B", bounds=bounds,
                              options={"maxiter": 200, "ftol": 1e-15, "gtol": 1e-10})
        return res.x if np.isfinite(res.fun) and res.fun <= f(x0) else x0
    cons = [{"type": "ineq", "fun": g, "jac": g.gradient} for g in ineqs]
    cons += [{"type": "eq", "fun": h, "jac": h.gradient} for h in eqs]
    res = _local_minimize(f, x0, jac=f.gradient, method="SLSQP", constraints=cons,
                          options={"maxiter": 200, "ftol": 1e-14})
    better = violation(res.x, ineqs, eqs) <= max(violation(x0, ineqs, eqs), 1e-9)
    return res.x if better and np.isfinite(res.x).all() else x0

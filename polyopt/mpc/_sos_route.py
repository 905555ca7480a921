"""The SOS route: a TrackingOCP solved globally on its polynomial truncation in U.

The prediction is truncated to degree D in U (:class:`TruncatedPrediction`), which
makes the cost a polynomial p_0(U) of degree 2D (paper eq. polynmpc); the box
lb <= u <= ub enters as the Putinar constraints -L [U; 1] >= 0 of eq.
polyBox_constraints, each with an SOS multiplier.  The relaxation of order
``order`` (>= D) is compiled once (``polyopt.sos.parametric``); each solve only
computes the new coefficients of p_0 from q(k) and the reference and re-solves.

The result's ``lower_bound`` is the SOS bound of the *truncated* problem; ``cost``
and ``X`` are evaluated on the OCP's exact map at the extracted U, so that the
routes compare on one objective.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from polyopt import sos
from polyopt.errors import SettingsError

from ._ocp import OCPSolution, TrackingOCP
from ._poly_map import FD_STEP
from ._poly_truncate import PolyAlgebra, TruncatedPrediction

__all__ = ["SOSRouteSettings", "SOSRoute", "solve_sos", "box_matrix", "BOX_FORMS", "SOS_STATUS_MAP"]

BOX_FORMS = ("linear", "quadratic", "both")

#: the SOS engine's statuses as OCP statuses (SOLVER_STATUSES), mapped explicitly
SOS_STATUS_MAP = {
    "optimal": "optimal",
    "optimal_inaccurate": "optimal_inaccurate",
    "iteration_limit": "iteration_limit",
    "time_limit": "iteration_limit",
    "numerical_error": "numerical_error",
    # no SOS certificate at this order (cost unbounded below, or relaxation too weak)
    "infeasible": "error",
    "infeasible_inaccurate": "error",
    # the SOS value is unbounded above: the box is empty
    "unbounded": "infeasible",
    "unbounded_inaccurate": "infeasible",
}


def _int(v, name: str, low: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
        raise SettingsError(f"`{name}` must be an integer >= {low}, got {v!r}.")
    return int(v)


@dataclass(frozen=True)
class SOSRouteSettings:
    """Settings of the SOS route.

    Parameters
    ----------
    D : int
        Total degree of the truncated prediction in U (>= 1); the cost has degree 2D.
    order : int, optional
        Relaxation order (>= D, the smallest that holds a degree-2D cost); default D.
    solver : {"clarabel", "scs", "mosek"}
        Conic back-end of the SOS engine.
    box_form : {"linear", "quadratic", "both"}
        The box as the rows of L (eq. polyBox_constraints: u - ub <= 0, lb - u <= 0),
        as (ub - u)(u - lb) >= 0, or both.
    tol : float
        Solver tolerance.
    sparsity : str, optional
        Sparsity of the relaxation (see ``polyopt.sos.minimize``).
    fd_step : float
        Central-difference step for the degree-2 Taylor polynomials of non-polynomial maps.
    polish : {"always", "auto", "never"}
        Local refinement of the extracted minimisers on the truncated cost by the SOS
        engine (``polyopt.sos.Settings.polish``).  "always" (default): the cost is
        very flat along some directions of U (R small against the delta^2/2
        sensitivity of the positions), so the moment-matrix atoms alone are only
        accurate to ~1e-5 in U; refined they agree with the local optimum to ~1e-8.
    """

    D: int = 2
    order: int | None = None
    solver: str = "clarabel"
    box_form: str = "linear"
    tol: float = 1e-8
    sparsity: str | None = None
    fd_step: float = FD_STEP
    polish: str = "always"

    def __post_init__(self) -> None:
        if isinstance(self.D, bool) or not isinstance(self.D, (int, np.integer)) or self.D < 1:
            raise SettingsError(
                f"`D` (truncation degree in U) must be an integer >= 1, got {self.D!r}.")
        if self.order is not None:
            if isinstance(self.order, bool) or not isinstance(self.order, (int, np.integer)):
                raise SettingsError(f"`order` must be an integer >= D = {self.D}, got {self.order!r}.")
            if self.order < self.D:
                raise SettingsError(
                    f"`order` must be >= D = {self.D}: the cost has degree 2D = {2 * self.D}, so a "
                    f"relaxation of order {self.order} cannot hold it; got order = {self.order}.")
        if self.box_form not in BOX_FORMS:
            raise SettingsError(f"`box_form` must be one of {list(BOX_FORMS)}, got {self.box_form!r}.")
        if not (isinstance(self.fd_step, float) and 0 < self.fd_step < 1e-2):
            raise SettingsError(f"`fd_step` must be a float in (0, 1e-2), got {self.fd_step!r}.")
        self.sos_settings()  # validates solver, tol and polish

    def sos_settings(self) -> sos.Settings:
        """The SOS engine's settings."""
        return sos.Settings(solver=self.solver, tol=self.tol, polish=self.polish)

    @property
    def relaxation_order(self) -> int:
        return int(self.D if self.order is None else self.order)


def box_matrix(n_p: int, lb, ub) -> np.ndarray:
    """The matrix L of eq. polyBox_constraints: U is feasible iff L [U; 1] <= 0.

    Rows come in pairs per control component and step: ``u_j - ub_j <= 0`` and
    ``lb_j - u_j <= 0`` (the printed L repeats ``[I ... lb]``; with lb = -ub that
    row would say u <= ub again, so the second row of each pair carries -I).
    Components with an infinite bound get no row.

    Parameters
    ----------
    n_p : int
    lb, ub : (n_u,) array_like

    Returns
    -------
    L : (n_rows, n_p n_u + 1) ndarray

    Raises
    ------
    SettingsError
        If lb > ub in some component, or a bound is nan.
    """
    n_p = _int(n_p, "n_p", 1)
    lb, ub = np.atleast_1d(np.asarray(lb, float)), np.atleast_1d(np.asarray(ub, float))
    lb, ub = np.broadcast_arrays(lb, ub)
    if np.any(np.isnan(lb)) or np.any(np.isnan(ub)) or np.any(lb > ub):
        raise SettingsError(f"the box must have lb <= ub, got lb = {lb.tolist()}, ub = {ub.tolist()}.")
    nu = lb.size
    rows = []
    for i in range(n_p):
        for j in range(nu):
            k = i * nu + j
            if np.isfinite(ub[j]):
                r = np.zeros(n_p * nu + 1)
                r[k], r[-1] = 1.0, -ub[j]
                rows.append(r)
            if np.isfinite(lb[j]):
                r = np.zeros(n_p * nu + 1)
                r[k], r[-1] = -1.0, lb[j]
                rows.append(r)
    return np.array(rows).reshape(-1, n_p * nu + 1)


def _linear(row: np.ndarray, scale: np.ndarray) -> sos.Polynomial:
    """-row . [s V; 1] as a polynomial in V."""
    n = row.size - 1
    E = np.vstack([np.zeros((1, n), dtype=np.int64), np.eye(n, dtype=np.int64)])
    return sos.Polynomial(E, np.concatenate([[-row[-1]], -row[:-1] * scale]), n)


def _constraints(ocp: TrackingOCP, form: str, scale: np.ndarray) -> list:
    L = box_matrix(ocp.n_p, ocp.lb, ocp.ub)
    out = []
    if form in ("linear", "both"):
        out += [sos.Constraint(_linear(r, scale)) for r in L]
    if form in ("quadratic", "both"):
        lb, ub = np.tile(ocp.lb, ocp.n_p), np.tile(ocp.ub, ocp.n_p)
        n = lb.size
        for k in np.flatnonzero(np.isfinite(lb) & np.isfinite(ub)):
            x = sos.Polynomial.variable(int(k), n) * float(scale[k])
            out.append(sos.Constraint((float(ub[k]) - x) * (x - float(lb[k]))))
    return out


class SOSRoute:
    """The SOS route for one OCP: the relaxation compiled once, re-solved per state.

    Parameters
    ----------
    ocp : TrackingOCP
    settings : SOSRouteSettings, optional

    Notes
    -----
    The decision variables of the SDP are V = U / s with s the larger bound
    magnitude of each component, so the box is O(1).  A component without a finite
    bound has no constraint, so its scale may change per solve: s = max(1, |U_q|)
    with U_q the stationary point of the quadratic part of the cost (without it,
    scenario 1's first step, |u| ~ 5, ends "optimal_inaccurate" with no bound).
    """

    def __init__(self, ocp: TrackingOCP, settings: SOSRouteSettings | None = None):
        t0 = time.perf_counter()
        if not isinstance(ocp, TrackingOCP):
            raise SettingsError(f"`ocp` must be a TrackingOCP, got {type(ocp).__name__}.")
        self.ocp, self.settings = ocp, settings or SOSRouteSettings()
        s = self.settings
        self.algebra = PolyAlgebra(ocp.n_p, ocp.n_x, ocp.n_u, s.D)
        mag = np.tile(np.maximum(np.abs(ocp.lb), np.abs(ocp.ub)), ocp.n_p)
        self._free = ~(np.isfinite(mag) & (mag > 0))
        self.scale = np.where(self._free, 1.0, mag)
        cons = _constraints(ocp, s.box_form, self.scale)
        opts = s.sos_settings()
        self.problem = sos.parametric(self.algebra.high.exponents, ocp.n_p * ocp.n_u, cons,
                                      order=s.relaxation_order, sparsity=s.sparsity,
                                      solver=s.solver, settings=opts)
        self.build_s = time.perf_counter() - t0

    def prediction(self, q0, center=None) -> TruncatedPrediction:
        """The truncated prediction from q0 (about ``center``, zeros by default)."""
        return TruncatedPrediction.build(self.ocp, self.algebra, q0, center, self.settings.fd_step)

    def objective(self, q0, ref, center=None):
        """``(coefficients over algebra.high in U, prediction)`` of the truncated cost."""
        pred = self.prediction(q0, center)
        return pred.cost(self.ocp, ref), pred

    def solve(self, q0, ref, center=None) -> OCPSolution:
        """Solve the truncated OCP from q0 globally; never raises for a solver failure."""
        t0 = time.perf_counter()
        coef, pred = self.objective(q0, ref, center)
        t1 = time.perf_counter()
        scale = self._solve_scale(coef)
        vscale = np.prod(scale[None, :] ** self.algebra.high.exponents, axis=1)
        self.problem.update(coef * vscale)
        res = self.problem.solve()
        return self._solution(res, coef, pred, q0, ref, scale, t0, t1)

    def _solve_scale(self, coef) -> np.ndarray:
        """Per-solve variable scale (see the class notes)."""
        if not np.any(self._free):
            return self.scale
        b = self.algebra.high
        n = b.n
        lin = b.find(np.eye(n, dtype=np.int64))
        g = coef[lin]
        H = np.zeros((n, n))
        for k in np.flatnonzero(b.degrees == 2):
            idx = np.flatnonzero(b.exponents[k])
            i, j = (idx[0], idx[0]) if idx.size == 1 else (idx[0], idx[1])
            H[i, j] = H[j, i] = coef[k] * (2.0 if i == j else 1.0)
        try:
            Uq = -np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            return self.scale
        if not np.all(np.isfinite(Uq)):
            return self.scale
        return np.where(self._free, np.maximum(1.0, np.abs(Uq)), self.scale)

    def _pick(self, res, coef, scale):
        """The extracted minimiser with the lowest truncated cost, in U (None if none)."""
        best, val = None, np.inf
        for v in res.minimizers:
            U = np.asarray(v, float) * scale
            f = float(self.algebra.high.evaluate(coef, U))
            if np.all(np.isfinite(U)) and f < val:
                best, val = U, f
        return best, val

    def _solution(self, res, coef, pred, q0, ref, scale, t0, t1) -> OCPSolution:
        ocp = self.ocp
        U, tval = self._pick(res, coef, scale)
        extracted = U is not None
        if not extracted:
            U = pred.center.reshape(-1)
            tval = float(self.algebra.high.evaluate(coef, U))
        U = ocp.clip(U)
        with np.errstate(all="ignore"):
            X = ocp.rollout(q0, U)
            cost = ocp.cost(q0, U, ref)
        status = SOS_STATUS_MAP[str(res.status)]
        cert = res.certificate
        bound = float(res.bound) if res.success else None
        times = dict(res.times)
        times.update(coefficients=t1 - t0, route_total=time.perf_counter() - t0)
        extra = {
            "certified": bool(cert.certified and extracted), "extracted": extracted,
            "truncated_cost": tval, "gap": (tval - bound) if bound is not None else float("nan"),
            "rank": cert.rank, "flat": cert.flat, "extraction": cert.extraction,
            "sos_status": str(res.status), "bound_source": res.bound_source, "times": times,
            "D": self.settings.D, "order": self.settings.relaxation_order,
            "sizes": {"psd_blocks": list(res.sizes["psd_blocks"]),
                      "equations": res.sizes["equations"]},
            "prediction": pred,
        }
        return OCPSolution(status, U, X, float(cost), res.message, int(res.iterations), 0,
                           time.perf_counter() - t0, f"sos-{self.settings.solver}", bound, extra)


def solve_sos(ocp: TrackingOCP, q0, ref, settings: SOSRouteSettings | None = None,
              center=None) -> OCPSolution:
    """Solve one OCP by the SOS route (builds the relaxation; use :class:`SOSRoute`
    to re-solve the same OCP from many states)."""
    return SOSRoute(ocp, settings).solve(q0, ref, center)

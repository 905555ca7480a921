"""One compiled relaxation: build once, solve for any objective coefficients."""

from __future__ import annotations

import contextlib
import time

import numpy as np

from ._certify import box_from_constraints, clipped_residual, global_safe_bound, safe_bound
from ._extract import violation
from ._monomials import graded_order
from ._poly import DerivativeTable, Polynomial
from ._recertify import recertify
from ._recover import recover
from ._relax import build_relaxation
from ._result import Certificate, SOSResult
from ._solvers import Status, make_runner

#: Solver tolerance at or below which an optimal dual value is reported as the bound.
ACCURATE_TOL = 1e-7
#: The safe bound replaces an accurate dual value when it is this close (relative).
SAFE_SLACK = 1e-6

_INFEASIBLE = (Status.INFEASIBLE, Status.INFEASIBLE_INACCURATE)
_UNBOUNDED = (Status.UNBOUNDED, Status.UNBOUNDED_INACCURATE)
_USABLE = (Status.OPTIMAL, Status.OPTIMAL_INACCURATE)

_MESSAGES = {
    Status.OPTIMAL: "Solved; `bound` is the SOS certificate value.",
    Status.OPTIMAL_INACCURATE: (
        "Solved only to reduced accuracy; `bound` is the safe bound (PSD-corrected dual, residual "
        "bounded over the box), or nan when no box is known. Tighten `tol` or use Clarabel."
    ),
    Status.INFEASIBLE: (
        "No SOS certificate exists at this order (the moment problem is unbounded): the objective is "
        "unbounded below on the set, or the relaxation is too weak; raise `order`."
    ),
    Status.UNBOUNDED: "The SOS value is unbounded above: the constraint set is empty.",
    Status.ITERATION_LIMIT: "Iteration limit reached; `bound` is the safe bound if one could be made.",
    Status.TIME_LIMIT: "Time limit reached; `bound` is the safe bound if one could be made.",
    Status.NUMERICAL_ERROR: "The solver failed numerically; `bound` is the safe bound if one could be made.",
}


def _small_blas():
    """Single-threaded BLAS for the many small eigen-decompositions of post-processing.

    Multi-threaded OpenBLAS on small matrices is up to ~20x slower on a busy
    2-core machine; threadpoolctl is used when installed, otherwise nothing changes.
    """
    global _CONTROLLER
    if _CONTROLLER is None:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # optional
            _CONTROLLER = False
        else:
            _CONTROLLER = ThreadpoolController()  # scans the loaded libraries once
            _BLAS[:] = [c for c in _CONTROLLER.lib_controllers if c.user_api == "blas"]
    if _CONTROLLER is False or all(c.get_num_threads() == 1 for c in _BLAS):
        return contextlib.nullcontext()  # already single-threaded (polyopt's default)
    return _CONTROLLER.limit(limits=1, user_api="blas")


_CONTROLLER = None
_BLAS: list = []  # threadpoolctl's controllers of the loaded BLAS libraries


def _box_only(nvars, ineqs, eqs, box):
    """True when every constraint is univariate of degree <= 2 and all variables are bounded."""
    if eqs or box is None or not np.all(np.isfinite(box[0]) & np.isfinite(box[1])):
        return False
    return all(g.variables_used().size == 1 and g.degree <= 2 for g in ineqs)


class _Memo:
    """A polynomial that remembers its values at the last few points (post-processing
    evaluates the objective at the same minimiser several times); other attributes
    are the polynomial's."""

    __slots__ = ("_p", "_seen", "_value")

    def __init__(self, p: Polynomial, value=None):
        # value: a faster evaluator of p at one point (a bound DerivativeTable's)
        self._p, self._seen, self._value = p, {}, value or p

    def __call__(self, x):
        x = np.asarray(x, dtype=float)
        if x.ndim != 1:
            return self._p(x)
        key = x.tobytes()
        v = self._seen.get(key)
        if v is None:
            if len(self._seen) >= 64:
                self._seen.clear()
            v = self._seen[key] = self._value(x)
        return v

    def __getattr__(self, name):
        return getattr(self._p, name)


class Engine:
    """Relaxation data and a solver set up once for a fixed objective support.

    Parameters
    ----------
    nvars : int
    support : ndarray of int, shape (m, nvars)
        Objective support; coefficients are given to :meth:`solve`.
    ineqs, eqs : sequence of Polynomial
    order : int
    sparsity : Sparsity
    settings : Settings
    coefficients : ndarray, shape (m,)
        Initial coefficients (for the solver set-up).
    """

    def __init__(self, nvars, support, ineqs, eqs, order, sparsity, settings, coefficients):
        t0 = time.perf_counter()
        self.nvars, self.support = nvars, np.asarray(support, dtype=np.int64)
        self.ineqs, self.eqs, self.settings = list(ineqs), list(eqs), settings
        self.relax = build_relaxation(
            nvars, self.support, self.ineqs, self.eqs, order, correlative=sparsity.correlative,
            term=sparsity.term, term_steps=sparsity.term_steps, newton=settings.newton,
        )
        self._perm = graded_order(self.support)
        self._sorted_support = self.support[self._perm]
        self.box = self._box()
        self._derivatives = None
        self.box_only = _box_only(nvars, self.ineqs, self.eqs, self.box)
        t1 = time.perf_counter()
        q, q0 = self.relax.objective_vector(np.asarray(coefficients, dtype=float))
        self.runner = make_runner(self.relax, q, settings, q0)
        t2 = time.perf_counter()
        self.build_time, self.setup_time = t1 - t0, t2 - t1

    def _box(self):
        if self.settings.box is not None:
            lo, hi = (np.broadcast_to(np.asarray(v, float), (self.nvars,)) for v in self.settings.box)
            return lo, hi
        lo, hi = box_from_constraints(self.nvars, self.ineqs)
        return (lo, hi) if np.all(np.isfinite(lo) & np.isfinite(hi)) else None

    @property
    def sizes(self) -> dict:
        r = self.relax
        return {
            "psd_blocks": r.psd_sizes,
            "equations": int(r.moments.shape[0]),
            "zero_rows": int(r.nzero),
            "variables": int(r.moments.shape[0] - 1),
            "cliques": [int(c.size) for c in r.cliques],
        }

    def solve(self, coefficients, extra_times=None) -> SOSResult:
        """Solve with objective ``sum_k coefficients[k] x^support[k]``."""
        coefficients = np.asarray(coefficients, dtype=float)
        q, q0 = self.relax.objective_vector(coefficients)
        raw = self.runner.solve(q, q0)
        t0 = time.perf_counter()
        with _small_blas():
            return self._finish(raw, coefficients, q, q0, t0, extra_times)

    def _finish(self, raw, coefficients, q, q0, t0, extra_times):
        """Safe bound, extraction, certificate and the result."""
        jet = self._jet(coefficients)
        f = _Memo(Polynomial.from_canonical(self._sorted_support, coefficients[self._perm]),
                  None if jet is None else jet.value)
        f_full = np.concatenate([[q0], q])
        safe, min_eig, resid = self._safe(raw, f_full)
        bound, success, source = self._bound(raw, q0, safe)
        mins, ranks, flat, kind = [], (), False, "none"
        y_full = np.concatenate([[1.0], raw.y])
        if raw.status not in _INFEASIBLE + _UNBOUNDED and np.isfinite(raw.y).all():
            mins, ranks, flat, kind = recover(
                self.relax, y_full, f, self.ineqs, self.eqs, bound, self.box, self.box_only, self.settings, jet,
            )
        fvals = np.array([f(x) for x in mins])  # the objective at the minimisers, once
        status, bound, success, source, safe = self._validate(raw, f_full, fvals, bound, success, source, safe)
        cert = self._certificate(mins, fvals, ranks, flat, kind, bound, success, safe, min_eig, resid)
        t_ex = time.perf_counter() - t0
        times = {"build": 0.0, "setup": 0.0, **(extra_times or {})}
        times.update(solve=raw.wall_time, solver=raw.solver_time, extract=t_ex)
        times["total"] = sum(times[k] for k in times if k not in ("solver", "total"))
        message = _MESSAGES[_base(status)]
        if status != raw.status:
            message = (f"The solver reported {raw.solver_status!r}, but a feasible point lies below its dual "
                       "value, so the solve is inaccurate. " + message)
        return SOSResult(
            status, bound, mins, cert, times, self.sizes, success, message,
            raw.solver_status, raw.iterations, raw.primal_objective + q0, raw.dual_objective + q0,
            bound_source=source, moments=y_full,
        )

    def _jet(self, coefficients):
        """``x -> (f, grad, Hessian)`` of the objective (for the Newton polish of
        unconstrained problems), or None when there are constraints."""
        if self.ineqs or self.eqs or self.box is not None:
            return None
        if self._derivatives is None:
            self._derivatives = DerivativeTable(self._sorted_support)
        return self._derivatives.bind(np.asarray(coefficients, dtype=float)[self._perm])

    def _validate(self, raw, f_full, fvals, bound, success, source, safe):
        """Demote a dual value that a feasible point disproves; recertify global problems."""
        status = raw.status
        if source == "dual" and fvals.size and fvals.min() < bound - self._slack(bound):
            # A feasible point below the "optimal" dual value disproves it: the solve was inaccurate.
            status = Status.OPTIMAL_INACCURATE
            bound, source = (safe, "safe") if np.isfinite(safe) else (float("nan"), "none")
            success = bool(np.isfinite(bound))
        if source == "none" and self.box is None and status in _USABLE and self.settings.bound != "dual":
            value = raw.dual_objective + f_full[0]
            if fvals.size:
                value = min(value, float(fvals.min()))
            safe = recertify(self.relax, f_full, value)
            if np.isfinite(safe):
                bound, source, success = safe, "safe", True
        return status, bound, success, source, safe

    def _slack(self, bound):
        """Rounding slack for comparing f(x*) with a dual value (10 x the solver tolerance)."""
        return 10 * self.settings.tol * max(1.0, abs(bound))

    def _safe(self, raw, f_full):
        if raw.status in _INFEASIBLE + _UNBOUNDED or not np.isfinite(raw.z).all():
            return float("nan"), float("nan"), float("nan")
        if self.box is not None:
            return safe_bound(self.relax, raw.z, f_full, self.box)
        zc, min_eig, r = clipped_residual(self.relax, raw.z, f_full)
        resid = float(np.max(np.abs(r[1:]))) if r.size > 1 else 0.0
        return global_safe_bound(self.relax, raw.z, f_full, (zc, r)), min_eig, resid

    def _bound(self, raw, q0, safe):
        """(bound, success, source): the dual value only from an accurate optimal solve."""
        if raw.status in _INFEASIBLE:
            return -np.inf, False, "none"
        if raw.status in _UNBOUNDED:
            return np.inf, False, "none"
        optimal = raw.status == Status.OPTIMAL
        usable = optimal or raw.status == Status.OPTIMAL_INACCURATE
        mode, dual = self.settings.bound, raw.dual_objective + q0
        if mode == "safe":
            return (safe, usable, "safe") if np.isfinite(safe) else (float("nan"), False, "none")
        if mode == "dual" and optimal:
            return dual, True, "dual"
        if mode == "auto" and optimal and self.settings.tol <= ACCURATE_TOL:
            # Prefer the rigorous value when it costs at most SAFE_SLACK (relative).
            if np.isfinite(safe) and dual - safe <= SAFE_SLACK * max(1.0, abs(dual)):
                return safe, True, "safe"
            return dual, True, "dual"
        if np.isfinite(safe):
            return safe, usable, "safe"
        if mode == "auto" and optimal:
            return dual, True, "dual"
        return float("nan"), False, "none"

    def _certificate(self, mins, fvals, ranks, flat, kind, bound, success, safe, min_eig, resid):
        if mins:
            gap = float(fvals.min() - bound) if np.isfinite(bound) else float("nan")
            viol = float(max(violation(x, self.ineqs, self.eqs) for x in mins))
        else:
            gap = viol = float("nan")
        tol = self.settings.gap_tol * max(1.0, abs(bound)) if np.isfinite(bound) else 0.0
        certified = bool(success and mins and gap <= tol and viol <= self.settings.feas_tol)
        ranks = tuple(int(r) for r in ranks)
        return Certificate(
            max(ranks) if ranks else -1, ranks, bool(flat), kind, gap, viol, safe, min_eig, resid, certified
        )


def _base(status: Status) -> Status:
    return {
        Status.INFEASIBLE_INACCURATE: Status.INFEASIBLE,
        Status.UNBOUNDED_INACCURATE: Status.UNBOUNDED,
    }.get(status, status)

"""The condensed box QP of an RTI step, split into preparation and feedback.

    min_dU  1/2 dU^T H dU + (g + Mx dx0)^T dU,   lb <= dU <= ub

:class:`DAQPWorkspace` (default) keeps one ``daqp.Model`` alive over the run.
DAQP turns a QP into a least-distance problem through the Cholesky factor of H
and its inverse, formed in plain loops; LAPACK does the same faster (at n = 90
the preparation with a new H takes 128 us this way against 172 us inside DAQP,
benchmarks/RESULTS.md), and its factor is the more accurate one on the condensed
Hessians here (condition numbers up to 1e12).  So the preparation hands DAQP the
least-distance problem directly: with H = R^T R and w = R dU,

    min 1/2 ||w||^2 + f^T w,   lb <= R^{-1} w <= ub,   f = R^{-T} (g + Mx dx0),

i.e. DAQP sees an identity Hessian (which it detects and does not factor) and
the general constraint matrix R^{-1}.  At the sample only f changes:
``f = f0 + P dx0`` with ``P = R^{-T} Mx`` formed in the preparation, and the
active set of the previous solve, shifted by one stage, is the warm start.

:class:`OSQPCold` solves the same QP with OSQP from scratch at every sample (the
side-by-side comparison of the benchmark).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla

__all__ = ["DAQPWorkspace", "OSQPCold", "QP_SOLVERS", "daqp_status"]

_POTRF, _TRTRI = sla.lapack.dpotrf, sla.lapack.dtrtri

QP_SOLVERS = ("daqp", "osqp")
_BIG = 1e30  # DAQP's infinity

#: DAQP exit flags (csrc/include/constants.h of daqp 0.11), mapped explicitly
_DAQP_STATUS = {1: "optimal", 2: "optimal_inaccurate", 4: "optimal_inaccurate",
                -1: "infeasible", -2: "numerical_error", -3: "numerical_error",
                -4: "iteration_limit", -5: "numerical_error", -6: "numerical_error",
                -7: "iteration_limit", -8: "error"}
_DAQP_MESSAGE = {1: "optimal", 2: "soft optimal", 4: "optimal, inexact", -1: "infeasible",
                 -2: "cycling", -3: "unbounded", -4: "iteration limit", -5: "nonconvex",
                 -6: "overdetermined initial active set", -7: "time limit", -8: "unsupported"}


def daqp_status(flag: int) -> tuple[str, str]:
    """(status, message) of a DAQP exit flag."""
    return _DAQP_STATUS.get(int(flag), "error"), f"DAQP exit flag {int(flag)}: " \
        f"{_DAQP_MESSAGE.get(int(flag), 'unknown')}"


class DAQPWorkspace:
    """A persistent DAQP model for the condensed QPs of a run (see the module docstring).

    Parameters
    ----------
    n, n_u : int
        QP size (N n_u) and stage size (for the shift of the active set).
    max_iter : int
        DAQP iteration limit.
    warm : bool
        Start each solve from the shifted active set of the previous one.
    """

    name = "daqp"

    def __init__(self, n: int, n_u: int, max_iter: int = 1000, warm: bool = True):
        import daqp

        self.n, self.n_u, self.warm = n, n_u, warm
        self._model = daqp.Model()
        self._ready = False
        self._max_iter = int(max_iter)
        self._I = np.eye(n)
        self._zero_sense = np.zeros(n, dtype=np.intc)
        self._lam = None
        self._w = np.zeros(n)
        self.prepare_status = "optimal"
        self.last_objective = float("nan")  # 1/2 dU^T H dU + g^T dU at the last solution

    def prepare(self, H, g, Mx, lb, ub) -> str:
        """Factorise H and hand DAQP the least-distance problem; returns a status."""
        if not np.all(np.isfinite(H)):
            self.invalidate("numerical_error", "non-finite condensed Hessian")
            return self.prepare_status
        R, info = _POTRF(H, lower=0)
        if info != 0:
            self.invalidate("numerical_error", f"Cholesky of the condensed Hessian failed: LAPACK "
                            f"dpotrf info {info} (leading minor {info} is not positive definite)")
            return self.prepare_status
        Ri, info = _TRTRI(R, lower=0)
        if info != 0:
            self.invalidate("numerical_error", f"LAPACK dtrtri info {info}")
            return self.prepare_status
        self._Ri = Ri
        self._Ri0 = Ri[: self.n_u]
        RiT = Ri.T
        self._f0 = RiT @ g            # R^{-T} g (R^{-1} is upper triangular)
        self._P = RiT @ Mx
        bu = np.minimum(ub, _BIG)
        bl = np.maximum(lb, -_BIG)
        if not self._ready:
            self._model.setup(self._I, self._f0, Ri, bu, bl)
            self._model.settings = {"iter_limit": self._max_iter}
            self._ready = True
        else:
            sense = self._shifted_sense() if self.warm else self._zero_sense
            self._model.update(A=Ri, f=self._f0, bupper=bu, blower=bl, sense=sense)
        self.prepare_status, self._prep_message = "optimal", ""
        return self.prepare_status

    def invalidate(self, status: str, message: str) -> None:
        """Mark the prepared QP as unusable (the next ``solve`` returns this status)."""
        self.prepare_status, self._prep_message = status, message

    def _shifted_sense(self) -> np.ndarray:
        """DAQP's sense flags from the last multipliers, shifted by one stage."""
        if self._lam is None:
            return self._zero_sense
        lam = np.concatenate([self._lam[self.n_u:], self._lam[-self.n_u:]])
        # DAQP_ACTIVE = 1 (upper bound active), + DAQP_LOWER = 2 (lower bound active)
        return ((lam > 0) + 3 * (lam < 0)).astype(np.intc)

    def solve(self, dx0: np.ndarray):
        """Feedback: (status, message, iterations, du_0) for the measured deviation dx0."""
        if self.prepare_status != "optimal":
            return self.prepare_status, self._prep_message, 0, None
        self._model.update(f=self._f0 + self._P @ dx0)
        w, fval, flag, info = self._model.solve()
        status, msg = daqp_status(flag)
        if status in ("optimal", "optimal_inaccurate"):
            self._w = w
            self._lam = info["lam"]
            self.last_objective = float(fval)
        else:
            self._lam = None
        return status, msg, int(info["iterations"]), self._Ri0 @ w

    def solution(self) -> np.ndarray:
        """The full dU of the last successful solve."""
        return self._Ri @ self._w


class OSQPCold:
    """The same QP solved by OSQP from scratch at every sample (no warm start).

    Tolerances eps_abs = eps_rel = 1e-8 (no polishing: OSQP's C code prints a line
    whenever polishing finds no active set), so that its solution agrees with the
    active-set one to about 1e-6.
    """

    name = "osqp"

    def __init__(self, n: int, n_u: int, max_iter: int = 20000, warm: bool = False):
        import scipy.sparse as sp

        self.n, self.n_u, self._max_iter = n, n_u, int(max_iter)
        self._sp = sp
        self._A = sp.identity(n, format="csc")
        self.prepare_status = "optimal"
        self.last_solve_s = 0.0
        self.last_objective = float("nan")

    def invalidate(self, status: str, message: str) -> None:
        self.prepare_status, self._prep_message = status, message

    def prepare(self, H, g, Mx, lb, ub) -> str:
        self.prepare_status = "optimal"
        self._H = self._sp.csc_matrix(np.triu(H))
        self._g, self._Mx = g, Mx
        self._lb, self._ub = np.asarray(lb, float), np.asarray(ub, float)
        return "optimal"

    def solve(self, dx0: np.ndarray):
        import osqp

        if self.prepare_status != "optimal":
            return self.prepare_status, self._prep_message, 0, None
        t0 = time.perf_counter()
        prob = osqp.OSQP()
        prob.setup(self._H, self._g + self._Mx @ dx0, self._A, self._lb, self._ub, verbose=False,
                   eps_abs=1e-8, eps_rel=1e-8, polishing=False, max_iter=self._max_iter)
        res = prob.solve(raise_error=False)
        self.last_solve_s = time.perf_counter() - t0
        st = str(res.info.status).lower()
        status = ("optimal" if st in ("solved",) else "optimal_inaccurate" if "inaccurate" in st
                  else "iteration_limit" if "maximum iterations" in st
                  else "infeasible" if "infeasible" in st else "numerical_error")
        x = res.x if res.x is not None else np.full(self.n, np.nan)
        self._x = np.asarray(x, float)
        self.last_objective = float(res.info.obj_val)
        return status, f"OSQP: {res.info.status}", int(res.info.iter), self._x[: self.n_u]

    def solution(self) -> np.ndarray:
        return self._x

"""The paper's scheme: the MR planner feeding an inner MPC (Sec. IV, eq. MPC_pb).

Every delta_bar the MPC solves

    min_U sum_{i=1..n_p} ||q(k+i) - q_hat(k+i)||^2_Q + ||u(k+i-1)||^2_R,  lb <= u <= ub,

with the circular single-rate prediction map and n_p = 2 n_hat_p; the planned
states q_hat come from the MR planner, recomputed at every planning instant
(every delta = 2 delta_bar) from the measured state over n_hat_p + 1 MR periods,
so that the window of the odd sample is covered too.  No terminal cost or set.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

import models
from polyopt.codegen import compile_function
from polyopt.errors import SettingsError
from polyopt.mpc import NLPSettings, RK4Map, TrackingOCP, solve_nlp

from ._context import ControlContext
from ._mr import MRPlanner, MRRegulationSettings
from ._protocol import ControlPlan

__all__ = ["MRMPCSettings", "MRMPC", "circular_prediction_map", "FALLBACKS", "PAPER_Q", "PAPER_R",
           "DEFAULT_Q", "DEFAULT_R"]

FALLBACKS = ("planner", "previous", "zero")
PREDICTIONS = ("lie", "rk4")
#: the paper's printed weights (Sec. V remark): Q = diag(10,10,10,1,1,1), R = 0.1 I
PAPER_Q = (10.0, 10.0, 10.0, 1.0, 1.0, 1.0)
PAPER_R = (0.1, 0.1, 0.1)
#: defaults: the authors' CasADi position weight 1e3 with a cheap control 1e-3 (the
#: paper's "cheap control ... dynamic inversion-like" remark); see the class docstring
DEFAULT_Q = (1e3, 1e3, 1e3, 1.0, 1.0, 1.0)
DEFAULT_R = (1e-3, 1e-3, 1e-3)


@dataclass(frozen=True)
class MRMPCSettings:
    """Settings of MR MPC.

    Parameters
    ----------
    n_hat_p : int
        Planning steps; the MPC horizon is n_p = 2 n_hat_p (default 5, n_p = 10 as in
        the authors' CasADi code).
    q_weight, r_weight : tuple
        Diagonals of Q (6) and R (3).  Default Q = diag(1e3,1e3,1e3,1,1,1) (the
        authors' CasADi code) and R = 1e-3 I (cheap control, as the paper's remark
        intends).  The paper's printed Q = diag(10,10,10,1,1,1), R = 0.1 I
        (:data:`PAPER_Q`, :data:`PAPER_R`) track weakly against the eccentric plant:
        scenario 1 ends 0.146 from the orbit and scenarios 2-3 hit the Moon
        (benchmarks/RESULTS.md, MR MPC weights).
    prediction : {"lie", "rk4"}
        The circular prediction map: the Lie series of order ``lie_order`` or RK4.
    lie_order : int
        Order of the Lie map (or RK4 sub-steps for "rk4").  Default 4: its local error
        at delta_bar = 0.1 is 7.6e-6 against 6.0e-5 for order 3 (a converged RK4
        reference), for about 1.8x the Jacobian time.  Scenario 3 is sensitive to it:
        with order 3 the run from the authors' -0.1 injection hits the Moon at t = 7.6,
        while six injections within 0.01 of it all complete.
    solver, max_iter, tol : NLP settings.
    starts : tuple of {"previous", "zero", "planner"}
        Initial guesses (the shifted previous solution, zero controls, the planner's
        controls clipped to the box).  On the first step, and after a failed step,
        every start is solved and the lowest cost wins; afterwards they are tried in
        order and the first optimal solution whose cost is at most ``accept_ratio``
        times the previous step's is taken.  Near the Moon the OCP has poor local
        minima: on the first step of scenario 3 Gauss-Newton from the planner's
        controls and from zero stop at costs that differ by more than 100x (61.9 and
        0.22 with the order-3 map, the other way round with order 4;
        tests/control/test_mrmpc.py).
    accept_ratio : float
        See ``starts``.
    fallback : {"planner", "previous", "zero"}
        Control applied when the solve fails: the planner's (MR regulation) control
        saturated (default), the shifted previous solution, or zero.
    planner : MRRegulationSettings
    """

    n_hat_p: int = 5
    q_weight: tuple = DEFAULT_Q
    r_weight: tuple = DEFAULT_R
    prediction: str = "lie"
    lie_order: int = 4
    solver: str = "gn"
    max_iter: int = 100
    tol: float = 1e-10
    starts: tuple = ("previous", "zero", "planner")
    accept_ratio: float = 10.0
    fallback: str = "planner"
    planner: MRRegulationSettings = field(default_factory=MRRegulationSettings)

    def __post_init__(self) -> None:
        if isinstance(self.n_hat_p, bool) or not isinstance(self.n_hat_p, int) or self.n_hat_p < 1:
            raise SettingsError(f"`n_hat_p` must be an integer >= 1, got {self.n_hat_p!r}.")
        for name, n in (("q_weight", 6), ("r_weight", 3)):
            v = getattr(self, name)
            if not isinstance(v, (tuple, list)) or len(v) != n:
                raise SettingsError(f"`{name}` must hold {n} numbers (Q must have shape (6, 6)), got {v!r}.")
            if any(not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0 for x in v):
                raise SettingsError(f"`{name}` must hold finite numbers >= 0 (Q PSD), got {v!r}.")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        if self.prediction not in PREDICTIONS:
            raise SettingsError(f"`prediction` must be one of {list(PREDICTIONS)}, got {self.prediction!r}.")
        if isinstance(self.lie_order, bool) or not isinstance(self.lie_order, int) or self.lie_order < 1:
            raise SettingsError(f"`lie_order` must be an integer >= 1, got {self.lie_order!r}.")
        starts = tuple(self.starts)
        if not (isinstance(self.accept_ratio, (int, float)) and self.accept_ratio >= 1):
            raise SettingsError(f"`accept_ratio` must be a number >= 1, got {self.accept_ratio!r}.")
        if not starts or any(x not in ("previous", "zero", "planner") for x in starts):
            raise SettingsError(
                f"`starts` must be a non-empty list of 'previous', 'zero', 'planner', got {self.starts!r}."
            )
        object.__setattr__(self, "starts", starts)
        if self.fallback not in FALLBACKS:
            raise SettingsError(f"`fallback` must be one of {list(FALLBACKS)}, got {self.fallback!r}.")
        NLPSettings(self.solver, self.max_iter, self.tol)  # validates solver, max_iter, tol

    @property
    def n_p(self) -> int:
        return 2 * self.n_hat_p


def circular_prediction_map(preset: models.Preset, delta_bar: float, kind: str = "lie",
                            order: int = 3):
    """The circular single-rate prediction map F^delta_bar(q, 0, u), with Jacobians.

    "lie": the Lie series of order ``order`` (paper eq. Fd) from the symbolic layer,
    compiled with its Jacobians; "rk4": ``order`` classical RK4 sub-steps.
    """
    m = models.er3bp_model(preset, eccentric=False, srp=False)
    if kind == "rk4":
        f = compile_function(m.field_xi(), [m.q, m.xi, m.u], name="f(q,xi)+Bu")
        J = compile_function(m.jacobian_q(), [m.q, m.xi], name="df/dq")
        z = np.zeros(4)
        Bn = np.vstack([np.zeros((3, 3)), np.eye(3)])
        return RK4Map(6, 3, delta_bar, lambda q, u: f(q, z, u), lambda q, u: (J(q, z), Bn),
                      steps=order, description=f"RK4 x{order}")
    from ._lie_map import lie_prediction_map

    return lie_prediction_map(preset, delta_bar, order)


class MRMPC:
    """MR planner + MPC (the paper's proposed scheme), one control per delta_bar."""

    name = "mr-mpc"

    def __init__(self, context: ControlContext, settings: MRMPCSettings | None = None):
        s = self.settings = settings or MRMPCSettings()
        self.context = context
        self.period = context.delta_bar
        self.planner = MRPlanner(context, s.planner)
        bound = context.u_max
        self.ocp = TrackingOCP(
            circular_prediction_map(context.preset, context.delta_bar, s.prediction, s.lie_order),
            s.n_p, np.diag(s.q_weight), np.diag(s.r_weight),
            lb=None if math.isinf(bound) else -bound, ub=None if math.isinf(bound) else bound,
            name="mr-mpc",
        )
        self.nlp = NLPSettings(s.solver, s.max_iter, s.tol)
        self.reset(0.0, np.zeros(6))

    def reset(self, t0: float, q0: np.ndarray) -> None:
        self._plan = None
        self._U = None
        self._k = 0
        self._last_cost = None

    def _replan(self, t: float, q: np.ndarray) -> None:
        self._plan = self.planner.plan(t, q, self.settings.n_hat_p + 1)

    def __call__(self, t: float, q: np.ndarray) -> ControlPlan:
        t0 = time.perf_counter()
        planning = self._k % 2 == 0
        self._k += 1
        if planning or self._plan is None:
            self._replan(t, q)
        ref, planned_u = self._plan.window(t, self.ocp.n_p)
        plan_s = time.perf_counter() - t0
        sol, tried = self._solve(q, ref, planned_u)
        info = {"status": sol.status, "solver": sol.solver, "cost": sol.cost,
                "iterations": sol.iterations, "solve_s": sol.solve_s, "plan_s": plan_s,
                "planning": planning, "message": sol.message, "fallback": None,
                "starts": tried, "planned": ref[0].tolist()}
        if sol.success and np.all(np.isfinite(sol.U)):
            self._U = sol.U
            u = sol.U[0]
        else:
            u, info["fallback"] = self._fallback(planned_u), self.settings.fallback
        info["step_s"] = time.perf_counter() - t0
        return ControlPlan(((self.period, u),), info)

    def _solve(self, q, ref, planned_u):
        """Solve from the starts (see ``MRMPCSettings.starts``); the best solution wins."""
        starts = {"previous": None if self._U is None else np.vstack([self._U[1:], self._U[-1:]]),
                  "zero": np.zeros((self.ocp.n_p, 3)), "planner": planned_u}
        explore = self._U is None or self._last_cost is None
        best, tried, total = None, {}, 0.0
        for name in self.settings.starts:
            U0 = starts[name]
            if U0 is None:
                continue
            sol = solve_nlp(self.ocp, q, ref, U0, self.nlp)
            tried[name] = (sol.status, sol.cost)
            total += sol.solve_s
            if best is None or (sol.success and (not best.success or sol.cost < best.cost)):
                best = sol
            if (not explore and best.success
                    and best.cost <= self.settings.accept_ratio * self._last_cost + 1e-12):
                break
        object.__setattr__(best, "solve_s", total)
        self._last_cost = best.cost if best.success else None
        return best, tried

    def _fallback(self, planned_u: np.ndarray) -> np.ndarray:
        fb = self.settings.fallback
        if fb == "previous" and self._U is not None:
            u = self._U[1] if len(self._U) > 1 else self._U[0]
        elif fb == "zero":
            u = np.zeros(3)
        else:
            u = planned_u[0]
        u = np.clip(np.nan_to_num(u), self.ocp.lb, self.ocp.ub)
        self._U = None
        return u

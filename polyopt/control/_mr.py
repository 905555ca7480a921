"""Multi-rate regulation and the MR planner (paper Sec. III.B and IV.A).

The MR design model (NOTES.md item 5) is the first-order expansion of two Euler
sub-steps of length delta_bar = delta / 2:

    q(k+1) = q + delta_bar (f^delta(q, omega) + g^delta(q, omega) U),   U = (u1, u2)
    f^delta = f(q, xi1) + f(q, xi2) + delta_bar J(q, xi2) f(q, xi1)
    g^delta = [(I + delta_bar J(q, xi2)) B,  B]

with xi1 = T_xi omega, xi2 = T_xi e^{delta_bar S} omega.  The MR feedback
(NOTES.md item 4)

    U = g^{-1} [A_d (q - pi(omega)) + (pi(e^{delta S} omega) - pi(omega)) / delta_bar - f^delta]

makes the error map exactly q(k+1) - pi(omega(k+1)) = (I + delta_bar A_d)(q - pi(omega)).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

import models
from polyopt.codegen import compile_design_model, compile_function
from polyopt.errors import SettingsError
from polyopt.symbolic import MapSpec

from ._context import ControlContext
from ._gains import GainSettings, gain
from ._protocol import ControlPlan

__all__ = ["MRRegulationSettings", "MRDesignModelNumeric", "MRRegulation", "MRPlanner", "Plan"]


_B = np.vstack([np.zeros((3, 3)), np.eye(3)])


class MRDesignModelNumeric:
    """f^delta and g^delta of the MR design model, derived by the symbolic layer.

    ``polyopt.symbolic`` derives f^delta, g^delta from f(q, xi) + B u
    (``MapSpec(kind="mr-design")``) and codegen compiles them (disk-cached).

    Parameters
    ----------
    preset : models.Preset
    delta_bar : float
        Sub-step (half the MR period delta).
    eccentric : bool
        Use xi = T_xi omega from the exosystem (True, the paper's design model) or xi = 0.
    """

    def __init__(self, preset: models.Preset, delta_bar: float, eccentric: bool = True):
        m = models.er3bp_model(preset, eccentric=False, srp=False)
        spec = MapSpec("mr-design", m.field_xi(), m.q, m.u, m.xi)
        self.design = compile_design_model(spec, delta=2 * float(delta_bar))
        self.f = compile_function(m.f, [m.q, m.xi], name="f(q, xi)")
        self.exo = models.exosystem(preset)
        self.delta_bar = float(delta_bar)
        self.eccentric = eccentric
        self.E_half = self.exo.transition(self.delta_bar)
        self.E_full = self.exo.transition(2 * self.delta_bar)

    def xis(self, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not self.eccentric:
            return np.zeros(4), np.zeros(4)
        return self.exo.T_xi @ omega, self.exo.T_xi @ (self.E_half @ omega)

    def fg(self, q: np.ndarray, omega: np.ndarray):
        """(f^delta, g^delta, f(q, xi1)) at q and omega."""
        xi1, xi2 = self.xis(omega)
        return self.design.f_delta(q, xi1, xi2), self.design.g_delta(q, xi1, xi2), self.f(q, xi1)

    def step(self, q: np.ndarray, omega: np.ndarray, U: np.ndarray) -> np.ndarray:
        """One design-model step q + delta_bar (f^delta + g^delta U)."""
        fd, g, _ = self.fg(q, omega)
        return q + self.delta_bar * (fd + g @ U)


@dataclass(frozen=True)
class MRRegulationSettings:
    """Settings of MR regulation and of the MR planner.

    Parameters
    ----------
    A_d : {"regulation", "local", "diagonal"}
        How A_d is chosen (the paper leaves it free: any sigma(I + delta_bar A_d) in
        the unit disk).  "regulation" (default): I + delta_bar A_d = expm((A + B K) delta),
        the continuous regulation closed loop linearised at L2 and sampled every
        delta = 2 delta_bar (K from ``gain``); "local": the same with A replaced by
        df/dq at the current reference state (so that the MR loop tends to the
        continuous regulation as delta -> 0); "diagonal": A_d = -diag(ad_rate).
    gain : GainSettings
        K for the "regulation" choice (default: the authors' poles).
    ad_rate : float or tuple of 6 floats
        Rates of the "diagonal" choice (default 2.5).
    eccentric_design : bool
        Design with xi = T_xi omega (paper) or the circular model.
    """

    A_d: str = "regulation"
    gain: GainSettings = field(default_factory=GainSettings)
    ad_rate: float | tuple = 2.5
    eccentric_design: bool = True

    def __post_init__(self) -> None:
        if self.A_d not in ("regulation", "local", "diagonal"):
            raise SettingsError(
                f"`A_d` must be 'regulation', 'local' or 'diagonal', got {self.A_d!r}.")
        v = self.ad_rate
        rates = (v,) * 6 if isinstance(v, (int, float)) and not isinstance(v, bool) else tuple(v)
        if len(rates) != 6 or not all(isinstance(r, (int, float)) and np.isfinite(r) for r in rates):
            raise SettingsError(f"`ad_rate` must be a number or 6 numbers, got {v!r}.")
        object.__setattr__(self, "ad_rate", tuple(float(r) for r in rates))

    def matrix(self, context: ControlContext) -> np.ndarray:
        """A_d for a context; raises if I + delta_bar A_d is not Schur."""
        db = context.delta_bar
        if self.A_d in ("regulation", "local"):  # "local" is refreshed at each step
            K = gain(context.A, context.B, self.gain)
            Ad = (expm((context.A + context.B @ K) * 2 * db) - np.eye(6)) / db
        else:
            Ad = -np.diag(self.ad_rate)
        rho = np.max(np.abs(np.linalg.eigvals(np.eye(6) + db * Ad)))
        if rho >= 1.0:
            raise SettingsError(
                f"`ad_rate` {self.ad_rate} gives a spectral radius {rho:.3g} >= 1 for "
                f"I + delta_bar A_d at delta_bar = {db:.4g}: rates must lie in (0, 2/delta_bar)."
            )
        return Ad


def mr_feedback(model: MRDesignModelNumeric, A_d, q: np.ndarray, omega: np.ndarray,
                fg=None) -> np.ndarray:
    """U = (u1, u2) of the MR feedback (NOTES.md item 4); ``A_d`` a matrix or A_d(omega).

    ``fg`` may pass ``model.fg(q, omega)`` when the caller has it already.
    """
    exo, db = model.exo, model.delta_bar
    fd, g, _ = model.fg(q, omega) if fg is None else fg
    pi0 = exo.pi(omega)
    pi1 = exo.pi(model.E_full @ omega)
    Ad = A_d(omega) if callable(A_d) else A_d
    return np.linalg.solve(g, Ad @ (q - pi0) + (pi1 - pi0) / db - fd)


def local_A_d(model: MRDesignModelNumeric, K: np.ndarray, preset: models.Preset):
    """A_d(omega) with I + delta_bar A_d = expm((df/dq(pi, xi) + B K) delta)."""
    db = model.delta_bar
    m = models.er3bp_model(preset, eccentric=False, srp=False)
    J = compile_function(m.jacobian_q(), [m.q, m.xi], name="df/dq(q, xi)")

    def A_d(omega):
        xi1, _ = model.xis(omega)
        Acl = J(model.exo.pi(omega), xi1) + _B @ K
        return (expm(Acl * 2 * db) - np.eye(6)) / db

    return A_d


def _design(context: ControlContext, settings: MRRegulationSettings):
    """The design model and A_d (a matrix, or a function of omega for "local")."""
    A_d = settings.matrix(context)
    model = MRDesignModelNumeric(context.preset, context.delta_bar, settings.eccentric_design)
    if settings.A_d == "local":
        A_d = local_A_d(model, gain(context.A, context.B, settings.gain), context.preset)
    return model, A_d


class MRRegulation:
    """Multi-rate regulation: measured every delta = 2 delta_bar, two controls per period."""

    name = "mr-regulation"

    def __init__(self, context: ControlContext, settings: MRRegulationSettings | None = None):
        self.settings = settings or MRRegulationSettings()
        self.context = context
        self.period = 2 * context.delta_bar
        self.model, self.A_d = _design(context, self.settings)

    def reset(self, t0: float, q0: np.ndarray) -> None:
        pass

    def __call__(self, t: float, q: np.ndarray) -> ControlPlan:
        U = mr_feedback(self.model, self.A_d, q, self.model.exo.omega(t))
        db = self.context.delta_bar
        return ControlPlan(((db, U[:3]), (db, U[3:])), {"U": U})


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned reference: states at t0 + i delta_bar (i = 1..2 n) and their controls."""

    t0: float
    delta_bar: float
    states: np.ndarray   # (2 n, 6)
    controls: np.ndarray  # (2 n, 3), control applied on [t0 + (i-1) db, t0 + i db)

    def window(self, t: float, n_p: int) -> tuple[np.ndarray, np.ndarray]:
        """The n_p planned states (and controls) following time t."""
        j = int(round((t - self.t0) / self.delta_bar))
        if j < 0 or j + n_p > len(self.states):
            raise ValueError(f"the plan from t0 = {self.t0} does not cover {n_p} steps after t = {t}.")
        return self.states[j:j + n_p], self.controls[j:j + n_p]


class MRPlanner:
    """The MR reference governor of Sec. IV.A.

    At a planning instant it propagates the design model without SRP under the MR
    feedback over ``n_steps`` MR periods and returns the states at every sub-instant
    (mid-states by the first Euler sub-step of the design model).
    """

    def __init__(self, context: ControlContext, settings: MRRegulationSettings | None = None):
        self.settings = settings or MRRegulationSettings()
        self.model, self.A_d = _design(context, self.settings)
        self.delta_bar = context.delta_bar

    def plan(self, t: float, q: np.ndarray, n_steps: int) -> Plan:
        m, db = self.model, self.delta_bar
        w = m.exo.omega(t)
        states, controls = [], []
        for _ in range(n_steps):
            fd, g, f1 = fg = m.fg(q, w)  # one evaluation of the design model per MR period
            U = mr_feedback(m, self.A_d, q, w, fg)
            mid = q + db * (f1 + _B @ U[:3])
            q = q + db * (fd + g @ U)
            states += [mid, q]
            controls += [U[:3], U[3:]]
            w = m.E_full @ w
        return Plan(t, db, np.array(states), np.array(controls))

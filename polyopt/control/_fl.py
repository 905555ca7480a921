"""Feedback linearisation, emulated through zero-order hold ([Paolo] in the paper).

``u = T_nu S^2 omega - f_2(q, xi_hat) + K (q - pi(omega))``: the nonlinear drift is
cancelled at the measured state, leaving ``e_dd = K (q - pi)`` in continuous time.
By default ``xi_hat = 0`` (the circular model, as in the paper's FL), so the
eccentricity acts as an unmodelled perturbation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import models
from polyopt.codegen import compile_function

from ._context import ControlContext
from ._gains import GainSettings, gain
from ._protocol import ControlPlan, single_piece

__all__ = ["FLSettings", "FeedbackLinearisation"]


@dataclass(frozen=True)
class FLSettings:
    """Settings of feedback linearisation.

    Parameters
    ----------
    gain : GainSettings
        K (default: the authors' poles placed on the linear model at L2, as in
        their code; the cancelled error dynamics are then [[0, I], K]).
    use_eccentricity : bool
        Cancel f_2(q, T_xi omega) instead of the circular f_2(q, 0).
    """

    gain: GainSettings = field(default_factory=GainSettings)
    use_eccentricity: bool = False


class FeedbackLinearisation:
    """Emulated FL controller (one piece per period)."""

    name = "fl"

    def __init__(self, context: ControlContext, settings: FLSettings | None = None):
        self.settings = settings or FLSettings()
        self.context = context
        self.period = context.delta_bar
        self.exo = context.exo
        self.K = gain(context.A, context.B, self.settings.gain)
        m = models.er3bp_model(context.preset, eccentric=False, srp=False)
        self._f2 = compile_function(m.f[3:, :], [m.q, m.xi], name="f_2(q, xi)")
        self._acc = self.exo.T_nu @ self.exo.S @ self.exo.S

    def law(self, t: float, q: np.ndarray) -> np.ndarray:
        w = self.exo.omega(t)
        xi = self.exo.T_xi @ w if self.settings.use_eccentricity else np.zeros(4)
        return self._acc @ w - self._f2(q, xi) + self.K @ (q - self.exo.pi(w))

    def reset(self, t0: float, q0: np.ndarray) -> None:
        pass

    def __call__(self, t: float, q: np.ndarray) -> ControlPlan:
        return single_piece(self.period, self.law(t, q))

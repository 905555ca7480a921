"""Continuous-time nonlinear regulation, emulated through zero-order hold.

Paper eq. (ctregfeedback): ``u = c(omega) + K (q - pi(omega))`` with the FBI
solution ``pi(omega) = q* + Pi omega`` and the feedforward of NOTES.md item 3.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import models
from polyopt.codegen import compile_function
from polyopt.errors import SettingsError

from ._context import ControlContext
from ._gains import GainSettings, gain
from ._protocol import ControlPlan, single_piece

__all__ = ["RegulationSettings", "Regulation"]


@dataclass(frozen=True)
class RegulationSettings:
    """Settings of the regulation controller.

    Parameters
    ----------
    gain : GainSettings
        How K is computed (default: the authors' poles on the linear model at L2).
    feedforward : {"exact", "linearised"}
        c(omega) from f_2 at xi = T_xi omega (exact, default) or its first-order
        form in xi (``f_0 + P xi`` of [Paolo]).
    """

    gain: GainSettings = field(default_factory=GainSettings)
    feedforward: str = "exact"

    def __post_init__(self) -> None:
        if self.feedforward not in ("exact", "linearised"):
            raise SettingsError(
                f"`feedforward` must be 'exact' or 'linearised', got {self.feedforward!r}."
            )


class Regulation:
    """Emulated regulation: the continuous law evaluated at samples and held.

    Parameters
    ----------
    context : ControlContext
    settings : RegulationSettings
    """

    name = "regulation"

    def __init__(self, context: ControlContext, settings: RegulationSettings | None = None):
        self.settings = settings or RegulationSettings()
        self.context = context
        self.period = context.delta_bar
        self.exo = context.exo
        self.K = gain(context.A, context.B, self.settings.gain)
        w, c = models.fbi_feedforward(context.preset,
                                      linearised=self.settings.feedforward == "linearised")
        self._c = compile_function(c, [w], name="c(omega)")

    def law(self, t: float, q: np.ndarray) -> np.ndarray:
        """The continuous-time law u(t, q) = c(omega(t)) + K (q - pi(omega(t)))."""
        w = self.exo.omega(t)
        return self._c(w) + self.K @ (q - self.exo.pi(w))

    def reset(self, t0: float, q0: np.ndarray) -> None:
        pass

    def __call__(self, t: float, q: np.ndarray) -> ControlPlan:
        return single_piece(self.period, self.law(t, q))

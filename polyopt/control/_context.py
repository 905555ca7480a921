"""What every controller is built from: the preset, the sampling period, the bound."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import models
from polyopt.errors import SettingsError

__all__ = ["ControlContext"]


@dataclass(frozen=True, eq=False)
class ControlContext:
    """The design data shared by all controllers.

    Parameters
    ----------
    preset : models.Preset
        Constants used for design (the controllers never see SRP).
    delta_bar : float
        Sampling period (time units): the MPC/emulation period; the MR planner runs
        every delta = 2 delta_bar.
    u_max : float
        Known bound |u_i| <= u_max (``inf`` if none); constrained controllers use it.
    """

    preset: models.Preset
    delta_bar: float
    u_max: float = math.inf

    def __post_init__(self) -> None:
        if not (isinstance(self.delta_bar, (int, float)) and math.isfinite(self.delta_bar)
                and self.delta_bar > 0):
            raise SettingsError(f"`delta_bar` must be a finite number > 0, got {self.delta_bar!r}.")

    @property
    def exo(self) -> models.Exosystem:
        return models.exosystem(self.preset)

    @property
    def A(self) -> np.ndarray:
        """Linear model at L2 (eq. 5) with the preset's eta."""
        return models.linear_model(models.eta_of(self.preset))

    @property
    def B(self) -> np.ndarray:
        return np.vstack([np.zeros((3, 3)), np.eye(3)])

"""State-feedback gains: pole placement and LQR (python-control vocabulary).

Sign convention (NOTES.md): ``u = K (q - pi)`` with ``A + B K`` Hurwitz.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are
from scipy.signal import place_poles

from polyopt.errors import SettingsError

__all__ = ["place", "lqr", "GainSettings", "AUTHORS_POLES", "gain"]

#: the authors' poles (NOTES.md, "The authors' implementation")
AUTHORS_POLES = (-2.0, -1.5, -3.0, -2.5, -3.1, -2.6)


def place(A: np.ndarray, B: np.ndarray, poles: Sequence[float]) -> np.ndarray:
    """K such that eig(A + B K) = poles (scipy ``place_poles``, sign flipped).

    Raises
    ------
    SettingsError
        If the number of poles is not the state dimension.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    poles = np.asarray(poles, dtype=float)
    if poles.shape != (A.shape[0],):
        raise SettingsError(
            f"`poles` must hold {A.shape[0]} values (the state dimension), got {poles.size}."
        )
    res = place_poles(A, B, poles)
    return -res.gain_matrix


def lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """K = -R^{-1} B^T P with P the stabilising solution of the CARE.

    For a scalar system the closed form is P = (a + sqrt(a^2 + b^2 q / r)) r / b^2.
    """
    P = solve_continuous_are(A, B, Q, R)
    return -np.linalg.solve(R, B.T @ P)


@dataclass(frozen=True)
class GainSettings:
    """How K is computed.

    Parameters
    ----------
    method : {"place", "lqr"}
    poles : tuple of float
        For "place" (default: the authors' poles).
    q_weight, r_weight : tuple of float
        Diagonals of Q (6) and R (3) for "lqr".
    """

    method: str = "place"
    poles: tuple = AUTHORS_POLES
    q_weight: tuple = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    r_weight: tuple = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        if self.method not in ("place", "lqr"):
            raise SettingsError(f"`gain` must be 'place' or 'lqr', got {self.method!r}.")
        for name, n in (("poles", 6), ("q_weight", 6), ("r_weight", 3)):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != n or not all(np.isfinite(v)):
                raise SettingsError(f"`{name}` must hold {n} finite numbers, got {getattr(self, name)!r}.")
            object.__setattr__(self, name, v)
        if self.method == "place" and any(p >= 0 for p in self.poles):
            raise SettingsError(f"`poles` must all be < 0 (stable), got {self.poles!r}.")
        if any(x < 0 for x in self.q_weight) or any(x <= 0 for x in self.r_weight):
            raise SettingsError("`q_weight` must be >= 0 and `r_weight` > 0.")


def gain(A: np.ndarray, B: np.ndarray, settings: GainSettings) -> np.ndarray:
    """K from the settings."""
    if settings.method == "place":
        return place(A, B, settings.poles)
    return lqr(A, B, np.diag(settings.q_weight), np.diag(settings.r_weight))

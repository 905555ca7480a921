"""Libration points and the linear tangent model at L2 (paper eq. 5)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

__all__ = ["LibrationPoints", "lagrange_points", "collinear_residual", "eta_at",
           "linear_model", "linear_frequencies"]


def collinear_residual(x: float, mu: float) -> float:
    """dU/dx on the x-axis of the circular RTBP: zero at L1, L2, L3.

    ``x - (1-mu)(x+mu)/|x+mu|^3 - mu(x-1+mu)/|x-1+mu|^3``.
    """
    r1 = x + mu
    r2 = x - 1 + mu
    return x - (1 - mu) * r1 / abs(r1) ** 3 - mu * r2 / abs(r2) ** 3


@dataclass(frozen=True)
class LibrationPoints:
    """x of L1, L2, L3 and (x, y) of L4, L5, in the rotating frame."""

    L1: float
    L2: float
    L3: float
    L4: tuple[float, float]
    L5: tuple[float, float]


def _root(name: str, lo: float, hi: float, mu: float) -> float:
    flo, fhi = collinear_residual(lo, mu), collinear_residual(hi, mu)
    if not (math.isfinite(flo) and math.isfinite(fhi)) or flo * fhi > 0:
        raise ValueError(
            f"cannot bracket {name} for mu={mu!r}: residual {flo:.3g} at x={lo:.6g} and "
            f"{fhi:.3g} at x={hi:.6g} have the same sign."
        )
    return brentq(collinear_residual, lo, hi, args=(mu,), xtol=1e-15, rtol=4 * np.finfo(float).eps)


def lagrange_points(mu: float, eps: float = 1e-9) -> LibrationPoints:
    """L1-L5 of the circular RTBP by root finding (brentq, to machine precision).

    Parameters
    ----------
    mu : float
        Mass parameter, in (0, 0.5).
    eps : float
        Distance kept from the singularities at the primaries when bracketing.

    Raises
    ------
    ValueError
        If ``mu`` is outside (0, 0.5) or a bracket does not change sign.
    """
    if not (isinstance(mu, (int, float)) and 0 < mu < 0.5):
        raise ValueError(f"`mu` must lie in (0, 0.5), got {mu!r}.")
    L1 = _root("L1", -mu + eps, 1 - mu - eps, mu)
    L2 = _root("L2", 1 - mu + eps, 2.0, mu)
    L3 = _root("L3", -2.0, -mu - eps, mu)
    h = math.sqrt(3.0) / 2.0
    return LibrationPoints(L1, L2, L3, (0.5 - mu, h), (0.5 - mu, -h))


def eta_at(mu: float, x: float) -> float:
    """eta = (1-mu)/|x+mu|^3 + mu/|x-1+mu|^3 (paper, after eq. 5)."""
    return (1 - mu) / abs(x + mu) ** 3 + mu / abs(x - 1 + mu) ** 3


def linear_model(eta: float) -> np.ndarray:
    """A of eq. (5): [[0, I], [A21, A22]] with A21 = diag(1+2 eta, 1-eta, -eta)."""
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = np.diag([1 + 2 * eta, 1 - eta, -eta])
    A[3, 4] = 2.0
    A[4, 3] = -2.0
    return A


def linear_frequencies(eta: float) -> tuple[float, float]:
    """In-plane and out-of-plane frequencies of the linear model at a collinear point.

    In-plane: the positive root w^2 of w^4 - (2-eta) w^2 + (1+2 eta)(1-eta) = 0,
    from det(s^2 I - A22 s - A21) on the x-y block with s = i w.
    Out-of-plane: sqrt(eta).
    """
    b = 2.0 - eta
    c = (1 + 2 * eta) * (1 - eta)
    w2 = (b + math.sqrt(b * b - 4 * c)) / 2.0
    return math.sqrt(w2), math.sqrt(eta)

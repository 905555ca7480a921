"""Eigen-decompositions of the small symmetric matrices of post-processing."""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


def eigh(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.linalg.eigh(A)`` of a symmetric float matrix, by LAPACK's ``dsyevd`` called
    directly: a third to a half of NumPy's time on 7 x 7 to 28 x 28 matrices (the
    call overhead dominates there).  NumPy is used if LAPACK reports a failure."""
    w, V, info = lapack.dsyevd(A)
    return (w, V) if info == 0 else np.linalg.eigh(A)


def eigvalsh(A: np.ndarray) -> np.ndarray:
    """``np.linalg.eigvalsh(A)`` (ascending) by ``dsyevd`` without eigenvectors."""
    w, _, info = lapack.dsyevd(A, compute_v=0)
    return w if info == 0 else np.linalg.eigvalsh(A)

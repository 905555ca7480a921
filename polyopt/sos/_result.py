"""Result and certificate of a relaxation (frozen, validated)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._solvers import Status


@dataclass(frozen=True)
class Certificate:
    """Quality of the bound and of the extracted minimisers.

    Attributes
    ----------
    rank : int
        Largest numerical rank of the moment matrices used (per clique, see ``ranks``).
    ranks : tuple of int
        Numerical rank of the moment matrix of each clique (-1 when unavailable).
    flat : bool
        Flat extension (Curto-Fialkow) holds on every clique: the bound is exact
        and ``minimizers`` are all global minimisers (up to the solver's accuracy).
    extraction : str
        "flat" (Henrion-Lasserre atoms), "fallback" (first moments or top
        eigenvector, projected and polished) or "none".
    gap : float
        ``min_k f(x_k) - bound`` over the minimisers (nan if none).
    max_violation : float
        Largest constraint violation over the minimisers (nan if none).
    safe_bound : float
        Rigorous lower bound from the PSD-corrected dual and the residual of the
        coefficient equations bounded over the box (nan without a box).
    gram_min_eigenvalue : float
        Smallest eigenvalue over the Gram (dual) matrices before correction.
    residual : float
        Largest absolute residual of the coefficient equations after correction.
    certified : bool
        The bound is valid and a feasible minimiser attains it within ``gap_tol``.
    """

    rank: int
    ranks: tuple
    flat: bool
    extraction: str
    gap: float
    max_violation: float
    safe_bound: float
    gram_min_eigenvalue: float
    residual: float
    certified: bool

    def __post_init__(self):
        if self.extraction not in ("flat", "fallback", "none"):
            raise ValueError(f"`extraction` must be 'flat', 'fallback' or 'none', got {self.extraction!r}.")


@dataclass(frozen=True)
class SOSResult:
    """Outcome of :func:`minimize` or :meth:`ParametricProblem.solve`.

    Attributes
    ----------
    status : Status
        Mapped explicitly from the solver's own status (see ``solver_status``).
    bound : float
        A lower bound on the minimum: the certified SOS value when ``status`` is
        optimal; the safe bound when the solve was inaccurate (nan if none could be
        made); -inf when no certificate exists, +inf when the set is empty.
    minimizers : list of ndarray
        Extracted minimisers, each of shape (n,).
    certificate : Certificate
    times : dict
        Seconds: "build", "setup", "solve" (wall), "solver" (the solver's own
        solve time), "extract", "total".
    sizes : dict
        "psd_blocks" (matrix orders), "equations" (coefficient equations = moments),
        "zero_rows", "variables".
    success : bool
        True when ``bound`` is a valid finite lower bound.
    message : str
        What happened and what to do about it.
    solver_status : str
        The solver's own status string.
    iterations : int
    primal_objective, dual_objective : float
        Moment (primal) and SOS (dual) objective values reported by the solver.
    bound_source : {"dual", "safe", "none"}
        Where ``bound`` comes from: the solver's dual value (accurate optimal
        solve), the safe bound, or nowhere (``bound`` not finite or nan).
    moments : ndarray
        The moment vector ``y`` (``y_0 = 1`` first), on ``sizes["equations"]`` monomials.
    """

    status: Status
    bound: float
    minimizers: list
    certificate: Certificate
    times: dict
    sizes: dict
    success: bool
    message: str
    solver_status: str
    iterations: int
    primal_objective: float
    dual_objective: float
    bound_source: str = "none"
    moments: np.ndarray = field(repr=False, default=None)

    def __post_init__(self):
        if not isinstance(self.status, Status):
            raise ValueError(f"`status` must be a Status, got {self.status!r}.")
        if self.bound_source not in ("dual", "safe", "none"):
            raise ValueError(f"`bound_source` must be 'dual', 'safe' or 'none', got {self.bound_source!r}.")
        if self.success and not np.isfinite(self.bound):
            raise ValueError(f"a successful result needs a finite `bound`, got {self.bound}.")

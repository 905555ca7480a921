"""Public entry points: :func:`minimize` and :func:`parametric`."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..errors import PolynomialInputError, SettingsError
from ._engine import Engine
from ._poly import Polynomial
from ._problem import check_order, normalise
from ._result import SOSResult
from ._settings import Settings, Sparsity
from ._solvers import Status
from ._sympy import from_sympy_parametric

_RETRY = (Status.OPTIMAL_INACCURATE, Status.NUMERICAL_ERROR, Status.ITERATION_LIMIT)


def _settings(settings, solver) -> Settings:
    if settings is None:
        return Settings(solver=solver)
    if not isinstance(settings, Settings):
        raise SettingsError(f"`settings` must be a Settings instance, got {type(settings).__name__}.")
    return settings if settings.solver == solver else replace(settings, solver=solver, max_iter=None)


def minimize(objective, variables, constraints=(), order=None, sparsity=None, solver="clarabel",
             *, settings: Settings | None = None) -> SOSResult:
    """Lower-bound and, when possible, solve ``min f(x)`` s.t. ``g_i(x) >= 0``, ``h_j(x) = 0``.

    Parameters
    ----------
    objective : sympy.Expr or Polynomial
        The polynomial ``f``.
    variables : sequence of sympy.Symbol, or int
        The variables (an int is allowed when everything is a Polynomial).
    constraints : sequence
        SymPy relations ``g >= 0``, ``g <= c``, ``Eq(h, 0)``, or :class:`Constraint`.
    order : int, optional
        Relaxation order ``d`` (default: ceil of half the largest degree).
    sparsity : None, str or Sparsity
        "correlative", "term", "term:chordal" or "correlative+term".
    solver : {"clarabel", "scs", "mosek"}
        Conic back-end; overrides ``settings.solver``.
    settings : Settings, optional
        Tolerances and extraction options.

    Returns
    -------
    SOSResult
        ``status``, ``bound``, ``minimizers``, ``certificate``, ``times``, ``sizes``,
        ``success``, ``message``.

    Raises
    ------
    PolynomialInputError
        A non-polynomial objective or constraint, or one in unknown symbols.
    SettingsError
        A wrong order, sparsity or setting.

    Notes
    -----
    Global problems use ``max lambda`` s.t. ``f - lambda`` SOS on a Newton-polytope
    basis; constrained ones the Putinar/Lasserre relaxation
    ``f - lambda = sigma_0 + sum sigma_i g_i + sum t_j h_j`` (Lasserre 2001).
    """
    t0 = time.perf_counter()
    opts = _settings(settings, solver)
    sp = Sparsity.parse(sparsity)
    prob = normalise(objective, variables, constraints)
    d = check_order(order, prob)
    t1 = time.perf_counter()
    f = prob.objective
    engine = Engine(prob.nvars, f.exponents, prob.ineqs, prob.eqs, d, sp, opts, f.coefficients)
    extra = {"build": (t1 - t0) + engine.build_time, "setup": engine.setup_time}
    res = engine.solve(f.coefficients, extra)
    if engine.relax.newton and res.status in _RETRY:
        # A Newton-reduced basis can leave the SOS side without interior points
        # (Rosenbrock): retry once on the full basis, keep it only if it is optimal.
        full = Engine(prob.nvars, f.exponents, prob.ineqs, prob.eqs, d, sp,
                      replace(opts, newton=False), f.coefficients)
        again = full.solve(f.coefficients, {"build": extra["build"] + full.build_time,
                                            "setup": extra["setup"] + full.setup_time})
        if again.status == Status.OPTIMAL:
            return replace(again, message=again.message + " (Newton-reduced basis solved inexactly; "
                           "this is the full-basis re-solve.)")
    return res


class ParametricProblem:
    """A relaxation compiled once; only the objective coefficients change.

    Built by :func:`parametric`. Call :meth:`update` with new coefficients (or
    parameter values) and :meth:`solve`. The conic matrix, the cones and the
    solver's symbolic factorisation are reused; Clarabel gets the new cost vector
    through its data-update interface, SCS keeps its factorisation and is warm
    started from the previous solution.
    """

    def __init__(self, engine: Engine, coefficient_function, nparameters, coefficients):
        self._engine = engine
        self._fun = coefficient_function
        self._np = nparameters
        self._coef = None if coefficients is None else np.asarray(coefficients, float)
        self._update_time = 0.0

    @property
    def support(self) -> np.ndarray:
        """Exponent matrix of the objective template (the order of the coefficients)."""
        return self._engine.support

    @property
    def sizes(self) -> dict:
        return self._engine.sizes

    @property
    def build_time(self) -> float:
        """Seconds to assemble the conic data (excluding the solver set-up)."""
        return self._engine.build_time

    def update(self, values) -> None:
        """Set new objective coefficients, or parameter values if built with ``parameters``.

        Raises
        ------
        SettingsError
            If ``values`` has the wrong length or is not finite.
        """
        t0 = time.perf_counter()
        v = np.asarray(values, dtype=float).reshape(-1)
        expect, what = (self._np, "parameter values") if self._fun else (self.support.shape[0], "coefficients")
        if v.size != expect:
            name = "parameter values" if self._fun else "coefficients"
            raise SettingsError(
                f"`values` must hold {expect} {what} (one per {'parameter' if self._fun else 'support monomial'}), "
                f"got {v.size} {name}."
            )
        if not np.isfinite(v).all():
            raise SettingsError("`values` must be finite, got inf or nan.")
        self._coef = self._fun(v) if self._fun else v
        self._update_time = time.perf_counter() - t0

    def solve(self) -> SOSResult:
        """Solve the relaxation with the current coefficients."""
        if self._coef is None:
            raise SettingsError("call `update(values)` before `solve()`: no coefficients are set yet.")
        return self._engine.solve(self._coef, {"update": self._update_time})


def parametric(objective, variables, constraints=(), order=None, sparsity=None, solver="clarabel",
               *, parameters=None, settings: Settings | None = None) -> ParametricProblem:
    """Compile a relaxation whose objective coefficients change between solves.

    Parameters
    ----------
    objective : Polynomial, ndarray or sympy.Expr
        The template. A Polynomial fixes the support (its exponents) and the
        first coefficients; an integer array of shape (m, n) fixes the support
        only; a SymPy expression needs ``parameters``: its coefficients in
        ``variables`` may be any expressions of the parameters.
    variables, constraints, order, sparsity, solver, settings
        As in :func:`minimize`; the constraints stay fixed.
    parameters : sequence of sympy.Symbol, optional
        Parameters of a SymPy objective; ``update`` then takes their values.

    Returns
    -------
    ParametricProblem
    """
    opts = _settings(settings, solver)
    sp = Sparsity.parse(sparsity)
    fun, npar, coef = None, 0, None
    if isinstance(objective, Polynomial):
        support, coef, template = objective.exponents, objective.coefficients, objective
    elif isinstance(objective, np.ndarray) and objective.dtype.kind in "iu":
        support = np.asarray(objective, dtype=np.int64)
        if np.unique(support, axis=0).shape[0] != support.shape[0]:
            raise PolynomialInputError("`objective` support must not repeat an exponent row.")
        template = Polynomial(support, np.ones(support.shape[0]), support.shape[1])
    else:
        if not parameters:
            raise SettingsError("`parameters` must name the SymPy parameters of a symbolic `objective`.")
        prob0 = normalise(0, variables, ())
        support, fun = from_sympy_parametric(objective, prob0.symbols, parameters)
        npar = len(tuple(parameters))
        template = Polynomial(support, np.ones(support.shape[0]), support.shape[1])
    prob = normalise(template, _vars_for(variables, template), constraints)
    d = check_order(order, prob)
    init = coef if coef is not None else np.ones(support.shape[0])
    engine = Engine(prob.nvars, support, prob.ineqs, prob.eqs, d, sp, opts, init)
    return ParametricProblem(engine, fun, npar, coef)


def _vars_for(variables, template):
    return variables if not isinstance(variables, int) else template.nvars

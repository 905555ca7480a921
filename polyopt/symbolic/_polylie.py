"""Lie maps of polynomial fields and their composition over a horizon, truncated.

Both work on :class:`PolyMap` (sparse polynomials), so a Taylor-truncated field
(``taylor_expand``) gives a polynomial sampled map, and ``n_p`` steps of it give
the single-shooting predictions ``q(k+i)`` as polynomials in the stacked controls
``U`` whose coefficients are polynomials in ``q(k)`` (paper eq. polynmpc, H_i(U)).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import sympy as sp

from polyopt.errors import SettingsError

from ._checks import check_degree, check_order, check_symbols
from ._multirate import sub_instant_symbols
from ._polymap import PolyMap
from ._sparse import Trunc, padd, pcompose, pdiff, pmindeg, pmul, pscale, ptruncate, pvar

__all__ = ["polynomial_map", "compose_maps", "Horizon"]


def _mask(poly: PolyMap, variables) -> tuple:
    if variables is None:
        return (True,) * len(poly.variables)
    idx = {poly.index(v) for v in check_symbols(variables, "truncate_in")}
    return tuple(i in idx for i in range(len(poly.variables)))


def polynomial_map(field: PolyMap, state, *, order: int, delta=None, truncate_in=None,
                   degree: int | None = None) -> PolyMap:
    """The single-rate Lie map of order ``p`` of a polynomial field, truncated exactly.

    ``F(x) = x + sum_{j=1..p} delta^j/j! L^j x`` with ``x`` the state generators of
    ``field`` (deviations if it was expanded about a point).  With ``degree``, the
    result is the exact total-degree-``D`` truncation of the full map in
    ``truncate_in``: intermediate Lie terms keep the extra degrees that a constant
    part of the field can still lower into degree ``D``.

    Parameters
    ----------
    field : PolyMap
        The vector field (including ``B u``), one component per state.
    state : sequence of Symbol
        The state generators (or the original coordinates they deviate from).
    order : int
        ``p >= 1``.
    delta : float or Symbol, optional
        The sampling period; a Symbol becomes an extra (untruncated) generator.
    truncate_in : sequence of Symbol, optional
        Variables of the truncation (default: all generators but ``delta``).
    degree : int, optional
        Total degree ``D >= 0`` (default: no truncation).

    Raises
    ------
    SettingsError
        If ``order < 1``, ``degree < 0`` or the state does not match the field.
    """
    order = check_order(order)
    if degree is not None:
        degree = check_degree(degree)
    if not isinstance(field, PolyMap):
        raise SettingsError(f"`field` must be a PolyMap, got {type(field).__name__}.")
    state = check_symbols(state, "state", allow_empty=False)
    if len(state) != len(field):
        raise SettingsError(f"`state` has {len(state)} symbols but `field` {len(field)} components.")
    sidx = [field.index(s) for s in state]
    poly, comps, delta_sym = _with_delta(field, delta)
    n = len(poly.variables)
    mask = _mask(poly, truncate_in) if truncate_in is not None else tuple(
        v != delta_sym for v in poly.variables)
    tr = Trunc(mask, degree)
    drop = _degree_drop(comps, sidx, tr) if degree is not None else 0
    x = [pvar(i, n) for i in sidx]
    out = [dict(c) for c in x]
    term = x
    for j in range(1, order + 1):
        extra = drop * (order - j)
        term = [_lie(t, comps, sidx, tr, extra) for t in term]
        scale = (1.0 / factorial(j)) if delta_sym is not None else float(delta) ** j / factorial(j)
        for i in range(len(out)):
            add = pscale(term[i], scale)
            if delta_sym is not None:
                add = pmul(add, _delta_pow(poly, delta_sym, j), None)
            out[i] = padd(out[i], add)
    out = [ptruncate(c, tr) for c in out]
    info = field.info + (("lie_map", {"order": order, "degree": degree}),)
    return PolyMap(poly.variables, tuple(out), field.origin, _offset(field, state), info)


def _with_delta(field: PolyMap, delta):
    comps = [dict(c) for c in field.components]
    if delta is None or not isinstance(delta, sp.Symbol):
        if delta is None:
            raise SettingsError("`delta` must be a number or a Symbol, got None.")
        return field, comps, None
    vars_ = field.variables + (delta,)
    comps = [{k + (0,): v for k, v in c.items()} for c in comps]
    return PolyMap(vars_, tuple(comps), field.origin), comps, delta


def _delta_pow(poly: PolyMap, delta_sym, j: int) -> dict:
    e = [0] * len(poly.variables)
    e[poly.variables.index(delta_sym)] = j
    return {tuple(e): 1.0}


def _offset(field: PolyMap, state) -> tuple:
    pts = {orig: pt for _, orig, pt in field.origin}
    devs = {dev: pt for dev, _, pt in field.origin}
    return tuple(pts.get(s, devs.get(s, 0.0)) for s in state)


def _degree_drop(comps, sidx, tr: Trunc) -> int:
    """How much one Lie derivative can lower the degree in the truncated variables."""
    drop = 0
    for i, f in zip(sidx, comps, strict=False):
        m = pmindeg(f, tr)
        if m is not None:
            drop = max(drop, (1 if tr.mask[i] else 0) - m)
    return drop


def _lie(g: dict, comps, sidx, tr: Trunc, extra: int) -> dict:
    out: dict = {}
    for i, f in zip(sidx, comps, strict=False):
        if f:
            d = pdiff(g, i)
            if d:
                out = padd(out, pmul(d, f, tr, extra))
    return out


@dataclass(frozen=True, eq=False)
class Horizon:
    """Predictions ``q(k+i)``, ``i = 1..n_p``, as polynomials in ``(q(k), U)``.

    Attributes
    ----------
    steps : tuple of PolyMap
        ``steps[i-1]`` is ``q(k+i)`` (in the deviation coordinates of the step map).
    state : tuple of Symbol
        Generators standing for ``q(k)``.
    controls : tuple of tuple of Symbol
        ``controls[i]`` are the symbols of ``u(k+i)``; ``U`` is their concatenation.
    """

    steps: tuple
    state: tuple
    controls: tuple

    @property
    def U(self) -> tuple:
        """The stacked decision variables ``(u(k), ..., u(k+n_p-1))``."""
        return tuple(s for c in self.controls for s in c)

    @property
    def stacked(self) -> PolyMap:
        """All predicted states stacked into one PolyMap (``6 n_p`` components)."""
        comps = tuple(c for s in self.steps for c in s.components)
        offset = tuple(o for s in self.steps for o in s.offset) if self.steps[0].offset else ()
        return PolyMap(self.steps[0].variables, comps, self.steps[0].origin, offset)


def compose_maps(step: PolyMap, state, controls, n_steps: int, *, truncate_in=None,
                 degree: int | None = None, state_degree: int | None = None) -> Horizon:
    """Compose a polynomial step map over a horizon, truncating after each step.

    ``q(k+i+1) = F(q(k+i), u(k+i))`` with ``q(k+i)`` a polynomial in ``q(k)`` and
    ``U``; products are truncated to total degree ``degree`` in ``truncate_in``
    (e.g. the controls only: degree in ``U`` never drops under composition, so the
    truncation is exact).

    Parameters
    ----------
    step : PolyMap
        ``F`` in the generators ``state + controls`` (+ others, carried along).
    state, controls : sequences of Symbol
        Generators of ``step`` standing for ``q`` and ``u``.
    n_steps : int
        Horizon ``n_p >= 1``.
    truncate_in : sequence of Symbol, optional
        Among ``state``, ``controls``: variables counted by the truncation degree
        (a control symbol stands for all its copies ``u(k+i)``).
    degree : int, optional
        Total degree ``D >= 0``.
    state_degree : int, optional
        A second bound: total degree in the initial state ``q(k)`` (the coefficients of
        the ``U``-monomials are then polynomials of degree <= ``state_degree`` in
        ``q(k)``).  Products are exact under both truncations (degrees add), so the
        result is the truncation of the exact composition.

    Raises
    ------
    SettingsError
        If ``n_steps < 1``, ``degree < 0`` or a symbol is not a generator of ``step``.
    """
    n_steps = check_order(n_steps, "n_steps")
    if degree is not None:
        degree = check_degree(degree)
    if state_degree is not None:
        state_degree = check_degree(state_degree, "state_degree")
    state = check_symbols(state, "state", allow_empty=False)
    controls = check_symbols(controls, "controls", allow_empty=False)
    sidx = [step.index(s) for s in state]
    cidx = [step.index(u) for u in controls]
    others = [i for i in range(len(step.variables)) if i not in sidx + cidx]
    copies = tuple(sub_instant_symbols(controls, i) for i in range(n_steps))
    gens = tuple(step.variables[i] for i in sidx) + tuple(s for c in copies for s in c)
    gens += tuple(step.variables[i] for i in others)
    marked = set() if truncate_in is None else {step.index(v) for v in check_symbols(
        truncate_in, "truncate_in")}
    mask = [i in marked for i in sidx] + [i in marked for _ in copies for i in cidx]
    mask += [i in marked for i in others]
    smask = tuple([True] * len(sidx) + [False] * (len(gens) - len(sidx)))
    tr = Trunc(tuple(mask) if truncate_in is not None else (True,) * len(gens), degree,
               smask if state_degree is not None else (), state_degree)
    n, ns, nc = len(gens), len(state), len(controls)
    q = [pvar(i, n) for i in range(ns)]
    extra = {i: pvar(ns + nc * n_steps + k, n) for k, i in enumerate(others)}
    steps = []
    for s in range(n_steps):
        args: list = [None] * len(step.variables)
        for k, i in enumerate(sidx):
            args[i] = q[k]
        for k, i in enumerate(cidx):
            args[i] = pvar(ns + nc * s + k, n)
        for i, p in extra.items():
            args[i] = p
        cache: dict = {}
        q = [ptruncate(pcompose(c, args, tr, n, cache), tr) for c in step.components]
        origin = tuple(o for o in step.origin if o[0] in gens)
        steps.append(PolyMap(gens, tuple(q), origin, step.offset,
                             (("horizon_step", s + 1), ("degree", degree),
                              ("state_degree", state_degree))))
    return Horizon(tuple(steps), tuple(gens[:ns]), copies)

"""Multi-rate maps of order 2 (paper eq. mr_sd_model) and the MR design model.

The MR design model ``q(k+1) = q + (delta/2) (f^delta(q, xi1, xi2) + g^delta U)`` is
the first-order expansion of two Euler sub-steps (NOTES.md item 5):
``q' = q + (d/2)(f(q, xi1) + B u1)``,
``q(k+1) = q' + (d/2)(f(q', xi2) + B u2)`` with
``f(q', xi2) ~ f(q, xi2) + J(q, xi2) (d/2)(f(q, xi1) + B u1)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from polyopt.errors import SettingsError

from ._checks import check_column, check_disjoint, check_free_symbols, check_order, check_symbols
from ._lie import DELTA, single_rate_map
from ._maps import SampledMap

__all__ = ["sub_instant_symbols", "multirate_map", "MRDesignModel", "mr_design_model"]


def sub_instant_symbols(symbols, i: int) -> tuple:
    """Copies ``s^(i)`` of symbols for sub-instant ``i`` (keeps the assumptions)."""
    return tuple(sp.Symbol(f"{s.name}^({i})", **s.assumptions0) for s in symbols)


def multirate_map(field, state, controls, params=(), *, order: int,
                  delta: sp.Symbol | None = None, time: sp.Symbol | None = None) -> SampledMap:
    """The multi-rate map of order 2: two single-rate maps over ``delta/2``.

    ``F_2^delta(q, xi1, xi2, U) = F^{delta/2}(., xi2, u2) o F^{delta/2}(q, xi1, u1)``
    (paper eq. mr_sd_model), with ``U = (u1, u2)`` and ``xi`` at both sub-instants
    (the paper holds one xi; pass the same values twice for that reading).

    Parameters
    ----------
    field, state, controls, params, order, delta, time
        As for :func:`single_rate_map`; each sub-step is a Lie series of ``order``.
        With ``time``, the second sub-step starts at ``t + delta/2``.

    Returns
    -------
    SampledMap
        kind "multi-rate", groups ``q``, [``t``], [``xi1``, ``xi2``], ``U`` (2m).
    """
    order = check_order(order)
    controls = check_symbols(controls, "controls", allow_empty=False)
    params = check_symbols(params, "params")
    delta = DELTA if delta is None else delta
    sr = single_rate_map(field, state, controls, params, order=order, delta=delta, time=time)
    h = delta / 2
    base = sr.expr.xreplace({delta: h})
    q = sr.state
    u1, u2 = sub_instant_symbols(controls, 1), sub_instant_symbols(controls, 2)
    x1, x2 = sub_instant_symbols(params, 1), sub_instant_symbols(params, 2)
    first = base.xreplace({**dict(zip(controls, u1, strict=False)), **dict(zip(params, x1, strict=False))})
    # q(k+1/2) is bound to symbols: the composition stays two small expressions
    mid = tuple(sp.Symbol(f"{s.name}^(1/2)", **s.assumptions0) for s in q)
    sub2 = {**dict(zip(controls, u2, strict=False)), **dict(zip(params, x2, strict=False)), **dict(zip(q, mid, strict=False))}
    if time is not None:
        sub2[time] = time + h
    second = base.xreplace(sub2)
    bindings = tuple(zip(mid, first, strict=False))
    groups = [("q", q)]
    if time is not None:
        groups.append(("t", (time,)))
    if params:
        groups += [("xi1", x1), ("xi2", x2)]
    groups.append(("U", u1 + u2))
    info = (("sub_steps", 2), ("sub_step_order", order))
    return SampledMap("multi-rate", second, tuple(groups), delta, order, (), info, bindings)


@dataclass(frozen=True, eq=False)
class MRDesignModel:
    """The approximate MR design model ``q + (delta/2)(f^delta + g^delta U)``.

    Attributes
    ----------
    f_delta : Matrix (n, 1)
        ``f(q, xi1) + f(q, xi2) + (delta/2) J(q, xi2) f(q, xi1)``.
    g_delta : Matrix (n, 2m)
        ``[(I + (delta/2) J(q, xi2)) B, B]``.
    det : Expr or None
        ``det g^delta`` when ``g^delta`` is square (``(delta/2)^3`` for the RTBP).
    rank : int
        Generic rank of ``g^delta`` (full rank means invertible when square).
    map : SampledMap
        kind "mr-design", groups ``q``, [``xi1``, ``xi2``], ``U``.
    """

    f_delta: sp.Matrix
    g_delta: sp.Matrix
    det: sp.Expr | None
    rank: int
    map: SampledMap

    def __post_init__(self) -> None:
        n = self.f_delta.shape[0]
        if self.g_delta.shape[0] != n:
            raise SettingsError(
                f"`g_delta` must have {n} rows to match `f_delta`, got {self.g_delta.shape}."
            )

    @property
    def invertible(self) -> bool:
        """True if ``g^delta`` is square with a determinant that is not identically zero."""
        return self.det is not None and self.rank == self.g_delta.shape[0]


def mr_design_model(f, B, state, controls, params=(), *,
                    delta: sp.Symbol | None = None) -> MRDesignModel:
    """The MR design model ``f^delta``, ``g^delta`` (paper Sec. III.B; NOTES.md item 5).

    Parameters
    ----------
    f : Matrix (n, 1)
        The drift ``f(q, xi)`` (without the control term).
    B : Matrix (n, m)
        Constant input matrix.
    state, controls, params : sequences of Symbol
        ``q``, ``u`` (m) and ``xi`` (copied to the two sub-instants).
    delta : Symbol, optional
        Sampling-period symbol (default :data:`DELTA`).

    Raises
    ------
    SettingsError
        If ``B`` depends on a symbol, the shapes disagree, or ``g^delta`` is singular.
    """
    state = check_symbols(state, "state", allow_empty=False)
    controls = check_symbols(controls, "controls", allow_empty=False)
    params = check_symbols(params, "params")
    delta = DELTA if delta is None else delta
    check_disjoint(state=state, controls=controls, params=params, delta=(delta,))
    n, m = len(state), len(controls)
    f = check_column(f, "f", n)
    check_free_symbols(f, state + params, "f", "`state` or `params`")
    B = sp.Matrix(B)
    if B.shape != (n, m):
        raise SettingsError(f"`B` must have shape ({n}, {m}), got {B.shape}.")
    if B.free_symbols:
        raise SettingsError(f"`B` must be constant, got symbols {sorted(map(str, B.free_symbols))}.")
    h = delta / 2
    x1, x2 = sub_instant_symbols(params, 1), sub_instant_symbols(params, 2)
    f1 = f.xreplace(dict(zip(params, x1, strict=False)))
    f2 = f.xreplace(dict(zip(params, x2, strict=False)))
    J2 = f2.jacobian(sp.Matrix(state))
    f_delta = f1 + f2 + h * (J2 * f1)
    g_delta = ((sp.eye(n) + h * J2) * B).row_join(B)
    det, rank = _det_and_rank(g_delta, delta)
    if det is not None and det == 0:
        raise SettingsError("`g^delta` of the MR design model is singular (det = 0).")
    U = sub_instant_symbols(controls, 1) + sub_instant_symbols(controls, 2)
    expr = sp.Matrix(state) + h * (f_delta + g_delta * sp.Matrix(U))
    groups = [("q", state)] + ([("xi1", x1), ("xi2", x2)] if params else []) + [("U", U)]
    mp = SampledMap("mr-design", expr, tuple(groups), delta, None, (),
                    (("model", "first-order expansion of two Euler sub-steps"),))
    return MRDesignModel(f_delta, g_delta, det, rank, mp)


def _det_and_rank(g: sp.Matrix, delta: sp.Symbol):
    """Determinant and generic rank of ``g`` through a structural abstraction.

    Every entry that depends on a symbol other than ``delta`` is replaced by a fresh
    symbol: if the determinant of that abstraction only depends on ``delta``, it holds
    for every state and parameter (this is how ``det = (delta/2)^3`` is shown).
    """
    fresh = {}
    abstract = sp.zeros(*g.shape)
    for (i, j), e in zip([(i, j) for i in range(g.shape[0]) for j in range(g.shape[1])], g, strict=False):
        if e.free_symbols - {delta}:
            fresh[(i, j)] = sp.Dummy(f"g{i}{j}")
            abstract[i, j] = fresh[(i, j)]
        else:
            abstract[i, j] = e
    rank = abstract.rank()
    if g.shape[0] != g.shape[1]:
        return None, rank
    det = sp.factor(sp.expand(abstract.det(method="berkowitz")))
    if det.free_symbols - {delta}:
        back = {fresh[k]: g[k] for k in fresh}
        det = det.xreplace(back)
    return det, rank

"""Sparse multivariate polynomials with truncation (pure Python, used under SymPy).

A polynomial is a ``dict`` from exponent tuples to coefficients; coefficients are
Python floats, or SymPy expressions when some parameters are kept symbolic.  The
truncation rule ``Trunc(mask, degree)`` drops every monomial whose total degree in
the masked variables exceeds ``degree``; products are truncated as they are formed.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import sympy as sp

__all__ = ["Trunc", "padd", "pscale", "pmul", "ppow", "pdiff", "pconst", "pvar",
           "ptruncate", "pmindeg", "pconstant_term", "pseries_compose", "to_coeff",
           "pcompose"]


@dataclass(frozen=True)
class Trunc:
    """Truncate to total degree ``degree`` in the variables flagged by ``mask``.

    An optional second rule (``mask2``, ``degree2``) bounds another group of
    variables at the same time (e.g. degree D in the controls and Dq in the state).
    """

    mask: tuple
    degree: int | None
    mask2: tuple = ()
    degree2: int | None = None

    def deg(self, exps: tuple) -> int:
        return sum(e for e, m in zip(exps, self.mask, strict=False) if m)

    def deg2(self, exps: tuple) -> int:
        return sum(e for e, m in zip(exps, self.mask2, strict=False) if m)

    def keep(self, exps: tuple, extra: int = 0) -> bool:
        if self.degree2 is not None and self.deg2(exps) > self.degree2:
            return False
        return self.degree is None or self.deg(exps) <= self.degree + extra


def to_coeff(c):
    """A float when ``c`` is a number, else the SymPy expression."""
    if isinstance(c, (int, float)):
        return float(c)
    c = sp.sympify(c)
    if c.is_number:
        return float(c)
    return c


def _nonzero(c) -> bool:
    return c != 0


def pconst(c, n: int) -> dict:
    c = to_coeff(c)
    return {(0,) * n: c} if _nonzero(c) else {}


def pvar(i: int, n: int, offset=0.0) -> dict:
    e = [0] * n
    e[i] = 1
    out = {tuple(e): 1.0}
    offset = to_coeff(offset)
    if _nonzero(offset):
        out[(0,) * n] = offset
    return out


def padd(a: dict, b: dict, scale_b=1.0) -> dict:
    out = dict(a)
    for k, v in b.items():
        c = out.get(k, 0.0) + scale_b * v
        if _nonzero(c):
            out[k] = c
        else:
            out.pop(k, None)
    return out


def pscale(a: dict, s) -> dict:
    if not _nonzero(s):
        return {}
    return {k: v * s for k, v in a.items()}


def ptruncate(a: dict, tr: Trunc | None, extra: int = 0) -> dict:
    if tr is None or (tr.degree is None and tr.degree2 is None):
        return a
    return {k: v for k, v in a.items() if tr.keep(k, extra)}


def pmul(a: dict, b: dict, tr: Trunc | None = None, extra: int = 0) -> dict:
    """Product of two polynomials, truncated as it is formed."""
    if len(a) > len(b):
        a, b = b, a
    out: dict = {}
    limited = tr is not None and (tr.degree is not None or tr.degree2 is not None)
    if limited:
        big = 1 << 60
        lim = big if tr.degree is None else tr.degree + extra
        lim2 = big if tr.degree2 is None else tr.degree2
        d2 = tr.deg2 if tr.degree2 is not None else (lambda k: 0)
        bd = [(kb, vb, tr.deg(kb), d2(kb)) for kb, vb in b.items()]
    for ka, va in a.items():
        if limited:
            da, da2 = tr.deg(ka), d2(ka)
            if da > lim or da2 > lim2:
                continue
            for kb, vb, db, db2 in bd:
                if da + db <= lim and da2 + db2 <= lim2:
                    k = tuple(x + y for x, y in zip(ka, kb, strict=False))
                    out[k] = out.get(k, 0.0) + va * vb
        else:
            for kb, vb in b.items():
                k = tuple(x + y for x, y in zip(ka, kb, strict=False))
                out[k] = out.get(k, 0.0) + va * vb
    return {k: v for k, v in out.items() if _nonzero(v)}


def ppow(a: dict, n: int, tr: Trunc | None = None, extra: int = 0) -> dict:
    """``a**n`` for an integer ``n >= 0`` by repeated squaring."""
    nvars = len(next(iter(a))) if a else 0
    result = pconst(1.0, nvars) if a else ({} if n else {})
    base = a
    while n:
        if n & 1:
            result = pmul(result, base, tr, extra)
        n >>= 1
        if n:
            base = pmul(base, base, tr, extra)
    return result


def pdiff(a: dict, i: int) -> dict:
    out = {}
    for k, v in a.items():
        if k[i]:
            kk = list(k)
            kk[i] -= 1
            out[tuple(kk)] = v * k[i]
    return out


def pmindeg(a: dict, tr: Trunc) -> int | None:
    """Lowest total degree in the masked variables (None for the zero polynomial)."""
    return min((tr.deg(k) for k in a), default=None)


def pconstant_term(a: dict, tr: Trunc) -> tuple[object, dict]:
    """Split ``a`` into its part of degree 0 in the masked variables and the rest."""
    c0 = {k: v for k, v in a.items() if tr.deg(k) == 0}
    rest = {k: v for k, v in a.items() if tr.deg(k) > 0}
    return c0, rest


def pseries_compose(coeffs: list, x: dict, tr: Trunc, nvars: int) -> dict:
    """``sum_k coeffs[k] x**k`` for ``x`` with no degree-0 part (Horner, truncated)."""
    out: dict = {}
    for c in reversed(coeffs):
        out = pmul(out, x, tr) if out else {}
        out = padd(out, pconst(c, nvars))
    return out


def pcompose(poly: dict, args: list, tr: Trunc | None, nvars: int, cache: dict | None = None) -> dict:
    """Evaluate ``poly`` (in ``len(args)`` variables) at polynomial arguments.

    Monomials are built from cached partial products, so monomials sharing a
    prefix share work; ``cache`` may be shared between calls with the same ``args``.
    """
    cache = {} if cache is None else cache
    out: dict = {}
    for exps, c in poly.items():
        mono = _monomial(exps, args, tr, nvars, cache)
        out = padd(out, mono, c)
    return out


def _monomial(exps: tuple, args: list, tr, nvars: int, cache: dict) -> dict:
    if exps in cache:
        return cache[exps]
    last = max((i for i, e in enumerate(exps) if e), default=None)
    if last is None:
        res = pconst(1.0, nvars)
    else:
        prev = list(exps)
        prev[last] -= 1
        res = pmul(_monomial(tuple(prev), args, tr, nvars, cache), args[last], tr)
    cache[exps] = res
    return res


def binomial_coeffs(alpha, degree: int) -> list:
    """``binom(alpha, k)`` for ``k = 0..degree`` (alpha any number)."""
    out = [1.0]
    for k in range(1, degree + 1):
        out.append(out[-1] * (alpha - (k - 1)) / k)
    return out


def exp_coeffs(degree: int) -> list:
    return [1.0 / factorial(k) for k in range(degree + 1)]

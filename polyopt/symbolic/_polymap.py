"""``PolyMap``: a column of sparse multivariate polynomials (truncated maps and fields)."""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from polyopt.errors import SettingsError

from ._checks import check_degree, check_symbols
from ._sparse import Trunc, ptruncate

__all__ = ["PolyMap"]


@dataclass(frozen=True, eq=False)
class PolyMap:
    """A column of polynomials in ``variables`` with float (or SymPy) coefficients.

    Parameters
    ----------
    variables : tuple of Symbol
        The generators, in exponent order.
    components : tuple of dict
        One ``{exponents: coefficient}`` dict per component; ``exponents`` is a tuple
        of ``len(variables)`` non-negative integers.
    origin : tuple of (Symbol, Symbol, float)
        ``(deviation, original, point)`` for each shifted generator: the original
        coordinate is ``point + deviation`` (e.g. ``x = L2 + dx``).
    offset : tuple of float
        Constant added to each component when written in original coordinates (the
        expansion point of a map written in deviations, ``q(k+1) = q* + dq(k+1)``).
    info : tuple of (str, object)
        Provenance.

    Raises
    ------
    SettingsError
        If an exponent tuple has the wrong length or ``offset`` the wrong size.
    """

    variables: tuple
    components: tuple
    origin: tuple = ()
    offset: tuple = ()
    info: tuple = field(default=(), compare=False)

    def __post_init__(self) -> None:
        check_symbols(self.variables, "variables")
        n = len(self.variables)
        for i, comp in enumerate(self.components):
            if not isinstance(comp, dict):
                raise SettingsError(f"`components[{i}]` must be a dict, got {type(comp).__name__}.")
            for k in comp:
                if len(k) != n:
                    raise SettingsError(
                        f"`components[{i}]` has an exponent tuple of length {len(k)}; expected "
                        f"{n} to match `variables`."
                    )
        if self.offset and len(self.offset) != len(self.components):
            raise SettingsError(
                f"`offset` must have {len(self.components)} entries, got {len(self.offset)}."
            )

    # -- statistics ---------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.components)

    @property
    def n_terms(self) -> tuple:
        """Number of monomials of each component."""
        return tuple(len(c) for c in self.components)

    def index(self, var: sp.Symbol) -> int:
        """Position of a generator (a deviation symbol or its original coordinate)."""
        for dev, orig, _ in self.origin:
            if var == orig:
                var = dev
        if var not in self.variables:
            raise SettingsError(
                f"variable {var} is not a generator of this polynomial map; generators are "
                f"{[str(v) for v in self.variables]}."
            )
        return self.variables.index(var)

    def degree(self, var: sp.Symbol) -> tuple:
        """Degree of each component in one variable (-1 for a zero component)."""
        i = self.index(var)
        return tuple(max((k[i] for k in c), default=-1) for c in self.components)

    def total_degree(self, variables=None) -> tuple:
        """Total degree of each component in ``variables`` (default: all generators)."""
        mask = self._mask(variables)
        return tuple(max((sum(e for e, m in zip(k, mask, strict=False) if m) for k in c), default=-1)
                     for c in self.components)

    def _mask(self, variables) -> tuple:
        if variables is None:
            return (True,) * len(self.variables)
        idx = {self.index(v) for v in check_symbols(variables, "variables")}
        return tuple(i in idx for i in range(len(self.variables)))

    # -- transformations ----------------------------------------------------------
    def truncate(self, variables, degree: int) -> PolyMap:
        """Drop the monomials of total degree > ``degree`` in ``variables``.

        Raises
        ------
        SettingsError
            If ``degree < 0`` or a variable is not a generator.
        """
        degree = check_degree(degree)
        tr = Trunc(self._mask(variables), degree)
        comps = tuple(ptruncate(c, tr) for c in self.components)
        info = self.info + (("truncated", ([str(v) for v in variables], degree)),)
        return PolyMap(self.variables, comps, self.origin, self.offset, info)

    def as_matrix(self, *, original: bool = False) -> sp.Matrix:
        """The components as a SymPy column.

        Parameters
        ----------
        original : bool
            Write the shifted generators as ``original - point`` and add ``offset``,
            giving an expression in the original coordinates.
        """
        rows = []
        for i, comp in enumerate(self.components):
            e = sp.Add(*[_coeff_expr(c) * sp.Mul(*[v**k for v, k in zip(self.variables, ex, strict=False) if k])
                         for ex, c in sorted(comp.items(), key=lambda kv: (sum(kv[0]), kv[0]))])
            if original and self.offset:
                e = e + sp.Float(self.offset[i])
            rows.append(e)
        m = sp.Matrix(rows)
        if original and self.origin:
            m = m.xreplace({dev: orig - sp.Float(pt) for dev, orig, pt in self.origin})
        return m

    def exponents(self) -> tuple:
        """The sorted union of exponent tuples over all components."""
        keys = set()
        for c in self.components:
            keys.update(c)
        return tuple(sorted(keys, key=lambda k: (sum(k), k)))

    def coefficient_symbols(self) -> set:
        """Free symbols of non-numeric coefficients (kept parameters)."""
        out: set = set()
        for c in self.components:
            for v in c.values():
                if isinstance(v, sp.Basic):
                    out |= v.free_symbols
        return out


def _coeff_expr(c):
    return sp.Float(c) if isinstance(c, float) else c

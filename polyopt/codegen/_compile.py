"""Compile SymPy expressions into vectorised NumPy callables.

This is the only layer that sees both SymPy and NumPy (``../shared/DESIGN.md``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

__all__ = ["CompiledFunction", "compile_function"]


def _flatten_exprs(exprs) -> tuple[list[sp.Expr], tuple[int, ...]]:
    if isinstance(exprs, sp.MatrixBase):
        shape = tuple(exprs.shape)
        if len(shape) == 2 and shape[1] == 1:
            shape = (shape[0],)  # a column vector is a vector
        return [sp.sympify(e) for e in exprs], shape
    if isinstance(exprs, sp.Basic):
        return [exprs], ()
    flat = [sp.sympify(e) for e in exprs]
    return flat, (len(flat),)


@dataclass(frozen=True, eq=False)
class CompiledFunction:
    """A compiled vector function of grouped arguments.

    Call it with one array per argument group; group ``i`` of size ``n_i`` takes an
    array of shape ``(..., n_i)`` (or a scalar when ``n_i == 1``).  The result has
    shape ``(..., *shape)``; leading batch dimensions broadcast.

    Attributes
    ----------
    name : str
    groups : tuple of tuple of Symbol
        The argument groups, in call order.
    shape : tuple of int
        Shape of one output (``(n,)`` for a vector, ``(m, n)`` for a matrix).
    source : str
        The generated Python source (after common-subexpression elimination).
    """

    name: str
    groups: tuple
    shape: tuple
    source: str
    _fn: Any = field(repr=False)

    def __call__(self, *args):
        if len(args) != len(self.groups):
            raise TypeError(
                f"{self.name} takes {len(self.groups)} argument group(s) "
                f"{[len(g) for g in self.groups]}, got {len(args)}."
            )
        flat = []
        scalar = True
        for a, g in zip(args, self.groups):
            a = np.asarray(a, dtype=float)
            n = len(g)
            if n == 1 and (a.ndim == 0 or a.shape[-1] != 1):
                a = a[..., None]
            if a.shape[-1] != n:
                raise ValueError(
                    f"{self.name}: an argument group of size {n} got an array of shape {a.shape}."
                )
            scalar = scalar and a.ndim == 1
            flat.extend(a[..., i] for i in range(n))
        raw = self._fn(*flat)
        if scalar:
            return np.asarray(raw, dtype=float).reshape(self.shape)
        out = np.broadcast_arrays(*[np.asarray(r, dtype=float) for r in _leaves(raw)])
        return np.stack(out, axis=-1).reshape(out[0].shape + self.shape)


def _leaves(raw):
    if isinstance(raw, (list, tuple)):
        for r in raw:
            yield from _leaves(r)
    else:
        yield raw


def compile_function(exprs, groups: Sequence[Sequence[sp.Symbol]], *, name: str = "f",
                     cse: bool = True) -> CompiledFunction:
    """Compile expressions of grouped symbols into a vectorised NumPy function.

    Parameters
    ----------
    exprs : Matrix, Expr or sequence of Expr
        What to evaluate.
    groups : sequence of sequences of Symbol
        Argument groups in call order, e.g. ``[(t,), q, u]``.
    name : str
        Used in messages.
    cse : bool
        Apply common-subexpression elimination before generating code.

    Raises
    ------
    ValueError
        If an expression has a free symbol that is not in ``groups``.
    """
    flat, shape = _flatten_exprs(exprs)
    groups = tuple(tuple(g) for g in groups)
    symbols = [s for g in groups for s in g]
    known = set(symbols)
    free = set().union(*(e.free_symbols for e in flat)) if flat else set()
    missing = sorted(map(str, free - known))
    if missing:
        raise ValueError(
            f"`exprs` of {name} depend on symbol(s) {missing} that are not in `groups` "
            f"{[[str(s) for s in g] for g in groups]}."
        )
    dummies = [sp.Dummy(f"a{i}") for i in range(len(symbols))]
    sub = dict(zip(symbols, dummies))
    flat_d = [e.xreplace(sub) for e in flat]
    fn = sp.lambdify(dummies, flat_d, modules="numpy", cse=cse, docstring_limit=0)
    import inspect

    try:
        source = inspect.getsource(fn)
    except (OSError, TypeError):  # pragma: no cover - lambdify keeps its source in linecache
        source = ""
    return CompiledFunction(name, groups, shape if shape else (), source, fn)

"""Compile SymPy expressions into vectorised NumPy callables (with Jacobians).

This is the only layer that sees both SymPy and NumPy (``../shared/DESIGN.md``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from polyopt.errors import SettingsError

from ._cache import resolve_cache
from ._emit import emit_program
from ._loader import SCALAR_ERRORS, build_namespace, pack_program, unpack_program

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
    jacobian_groups : tuple of int
        Indices of the groups :meth:`jacobians` differentiates with respect to.
    """

    name: str
    groups: tuple
    shape: tuple
    source: str
    _fn: Any = field(repr=False)
    _jac_fn: Any = field(default=None, repr=False)
    jacobian_groups: tuple = ()
    n_lines: int = 0
    _scalar_fns: Any = field(default=None, repr=False)

    def _flat_args(self, args):
        if len(args) != len(self.groups):
            raise TypeError(
                f"{self.name} takes {len(self.groups)} argument group(s) "
                f"{[len(g) for g in self.groups]}, got {len(args)}."
            )
        flat = []
        scalar = True
        for a, g in zip(args, self.groups, strict=False):
            a = np.asarray(a, dtype=float)
            n = len(g)
            if n == 1 and (a.ndim == 0 or a.shape[-1] != 1):
                a = a[..., None]
            if a.shape[-1] != n:
                raise ValueError(
                    f"{self.name}: an argument group of size {n} got an array of shape {a.shape}."
                )
            if a.ndim == 1:
                flat.extend(a.tolist())  # one point: Python floats (broadcast like scalars)
            else:
                scalar = False
                flat.extend(a[..., i] for i in range(n))
        if not scalar:  # NumPy semantics (inf/nan, not exceptions) for the 1-D groups too
            flat = [np.float64(v) if isinstance(v, float) else v for v in flat]
        return flat, scalar

    def _stack(self, raw, scalar: bool, shape: tuple):
        if scalar:
            return np.asarray(raw, dtype=float).reshape(shape)
        out = np.broadcast_arrays(*[np.asarray(r, dtype=float) for r in raw])
        return np.stack(out, axis=-1).reshape(out[0].shape + shape)

    def _run(self, which: int, numpy_fn, flat, scalar: bool):
        """Evaluate; one point goes through the float variant (``math``) when available."""
        if scalar and self._scalar_fns is not None:
            try:
                raw = self._scalar_fns[which](*flat)
                # a negative base under a fractional power is complex for Python floats
                if not any(type(r) is complex for r in raw):
                    return raw
            except SCALAR_ERRORS:
                pass  # e.g. a division by zero: NumPy gives inf/nan as the batch path does
        if scalar:
            flat = [np.float64(a) for a in flat]
        return numpy_fn(*flat)

    def __call__(self, *args):
        flat, scalar = self._flat_args(args)
        raw = self._run(0, self._fn, flat, scalar)
        if not raw:
            return np.zeros(self.shape)
        return self._stack(raw, scalar, self.shape)

    def value_and_jacobians(self, *args):
        """The value and, for each group in :attr:`jacobian_groups`, its Jacobian.

        Returns
        -------
        value : ndarray (..., *shape)
        jacobians : tuple of ndarray
            ``jacobians[k]`` has shape ``(..., *shape, n_g)`` for group
            ``jacobian_groups[k]`` of size ``n_g``.

        Raises
        ------
        SettingsError
            If the function was compiled without Jacobians.
        """
        if self._jac_fn is None:
            raise SettingsError(
                f"{self.name} was compiled without Jacobians; pass `jacobians=` to compile_function."
            )
        flat, scalar = self._flat_args(args)
        raw = self._run(1, self._jac_fn, flat, scalar)
        n_out = int(np.prod(self.shape, dtype=int)) if self.shape else 1
        sizes = [len(self.groups[g]) for g in self.jacobian_groups]
        n_wrt = sum(sizes)
        value = self._stack(raw[:n_out], scalar, self.shape)
        jac = self._stack(raw[n_out:], scalar, self.shape + (n_wrt,))
        cuts = np.cumsum([0] + sizes)
        return value, tuple(jac[..., a:b] for a, b in zip(cuts[:-1], cuts[1:], strict=False))

    def jacobians(self, *args):
        """Only the Jacobians of :meth:`value_and_jacobians`."""
        return self.value_and_jacobians(*args)[1]


def compile_function(exprs, groups: Sequence[Sequence[sp.Symbol]], *, name: str = "f",
                     cse: bool = True, jacobians: Sequence[int] = (),
                     cache=False) -> CompiledFunction:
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
    jacobians : sequence of int
        Indices of groups to differentiate with respect to; the derivatives come
        from forward mode on the CSE program (exact, not finite differences) and are
        returned by :meth:`CompiledFunction.value_and_jacobians`.
    cache : bool, str, Path or DiskCache
        Store/load the generated code in the disk cache (``False``: no cache;
        ``True``: the default directory, see :func:`cache_dir`).

    Raises
    ------
    ValueError
        If an expression has a free symbol that is not in ``groups``.
    SettingsError
        If a Jacobian group index is out of range.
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
    jac = _check_jacobian_groups(jacobians, groups)
    store = resolve_cache(cache)
    key = None
    if store is not None:
        from polyopt.symbolic import fingerprint

        key = fingerprint({"what": "compile_function", "exprs": flat, "shape": list(shape),
                           "groups": [list(g) for g in groups], "cse": cse,
                           "jacobians": list(jac)})
        hit = store.load(key)
        if hit is not None:
            return function_from_payload(hit, name, groups, shape, jac)
    payload = build_payload(flat, groups, jac, cse=cse)
    if store is not None:
        store.try_store(key, payload)
    return function_from_payload(payload, name, groups, shape, jac)


def _check_jacobian_groups(jacobians, groups) -> tuple:
    out = []
    for g in jacobians:
        if isinstance(g, bool) or not isinstance(g, int) or not 0 <= g < len(groups):
            raise SettingsError(
                f"`jacobians` must hold group indices in [0, {len(groups) - 1}], got {g!r}."
            )
        out.append(g)
    if len(set(out)) != len(out):
        raise SettingsError(f"`jacobians` must not repeat a group, got {list(jacobians)}.")
    return tuple(out)


def build_payload(flat, groups, jac: tuple, *, cse: bool = True, bindings=()) -> dict:
    """Generate and byte-compile the code; a JSON-able payload for the cache."""
    t0 = time.perf_counter()
    inputs = [s for g in groups for s in g]
    wrt = [s for gi in jac for s in groups[gi]]
    prog = emit_program(flat, inputs, wrt, cse=cse, bindings=bindings)
    payload = pack_program(prog.source)
    payload.update(n_out=prog.n_out, n_wrt=prog.n_wrt, n_lines=prog.n_lines,
                   generate_s=time.perf_counter() - t0)
    return payload


def function_from_payload(payload: dict, name: str, groups, shape, jac) -> CompiledFunction:
    """A :class:`CompiledFunction` from a fresh or cached payload."""
    code = unpack_program(payload)
    ns = build_namespace(code, name)
    sc = build_namespace(code, name, scalar=True)
    return CompiledFunction(name, tuple(groups), tuple(shape) if shape else (), payload["source"],
                            ns["value"], ns.get("value_and_jacobian"), tuple(jac),
                            int(payload.get("n_lines", 0)),
                            (sc["value"], sc.get("value_and_jacobian")))

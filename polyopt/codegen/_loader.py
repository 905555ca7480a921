"""Byte-compile generated source and load it back (from memory or the disk cache)."""

from __future__ import annotations

import base64
import marshal
import math
import types

import numpy as np

from polyopt.errors import CacheError

__all__ = ["pack_program", "unpack_program", "build_namespace", "SCALAR_ERRORS"]

#: What the float (``math``) variant may raise where NumPy would return inf/nan; the
#: caller then re-evaluates with NumPy so that both variants give the same answer.
SCALAR_ERRORS = (ValueError, ZeroDivisionError, OverflowError, TypeError)

_MATH_NAMES = {"sqrt": "sqrt", "cos": "cos", "sin": "sin", "tan": "tan", "exp": "exp",
               "log": "log", "arccos": "acos", "arcsin": "asin", "arctan": "atan",
               "arctan2": "atan2", "cosh": "cosh", "sinh": "sinh", "tanh": "tanh",
               "arccosh": "acosh", "arcsinh": "asinh", "arctanh": "atanh", "hypot": "hypot",
               "expm1": "expm1", "log1p": "log1p", "log10": "log10", "log2": "log2",
               "pi": "pi", "e": "e"}


class _MathShim:
    """Stands for ``numpy`` in the float variant: ``math`` functions where they exist."""

    def __getattr__(self, name):
        alias = _MATH_NAMES.get(name)
        return getattr(math, alias) if alias else getattr(np, name)


_MATH = _MathShim()

_FILENAME = "<polyopt-codegen>"


def pack_program(source: str) -> dict:
    """``{"source", "code"}``: the source and its marshalled code object (base64)."""
    code = compile(source, _FILENAME, "exec")
    return {"source": source, "code": base64.b64encode(marshal.dumps(code)).decode("ascii")}


def unpack_program(payload: dict) -> types.CodeType:
    """The code object of a payload.

    Raises
    ------
    CacheError
        If the marshalled code cannot be read (corrupt entry or another Python).
    """
    try:
        code = marshal.loads(base64.b64decode(payload["code"].encode("ascii"), validate=True))
    except (KeyError, ValueError, EOFError, TypeError, AttributeError) as exc:
        raise CacheError(f"generated code cannot be unmarshalled: {exc}") from None
    if not isinstance(code, types.CodeType):
        raise CacheError(f"generated code is a {type(code).__name__}, not a code object.")
    return code


def build_namespace(code: types.CodeType, name: str, *, scalar: bool = False) -> dict:
    """Execute the module code with ``numpy`` bound; returns its namespace.

    With ``scalar=True`` the name ``numpy`` is bound to a shim of ``math`` functions:
    the same code then runs on Python floats, far faster for one point.
    """
    ns: dict = {"numpy": _MATH if scalar else np, "__name__": f"polyopt_codegen_{name}"}
    exec(code, ns)  # noqa: S102 - our own generated code
    if "value" not in ns:
        raise CacheError(f"generated code of {name} defines no `value` function.")
    return ns

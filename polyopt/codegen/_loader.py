"""Byte-compile generated source and load it back (from memory or the disk cache)."""

from __future__ import annotations

import base64
import marshal
import types

import numpy as np

from polyopt.errors import CacheError

__all__ = ["pack_program", "unpack_program", "build_namespace"]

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


def build_namespace(code: types.CodeType, name: str) -> dict:
    """Execute the module code with ``numpy`` bound; returns its namespace."""
    ns: dict = {"numpy": np, "__name__": f"polyopt_codegen_{name}"}
    exec(code, ns)  # noqa: S102 - our own generated code
    if "value" not in ns:
        raise CacheError(f"generated code of {name} defines no `value` function.")
    return ns

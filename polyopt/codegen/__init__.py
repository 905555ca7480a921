"""SymPy to NumPy: compiled, vectorised callables (``../shared/DESIGN.md``, codegen)."""

from ._compile import CompiledFunction as CompiledFunction, compile_function as compile_function

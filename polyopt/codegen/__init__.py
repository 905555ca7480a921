"""SymPy to NumPy: compiled, vectorised callables (``../shared/DESIGN.md``, codegen).

The only layer that sees both SymPy and NumPy.

Functions
    :func:`compile_function` (any expressions; optional Jacobians and disk cache),
    :func:`compile_map` (a derived :class:`~polyopt.symbolic.SampledMap`),
    :func:`compile_spec` (derive on a cache miss only),
    :func:`compile_design_model` (``f^delta``, ``g^delta`` of the MR design model),
    :func:`polynomial_coefficients` (exponent matrix + coefficient function),
    :func:`sampling_zeros` and :func:`lie_discretize` (linear analysis at a point).
Cache
    :class:`DiskCache`, :func:`cache_dir` (``$POLYOPT_CACHE_DIR``).
"""

from ._cache import DiskCache as DiskCache, cache_dir as cache_dir
from ._compile import CompiledFunction as CompiledFunction, compile_function as compile_function
from ._design import CompiledDesignModel as CompiledDesignModel
from ._design import compile_design_model as compile_design_model
from ._linear import (
    SamplingZeros as SamplingZeros,
    euler_frobenius_roots as euler_frobenius_roots,
    lie_discretize as lie_discretize,
    linearize as linearize,
    sampling_zeros as sampling_zeros,
    transmission_zeros as transmission_zeros,
)
from ._maps import CompiledMap as CompiledMap, compile_map as compile_map, compile_spec as compile_spec
from ._poly import PolynomialMap as PolynomialMap, polynomial_coefficients as polynomial_coefficients

"""The circular single-rate Lie map as a prediction map for the MPC layer."""

from __future__ import annotations

import models
from polyopt.codegen import compile_spec
from polyopt.mpc import CallableMap
from polyopt.symbolic import MapSpec

__all__ = ["lie_prediction_map"]


def lie_prediction_map(preset: models.Preset, delta_bar: float, order: int) -> CallableMap:
    """F^delta_bar(q, 0, u) = e^{delta_bar L_{f(.,0) + B u}} q to order ``order`` (eq. Fd).

    Derived once by the symbolic layer and compiled (with dF/dq, dF/du) through the
    codegen disk cache.
    """
    m = models.er3bp_model(preset, eccentric=False, srp=False)
    spec = MapSpec("single-rate", m.circular_field(), m.q, m.u, (), order=order)
    cm = compile_spec(spec, delta=delta_bar, jacobians=("q", "u"), name=f"lie{order}")

    def value_and_jac(q, u):
        F, J = cm.value_and_jacobians(q, u)
        return F, J["q"], J["u"]

    return CallableMap(6, 3, delta_bar, cm, value_and_jac, description=f"Lie series order {order}")

"""Optimal control over a prediction horizon (``../shared/DESIGN.md``, mpc).

One problem type, :class:`TrackingOCP`, and solver routes: the local NLP route
(:func:`solve_nlp`), with the SOS route and real-time iteration alongside.
"""

from ._maps import CallableMap as CallableMap
from ._maps import DiscreteMap as DiscreteMap
from ._maps import RK4Map as RK4Map
from ._nlp import NLP_SOLVERS as NLP_SOLVERS
from ._nlp import NLPSettings as NLPSettings
from ._nlp import residuals_and_jacobian as residuals_and_jacobian
from ._nlp import solve_nlp as solve_nlp
from ._ocp import SOLVER_STATUSES as SOLVER_STATUSES
from ._ocp import OCPSolution as OCPSolution
from ._ocp import TrackingOCP as TrackingOCP

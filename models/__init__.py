"""Concrete systems: the Earth-Moon elliptic RTBP with SRP, its constants and references.

This layer sits at the top of the stack (``../shared/DESIGN.md``): it imports
nothing from :mod:`polyopt`.
"""

from ._constants import (
    EARTH_MOON_DISTANCE_KM as EARTH_MOON_DISTANCE_KM,
    EARTH_RADIUS_KM as EARTH_RADIUS_KM,
    MOON_RADIUS_KM as MOON_RADIUS_KM,
    PRESET_NAMES as PRESET_NAMES,
    Constant as Constant,
    Preset as Preset,
    preset as preset,
)
from ._er3bp import (
    M_MAT as M_MAT,
    N_MAT as N_MAT,
    Er3bpModel as Er3bpModel,
    alpha_beta as alpha_beta,
    er3bp_model as er3bp_model,
    f2_expr as f2_expr,
)
from ._exosystem import (
    Exosystem as Exosystem,
    Reference as Reference,
    eta_of as eta_of,
    exosystem as exosystem,
    exosystem_matrices_symbolic as exosystem_matrices_symbolic,
    fbi_feedforward as fbi_feedforward,
    l2_of as l2_of,
    x_amplitude_factor as x_amplitude_factor,
)
from ._libration import (
    LibrationPoints as LibrationPoints,
    collinear_residual as collinear_residual,
    eta_at as eta_at,
    lagrange_points as lagrange_points,
    linear_frequencies as linear_frequencies,
    linear_model as linear_model,
)
from ._units import (
    hours_to_time_units as hours_to_time_units,
    km_to_length_units as km_to_length_units,
    time_units_to_hours as time_units_to_hours,
)

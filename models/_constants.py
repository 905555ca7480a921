"""Earth-Moon constants and the two presets ("paper" and "physical").

Every number carries its unit and its source.  The numeric core of the toolkit
works in the usual non-dimensional units of the restricted three-body problem
(length = mean Earth-Moon distance, time = 1/n with n the mean motion of the
Moon, mass = m_Earth + m_Moon); :mod:`models._units` converts.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "Constant",
    "EARTH_MOON_DISTANCE_KM",
    "SIDEREAL_MONTH_DAYS",
    "MU_EARTH_MOON",
    "SOLAR_PRESSURE_N_M2",
    "EARTH_RADIUS_KM",
    "MOON_RADIUS_KM",
    "Preset",
    "preset",
    "PRESET_NAMES",
]


@dataclass(frozen=True)
class Constant:
    """A physical constant: value, unit and where it comes from."""

    value: float
    unit: str
    reference: str

    def __float__(self) -> float:
        return float(self.value)


EARTH_MOON_DISTANCE_KM = Constant(384_400.0, "km", "mean Earth-Moon distance (NOTES.md, Constants)")
SIDEREAL_MONTH_DAYS = Constant(27.321661, "day", "sidereal month (NOTES.md, Constants)")
MU_EARTH_MOON = Constant(
    0.012150585, "1", "m_Moon/(m_Earth+m_Moon); reproduces the paper's L2 = 1.155682 (NOTES.md)"
)
SOLAR_PRESSURE_N_M2 = Constant(
    1360.8 / 299_792_458.0 * 1.0, "N/m^2", "solar constant 1360.8 W/m^2 over c (paper Sec. II, g_sc/c)"
)
EARTH_RADIUS_KM = Constant(6371.0, "km", "IUGG mean Earth radius")
MOON_RADIUS_KM = Constant(1737.4, "km", "IAU mean Moon radius")
SUN_LINE_RATE = Constant(0.9252, "1", "zeta, rate of the Sun line in the rotating frame (paper eq. 1)")
ECCENTRICITY = Constant(0.0549, "1", "eccentricity of the lunar orbit (paper Sec. II)")

PRESET_NAMES = ("paper", "physical")


@dataclass(frozen=True)
class Preset:
    """All model and scenario constants of one preset (non-dimensional unless named).

    Parameters
    ----------
    name : str
        "paper" or "physical" (or a user name for a modified copy).
    mu : float
        Mass parameter m2/(m1+m2).
    L2 : float or None
        x of the libration point used as the centre of the linear model and the
        reference.  ``None`` means "the root of the collinear equation for ``mu``".
    eta : float or None
        Coefficient of eq. (5).  ``None`` means "computed from ``mu`` and ``L2``".
    Omega : float
        In-plane and out-of-plane frequency imposed on the reference (eq. 6).
    k : float
        Reference amplitude of eq. (6) (not given in the paper; authors' code: 0.1).
    phi : float
        Reference phase of eq. (6) (paper: 0).
    eccentricity : float
        e of eq. (3).
    ecc_phase : float
        Phase of the eccentricity series of eq. (3) (paper: the same phi, 0).
    zeta : float
        Sun-line rate of D(t).
    srp_amplitude : float
        Amplitude of D(t) in non-dimensional acceleration.
    delta_bar : float
        Default sampling period (time units).
    horizon : float
        Default simulated time T (time units).
    hours_per_time_unit : float
        The "hour" convention used to print periods and the paper-literal EE:
        6.5 in the authors' code, 104.361 in true units.
    time_unit_s, length_unit_km : float
        True units used for delta-v and for conversions.
    area_to_mass_m2_kg, reflectivity : float or None
        For the physical SRP (a = C_r * P_sun * A/m); ``None`` in the paper preset.
    """

    name: str
    mu: float
    L2: float | None
    eta: float | None
    Omega: float
    k: float
    phi: float
    eccentricity: float
    ecc_phase: float
    zeta: float
    srp_amplitude: float
    delta_bar: float
    horizon: float
    hours_per_time_unit: float
    time_unit_s: float
    length_unit_km: float
    area_to_mass_m2_kg: float | None = None
    reflectivity: float | None = None
    notes: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in ("name", "notes"):
                continue
            if v is None:
                if f.name in ("L2", "eta", "area_to_mass_m2_kg", "reflectivity"):
                    continue
                raise ValueError(f"preset field `{f.name}` must be a finite number, got None.")
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise TypeError(
                    f"preset field `{f.name}` must be a number, got {type(v).__name__} {v!r}."
                )
            if not math.isfinite(v):
                raise ValueError(f"preset field `{f.name}` must be finite, got {v!r}.")
        positive = ("mu", "Omega", "delta_bar", "horizon", "hours_per_time_unit",
                    "time_unit_s", "length_unit_km", "zeta")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"preset field `{name}` must be > 0, got {getattr(self, name)!r}.")
        if not 0 < self.mu < 0.5:
            raise ValueError(f"preset field `mu` must lie in (0, 0.5), got {self.mu!r}.")
        if not 0 <= self.eccentricity < 1:
            raise ValueError(
                f"preset field `eccentricity` must lie in [0, 1), got {self.eccentricity!r}."
            )
        if self.srp_amplitude < 0:
            raise ValueError(
                f"preset field `srp_amplitude` must be >= 0, got {self.srp_amplitude!r}."
            )
        if self.L2 is not None and not (1 - self.mu) < self.L2 < 2:
            raise ValueError(
                f"preset field `L2` must lie beyond the Moon, in ({1 - self.mu:.6f}, 2), got {self.L2!r}."
            )

    def replace(self, **overrides: Any) -> Preset:
        """A copy with some values changed; an unknown name is a ``TypeError``."""
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise TypeError(
                f"unknown preset field(s) {unknown}; expected one of {sorted(known - {'notes'})}."
            )
        return dataclasses.replace(self, **overrides)

    @property
    def delta_v_unit_mps(self) -> float:
        """Velocity unit in m/s (length unit over time unit, true units)."""
        return self.length_unit_km * 1e3 / self.time_unit_s

    @property
    def acceleration_unit_mps2(self) -> float:
        """Acceleration unit in m/s^2 (true units)."""
        return self.length_unit_km * 1e3 / self.time_unit_s**2


def _time_unit_s() -> float:
    # 1/n = sidereal month / (2 pi): 375,699 s (NOTES.md, Constants)
    return SIDEREAL_MONTH_DAYS.value * 86_400.0 / (2.0 * math.pi)


def _physical_srp(area_to_mass_m2_kg: float, reflectivity: float) -> float:
    """SRP acceleration in non-dimensional units: C_r * P_sun * A/m over the acceleration unit."""
    a_mps2 = reflectivity * SOLAR_PRESSURE_N_M2.value * area_to_mass_m2_kg
    unit = EARTH_MOON_DISTANCE_KM.value * 1e3 / _time_unit_s() ** 2
    return a_mps2 / unit


def _paper() -> Preset:
    tu = _time_unit_s()
    return Preset(
        name="paper",
        mu=0.012149,          # authors' code (NOTES.md, "The authors' implementation")
        L2=1.1556,            # authors' code: L2 rounded; gives eta = 3.194075
        eta=None,             # computed from mu and L2 -> 3.194075 (paper eq. 5)
        Omega=1.8636,         # paper eq. (6)
        k=0.1,                # authors' code
        phi=0.0,              # paper Sec. II.B
        eccentricity=ECCENTRICITY.value,
        ecc_phase=0.0,
        zeta=SUN_LINE_RATE.value,
        srp_amplitude=1360.8 / 300_000.0,  # authors' code: 4.536e-3, mixed units
        delta_bar=0.1,        # "0.65 h" with the code's 6.5 h per time unit
        horizon=10.0,         # "65 h"
        hours_per_time_unit=6.5,
        time_unit_s=tu,
        length_unit_km=EARTH_MOON_DISTANCE_KM.value,
        notes=(
            "authors' MATLAB code (mebbaid/MRMPCHalo) as read in NOTES.md",
            "one time unit is printed as 6.5 h; SRP amplitude in mixed units",
        ),
    )


def _physical(area_to_mass_m2_kg: float = 0.01, reflectivity: float = 1.0) -> Preset:
    tu = _time_unit_s()
    hours = tu / 3600.0
    return Preset(
        name="physical",
        mu=MU_EARTH_MOON.value,
        L2=None,
        eta=None,
        Omega=1.8636,
        k=0.1,
        phi=0.0,
        eccentricity=ECCENTRICITY.value,
        ecc_phase=0.0,
        zeta=SUN_LINE_RATE.value,
        srp_amplitude=_physical_srp(area_to_mass_m2_kg, reflectivity),
        delta_bar=0.65 / hours,   # 0.65 h in time units = 6.2284e-3
        horizon=65.0 / hours,     # 65 h = 0.62284
        hours_per_time_unit=hours,
        time_unit_s=tu,
        length_unit_km=EARTH_MOON_DISTANCE_KM.value,
        area_to_mass_m2_kg=area_to_mass_m2_kg,
        reflectivity=reflectivity,
        notes=("true units; SRP = C_r * P_sun * A/m",),
    )


def preset(name: str, **overrides: Any) -> Preset:
    """The named preset, with optional overrides.

    For the physical preset, ``area_to_mass_m2_kg`` and ``reflectivity`` also
    recompute ``srp_amplitude`` unless that is given explicitly.

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`PRESET_NAMES`.
    TypeError
        If an override names an unknown field.
    """
    if name == "paper":
        base = _paper()
    elif name == "physical":
        am = overrides.get("area_to_mass_m2_kg", 0.01)
        cr = overrides.get("reflectivity", 1.0)
        base = _physical(am if am is not None else 0.01, cr if cr is not None else 1.0)
    else:
        raise ValueError(f"`preset` must be one of {list(PRESET_NAMES)}, got {name!r}.")
    return base.replace(**overrides) if overrides else base

"""Unit conversions: the only place where dimensional quantities meet the core.

The core works in non-dimensional RTBP units.  "Hours" follow the preset's
``hours_per_time_unit`` convention (6.5 in the authors' code, 104.361 in true
units; NOTES.md item 8).
"""

from __future__ import annotations

from ._constants import Preset

__all__ = ["hours_to_time_units", "time_units_to_hours", "km_to_length_units"]


def hours_to_time_units(hours: float, preset: Preset) -> float:
    """Convert a duration in the preset's hours to time units."""
    return hours / preset.hours_per_time_unit


def time_units_to_hours(t: float, preset: Preset) -> float:
    """Convert a duration in time units to the preset's hours."""
    return t * preset.hours_per_time_unit


def km_to_length_units(r_km: float, preset: Preset) -> float:
    """Convert a distance in km to length units (mean Earth-Moon distance)."""
    return r_km / preset.length_unit_km

"""The plant, the sampled-data closed loop and the KPIs (``../shared/DESIGN.md``, sim)."""

from ._kpi import KPI_NAMES as KPI_NAMES, kpis as kpis, sampled_controls as sampled_controls
from ._loop import (
    STATUSES as STATUSES,
    LoopSettings as LoopSettings,
    SimResult as SimResult,
    simulate as simulate,
)
from ._plant import Body as Body, Impact as Impact, Plant as Plant, PlantSettings as PlantSettings

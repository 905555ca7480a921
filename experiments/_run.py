"""Run one scenario: build plant and controller, close the loop, compute KPIs."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import models
from polyopt.codegen import compile_function
from polyopt.control import ControlContext, build_controller
from polyopt.sim import Body, Plant, SimResult, kpis, simulate

from ._provenance import provenance
from ._scenario import Scenario

__all__ = ["RunResult", "run_scenario", "build_plant", "build_context"]


@dataclass(frozen=True, eq=False)
class RunResult:
    """A scenario, what the closed loop recorded, the KPIs and the provenance."""

    scenario: Scenario
    sim: SimResult
    metrics: dict
    provenance: dict
    build_s: float
    info: dict = field(default_factory=dict)

    @property
    def status(self) -> str:
        return self.sim.status

    @property
    def reason(self) -> str:
        return self.sim.reason

    @property
    def message(self) -> str:
        return self.sim.message

    @property
    def success(self) -> bool:
        return self.sim.success


def build_plant(s: Scenario) -> Plant:
    """The true plant of a scenario: eccentric RTBP (+ SRP if asked), Earth and Moon spheres."""
    m = models.er3bp_model(s.preset, eccentric=s.plant_eccentric, srp=s.srp)
    rhs = compile_function(m.field_t(), [(m.t,), m.q, m.u], name="plant")
    pr = s.preset
    bodies = (
        Body("earth", -pr.mu, models.km_to_length_units(models.EARTH_RADIUS_KM.value, pr)),
        Body("moon", 1 - pr.mu, models.km_to_length_units(models.MOON_RADIUS_KM.value, pr)),
    )
    return Plant(lambda t, q, u: rhs(t, q, u), s.plant, bodies)


def build_context(s: Scenario) -> ControlContext:
    return ControlContext(preset=s.preset, delta_bar=s.delta_bar, u_max=s.u_max)


def run_scenario(s: Scenario, progress: Callable[[int, int], None] | None = None) -> RunResult:
    """Run a validated scenario to the end (or to divergence); never raises for a bad run."""
    t0 = time.perf_counter()
    plant = build_plant(s)
    controller = build_controller(s.controller, build_context(s), s.controller_settings)
    ref = models.Reference(models.exosystem(s.preset))
    build_s = time.perf_counter() - t0
    sim = simulate(plant, controller, s.q0(), s.horizon, ref.state, s.loop, progress=progress)
    metrics = kpis(sim, delta_bar=s.delta_bar, hours_per_time_unit=s.preset.hours_per_time_unit,
                   velocity_unit_mps=s.preset.delta_v_unit_mps)
    return RunResult(s, sim, metrics, provenance(), build_s)

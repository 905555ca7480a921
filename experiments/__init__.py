"""Scenario and campaign configs, the runner and the result store (``../shared/DESIGN.md``)."""

from ._provenance import provenance as provenance
from ._run import (
    RunResult as RunResult,
    build_context as build_context,
    build_plant as build_plant,
    run_scenario as run_scenario,
)
from ._scenario import (
    CONFIG_DIR as CONFIG_DIR,
    InitialState as InitialState,
    Scenario as Scenario,
    apply_overrides as apply_overrides,
    load_scenario as load_scenario,
    parse_set as parse_set,
    scenario_from_mapping as scenario_from_mapping,
)
from ._store import json_safe as json_safe, read_metrics as read_metrics, write_run as write_run

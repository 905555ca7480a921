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
from ._campaign import Campaign as Campaign, campaign_from_mapping as campaign_from_mapping
from ._campaign import load_campaign as load_campaign
from ._campaign_plan import Plan as Plan, PlannedRun as PlannedRun, plan_campaign as plan_campaign
from ._campaign_sample import Distribution as Distribution
from ._campaign_store import StoreStatus as StoreStatus, build_index as build_index
from ._campaign_store import read_index as read_index, store_status as store_status
from ._runner import CampaignReport as CampaignReport, run_campaign as run_campaign
from ._runner import default_store as default_store, pending_runs as pending_runs
from ._runner_executors import execute_run as execute_run, make_executor as make_executor
from ._store import write_failed_run as write_failed_run
from ._summary import CampaignSummary as CampaignSummary, summarize as summarize
from ._summary_plots import plot_summary as plot_summary, write_summary as write_summary

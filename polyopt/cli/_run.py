"""``polyopt run``: one closed-loop scenario, KPIs printed, the run written to the store."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

NAME = "run"
HELP = "Run one scenario config (TOML) in closed loop and print its KPIs."


def add_arguments(p) -> None:
    p.add_argument("config", help="scenario TOML, or a name in experiments/configs (scenario1)")
    p.add_argument("--controller", help="controller name (overrides the config's)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a setting by dotted key, e.g. --set delta_bar=0.2 "
                        "--set controllers.regulation.gain=lqr (repeatable)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--results", default="results/runs",
                   help="folder of the result store (default: results/runs)")
    p.add_argument("--no-save", action="store_true", help="do not write the run folder")
    p.add_argument("--quiet", action="store_true", help="no progress line on stderr")


class _Progress:
    """A progress line on stderr, shown only when a run lasts more than a second."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.t0 = time.perf_counter()

    def __call__(self, k: int, n: int) -> None:
        if self.enabled and time.perf_counter() - self.t0 > 1.0:
            print(f"\r  step {k}/{n} ({100 * k / n:3.0f}%)", end="", file=sys.stderr, flush=True)
            if k == n:
                print(file=sys.stderr)


def run(args) -> int:
    import experiments
    from experiments import json_safe

    scenario = experiments.load_scenario(args.config, args.set, args.controller)
    result = experiments.run_scenario(scenario, progress=_Progress(not args.quiet and not args.json))
    run_dir = None if args.no_save else experiments.write_run(result, Path(args.results))
    doc = {
        "scenario": scenario.name, "controller": scenario.controller,
        "status": result.status, "reason": result.reason, "message": result.message,
        "metrics": result.metrics, "steps": result.sim.steps, "wall_s": result.sim.wall_s,
        "run_dir": str(run_dir) if run_dir else None,
    }
    if args.json:
        print(json.dumps(json_safe(doc)))
        return 0
    print(f"{scenario.name} / {scenario.controller}: {result.status} ({result.message})")
    for k, v in result.metrics.items():
        print(f"  {k:<15} {v:.6g}")
    print(f"  {'steps':<15} {result.sim.steps}")
    print(f"  {'wall_s':<15} {result.sim.wall_s:.3f}")
    if run_dir:
        print(f"  written to {run_dir}")
    return 0

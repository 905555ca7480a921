"""Shared helpers of the campaign tests: tiny configs and a controller that crashes."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

#: 2 controllers x 6 draws of short scenario-1 runs (~0.1 s each)
SMALL = """
name = "small"
base = "scenario1"
seed = 7
samples = {samples}
[set]
horizon = {horizon}
[grid]
controller = {controllers}
[sample]
injection.magnitude = {{ dist = "uniform", low = 0.0, high = 0.05 }}
injection.direction = {{ dist = "sphere" }}
"""


def small_config(tmp_path: Path, samples: int = 6, horizon: float = 1.0,
                 controllers: str = '["regulation", "fl"]', name: str = "small.toml") -> Path:
    p = tmp_path / name
    p.write_text(SMALL.format(samples=samples, horizon=horizon, controllers=controllers))
    return p


@dataclass(frozen=True)
class CrashSettings:
    """``mode``: "raise" (an exception while building) or "exit" (the worker process dies)."""

    mode: str = "raise"


class Crash:
    """A registered-by-the-test controller that never runs."""

    name = "crash"

    def __init__(self, context, settings: CrashSettings | None = None):
        mode = (settings or CrashSettings()).mode
        if mode == "exit":
            os._exit(3)
        raise RuntimeError("crash controller: deliberate failure")


CRASH_ENTRY = ("tests.experiments._campaign_helpers", "CrashSettings", "Crash")

"""The result store: one folder per run, written atomically (temp + rename).

Layout of a run folder ``<root>/<name>-<controller>-<key[:12]>/``:

- ``config.json``      the fully resolved scenario (``Scenario.to_dict``) and its key
- ``metrics.json``     status, reason, message, KPIs, steps, wall time
- ``arrays.npz``       t, q, ref and the applied pieces
- ``infos.json``       the controller's per-step information
- ``provenance.json``  package versions, commit, machine
"""

from __future__ import annotations

import json
import math
import os
import shutil
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from ._run import RunResult

__all__ = ["write_run", "run_dir_name", "read_metrics", "json_safe"]


def json_safe(x: Any) -> Any:
    """Convert numpy values, non-finite floats and tuples into JSON-ready values."""
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, np.ndarray):
        return json_safe(x.tolist())
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return json_safe(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, (str, int, float, bool)) or x is None:
        return x
    return repr(x)


def run_dir_name(result: RunResult) -> str:
    s = result.scenario
    return f"{s.name}-{s.controller}-{s.key()[:12]}"


def _metrics_doc(result: RunResult) -> dict:
    return {
        "status": result.status, "reason": result.reason, "message": result.message,
        "metrics": result.metrics, "steps": result.sim.steps, "wall_s": result.sim.wall_s,
        "build_s": result.build_s, "nfev": result.sim.nfev, "key": result.scenario.key(),
    }


def _write_json(path: Path, doc: Any) -> None:
    path.write_text(json.dumps(json_safe(doc), indent=1, sort_keys=True) + "\n")


def write_run(result: RunResult, root: str | Path) -> Path:
    """Write a run folder atomically under ``root`` and return its path.

    The folder is assembled under a temporary name in ``root`` and renamed into
    place, so a reader (or a killed writer) never sees a half-written run.
    """
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    final = root / run_dir_name(result)
    tmp = root / f".tmp-{uuid.uuid4().hex}"
    tmp.mkdir()
    try:
        sim = result.sim
        np.savez_compressed(
            tmp / "arrays.npz", t=sim.t, q=sim.q, ref=sim.ref, piece_t=sim.piece_t,
            piece_dt=sim.piece_dt, piece_u_cmd=sim.piece_u_cmd, piece_u=sim.piece_u,
            piece_q_end=sim.piece_q_end, piece_step=sim.piece_step,
        )
        _write_json(tmp / "config.json", {"key": result.scenario.key(),
                                          "scenario": result.scenario.to_dict(),
                                          "raw": result.scenario.raw})
        _write_json(tmp / "infos.json", list(sim.infos))
        _write_json(tmp / "provenance.json", result.provenance)
        _write_json(tmp / "metrics.json", _metrics_doc(result))  # last: marks completion
        if final.exists():
            old = root / f".old-{uuid.uuid4().hex}"
            os.replace(final, old)
            os.replace(tmp, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def read_metrics(run_dir: str | Path) -> dict:
    return json.loads((Path(run_dir) / "metrics.json").read_text())

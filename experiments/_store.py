"""The result store: one folder per run, written atomically (temp + rename).

Layout of a run folder ``<root>/<name>-<controller>-<key[:12]>/``:

- ``config.json``      the fully resolved scenario (``Scenario.to_dict``) and its key
- ``metrics.json``     status, reason, message, KPIs, steps, wall time
- ``arrays.npz``       t, q, ref and the applied pieces
- ``infos.json``       the controller's per-step information
- ``provenance.json``  package versions, commit, machine
- ``error.txt``        only for a run that raised (:func:`write_failed_run`): the traceback

``metrics.json`` is written last, so a folder is complete when it holds it
(:func:`is_complete`); a killed writer leaves only ``.tmp-*`` folders behind
(:func:`clean_stale`).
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
from ._scenario import Scenario

__all__ = ["write_run", "run_dir_name", "scenario_dir_name", "read_metrics", "json_safe",
           "write_failed_run", "is_complete", "clean_stale"]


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


def scenario_dir_name(scenario: Scenario) -> str:
    """The run folder name of a scenario: ``<name>-<controller>-<key[:12]>``."""
    return f"{scenario.name}-{scenario.controller}-{scenario.key()[:12]}"


def run_dir_name(result: RunResult) -> str:
    return scenario_dir_name(result.scenario)


def _metrics_doc(result: RunResult) -> dict:
    return {
        "status": result.status, "reason": result.reason, "message": result.message,
        "metrics": result.metrics, "steps": result.sim.steps, "wall_s": result.sim.wall_s,
        "build_s": result.build_s, "nfev": result.sim.nfev, "key": result.scenario.key(),
    }


def _write_json(path: Path, doc: Any) -> None:
    path.write_text(json.dumps(json_safe(doc), indent=1, sort_keys=True) + "\n")


def _commit_dir(tmp: Path, final: Path, root: Path) -> None:
    """Rename a finished temp folder into place (replacing an older copy)."""
    if final.exists():
        old = root / f".old-{uuid.uuid4().hex}"
        os.replace(final, old)
        os.replace(tmp, final)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(tmp, final)


def _new_tmp(root: Path) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    tmp = root / f".tmp-{uuid.uuid4().hex}"
    tmp.mkdir()
    return tmp


def write_run(result: RunResult, root: str | Path) -> Path:
    """Write a run folder atomically under ``root`` and return its path.

    The folder is assembled under a temporary name in ``root`` and renamed into
    place, so a reader (or a killed writer) never sees a half-written run.
    """
    root = Path(root)
    final = root / run_dir_name(result)
    tmp = _new_tmp(root)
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
        _commit_dir(tmp, final, root)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def write_failed_run(scenario: Scenario, root: str | Path, *, reason: str, message: str,
                     traceback: str = "", provenance: dict | None = None) -> Path:
    """Write the folder of a run that raised instead of returning (status "failed").

    Same layout and atomicity as :func:`write_run`, without ``arrays.npz`` and
    ``infos.json``; ``metrics.json`` holds status "failed", the ``reason``
    ("exception", "worker_lost", ...) and the ``message``; ``error.txt`` the traceback.
    """
    root = Path(root)
    final = root / scenario_dir_name(scenario)
    tmp = _new_tmp(root)
    try:
        _write_json(tmp / "config.json", {"key": scenario.key(), "scenario": scenario.to_dict(),
                                          "raw": scenario.raw})
        _write_json(tmp / "provenance.json", provenance or {})
        (tmp / "error.txt").write_text(traceback or message)
        _write_json(tmp / "metrics.json", {
            "status": "failed", "reason": reason, "message": message, "metrics": {},
            "steps": 0, "wall_s": None, "build_s": None, "nfev": 0, "key": scenario.key(),
        })
        _commit_dir(tmp, final, root)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def is_complete(run_dir: str | Path) -> bool:
    """A run is complete when its renamed final folder holds ``metrics.json`` (written last)."""
    return (Path(run_dir) / "metrics.json").is_file()


def clean_stale(root: str | Path) -> int:
    """Remove the ``.tmp-*`` / ``.old-*`` folders a killed writer left in ``root``; their number.

    Only safe while no other process writes into ``root`` (the campaign runner holds a lock).
    """
    root = Path(root)
    if not root.is_dir():
        return 0
    stale = [p for p in root.iterdir() if p.is_dir() and p.name.startswith((".tmp-", ".old-"))]
    for p in stale:
        shutil.rmtree(p, ignore_errors=True)
    return len(stale)


def read_metrics(run_dir: str | Path) -> dict:
    return json.loads((Path(run_dir) / "metrics.json").read_text())

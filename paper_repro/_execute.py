"""Run the reproduction's runs through the experiments executor, resumably."""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path

from experiments import execute_run, make_executor, scenario_from_mapping, write_run
from experiments._store import is_complete, scenario_dir_name, write_failed_run

from ._plan import ReproRun

__all__ = ["execute", "run_dir_for"]


def run_dir_for(store: Path, run: ReproRun) -> Path:
    return store / scenario_dir_name(scenario_from_mapping(run.raw))


class _Bar:
    def __init__(self, total: int, enabled: bool):
        self.total, self.done, self.enabled, self.t0 = total, 0, enabled, time.perf_counter()

    def __call__(self, label: str, status: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        n = 30 * self.done // max(self.total, 1)
        el = time.perf_counter() - self.t0
        print(f"\r[{'#' * n}{'.' * (30 - n)}] {self.done}/{self.total} {el:6.0f}s  "
              f"{label}: {status:<10}", end="\n" if self.done == self.total else "",
              file=sys.stderr, flush=True)


def execute(runs: list[ReproRun], store: Path, *, fresh: bool = False, executor: str = "local",
            scheduler: str | None = None, workers: int | None = None,
            progress: bool = True) -> dict[str, Path]:
    """Run what the store lacks (all with ``fresh``); return label -> run folder.

    Runs are submitted longest first (MPC runs before the classical ones) so that two
    workers stay busy; a run that raises is stored as "failed" and never stops the rest.
    """
    store.mkdir(parents=True, exist_ok=True)
    dirs = {r.label: run_dir_for(store, r) for r in runs}
    if fresh:
        for d in dirs.values():
            shutil.rmtree(d, ignore_errors=True)
    todo = [r for r in runs if not is_complete(dirs[r.label])]
    weight = {"polynmpc": 0, "mr-mpc": 1, "rti-mpc": 2}
    todo.sort(key=lambda r: weight.get(r.controller, 3))
    bar = _Bar(len(todo), progress)
    if not todo:
        return dirs
    ex = make_executor(executor, scheduler=scheduler, workers=workers)
    ex.start()
    try:
        futs = {ex.submit(execute_run, r.raw, scenario_from_mapping(r.raw).key()): r for r in todo}
        pending = set(futs)
        while pending:
            for fut in ex.wait(pending):
                pending.discard(fut)
                r = futs[fut]
                kind, value = ex.outcome(fut)
                status = _store(kind, value, r, store)
                bar(r.label, status)
    finally:
        ex.close()
    return dirs


def _store(kind, value, run: ReproRun, store: Path) -> str:
    s = scenario_from_mapping(run.raw)
    if kind == "value" and value[0] == "result":
        write_run(value[1], store)
        return value[1].status
    rec = value[1] if kind == "value" else {"reason": "worker_lost", "message": str(value)}
    write_failed_run(s, store, reason=rec.get("reason", "exception"),
                     message=rec.get("message", ""), traceback=rec.get("traceback", ""),
                     provenance=rec.get("provenance"))
    return "failed"

"""The claims of Sec. V, checked against our runs, and the KPI convention check."""

from __future__ import annotations

import math

import numpy as np

from ._load import StoredRun
from ._paper import PAPER_TABLES

__all__ = ["check_claims", "convention_check", "keeps_orbit", "ORBIT_TOL"]

#: "keeps the orbit": after the first revolution the error stays below half of k = 0.1
ORBIT_TOL = 0.05
_REV = 2 * math.pi / 1.8636


def keeps_orbit(r: StoredRun) -> bool:
    if not r.ok or "t" not in r.arrays:
        return False
    t, e = r.arrays["t"], r.error_norm()
    late = t >= min(_REV, 0.34 * t[-1])
    return bool(late.any() and e[late].max() < ORBIT_TOL)


def _e(r: StoredRun, key: str = "e_rms") -> float:
    return r.metrics.get(key, math.inf) if r.ok else math.inf


def _best(runs: dict[str, StoredRun], among, key: str) -> str | None:
    cands = {c: _e(runs[c], key) for c in among if c in runs}
    return min(cands, key=cands.get) if cands else None


def _fmt(runs, among, key="e_rms"):
    return ", ".join(f"{c} {_e(runs[c], key):.3g}" if runs[c].ok else f"{c} {runs[c].status}"
                     for c in among if c in runs)


def check_claims(tables: dict[str, dict[str, StoredRun]]) -> list[dict]:
    """Each claim: text, holds (True/False/None when a run is missing), the numbers."""
    paper4 = ("fl", "regulation", "mr-mpc", "polynmpc")
    out = []

    def add(text, holds, numbers):
        out.append({"claim": text, "holds": holds, "numbers": numbers})

    s1 = tables.get("scenario1", {})
    if s1:
        best = _best(s1, paper4, "e_rms")
        add("Scenario 1: regulation has the best e_RMS.", best == "regulation",
            f"e_RMS(T) = ‖e(T)‖/√3: {_fmt(s1, paper4)}; best: {best}")
    s2 = tables.get("scenario2", {})
    if s2:
        fl_fails = "fl" in s2 and not s2["fl"].ok
        best_f = _best(s2, paper4, "e_rms")
        best_t = _best(s2, paper4, "e_rms_time")
        add("Scenario 2: FL fails under the bound.", fl_fails if "fl" in s2 else None,
            f"FL: {s2['fl'].status} ({s2['fl'].reason})" if "fl" in s2 else "no FL run")
        add("Scenario 2: MR MPC tracks best.", best_f == "mr-mpc",
            f"final e_RMS: {_fmt(s2, paper4)} (best {best_f}); time-RMS error: "
            f"{_fmt(s2, paper4, 'e_rms_time')} (best {best_t})")
    s3 = tables.get("scenario3", {})
    if s3:
        for c, label in (("fl", "FL"), ("polynmpc", "PolyNMPC")):
            if c in s3:
                add(f"Scenario 3: {label} fails.", not s3[c].ok,
                    f"{label}: {s3[c].status} ({s3[c].reason}); final ‖e‖ "
                    f"{s3[c].metrics.get('final_error', float('nan')):.3g}")
    s4 = tables.get("scenario4", {})
    if s4 and "mr-mpc" in s4:
        others = {c: keeps_orbit(r) for c, r in s4.items() if c != "mr-mpc"}
        holds = keeps_orbit(s4["mr-mpc"]) and not any(others.values())
        add("Scenario 4: MR MPC keeps the orbit at delta_bar = 1.2 h while the others fail.", holds,
            f"keeps the orbit (error < {ORBIT_TOL} after one revolution): mr-mpc "
            f"{keeps_orbit(s4['mr-mpc'])}; " + ", ".join(f"{c} {v}" for c, v in others.items())
            + "; final errors: " + _fmt(s4, list(s4), "final_error"))
    return out


def convention_check(tables: dict[str, dict[str, StoredRun]]) -> dict[str, dict]:
    """Median |log(ours / paper)| of each KPI convention over the rows both have."""
    conv = {"e_RMS": ("e_rms", "e_rms_paper"), "EE": ("ee_paper_hours", "ee_paper", "ee_l2")}
    out = {}
    for what, keys in conv.items():
        idx = 0 if what == "e_RMS" else 1
        res = {}
        for key in keys:
            logs = []
            for sc, paper in PAPER_TABLES.items():
                for c, vals in paper.items():
                    r = tables.get(sc, {}).get(c)
                    if vals[idx] is None or r is None or not r.ok or key not in r.metrics:
                        continue
                    logs.append(abs(math.log(r.metrics[key] / vals[idx])))
            res[key] = {"median_abs_log_ratio": float(np.median(logs)) if logs else None,
                        "rows": len(logs),
                        "median_factor": float(math.exp(np.median(logs))) if logs else None}
        valid = {k: v for k, v in res.items() if v["median_abs_log_ratio"] is not None}
        out[what] = {"by_convention": res,
                     "best": min(valid, key=lambda k: valid[k]["median_abs_log_ratio"]) if valid else None}
    return out

"""Campaign summaries: success rates and KPI distributions per controller, with plots.

Read from ``index.csv`` only.  A run succeeds when its status is "ok" (ran to
T without a divergence criterion firing, ``polyopt.sim``).  KPI distributions
are over the successful runs: the KPIs of a diverged run cover only the time
before divergence and are not comparable.  ``t_end`` (when the run stopped) is
summarised over all runs; it shows how long the controllers hold on.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from polyopt.sim import KPI_NAMES

__all__ = ["ControllerSummary", "CampaignSummary", "summarize", "sweep_axes", "success_curve"]

_STATS = ("n", "mean", "median", "p10", "p90", "min", "max")
# swept keys already shown through a resolved column of the index
_RESOLVED_BY = {"delta_bar": "delta_bar", "delta_bar_hours": "delta_bar", "horizon": "horizon",
                "horizon_hours": "horizon", "u_max": "u_max", "model.k": "k",
                "srp_amplitude": "srp_amplitude", "model.srp_amplitude": "srp_amplitude",
                "injection.magnitude": "injection", "injection.magnitude_km": "injection"}


def _float(s: str | None) -> float:
    try:
        return float(s) if s not in (None, "") else math.nan
    except ValueError:
        return math.nan


def _stats(values: Sequence[float]) -> dict[str, float]:
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"n": 0}
    p10, med, p90 = np.percentile(v, [10, 50, 90])
    return {"n": int(v.size), "mean": float(v.mean()), "median": float(med), "p10": float(p10),
            "p90": float(p90), "min": float(v.min()), "max": float(v.max())}


@dataclass(frozen=True)
class ControllerSummary:
    """One controller's runs: counts, success rate, KPI statistics (``_STATS`` per KPI)."""

    controller: str
    runs: int
    ok: int
    diverged: int
    failed: int
    success_rate: float
    kpis: dict
    t_end: dict


@dataclass(frozen=True)
class CampaignSummary:
    """Per-controller summaries, in order of first appearance in the index."""

    name: str
    runs: int
    controllers: tuple

    def to_dict(self) -> dict:
        return {"name": self.name, "runs": self.runs,
                "controllers": [asdict(c) for c in self.controllers]}

    def to_json(self) -> str:
        def clean(x):
            if isinstance(x, float) and not math.isfinite(x):
                return str(x)
            if isinstance(x, dict):
                return {k: clean(v) for k, v in x.items()}
            if isinstance(x, list):
                return [clean(v) for v in x]
            return x
        return json.dumps(clean(self.to_dict()), indent=1) + "\n"

    def table(self) -> str:
        """A plain-text table: counts, success rate, medians of the main KPIs."""
        cols = ("e_rms_time", "ee_paper_hours", "delta_v_mps")
        head = f"{'controller':<14}{'runs':>6}{'ok':>6}{'div':>6}{'fail':>6}{'success':>9}"
        head += "".join(f"{'med ' + c:>20}" for c in cols) + f"{'med t_end':>11}"
        lines = [head]
        for c in self.controllers:
            line = (f"{c.controller:<14}{c.runs:>6}{c.ok:>6}{c.diverged:>6}{c.failed:>6}"
                    f"{100 * c.success_rate:>8.1f}%")
            for k in cols:
                med = c.kpis.get(k, {}).get("median")
                line += f"{med:>20.4g}" if med is not None else f"{'-':>20}"
            med = c.t_end.get("median")
            line += f"{med:>11.4g}" if med is not None else f"{'-':>11}"
            lines.append(line)
        return "\n".join(lines)


def _kpi_columns(rows: Sequence[Mapping[str, str]]) -> list[str]:
    cols = list(rows[0]) if rows else []
    return [k for k in KPI_NAMES if k in cols]


def summarize(rows: Sequence[Mapping[str, str]], name: str = "campaign") -> CampaignSummary:
    """Summarise index rows (``read_index``) per controller."""
    by: dict[str, list] = {}
    for row in rows:
        by.setdefault(row["controller"], []).append(row)
    kcols = _kpi_columns(rows)
    out = []
    for ctrl, rs in by.items():
        st = [r["status"] for r in rs]
        ok_rows = [r for r in rs if r["status"] == "ok"]
        kpis = {k: _stats([_float(r[k]) for r in ok_rows]) for k in kcols}
        out.append(ControllerSummary(
            ctrl, len(rs), st.count("ok"), st.count("diverged"),
            len(rs) - st.count("ok") - st.count("diverged"), st.count("ok") / len(rs), kpis,
            _stats([_float(r.get("t_end")) for r in rs])))
    return CampaignSummary(name, len(rows), tuple(out))


def sweep_axes(rows: Sequence[Mapping[str, str]]) -> list[str]:
    """Index columns worth plotting success against: every numeric setting that varies
    in the campaign (delta_bar first, then the other resolved columns, then ``param:*``);
    delta_bar alone when nothing varies."""
    if not rows:
        return []
    cols = list(rows[0])
    resolved = ["delta_bar", "injection", "u_max", "k", "srp_amplitude", "horizon"]
    params = [c for c in cols if c.startswith("param:")
              and c[6:] not in _RESOLVED_BY and c[6:] != "controller"]
    out = []
    for c in resolved + params:
        vals = {v for v in (_float(r[c]) for r in rows) if math.isfinite(v)}
        if len(vals) > 1:
            out.append(c)
    return out or ["delta_bar"]


def success_curve(rows: Sequence[Mapping[str, str]], column: str,
                  bins: int = 8) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Success rate against one column, per controller: ``{ctrl: (x, rate, n)}``.

    With at most ``bins`` distinct values each value is a point; otherwise the
    values are cut into ``bins`` equal-width bins and x is the bin centre.
    """
    x_all = np.array([_float(r[column]) for r in rows])
    finite = np.isfinite(x_all)
    distinct = np.unique(x_all[finite])
    if distinct.size <= bins:
        edges = None
        centres = distinct
    else:
        edges = np.linspace(distinct[0], distinct[-1], bins + 1)
        centres = 0.5 * (edges[1:] + edges[:-1])
    out = {}
    for ctrl in dict.fromkeys(r["controller"] for r in rows):
        sel = np.array([r["controller"] == ctrl for r in rows]) & finite
        ok = np.array([r["status"] == "ok" for r in rows])
        if edges is None:
            idx = np.searchsorted(distinct, x_all[sel])
        else:
            idx = np.clip(np.searchsorted(edges, x_all[sel], side="right") - 1, 0, bins - 1)
        n = np.bincount(idx, minlength=centres.size)
        k = np.bincount(idx, weights=ok[sel].astype(float), minlength=centres.size)
        keep = n > 0
        out[ctrl] = (centres[keep], k[keep] / n[keep], n[keep])
    return out

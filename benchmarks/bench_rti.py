"""RTI MPC: per-sample times (Table 4), phase targets, OSQP cold side by side, RTI vs converged.

Usage: python benchmarks/bench_rti.py [--steps 100] [--compare-steps 100] [--skip-compare]
                                      [--out benchmarks/results/rti.json]

1. Scenarios 1-3 (paper preset) under rti-mpc (MR planner references, Lie map of order 3,
   C route, DAQP) at n_p = 30 and 40, ``--steps`` samples each.  Per sample: the feedback
   QP (DAQP solve at the measurement), the feedback phase, the QP work of the preparation
   (Cholesky, least-distance update, tentative solve), linearisation, condensing, planning
   and the whole step.  "QP time" (the Table 4 figure) is the QP work of one sample:
   preparation QP work + feedback QP, i.e. what qpOASES does with a new Hessian in ACADO's
   RTI.  In the same run every feedback QP is solved again, cold, by OSQP.
2. The numpy (no-compiler) route on scenario 1, n_p = 30, for its per-phase times.
3. Closed-loop cost of RTI against the fully converged NMPC on the same OCP
   (``iteration = "converged"``) on scenarios 1 and 3 at n_p = 30:
   J = sum_k ||q_k - q_ref(t_k)||^2_Q + ||u_k||^2_R over the run, with q_ref the quasi-halo
   reference state and Q, R the OCP's weights.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import time
from pathlib import Path

import numpy as np

import experiments
from experiments import provenance
from polyopt.mpc import OSQPCold, c_compiler

PAPER_US = {"scenario1": 187, "scenario2": 191, "scenario3": 220}


def machine() -> dict:
    info = {"cpu": platform.processor(), "cores": os.cpu_count(), "python": platform.python_version()}
    try:
        with open("/proc/cpuinfo") as fh:
            names = [ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")]
        info["cpu"], info["logical_cpus"] = names[0], len(names)
    except OSError:
        pass
    import daqp  # noqa: F401
    import osqp
    import scipy

    info.update(numpy=np.__version__, scipy=scipy.__version__, osqp=osqp.__version__,
                daqp=_version("daqp"), load_avg=os.getloadavg())
    cc = c_compiler()
    if cc:
        info["cc"] = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return info


def _version(name: str) -> str:
    from importlib.metadata import version

    return version(name)


def _osqp_side_by_side(ctrl, log: list) -> None:
    """Wrap the feedback: the same QP solved cold by OSQP right after DAQP."""
    rti = ctrl.rti
    feedback = rti.feedback

    def both(q):
        data = rti.qp_data()
        fb = feedback(q)
        o = OSQPCold(data["H"].shape[0], 3)
        o.prepare(data["H"], data["g"], data["Mx"], data["lb"], data["ub"])
        status, _, it, _ = o.solve(np.asarray(q, float) - data["s0"])
        if fb.success:
            gap = float(np.abs(o.solution() - rti.qp.solution()).max())
            log.append({"osqp_s": o.last_solve_s, "osqp_status": status, "osqp_iterations": it,
                        "max_abs_diff": gap})
        return fb

    rti.feedback = both


def _stats(v) -> dict:
    v = np.asarray([x for x in v if x is not None and np.isfinite(x)], float)
    if v.size == 0:
        return {}
    us = 1e6 * v
    return {"median_us": float(np.median(us)), "mean_us": float(us.mean()),
            "p95_us": float(np.percentile(us, 95)), "n": int(v.size)}


def timing_run(scenario: str, n_p: int, steps: int, route: str = "auto", osqp: bool = True) -> dict:
    s = experiments.load_scenario(scenario, [f"horizon={steps * 0.1}", f"controllers.rti-mpc.n_p={n_p}",
                                             f"controllers.rti-mpc.route={route!r}".replace("'", '"')],
                                  controller="rti-mpc")
    from polyopt.control import build_controller
    from polyopt.sim import simulate
    import models

    ctrl = build_controller("rti-mpc", experiments.build_context(s), s.controller_settings)
    log: list = []
    if osqp:
        _osqp_side_by_side(ctrl, log)
    ref = models.Reference(models.exosystem(s.preset))
    sim = simulate(experiments.build_plant(s), ctrl, s.q0(), s.horizon, ref.state, s.loop)
    rti = [i for i in sim.infos if i.get("mode") == "rti"]

    def col(key):
        return [i.get(key) for i in rti]

    prep_rti = [i.get("prep_s", np.nan) - i.get("plan_s", 0.0) for i in rti]
    out = {
        "status": sim.status, "steps": sim.steps, "rti_steps": len(rti), "route": ctrl.route,
        "fallbacks": sum(1 for i in sim.infos if i.get("fallback")),
        "feedback_qp": _stats(col("qp_s")), "feedback_phase": _stats(col("feedback_s")),
        "prep_qp": _stats(col("qp_prepare_s")), "linearise": _stats(col("linearise_s")),
        "condense": _stats(col("condense_s")), "plan": _stats(col("plan_s")),
        "prep_rti": _stats(prep_rti),
        "qp_time": _stats([a + b for a, b in zip(col("qp_prepare_s"), col("qp_s"))]),
        "full_step_rti": _stats([a + b for a, b in zip(prep_rti, col("feedback_s"))]),
        "full_step_with_plan": _stats([i["prep_s"] + i["feedback_s"] for i in rti]),
        "controller_call": _stats(col("step_s")),
        "qp_iterations_median": float(np.median(col("iterations"))),
        "qp_iterations_max": int(np.max(col("iterations"))),
        "tentative_iterations_median": float(np.median(col("tentative_iterations"))),
    }
    if log:
        out["osqp_cold"] = _stats([x["osqp_s"] for x in log])
        out["osqp_max_abs_diff"] = float(max(x["max_abs_diff"] for x in log))
        out["osqp_not_optimal"] = sum(1 for x in log if x["osqp_status"] != "optimal")
        out["osqp_over_daqp_median"] = out["osqp_cold"]["median_us"] / out["feedback_qp"]["median_us"]
    return out


def closed_loop_cost(scenario: str, extra: list[str]) -> dict:
    s = experiments.load_scenario(scenario, extra, controller="rti-mpc")
    t0 = time.perf_counter()
    r = experiments.run_scenario(s)
    Q = np.diag(s.controller_settings.q_weight)
    R = np.diag(s.controller_settings.r_weight)
    n = r.sim.steps
    e = r.sim.q[:n] - r.sim.ref[:n]
    u = r.sim.piece_u[:n]
    stage = np.einsum("ij,jk,ik->i", e, Q, e) + np.einsum("ij,jk,ik->i", u, R, u)
    return {"settings": extra, "status": r.status, "steps": n, "J": float(stage.sum()),
            "stage": stage.tolist(), "final_error": r.metrics["final_error"],
            "fallbacks": sum(1 for i in r.sim.infos if i.get("fallback")),
            "modes": {m: sum(1 for i in r.sim.infos if i.get("mode") == m)
                      for m in ("init", "rti", "converged")},
            "wall_s": time.perf_counter() - t0}


COMPARISONS = {
    "scenario1": {"rti": [], "converged": ["controllers.rti-mpc.iteration=converged"]},
    "scenario3": {
        "rti": [], "rti_init4": ["controllers.rti-mpc.init_steps=4"],
        "converged": ["controllers.rti-mpc.iteration=converged"],
        "converged_rti_previous": ["controllers.rti-mpc.iteration=converged",
                                   'controllers.rti-mpc.converged_starts=["rti","previous"]'],
        "converged_previous": ["controllers.rti-mpc.iteration=converged",
                               'controllers.rti-mpc.converged_starts=["previous"]'],
    },
}


def comparison(steps: int) -> dict:
    out = {}
    for sc, runs in COMPARISONS.items():
        res = {name: closed_loop_cost(sc, [f"horizon={steps * 0.1}", *extra])
               for name, extra in runs.items()}
        ref = res["converged"]["J"]
        for name, r in res.items():
            r["rel_diff_vs_converged"] = (r["J"] - ref) / ref
            print(f"{sc} {name:24s} J {r['J']:10.4f}  rel. to converged {r['rel_diff_vs_converged']:+.3e}"
                  f"  fallbacks {r['fallbacks']}  {r['status']}")
        out[sc] = res
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--compare-steps", type=int, default=100)
    ap.add_argument("--skip-compare", action="store_true")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "rti.json"))
    args = ap.parse_args()
    doc = {"machine": machine(), "paper_table4_us": PAPER_US, "table4": {}}
    for n_p in (30, 40):
        for sc in ("scenario1", "scenario2", "scenario3"):
            r = timing_run(sc, n_p, args.steps)
            doc["table4"][f"{sc}/n_p={n_p}"] = r
            print(f"{sc} n_p={n_p}: QP time mean {r['qp_time']['mean_us']:7.1f} p95 "
                  f"{r['qp_time']['p95_us']:7.1f} us | feedback QP median "
                  f"{r['feedback_qp']['median_us']:6.1f} | feedback {r['feedback_phase']['median_us']:6.1f}"
                  f" | full step {r['full_step_rti']['median_us']:6.1f} (with plan "
                  f"{r['full_step_with_plan']['median_us']:7.1f}) | OSQP cold "
                  f"{r['osqp_cold']['median_us']:7.1f} us  [{r['status']}]")
    doc["numpy_route"] = timing_run("scenario1", 30, min(args.steps, 20), route="numpy", osqp=False)
    print(f"numpy route: full step {doc['numpy_route']['full_step_rti']['median_us']:.0f} us")
    if not args.skip_compare:
        doc["closed_loop"] = comparison(args.compare_steps)
    doc["machine"]["load_avg_end"] = os.getloadavg()
    doc["provenance"] = provenance()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()

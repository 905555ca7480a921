"""``polyopt constants``: the constants of a preset."""

from __future__ import annotations

import json

NAME = "constants"
HELP = "Print the Earth-Moon constants of a preset (libration points, eta, frequencies, units)."


def add_arguments(p) -> None:
    p.add_argument("--preset", default="paper", help="preset name: paper (default) or physical")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def constants_table(preset_name: str) -> dict:
    """The CLI's constants contract as a dict (keys fixed by issue 2)."""
    import models

    pr = models.preset(preset_name)
    lp = models.lagrange_points(pr.mu)
    eta = models.eta_of(pr)
    w_in, w_out = models.linear_frequencies(eta)
    return {
        "preset": pr.name,
        "mu": pr.mu,
        "L1": lp.L1,
        "L2": models.l2_of(pr),
        "L2_root": lp.L2,
        "L3": lp.L3,
        "eta": eta,
        "omega_inplane": w_in,
        "omega_outofplane": w_out,
        "time_unit_s": pr.time_unit_s,
        "length_unit_km": pr.length_unit_km,
        "hours_per_time_unit": pr.hours_per_time_unit,
        "srp_amplitude": pr.srp_amplitude,
        "Omega": pr.Omega,
    }


def run(args) -> int:
    table = constants_table(args.preset)
    if args.json:
        print(json.dumps(table))
    else:
        w = max(len(k) for k in table)
        for k, v in table.items():
            print(f"{k:<{w}}  {v:.10g}" if isinstance(v, float) else f"{k:<{w}}  {v}")
    return 0

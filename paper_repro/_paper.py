"""The paper's printed numbers (Tables 1-4), for the side-by-side report.

Source: the LaTeX of the paper (``../shared/seeds/000_50d0423e70861a31.txt``),
Tables 1-4, as transcribed in ``../shared/paper/NOTES.md``.  ``None`` is the
paper's "N/A" (the controller failed).  Table rows are named by our controller
names; "PolyMPC" in the paper is ``polynmpc`` here.
"""

from __future__ import annotations

__all__ = ["PAPER_TABLES", "PAPER_QP_US", "PAPER_LABELS", "PAPER_CONTROLLERS"]

#: (e_RMS(T), EE_T) per scenario and controller, as printed
PAPER_TABLES: dict[str, dict[str, tuple[float | None, float | None]]] = {
    "scenario1": {"fl": (0.04, 2.238), "regulation": (0.002, 2.29), "mr-mpc": (0.047, 1.927),
                  "polynmpc": (0.069, 0.98)},
    "scenario2": {"fl": (None, None), "regulation": (0.044, 4.2001),
                  "mr-mpc": (0.0255, 6.0708), "polynmpc": (0.0323, 5.3414)},
    "scenario3": {"fl": (None, None), "regulation": (0.0174, 5.4),
                  "mr-mpc": (0.0253, 6.5410), "polynmpc": (None, None)},
}

#: Table 4: average QP time of the RTI MPC (ACADO + qpOASES, i7 9th gen), n_p = 30
PAPER_QP_US = {"scenario1": 187.0, "scenario2": 191.0, "scenario3": 220.0}

PAPER_LABELS = {"fl": "FL", "regulation": "Regulation", "mr-regulation": "MR regulation",
                "mr-mpc": "MR MPC", "polynmpc": "PolyNMPC", "rti-mpc": "RTI MPC"}

#: the controllers of Tables 1-3 and of our extra row
PAPER_CONTROLLERS = ("fl", "regulation", "mr-regulation", "mr-mpc", "polynmpc")

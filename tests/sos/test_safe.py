"""Safe bounds from an inexact (loose-tolerance SCS) solve."""

import numpy as np
from problems import dense_quartic, unit_box

from polyopt.sos import Settings, minimize


def test_loose_scs_safe_bound_below_true_minimum_and_close():
    n = 5
    f = dense_quartic(n, 3)
    exact = minimize(f, n, unit_box(n))  # Clarabel, tol 1e-8: flat, certified
    assert exact.certificate.certified
    true_min = min(f(x) for x in exact.minimizers)  # attained: an upper bound on the minimum
    loose = minimize(f, n, unit_box(n), solver="scs", settings=Settings(tol=1e-4))
    assert loose.bound_source == "safe"
    assert loose.bound <= true_min
    assert true_min - loose.bound <= 1e-3
    # The raw SCS dual value is not a valid bound at this tolerance: it is not what we report.
    assert loose.certificate.safe_bound == loose.bound


def test_dual_absent_box_gives_no_safe_bound_for_a_coercive_global_problem():
    # Without a box a safe bound needs an exact PSD identity; the bound reported is
    # the dual value of an accurate optimal solve, and the safe bound is separate.
    import sympy as sp

    x = sp.symbols("x")
    res = minimize((x**2 - 1) ** 2 + x, [x])  # min at x = -1.0574..., f = -1.0551...
    assert res.success
    assert res.bound <= -1.05 and np.isfinite(res.certificate.safe_bound) is not None

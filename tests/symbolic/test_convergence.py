"""Convergence order of the single-rate map (paper eq. Fd) against DOP853.

The local error of the order-p Lie map is O(delta^(p+1)) (the first neglected term
of the Lie series): the log-log slope fitted over delta in [1e-3, 0.1] must be
p + 1 +- 0.3.  Reference: DOP853 with rtol 1e-13 on the field with xi frozen.
"""

import numpy as np
import pytest

from . import _shared as S

DELTAS = np.logspace(-3, -1, 17)


@pytest.fixture(scope="module", params=[False, True], ids=["circular", "eccentric"])
def reference(request):
    ecc = request.param
    return ecc, np.array([S.dop853(ecc, S.Q0, S.U0, d) for d in DELTAS])


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_local_error_slope_is_order_plus_one(reference, order):
    ecc, ref = reference
    cm = S.compiled_sr(ecc, order)
    errs = np.array([np.abs(S.call_map(cm, ecc, S.Q0, S.U0, d) - r).max()
                     for d, r in zip(DELTAS, ref)])
    slope, n = S.slope(DELTAS, errs)
    assert n >= 4, f"only {n} errors above the noise floor: {errs}"
    assert abs(slope - (order + 1)) <= 0.3, (slope, errs)


def test_leading_error_constant_is_the_first_neglected_lie_term(reference):
    # err(delta) ~ delta^(p+1)/(p+1)! |L^(p+1) q| for small delta (Taylor remainder):
    # compare the order-2 error with the order-3 map's delta^3 term (independent of DOP853
    # only through the reference)
    ecc, ref = reference
    d = DELTAS[8]  # 1e-2
    p2 = S.call_map(S.compiled_sr(ecc, 2), ecc, S.Q0, S.U0, d)
    p3 = S.call_map(S.compiled_sr(ecc, 3), ecc, S.Q0, S.U0, d)
    assert np.abs(ref[8] - p2).max() == pytest.approx(np.abs(p3 - p2).max(), rel=0.05)

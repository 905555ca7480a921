"""Random dense quartics on [-1, 1]^n against an independent multistart local reference."""

import numpy as np
import pytest
from problems import dense_quartic, multistart_box_min, unit_box

from polyopt.sos import minimize


def _check(n, seed, starts):
    f = dense_quartic(n, seed)
    res = minimize(f, n, unit_box(n))
    # Reference: best of `starts` L-BFGS-B runs (independent of the SDP); the
    # certified bound can only be below it, and is tight when they agree.
    ref, _ = multistart_box_min(f, n, starts, seed=100 + seed)
    assert res.success
    assert res.bound <= ref + 1e-9 * abs(ref)
    assert abs(res.bound - ref) <= 1e-6 * abs(ref)
    x = res.minimizers[0]
    assert np.all(np.abs(x) <= 1 + 1e-9)
    assert abs(f(x) - ref) <= 1e-6 * abs(ref)
    assert res.certificate.certified


@pytest.mark.parametrize("seed", [0, 1])
def test_dense_quartic_n6(seed):
    _check(6, seed, 2000)


@pytest.mark.slow
def test_dense_quartic_n9():
    _check(9, 0, 2000)


@pytest.mark.slow
def test_dense_quartic_n12():
    _check(12, 0, 2000)

"""FL and regulation laws."""

import numpy as np

import models
from polyopt.codegen import compile_function
from polyopt.control import ControlContext, FeedbackLinearisation, FLSettings, Regulation


def test_fl_cancels_the_drift():
    # With the law applied, q_dd = T_nu S^2 omega + K (q - pi) exactly in the circular model.
    pr = models.preset("paper")
    ctx = ControlContext(pr, 0.1)
    fl = FeedbackLinearisation(ctx)
    m = models.er3bp_model(pr, eccentric=False)
    F = compile_function(m.field_t(), [(m.t,), m.q, m.u])
    exo = ctx.exo
    rng = np.random.default_rng(0)
    for _ in range(10):
        t = rng.uniform(0, 5)
        q = exo.pi(exo.omega(t)) + rng.normal(0, 0.01, 6)
        acc = F(t, q, fl.law(t, q))[3:]
        w = exo.omega(t)
        expected = exo.T_nu @ exo.S @ exo.S @ w + fl.K @ (q - exo.pi(w))
        np.testing.assert_allclose(acc, expected, atol=1e-12)


def test_fl_with_eccentricity_cancels_xi_terms():
    pr = models.preset("paper")
    ctx = ControlContext(pr, 0.1)
    a = FeedbackLinearisation(ctx, FLSettings(use_eccentricity=True))
    b = FeedbackLinearisation(ctx)
    q = ctx.exo.pi(ctx.exo.omega(0.3))
    assert np.linalg.norm(a.law(0.3, q) - b.law(0.3, q)) > 1e-3


def test_regulation_on_the_reference_is_pure_feedforward():
    pr = models.preset("paper")
    ctx = ControlContext(pr, 0.1)
    reg = Regulation(ctx)
    exo = ctx.exo
    t = 0.4
    q = exo.pi(exo.omega(t))
    plan = reg(t, q)
    np.testing.assert_allclose(plan.pieces[0][1], reg._c(exo.omega(t)), atol=1e-15)
    assert plan.duration == 0.1

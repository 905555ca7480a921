"""Codegen round trip: compiled callables against SymPy, Jacobians against differences."""

import numpy as np
import pytest
import sympy as sp

from polyopt import codegen
from polyopt.errors import SettingsError
from polyopt.symbolic import MapSpec

from ..symbolic import _shared as S

RNG = np.random.default_rng(12)


def _random_points(n, ecc):
    q = S.Q0 + np.c_[0.05 * RNG.standard_normal((n, 3)), 0.05 * RNG.standard_normal((n, 3))]
    u = 0.5 * RNG.uniform(-1, 1, (n, 3))
    xi = 0.1 * RNG.uniform(-1, 1, (n, 4))
    d = RNG.uniform(0.01, 0.2, n)
    return q, u, xi, d


@pytest.mark.parametrize("ecc", [False, True], ids=["circular", "eccentric"])
def test_compiled_map_equals_sympy_at_1000_points(ecc):
    # the reference is SymPy's own lambdify (math module, no CSE) of the same expressions
    mp = S.sr_map(ecc, 3)
    cm = codegen.compile_map(mp)
    m = S.model(ecc)
    args = list(m.q) + (list(m.xi) if ecc else []) + list(m.u) + [mp.delta]
    ref_fn = sp.lambdify(args, list(mp.expr), modules="math")
    q, u, xi, d = _random_points(1000, ecc)
    got = cm(q, xi, u, d) if ecc else cm(q, u, d)
    ref = np.array([ref_fn(*q[i], *(xi[i] if ecc else []), *u[i], d[i]) for i in range(1000)])
    assert np.max(np.abs(got - ref) / np.maximum(np.abs(ref), 1e-300)) <= 1e-12


@pytest.mark.parametrize("ecc", [False, True], ids=["circular", "eccentric"])
def test_jacobians_equal_central_differences(ecc):
    # central differences, h = 1e-6: truncation O(h^2 F''') ~ 1e-12, rounding ~ eps/h ~ 1e-10
    cm = codegen.compile_map(S.sr_map(ecc, 4), delta=0.1)
    q, u, xi, _ = _random_points(50, ecc)
    args = (q, xi, u) if ecc else (q, u)
    F, J = cm.value_and_jacobians(*args)
    assert J["q"].shape == (50, 6, 6) and J["u"].shape == (50, 6, 3)
    np.testing.assert_array_equal(F, cm(*args))
    h = 1e-6
    for name, pos in (("q", 0), ("u", len(args) - 1)):
        for j in range(args[pos].shape[1]):
            plus, minus = list(args), list(args)
            e = np.zeros(args[pos].shape[1])
            e[j] = h
            plus[pos], minus[pos] = args[pos] + e, args[pos] - e
            fd = (cm(*plus) - cm(*minus)) / (2 * h)
            np.testing.assert_allclose(J[name][..., j], fd, rtol=1e-6, atol=1e-6)


def test_multirate_jacobians_flow_through_the_half_step():
    m = S.model(True)
    cm = codegen.compile_spec(MapSpec("multi-rate", S.field(True), m.q, m.u, m.xi, order=2),
                              delta=0.1)
    assert cm.names == ("q", "xi1", "xi2", "U") and cm.jacobian_names == ("q", "U")
    x1, x2 = S.xi0(True), S.xi0(True) * 0.9
    U = np.array([0.05, -0.03, 0.02, -0.04, 0.06, 0.01])
    J = cm.jacobians(S.Q0, x1, x2, U)
    h = 1e-6
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        fd = (cm(S.Q0, x1, x2, U + e) - cm(S.Q0, x1, x2, U - e)) / (2 * h)
        np.testing.assert_allclose(J["U"][:, j], fd, rtol=1e-6, atol=1e-9)
        fdq = (cm(S.Q0 + e, x1, x2, U) - cm(S.Q0 - e, x1, x2, U)) / (2 * h)
        np.testing.assert_allclose(J["q"][:, j], fdq, rtol=1e-6, atol=1e-9)


def test_compile_function_keeps_its_original_contract():
    # F(t, q, u) with batch dimensions (the plant simulator's call)
    m = S.model(True)
    F = codegen.compile_function(m.field_t(), [(m.t,), m.q, m.u], name="plant")
    q = np.tile(S.Q0, (4, 1))
    out = F(0.3, q, np.zeros(3))
    assert out.shape == (4, 6)
    np.testing.assert_allclose(out[0], F(0.3, S.Q0, np.zeros(3)), rtol=0, atol=0)
    assert F(np.array([0.3]), S.Q0, np.zeros(3)).shape == (6,)
    with pytest.raises(ValueError, match=r"not in `groups`"):
        codegen.compile_function(m.field_t(), [m.q, m.u])
    with pytest.raises(TypeError, match="takes 3 argument group"):
        F(S.Q0, np.zeros(3))


def test_compile_function_jacobians_and_matrix_outputs():
    x, y = sp.symbols("x y")
    M = sp.Matrix([[x * y, sp.sin(x)], [y**-1.5, sp.exp(x + y)]])
    F = codegen.compile_function(M, [(x,), (y,)], jacobians=(0, 1))
    val, (jx, jy) = F.value_and_jacobians(np.array([0.3, 0.5]), np.array([1.2, 2.0]))
    assert val.shape == (2, 2, 2) and jx.shape == (2, 2, 2, 1)
    # closed forms: d(x y)/dx = y, d(sin x)/dx = cos x, d(y^-1.5)/dy = -1.5 y^-2.5
    np.testing.assert_allclose(jx[:, 0, 0, 0], [1.2, 2.0], rtol=1e-15)
    np.testing.assert_allclose(jx[:, 0, 1, 0], np.cos([0.3, 0.5]), rtol=1e-15)
    np.testing.assert_allclose(jy[:, 1, 0, 0], -1.5 * np.array([1.2, 2.0]) ** -2.5, rtol=1e-14)
    with pytest.raises(SettingsError, match=r"`jacobians` must hold group indices"):
        codegen.compile_function(M, [(x,), (y,)], jacobians=(2,))
    G = codegen.compile_function(M, [(x,), (y,)])
    with pytest.raises(SettingsError, match="compiled without Jacobians"):
        G.value_and_jacobians(0.3, 1.2)


def test_bad_delta_and_jacobian_names_are_rejected():
    with pytest.raises(SettingsError, match=r"`delta` must be a finite number > 0"):
        codegen.compile_map(S.sr_map(False, 1), delta=-0.1)
    with pytest.raises(SettingsError, match=r"`jacobians` must name argument groups"):
        codegen.compile_map(S.sr_map(False, 1), jacobians=("xi",))


def test_single_point_float_path_equals_the_batch_path():
    # one point runs through the math-module variant; it must agree with NumPy bit for bit
    # up to libm differences (1 ulp), and fall back to NumPy where floats raise
    cm = codegen.compile_map(S.sr_map(True, 3), delta=0.1)
    q, u, xi, _ = _random_points(5, True)
    batch_v, batch_j = cm.value_and_jacobians(q, xi, u)
    for i in range(5):
        v, j = cm.value_and_jacobians(q[i], xi[i], u[i])
        np.testing.assert_allclose(v, batch_v[i], rtol=4e-16, atol=0)
        np.testing.assert_allclose(j["q"], batch_j["q"][i], rtol=1e-14, atol=1e-300)
    x = sp.Symbol("x")
    f = codegen.compile_function(sp.Matrix([1 / x, sp.sqrt(x)]), [(x,)])
    with np.errstate(divide="ignore", invalid="ignore"):
        out = f(np.array([0.0]))  # Python floats raise ZeroDivisionError; NumPy gives inf
        assert np.isinf(out[0]) and out[1] == 0.0
        assert np.isnan(f(np.array([-1.0]))[1])  # math.sqrt(-1) raises; NumPy gives nan
        g = codegen.compile_function(sp.Matrix([x ** sp.Rational(1, 3)]), [(x,)])
        assert np.isnan(g(np.array([-8.0]))[0])  # (-8.0)**(1/3) is complex in Python; NumPy: nan
        assert g(np.array([8.0]))[0] == pytest.approx(2.0, rel=1e-15)

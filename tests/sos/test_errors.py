"""Bad input: one clear error each, naming the argument, expected and received."""

import numpy as np
import pytest
import sympy as sp

from polyopt.errors import PolynomialInputError, SettingsError
from polyopt.sos import Settings, minimize, parametric

x, y, z = sp.symbols("x y z")


def test_non_polynomial_objective():
    with pytest.raises(PolynomialInputError, match=r"`objective` must be a polynomial in \('x', 'y'\), got"):
        minimize(sp.sin(x) + y**2, [x, y])


def test_constraint_in_unknown_variables():
    with pytest.raises(PolynomialInputError, match=r"`constraints\[1\]` involves symbols \{z\} that are not in"):
        minimize(x**2 + y**2, [x, y], [1 - x**2 >= 0, 1 - z >= 0])


def test_order_below_half_the_degree():
    with pytest.raises(SettingsError, match=r"`order` must be >= ceil\(max degree / 2\) = 3 .* got 2"):
        minimize(x**6 + y**2, [x, y], order=2)


def test_parameter_vector_of_wrong_length():
    a = sp.symbols("a")
    prob = parametric((x - a) ** 2, [x], parameters=[a])
    with pytest.raises(SettingsError, match=r"`values` must hold 1 parameter values .* got 2"):
        prob.update(np.array([1.0, 2.0]))


def test_wrong_setting_names_the_field():
    with pytest.raises(SettingsError, match=r"`solver` must be one of .* got 'gurobi'"):
        Settings(solver="gurobi")
    with pytest.raises(SettingsError, match="`sparsity` must combine"):
        minimize(x**2, [x], sparsity="chordal-ish")


def test_mosek_absent_is_a_clear_error():
    import cvxpy

    if "MOSEK" in cvxpy.installed_solvers():
        pytest.skip("MOSEK is installed here")
    with pytest.raises(SettingsError, match="needs MOSEK installed"):
        minimize(x**2, [x], solver="mosek")

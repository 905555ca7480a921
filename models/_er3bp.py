"""The elliptic restricted three-body problem with SRP, as SymPy expressions.

Paper eq. (1)-(4), in the state-space form (2) with the corrections of
NOTES.md: the Euler term of f_2 is ``-xi_3 N p`` (position, not velocity), the
gravity terms are ``(1-mu)(p-d_1)/||p-d_1||^3`` with primaries at
``d_1 = (-mu(1+alpha), 0, 0)`` and ``d_2 = ((1-mu)(1+alpha), 0, 0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ._constants import Preset

__all__ = ["Er3bpModel", "er3bp_model", "alpha_beta", "M_MAT", "N_MAT", "f2_expr"]

#: M and N of eq. (2).
M_MAT = sp.Matrix([[-1, 0, 0], [0, -1, 0], [0, 0, 0]])
N_MAT = sp.Matrix([[0, -1, 0], [1, 0, 0], [0, 0, 0]])


def alpha_beta(t: sp.Expr, e: sp.Expr, phase: sp.Expr = 0) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """alpha(t), beta(t) and beta_dot(t) to O(e^2) (paper eq. 3).

    alpha = -e cos(t+phi) + e^2/2 (1 + cos(2t+2phi)),
    beta  = 2e cos(t+phi) + 5/2 e^2 cos(2t+2phi).
    """
    th = t + phase
    alpha = -e * sp.cos(th) + sp.Rational(1, 2) * e**2 * (1 + sp.cos(2 * th))
    beta = 2 * e * sp.cos(th) + sp.Rational(5, 2) * e**2 * sp.cos(2 * th)
    return alpha, beta, sp.diff(beta, t)


def f2_expr(p: sp.Matrix, v: sp.Matrix, xi: sp.Matrix, mu: sp.Expr) -> sp.Matrix:
    """f_2(q, xi) of eq. (2), corrected (NOTES.md items 1-2)."""
    M, N = M_MAT, N_MAT
    d1 = sp.Matrix([-mu - xi[3] / (1 - mu), 0, 0])
    d2 = sp.Matrix([1 - mu + xi[3] / mu, 0, 0])
    r1 = p - d1
    r2 = p - d2
    n1 = (r1.dot(r1)) ** sp.Rational(3, 2)
    n2 = (r2.dot(r2)) ** sp.Rational(3, 2)
    return (
        -M * p
        - 2 * N * v
        - xi[0] * (2 * M * p + 2 * N * v)
        - xi[1] * M * p
        - xi[2] * N * p
        - (1 - mu) * r1 / n1
        - mu * r2 / n2
    )


@dataclass(frozen=True, eq=False)
class Er3bpModel:
    """SymPy description of ``q_dot = f(q, xi) + B (u + D(t))`` (paper eq. 2).

    Attributes
    ----------
    preset : Preset
        The constants the expressions were built with (mu is substituted as a number).
    q, u, xi : tuple of Symbol
        State (x, y, z, vx, vy, vz), control (3) and eccentricity signal (4).
    t : Symbol
        Time.
    f : Matrix (6, 1)
        f(q, xi) = (f_1, f_2).
    B : Matrix (6, 3)
        [0; I].
    xi_t : Matrix (4, 1)
        xi(t) of eq. (4) from the series (3); zero for the circular model.
    D_t : Matrix (3, 1)
        SRP D(t) = A (cos^2(zeta t), sin^2(zeta t), 0); zero when SRP is off.
    eccentric, srp : bool
        Which perturbations ``xi_t`` and ``D_t`` carry.
    """

    preset: Preset
    q: tuple
    u: tuple
    xi: tuple
    t: sp.Symbol
    f: sp.Matrix
    B: sp.Matrix
    xi_t: sp.Matrix
    D_t: sp.Matrix
    eccentric: bool
    srp: bool

    @property
    def circular_f(self) -> sp.Matrix:
        """f(q, 0): the circular RTBP field."""
        return self.f.subs(dict(zip(self.xi, [0] * 4)))

    def circular_field(self) -> sp.Matrix:
        """f(q, 0) + B u in (q, u): the circular prediction field of every MPC."""
        return self.circular_f + self.B * sp.Matrix(self.u)

    def jacobian_q(self) -> sp.Matrix:
        """df/dq (6 x 6) in (q, xi)."""
        return self.f.jacobian(sp.Matrix(self.q))

    def field_t(self) -> sp.Matrix:
        """The time-varying field f(q, xi(t)) + B (u + D(t)) in (t, q, u)."""
        sub = dict(zip(self.xi, list(self.xi_t)))
        u = sp.Matrix(self.u)
        return self.f.subs(sub) + self.B * (u + self.D_t)

    def field_xi(self) -> sp.Matrix:
        """The field f(q, xi) + B u in (q, xi, u): xi held as a parameter (no SRP)."""
        return self.f + self.B * sp.Matrix(self.u)


def er3bp_model(preset: Preset, *, eccentric: bool = True, srp: bool = False,
                srp_amplitude: float | None = None) -> Er3bpModel:
    """Build the SymPy model for a preset.

    Parameters
    ----------
    preset : Preset
        Constants (mu, e, zeta, SRP amplitude).
    eccentric : bool
        If False, xi(t) = 0: the circular RTBP (the case e = 0).
    srp : bool
        Include D(t).
    srp_amplitude : float, optional
        Override the preset's SRP amplitude (non-dimensional acceleration).
    """
    mu = sp.Float(preset.mu, 17)
    q = sp.symbols("x y z v_x v_y v_z", real=True)
    u = sp.symbols("u_1 u_2 u_3", real=True)
    xi = sp.symbols("xi_1 xi_2 xi_3 xi_4", real=True)
    t = sp.Symbol("t", real=True)
    p = sp.Matrix(q[:3])
    v = sp.Matrix(q[3:])
    f = sp.Matrix.vstack(v, f2_expr(p, v, sp.Matrix(xi), mu))
    B = sp.Matrix.vstack(sp.zeros(3, 3), sp.eye(3))
    if eccentric and preset.eccentricity != 0:
        e = sp.Float(preset.eccentricity, 17)
        alpha, beta, beta_dot = alpha_beta(t, e, sp.Float(preset.ecc_phase, 17))
        xi_t = sp.Matrix([beta, beta**2, beta_dot, mu * (1 - mu) * alpha])
    else:
        xi_t = sp.zeros(4, 1)
    amp = preset.srp_amplitude if srp_amplitude is None else srp_amplitude
    if srp and amp != 0:
        a = sp.Float(amp, 17)
        z = sp.Float(preset.zeta, 17)
        D_t = sp.Matrix([a * sp.cos(z * t) ** 2, a * sp.sin(z * t) ** 2, 0])
    else:
        D_t = sp.zeros(3, 1)
    return Er3bpModel(preset, q, u, xi, t, f, B, xi_t, D_t, bool(eccentric), bool(srp))

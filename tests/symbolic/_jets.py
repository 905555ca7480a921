"""Univariate truncated Taylor series ("jets") in NumPy, written for the tests.

An independent route to derivatives: no SymPy, no polyopt code.  The power rule
uses the classical recurrence for b = a**alpha (e.g. Moore, "Methods and
applications of interval analysis", 1979, Sec. 3.4; Jorba & Zou, Exp. Math. 2005):
b_0 = a_0**alpha,  b_k = 1/(k a_0) * sum_{j=1..k} (alpha j - (k - j)) a_j b_{k-j}.
"""

from __future__ import annotations

import numpy as np


class Jet:
    def __init__(self, c):
        self.c = np.asarray(c, dtype=float)

    @staticmethod
    def const(v, n):
        c = np.zeros(n)
        c[0] = v
        return Jet(c)

    def _lift(self, o):
        return o if isinstance(o, Jet) else Jet.const(o, len(self.c))

    def __add__(self, o):
        return Jet(self.c + self._lift(o).c)

    __radd__ = __add__

    def __sub__(self, o):
        return Jet(self.c - self._lift(o).c)

    def __rsub__(self, o):
        return Jet(self._lift(o).c - self.c)

    def __neg__(self):
        return Jet(-self.c)

    def __mul__(self, o):
        if not isinstance(o, Jet):
            return Jet(self.c * o)
        n = len(self.c)
        return Jet(np.array([np.dot(self.c[:k + 1], o.c[k::-1]) for k in range(n)]))

    __rmul__ = __mul__

    def __pow__(self, alpha):
        a = self.c
        n = len(a)
        b = np.zeros(n)
        b[0] = a[0] ** alpha
        for k in range(1, n):
            j = np.arange(1, k + 1)
            b[k] = np.sum((alpha * j - (k - j)) * a[j] * b[k - j]) / (k * a[0])
        return Jet(b)


def er3bp_field(q, xi, u, mu):
    """Paper eq. (2) with the corrections of NOTES.md items 1-2, written out by hand.

    Works on floats or Jets.  f_2 = -M p - 2 N v - xi1 (2 M p + 2 N v) - xi2 M p
    - xi3 N p - (1-mu)(p-d1)/|p-d1|^3 - mu (p-d2)/|p-d2|^3 + u.
    """
    x, y, z, vx, vy, vz = q
    x1, x2, x3, x4 = xi
    d1 = -mu - x4 / (1 - mu)
    d2 = 1 - mu + x4 / mu
    r1 = ((x - d1) * (x - d1) + y * y + z * z) ** -1.5
    r2 = ((x - d2) * (x - d2) + y * y + z * z) ** -1.5
    ax = (x + 2 * vy + x1 * (2 * x + 2 * vy) + x2 * x + x3 * y
          - (1 - mu) * (x - d1) * r1 - mu * (x - d2) * r2 + u[0])
    ay = (y - 2 * vx + x1 * (2 * y - 2 * vx) + x2 * y - x3 * x
          - (1 - mu) * y * r1 - mu * y * r2 + u[1])
    az = -(1 - mu) * z * r1 - mu * z * r2 + u[2]
    return [vx, vy, vz, ax, ay, az]


def taylor_coefficients(field, q0, order):
    """Taylor coefficients x_k of the solution of x' = field(x) at t = 0, k = 0..order.

    The Taylor-integrator recursion x_{k+1} = [field(x)]_k / (k + 1).
    """
    n = order + 1
    X = np.zeros((len(q0), n))
    X[:, 0] = q0
    for k in range(order):
        jets = [Jet(X[i]) for i in range(len(q0))]
        f = field(jets)
        for i, fi in enumerate(f):
            ci = fi.c if isinstance(fi, Jet) else Jet.const(fi, n).c
            X[i, k + 1] = ci[k] / (k + 1)
    return X


def directional_coefficients(fun, q0, v, degree):
    """Coefficients of t^k, k = 0..degree, of fun(q0 + t v) (a list of outputs)."""
    n = degree + 1
    jets = [Jet(np.r_[a, b, np.zeros(n - 2)]) for a, b in zip(q0, v, strict=False)]
    out = fun(jets)
    return np.array([o.c if isinstance(o, Jet) else Jet.const(o, n).c for o in out])

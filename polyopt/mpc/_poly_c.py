"""The SOS route's truncated prediction and cost in generated C.

The same algorithm as :meth:`TruncatedPrediction.build` and
:meth:`TruncatedPrediction.cost` (``_poly_truncate.py``) for a map compiled by
:func:`~polyopt.mpc.build_c_kernel`, truncation degree D <= 2 and the expansion about
U = 0: per step, F, dF/dz and the central differences of dF/dz (``_poly_map.py``:
only the u-columns at the first step), the Taylor polynomial composed with the
previous deviation and truncated to degree D in U, then the squared weighted
residuals as a polynomial of degree 2D.  The index tables of the polynomial products
come from :class:`PolyAlgebra`; the C code only loops over them.  One call replaces
~40 small NumPy operations per step (~0.3 ms on the PolyNMPC default).
"""

from __future__ import annotations

import ctypes

import numpy as np

from ._poly_truncate import PolyAlgebra, _sqrt_psd

__all__ = ["PREDICTION_C", "CompiledTruncation"]

#: Appended to the RTI kernel's library (``_rti_c.build_c_kernel``): NX, NU, NJ and
#: map_vj are defined in front of it.
PREDICTION_C = r"""
/* Truncated prediction of n_p steps from q0 (centre U = 0) and its cost polynomial.
   tables: pos/pj/pl/phalf place the degree-2 Taylor terms (step basis, pj <= pl);
   par_k/par_p/par_j: step monomial k = monomial p times variable j (degree >= 2);
   mul_a/b/c: truncated product of two low-basis polynomials (out[c] += a[i] b[j]);
   sq_a/b/c: the same onto the high basis.  work: >= NX*(1+NJ)*(2*NJ+1) + Ns*Nl +
   NX*Ns + 2*NX*Nl doubles (map outputs, monomials, T, dq, residual rows). */
void poly_truncation(int n_p, int Nl, int Ns, int Nh, int NY, double h, const double *q0,
                     int n_pos, const int *pos, const int *pj, const int *pl, const double *phalf,
                     int n_par, const int *par_k, const int *par_p, const int *par_j,
                     int n_mul, const int *mul_a, const int *mul_b, const int *mul_c,
                     int n_sq, const int *sq_a, const int *sq_b, const int *sq_c,
                     const double *coords, const double *Cm, const double *LQ, const double *LR,
                     const double *ref, double *nominal, double *coef, double *cost, double *work)
{
    const int NO = NX * (1 + NJ);
    double *out = work;                      /* (2 NJ + 1) map_vj outputs */
    double *mono = out + (2 * NJ + 1) * NO;  /* (Ns, Nl) */
    double *T = mono + Ns * Nl;              /* (NX, Ns) */
    double *dq = T + NX * Ns;                /* (NX, Nl): deviation of the previous step */
    double *E = dq + NX * Nl;                /* (NX, Nl) scratch: residual rows */
    double z[NJ], a[NJ], step[NJ];
    int diff[NJ];
    memset(cost, 0, Nh * sizeof(double));
    memset(dq, 0, NX * Nl * sizeof(double));
    memcpy(z, q0, NX * sizeof(double));
    for (int i = 0; i < n_p; i++) {
        for (int c = 0; c < NU; c++) z[NX + c] = 0.0;
        map_vj(z, out);
        for (int d = 0; d < NJ; d++) {  /* at the first step dq = 0: only u moves */
            diff[d] = (i > 0 || d >= NX);
            if (!diff[d]) continue;
            step[d] = h * (fabs(z[d]) > 1.0 ? fabs(z[d]) : 1.0);
            memcpy(a, z, NJ * sizeof(double));
            a[d] = z[d] + step[d];
            map_vj(a, out + (1 + 2 * d) * NO);
            a[d] = z[d] - step[d];
            map_vj(a, out + (2 + 2 * d) * NO);
        }
        memset(T, 0, NX * Ns * sizeof(double));
        for (int r = 0; r < NX; r++)
            for (int j = 0; j < NJ; j++) T[r * Ns + 1 + j] = out[NX + r * NJ + j];
        for (int t = 0; t < n_pos; t++) {
            const int j = pj[t], l = pl[t];
            for (int r = 0; r < NX; r++) {
                /* H[r, j, d] = d(dF_r/dz_j)/dz_d by central differences along d */
                double hjl = 0.0, hlj = 0.0;
                if (diff[l]) hjl = (out[(1 + 2 * l) * NO + NX + r * NJ + j]
                                    - out[(2 + 2 * l) * NO + NX + r * NJ + j]) / (2.0 * step[l]);
                if (diff[j]) hlj = (out[(1 + 2 * j) * NO + NX + r * NJ + l]
                                    - out[(2 + 2 * j) * NO + NX + r * NJ + l]) / (2.0 * step[j]);
                const double v = (diff[j] && diff[l]) ? 0.5 * (hjl + hlj) : (diff[l] ? hjl : hlj);
                T[r * Ns + pos[t]] = v * phalf[t];
            }
        }
        /* monomials of (dq, du) over the low basis, truncated to D */
        memset(mono, 0, Ns * Nl * sizeof(double));
        memcpy(mono + Nl, dq, NX * Nl * sizeof(double));
        memcpy(mono + (1 + NX) * Nl, coords + i * NU * Nl, NU * Nl * sizeof(double));
        for (int t = 0; t < n_par; t++) {
            double *o = mono + par_k[t] * Nl;
            const double *x = mono + par_p[t] * Nl, *y = mono + (1 + par_j[t]) * Nl;
            for (int m = 0; m < n_mul; m++) o[mul_c[m]] += x[mul_a[m]] * y[mul_b[m]];
        }
        double *ci = coef + i * NX * Nl;
        for (int r = 0; r < NX; r++) {
            double *row = ci + r * Nl;
            memset(row, 0, Nl * sizeof(double));
            for (int k = 1; k < Ns; k++) {
                const double tk = T[r * Ns + k];
                if (tk == 0.0) continue;
                const double *mk = mono + k * Nl;
                for (int m = 0; m < Nl; m++) row[m] += tk * mk[m];
            }
            nominal[i * NX + r] = out[r];
            z[r] = out[r];
        }
        memcpy(dq, ci, NX * Nl * sizeof(double));
        /* cost rows: LQ (C q_i - r_i) and LR u_i, each squared onto the high basis */
        for (int y = 0; y < NY; y++) {
            double *e = E + y * Nl;
            memset(e, 0, Nl * sizeof(double));
            double c0 = -ref[i * NY + y];
            for (int r = 0; r < NX; r++) {
                const double cyr = Cm[y * NX + r];
                if (cyr == 0.0) continue;
                c0 += cyr * nominal[i * NX + r];
                for (int m = 0; m < Nl; m++) e[m] += cyr * ci[r * Nl + m];
            }
            e[0] += c0;
        }
        double P[Nl];
        for (int y = 0; y < NY + NU; y++) {
            for (int m = 0; m < Nl; m++) {
                double s = 0.0;
                if (y < NY)
                    for (int k = 0; k < NY; k++) s += LQ[y * NY + k] * E[k * Nl + m];
                else
                    for (int k = 0; k < NU; k++) s += LR[(y - NY) * NU + k] * coords[(i * NU + k) * Nl + m];
                P[m] = s;
            }
            for (int m = 0; m < n_sq; m++) cost[sq_c[m]] += P[sq_a[m]] * P[sq_b[m]];
        }
    }
}
"""


def _i32(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a), dtype=np.int32)


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a), dtype=np.float64)


class CompiledTruncation:
    """``poly_truncation`` of a compiled map for one OCP and algebra (tables and buffers
    made once; not for concurrent use from several threads).

    Parameters
    ----------
    lib : ctypes.CDLL
        A library of ``build_c_kernel`` (it holds ``poly_truncation``).
    ocp : TrackingOCP
    algebra : PolyAlgebra
        With ``degree`` <= 2.
    fd_step : float
    """

    def __init__(self, lib, ocp, algebra: PolyAlgebra, fd_step: float):
        from ._poly_map import _quadratic_layout

        if algebra.degree > 2:
            raise ValueError("the compiled truncation supports D <= 2.")
        nx, nu, al = ocp.n_x, ocp.n_u, algebra
        self.n_p, self.nx, self.al = ocp.n_p, nx, al
        self.ny = ocp.C.shape[0]
        _, pos, pj, pl, half = _quadratic_layout(nx + nu, al.degree)
        par = np.array(al.parents, dtype=np.int64).reshape(-1, 3)
        ml, sq = al.mul_low, al.square
        keep = [pos, pj, pl, half, par[:, 0], par[:, 1], par[:, 2], ml.ia, ml.ib, ml.ic,
                sq.ia, sq.ib, sq.ic]
        conv = [_i32, _i32, _i32, _f64] + [_i32] * 9
        self._tables = [f(v) for f, v in zip(conv, keep)]
        self._coords = _f64(al.coords)
        self._C, self._LQ, self._LR = _f64(ocp.C), _f64(_sqrt_psd(ocp.Q)), _f64(_sqrt_psd(ocp.R))
        nj, no = nx + nu, nx * (1 + nx + nu)
        if self.ny > nx:
            raise ValueError("the compiled truncation needs C with at most n_x rows.")
        self._work = np.empty((2 * nj + 1) * no + al.step.size * al.low.size
                              + nx * al.step.size + 2 * nx * al.low.size)
        self._fn = lib.poly_truncation
        self._fn.restype = None
        t = self._tables
        p = ctypes.c_void_p
        self._fixed = [
            ctypes.c_int(len(pos)), p(t[0].ctypes.data), p(t[1].ctypes.data), p(t[2].ctypes.data),
            p(t[3].ctypes.data), ctypes.c_int(par.shape[0]), p(t[4].ctypes.data), p(t[5].ctypes.data),
            p(t[6].ctypes.data), ctypes.c_int(ml.ia.size), p(t[7].ctypes.data), p(t[8].ctypes.data),
            p(t[9].ctypes.data), ctypes.c_int(sq.ia.size), p(t[10].ctypes.data), p(t[11].ctypes.data),
            p(t[12].ctypes.data), p(self._coords.ctypes.data), p(self._C.ctypes.data),
            p(self._LQ.ctypes.data), p(self._LR.ctypes.data)]
        head = [ctypes.c_int(self.n_p), ctypes.c_int(al.low.size), ctypes.c_int(al.step.size),
                ctypes.c_int(al.high.size), ctypes.c_int(self.ny), ctypes.c_double(fd_step)]
        # inputs and outputs in buffers of their own, so every argument is fixed: a call
        # copies q0 and ref in and the results out (the results are fresh arrays)
        self._q0, self._ref = np.empty(nx), np.empty((self.n_p, self.ny))
        self._out = (np.empty((self.n_p, nx)), np.empty((self.n_p, nx, al.low.size)),
                     np.empty(al.high.size))
        self._args = (*head, p(self._q0.ctypes.data), *self._fixed, p(self._ref.ctypes.data),
                      *(p(a.ctypes.data) for a in self._out), p(self._work.ctypes.data))

    def __call__(self, q0, ref):
        """``(nominal (n_p, n_x), coefficients (n_p, n_x, low.size), cost (high.size,))``."""
        self._q0[:] = np.reshape(q0, self.nx)
        self._ref[:] = np.reshape(ref, (self.n_p, self.ny))
        self._fn(*self._args)
        return tuple(a.copy() for a in self._out)

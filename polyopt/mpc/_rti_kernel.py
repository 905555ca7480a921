"""C source of the compiled RTI route (linearisation loop, condensing, node update).

The same algorithm as the NumPy route in ``_rti_condense.py`` (see its docstring
for the recursions and the column order: the initial-state block first, then
u_0 .. u_{N-1}).  ``NX``, ``NU`` and ``static void map_vj(const double *a,
double *o)`` (F then the row-major [dF/dq dF/du]) are defined in front of it by
``_rti_c.build_c_kernel``.  All arrays are C-contiguous float64.
"""

KERNEL_C = r"""
#define NJ (NX + NU)

/* F_i, A_i, B_i at the nodes (S_i, U_i), i = 0..N-1 */
void rti_linearise(int N, const double *S, const double *U, double *F, double *A, double *B)
{
    double a[NJ], o[NX * (1 + NJ)];
    for (int i = 0; i < N; i++) {
        memcpy(a, S + i * NX, NX * sizeof(double));
        memcpy(a + NX, U + i * NU, NU * sizeof(double));
        map_vj(a, o);
        memcpy(F + i * NX, o, NX * sizeof(double));
        for (int r = 0; r < NX; r++) {
            const double *row = o + NX + r * NJ;
            for (int c = 0; c < NX; c++) A[(i * NX + r) * NX + c] = row[c];
            for (int c = 0; c < NU; c++) B[(i * NX + r) * NU + c] = row[NX + c];
        }
    }
}

/* Single shooting: S_0 = s0, S_{i+1} = F(S_i, U_i), with F_i, A_i, B_i on the way */
void rti_rollout(int N, const double *s0, const double *U, double *S, double *F, double *A,
                 double *B)
{
    memcpy(S, s0, NX * sizeof(double));
    for (int i = 0; i < N; i++) {
        rti_linearise(1, S + i * NX, U + i * NU, F + i * NX, A + i * NX * NX, B + i * NX * NU);
        memcpy(S + (i + 1) * NX, F + i * NX, NX * sizeof(double));
    }
}

/* Condensing.  G[i] (NX x NC) = d z_i / d(dx0, dU), only the first NX + i NU columns
   are used; Lam[i] the adjoint sensitivities (same layout); z the linear free response.
   Outputs H (N NU x N NU, full), g (N NU) at dU = 0, dx0 = 0, Mx (N NU x NX), and
   cost[0] = sum ||e_i||^2_Q + ||u_i||^2_R of the linear free response. */
void rti_condense(int N, int NY, const double *restrict A, const double *restrict B,
                  const double *restrict F, const double *restrict S, const double *restrict Ub,
                  const double *restrict Ref, const double *restrict Cm,
                  const double *restrict Qm, const double *restrict Rm, const double *restrict W,
                  double *restrict G, double *restrict Lam, double *restrict H,
                  double *restrict g, double *restrict Mx, double *restrict cost)
{
    double J = 0.0;
    const int NC = NX + N * NU, NV = N * NU;
    double e[NY > 0 ? NY : 1], ce[NX], lam[NX], lamn[NX];
    /* forward: G[0] = [I 0], z_0 = s_0 */
    for (int r = 0; r < NX; r++)
        for (int c = 0; c < NX; c++) G[r * NC + c] = (r == c);
    double Z[(N + 1) * NX];
    memcpy(Z, S, NX * sizeof(double));
    for (int i = 0; i < N; i++) {
        const double *Ai = A + i * NX * NX, *Bi = B + i * NX * NU;
        const double *Gi = G + i * NX * NC;
        double *Gn = G + (i + 1) * NX * NC;
        const int w = NX + i * NU;
        for (int r = 0; r < NX; r++) {
            double *gr = Gn + r * NC;
            for (int c = 0; c < w; c++) gr[c] = 0.0;
            for (int k = 0; k < NX; k++) {
                const double a = Ai[r * NX + k];
                const double *gk = Gi + k * NC;
                for (int c = 0; c < w; c++) gr[c] += a * gk[c];
            }
            for (int c = 0; c < NU; c++) gr[w + c] = Bi[r * NU + c];
        }
        for (int r = 0; r < NX; r++) {
            double s = F[i * NX + r];
            for (int k = 0; k < NX; k++) s += Ai[r * NX + k] * (Z[i * NX + k] - S[i * NX + k]);
            Z[(i + 1) * NX + r] = s;
        }
    }
    /* backward: Lam[N] = W G[N]; Lam[i] = W G[i] + A_i^T Lam[i+1]; lam likewise with C^T Q e_i */
    for (int i = N; i >= 1; i--) {
        const int w = NX + i * NU;
        const double *Gi = G + i * NX * NC;
        double *Li = Lam + i * NX * NC;
        for (int r = 0; r < NY; r++) {
            double s = -Ref[(i - 1) * NY + r];
            for (int k = 0; k < NX; k++) s += Cm[r * NX + k] * Z[i * NX + k];
            e[r] = s;
        }
        for (int r = 0; r < NX; r++) {
            double s = 0.0;
            for (int a = 0; a < NY; a++) {
                double qe = 0.0;
                for (int b = 0; b < NY; b++) qe += Qm[a * NY + b] * e[b];
                s += Cm[a * NX + r] * qe;
            }
            ce[r] = s;
        }
        for (int a = 0; a < NY; a++)
            for (int b = 0; b < NY; b++) J += e[a] * Qm[a * NY + b] * e[b];
        for (int r = 0; r < NX; r++) {
            double *lr = Li + r * NC;
            for (int c = 0; c < w; c++) lr[c] = 0.0;
            for (int k = 0; k < NX; k++) {
                const double wk = W[r * NX + k];
                if (wk != 0.0) {
                    const double *gk = Gi + k * NC;
                    for (int c = 0; c < w; c++) lr[c] += wk * gk[c];
                }
            }
        }
        if (i < N) {
            const double *Ai = A + i * NX * NX;
            const double *Ln = Lam + (i + 1) * NX * NC;
            for (int k = 0; k < NX; k++) {
                const double *lk = Ln + k * NC;
                for (int r = 0; r < NX; r++) {
                    const double a = Ai[k * NX + r];
                    double *lr = Li + r * NC;
                    for (int c = 0; c < w; c++) lr[c] += a * lk[c];
                }
            }
            for (int r = 0; r < NX; r++) {
                double s = ce[r];
                for (int k = 0; k < NX; k++) s += Ai[k * NX + r] * lamn[k];
                lam[r] = s;
            }
        } else {
            for (int r = 0; r < NX; r++) lam[r] = ce[r];
        }
        /* row block j = i - 1: B_j^T Lam[i] and B_j^T lam_i */
        const int j = i - 1;
        const double *Bj = B + j * NX * NU;
        const int wj = NX + (j + 1) * NU;
        for (int a = 0; a < NU; a++) {
            double row[NC];
            for (int c = 0; c < wj; c++) row[c] = 0.0;
            double gs = 0.0;
            for (int k = 0; k < NX; k++) {
                const double b = Bj[k * NU + a];
                const double *lk = Li + k * NC;
                for (int c = 0; c < wj; c++) row[c] += b * lk[c];
                gs += b * lam[k];
            }
            for (int c = 0; c < NU; c++) {
                gs += Rm[a * NU + c] * Ub[j * NU + c];
                J += Ub[j * NU + a] * Rm[a * NU + c] * Ub[j * NU + c];
            }
            g[j * NU + a] = gs;
            for (int c = 0; c < NX; c++) Mx[(j * NU + a) * NX + c] = row[c];
            for (int c = 0; c < (j + 1) * NU; c++) {
                H[(j * NU + a) * NV + c] = row[NX + c];
                H[c * NV + j * NU + a] = row[NX + c];
            }
        }
        for (int a = 0; a < NU; a++)
            for (int c = 0; c < NU; c++) H[(j * NU + a) * NV + j * NU + c] += Rm[a * NU + c];
        memcpy(lamn, lam, NX * sizeof(double));
    }
    cost[0] = J;
}

/* New nodes after a QP step: X_0 = S_0 + dx0, X_{i+1} = F_i + A_i (X_i - S_i) + B_i dU_i */
void rti_nodes(int N, const double *A, const double *B, const double *F, const double *S,
               const double *dU, const double *dx0, double *X)
{
    for (int r = 0; r < NX; r++) X[r] = S[r] + dx0[r];
    for (int i = 0; i < N; i++) {
        const double *Ai = A + i * NX * NX, *Bi = B + i * NX * NU;
        for (int r = 0; r < NX; r++) {
            double s = F[i * NX + r];
            for (int k = 0; k < NX; k++) s += Ai[r * NX + k] * (X[i * NX + k] - S[i * NX + k]);
            for (int k = 0; k < NU; k++) s += Bi[r * NU + k] * dU[i * NU + k];
            X[(i + 1) * NX + r] = s;
        }
    }
}
"""

"""Linearisation along the shooting nodes and O(N^2) condensing (the NumPy route).

At the nodes ``s_0..s_{N-1}`` with controls ``u_0..u_{N-1}`` the map is
linearised, ``F_i = F(s_i, u_i)``, ``A_i = dF/dq``, ``B_i = dF/du`` (one batched
call).  With ``x_0 = s_0 + dx_0`` the linear prediction is

    z_{i+1} = F_i + A_i (z_i - s_i) + B_i du_i,

so that multiple-shooting gaps ``F_i - s_{i+1}`` are carried through.  With
``e_i = C z_i - r_i`` the tracking cost ``sum ||e_i||^2_Q + ||u_i + du_i||^2_R`` is,
up to a constant and a factor 2, the dense QP in the controls

    min 1/2 dU^T H dU + (g + Mx dx_0)^T dU,   H = G^T W G + blkdiag(R),

with ``W = C^T Q C`` and ``G`` the block lower-triangular sensitivity of the
predicted states to dU.  Nothing is formed densely: with the prefix-column
layout ``G_i = dz_i/d(dx_0, dU)`` (``n_x + i n_u`` nonzero columns) the backward
recursions

    Lam_N = W G_N,            Lam_i = W G_i + A_i^T Lam_{i+1}
    lam_N = C^T Q e_N,        lam_i = C^T Q e_i + A_i^T lam_{i+1}

give row block j of (Mx, H) as ``B_j^T Lam_{j+1}`` and ``g_j = B_j^T lam_{j+1} +
R u_j`` (Andersson's O(N^2) condensing; the dense product of
``residuals_and_jacobian`` is the independent check in the tests).
"""

from __future__ import annotations

import numpy as np

__all__ = ["linearise", "rollout", "condense", "nodes"]


def linearise(map_, S: np.ndarray, U: np.ndarray):
    """F_i, A_i, B_i at all nodes in one (batched) call of ``map_.jac``."""
    F, A, B = map_.jac(S, U)
    return (np.ascontiguousarray(F, dtype=float), np.ascontiguousarray(A, dtype=float),
            np.ascontiguousarray(B, dtype=float))


def rollout(map_, s0: np.ndarray, U: np.ndarray):
    """Single shooting: nodes S_0 = s0, S_{i+1} = F(S_i, U_i), then F, A, B at them.

    The rollout calls the map once per stage (values only); the Jacobians come
    from one batched call along the rolled-out nodes.
    """
    N = U.shape[0]
    S = np.empty((N + 1, np.size(s0)))
    S[0] = s0
    for i in range(N):
        S[i + 1] = map_(S[i], U[i])
    F, A, B = linearise(map_, S[:-1], U)
    return S, F, A, B


def _free_response(F, A, S):
    N, nx = F.shape
    Z = np.empty((N + 1, nx))
    Z[0] = S[0]
    for i in range(N):
        Z[i + 1] = F[i] + A[i] @ (Z[i] - S[i])
    return Z


def condense(A, B, F, S, Ub, ref, C, Q, R, W=None):
    """The condensed QP data (H, g, Mx) of one RTI step.

    Parameters
    ----------
    A : (N, n_x, n_x) ndarray
    B : (N, n_x, n_u) ndarray
    F : (N, n_x) ndarray
        Map values at the nodes.
    S : (N + 1, n_x) ndarray
        Nodes (only ``S[:N]`` is used).
    Ub : (N, n_u) ndarray
        Controls at the linearisation point.
    ref : (N, n_y) ndarray
        References of z_1..z_N.
    C, Q, R : ndarray
        Output map and weights of the OCP.
    W : (n_x, n_x) ndarray, optional
        ``C^T Q C`` (computed if not given).

    Returns
    -------
    H : (N n_u, N n_u) ndarray
    g : (N n_u,) ndarray
        Gradient at dU = 0, dx_0 = 0.
    Mx : (N n_u, n_x) ndarray
        The gradient is ``g + Mx dx_0``.
    cost : float
        ``sum ||e_i||^2_Q + ||u_i||^2_R`` of the linear free response (dU = 0, dx_0 = 0).
    """
    N, nx, nu = B.shape
    W = C.T @ Q @ C if W is None else W
    nc = nx + N * nu
    Z = _free_response(F, A, S)
    E = Z[1:] @ C.T - ref
    CQ = C.T @ Q
    G = np.zeros((N + 1, nx, nc))
    G[0, :, :nx] = np.eye(nx)
    for i in range(N):
        w = nx + i * nu
        np.matmul(A[i], G[i, :, :w], out=G[i + 1, :, :w])
        G[i + 1, :, w:w + nu] = B[i]
    nv = N * nu
    H = np.empty((nv, nv))
    g = np.empty(nv)
    Mx = np.empty((nv, nx))
    lam = np.zeros(nx)
    Lam = np.zeros((nx, nc))
    for i in range(N, 0, -1):
        w = nx + i * nu
        Lam = W @ G[i, :, :w] + (A[i].T @ Lam[:, :w] if i < N else 0.0)
        lam = CQ @ E[i - 1] + (A[i].T @ lam if i < N else 0.0)
        j = i - 1
        T = B[j].T @ Lam
        rows = slice(j * nu, i * nu)
        Mx[rows] = T[:, :nx]
        H[rows, :i * nu] = T[:, nx:]
        H[:i * nu, rows] = T[:, nx:].T
        H[rows, rows] += R
        g[rows] = B[j].T @ lam + R @ Ub[j]
    cost = float(np.einsum("ij,jk,ik->", E, Q, E) + np.einsum("ij,jk,ik->", Ub, R, Ub))
    return H, g, Mx, cost


def nodes(A, B, F, S, dU, dx0):
    """The nodes after a QP step: X_0 = s_0 + dx_0, X_{i+1} = F_i + A_i (X_i - s_i) + B_i dU_i."""
    N, nx, nu = B.shape
    dU = np.asarray(dU, float).reshape(N, nu)
    X = np.empty((N + 1, nx))
    X[0] = S[0] + dx0
    for i in range(N):
        X[i + 1] = F[i] + A[i] @ (X[i] - S[i]) + B[i] @ dU[i]
    return X

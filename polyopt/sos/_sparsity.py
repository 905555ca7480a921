"""Correlative and term sparsity: chordal extensions, cliques, support extension.

Correlative sparsity follows Waki, Kim, Kojima & Muramatsu (2006) and Lasserre
(2006): the cliques of a chordal extension of the variable-interaction graph,
which must satisfy the running-intersection property. Term sparsity follows
Wang, Magron & Lasserre, TSSOS (SIAM J. Optim. 31, 2021): a graph on the basis
monomials, edges where a product hits the current support, then a block
closure (connected components) or a chordal extension.
"""

from __future__ import annotations

import numpy as np

from ._monomials import MonomialIndex


def chordal_cliques(adj: np.ndarray) -> list[np.ndarray]:
    """Maximal cliques of a chordal extension by greedy minimum-degree elimination.

    Parameters
    ----------
    adj : ndarray of bool, shape (n, n)
        Symmetric adjacency matrix (diagonal ignored).

    Returns
    -------
    list of ndarray of int
        Maximal cliques, ordered so that the running-intersection property holds
        (reverse elimination order of a perfect elimination ordering).
    """
    g = np.array(adj, dtype=bool)
    n = g.shape[0]
    np.fill_diagonal(g, False)
    alive = np.ones(n, dtype=bool)
    found = []
    for _ in range(n):
        deg = np.where(alive, (g & alive[None, :]).sum(axis=1), n + 1)
        v = int(np.argmin(deg))
        nb = np.flatnonzero(g[v] & alive)
        g[np.ix_(nb, nb)] = True
        g[nb, nb] = False
        found.append(np.concatenate([[v], nb]))
        alive[v] = False
    sets = [frozenset(c.tolist()) for c in found]
    maximal = []
    for i, s in enumerate(sets):
        if any(s < t for t in sets) or any(s == t for t in sets[:i]):
            continue
        maximal.append(np.array(sorted(s), dtype=np.int64))
    maximal.reverse()
    return maximal


def has_running_intersection(cliques: list[np.ndarray]) -> bool:
    """True if each clique's intersection with all earlier ones lies in one earlier clique."""
    seen: set[int] = set()
    for k, c in enumerate(cliques):
        s = set(c.tolist())
        inter = s & seen
        if k and inter and not any(inter <= set(cliques[j].tolist()) for j in range(k)):
            return False
        seen |= s
    return True


def interaction_graph(nvars: int, objective_exps: np.ndarray, constraint_vars: list[np.ndarray]) -> np.ndarray:
    """Variables linked when they share an objective monomial or a constraint."""
    adj = np.zeros((nvars, nvars), dtype=bool)
    for row in objective_exps:
        v = np.flatnonzero(row)
        adj[np.ix_(v, v)] = True
    for v in constraint_vars:
        adj[np.ix_(v, v)] = True
    np.fill_diagonal(adj, False)
    return adj


def correlative_cliques(nvars: int, objective_exps: np.ndarray, constraint_vars: list[np.ndarray]):
    """Cliques for correlative sparsity, with the running-intersection property checked.

    Raises
    ------
    RuntimeError
        If the cliques fail the running-intersection property (a bug, never silent).
    """
    cliques = chordal_cliques(interaction_graph(nvars, objective_exps, constraint_vars))
    if not has_running_intersection(cliques):
        raise RuntimeError("correlative cliques fail the running-intersection property.")
    return cliques


def assign_to_clique(variables: np.ndarray, cliques: list[np.ndarray]) -> int:
    """Index of the smallest clique holding all ``variables``."""
    best, size = -1, None
    for k, c in enumerate(cliques):
        if np.all(np.isin(variables, c)) and (size is None or c.size < size):
            best, size = k, c.size
    if best < 0:
        raise RuntimeError(f"no clique holds variables {variables.tolist()}.")
    return best


def term_blocks(basis: np.ndarray, mult_exps: np.ndarray, support: MonomialIndex, method: str):
    """Blocks of one Gram matrix under term sparsity.

    Parameters
    ----------
    basis : ndarray, shape (k, n)
        Monomial basis of the block.
    mult_exps : ndarray, shape (T, n)
        Support of the multiplier (the constant row for a moment matrix).
    support : MonomialIndex
        The current support set.
    method : {"block", "chordal"}
        Block closure (connected components) or chordal extension (maximal cliques).

    Returns
    -------
    list of ndarray of int
        Index sets into ``basis``; together they cover every basis monomial.
    """
    k = basis.shape[0]
    iu, ju = np.triu_indices(k)
    sums = basis[iu] + basis[ju]
    hit = np.zeros(iu.size, dtype=bool)
    for e in mult_exps:
        hit |= support.find(sums + e) >= 0
    adj = np.zeros((k, k), dtype=bool)
    adj[iu[hit], ju[hit]] = True
    adj |= adj.T
    if method == "chordal":
        return chordal_cliques(adj)
    return connected_components(adj)


def connected_components(adj: np.ndarray) -> list[np.ndarray]:
    """Connected components of an undirected graph (one per isolated vertex too)."""
    from scipy.sparse.csgraph import connected_components as cc

    ncomp, labels = cc(adj.astype(np.int8), directed=False)
    return [np.flatnonzero(labels == c) for c in range(ncomp)]

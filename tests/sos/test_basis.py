"""Newton-polytope basis, monomial index and chordal sparsity."""

import numpy as np
import pytest

from polyopt.sos import Polynomial, chordal_cliques, has_running_intersection, newton_basis
from polyopt.sos._monomials import MonomialIndex, monomials_up_to


def _rows(a):
    return {tuple(r) for r in np.asarray(a)}


def test_motzkin_half_newton_polytope():
    # Reznick (1978): (1/2) New(Motzkin) holds exactly 1, xy, x^2 y, x y^2.
    support = np.array([[4, 2], [2, 4], [2, 2], [0, 0]])
    assert _rows(newton_basis(support, 3)) == {(0, 0), (1, 1), (2, 1), (1, 2)}


@pytest.mark.parametrize("seed", range(5))
def test_newton_basis_keeps_every_monomial_of_a_true_sos(seed):
    # p = sum q_k^2 with random sparse q_k: the support of each q_k must survive
    # (Reznick 1978, Thm. 1) -- an independent check of "never drops a needed monomial".
    rng = np.random.default_rng(seed)
    cand = monomials_up_to(3, 3)
    qs = []
    for _ in range(3):
        rows = cand[rng.choice(cand.shape[0], 4, replace=False)]
        qs.append(Polynomial(rows, rng.standard_normal(4)))
    p = sum((q * q for q in qs), Polynomial.constant(1.0, 3))
    basis = _rows(newton_basis(p.exponents, 3))
    for q in qs:
        assert _rows(q.exponents) <= basis


def test_monomial_index_exact_lookup_both_paths():
    table = monomials_up_to(4, 3)
    idx = MonomialIndex(table)
    np.testing.assert_array_equal(idx.find(table[::-1]), np.arange(table.shape[0])[::-1])
    assert idx.find(np.array([[4, 0, 0, 0], [0, 0, 0, 5]])).tolist() == [-1, -1]
    wide = monomials_up_to(70, 1)  # 70 variables: the dictionary path
    widx = MonomialIndex(wide)
    assert not widx._fast
    np.testing.assert_array_equal(widx.find(wide), np.arange(71))


def test_chordal_cliques_of_a_cycle():
    # A 5-cycle needs two chords: any minimal chordal extension has 3 triangles.
    adj = np.zeros((5, 5), dtype=bool)
    for i in range(5):
        adj[i, (i + 1) % 5] = adj[(i + 1) % 5, i] = True
    cliques = chordal_cliques(adj)
    assert len(cliques) == 3 and all(c.size == 3 for c in cliques)
    assert has_running_intersection(cliques)
    covered = {(int(a), int(b)) for c in cliques for a in c for b in c}
    assert all((i, (i + 1) % 5) in covered for i in range(5))


def test_running_intersection_detects_a_violation():
    bad = [np.array([0, 1]), np.array([2, 3]), np.array([1, 2])]
    assert not has_running_intersection(bad)

"""refimpl.cycles and the linalg helpers the three parts share: literal graphs, brute force
and dense linear algebra as the expected values."""

import itertools

import numpy as np
import pytest
import scipy.sparse as sps

from refimpl import cycles, families, linalg

EPS = np.finfo(float).eps


def _incidence(n_nodes, tail, head):
    m = len(tail)
    return sps.csr_matrix((np.r_[-np.ones(m), np.ones(m)],
                           (np.r_[np.arange(m), np.arange(m)], np.r_[tail, head])),
                          shape=(m, n_nodes))


def test_spanning_forests_on_two_components():
    # square 0-1-2-3-0 with a diagonal 0-2, and a separate edge 4-5
    u = np.array([0, 1, 2, 3, 0, 4])
    v = np.array([1, 2, 3, 0, 2, 5])
    eid = np.arange(6)
    tree, roots, labels = cycles.bfs_spanning_forest(6, u, v, eid)
    np.testing.assert_array_equal(roots, [0, 4])
    np.testing.assert_array_equal(labels, [0, 0, 0, 0, 1, 1])
    assert len(tree) == 4 and 5 in tree  # nV − #components edges, the lone edge included
    # BFS from 0 reaches 1, 3 and 2 directly: the tree edges are 0-1, 0-3 and 0-2
    assert set(tree) == {0, 3, 4, 5}
    mst = cycles.min_id_spanning_forest(cycles.min_id_graph(u, v, eid, 6))
    assert set(mst) == {0, 1, 2, 5}  # least ids: 0-1, 1-2, 2-3, and 4-5
    # repeated pairs keep the smaller id, self loops are dropped
    g = cycles.min_id_graph(np.array([0, 1, 2]), np.array([1, 0, 2]), np.array([7, 3, 1]), 3)
    assert g.nnz == 1 and g[0, 1] == 4.0


def test_tree_cycles_and_transport_on_a_square():
    tail = np.array([0, 1, 2, 0])
    head = np.array([1, 2, 3, 3])  # edge 3 runs 0 -> 3
    D = _incidence(4, tail, head)
    tree = np.array([0, 1, 2])
    Z = cycles.tree_cycles(D, tree, np.array([0]), np.array([3]), tail[[3]], head[[3]])
    # closing edge 0 -> 3 (+1), back along the tree 3 -> 2 -> 1 -> 0 (each against its edge)
    np.testing.assert_array_equal(Z[:, 0], [-1, -1, -1, 1])
    assert np.abs(D.T @ Z).max() == 0  # a cycle: no boundary
    phase = np.array([0.1, 0.2, 0.3, 9.0])
    a = cycles.tree_transport(D, tree, np.array([0]), phase)
    np.testing.assert_allclose(a, [0.0, 0.1, 0.3, 0.6], rtol=0, atol=4 * EPS)


def test_closest_lattice_is_the_brute_force_minimum():
    rng = np.random.default_rng(3)
    for k in (1, 2, 3, 9):
        B = rng.normal(size=(k, k))
        Sinv = B @ B.T + 0.1 * np.eye(k)
        t0, base = rng.normal(size=k) * 7, rng.normal(size=k)
        j = cycles.closest_lattice(t0, base, Sinv, period=1.5)

        def cost(J):
            d = 1.5 * np.asarray(J) + base - t0
            return d @ Sinv @ d

        if k <= 3:
            j0 = np.rint((t0 - base) / 1.5)
            best = min(itertools.product(*[range(int(x) - 3, int(x) + 4) for x in j0]), key=cost)
            assert cost(j) == pytest.approx(cost(best), rel=1e-12)
        else:  # coordinate descent: no single step improves
            for i, s in itertools.product(range(k), (-1, 1)):
                J = j.copy()
                J[i] += s
                assert cost(J) >= cost(j) - 1e-9


@pytest.mark.parametrize("weighted", [False, True])
def test_least_norm_adjustment_against_the_dense_kkt_solution(weighted):
    rng = np.random.default_rng(5)
    n, m, k = 30, 12, 3
    C = sps.csr_matrix(rng.normal(size=(m, n)) * (rng.random((m, n)) < 0.3) + np.eye(m, n))
    b = rng.normal(size=m)
    Z = rng.normal(size=(n, k))
    base, period = rng.normal(size=k), 0.7
    winv = rng.uniform(0.5, 2.0, n) if weighted else None
    x, x0, j = cycles.least_norm_adjustment(C, b, Z, base, period, winv)
    W = np.diag(1.0 / winv) if weighted else np.eye(n)
    A = np.vstack([C.toarray(), Z.T])
    rhs = np.r_[b, base + period * j]
    Wi = np.linalg.inv(W)
    want = Wi @ A.T @ np.linalg.solve(A @ Wi @ A.T, rhs)  # least-norm solution of A x = rhs
    np.testing.assert_allclose(x, want, rtol=0, atol=1e-10 * np.abs(want).max())
    np.testing.assert_allclose(C @ x0, b, atol=1e-10)
    # every other lattice point gives a larger norm
    for dj in itertools.product((-1, 0, 1), repeat=k):
        if any(dj):
            r = np.r_[b, base + period * (j + np.array(dj))]
            y = Wi @ A.T @ np.linalg.solve(A @ Wi @ A.T, r)
            assert y @ W @ y > x @ W @ x


def test_smallest_eigenpairs_against_dense():
    m = families.icosphere(1)
    from refimpl import scalar

    A = scalar.cotan_laplacian(m)
    M = scalar.mass_matrix(m, "barycentric")
    w_dense = np.sort(np.linalg.eigvals(np.linalg.solve(M.toarray(), A.toarray())).real)
    v0 = np.ones(m.n_vertices)
    w, X = linalg.smallest_eigenpairs(A, M, -0.1, 6, v0=v0, info=(info := {}))
    np.testing.assert_allclose(w, w_dense[:6], rtol=0, atol=1e-10 * w_dense[6])
    np.testing.assert_allclose(A @ X, (M @ X) * w, atol=1e-9)
    assert info["solves"] > 0 and info["backend"] in ("splu", "cholmod")
    lam = linalg.smallest_eigenpairs(A, M, -0.1, 6, v0=v0, opinv=None, vectors=False)
    np.testing.assert_allclose(lam, w_dense[:6], rtol=0, atol=1e-10 * w_dense[6])
    assert linalg.count_eigenvalues_below(A, M, 0.5 * (w_dense[3] + w_dense[4])) == 4


def test_pinned_solve_and_diag_csr():
    m = families.icosphere(1)
    from refimpl import scalar

    L = scalar.cotan_laplacian(m)
    rng = np.random.default_rng(0)
    b = rng.normal(size=m.n_vertices)
    b -= b.mean()
    x = linalg.pinned_solve(L, b, np.array([0]))
    assert x[0] == 0.0
    np.testing.assert_allclose(L @ x, b, atol=1e-12 * np.abs(b).max())
    S = linalg.principal_submatrix(L, np.arange(1, m.n_vertices))
    np.testing.assert_array_equal(S.toarray(), L.toarray()[1:, 1:])
    D = linalg.diag_csr(np.array([1.0, 2.0, 3.0]), np.complex128)
    assert D.dtype == np.complex128 and D.has_sorted_indices
    np.testing.assert_array_equal(D.toarray(), np.diag([1, 2, 3]))


def test_one_set_of_trivial_connection_errors():
    from refimpl import face, vertex

    assert face.IndexSumError is vertex.IndexSumError is cycles.IndexSumError
    assert (face.UnrepresentableSingularityError is vertex.UnrepresentableSingularityError
            is cycles.UnrepresentableSingularityError)
    assert face.TrivialConnection is vertex.TrivialConnection is cycles.TrivialConnection
    assert issubclass(vertex.IndexSumError, vertex.SingularitySpecError)
    assert issubclass(face.IndexSumError, face.SingularityError)
    assert issubclass(vertex.SingularitySpecError, ValueError)

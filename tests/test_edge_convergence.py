"""Convergence against analytic ground truth (DESIGN.md): rates fitted over 4 levels."""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse.linalg as ssla

from refimpl import families
from refimpl import edge as E
from refimpl.edge.derham import TRIANGLE_RULES

LEVELS = (1, 2, 3, 4)


def _rate(h, err):
    return np.polyfit(np.log(h), np.log(err), 1)[0]


@pytest.fixture(scope="module")
def spheres():
    return [families.icosphere(L) for L in LEVELS]


def _nonlinear(X):
    return np.stack([np.sin(2 * X[:, 1]) + X[:, 2] ** 2, np.cos(3 * X[:, 0]),
                     X[:, 0] * X[:, 1] * np.exp(X[:, 2])], 1)


def _l2_error(m, field, c):
    """‖Whitney(c) − P_t u‖ over the flat faces, degree-4 rule (P_t: projection on the
    face plane)."""
    B, w = TRIANGLE_RULES[4]
    f = np.arange(m.n_faces)
    n = m.face_normals
    total = 0.0
    for q in range(len(w)):  # six quadrature points
        Bq = np.broadcast_to(B[q], (m.n_faces, 3))
        X = np.einsum("fk,fkc->fc", Bq, m.V[m.F])
        u = field(X)
        u = u - np.einsum("fi,fi->f", u, n)[:, None] * n
        d = E.whitney(m, c, f, Bq) - u
        total += w[q] * np.sum(m.face_areas * np.einsum("fi,fi->f", d, d))
    return np.sqrt(total)


def test_de_rham_whitney_first_order_in_l2(spheres):
    h = [m.mean_edge_length for m in spheres]
    err = [_l2_error(m, _nonlinear, E.de_rham(m, _nonlinear, points=2)) for m in spheres]
    rate = _rate(h, err)
    assert 0.9 <= rate <= 1.3, (rate, err)  # lowest-order Nédélec: O(h) in L2


def test_killing_field_is_reproduced_exactly(spheres):
    killing = lambda X: np.stack([-X[:, 1], X[:, 0], np.zeros(len(X))], 1)  # noqa: E731
    for m in spheres:
        c = E.de_rham(m, killing)  # midpoint rule, as in the notes: exact for linear fields
        assert _l2_error(m, killing, c) <= 1e-13


def test_hodge_laplacian_spectrum_on_icospheres(spheres):
    """M c = λ ⋆1 c: l(l+1) with multiplicity 2(2l+1), no kernel (genus 0), O(h²)."""
    errs, h = [], []
    for m in spheres:
        M, S1 = E.hodge_laplacian_1(m), E.star1(m)
        w = np.sort(ssla.eigsh(M, k=17, M=S1, sigma=-0.5, which="LM")[0])
        assert w[0] > 1.5  # no harmonic 1-forms on the sphere
        exact = np.array([2.0] * 6 + [6.0] * 10)  # l = 1 (×6), l = 2 (×10)
        errs.append(np.abs(w[:16] - exact).max())
        h.append(m.mean_edge_length)
        # the clusters are separated on both sides: multiplicity exactly 6, then exactly 10
        # (the 17th eigenvalue belongs to l = 3, 12; measured 9.28 at level 1, 11.95 at 4)
        assert w[6] - w[5] > 2.0 and w[16] - w[15] > 2.0
    assert errs[-1] < 0.01
    assert 1.8 <= _rate(h, errs) <= 2.3, errs


def test_spectrum_on_irregular_delaunay_sphere():
    m = families.delaunay_sphere(3000, seed=1)
    assert (E.star1(m).diagonal() > 0).all()  # the convex hull is Delaunay: ⋆1 > 0
    w = np.sort(ssla.eigsh(E.hodge_laplacian_1(m), k=16, M=E.star1(m), sigma=-0.5,
                           which="LM")[0])
    assert np.abs(w[:6] - 2).max() < 0.05 and np.abs(w[6:] - 6).max() < 0.15


def test_spectrum_breaks_down_with_an_indefinite_star1():
    """Move vertices of a coarse sphere tangentially until some cot α + cot β < 0: ⋆1 is
    indefinite and M c = λ ⋆1 c acquires negative eigenvalues (M itself stays PSD). The
    barycentric star stays positive and the spectrum stays positive."""
    m = families.icosphere(2)
    rng = np.random.default_rng(0)
    V = np.asarray(m.V) + 0.25 * m.mean_edge_length * rng.normal(size=m.V.shape)
    m = m.with_vertices(V / np.linalg.norm(V, axis=1, keepdims=True))
    s1 = E.star1(m).diagonal()
    assert (s1 < 0).any()
    if (m.circumcentric_areas <= 0).any():
        pytest.fail("perturbation too strong: ⋆0 must stay positive for this demonstration")
    M = E.hodge_laplacian_1(m).toarray()
    assert np.linalg.eigvalsh(M).min() > -1e-10 * np.abs(M).max()
    lam = sla.eigvals(M, np.diag(s1))
    assert (lam.real < -1e-6).any()
    lam_b = sla.eigh(E.hodge_laplacian_1(m, "barycentric").toarray(),
                     E.star1(m, "barycentric").toarray(), eigvals_only=True)
    assert lam_b.min() > 0


def _edge_index(m, a, b):
    E_ = m.edges
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = E_[:, 0] * m.n_vertices + E_[:, 1]
    idx = np.searchsorted(key, lo * m.n_vertices + hi)
    assert np.array_equal(key[idx], lo * m.n_vertices + hi)
    return idx, np.where(a < b, 1.0, -1.0)


def test_torus_harmonic_norms_converge():
    R, r = 1.0, 0.4
    exact = (4 * np.pi**2 * r / np.sqrt(R * R - r * r), 4 * np.pi**2 * np.sqrt(R * R - r * r) / r)
    h, errs = [], []
    for n in LEVELS:
        n_major, n_minor = 12 * 2**n, 6 * 2**n
        m = families.torus(R, r, n_major, n_minor)
        H = E.harmonic_basis(m, orthonormal=False)
        assert H.shape[1] == 2
        if n == LEVELS[0]:  # kernel of M itself (dense, 864 edges): exactly 2, then a gap
            w = np.linalg.eigvalsh(E.hodge_laplacian_1(m).toarray())
            assert (np.abs(w) <= 1e-12 * np.abs(w).max()).sum() == 2
            assert w[2] > 1e-5 * np.abs(w).max()  # measured 8.9e-4 (nulls at 1.7e-16)
        periods = []
        for loop in (np.arange(n_major) * n_minor, np.arange(n_minor)):  # around u, around v
            idx, sg = _edge_index(m, loop, np.roll(loop, -1))
            periods.append(sg @ H[idx])
        P = np.array(periods)
        s1 = E.star1(m).diagonal()
        got = []
        for target in ([2 * np.pi, 0.0], [0.0, 2 * np.pi]):  # classes of dφ and of the dθ form
            hh = H @ np.linalg.solve(P, target)
            got.append(hh @ (s1 * hh))
        h.append(m.mean_edge_length)
        errs.append(np.abs(np.array(got) / exact - 1))
    errs = np.array(errs)
    assert errs[-1].max() < 1e-3
    for k in range(2):
        assert 1.8 <= _rate(h, errs[:, k]) <= 2.3, errs[:, k]

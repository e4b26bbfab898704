"""refimpl/edge/whitney.py: Whitney interpolation (notes Part II §2, Eq. 16) and the Whitney
mass of 1-forms, against hand-computed tables on one triangle and the exact identities of the
Whitney complex on irregular meshes.

Already covered elsewhere (not repeated here): the per-face 3 × 3 identity of edge
circulations by Gauss quadrature, degrees 0 and 2, the Killing field, the mass on constant
fields and the texture variant (tests/test_edge_dec.py); first-order L2 convergence of de Rham
+ Whitney (tests/test_edge_convergence.py); relabelling invariance (tests/test_relabeling.py).
"""

import numpy as np
import pytest

from refimpl import TriMesh
from refimpl import edge as E

from _zoo import named  # tests/ is on sys.path

EPS = np.finfo(float).eps

# the right triangle p0 = (0, 0), p1 = (1, 0), p2 = (0, 1) in the plane z = 0
TRI_V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def _hand_basis(x, y):
    """W_ij = α_i ∇α_j − α_j ∇α_i with α0 = 1 − x − y, α1 = x, α2 = y, ∇α0 = (−1, −1),
    ∇α1 = (1, 0), ∇α2 = (0, 1), worked out by hand, per canonical edge (i < j)."""
    return {(0, 1): (1 - y, x), (0, 2): (y, 1 - x), (1, 2): (-y, x)}


@pytest.mark.parametrize("faces", [[[0, 1, 2]], [[1, 2, 0]], [[0, 2, 1]]],
                         ids=["ccw", "ccw-rotated", "clockwise"])
def test_single_triangle_basis_table(faces):
    """The basis field of each canonical edge at the corners, the edge midpoints and the
    centroid equals the hand table, whatever corner the face starts at and whichever way it
    is oriented (the canonical edge direction i → j, not the face, fixes the sign)."""
    m = TriMesh(TRI_V, np.array(faces))
    F = np.asarray(m.F)[0]
    pts = {"p0": (0, 0), "p1": (1, 0), "p2": (0, 1), "m01": (.5, 0), "m12": (.5, .5),
           "m02": (0, .5), "centroid": (1 / 3, 1 / 3)}
    for label, (x, y) in pts.items():
        # barycentric coordinates of (x, y) for the corners in the face's own order
        alpha = {0: 1 - x - y, 1: x, 2: y}
        B = np.array([[alpha[int(v)] for v in F]])
        W = E.whitney_basis(m, np.array([0]), B)[0]  # (3 local edges, 3)
        want = _hand_basis(x, y)
        for k in range(3):
            i, j = (int(v) for v in np.asarray(m.edges)[np.asarray(m.face_edges)[0, k]])
            np.testing.assert_allclose(W[k], [*want[(i, j)], 0.0], atol=4 * EPS,
                                       err_msg=f"{label}, edge ({i}, {j})")


def test_single_triangle_whitney_mass_table():
    """∫_t W_a · W_b dA on the right triangle (area ½; ∫x = ∫y = 1/6, ∫x² = ∫y² = 1/12 by
    hand): (0,1)·(0,1) = ∫(1−y)² + x² = 1/3, (0,1)·(0,2) = ∫(1−y)y + x(1−x) = 1/6,
    (1,2)·(1,2) = ∫y² + x² = 1/6, (0,1)·(1,2) = ∫−(1−y)y + x² = 0, (0,2)·(1,2) = 0.
    Canonical edge order (0,1), (0,2), (1,2)."""
    want = np.array([[1 / 3, 1 / 6, 0.0], [1 / 6, 1 / 3, 0.0], [0.0, 0.0, 1 / 6]])
    for faces in ([[0, 1, 2]], [[0, 2, 1]]):
        m = TriMesh(TRI_V, np.array(faces))
        assert [tuple(e) for e in np.asarray(m.edges)] == [(0, 1), (0, 2), (1, 2)]
        np.testing.assert_allclose(E.whitney_mass_matrix(m).toarray(), want, atol=4 * EPS)
    # a rigid motion and a scale s: the mass is dimensionless (∫ |1/length|² dA)
    R = np.array([[0.0, -1, 0], [0.6, 0, 0.8], [-0.8, 0, 0.6]])
    m = TriMesh(3.0 * TRI_V @ R.T + [1.0, 2.0, 3.0], np.array([[0, 1, 2]]))
    np.testing.assert_allclose(E.whitney_mass_matrix(m).toarray(), want, atol=16 * EPS)


def test_single_triangle_interpolant_of_a_cochain():
    """c = (c01, c02, c12) = (2, −1, 3): by hand u = 2 (1−y, x) − (y, 1−x) + 3 (−y, x)
    = (2 − 6y, 6x − 1), whose curl ∂x u_y − ∂y u_x = 12 times |t| = ½ is the circulation
    0 → 1 → 2 → 0, c01 + c12 − c02 = 6 (Stokes, d1)."""
    m = TriMesh(TRI_V, np.array([[0, 1, 2]]))
    c = np.array([2.0, -1.0, 3.0])
    rng = np.random.default_rng(0)
    B = rng.dirichlet(np.ones(3), size=20)
    x, y = B[:, 1], B[:, 2]
    u = E.whitney(m, c, np.zeros(20, dtype=np.int64), B)
    np.testing.assert_allclose(u, np.stack([2 - 6 * y, 6 * x - 1, 0 * x], 1), atol=16 * EPS)
    assert (E.d1(m) @ c)[0] == 6.0


# ---------------------------------------------------------------------------------------------
# identities of the Whitney complex on irregular meshes (exact up to rounding)
# ---------------------------------------------------------------------------------------------

MESHES = ["sphere", "torus", "genus2", "disk"]  # jittered (tests/_zoo.py): no symmetry left


def _p1_gradients(m):
    """∇α_i per face and corner, (nF, 3, 3): n × (p_k − p_j) / (2|t|) for the corner i
    opposite the edge j → k (counter-clockwise), from the positions alone."""
    P = np.asarray(m.V)[np.asarray(m.F)]
    n = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    twice_area = np.linalg.norm(n, axis=1)
    n = n / twice_area[:, None]
    opp = P[:, [2, 0, 1]] - P[:, [1, 2, 0]]  # corner i: p_{i+2} − p_{i+1}
    return np.cross(n[:, None, :], opp) / twice_area[:, None, None]


@pytest.mark.parametrize("name", MESHES)
def test_whitney_of_d0_is_the_gradient_of_the_p1_interpolant(name):
    """W(d0 f) = ∇(P1 f) in every face, at every point (the Whitney complex commutes with d):
    the interpolant of an exact 1-form is the constant P1 gradient Σ_i f_i ∇α_i."""
    m = named(name)
    rng = np.random.default_rng(1)
    f = rng.standard_normal(m.n_vertices)
    grad = np.einsum("tk,tkc->tc", f[np.asarray(m.F)], _p1_gradients(m))
    for seed in range(3):
        B = np.random.default_rng(seed).dirichlet(np.ones(3), size=m.n_faces)
        u = E.whitney(m, E.d0(m) @ f, np.arange(m.n_faces), B)
        scale = np.abs(grad).max()
        assert np.abs(u - grad).max() <= 64 * EPS * scale


@pytest.mark.parametrize("name", MESHES)
def test_tangential_component_on_each_edge_is_the_cochain_value(name):
    """On edge e = (i, j) the tangential component of W_e is (α_i + α_j)/|e| = 1/|e| and that of
    the other two basis fields 0, so u · t = c_e / |e| at every point of the edge, seen from
    either face: the circulation along the edge is c_e, pointwise (de Rham ∘ Whitney = id)."""
    m = named(name)
    c = np.random.default_rng(2).standard_normal(m.n_edges)
    F, fe = np.asarray(m.F), np.asarray(m.face_edges)
    V, edges = np.asarray(m.V), np.asarray(m.edges)
    t = V[edges[:, 1]] - V[edges[:, 0]]
    t /= np.linalg.norm(t, axis=1)[:, None]
    want = c / np.asarray(m.edge_lengths)
    f = np.arange(m.n_faces)
    for k in range(3):  # local edge k, opposite corner k, runs between corners k+1 and k+2
        for s in (0.0, 0.21, 0.5, 0.93, 1.0):
            B = np.zeros((m.n_faces, 3))
            B[:, (k + 1) % 3], B[:, (k + 2) % 3] = 1 - s, s
            u = E.whitney(m, c, f, B)
            got = np.einsum("fi,fi->f", u, t[fe[:, k]])
            assert np.abs(got - want[fe[:, k]]).max() <= 32 * EPS * np.abs(want).max()
    assert np.array_equal(edges[fe[:, 0]], np.sort(F[:, [1, 2]], axis=1))  # the layout used


@pytest.mark.parametrize("name", MESHES)
def test_curl_of_the_interpolant_is_d1_over_the_area(name):
    """The interpolant is affine in each face; its curl (n · ∇ × u, from the exact values at
    the three corners) is (d1 c)_t / |t|: W(d1 c) = d(W c) for the 2-form Whitney map."""
    m = named(name)
    c = np.random.default_rng(3).standard_normal(m.n_edges)
    nF = m.n_faces
    fr = np.asarray(m.face_frames)  # (nF, 2, 3): e1, e2
    P = np.asarray(m.V)[np.asarray(m.F)]
    X = np.einsum("fkc,fac->fka", P - P[:, :1], fr)  # corner positions in the frame (nF, 3, 2)
    U = np.stack([np.einsum("fc,fac->fa", E.whitney(m, c, np.arange(nF), np.eye(3)[[k] * nF]),
                            fr) for k in range(3)], axis=1)  # corner values in the frame
    # affine u = u0 + J x: J from the two edge differences (a 2 × 2 solve per face)
    dX = X[:, 1:] - X[:, :1]
    dU = U[:, 1:] - U[:, :1]
    J = np.linalg.solve(dX, dU).transpose(0, 2, 1)  # J[f, a, b] = ∂u_a/∂x_b
    curl = J[:, 1, 0] - J[:, 0, 1]
    want = (E.d1(m) @ c) / np.asarray(m.face_areas)
    assert np.abs(curl - want).max() <= 1e-10 * np.abs(want).max()


def test_whitney_mass_is_the_l2_norm_of_the_interpolant():
    """cᵀ ⋆1^W c equals ∫ |W c|² dA computed here by the degree-2 Gauss rule on each face
    (the interpolant is affine, its square quadratic: the 3 edge-midpoint rule is exact)."""
    m = named("genus2")
    c = np.random.default_rng(4).standard_normal(m.n_edges)
    mids = np.array([[0, .5, .5], [.5, 0, .5], [.5, .5, 0]])
    f = np.arange(m.n_faces)
    sq = sum(np.einsum("fi,fi->f", u, u) for u in
             (E.whitney(m, c, f, np.broadcast_to(b, (m.n_faces, 3))) for b in mids)) / 3
    want = float(sq @ np.asarray(m.face_areas))
    got = float(c @ (E.whitney_mass_matrix(m) @ c))
    assert abs(got - want) <= 1e-12 * want

"""The basis Ψ_i: interpolation, continuity, covariant derivative, first-order operators, the
energies of Eq. 5/6; and the discontinuity of Zhang et al.'s interpolation (Eq. 22–24)."""

import numpy as np
import pytest

from refimpl import TriMesh, families, vertex
from refimpl.vertex import basis as B


def _random_field(m, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=m.n_vertices) + 1j * rng.normal(size=m.n_vertices)


@pytest.fixture(scope="module")
def sphere():
    return families.delaunay_sphere(300, seed=11)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_interpolates_vertex_values(sphere, n):
    u = _random_field(sphere)
    a = B.face_transitions(sphere, n)
    for c in range(3):
        bary = np.zeros((sphere.n_faces, 3))
        bary[:, c] = 1
        val = B.evaluate(sphere, u, n, np.arange(sphere.n_faces), bary)
        np.testing.assert_allclose(np.exp(-1j * a[:, c]) * val, u[sphere.F[:, c]], atol=1e-14)


@pytest.mark.parametrize("n", [1, 2, 4, 6])
def test_continuous_across_every_edge(sphere, n):
    u = _random_field(sphere, n)
    j = B.edge_jump(sphere, u, n, samples=4)
    assert j["connection"] < 1e-12
    if n == 1:
        assert j["hinge"] > 1e-4  # the connection is not the hinge map: O(K) jump


def test_continuity_on_shared_mesh_with_boundary(shared_meshes):
    m = TriMesh.from_file(shared_meshes / "camelhead.off")
    u = _random_field(m, 3)
    assert B.edge_jump(m, u, 1, samples=3)["connection"] < 1e-12


def test_hinge_jump_vanishes_under_refinement():
    jumps, h = [], []
    for L in (1, 2, 3):
        m = families.icosphere(L)
        u, _ = vertex.smoothest_field(m, 1)
        jumps.append(B.edge_jump(m, u, 1)["hinge"])
        h.append(m.mean_edge_length)
    p = np.polyfit(np.log(h), np.log(jumps), 1)[0]
    assert p > 1.5, (p, jumps)


def test_covariant_derivative_matches_finite_differences(sphere):
    """∇_w u = du(w) − i η(w) u with η the uniform Whitney connection (chapter 03 §3)."""
    n = 2
    u = _random_field(sphere, 5)
    rng = np.random.default_rng(1)
    faces = rng.integers(0, sphere.n_faces, 50)
    bary = rng.dirichlet([2, 2, 2], 50)
    D = B.covariant_derivative(sphere, u, n, faces, bary)
    P = sphere.V[sphere.F[faces]]
    fr = sphere.face_frames[faces]
    K = n * vertex.face_curvature(sphere)[faces]
    from refimpl._generated import p1
    G = p1.p1_hat_gradients(P)
    h = 1e-6
    for col in range(2):
        w = fr[:, col]
        dphi = np.einsum("mci,mi->mc", G, w)  # barycentric velocity along w
        up = B.evaluate(sphere, u, n, faces, bary + h * dphi)
        dn = B.evaluate(sphere, u, n, faces, bary - h * dphi)
        du = (up - dn) / (2 * h)
        ph = bary
        eta = (K / 3) * sum(ph[:, (k + 1) % 3] * dphi[:, (k + 2) % 3]
                            - ph[:, (k + 2) % 3] * dphi[:, (k + 1) % 3] for k in range(3))
        ref = du - 1j * eta * B.evaluate(sphere, u, n, faces, bary)
        np.testing.assert_allclose(D[:, col], ref, atol=1e-7 * np.abs(ref).max())


@pytest.mark.parametrize("n", [1, 2, 4])
def test_frame_rotation_covariance(sphere, n):
    """§4.1: under a rotation of the frames by β, ∂u is an (n−1)-field and ∂̄u an (n+1)-field."""
    u = _random_field(sphere, 7)
    rng = np.random.default_rng(2)
    faces = np.arange(sphere.n_faces)
    bary = rng.dirichlet([1, 1, 1], sphere.n_faces)
    beta = rng.uniform(-np.pi, np.pi, sphere.n_faces)
    p0 = B.derivative_parts(sphere, u, n, faces, bary)
    p1_ = B.derivative_parts(sphere, u, n, faces, bary, frame_rotation=beta)
    scale = np.abs(p0["dz"]).max() + np.abs(p0["dzbar"]).max()
    np.testing.assert_allclose(p1_["dz"], np.exp(-1j * (n - 1) * beta) * p0["dz"], atol=1e-12 * scale)
    np.testing.assert_allclose(p1_["dzbar"], np.exp(-1j * (n + 1) * beta) * p0["dzbar"],
                               atol=1e-12 * scale)
    if n == 1:
        for key in ("div", "curl"):
            np.testing.assert_allclose(p1_[key], p0[key], atol=1e-12 * scale)
        assert np.abs(p1_["div_reflected"] - p0["div_reflected"]).max() > 1e-3 * scale


def test_div_curl_of_planar_fields():
    """Flat disk: u = x + iy (div 2, curl 0) and the rotation field i(x + iy) (div 0, curl 2)."""
    m = families.flat_disk(5)
    ex = vertex.world_to_vertex(m, np.tile([1.0, 0, 0], (m.n_vertices, 1)))
    z = m.V[:, 0] + 1j * m.V[:, 1]
    rng = np.random.default_rng(3)
    faces = rng.integers(0, m.n_faces, 40)
    bary = rng.dirichlet([1, 1, 1], 40)
    for w, div, curl in ((z, 2.0, 0.0), (1j * z, 0.0, 2.0)):
        parts = B.derivative_parts(m, w * ex, 1, faces, bary)
        np.testing.assert_allclose(parts["div"], div, atol=1e-12)
        np.testing.assert_allclose(parts["curl"], curl, atol=1e-12)
        np.testing.assert_allclose(parts["dz"], 0.5 * (div + 1j * curl), atol=1e-12)
        np.testing.assert_allclose(parts["dzbar"], 0.0, atol=1e-12)  # holomorphic: ∂̄ = 0
        np.testing.assert_allclose(parts["div"] + 1j * parts["curl"], 2 * parts["dz"], atol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_energies_eq5_and_eq6_on_a_closed_surface(n):
    """E_D = ½ u^H A u = ½(E_A + E_H) (Eq. 5, constants per E3), and on a closed surface
    E_A − E_H = +∫ κ |u|² (Eq. 6: the curvature term enters with a plus sign)."""
    m = families.delaunay_sphere(200, seed=12)
    u = _random_field(m, n)
    E = B.energies(m, u, n, order=9)
    A = vertex.connection_laplacian(m, n)
    M = vertex.mass_matrix(m, n)
    assert E["dirichlet"] == pytest.approx(0.5 * (u.conj() @ (A @ u)).real, rel=1e-12)
    assert E["mass"] == pytest.approx((u.conj() @ (M @ u)).real, rel=1e-12)
    assert E["dirichlet"] == pytest.approx(0.5 * (E["antiholomorphic"] + E["holomorphic"]), rel=1e-12)
    assert E["antiholomorphic"] - E["holomorphic"] == pytest.approx(E["curvature"], rel=1e-10)
    # for the smoothest field the curvature term is of the size of the energies: not 0 = 0
    s, _ = vertex.smoothest_field(m, n)
    Es = B.energies(m, s, n, order=9)
    assert Es["curvature"] > 0.5 * Es["dirichlet"] > 0
    assert Es["antiholomorphic"] - Es["holomorphic"] == pytest.approx(Es["curvature"], rel=1e-10)


def test_zhang_interpolation_is_hinge_continuous_but_not_at_curved_vertices(sphere):
    u = _random_field(sphere, 9)
    # across edges (away from vertices) the Zhang field agrees after unfolding
    f0, b0, f1, b1, e, lam = B._interior_edge_samples(sphere, 3)
    w0 = B.zhang_evaluate(sphere, u, f0, b0)
    w1 = B.zhang_evaluate(sphere, u, f1, b1)
    assert np.abs(w0 - B._unfold(sphere, f1, f0, e, w1)).max() < 1e-12 * np.abs(u).max()
    # at a vertex its limits along the two edges of a corner differ by |r_v − 1| α (§1.3)
    spread = B.corner_limit_spread(sphere, u, method="zhang")
    expected = np.abs(vertex.rescale_factors(sphere)[sphere.F] - 1) * sphere.corner_angles
    np.testing.assert_allclose(spread, expected, atol=1e-7)
    assert expected.max() > 1e-2
    # Ψ has one limit per vertex inside each face
    assert B.corner_limit_spread(sphere, u, method="psi").max() < 1e-7


def test_bad_points_raise(sphere):
    u = _random_field(sphere)
    with pytest.raises(ValueError):
        B.evaluate(sphere, u, 1, [0, 1], np.ones((3, 3)) / 3)
    with pytest.raises(ValueError):
        B.evaluate(sphere, u, 1, [sphere.n_faces], np.ones((1, 3)) / 3)
    with pytest.raises(ValueError):
        B.evaluate(sphere, u[:-1], 1, [0], np.ones((1, 3)) / 3)

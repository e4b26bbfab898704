"""Gradients, averaging, div/curl per edge (Eq. 8) and vertex (Eq. 9), Laplacians (Eq. 10-12),
and libigl parity (notes Part I §2-§3)."""

import numpy as np
import pytest
import scipy.sparse as sps

from refimpl import TriMesh, cotan_laplacian, families
from refimpl import face

V_TRI = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
F_TRI = np.array([[0, 1, 2]])


@pytest.fixture(scope="module")
def knight(shared_meshes):
    return TriMesh.from_file(shared_meshes / "decimated-knight.off")


@pytest.fixture(scope="module")
def kitten(shared_meshes):
    return TriMesh.from_file(shared_meshes / "kitten.obj")


@pytest.fixture(scope="module")
def circle(shared_meshes):
    return TriMesh.from_file(shared_meshes / "circle.obj")


def _tangent(m, seed):
    return face.tangent_projection(m, np.random.default_rng(seed).normal(size=(m.n_faces, 3)))


# ---- hand-computed single triangle (0,0,0), (1,0,0), (0,1,0); edges (0,1), (0,2), (1,2) ----

def test_single_triangle_literals():
    m = TriMesh(V_TRI, F_TRI)
    assert m.edges.tolist() == [[0, 1], [0, 2], [1, 2]]
    G = face.gradient_operator(m).toarray()
    np.testing.assert_allclose(G, [[-1, 1, 0], [-1, 0, 1], [0, 0, 0]], atol=1e-15)
    # ∇ψ_ij = −2∇φ_k: edge (0,1) -> −2∇φ_2 = (0,−2,0); (0,2) -> (−2,0,0); (1,2) -> (2,2,0)
    Gcr = face.cr_gradient_operator(m).toarray()
    np.testing.assert_allclose(Gcr, [[0, -2, 2], [-2, 0, 2], [0, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(face.cr_mass_matrix(m).toarray(), np.eye(3) / 6, rtol=1e-15)
    np.testing.assert_allclose(face.cr_laplacian(m).toarray(),
                               [[2, 0, -2], [0, 2, -2], [-2, -2, 4]], atol=1e-14)
    np.testing.assert_allclose(face.averaging_operator(m).toarray(),
                               [[0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    u = np.array([1.0, 0.0, 0.0])  # constant field +x
    np.testing.assert_allclose(face.divergence_edge(m) @ u, [0, 1, -1], atol=1e-15)
    np.testing.assert_allclose(face.curl_edge(m) @ u, [-1, 0, 1], atol=1e-15)
    np.testing.assert_allclose(face.divergence_vertex(m) @ u, [0.5, -0.5, 0], atol=1e-15)
    np.testing.assert_allclose(face.curl_vertex(m) @ u, [-0.5, 0, 0.5], atol=1e-15)


def test_operators_are_csr_with_sorted_indices(knight):
    for op in (face.gradient_operator, face.cr_gradient_operator, face.rotation_operator,
               face.averaging_operator, face.divergence_edge, face.curl_edge,
               face.divergence_vertex, face.curl_vertex, face.cr_laplacian, face.cr_mass_matrix):
        M = op(knight)
        assert isinstance(M, sps.csr_matrix), op.__name__
        assert M.has_sorted_indices, op.__name__
        check = M.copy()
        check.sort_indices()
        assert (check.indices == M.indices).all(), op.__name__


# ---- Eq. 8 and Eq. 9 against the notes' formulas, written independently ----------------

def _eq8(m, u):
    """Eq. 8 literally: t_ijk = edge_faces[e,0] (traverses i->j), t_jil = edge_faces[e,1]."""
    e = m.V[m.edges[:, 1]] - m.V[m.edges[:, 0]]
    div = np.zeros(m.n_edges)
    curl = np.zeros(m.n_edges)
    for col, sgn in ((0, 1.0), (1, -1.0)):  # the two sides of an edge, not a loop over elements
        f = m.edge_faces[:, col]
        ok = f >= 0
        n, uf = m.face_normals[f[ok]], u[f[ok]]
        div[ok] += sgn * np.einsum("ei,ei->e", uf, np.cross(n, e[ok]))
        curl[ok] -= sgn * np.einsum("ei,ei->e", uf, e[ok])
    return div, curl


def _eq9(m, u):
    """Eq. 9 as printed: sums over the faces of a vertex with e_jk opposite i (face-oriented)."""
    P = m.V[m.F]
    ejk = P[:, [2, 0, 1]] - P[:, [1, 2, 0]]
    nxe = np.cross(m.face_normals[:, None, :], ejk)
    div = np.bincount(m.F.ravel(), weights=-np.einsum("fi,fki->fk", u, nxe).ravel(), minlength=m.n_vertices)
    curl = np.bincount(m.F.ravel(), weights=np.einsum("fi,fki->fk", u, ejk).ravel(), minlength=m.n_vertices)
    return div, curl


@pytest.mark.parametrize("name", ["knight", "circle"])
def test_eq8_exact_and_eq9_twice_galerkin(name, request):
    m = request.getfixturevalue(name)
    u = _tangent(m, 7)
    div8, curl8 = _eq8(m, u)
    s = np.abs(div8).max()
    assert np.abs(face.divergence_edge(m) @ u.ravel() - div8).max() <= 1e-13 * s
    assert np.abs(face.curl_edge(m) @ u.ravel() - curl8).max() <= 1e-13 * s
    div9, curl9 = _eq9(m, u)  # errata E1b: Eq. 9 as printed is twice the Galerkin operators
    assert np.abs(2 * face.divergence_vertex(m) @ u.ravel() - div9).max() <= 1e-13 * np.abs(div9).max()
    assert np.abs(2 * face.curl_vertex(m) @ u.ravel() - curl9).max() <= 1e-13 * np.abs(curl9).max()


def _eq10(m):
    """Eq. 10: inside t, local edges a, b meeting at corner c couple with weight 2 cot θ_c."""
    rows, cols, vals = [], [], []
    for a in range(3):
        for b in range(3):
            if a != b:
                c = 3 - a - b
                w = 2 * m.cotangents[:, c]
                rows += [m.face_edges[:, a], m.face_edges[:, a]]
                cols += [m.face_edges[:, b], m.face_edges[:, a]]
                vals += [-w, w]
    return sps.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(m.n_edges, m.n_edges))


@pytest.mark.parametrize("name", ["knight", "circle"])
def test_laplacians_eq10_eq11_eq12(name, request):
    m = request.getfixturevalue(name)
    G, Gcr, A = face.gradient_operator(m), face.cr_gradient_operator(m), face.averaging_operator(m)
    L, Le = cotan_laplacian(m), face.cr_laplacian(m)
    sL = abs(Le).max()
    assert abs(Le - _eq10(m)).max() <= 1e-13 * sL
    assert abs(Le + face.divergence_edge(m) @ Gcr).max() <= 1e-13 * sL          # L_e = −div_e ∇
    assert abs(L + face.divergence_vertex(m) @ G).max() <= 1e-13 * abs(L).max()  # L = −div_v ∇
    assert abs(Gcr @ A - G).max() <= 1e-14 * abs(G).max()                        # ∇(A f) = ∇f
    # Eq. 12 with A = ½ and the Galerkin vertex operators (errata E1, E1b, E6)
    assert abs(A.T @ Le @ A - L).max() <= 1e-13 * abs(L).max()
    Dv, De = face.divergence_vertex(m), face.divergence_edge(m)
    Cv, Ce = face.curl_vertex(m), face.curl_edge(m)
    assert abs(A.T @ De - Dv).max() <= 1e-14 * abs(Dv).max()
    assert abs(A.T @ Ce - Cv).max() <= 1e-14 * abs(Cv).max()
    # both Laplacians symmetric, constants in the kernel, positive semi-definite
    assert abs(Le - Le.T).max() <= 1e-15 * sL
    assert np.abs(Le @ np.ones(m.n_edges)).max() <= 1e-13 * sL
    x = np.random.default_rng(0).normal(size=m.n_edges)
    assert x @ (Le @ x) > 0
    # Dirichlet energy of a CR function: g' L_e g = <<∇g, ∇g>> (Eq. 7)
    gr = (Gcr @ x).reshape(-1, 3)
    assert x @ (Le @ x) == pytest.approx(face.inner_product(m, gr, gr), rel=1e-12)


def test_identities_closed_mesh_machine_precision(kitten):
    """curl∘∇ = 0 and div∘J∘∇ = 0 with the mixed pairing the notes prescribe (§4): conforming
    gradients measured per edge and per vertex, CR gradients per vertex."""
    m = kitten
    G, Gcr, J = face.gradient_operator(m), face.cr_gradient_operator(m), face.rotation_operator(m)
    Dv, Cv, De, Ce = (face.divergence_vertex(m), face.curl_vertex(m),
                      face.divergence_edge(m), face.curl_edge(m))
    for X, name in ((G, "conforming"), (Gcr, "CR")):
        scale = abs(Dv).max() * abs(X).max()
        assert abs(Cv @ X).max() <= 1e-13 * scale, name
        assert abs(Dv @ J @ X).max() <= 1e-13 * scale, name
    scale = abs(De).max() * abs(G).max()
    assert abs(Ce @ G).max() <= 1e-13 * scale
    assert abs(De @ J @ G).max() <= 1e-13 * scale


def test_cr_rotated_gradients_are_not_edge_divergence_free(kitten):
    """Notes §2/§3 claim ⟨⟨∇f, J∇g⟩⟩ = 0 and ∇·J∇g = 0 for non-conforming f, g as well; with
    both potentials CR (and the edge operators) it fails: two edges of one triangle t give
    |t|⟨∇ψ_a, J∇ψ_b⟩ = ±4|t| ⟨∇φ_a', J∇φ_b'⟩ = ±2, and no second face cancels it (errata E7)."""
    m = kitten
    Gcr, J = face.cr_gradient_operator(m), face.rotation_operator(m)
    pair = (Gcr.T @ face.face_mass(m) @ J @ Gcr).tocsr()
    pair.eliminate_zeros()
    off = np.abs(pair.data[np.abs(pair.data) > 1e-9])
    np.testing.assert_allclose(off, 2.0, rtol=1e-12)
    assert len(off) == 6 * m.n_faces  # each face: its 3 pairs of edges, both orders
    assert np.abs(pair.diagonal()).max() <= 1e-12  # ⟨∇ψ, J∇ψ⟩ = 0 face by face
    # and the conforming-conforming pairing does vanish on a closed mesh ...
    G = face.gradient_operator(m)
    assert abs(G.T @ face.face_mass(m) @ J @ G).max() <= 1e-13
    # ... but not on a mesh with boundary (boundary edges carry ±½, one face only)


def test_conforming_pairing_fails_on_boundary_edges(circle):
    m = circle
    G, J = face.gradient_operator(m), face.rotation_operator(m)
    P = (G.T @ face.face_mass(m) @ J @ G).tocsr()
    P.data[np.abs(P.data) < 1e-13] = 0
    P.eliminate_zeros()
    nb = int(m.is_boundary_edge.sum())
    assert P.nnz == 2 * nb
    np.testing.assert_allclose(np.abs(P.data), 0.5, rtol=1e-12)


# ---- libigl parity -------------------------------------------------------------------------

def _igl_edge_permutation(m, uE):
    s = np.sort(uE, axis=1)
    key = s[:, 0] * m.n_vertices + s[:, 1]
    ours = m.edges[:, 0] * m.n_vertices + m.edges[:, 1]
    perm = np.searchsorted(ours, key)
    assert (ours[perm] == key).all()
    return sps.csr_matrix((np.ones(len(perm)), (perm, np.arange(len(perm)))), shape=(m.n_edges,) * 2)


@pytest.mark.parametrize("name", ["knight", "kitten", "circle"])
def test_libigl_parity(name, request):
    igl = pytest.importorskip("igl")
    m = request.getfixturevalue(name)
    V, F = np.array(m.V), np.array(m.F)
    # igl.grad stacks coordinate blocks: row c*nF + f; ours is 3f + c
    Gi = igl.grad(V, F).tocsr()
    rows = (np.arange(3 * m.n_faces) % 3) * m.n_faces + np.arange(3 * m.n_faces) // 3
    G = face.gradient_operator(m)
    assert abs(G - Gi[rows]).max() <= 1e-12 * abs(G).max()
    _, uE, EMAP = igl.unique_edge_map(F)[:3]
    P = _igl_edge_permutation(m, uE)
    Li = P @ igl.crouzeix_raviart_cotmatrix(V, F, uE, EMAP) @ P.T
    Mi = P @ igl.crouzeix_raviart_massmatrix(V, F, uE, EMAP) @ P.T
    Le, Me = face.cr_laplacian(m), face.cr_mass_matrix(m)
    # libigl's CR cotmatrix is already positive semi-definite (unlike igl.cotmatrix)
    assert abs(Le - Li).max() <= 1e-12 * abs(Le).max()
    assert abs(Me - Mi).max() <= 1e-12 * abs(Me).max()


def test_rotated_gradient_operators(knight):
    m = knight
    f = np.random.default_rng(2).normal(size=m.n_vertices)
    g = np.random.default_rng(3).normal(size=m.n_edges)
    np.testing.assert_allclose((face.rotated_gradient_operator(m) @ f).reshape(-1, 3),
                               np.cross(m.face_normals, face.gradient(m, f)), atol=1e-12)
    np.testing.assert_allclose((face.cr_rotated_gradient_operator(m) @ g).reshape(-1, 3),
                               np.cross(m.face_normals, face.cr_gradient(m, g)), atol=1e-12)
    # ∇φ_i = −½ ∇ψ_jk face by face
    np.testing.assert_allclose(face.hat_gradients(m), -0.5 * face.cr_gradients(m), atol=1e-13)


def test_lumped_areas(knight):
    assert face.edge_areas(knight).sum() == pytest.approx(knight.face_areas.sum(), rel=1e-13)
    np.testing.assert_allclose(face.vertex_areas(knight), knight.barycentric_areas, rtol=1e-13)

"""Every convention of chapter 00, asserted against tables computed by hand.

The numbers in this file were worked out on paper for the meshes below; none is
produced by the code under test. Meshes:

* RIGHT: the right isosceles triangle (0,0,0), (1,0,0), (0,1,0), written as
  F = (0,1,2) (CCW seen from +z), as the rotation (1,2,0), and reversed (0,2,1)
  (then "outside" is -z).
* SQUARE: the unit square split along the edge (1,2), written with faces
  (0,1,2),(1,3,2), with rotated corners (1,2,0),(3,2,1), and with the faces
  swapped and rotated (2,1,3),(0,1,2).
* OBTUSE: (0,0,0), (2,0,0), (1,1/2,0): obtuse at vertex 2.
"""

import os
import runpy
from pathlib import Path

import igl
import numpy as np
import pytest
import scipy.sparse as sps

from refimpl import TriMesh, cotan_laplacian, mass_matrix
from refimpl._generated import p1

ROOT = Path(__file__).resolve().parents[1]

V_RIGHT = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
V_SQUARE = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
V_OBTUSE = np.array([[0.0, 0, 0], [2, 0, 0], [1, 0.5, 0]])

EDGES_RIGHT = [[0, 1], [0, 2], [1, 2]]
EDGES_SQUARE = [[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]]

# per face variant: face_edges, face_edge_signs, edge_faces, cotangents (by corner)
RIGHT_TABLES = {
    (0, 1, 2): ([[2, 1, 0]], [[1, -1, 1]], [[0, -1], [-1, 0], [0, -1]], [[0, 1, 1]]),
    (1, 2, 0): ([[1, 0, 2]], [[-1, 1, 1]], [[0, -1], [-1, 0], [0, -1]], [[1, 1, 0]]),
    (0, 2, 1): ([[2, 0, 1]], [[-1, -1, 1]], [[-1, 0], [0, -1], [-1, 0]], [[0, 1, 1]]),
}
SQUARE_TABLES = {
    ((0, 1, 2), (1, 3, 2)): (
        [[2, 1, 0], [4, 2, 3]], [[1, -1, 1], [-1, -1, 1]],
        [[0, -1], [-1, 0], [0, 1], [1, -1], [-1, 1]], [[0, 1, 1], [1, 0, 1]]),
    ((1, 2, 0), (3, 2, 1)): (
        [[1, 0, 2], [2, 3, 4]], [[-1, 1, 1], [-1, 1, -1]],
        [[0, -1], [-1, 0], [0, 1], [1, -1], [-1, 1]], [[1, 1, 0], [0, 1, 1]]),
    ((2, 1, 3), (0, 1, 2)): (
        [[3, 4, 2], [2, 1, 0]], [[1, -1, -1], [1, -1, 1]],
        [[1, -1], [-1, 1], [1, 0], [0, -1], [-1, 0]], [[1, 1, 0], [0, 1, 1]]),
}

L_RIGHT = [[1, -0.5, -0.5], [-0.5, 0.5, 0], [-0.5, 0, 0.5]]
L_SQUARE = [[1, -0.5, -0.5, 0], [-0.5, 1, 0, -0.5], [-0.5, 0, 1, -0.5], [0, -0.5, -0.5, 1]]
L_OBTUSE = [[0.625, 0.375, -1], [0.375, 0.625, -1], [-1, -1, 2]]
M_RIGHT = np.array([[2, 1, 1], [1, 2, 1], [1, 1, 2]]) / 24
M_SQUARE = np.array([[2, 1, 1, 0], [1, 4, 2, 1], [1, 2, 4, 1], [0, 1, 1, 2]]) / 24


def _mesh(V, F):
    return TriMesh(V, np.array(F))


@pytest.mark.parametrize("face", list(RIGHT_TABLES))
def test_single_triangle_tables(face):
    m = _mesh(V_RIGHT, [face])
    fe, sg, ef, cot = RIGHT_TABLES[face]
    assert m.V.dtype == np.float64 and m.F.dtype == np.int64
    assert m.edges.tolist() == EDGES_RIGHT
    assert m.face_edges.tolist() == fe
    assert m.face_edge_signs.tolist() == sg
    assert m.edge_faces.tolist() == ef
    np.testing.assert_allclose(m.cotangents, cot, atol=1e-15)


@pytest.mark.parametrize("faces", list(SQUARE_TABLES))
def test_two_triangle_tables(faces):
    m = _mesh(V_SQUARE, faces)
    fe, sg, ef, cot = SQUARE_TABLES[faces]
    assert m.edges.tolist() == EDGES_SQUARE
    assert m.face_edges.tolist() == fe
    assert m.face_edge_signs.tolist() == sg
    assert m.edge_faces.tolist() == ef
    np.testing.assert_allclose(m.cotangents, cot, atol=1e-15)


@pytest.mark.parametrize("faces", list(SQUARE_TABLES))
def test_local_edge_k_is_opposite_corner_k(faces):
    m = _mesh(V_SQUARE, faces)
    F = m.F
    for k, (a, b) in enumerate([(1, 2), (2, 0), (0, 1)]):
        tail, head = F[:, a], F[:, b]
        e = m.edges[m.face_edges[:, k]]
        assert (np.minimum(tail, head) == e[:, 0]).all() and (np.maximum(tail, head) == e[:, 1]).all()
        assert ((tail < head) == (m.face_edge_signs[:, k] > 0)).all()


@pytest.mark.parametrize("face", list(RIGHT_TABLES))
def test_single_triangle_operators(face):
    m = _mesh(V_RIGHT, [face])
    L = cotan_laplacian(m)
    assert isinstance(L, sps.csr_matrix)
    np.testing.assert_allclose(L.toarray(), L_RIGHT, atol=1e-15)
    np.testing.assert_allclose(mass_matrix(m, "galerkin").toarray(), M_RIGHT, atol=1e-16)
    np.testing.assert_allclose(mass_matrix(m, "barycentric").diagonal(), [1 / 6] * 3, atol=1e-16)
    # right angle at vertex 0: the circumcenter is the hypotenuse midpoint
    for kind in ("circumcentric", "mixed"):
        np.testing.assert_allclose(mass_matrix(m, kind).diagonal(), [0.25, 0.125, 0.125], atol=1e-16)


@pytest.mark.parametrize("faces", list(SQUARE_TABLES))
def test_two_triangle_operators(faces):
    m = _mesh(V_SQUARE, faces)
    np.testing.assert_allclose(cotan_laplacian(m).toarray(), L_SQUARE, atol=1e-15)
    np.testing.assert_allclose(mass_matrix(m, "galerkin").toarray(), M_SQUARE, atol=1e-16)
    np.testing.assert_allclose(mass_matrix(m, "barycentric").diagonal(),
                               [1 / 6, 1 / 3, 1 / 3, 1 / 6], atol=1e-16)
    np.testing.assert_allclose(mass_matrix(m, "circumcentric").diagonal(), [0.25] * 4, atol=1e-16)


def test_obtuse_triangle_voronoi_vs_mixed():
    m = _mesh(V_OBTUSE, [[0, 1, 2]])
    np.testing.assert_allclose(cotan_laplacian(m).toarray(), L_OBTUSE, atol=1e-15)
    np.testing.assert_allclose(mass_matrix(m, "circumcentric").diagonal(), [-1 / 16, -1 / 16, 5 / 8], atol=1e-16)
    np.testing.assert_allclose(mass_matrix(m, "mixed").diagonal(), [1 / 8, 1 / 8, 1 / 4], atol=1e-16)
    np.testing.assert_allclose(
        igl.massmatrix(V_OBTUSE, np.array([[0, 1, 2]]), igl.MASSMATRIX_TYPE_VORONOI).diagonal(),
        [1 / 8, 1 / 8, 1 / 4], atol=1e-16)


def test_laplacian_sign_versus_libigl():
    for V, F, L in ((V_RIGHT, [[0, 1, 2]], L_RIGHT), (V_SQUARE, [[0, 1, 2], [1, 3, 2]], L_SQUARE),
                    (V_OBTUSE, [[0, 1, 2]], L_OBTUSE)):
        C = igl.cotmatrix(V, np.array(F)).toarray()
        np.testing.assert_allclose(-C, L, atol=1e-15)  # libigl is negative semi-definite
        assert np.linalg.eigvalsh(np.array(L)).min() > -1e-15  # ours: positive semi-definite


@pytest.mark.parametrize("face", [(0, 1, 2), (1, 2, 0)])
def test_hat_gradients_right_triangle(face):
    P = V_RIGHT[list(face)][None]
    grads = {0: [-1, -1, 0], 1: [1, 0, 0], 2: [0, 1, 0]}  # φ0 = 1 - x - y, φ1 = x, φ2 = y
    got = p1.p1_hat_gradients(P)[0]
    for corner, vertex in enumerate(face):
        np.testing.assert_allclose(got[corner], grads[vertex], atol=1e-15)


def test_face_frame_and_complex_encoding():
    # (e1, e2, n), then u = (2, 3, 0) in complex form z, and J u = n x u
    cases = {
        (0, 1, 2): ([1, 0, 0], [0, 1, 0], [0, 0, 1], 2 + 3j, [-3, 2, 0]),
        (0, 2, 1): ([0, 1, 0], [1, 0, 0], [0, 0, -1], 3 + 2j, [3, -2, 0]),
    }
    u = np.array([2.0, 3.0, 0.0])
    for face, (e1, e2, n, z, Ju) in cases.items():
        m = _mesh(V_RIGHT, [face])
        np.testing.assert_allclose(m.face_frames[0], [e1, e2], atol=1e-15)
        np.testing.assert_allclose(m.face_normals[0], n, atol=1e-15)
        f1, f2 = m.face_frames[0]
        zc = u @ f1 + 1j * (u @ f2)
        assert abs(zc - z) < 1e-15
        J = np.cross(m.face_normals[0], u)
        np.testing.assert_allclose(J, Ju, atol=1e-15)
        assert abs((J @ f1 + 1j * (J @ f2)) - 1j * z) < 1e-15  # rotation by J <-> times i


def test_face_fields_are_stacked_world_vectors():
    m = _mesh(V_SQUARE, [[0, 1, 2], [1, 3, 2]])
    # a face field is (nF, 3): one world vector per row; complex coordinates are (nF,)
    u = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    z = np.einsum("fi,fi->f", u, m.face_frames[:, 0]) + 1j * np.einsum("fi,fi->f", u, m.face_frames[:, 1])
    assert z.shape == (2,)
    # face 0 frame e1 = (1,0,0); face 1 (1,3,2): e1 = unit(V3 - V1) = (0,1,0)
    np.testing.assert_allclose(z, [1.0, 1.0], atol=1e-15)


# ---- errata E1 / E1b: the averaging operator and the vertex divergence ------------------

def _averaging(m, value):
    nE = len(m.edges)
    rows = np.repeat(np.arange(nE), 2)
    return sps.csr_matrix((np.full(2 * nE, value), (rows, m.edges.ravel())), shape=(nE, m.n_vertices))


def _edge_laplacian_eq10(m):
    """Notes Eq. 10 (non-conforming Laplacian): inside t, local edges a and b meet at
    the third corner c, with weight 2 cot θ_c."""
    cot = m.cotangents
    rows, cols, vals = [], [], []
    for a in range(3):  # three local-edge slots, not a loop over mesh elements
        for b in range(3):
            if a != b:
                c = 3 - a - b
                rows.append(m.face_edges[:, a]); cols.append(m.face_edges[:, b]); vals.append(-2 * cot[:, c])
                rows.append(m.face_edges[:, a]); cols.append(m.face_edges[:, a]); vals.append(2 * cot[:, c])
    nE = len(m.edges)
    return sps.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nE, nE))


def test_E1_averaging_operator_is_one_half(shared_meshes):
    m = TriMesh.from_file(shared_meshes / "decimated-knight.off")
    L = cotan_laplacian(m)
    Le = _edge_laplacian_eq10(m)
    scale = abs(L).max()
    A_half, A_one = _averaging(m, 0.5), _averaging(m, 1.0)
    assert abs(A_half.T @ Le @ A_half - L).max() <= 1e-13 * scale
    assert abs(A_one.T @ Le @ A_one - 4 * L).max() <= 1e-13 * scale
    f = np.random.default_rng(0).normal(size=m.n_vertices)
    # f_ij = (f_i + f_j)/2 is A_half f
    np.testing.assert_allclose(A_half @ f, f[m.edges].mean(axis=1), rtol=1e-15)


def test_E1b_vertex_divergence_factor(shared_meshes):
    m = TriMesh.from_file(shared_meshes / "decimated-knight.off")
    rng = np.random.default_rng(1)
    P = m.V[m.F]
    n = m.face_normals
    loc = P[:, [2, 0, 1]] - P[:, [1, 2, 0]]  # local edge k, oriented by the face
    nxe = np.cross(n[:, None, :], loc)

    def eq8(u):  # edge divergence; face-oriented edges absorb the two signs of Eq. 8
        w = np.einsum("fi,fki->fk", u, nxe)
        return np.bincount(m.face_edges.ravel(), weights=w.ravel(), minlength=len(m.edges))

    def eq9(u):
        w = -np.einsum("fi,fki->fk", u, nxe)
        return np.bincount(m.F.ravel(), weights=w.ravel(), minlength=m.n_vertices)

    u = rng.normal(size=(m.n_faces, 3))
    u -= np.einsum("fi,fi->f", u, n)[:, None] * n  # tangent
    d_e, d_v = eq8(u), eq9(u)
    scale = np.abs(d_v).max()
    assert np.abs(_averaging(m, 1.0).T @ d_e - d_v).max() <= 1e-13 * scale
    assert np.abs(2 * _averaging(m, 0.5).T @ d_e - d_v).max() <= 1e-13 * scale
    # Eq. 9 composed with the P1 gradient is twice the cotan Laplacian of Eq. 11
    f = rng.normal(size=m.n_vertices)
    grad = np.einsum("fk,fki->fi", f[m.F], nxe) / (2 * m.face_areas[:, None])
    Lf = cotan_laplacian(m) @ f
    assert np.abs(-eq9(grad) - 2 * Lf).max() <= 1e-12 * np.abs(Lf).max()


# ---- the primer chapter is a proof: run it with its checks on ----------------------------

def test_primer_chapter(monkeypatch):
    monkeypatch.delenv("REFIMPL_CODEGEN_ONLY", raising=False)
    monkeypatch.delenv("REFIMPL_GENERATED_DIR", raising=False)
    ns = runpy.run_path(str(ROOT / "chapters" / "00_primer.py"), run_name="primer")
    assert ns["CHECKS"] is True
    r = ns["readings"]
    assert r[("FJ", "ccw", "G")] and not r[("JF", "ccw", "G")]
    assert ns["E_A_c"] == ns["E_H_c"]

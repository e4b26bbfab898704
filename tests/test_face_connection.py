"""Face-based discrete connection (notes Part I §6): hinge-map transport, holonomy = angle defect,
Gauss–Bonnet, tree–cotree generators of the dual graph."""

import numpy as np
import pytest
import scipy.sparse as sps

from refimpl import TriMesh, families
from refimpl import face

from _zoo import CLOSED_SHARED  # tests/ is on sys.path


def _rodrigues(v, axis, angle):
    """Rotate 3-vectors v (k, 3) about unit axes (k, 3) by angles (k,) (right-hand rule)."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return v * c + np.cross(axis, v) * s + axis * np.einsum("ki,ki->k", axis, v)[:, None] * (1 - c)


@pytest.fixture(scope="module")
def bumpy():
    """An icosphere with radial noise: generic dihedral angles and angle defects."""
    m = families.icosphere(2)
    rng = np.random.default_rng(3)
    return TriMesh(m.V * (1 + 0.15 * rng.random((m.n_vertices, 1))), m.F)


def test_hinge_transport_is_the_rotation_about_the_shared_edge(bumpy):
    """Fig. 4: unfold R onto L's plane, translate, fold back = rotate the 3-D vector of L about
    the edge axis by the angle that takes n_L to n_R. Compare with z_R = exp(iρ) z_L."""
    m = bumpy
    ie = face.interior_edges(m)
    ef = np.asarray(m.edge_faces)[ie]
    t = np.asarray(m.edge_vectors)[ie] / np.asarray(m.edge_lengths)[ie, None]
    nL, nR = np.asarray(m.face_normals)[ef[:, 0]], np.asarray(m.face_normals)[ef[:, 1]]
    dihedral = np.arctan2(np.einsum("ki,ki->k", np.cross(nL, nR), t), np.einsum("ki,ki->k", nL, nR))
    rng = np.random.default_rng(0)
    u = face.tangent_projection(m, rng.standard_normal((m.n_faces, 3)))
    moved = _rodrigues(u[ef[:, 0]], t, dihedral)
    assert np.abs(np.einsum("ki,ki->k", moved, nR)).max() < 1e-12  # lands in R's plane
    fr = np.asarray(m.face_frames)[ef[:, 1]]
    z_expected = np.einsum("kc,kc->k", moved, fr[:, 0]) + 1j * np.einsum("kc,kc->k", moved, fr[:, 1])
    z = face.transport(m, u)
    assert np.abs(z - z_expected).max() < 1e-12 * np.abs(z).max()
    back = face.transport(m, u, reverse=True)
    assert np.abs(back - np.exp(-1j * face.levi_civita_connection(m))
                  * face.to_complex(m, u)[ef[:, 1]]).max() < 1e-12


def test_flat_hinge_keeps_world_vectors():
    """Two coplanar triangles: Levi-Civita transport is the identity on world vectors."""
    m = TriMesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]),
                np.array([[0, 1, 2], [3, 2, 1]]))
    ef = np.asarray(m.edge_faces)[face.interior_edges(m)]
    assert ef.shape == (1, 2)
    u = np.array([[0.3, -0.7, 0.0], [0.3, -0.7, 0.0]])
    z = face.transport(m, u)[0]
    fr = np.asarray(m.face_frames)[ef[0, 1]]
    assert np.allclose(z.real * fr[0] + z.imag * fr[1], u[ef[0, 0]], atol=1e-15)
    assert abs(face.levi_civita_connection(m)[0] - face.wrap_angle(
        np.angle(face.to_complex(m, u)[ef[0, 1]]) - np.angle(face.to_complex(m, u)[ef[0, 0]]))) < 1e-15


def test_constant_adjustment_rotates_by_that_angle(bumpy):
    """A connection = LC + φ: transport picks up exactly exp(iφ) (Fig. 4 centre-right)."""
    m = bumpy
    phi = np.linspace(-1, 1, len(face.interior_edges(m)))
    u = face.tangent_projection(m, np.ones((m.n_faces, 3)))
    assert np.allclose(face.transport(m, u, adjustment=phi),
                       face.transport(m, u) * np.exp(1j * phi), atol=1e-14)
    with pytest.raises(face.FaceConnectionError):
        face.transport(m, u, adjustment=phi[:-1])


def test_transport_along_path_matches_edge_transport(bumpy):
    m = bumpy
    ring = np.asarray(m.one_ring_faces)[m.one_ring_offsets[0]:m.one_ring_offsets[1]]
    loop = np.r_[ring, ring[0]]
    z = face.transport_path(m, loop, 1.0 + 0j)
    # once around vertex 0 (CCW): turned by the angle defect
    assert abs(face.wrap_angle(np.angle(z[-1]) - m.angle_defects[0])) < 1e-13
    with pytest.raises(face.FaceConnectionError):
        face.transport_path(m, [ring[0], ring[0]], 1.0)


@pytest.mark.parametrize("make", [lambda: families.icosphere(3), lambda: families.torus(1, .4, 30, 14),
                                  lambda: families.genus2(0.15), lambda: families.annulus(),
                                  lambda: families.delaunay_sphere(500, 1)])
def test_vertex_holonomy_is_the_angle_defect(make):
    m = make()
    res = face.holonomy_residual(m)
    interior = ~np.asarray(m.is_boundary_vertex)
    assert np.abs(res[interior]).max() < 1e-13  # round-off of ~10 wrapped angles
    assert np.isnan(res[~interior]).all()


@pytest.mark.parametrize("name", CLOSED_SHARED)
def test_holonomy_gauss_bonnet_on_shared_meshes(shared_meshes, name):
    """Holonomy ≡ κ_v (mod 2π) to round-off; the integer lifts m_v = (H_v − κ_v)/2π sum to −χ
    because Σ_v H_v = 0 exactly (each dual edge enters two loops with opposite signs) and
    Σ κ_v = 2πχ (Gauss–Bonnet)."""
    m = TriMesh.from_file(shared_meshes / name)
    assert m.genus == CLOSED_SHARED[name].genus and m.n_boundary_loops == 0
    H = face.vertex_holonomy(m)
    kappa = np.asarray(m.angle_defects)
    lift = (H - kappa) / (2 * np.pi)
    assert np.abs(lift - np.rint(lift)).max() < 1e-12
    assert int(np.rint(lift).sum()) == -m.euler_characteristic
    assert abs(kappa.sum() - 2 * np.pi * m.euler_characteristic) < 1e-9


def _rank(A):
    return np.linalg.matrix_rank(A.toarray() if sps.issparse(A) else A)


@pytest.mark.parametrize("make,expected", [(lambda: families.icosphere(1), 0),
                                           (lambda: families.torus(1, .4, 12, 6), 2),
                                           (lambda: families.genus2(0.3), 4),
                                           (lambda: families.annulus(0.5, 1, 4), 1),
                                           (lambda: families.flat_disk(4), 0)])
def test_generators_count_closed_and_independent(make, expected):
    """2g generators (closed) / 2g + b − 1 (boundary); each is a dual cycle (its dual boundary
    vanishes) and together with the interior vertex loops they are linearly independent."""
    m = make()
    g = face.dual_generators(m)
    assert g.cycles.shape[1] == expected == 2 * m.genus + max(m.n_boundary_loops - 1, 0)
    if expected:
        assert abs(face.dual_incidence(m).T @ g.cycles).max() == 0
        C = face.vertex_incidence(m)[~np.asarray(m.is_boundary_vertex)]
        assert _rank(sps.vstack([C, g.cycles.T])) == _rank(C) + expected
        assert set(np.unique(g.cycles.data)) <= {-1.0, 1.0}


def test_holonomy_is_independent_of_the_face_frames():
    """Relabelling each face's corners cyclically turns its frame (e1 = first edge); the
    connection changes by the exact dual 1-form a_R − a_L, holonomies around vertices and
    generators do not (mod 2π)."""
    m = families.torus(1.0, 0.4, 20, 10)
    shift = np.random.default_rng(1).integers(0, 3, m.n_faces)
    F2 = np.take_along_axis(np.asarray(m.F), (np.arange(3)[None] + shift[:, None]) % 3, axis=1)
    m2 = TriMesh(m.V, F2)
    assert np.array_equal(m2.edges, m.edges)
    g = face.dual_generators(m)
    h1 = face.cycle_holonomy(m, g)
    # same generators (the dual graph is unchanged) evaluated with the other frames
    h2 = g.cycles.T @ face.levi_civita_connection(m2)
    assert np.abs(face.wrap_angle(h1 - h2)).max() < 1e-12
    d = face.wrap_angle(face.vertex_holonomy(m2) - face.vertex_holonomy(m))
    assert np.abs(d).max() < 1e-12
    assert not np.allclose(face.levi_civita_connection(m2), face.levi_civita_connection(m))
    # the cycles are closed chains: exact dual 1-forms D a have zero holonomy around them
    D = face.dual_incidence(m)
    a = np.random.default_rng(2).standard_normal(m.n_faces)
    assert np.abs(g.cycles.T @ (D @ a)).max() < 1e-12
    assert np.abs(face.vertex_incidence(m) @ (D @ a)).max() < 1e-12


def _frustum(N=24, rows=6, R0=1.0, R1=0.5, H=0.8):
    """Lateral surface of a truncated N-sided pyramid (apex above the axis): every quad is a
    planar trapezoid, split into two triangles; two boundary loops. Returns mesh and apex."""
    t = 2 * np.pi * np.arange(N) / N
    s = np.linspace(0, 1, rows + 1)
    r = R0 + (R1 - R0) * s
    V = np.concatenate([np.stack([rr * np.cos(t), rr * np.sin(t), np.full(N, H * ss)], 1)
                        for rr, ss in zip(r, s)])
    i, j = np.meshgrid(np.arange(rows), np.arange(N), indexing="ij")
    a, b = i * N + j, i * N + (j + 1) % N
    c, d = a + N, b + N
    F = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)])
    apex = np.array([0.0, 0.0, H * R0 / (R0 - R1)])
    return TriMesh(V, F), apex, R0, N


def test_generator_holonomy_around_a_pyramid_frustum_is_the_apex_defect():
    """Hand computation: the frustum is part of an N-sided pyramid; transport around the tube
    turns a vector by the apex angle defect 2π − N·(apex angle of one lateral triangle),
    whichever dual cycle around the tube the tree–cotree construction picked."""
    m, apex, R0, N = _frustum()
    g = face.dual_generators(m)
    assert g.cycles.shape[1] == 1 and m.n_boundary_loops == 2
    p0 = np.array([R0, 0.0, 0.0])
    p1 = np.array([R0 * np.cos(2 * np.pi / N), R0 * np.sin(2 * np.pi / N), 0.0])
    a, b = p0 - apex, p1 - apex
    defect = 2 * np.pi - N * np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b))
    h = face.cycle_holonomy(m, g)[0]
    # the cycle's orientation is not fixed by the construction: ±defect
    assert min(abs(face.wrap_angle(h - defect)), abs(face.wrap_angle(h + defect))) < 1e-12
    assert abs(defect) > 0.3  # not a trivially flat case

    # the vertex loops carry no curvature here (every interior vertex is flat: 4 planar
    # trapezoid corners and 2 triangle corners in one developable strip)
    inner = ~np.asarray(m.is_boundary_vertex)
    assert np.abs(m.angle_defects[inner]).max() < 1e-12

"""Vertex frames by angle rescaling (Eq. 21), transport ρ_ij and face curvature (Part III §2.2)."""

import numpy as np
import pytest

from refimpl import TriMesh, families, vertex
from refimpl.vertex.frames import vertex_to_world, world_to_vertex

from _zoo import CLOSED_SHARED  # tests/ is on sys.path


def test_rescale_factors_close_every_interior_fan():
    m = families.icosphere(2)
    r = vertex.rescale_factors(m)
    tn, tp = vertex.corner_edge_angles(m)
    # the last face of every fan ends at rescaled angle exactly 2π (Eq. 21)
    total = np.bincount(m.F.ravel(), weights=(tp - tn).ravel(), minlength=m.n_vertices)
    np.testing.assert_allclose(total, 2 * np.pi, rtol=0, atol=1e-13)
    np.testing.assert_allclose(2 * np.pi * (1 - 1 / r), m.angle_defects, atol=1e-13)


def test_boundary_vertices_are_not_rescaled():
    m = families.flat_disk(5)
    r = vertex.rescale_factors(m)
    assert np.all(r[m.is_boundary_vertex] == 1.0)
    # a flat disk: every interior angle sum is 2π, so the connection is flat
    np.testing.assert_allclose(vertex.face_curvature(m), 0.0, atol=1e-13)


def _single_fan(angles_deg):
    """Interior vertex 0 at the origin with a closed fan of the given corner angles
    (pushed up in z to make the fan non-flat when they do not sum to 360)."""
    ang = np.cumsum(np.r_[0.0, np.radians(angles_deg)])[:-1]
    total = np.radians(np.sum(angles_deg))
    # place neighbours on a cone so the corner angles at the apex are ~ proportional
    V = [[0.0, 0.0, 0.3]] + [[np.cos(a * 2 * np.pi / total), np.sin(a * 2 * np.pi / total), 0.0]
                            for a in ang]
    k = len(angles_deg)
    F = [[0, 1 + i, 1 + (i + 1) % k] for i in range(k)]
    return TriMesh(np.array(V), np.array(F))


def test_transport_hand_computed_on_a_cone_apex():
    m = _single_fan([60.0] * 6)
    r = vertex.rescale_factors(m)
    alpha = m.corner_angles
    # apex: r = 2π / (6 α), rays of the fan at θ = r α l for l = 0..5 (ring starts at a neighbour)
    a0 = alpha[0, 0]
    assert r[0] == pytest.approx(2 * np.pi / (6 * a0), rel=1e-14)
    tn, _ = vertex.corner_edge_angles(m)
    ring = m.one_ring(0)
    for f in range(m.n_faces):
        w = m.F[f, 1]
        l = int(np.flatnonzero(ring == w)[0])
        assert tn[f, 0] == pytest.approx(l * np.pi / 3, abs=1e-13)
    # ρ along the apex edge 0 -> w: θ_w0 + π − θ_0w
    rho = vertex.edge_transport(m)
    tn_all, tp_all = vertex.corner_edge_angles(m)
    for e, (i, j) in enumerate(m.edges):
        f = np.flatnonzero((m.F == i).any(1) & (m.F == j).any(1))[0]
        ci = int(np.flatnonzero(m.F[f] == i)[0])
        cj = int(np.flatnonzero(m.F[f] == j)[0])
        th_ij = tn_all[f, ci] if m.F[f, (ci + 1) % 3] == j else tp_all[f, ci]
        th_ji = tn_all[f, cj] if m.F[f, (cj + 1) % 3] == i else tp_all[f, cj]
        expected = vertex.wrap_angle(th_ji + np.pi - th_ij)
        assert vertex.wrap_angle(rho[e] - expected) == pytest.approx(0.0, abs=1e-13)


@pytest.mark.parametrize("make", [lambda: families.icosphere(2),
                                  lambda: families.delaunay_sphere(300, seed=1),
                                  lambda: families.torus(1.0, 0.35, 20, 10),
                                  lambda: families.annulus(0.4, 1.0, 5),
                                  lambda: families.flat_disk(6)])
def test_face_holonomy_equals_lifted_curvature_and_gauss_bonnet(make):
    m = make()
    K = vertex.face_curvature(m)
    rho = vertex.half_edge_transport(m)
    hol = vertex.wrap_angle(rho.sum(axis=1) - K)
    assert np.abs(hol).max() < 1e-12
    boundary_turning = np.where(m.is_boundary_vertex, m.angle_defects, 0.0).sum()
    assert K.sum() == pytest.approx(2 * np.pi * m.euler_characteristic - boundary_turning,
                                    abs=1e-11)


def test_curvature_sums_to_2pi_chi_on_closed_shared_meshes(shared_meshes):
    for name, chi in ((name, t.chi) for name, t in CLOSED_SHARED.items()):
        m = TriMesh.from_file(shared_meshes / name)
        assert m.euler_characteristic == chi
        K = vertex.face_curvature(m)
        assert K.sum() == pytest.approx(2 * np.pi * chi, abs=1e-9)
        # each vertex's defect is split over its fan in proportion to corner angle
        per_vertex = np.bincount(m.F.ravel(), weights=((vertex.rescale_factors(m)[m.F] - 1)
                                                       * m.corner_angles).ravel())
        np.testing.assert_allclose(per_vertex, m.angle_defects, atol=1e-12)


def test_edge_transport_is_consistent_between_the_two_faces_of_an_edge():
    m = families.delaunay_sphere(200, seed=3)
    rho = vertex.half_edge_transport(m)
    k = np.array([2, 0, 1])  # half-edge c -> c+1 is local edge c+2
    fe = m.face_edges[:, k].ravel()
    sg = m.face_edge_signs[:, k].ravel()
    val = (sg * rho.ravel())
    a = np.full(m.n_edges, np.nan)
    b = np.full(m.n_edges, np.nan)
    first = np.zeros(m.n_edges, bool)
    for idx, e in enumerate(fe):
        if not first[e]:
            a[e] = val[idx]
            first[e] = True
        else:
            b[e] = val[idx]
    assert np.abs(vertex.wrap_angle(a - b)).max() < 1e-12


def test_world_vertex_roundtrip_and_flat_identity():
    m = families.delaunay_sphere(400, seed=2)
    rng = np.random.default_rng(0)
    W = rng.normal(size=(m.n_vertices, 3))
    W -= np.einsum("ij,ij->i", W, m.vertex_normals)[:, None] * m.vertex_normals
    z = world_to_vertex(m, W)
    np.testing.assert_allclose(vertex_to_world(m, z), W, atol=1e-12)
    # a flat interior vertex (r = 1): the map is the plain angle to e1
    d = families.flat_disk(4)
    Wd = np.tile([1.0, 2.0, 0.0], (d.n_vertices, 1))
    zd = world_to_vertex(d, Wd)
    e1 = d.vertex_frames[:, 0]
    expected = (Wd * e1).sum(1) + 1j * (Wd * d.vertex_frames[:, 1]).sum(1)
    inner = ~d.is_boundary_vertex
    np.testing.assert_allclose(zd[inner], expected[inner], atol=1e-13)


def test_bad_shapes_raise():
    m = families.icosphere(0)
    with pytest.raises(ValueError):
        world_to_vertex(m, np.zeros((3, 3)))
    with pytest.raises(ValueError):
        vertex_to_world(m, np.zeros(5))

"""Topology: literal tables on hand-built meshes, invariants on generated families."""

import numpy as np
import pytest

from refimpl import TriMesh, families
from refimpl.topology import order_lists

# Regular hexagon fan: centre 0, rim 1..6 counter-clockwise in the z = 0 plane (normal +z).
_t = np.pi / 3 * np.arange(6)
HEX_V = np.vstack([[0, 0, 0], np.stack([np.cos(_t), np.sin(_t), 0 * _t], axis=1)])
HEX_F = np.array([[0, i, i % 6 + 1] for i in range(1, 7)])

# Tetrahedron with outward CCW faces.
TET_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def test_order_lists_literal():
    # chain 4 -> 0 -> 2 and cycle 1 -> 3 -> 5 -> 1
    head, pos = order_lists(np.array([2, 3, -1, 5, 0, 1]))
    np.testing.assert_array_equal(head, [4, 1, 4, 1, 4, 1])
    np.testing.assert_array_equal(pos, [1, 0, 2, 1, 0, 2])


def test_tetrahedron_tables():
    m = TriMesh(TET_V, TET_F)
    np.testing.assert_array_equal(m.edges, [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])
    # face (0, 2, 1): local edge 0 = 2->1 (edge (1,2), sign -1), edge 1 = 1->0 ((0,1), -1),
    # edge 2 = 0->2 ((0,2), +1)
    np.testing.assert_array_equal(m.face_edges[0], [3, 0, 1])
    np.testing.assert_array_equal(m.face_edge_signs[0], [-1, -1, 1])
    assert (m.euler_characteristic, m.genus, m.n_boundary_loops) == (2, 0, 0)
    # edge (0,1): face 1 = (0,1,3) runs 0->1 (left), face 0 = (0,2,1) runs 1->0 (right)
    np.testing.assert_array_equal(m.edge_faces[0], [1, 0])
    # Vertex 0 seen from outside (normal -(1,1,1)): n . (p1 x p3) > 0, so 1 -> 3 -> 2 is CCW.
    # The cycle starts at the lowest corner, corner 0 of face 0 = (0, 2, 1): neighbour 2.
    np.testing.assert_array_equal(m.one_ring(0), [2, 1, 3])


def test_hexagon_fan_literal():
    m = TriMesh(HEX_V, HEX_F)
    assert (m.n_edges, m.euler_characteristic, m.n_boundary_loops) == (12, 1, 1)
    np.testing.assert_array_equal(m.one_ring(0), [1, 2, 3, 4, 5, 6])
    o = m.one_ring_offsets
    np.testing.assert_array_equal(m.one_ring_faces[o[0]:o[1]], [0, 1, 2, 3, 4, 5])
    # boundary vertex 1: from the outgoing boundary edge 1->2, CCW through the centre to 6
    np.testing.assert_array_equal(m.one_ring(1), [2, 0, 6])
    np.testing.assert_array_equal(m.one_ring_faces[o[1]:o[2]], [0, 5, -1])
    np.testing.assert_array_equal(m.boundary_loops[0], [1, 2, 3, 4, 5, 6])
    np.testing.assert_array_equal(m.is_boundary_vertex, [False] + [True] * 6)


def test_hexagon_fan_reversed_orientation():
    m = TriMesh(HEX_V, HEX_F[:, ::-1])
    # CCW seen from -z; the cycle starts at face 0 = (2, 1, 0), whose neighbour after 0 is 2
    np.testing.assert_array_equal(m.one_ring(0), [2, 1, 6, 5, 4, 3])
    np.testing.assert_array_equal(m.boundary_loops[0], [1, 6, 5, 4, 3, 2])


def _check_rings(m):
    o, rv, rf = m.one_ring_offsets, m.one_ring_vertices, m.one_ring_faces
    v = np.repeat(np.arange(m.n_vertices), np.diff(o))
    idx = np.arange(len(rv))
    nxt = o[v] + (idx - o[v] + 1) % np.diff(o)[v]
    ok = rf >= 0
    F = m.F[rf[ok]]
    tri = np.stack([v[ok], rv[ok], rv[nxt[ok]]], axis=1)
    # (v, r_i, r_{i+1}) is a cyclic rotation of the face between them
    rot = [F, F[:, [1, 2, 0]], F[:, [2, 0, 1]]]
    assert np.any([np.all(tri == r, axis=1) for r in rot], axis=0).all()
    valence = np.bincount(m.F.ravel(), minlength=m.n_vertices)
    np.testing.assert_array_equal(np.diff(o), valence + m.is_boundary_vertex)
    assert (~ok).sum() == m.is_boundary_vertex.sum()


def _check_loops(m):
    he = {(a, b) for a, b in np.column_stack([m.F.ravel(), m.F[:, [1, 2, 0]].ravel()])}
    total = 0
    for loop in m.boundary_loops:
        pairs = list(zip(loop, np.roll(loop, -1)))
        assert all(p in he and p[::-1] not in he for p in pairs)
        total += len(loop)
    assert total == m.is_boundary_edge.sum()


@pytest.mark.parametrize("make, chi, genus, loops", [
    (lambda: families.icosphere(2), 2, 0, 0),
    (lambda: families.torus(n_major=20, n_minor=9), 0, 1, 0),
    (lambda: families.flat_disk(6), 1, 0, 1),
    (lambda: families.annulus(n_rings=4), 0, 0, 2),
    (lambda: families.genus2(0.2), -2, 2, 0),
    (lambda: families.delaunay_sphere(300, seed=3), 2, 0, 0),
])
def test_family_topology(make, chi, genus, loops):
    m = make()
    assert (m.euler_characteristic, m.genus, m.n_boundary_loops, m.n_components) == (
        chi, genus, loops, 1)
    _check_rings(m)
    _check_loops(m)


def test_edge_faces_left_right():
    m = families.torus(n_major=12, n_minor=7)
    e = np.arange(m.n_edges)
    for col, sign in ((0, 1.0), (1, -1.0)):
        f = m.edge_faces[:, col]
        k = m.edge_local_index[:, col]
        np.testing.assert_array_equal(m.face_edges[f, k], e)
        np.testing.assert_array_equal(m.face_edge_signs[f, k], sign)


def test_topology_ignores_vertex_numbering():
    m = families.genus2(0.3)
    perm = np.random.default_rng(0).permutation(m.n_vertices)
    inv = np.argsort(perm)
    m2 = TriMesh(m.V[perm], inv[m.F])
    assert (m2.euler_characteristic, m2.genus, m2.n_edges) == (-2, 2, m.n_edges)
    _check_rings(m2)

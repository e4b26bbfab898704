"""Geometry: literal values on one triangle, exact identities, intrinsic = extrinsic."""

import numpy as np
import pytest

from refimpl import TriMesh, families
from refimpl import geometry as G

RIGHT = TriMesh([[0, 0, 0], [2, 0, 0], [0, 1, 0]], [[0, 1, 2]])


def test_right_triangle_literal():
    m = RIGHT
    assert m.face_areas[0] == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(m.face_normals[0], [0, 0, 1], atol=1e-15)
    # opposite-edge squared lengths: |p1p2|^2 = 5, |p2p0|^2 = 1, |p0p1|^2 = 4
    np.testing.assert_allclose(m.local_edge_lengths_squared[0], [5, 1, 4], atol=1e-15)
    np.testing.assert_allclose(m.corner_angles[0], [np.pi / 2, np.arctan(0.5), np.arctan(2)],
                               atol=1e-15)
    np.testing.assert_allclose(m.cotangents[0], [0, 2, 0.5], atol=1e-15)
    np.testing.assert_allclose(m.barycentric_areas, [1 / 3] * 3, atol=1e-15)
    # circumcentre is the hypotenuse midpoint (1, 0.5): Voronoi parts 1/2 at the right angle,
    # 1/4 at each acute corner ((|e|^2 cot)/8 sums)
    np.testing.assert_allclose(m.circumcentric_areas, [0.5, 0.25, 0.25], atol=1e-15)
    # boundary convention: pi - angle
    np.testing.assert_allclose(m.angle_defects, np.pi - m.corner_angles[0], atol=1e-15)
    np.testing.assert_allclose(m.face_frames[0], [[1, 0, 0], [0, 1, 0]], atol=1e-15)


def test_icosahedron_defects_exact():
    m = families.icosahedron()
    np.testing.assert_allclose(m.angle_defects, np.pi / 3, rtol=1e-14)


@pytest.mark.parametrize("make", [lambda: families.delaunay_sphere(500, 1),
                                  lambda: families.genus2(0.2), lambda: families.flat_disk(5)])
def test_identities(make):
    m = make()
    A = m.face_areas.sum()
    assert m.barycentric_areas.sum() == pytest.approx(A, rel=1e-14)
    # signed circumcentric cells tile each triangle exactly, even when some are negative
    assert m.circumcentric_areas.sum() == pytest.approx(A, rel=1e-13)
    assert np.abs(m.corner_angles.sum(axis=1) - np.pi).max() < 1e-14 * np.pi
    assert m.angle_defects.sum() == pytest.approx(2 * np.pi * m.euler_characteristic,
                                                  abs=1e-12 * m.n_vertices)


def test_intrinsic_route_matches_embedded():
    m = families.genus2(0.2)
    l2 = m.local_edge_lengths_squared
    np.testing.assert_allclose(G.face_areas_from_lengths(l2), m.face_areas, rtol=1e-11)
    np.testing.assert_allclose(G.cotangents_from_lengths(l2), m.cotangents,
                               rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(G.corner_angles_from_lengths(l2), m.corner_angles, atol=1e-11)
    # dot-product route for cotangents, independent of the law-of-cosines route
    P = m.V[m.F]
    a = P[:, [1, 2, 0]] - P
    b = P[:, [2, 0, 1]] - P
    cot = np.einsum("fki,fki->fk", a, b) / np.linalg.norm(np.cross(a, b), axis=2)
    np.testing.assert_allclose(m.cotangents, cot, rtol=1e-10, atol=1e-12)


def test_frames_orthonormal_and_tangent():
    m = families.torus(n_major=16, n_minor=8)
    for frames, normals in ((m.face_frames, m.face_normals), (m.vertex_frames, m.vertex_normals)):
        e1, e2 = frames[:, 0], frames[:, 1]
        for x in (e1, e2):
            np.testing.assert_allclose(np.linalg.norm(x, axis=1), 1, atol=1e-14)
            np.testing.assert_allclose(np.einsum("ni,ni->n", x, normals), 0, atol=1e-14)
        np.testing.assert_allclose(np.cross(normals, e1), e2, atol=1e-14)


def test_vertex_normals_on_sphere_converge():
    # Angle-weighted normals are first-order accurate on general meshes (second order only on
    # special symmetric stencils); the icosphere's stretched sub-triangles show the first order.
    meshes = [families.icosphere(level) for level in range(2, 6)]
    h = [m.mean_edge_length for m in meshes]
    err = [np.linalg.norm(m.vertex_normals - m.V, axis=1).max() for m in meshes]
    assert np.polyfit(np.log(h), np.log(err), 1)[0] == pytest.approx(1.0, abs=0.1)


def test_edge_vectors_follow_canonical_orientation():
    m = families.icosphere(1)
    np.testing.assert_array_equal(m.edge_vectors, m.V[m.edges[:, 1]] - m.V[m.edges[:, 0]])
    np.testing.assert_allclose(m.edge_lengths ** 2,
                               np.einsum("ei,ei->e", m.edge_vectors, m.edge_vectors))


def test_face_areas_from_lengths_is_accurate_on_needles():
    """Kahan's sorted Heron: isosceles needles with legs 1 and base b have the exact area
    ½ b √(1 − b²/4); the squared-length Heron form lost 4e-8 (b = 1e-5) and 4e-4 (b = 1e-7)
    relative. Also the 3-4-5 right triangle (area 6) with the lengths in every order."""
    from itertools import permutations

    from refimpl.geometry import face_areas_from_lengths

    for b in (1e-3, 1e-5, 1e-7, 1e-9):
        exact = 0.5 * b * np.sqrt(1.0 - b * b / 4.0)
        got = face_areas_from_lengths(np.array([[1.0, 1.0, b * b], [b * b, 1.0, 1.0]]))
        assert np.all(np.abs(got - exact) <= 4 * np.finfo(float).eps * exact), (b, got, exact)
    l2 = np.array(list(permutations([9.0, 16.0, 25.0])))
    assert np.array_equal(face_areas_from_lengths(l2), np.full(6, 6.0))
    # violated triangle inequality: 0, never NaN
    assert face_areas_from_lengths(np.array([[1.0, 1.0, 9.0]]))[0] == 0.0

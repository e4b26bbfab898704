"""Bad input raises a typed MeshError naming the offending elements; valid odd input loads."""

import numpy as np
import pytest

import refimpl
from refimpl import TriMesh

SQUARE_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
SQUARE_F = np.array([[0, 1, 2], [0, 2, 3]])


def test_all_errors_are_mesh_errors_and_value_errors():
    for name in refimpl.errors.__all__:
        cls = getattr(refimpl, name)
        assert issubclass(cls, refimpl.MeshError) and issubclass(cls, ValueError)


@pytest.mark.parametrize("V, F", [
    (np.zeros((0, 3)), np.zeros((0, 3), dtype=int)),
    (SQUARE_V, np.zeros((0, 3), dtype=int)),
])
def test_empty(V, F):
    with pytest.raises(refimpl.EmptyMeshError):
        TriMesh(V, F)


@pytest.mark.parametrize("V, F, what", [
    (SQUARE_V[:, :2], SQUARE_F, "V must have shape"),
    (SQUARE_V.ravel(), SQUARE_F, "V must have shape"),
    (SQUARE_V.astype(complex), SQUARE_F, "real numbers"),
    (SQUARE_V, SQUARE_F[:, :2], "F must have shape"),
    (SQUARE_V, SQUARE_F.astype(float), "integer vertex indices"),
])
def test_shape_and_dtype(V, F, what):
    with pytest.raises(refimpl.ArrayShapeError, match=what):
        TriMesh(V, F)


def test_non_finite_coordinates_name_the_vertex():
    V = SQUARE_V.copy()
    V[2, 1] = np.nan
    V[3, 0] = np.inf
    with pytest.raises(refimpl.NonFiniteVertexError, match="vertices 2, 3") as info:
        TriMesh(V, SQUARE_F)
    np.testing.assert_array_equal(info.value.indices, [2, 3])
    assert info.value.element == "vertex"


@pytest.mark.parametrize("bad", [4, -1])
def test_index_out_of_range(bad):
    F = SQUARE_F.copy()
    F[1, 2] = bad
    with pytest.raises(refimpl.FaceIndexError, match="faces 1") as info:
        TriMesh(SQUARE_V, F)
    np.testing.assert_array_equal(info.value.indices, [1])


def test_face_repeating_a_vertex():
    F = np.array([[0, 1, 2], [0, 2, 2]])
    with pytest.raises(refimpl.RepeatedVertexFaceError, match="faces 1"):
        TriMesh(SQUARE_V, F)


def test_zero_area_face():
    V = np.vstack([SQUARE_V, [[2, 0, 0]]])  # 0, 1, 4 collinear
    F = np.array([[0, 1, 2], [0, 2, 3], [1, 0, 4]])
    with pytest.raises(refimpl.ZeroAreaFaceError, match="faces 2") as info:
        TriMesh(V, F)
    np.testing.assert_array_equal(info.value.indices, [2])


def test_needle_face_is_valid():
    V = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1e-9, 0]])
    m = TriMesh(V, [[0, 1, 2]])
    assert m.face_areas[0] == pytest.approx(0.5e-9, rel=1e-6)


def test_duplicate_face_in_any_order():
    F = np.array([[0, 1, 2], [0, 2, 3], [2, 0, 1]])
    with pytest.raises(refimpl.DuplicateFaceError, match="face 2 repeats face 0") as info:
        TriMesh(SQUARE_V, F)
    np.testing.assert_array_equal(info.value.indices, [2])


def test_non_manifold_edge_three_fins():
    V = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1]], dtype=float)
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    with pytest.raises(refimpl.NonManifoldEdgeError, match=r"edges \(0, 1\)") as info:
        TriMesh(V, F)
    np.testing.assert_array_equal(info.value.indices, [[0, 1]])
    assert info.value.element == "edge"


def test_pinched_vertex_bowtie():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], dtype=float)
    F = np.array([[0, 1, 2], [0, 3, 4]])  # two triangles touching only at vertex 0
    with pytest.raises(refimpl.NonManifoldVertexError, match="vertices 0") as info:
        TriMesh(V, F)
    np.testing.assert_array_equal(info.value.indices, [0])


def test_pinched_vertex_double_cone_without_boundary():
    # Two closed octahedra glued at one vertex: every edge is manifold, the vertex is not.
    oct_v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.]])
    oct_f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                      [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    # The copy is shifted by +2 in x; its vertex 1 (at x = -1 + 2 = 1) is our vertex 0.
    remap = np.array([6, 0, 7, 8, 9, 10])
    V = np.vstack([oct_v, [[3, 0, 0], [2, 1, 0], [2, -1, 0], [2, 0, 1], [2, 0, -1]]])
    with pytest.raises(refimpl.NonManifoldVertexError, match="vertices 0"):
        TriMesh(V, np.vstack([oct_f, remap[oct_f]]))


def test_unreferenced_vertices_error_or_removal():
    V = np.vstack([SQUARE_V[:2], [[9, 9, 9]], SQUARE_V[2:]])  # vertex 2 unused
    F = np.array([[0, 1, 3], [0, 3, 4]])
    with pytest.raises(refimpl.UnreferencedVertexError, match="vertices 2") as info:
        TriMesh(V, F)
    np.testing.assert_array_equal(info.value.indices, [2])
    m = TriMesh(V, F, remove_unreferenced=True)
    np.testing.assert_array_equal(m.vertex_map, [0, 1, -1, 2, 3])
    np.testing.assert_array_equal(m.F, SQUARE_F)
    np.testing.assert_array_equal(m.V, SQUARE_V)


def test_inconsistent_orientation_and_repair():
    F = np.array([[0, 1, 2], [0, 3, 2]])  # second face runs 0->... the shared edge (0,2) same way
    # face 0 traverses 2->0, face 1 traverses 3->2->0? check: (0,3,2) has halfedges 0->3, 3->2,
    # 2->0; face 0 (0,1,2) has 0->1, 1->2, 2->0: both traverse 2->0.
    with pytest.raises(refimpl.InconsistentOrientationError, match=r"edges \(0, 2\)") as info:
        TriMesh(SQUARE_V, F)
    assert len(info.value.faces_to_flip) == 1
    m = TriMesh(SQUARE_V, F, repair_orientation=True)
    assert len(m.flipped_faces) == 1
    # after repair both faces point the same way
    n = m.face_normals
    assert np.allclose(n[0], n[1])


def test_non_orientable_strip():
    # The closed triangle strip (i, i+1, i+2) mod n: an even n gives an annulus (alternate
    # faces flipped), an odd n a Moebius band. Vertices zig-zag across a twisting band.
    def strip(n):
        t = 2 * np.pi * np.arange(n) / n
        w = np.where(np.arange(n) % 2 == 0, 1.0, -1.0) * 0.3
        V = np.stack([(2 + w * np.cos(t / 2)) * np.cos(t), (2 + w * np.cos(t / 2)) * np.sin(t),
                      w * np.sin(t / 2)], axis=1)
        return V, np.array([[i, (i + 1) % n, (i + 2) % n] for i in range(n)])

    with pytest.raises(refimpl.NonOrientableError) as info:
        TriMesh(*strip(7))
    assert len(info.value.indices) == 7
    with pytest.raises(refimpl.InconsistentOrientationError):
        TriMesh(*strip(8))
    m = TriMesh(*strip(8), repair_orientation=True)
    assert len(m.flipped_faces) == 4 and m.n_boundary_loops == 2


def test_components_and_boundaries_are_valid():
    V = np.vstack([SQUARE_V, SQUARE_V + [5, 0, 0]])
    F = np.vstack([SQUARE_F, SQUARE_F + 4])
    m = TriMesh(V, F)
    assert (m.n_components, m.n_boundary_loops, m.euler_characteristic) == (2, 2, 2)
    np.testing.assert_array_equal(m.component_genus, [0, 0])


def test_immutable():
    m = TriMesh(SQUARE_V, SQUARE_F)
    with pytest.raises(AttributeError):
        m.V = SQUARE_V
    with pytest.raises(ValueError):
        m.V[0, 0] = 1.0
    with pytest.raises(ValueError):
        m.face_areas[0] = 1.0
    with pytest.raises(ValueError):
        m.edges[0, 0] = 1


def test_duplicate_pillow_and_duplicate_inside_closed_mesh():
    # An isolated pair of identical triangles (opposite orientations) closes up into a
    # "pillow": every edge has exactly two faces, so only the duplicate check can catch it.
    V = SQUARE_V[:3]
    with pytest.raises(refimpl.DuplicateFaceError, match="face 1 repeats face 0"):
        TriMesh(V, [[0, 1, 2], [0, 2, 1]])
    # A duplicated face of a closed tetrahedron over-fills its edges: still a duplicate error.
    tet_f = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    tet_v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
    with pytest.raises(refimpl.DuplicateFaceError, match="face 4 repeats face 3"):
        TriMesh(tet_v, tet_f + [[3, 2, 1]])

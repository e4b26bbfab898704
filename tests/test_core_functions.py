"""The public pure functions under ``TriMesh``'s cached properties, called directly on arrays:
``refimpl.geometry``, ``refimpl.topology``, ``refimpl.validation``, the incidence matrices of
``refimpl.cycles`` and the fast scalar assembly. The expected values are worked out by hand on
the right triangle p0 = (0, 0), p1 = (2, 0), p2 = (0, 1) (legs 2 and 1: the same triangle
``tests/test_geometry.py`` checks through the mesh's properties), on the unit square split
along (1, 2), and on two triangles that share only a vertex; the fast forms are compared with
the reference forms they stand for."""

from fractions import Fraction

import numpy as np
import pytest
import scipy.sparse as sps

import refimpl
from refimpl import TriMesh, cycles, families, scalar
from refimpl import edge as E
from refimpl import geometry as G
from refimpl import topology as T
from refimpl import validation

EPS = np.finfo(float).eps

RV = np.array([[0.0, 0, 0], [2, 0, 0], [0, 1, 0]])
RF = np.array([[0, 1, 2]])
SQ_V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
SQ_F = np.array([[0, 1, 2], [1, 3, 2]])
# two triangles sharing vertex 0 only (a "bowtie": vertex 0 has two fans)
BOW_V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]])
BOW_F = np.array([[0, 1, 2], [0, 3, 4]])


def _inc(F, n):
    return T.edge_incidence(np.asarray(F), n)


# ---------------------------------------------------------------------------------------------
# geometry
# ---------------------------------------------------------------------------------------------

def test_right_triangle_positions_to_metric():
    """(p1 − p0) × (p2 − p0) = (2, 0, 0) × (0, 1, 0) = (0, 0, 2); |t| = 1; squared opposite
    edge lengths |p1p2|² = 5, |p2p0|² = 1, |p0p1|² = 4; angles π/2, atan ½, atan 2 with
    cotangents 0, 2, ½."""
    np.testing.assert_array_equal(G.face_area_vectors(RV, RF), [[0, 0, 2]])
    np.testing.assert_array_equal(G.face_areas(RV, RF), [1.0])
    np.testing.assert_array_equal(G.face_normals(RV, RF), [[0, 0, 1]])
    np.testing.assert_array_equal(G.local_edge_lengths_squared(RV, RF), [[5, 1, 4]])
    av, l2 = G.area_vectors_and_lengths(RV, RF)
    np.testing.assert_array_equal(av, [[0, 0, 2]])
    np.testing.assert_array_equal(l2, [[5, 1, 4]])
    angles = [np.pi / 2, np.arctan(0.5), np.arctan(2.0)]
    np.testing.assert_allclose(G.corner_angles(RV, RF), [angles], atol=2 * EPS)
    np.testing.assert_allclose(G.cotangents(RV, RF), [[0, 2, 0.5]], atol=4 * EPS)
    # the intrinsic route: the same from l2 and the area alone
    l2, area = np.array([[5.0, 1, 4]]), np.array([1.0])
    np.testing.assert_allclose(G.corner_angles_from(l2, area), [angles], atol=2 * EPS)
    np.testing.assert_allclose(G.cotangents_from(l2, area), [[0, 2, 0.5]], atol=4 * EPS)
    np.testing.assert_array_equal(G.cross(np.array([[2.0, 0, 0]]), np.array([[0.0, 1, 0]])),
                                  [[0, 0, 2]])
    P = G.corner_positions(TriMesh(RV, RF))
    np.testing.assert_array_equal(P, RV[RF])


def test_cross_is_the_cross_product():
    a, b = np.random.default_rng(0).standard_normal((2, 50, 3))
    np.testing.assert_allclose(G.cross(a, b), np.cross(a, b), atol=8 * EPS)
    np.testing.assert_allclose(np.einsum("ki,ki->k", G.cross(a, b), a), 0, atol=32 * EPS)


def test_right_triangle_dual_areas_and_defects():
    """Barycentric areas |t|/3; circumcentric (Voronoi) area of corner i, (|e_ij|² cot θ_k +
    |e_ik|² cot θ_j)/8: corner 0 (the right angle) (4·½ + 1·2)/8 = ½, corner 1 (4·½ + 5·0)/8
    = ¼, corner 2 (1·2 + 5·0)/8 = ¼ (the circumcentre is the hypotenuse midpoint (1, ½));
    boundary defects π − θ, interior ones 2π − Σθ."""
    F, nV = RF, 3
    area = np.array([1.0])
    np.testing.assert_allclose(G.barycentric_areas(F, area, nV), [1 / 3] * 3, atol=EPS)
    l2, cot = np.array([[5.0, 1, 4]]), np.array([[0.0, 2, 0.5]])
    np.testing.assert_allclose(G.circumcentric_areas(F, l2, cot, nV), [0.5, 0.25, 0.25], atol=2 * EPS)
    angles = np.array([[np.pi / 2, np.arctan(0.5), np.arctan(2.0)]])
    np.testing.assert_allclose(G.angle_defects(F, angles, np.ones(3, bool)), np.pi - angles[0],
                               atol=4 * EPS)
    # an interior vertex gets 2π − Σθ: mark vertex 0 interior
    got = G.angle_defects(F, angles, np.array([False, True, True]))
    assert got[0] == pytest.approx(2 * np.pi - np.pi / 2, abs=4 * EPS)


def test_right_triangle_frames_and_vertex_normals():
    """e1 along corner 0 → 1 (+x), e2 = n × e1 (+y); vertex normals of a flat face are its
    normal; the vertex frame's e1 points at the first one-ring neighbour."""
    n = np.array([[0.0, 0, 1]])
    np.testing.assert_allclose(G.face_frames(RV, RF, n), [[[1, 0, 0], [0, 1, 0]]], atol=EPS)
    angles = np.array([[np.pi / 2, np.arctan(0.5), np.arctan(2.0)]])
    np.testing.assert_allclose(G.vertex_normals(RV, RF, angles, n), [[0, 0, 1]] * 3, atol=EPS)
    m = TriMesh(RV, RF)
    off, ring, _ = T.one_rings(RF, m.next_corner_ccw, 3)
    Fr = G.vertex_frames(RV, np.array([[0.0, 0, 1]] * 3), off, ring)
    for v in range(3):
        d = RV[ring[off[v]]] - RV[v]
        np.testing.assert_allclose(Fr[v, 0], d / np.linalg.norm(d), atol=2 * EPS)
        np.testing.assert_allclose(Fr[v, 1], np.cross([0, 0, 1], Fr[v, 0]), atol=2 * EPS)


def test_lengths_only_functions():
    """Gathering per-edge lengths, degenerate faces and isometric layouts from l2 alone."""
    m = TriMesh(SQ_V, SQ_F)
    lengths = np.asarray(m.edge_lengths)
    l2 = G.local_lengths_squared_from_edge_lengths(lengths, np.asarray(m.face_edges))
    np.testing.assert_allclose(l2, [[2, 1, 1], [1, 2, 1]], atol=4 * EPS)  # the diagonal is √2
    # lengths (1, 1, 2) attain the triangle inequality, (1, 1, 3) violate it, (3, 4, 5) do not
    bad = G.degenerate_faces_from_lengths(np.array([[1.0, 1, 4], [1, 1, 9], [9, 16, 25]]))
    np.testing.assert_array_equal(bad, [0, 1])
    # the 3-4-5 triangle (opposite corners 0, 1, 2): corner 0 at the origin, corner 1 at
    # (|e2|, 0) = (5, 0), corner 2 at x = (25 + 16 − 9)/10 = 3.2, y = 2·6/5 = 2.4
    P = G.face_layouts_from_lengths(np.array([[9.0, 16, 25]]))
    np.testing.assert_allclose(P, [[[0, 0, 0], [5, 0, 0], [3.2, 2.4, 0]]], atol=8 * EPS)


def test_face_metric_fast_is_the_reference():
    m = families.torus(1.0, 0.4, 12, 8)
    V, F = np.asarray(m.V), np.asarray(m.F)
    fast, ref = G.face_metric_fast(V, F), G.face_metric(V, F, fast=False)
    for a, b in zip(fast, ref):
        np.testing.assert_allclose(a, b, rtol=4 * EPS, atol=4 * EPS * np.abs(V).max() ** 2)


# ---------------------------------------------------------------------------------------------
# topology
# ---------------------------------------------------------------------------------------------

def test_edge_incidence_fast_is_the_reference_and_a_record():
    for F, n in [(SQ_F, 4), (BOW_F, 5), (np.asarray(families.genus2(0.4).F), None)]:
        n = n or int(F.max()) + 1
        a, b = T.edge_incidence_fast(F, n), T.edge_incidence(F, n, fast=False)
        assert isinstance(a, T.EdgeIncidence) and isinstance(b, T.EdgeIncidence)
        for field in ("edges", "face_edges", "face_edge_signs", "edge_face_count"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def test_square_incidence_tables():
    """Square (0,1,2), (1,3,2): edges (0,1) (0,2) (1,2) (1,3) (2,3); the diagonal (1,2) is the
    one interior edge, traversed 1 → 2 by face 0 (local edge 0, slot 0) and 2 → 1 by face 1
    (local edge 1, slot 4); the boundary runs 0 → 1 → 3 → 2 → 0."""
    inc = _inc(SQ_F, 4)
    np.testing.assert_array_equal(inc.edges, [[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]])
    ids, a, b = T.interior_edge_slots(inc)
    assert ids.tolist() == [2] and sorted([int(a[0]), int(b[0])]) == [0, 4]
    he = T.boundary_halfedges(SQ_F, inc.edge_face_count, inc.face_edges)
    assert sorted(map(tuple, he.tolist())) == [(0, 1), (1, 3), (2, 0), (3, 2)]
    loops = T.boundary_loops(he, 4)
    assert [list(map(int, lp)) for lp in loops] == [[0, 1, 3, 2]]
    faces, local = T.edge_faces_table(T.edge_slot_table(inc)[0])
    np.testing.assert_array_equal(faces[2], [0, 1])   # low -> high is face 0
    np.testing.assert_array_equal(local[2], [0, 1])
    np.testing.assert_array_equal(faces[0], [0, -1])  # boundary edge 0 -> 1 of face 0 only
    n_comp, label = T.face_adjacency_components(inc)
    assert n_comp == 1 and label.tolist() == [0, 0]
    non_orientable, flip = T.orientation_double_cover(inc)
    assert len(non_orientable) == 0 and not flip.any()


def test_orientation_double_cover_flips_the_stray_face():
    """Face 1 stored clockwise ((1,2,3) traverses the diagonal 1 → 2 like face 0): the cover
    says flip exactly the smaller side, face 1; an edge-disconnected pair is two components."""
    inc = _inc(np.array([[0, 1, 2], [1, 2, 3]]), 4)
    non_orientable, flip = T.orientation_double_cover(inc)
    assert len(non_orientable) == 0 and flip.tolist() == [False, True]
    n_comp, label = T.face_adjacency_components(_inc(BOW_F, 5))
    assert n_comp == 2 and label[0] != label[1]


def test_one_rings_and_pinched_vertices():
    """Square: vertex 1's ring starts across its outgoing boundary edge (1 → 3) and turns
    counter-clockwise: 3, 2, 0 with faces 1, 0, −1. The bowtie's vertex 0 has two fans, it is
    pinched (the fast walk and the reference agree)."""
    m = TriMesh(SQ_V, SQ_F)
    off, ring, faces = T.one_rings(SQ_F, m.next_corner_ccw, 4)
    assert ring[off[1]:off[2]].tolist() == [3, 2, 0] and faces[off[1]:off[2]].tolist() == [1, 0, -1]
    inc = _inc(BOW_F, 5)
    nc = T.corner_next_ccw(inc)
    assert T.pinched_vertices_fast(BOW_F, nc, 5).tolist() == [0]
    assert T.pinched_vertices(BOW_F, nc, 5, fast=False).tolist() == [0]
    assert T.pinched_vertices_fast(SQ_F, m.next_corner_ccw, 4).tolist() == []


# ---------------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------------

def test_validate_returns_the_validated_records():
    r = validation.validate(RV, RF)
    assert isinstance(r, validation.ValidatedArrays) and isinstance(r.faces, validation.ValidatedFaces)
    np.testing.assert_array_equal(r.face_area_vectors, [[0, 0, 2]])
    np.testing.assert_array_equal(r.local_edge_lengths_squared, [[5, 1, 4]])
    with pytest.raises(refimpl.ZeroAreaFaceError):
        validation.validate(np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]]), RF)
    with pytest.raises(refimpl.MeshError):
        validation.validate(RV, np.array([[0, 1, 5]]))


def test_validate_lengths_returns_its_record():
    """The square by edge lengths: canonical edges (0,1) (0,2) (1,2) (1,3) (2,3) with lengths
    1, 1, √2, 1, 1; a diagonal of length 3 breaks the triangle inequality."""
    lengths = np.array([1.0, 1.0, np.sqrt(2.0), 1.0, 1.0])
    r = validation.validate_lengths(SQ_F, lengths)
    assert isinstance(r, validation.ValidatedLengths) and isinstance(r.faces, validation.ValidatedFaces)
    np.testing.assert_allclose(r.local_edge_lengths_squared, [[2, 1, 1], [1, 2, 1]], atol=4 * EPS)
    bad = lengths.copy()
    bad[2] = 3.0
    with pytest.raises(refimpl.TriangleInequalityError):
        validation.validate_lengths(SQ_F, bad)


# ---------------------------------------------------------------------------------------------
# incidence matrices and the fast scalar assembly
# ---------------------------------------------------------------------------------------------

def test_cycles_incidences_are_d0_and_d1():
    """edge_vertex_incidence: −1 at i, +1 at j for edge (i, j) — d0; face_edge_incidence:
    the face's edge signs — d1; on the square, literally, and d1 d0 = 0 on a genus-2 mesh."""
    m = TriMesh(SQ_V, SQ_F)
    want0 = [[-1, 1, 0, 0], [-1, 0, 1, 0], [0, -1, 1, 0], [0, -1, 0, 1], [0, 0, -1, 1]]
    np.testing.assert_array_equal(cycles.edge_vertex_incidence(m).toarray(), want0)
    # face 0 = 0→1→2: (0,1) +, (1,2) +, (2,0) is (0,2) reversed −; face 1 = 1→3→2→1:
    # (1,3) +, (3,2) is (2,3) reversed −, (2,1) is (1,2) reversed −
    want1 = [[1, -1, 1, 0, 0], [0, 0, -1, 1, -1]]
    np.testing.assert_array_equal(cycles.face_edge_incidence(m).toarray(), want1)
    g = families.genus2(0.4)
    assert abs(cycles.face_edge_incidence(g) @ cycles.edge_vertex_incidence(g)).max() == 0
    assert abs(cycles.edge_vertex_incidence(g) - E.d0(g)).max() == 0


def test_fast_cotan_laplacian_and_vertex_pattern():
    m = families.genus2(0.4)
    fast, ref = scalar.cotan_laplacian_fast(m), scalar.cotan_laplacian(m, fast=False)
    assert abs(fast - ref).max() <= 64 * EPS * abs(ref).max()
    indptr, indices, _ = scalar.vertex_pattern(m)
    # the pattern is the vertex adjacency plus the diagonal, row by row, sorted
    A = (abs(E.d0(m)).T @ abs(E.d0(m)) + sps.identity(m.n_vertices)).tocsr()
    A.sort_indices()
    np.testing.assert_array_equal(indptr, A.indptr)
    np.testing.assert_array_equal(indices, A.indices)


# ---------------------------------------------------------------------------------------------
# singularity specifications (refimpl.cycles), shared by the face and vertex designs
# ---------------------------------------------------------------------------------------------

def test_index_fraction_accepts_exact_multiples_of_one_over_n():

    assert cycles.index_fraction(1, 1, "vertex 0") == Fraction(1)
    assert cycles.index_fraction("-1/3", 3, "vertex 0") == Fraction(-1, 3)
    assert cycles.index_fraction(Fraction(2, 4), 2, "vertex 0") == Fraction(1, 2)
    # the float k/n evaluates to is accepted as k/n exactly
    assert cycles.index_fraction(1 / 3, 3, "vertex 0") == Fraction(1, 3)
    assert cycles.index_fraction(-0.25, 4, "face 2") == Fraction(-1, 4)


@pytest.mark.parametrize("x, n", [(0.3333, 3), (0.5, 3), ("1/2", 3), (float("nan"), 2),
                                  (float("inf"), 1), ("one", 1), (None, 1)])
def test_index_fraction_refuses_what_is_not_in_the_lattice(x, n):
    with pytest.raises(cycles.SingularityError, match="vertex 7") as info:
        cycles.index_fraction(x, n, "vertex 7", [7])
    assert list(info.value.faces) == [7]


def test_parse_singularities_returns_elements_indices_and_angles_in_dict_order():

    el, idx, ang = cycles.parse_singularities({4: 1, 0: (Fraction(-1, 2), 0.25)}, 2, 5,
                                              "face", orientations=True)
    np.testing.assert_array_equal(el, [4, 0])
    assert el.dtype == np.int64
    assert idx == [Fraction(1), Fraction(-1, 2)]
    assert ang == {0: 0.25}


@pytest.mark.parametrize("spec, kw, match", [
    ([(0, 1)], {}, "must be a dict"),
    ({5: 1}, {}, r"vertex 5 is not a vertex index in \[0, 5\)"),
    ({-1: 1}, {}, "not a vertex index"),
    ({True: 1}, {}, "not a vertex index"),
    ({2: 1}, {"boundary": np.array([0, 0, 1, 0, 0], bool)}, "vertex 2 is on the boundary"),
    ({1: (1, 0.5)}, {"orientations": True}, "orientation is defined for index ±1/n only"),
    ({1: (Fraction(1, 2), float("nan"))}, {"orientations": True}, "not finite"),
    ({1: (Fraction(1, 2), 0.1, 2)}, {"orientations": True}, r"expected \(index, angle\)"),
])
def test_parse_singularities_names_the_bad_entry(spec, kw, match):
    with pytest.raises(cycles.SingularityError, match=match):
        cycles.parse_singularities(spec, 2, 5, "vertex", **kw)


def test_check_singularities_first_refuses_the_old_argument_order():
    sig = "trivial_connection(mesh, singularities, n=1)"
    cycles.check_singularities_first(sig, {0: 1}, 1)  # the documented order passes
    cycles.check_singularities_first(sig, {}, 4)
    with pytest.raises(TypeError, match=r"trivial_connection\(mesh, singularities, n=1\)"):
        cycles.check_singularities_first(sig, 4, {0: 1})
    with pytest.raises(TypeError, match="comes before n"):
        cycles.check_singularities_first(sig, {0: 1}, {1: 1})
    with pytest.raises(TypeError, match="comes before n"):
        cycles.check_singularities_first(sig, np.int64(2), 1)

"""The fast paths of validation and assembly (issue 2, section 6) agree with their slow,
obviously-correct forms: packed-key sort vs stable argsort, the fan walk vs connected
components, the precomputed CSR structure vs scipy's COO conversion and sort."""

import numpy as np
import pytest
import scipy.sparse as sp

import refimpl
from refimpl import TriMesh, families
from refimpl import geometry as G
from refimpl import topology as T
from refimpl.validation import zero_area_faces


def _meshes():
    yield families.icosphere(2)
    yield families.torus(n_major=12, n_minor=8)
    yield families.flat_disk(4)
    yield families.annulus(n_rings=3)
    yield families.genus2(h=0.3)


def _fan(n, centre=0, first_rim=1, z=0.0):
    """Closed disk fan: centre vertex, n rim vertices CCW in the plane z (normal +z)."""
    t = 2 * np.pi * np.arange(n) / n
    V = np.vstack([[0, 0, z], np.stack([np.cos(t), np.sin(t), z + 0 * t], axis=1)])
    rim = first_rim + np.arange(n)
    F = np.stack([np.full(n, centre), rim, np.roll(rim, -1)], axis=1)
    return V, F


@pytest.mark.parametrize("mesh", list(_meshes()), ids=["icosphere", "torus", "disk", "annulus", "genus2"])
def test_packed_sort_equals_stable_argsort(mesh):
    F, n = np.array(mesh.F), mesh.n_vertices
    a = T.edge_incidence(F, n, sort_method="packed")
    b = T.edge_incidence(F, n, sort_method="argsort")
    for name in ("edges", "face_edges", "face_edge_signs", "edge_face_count",
                 "slots_by_edge", "edge_offsets"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    # The documented order: within an edge, low->high slots first, then by slot index.
    s = a.face_edge_signs.ravel()[a.slots_by_edge]
    e = a.face_edges.ravel()[a.slots_by_edge]
    key = np.lexsort((a.slots_by_edge, s < 0, e))
    np.testing.assert_array_equal(key, np.arange(len(key)))


def test_packed_sort_refuses_overflow():
    with pytest.raises(ValueError, match="exceed 63"):
        T._sorted_halfedges(np.zeros((3, 3), dtype=np.int64), 30, "packed")


def test_key_blocks_cover_every_face(monkeypatch):
    m = families.genus2(h=0.3)
    a = T.edge_incidence(np.array(m.F), m.n_vertices)
    monkeypatch.setattr(T, "_BLOCK", 5)
    for method in ("packed", "argsort"):
        b = T.edge_incidence(np.array(m.F), m.n_vertices, sort_method=method)
        for name in ("edges", "face_edges", "face_edge_signs", "slots_by_edge", "twin_slots",
                     "reversed_by_edge"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_edge_slot_table_literal():
    # Two triangles (0,1,2), (2,1,3) share edge (1,2). Face 0: slot 0 runs 1->2, slot 1 2->0,
    # slot 2 0->1. Face 1: slot 3 runs 1->3, slot 4 3->2, slot 5 2->1.
    inc = T.edge_incidence(np.array([[0, 1, 2], [2, 1, 3]]), 4)
    table, wrong = T.edge_slot_table(inc)
    np.testing.assert_array_equal(inc.edges, [[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]])
    np.testing.assert_array_equal(table, [[2, -1], [-1, 1], [0, 5], [3, -1], [-1, 4]])
    assert len(wrong) == 0
    # Flip face 1: both faces run 1->2; edge 2 is reported.
    inc = T.edge_incidence(np.array([[0, 1, 2], [1, 2, 3]]), 4)
    np.testing.assert_array_equal(T.edge_slot_table(inc)[1], [2])
    np.testing.assert_array_equal(T.wrong_way_edges(inc), [2])
    # Three fins on edge (0,1) (edge 0) plus a consistent pair elsewhere: only edge 0.
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    inc = T.edge_incidence(F, 5)
    assert inc.edges[0].tolist() == [0, 1] and inc.edge_face_count[0] == 3
    np.testing.assert_array_equal(T.wrong_way_edges(inc), [0])


def test_wrong_way_edges_match_a_direction_count():
    # Old definition: an edge is wrong-way iff some direction is used more than once.
    rng = np.random.default_rng(1)
    m = families.icosphere(2)
    F = np.array(m.F)
    flip = rng.random(len(F)) < 0.3
    F[flip] = F[flip][:, ::-1]
    inc = T.edge_incidence(F, m.n_vertices)
    key = 2 * inc.face_edges.ravel() + (inc.face_edge_signs.ravel() < 0)
    expected = np.unique(np.flatnonzero(np.bincount(key, minlength=2 * m.n_edges) > 1) // 2)
    assert len(expected) > 0
    np.testing.assert_array_equal(T.wrong_way_edges(inc), expected)


def test_walk_and_components_agree_on_manifold_meshes():
    for m in _meshes():
        F = np.array(m.F)
        for walk in (1, 2, 64):
            assert len(T.pinched_vertices(F, m.next_corner_ccw, m.n_vertices,
                                          max_walk=walk)) == 0


def _two_closed_cones_sharing_apex():
    V1, F1 = _fan(5, z=0.0)
    V2, F2 = _fan(5, z=1.0)
    # cone 1: apex 0 above rim 1..5 at z=-1 ... built from fans closed by a bottom vertex
    V = np.vstack([[0, 0, 0],
                   V1[1:] + [0, 0, -1], [[0, 0, -1.5]],
                   V2[1:] + [0, 0, 0], [[0, 0, 1.5]]])
    rim1, bot1 = np.arange(1, 6), 6
    rim2, top2 = np.arange(7, 12), 12
    Fa = np.stack([np.zeros(5, int), np.roll(rim1, -1), rim1], axis=1)  # apex cone, downwards
    Fb = np.stack([np.full(5, bot1), rim1, np.roll(rim1, -1)], axis=1)
    Fc = np.stack([np.zeros(5, int), rim2, np.roll(rim2, -1)], axis=1)
    Fd = np.stack([np.full(5, top2), np.roll(rim2, -1), rim2], axis=1)
    return V, np.vstack([Fa, Fb, Fc, Fd])


@pytest.mark.parametrize("walk", [1, 3, 64])
def test_pinched_literal_cases(walk):
    # (a) bow tie: two boundary fans (two chains) at vertex 0
    F = np.array([[0, 1, 2], [0, 3, 4]])
    inc = T.edge_incidence(F, 5)
    nc = T.corner_next_ccw(inc)
    np.testing.assert_array_equal(T.pinched_vertices(F, nc, 5, max_walk=walk), [0])
    # (b) two closed cones touching at their apex 0: two cycles, no chain
    V, F = _two_closed_cones_sharing_apex()
    inc = T.edge_incidence(F, len(V))
    table, wrong = T.edge_slot_table(inc)
    assert len(wrong) == 0 and inc.edge_face_count.max() == 2
    nc = T.corner_next_ccw(inc)
    np.testing.assert_array_equal(T.pinched_vertices(F, nc, len(V), max_walk=walk), [0])
    # (c) one cycle and one chain at vertex 0: closed cone plus a loose triangle on its apex
    F = np.vstack([F[:10], [[0, 13, 14]]])
    inc = T.edge_incidence(F, 15)
    nc = T.corner_next_ccw(inc)
    np.testing.assert_array_equal(T.pinched_vertices(F, nc, 15, max_walk=walk), [0])


def test_large_fans_use_the_exact_fallback():
    # Centre of a 100-triangle fan: the walk gives up after max_walk = 64 rounds.
    V, F = _fan(100)
    m = TriMesh(V, F)
    assert m.n_boundary_loops == 1
    # Two such fans sharing the centre (second one lifted to z = 1 except the centre).
    V2, F2 = _fan(90, first_rim=101, z=1.0)
    V = np.vstack([V, V2[1:]])
    F = np.vstack([F, F2])
    with pytest.raises(refimpl.NonManifoldVertexError, match="vertices 0"):
        TriMesh(V, F)
    inc = T.edge_incidence(F, len(V))
    nc = T.corner_next_ccw(inc)
    for walk in (1, 64, 1000):
        np.testing.assert_array_equal(T.pinched_vertices(F, nc, len(V), max_walk=walk), [0])


@pytest.mark.parametrize("mesh", list(_meshes()), ids=["icosphere", "torus", "disk", "annulus", "genus2"])
def test_csr_pattern_equals_scipy_conversion(mesh):
    n, E = mesh.n_vertices, np.asarray(mesh.edges)
    indptr, indices, source = T.vertex_csr_pattern(E, n)
    rng = np.random.default_rng(0)
    d, w = rng.standard_normal(n), rng.standard_normal(len(E))
    A = sp.csr_matrix((np.take(np.concatenate([d, w]), source), indices, indptr), shape=(n, n))
    rows = np.concatenate([np.arange(n), E[:, 0], E[:, 1]])
    cols = np.concatenate([np.arange(n), E[:, 1], E[:, 0]])
    B = sp.coo_matrix((np.concatenate([d, w, w]), (rows, cols)), shape=(n, n)).tocsr()
    B.sort_indices()
    np.testing.assert_array_equal(A.indptr, B.indptr)
    np.testing.assert_array_equal(A.indices, B.indices)
    np.testing.assert_array_equal(A.data, B.data)


def test_assembled_matrices_have_truly_sorted_indices():
    m = families.icosphere(2)
    for M in (refimpl.cotan_laplacian(m), refimpl.mass_matrix(m, "galerkin")):
        C = sp.csr_matrix((M.data.copy(), M.indices.copy(), M.indptr.copy()), shape=M.shape)
        C.has_sorted_indices = False
        C.sort_indices()
        np.testing.assert_array_equal(C.indices, M.indices)
        # the matrix owns its index arrays (the cached pattern is shared and read-only)
        assert M.indices.flags.writeable and M.indptr.flags.writeable


def test_face_metric_matches_the_plain_formulas():
    m = families.icosphere(2)
    V, F = np.array(m.V), np.array(m.F)
    vec, l2, areas, degenerate = G.face_metric(V, F)
    p = V[F]
    np.testing.assert_array_equal(vec, np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]))
    ref_l2 = np.stack([((p[:, (k + 2) % 3] - p[:, (k + 1) % 3]) ** 2).sum(1)
                       for k in range(3)], axis=1)
    np.testing.assert_allclose(l2, ref_l2, rtol=4 * np.finfo(float).eps, atol=0)
    np.testing.assert_allclose(areas, 0.5 * np.linalg.norm(vec, axis=1),
                               rtol=2 * np.finfo(float).eps, atol=0)
    assert not degenerate.any()
    # a collinear face and a needle: only the collinear one is degenerate, as in validation
    V2 = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0.5, 1e-6, 0]], dtype=float)
    F2 = np.array([[0, 1, 2], [0, 1, 3]])
    vec, l2, _, degenerate = G.face_metric(V2, F2)
    np.testing.assert_array_equal(np.flatnonzero(degenerate), [0])
    np.testing.assert_array_equal(zero_area_faces(vec, l2), [0])


def test_face_metric_blocks_cover_every_face(monkeypatch):
    m = families.icosphere(2)
    V, F = np.array(m.V), np.array(m.F)
    whole = G.face_metric(V, F)
    monkeypatch.setattr(G, "_BLOCK", 7)  # 320 faces: 45 full blocks and a partial one
    for a, b in zip(whole, G.face_metric(V, F)):
        np.testing.assert_array_equal(a, b)


def test_trimesh_copies_the_callers_arrays():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    F = np.array([[0, 1, 2]], dtype=np.int64)
    m = TriMesh(V, F)
    assert V.flags.writeable and F.flags.writeable
    assert not np.shares_memory(m.V, V) and not np.shares_memory(m.F, F)
    V[0, 0] = 5.0
    F[0] = [0, 2, 1]
    assert m.V[0, 0] == 0.0 and m.F[0].tolist() == [0, 1, 2]


@pytest.mark.parametrize("kind", ["barycentric", "circumcentric", "mixed"])
def test_blocked_per_corner_kernels_equal_the_whole_array(kind, monkeypatch):
    from refimpl import scalar
    from refimpl._generated import p1

    m = families.delaunay_sphere(300, seed=3)  # irregular, with obtuse faces
    kernel = {"barycentric": p1.p1_lumped_mass, "circumcentric": p1.circumcentric_areas,
              "mixed": p1.mixed_voronoi_areas}[kind]
    whole = kernel(np.asarray(m.V)[np.asarray(m.F)])
    monkeypatch.setattr(scalar, "_BLOCK", 37)  # 596 faces: 16 full blocks and a partial one
    np.testing.assert_array_equal(scalar._per_corner(m, kernel), whole)
    M = refimpl.mass_matrix(m, kind)
    if kind != "barycentric":
        # mass_matrix evaluates the dual areas from the cached metric instead: the same
        # areas, up to rounding, on every face (obtuse ones included)
        whole_len = {"circumcentric": p1.circumcentric_areas_from_lengths,
                     "mixed": p1.mixed_voronoi_areas_from_lengths}[kind](
            m.local_edge_lengths_squared, m.face_areas)
        np.testing.assert_allclose(whole_len, whole, rtol=0,
                                   atol=8 * np.finfo(float).eps * m.face_areas.max())
        whole = whole_len
    ref = np.bincount(np.asarray(m.F).ravel(), weights=whole.ravel(), minlength=m.n_vertices)
    np.testing.assert_array_equal(M.diagonal(), ref)


@pytest.mark.parametrize("mesh", list(_meshes()), ids=["icosphere", "torus", "disk", "annulus",
                                                      "genus2"])
def test_twin_slots_pair_the_two_traversals(mesh):
    inc = T.edge_incidence(np.array(mesh.F), mesh.n_vertices)
    twin = inc.twin_slots
    e = inc.face_edges.ravel()
    has = twin >= 0
    np.testing.assert_array_equal(has, inc.edge_face_count[e] == 2)
    np.testing.assert_array_equal(twin[twin[has]], np.flatnonzero(has))
    np.testing.assert_array_equal(e[twin[has]], e[has])
    s = inc.face_edge_signs.ravel()
    np.testing.assert_array_equal(s[twin[has]], -s[has])  # consistently oriented input
    tail, head = np.array(mesh.F)[:, [1, 2, 0]].ravel(), np.array(mesh.F)[:, [2, 0, 1]].ravel()
    key = np.stack([np.minimum(tail, head), np.maximum(tail, head)], axis=1)
    np.testing.assert_array_equal(inc.edges[e], key)


def test_unpacked_scatter_branch_gives_the_same_incidence(monkeypatch):
    m = families.genus2(h=0.3)
    a = T.edge_incidence(np.array(m.F), m.n_vertices)
    monkeypatch.setattr(T, "_PACK_SLOTS_BELOW", 0)  # the branch for n_slots >= 2**31
    b = T.edge_incidence(np.array(m.F), m.n_vertices)
    np.testing.assert_array_equal(a.face_edges, b.face_edges)
    np.testing.assert_array_equal(a.twin_slots, b.twin_slots)


def test_blocked_element_assembly_equals_dense_sum(monkeypatch):
    from refimpl import scalar
    from refimpl._generated import p1

    m = families.delaunay_sphere(200, seed=5)
    monkeypatch.setattr(scalar, "_BLOCK", 29)  # 396 faces: 13 full blocks and a partial one
    L = refimpl.cotan_laplacian(m).toarray()
    M = refimpl.mass_matrix(m, "galerkin").toarray()
    # reference: scatter every element entry K_f[a, b] into (F[f, a], F[f, b]) densely
    F = np.asarray(m.F)
    rows, cols = np.repeat(F, 3, axis=1).ravel(), np.tile(F, (1, 3)).ravel()
    for got, local in ((L, p1.p1_stiffness_from_lengths(m.local_edge_lengths_squared,
                                                        m.face_areas)),
                       (M, p1.p1_mass(np.asarray(m.V)[F]))):
        ref = np.zeros((m.n_vertices, m.n_vertices))
        np.add.at(ref, (rows, cols), local.reshape(len(F), 9).ravel())
        np.testing.assert_allclose(got, ref, rtol=0, atol=8 * np.finfo(float).eps * abs(ref).max())


def test_next_in_face_literal():
    np.testing.assert_array_equal(T._next_in_face(np.array([0, 1, 2, 3, 4, 5, 302, -1])),
                                  [1, 2, 0, 4, 5, 3, 300, -1])


def test_lazy_face_edge_signs_literal_and_read_only():
    # face (0, 2, 1): local edge 0 runs 2->1 (-1), edge 1 runs 1->0 (-1), edge 2 runs 0->2 (+1)
    inc = T.edge_incidence(np.array([[0, 2, 1], [0, 1, 3]]), 4)
    np.testing.assert_array_equal(inc.face_edge_signs, [[-1, -1, 1], [1, -1, 1]])
    assert not inc.face_edge_signs.flags.writeable
    # aligned with the sorted direction bits
    np.testing.assert_array_equal(inc.face_edge_signs.ravel()[inc.slots_by_edge] < 0,
                                  inc.reversed_by_edge)


def test_oriented_pillow_check_agrees_with_the_general_one():
    from refimpl.validation import _has_pillow

    cases = {
        "pillow": (np.array([[0, 1, 2], [0, 2, 1]]), 3, True),
        "pillow next to a disk": (np.vstack([_fan(6)[1], [[7, 8, 9], [7, 9, 8]]]), 10, True),
        "tetrahedron": (np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]), 4, False),
        "disk": (_fan(6)[1], 7, False),
    }
    for name, (F, n, expected) in cases.items():
        inc = T.edge_incidence(F, n)
        assert len(T.wrong_way_edges(inc)) == 0, name
        assert _has_pillow(inc) is expected, name
        nc, pillow = T.corner_next_and_pillows(inc)
        assert pillow is expected, name
        np.testing.assert_array_equal(nc, T.corner_next_ccw(inc))
    # pinched-free closed and open meshes: the closed-mesh shortcut of pinched_vertices
    for m in _meshes():
        assert len(T.pinched_vertices(np.array(m.F), m.next_corner_ccw, m.n_vertices)) == 0

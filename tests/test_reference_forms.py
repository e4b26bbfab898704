"""The reference forms of the topology, geometry and scalar operators (the code a chapter
links to, written as the maths reads: sorted pairs and ``np.unique``, explicit cross products,
triplet assembly of Eq. 11) against the fast forms that are the default: exactly equal for
topology, equal to rounding for geometry and the cotan Laplacian, on the shared meshes, the
generated families and literal non-manifold cases."""

import numpy as np
import pytest

from refimpl import TriMesh, families
from refimpl import geometry as G
from refimpl import scalar
from refimpl import topology as T
from refimpl.io import read_mesh

EPS = np.finfo(float).eps
SHARED = ["spot.obj", "decimated-knight.off", "camelhead.off", "kitten.obj", "3holes.off",
          "annulus.obj", "circle.obj", "eight.off"]  # valid meshes (TriMesh loads them)
FAMILIES = {
    "icosphere": lambda: families.icosphere(3),
    "torus": lambda: families.torus(n_major=12, n_minor=8),
    "disk": lambda: families.flat_disk(6),
    "annulus": lambda: families.annulus(n_rings=4),
    "genus2": lambda: families.genus2(h=0.3),
    "delaunay_sphere": lambda: families.delaunay_sphere(300, seed=2),
}
FIELDS = ("edges", "face_edges", "edge_face_count", "slots_by_edge", "edge_offsets",
          "reversed_by_edge", "twin_slots", "face_edge_signs")


@pytest.fixture(scope="module")
def shared(shared_meshes):
    return {name: TriMesh.from_file(shared_meshes / name) for name in SHARED}


@pytest.fixture(scope="module")
def raw(shared_meshes):
    """(V, F) of every file of the corpus as read, defects included (non-manifold edges and
    vertices, duplicate vertices, zero-area faces, a Möbius band, isolated vertices)."""
    files = sorted(p for p in shared_meshes.iterdir() if p.suffix in (".obj", ".off"))
    return {p.name: read_mesh(p) for p in files}


def _all_meshes(shared):
    return list(shared.items()) + [(k, make()) for k, make in FAMILIES.items()]


def _assert_incidence_equal(F, n):
    a = T.edge_incidence(F, n)
    b = T.edge_incidence(F, n, fast=False)
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype, name
        np.testing.assert_array_equal(x, y, err_msg=name)
    return a


def test_edge_incidence_reference_equals_fast(shared, raw):
    for name, m in _all_meshes(shared):
        _assert_incidence_equal(np.array(m.F), m.n_vertices)
    for name, (V, F) in raw.items():
        _assert_incidence_equal(F, len(V))


def test_edge_incidence_reference_on_soups():
    # over-full edge (three faces), an isolated vertex, a reversed pair, a duplicate face
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4], [2, 1, 5], [2, 1, 5], [6, 7, 8]])
    inc = _assert_incidence_equal(F, 10)
    assert inc.edge_face_count[0] == 3  # edge (0, 1)
    assert (inc.twin_slots[[0, 3, 6]] == -1).all()  # no twin on an over-full edge
    rng = np.random.default_rng(7)
    for _ in range(20):  # random soups, including repeated vertices in one face
        F = rng.integers(0, 12, size=(rng.integers(1, 40), 3))
        _assert_incidence_equal(F, 12)


def test_pinched_vertices_reference_equals_fast(shared, raw):
    for name, m in _all_meshes(shared):
        F, nc = np.array(m.F), np.asarray(m.next_corner_ccw)
        fast = T.pinched_vertices(F, nc, m.n_vertices)
        assert len(fast) == 0
        np.testing.assert_array_equal(fast, T.pinched_vertices(F, nc, m.n_vertices, fast=False))
    seen = 0
    for name, (V, F) in raw.items():  # the oriented edge-manifold files, as read
        inc = T.edge_incidence(F, len(V))
        if inc.edge_face_count.max() > 2 or len(T.edge_slot_table(inc)[1]):
            continue
        nc = T.corner_next_ccw(inc)
        fast = T.pinched_vertices(F, nc, len(V))
        seen += len(fast)
        np.testing.assert_array_equal(fast, T.pinched_vertices(F, nc, len(V), fast=False))
    assert seen > 0  # the corpus has pinched vertices (teapot)


def test_pinched_vertices_reference_on_literal_cases():
    cases = [  # (faces, number of vertices, pinched)
        (np.array([[0, 1, 2], [0, 3, 4]]), 5, [0]),  # bow tie: two boundary fans
        (np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [0, 4, 5], [0, 5, 6], [0, 6, 4]]), 7,
         [0]),  # two closed fans at one apex (cycles, no chain)
        (np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [0, 4, 5]]), 6, [0]),  # cycle + chain
        (np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7], [4, 8, 9]]), 10, [4]),
    ]
    for F, n, want in cases:
        inc = T.edge_incidence(F, n)
        nc = T.corner_next_ccw(inc)
        for fast in (True, False):
            np.testing.assert_array_equal(T.pinched_vertices(F, nc, n, fast=fast), want)


def test_face_metric_reference_equals_fast(shared, raw):
    arrays = [(k, np.array(m.V), np.array(m.F)) for k, m in _all_meshes(shared)]
    for name, V, F in arrays + [(k, V, F) for k, (V, F) in raw.items()]:
        a = G.face_metric(V, F)
        b = G.face_metric(V, F, fast=False)
        scale = float(a[1].max())  # largest squared edge length
        for x, y, what in zip(a[:3], b[:3], ("area_vectors", "l2", "areas")):
            assert np.abs(x - y).max() <= 8 * EPS * scale, (name, what)
        np.testing.assert_array_equal(a[3], b[3])


def test_face_metric_reference_flags_the_collinear_face():
    V = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0.5, 1e-6, 0]], dtype=float)
    F = np.array([[0, 1, 2], [0, 1, 3]])
    for fast in (True, False):
        np.testing.assert_array_equal(np.flatnonzero(G.face_metric(V, F, fast=fast)[3]), [0])


def test_cotan_laplacian_reference_equals_fast(shared):
    meshes = _all_meshes(shared) + [("flat_torus", families.flat_torus(6, shear=0.3))]
    for name, m in meshes:
        A = scalar.cotan_laplacian(m)
        B = scalar.cotan_laplacian(m, fast=False)
        assert B.has_sorted_indices
        np.testing.assert_array_equal(A.indptr, B.indptr)
        np.testing.assert_array_equal(A.indices, B.indices)
        assert np.abs(A.data - B.data).max() <= 16 * EPS * np.abs(A.data).max(), name


def test_cotan_laplacian_reference_on_one_triangle():
    # right isosceles triangle, legs 1: cot 90° = 0 and cot 45° = 1, so the hypotenuse gets 0
    # and each leg −½ (hand computed from Eq. 11)
    m = TriMesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float), np.array([[0, 1, 2]]))
    want = np.array([[1.0, -0.5, -0.5], [-0.5, 0.5, 0.0], [-0.5, 0.0, 0.5]])
    np.testing.assert_allclose(scalar.cotan_laplacian(m, fast=False).toarray(), want,
                               atol=4 * EPS)

"""refimpl.mesh: immutability of everything a mesh hands out, the scale-invariant degeneracy
test, and messages that show the caller's own values.

The attributes checked for immutability are enumerated from the classes, not listed here,
so that an attribute added later is covered without editing this file.
"""

import copy
import dataclasses
import pickle

import numpy as np
import pytest
import scipy.sparse as sps

import refimpl
from refimpl import TriMesh, families, scalar
from refimpl.errors import (FaceIndexError, IntrinsicMeshError, MeshScaleError,
                            TriangleInequalityError, ZeroAreaFaceError)
from refimpl.mesh import IntrinsicTriMesh, MetricMesh, frozen
from refimpl.validation import rescaled_face_metric, zero_area_faces

EPS = np.finfo(np.float64).eps


# --------------------------------------------------------------------------- mesh zoo
def _square_with_extras():
    """Unit square in two faces, one face given the wrong way round (repaired) and one
    unreferenced vertex (removed): vertex_map and flipped_faces are not trivial."""
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [9, 9, 9]], dtype=float)
    F = np.array([[0, 1, 2], [0, 3, 2]])
    return V, F, dict(repair_orientation=True, remove_unreferenced=True)


def _two_components():
    a, b = families.icosahedron(), families.flat_disk(2)
    V = np.vstack([a.V, np.asarray(b.V) + 5.0])
    F = np.vstack([a.F, np.asarray(b.F) + a.n_vertices])
    return V, F, {}


def _embedded(name):
    if name == "square+repairs":
        return _square_with_extras()
    if name == "two components":
        return _two_components()
    m = {"disk": lambda: families.flat_disk(3), "sphere": lambda: families.icosphere(1),
         "torus": lambda: families.torus(1.0, 0.4, 8, 6)}[name]()
    return np.array(m.V), np.array(m.F), {}


EMBEDDED = ["disk", "sphere", "torus", "square+repairs", "two components"]


def _build(name):
    """(mesh, rebuild): rebuild() makes the same mesh afresh from copies of its input."""
    if name == "flat torus (intrinsic)":
        t = families.flat_torus(4)
        F, ell = np.array(t.F), np.array(t.edge_lengths)
        return t, lambda: TriMesh.from_lengths(F.copy(), ell.copy())
    if name == "sphere (intrinsic)":
        s = families.icosphere(1)
        F, ell = np.array(s.F), np.array(s.edge_lengths)
        return TriMesh.from_lengths(F, ell), lambda: TriMesh.from_lengths(F.copy(), ell.copy())
    V, F, kw = _embedded(name)
    return TriMesh(V, F, **kw), lambda: TriMesh(V.copy(), F.copy(), **kw)


ALL = EMBEDDED + ["flat torus (intrinsic)", "sphere (intrinsic)"]


# --------------------------------------------------------------------------- enumeration
def _arrays_in(value, path):
    """(path, array) for every array inside ``value``: arrays, tuples and lists, dataclass
    instances (fields and lazily cached entries), sparse matrices."""
    if isinstance(value, np.ndarray):
        yield path, value
    elif isinstance(value, (tuple, list)):
        for i, v in enumerate(value):
            yield from _arrays_in(v, f"{path}[{i}]")
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            yield from _arrays_in(getattr(value, f.name), f"{path}.{f.name}")
        for k in dir(type(value)):  # cached properties (e.g. face_edge_signs)
            if not k.startswith("__") and k not in {f.name for f in dataclasses.fields(value)}:
                attr = getattr(type(value), k)
                if not callable(attr):
                    yield from _arrays_in(getattr(value, k), f"{path}.{k}")
    elif sps.issparse(value):
        for k in ("data", "indices", "indptr", "row", "col"):
            if hasattr(value, k):
                yield from _arrays_in(getattr(value, k), f"{path}.{k}")


def _attribute_names(mesh):
    """Every non-callable attribute of the mesh's class and instance, public or private."""
    names = set(mesh.__dict__)
    for k in dir(type(mesh)):
        if not k.startswith("__") and not callable(getattr(type(mesh), k)):
            names.add(k)
    return sorted(names)


def _handed_out(mesh):
    out = []
    for name in _attribute_names(mesh):
        try:
            value = getattr(mesh, name)
        except IntrinsicMeshError:
            continue
        out.extend(_arrays_in(value, name))
    return out


# --------------------------------------------------------------------------- immutability
def _assert_unwriteable(path, a):
    for arr in (a, a.view(), a[...]):
        with pytest.raises(ValueError):
            arr.flags.writeable = True
        with pytest.raises(ValueError):
            arr.setflags(write=True)
    with pytest.raises(ValueError, match="read-only"):
        a[...] = a
    if a.size and a.dtype != bool:
        with pytest.raises(ValueError, match="read-only"):
            np.add(a, a.dtype.type(1), out=a, casting="unsafe")
    base = a.base  # the arrays it views cannot be made writeable either
    while isinstance(base, np.ndarray):
        with pytest.raises(ValueError):
            base.flags.writeable = True
        base = base.base
    assert isinstance(base, bytes), path


@pytest.mark.parametrize("name", ALL)
def test_no_handed_out_array_can_be_made_writeable(name):
    mesh, rebuild = _build(name)
    reference = rebuild()
    L0 = scalar.cotan_laplacian(reference)
    M0 = {k: scalar.mass_matrix(reference, k) for k in scalar.MASS_KINDS}
    arrays = _handed_out(mesh)
    paths = {p for p, _ in arrays}
    # the enumeration reaches what issue 13 found writable, and the rest
    expected = {"F", "edges", "face_edges", "face_areas", "local_edge_lengths_squared",
                "edge_lengths", "corner_angles", "cotangents", "circumcentric_areas",
                "_incidence.twin_slots", "_incidence.reversed_by_edge",
                "_incidence.face_edge_signs", "_incidence.faces", "_vertex_pattern[0]",
                "one_ring_vertices", "vertex_map", "flipped_faces", "edge_faces"}
    expected |= ({"face_layouts"} if mesh.is_intrinsic else
                 {"V", "face_area_vectors", "face_normals", "face_frames", "vertex_frames"})
    assert expected <= paths, expected - paths
    assert len(arrays) >= 40
    for path, a in arrays:
        _assert_unwriteable(path, a)
    # the attempts changed nothing: the cached and the recomputed quantities still agree
    assert abs(scalar.cotan_laplacian(mesh) - L0).max() == 0
    for k, M in M0.items():
        assert abs(scalar.mass_matrix(mesh, k) - M).max() == 0, k
    np.testing.assert_array_equal(mesh.edge_lengths, reference.edge_lengths)
    if not mesh.is_intrinsic:
        np.testing.assert_array_equal(
            mesh.edge_lengths, np.linalg.norm(mesh.V[mesh.edges[:, 1]]
                                              - mesh.V[mesh.edges[:, 0]], axis=1))


def test_the_reported_mutation_is_refused():
    m = families.icosphere(1)
    L = scalar.cotan_laplacian(m)
    with pytest.raises(ValueError):
        m.V.flags.writeable = True
    with pytest.raises(ValueError):
        m.V[0] *= 10
    with pytest.raises(ValueError):
        m.F.flags.writeable = True
    t = families.flat_torus(3)
    for a in (t._incidence.reversed_by_edge, t._incidence.twin_slots):
        with pytest.raises(ValueError):
            a[0] = a[1]
    assert abs(scalar.cotan_laplacian(m) - L).max() == 0


def test_attributes_cannot_be_rebound():
    m = families.icosphere(0)
    with pytest.raises(AttributeError):
        m.V = np.zeros((12, 3))
    with pytest.raises(AttributeError):
        del m.F


@pytest.mark.parametrize("name", ["torus", "flat torus (intrinsic)"])
def test_copies_and_pickles_stay_frozen(name):
    mesh, _ = _build(name)
    mesh.corner_angles, mesh.boundary_loops  # some cached values travel along
    assert copy.copy(mesh) is mesh and copy.deepcopy(mesh) is mesh
    clone = pickle.loads(pickle.dumps(mesh))
    assert type(clone) is type(mesh)
    arrays = _handed_out(clone)
    for path, a in arrays:
        _assert_unwriteable(path, a)
    assert abs(scalar.cotan_laplacian(clone) - scalar.cotan_laplacian(mesh)).max() == 0


def test_frozen_copies_once_and_keeps_values():
    a = np.arange(12, dtype=np.int32).reshape(3, 4)[:, ::2]  # not contiguous
    f = frozen(a)
    assert f.dtype == a.dtype and f.shape == a.shape and not np.shares_memory(f, a)
    np.testing.assert_array_equal(f, [[0, 2], [4, 6], [8, 10]])
    assert frozen(f) is f
    a[0, 0] = 99  # the caller's array stays the caller's
    assert f[0, 0] == 0
    e = frozen(np.zeros((0, 3)))
    assert e.shape == (0, 3)
    with pytest.raises(ValueError):
        e.flags.writeable = True
    ro = np.ones(3)
    ro.flags.writeable = False  # only a request: frozen() still copies
    assert frozen(ro) is not ro
    with pytest.raises(TypeError):
        frozen(np.array([object()]))


def test_freeze_of_a_sparse_matrix():
    from refimpl.mesh import _freeze

    A = sps.random(6, 6, density=0.4, format="csr", random_state=1)
    B = _freeze(A)
    for k in ("data", "indices", "indptr"):
        _assert_unwriteable(k, getattr(B, k))
    x = np.arange(6.0)
    np.testing.assert_array_equal(B @ x, A @ x)


# --------------------------------------------------------------------------- degeneracy
SCALES = [1e-200, 1e-150, 1e150, 1e200]


def _with_degenerate_faces():
    """flat_disk(3) with five faces changed by moving one interior corner of each (the five
    share no vertex): face c0 made collinear (corner at the midpoint of the opposite edge),
    c1 a needle of relative height 1e-15 (below the 16 eps = 3.6e-15 threshold), c2 with
    its corner moved onto the next corner (which also collapses the face across the edge
    joining them), c3 and c4 needles of relative height 1e-12 and 1e-9 (valid). Returns
    V, F and the degenerate faces expected from this construction."""
    m = families.flat_disk(3)
    V, F = np.array(m.V), np.array(m.F)
    interior = ~np.asarray(m.is_boundary_vertex)
    chosen, used = [], set()
    for f in range(len(F)):
        if interior[F[f]].any() and not set(F[f].tolist()) & used:
            chosen.append(f)
            used |= set(F[f].tolist())
        if len(chosen) == 5:
            break
    expected = set(chosen[:2])
    for f, h in zip(chosen, [0.0, 1e-15, None, 1e-12, 1e-9]):
        k = int(np.flatnonzero(interior[F[f]])[0])
        v, a, b = F[f, k], F[f, (k + 1) % 3], F[f, (k + 2) % 3]
        if h is None:
            V[v] = V[a]
            expected |= set(np.flatnonzero((F == v).any(axis=1) & (F == a).any(axis=1)))
            continue
        d = V[b] - V[a]
        V[v] = 0.5 * (V[a] + V[b]) + h * np.array([-d[1], d[0], 0.0])  # height h |d|
    assert len(expected) == 4
    return V, F, sorted(int(f) for f in expected)


def test_degenerate_faces_found_at_every_scale():
    V, F, degenerate = _with_degenerate_faces()
    shown = ", ".join(map(str, degenerate))
    for s in [1.0] + SCALES + [1e-70, 1e70, 2.0**-700, 2.0**700]:
        with pytest.raises(ZeroAreaFaceError) as info:
            TriMesh(s * V, F)
        assert info.value.indices.tolist() == degenerate, s
        assert f"faces {shown}" in str(info.value)


@pytest.mark.parametrize("name", ["disk", "sphere", "torus"])
def test_valid_mesh_is_never_zero_area_at_any_scale(name):
    V, F, _ = _embedded(name)
    m = TriMesh(V, F)
    for s in SCALES:
        with pytest.raises(MeshScaleError, match="rescale") as info:
            TriMesh(s * V, F)
        assert not isinstance(info.value, ZeroAreaFaceError)
        assert info.value.indices.tolist() == list(range(len(F)))
    # inside the float64 range the mesh is accepted, and with power-of-two scales every
    # metric quantity scales exactly
    for k in (-230, 230):
        s = 2.0**k
        ms = TriMesh(s * V, F)
        np.testing.assert_array_equal(ms.face_areas, s * s * m.face_areas)
        np.testing.assert_array_equal(ms.local_edge_lengths_squared,
                                      s * s * m.local_edge_lengths_squared)
        assert abs(scalar.cotan_laplacian(ms) - scalar.cotan_laplacian(m)).max() == 0
        G = scalar.mass_matrix(m, "galerkin")
        assert abs(scalar.mass_matrix(ms, "galerkin") / (s * s) - G).max() \
            <= 4 * EPS * abs(G).max()
    for s in (1e-70, 1e70):
        ms = TriMesh(s * V, F)
        np.testing.assert_allclose(ms.face_areas, s * s * m.face_areas, rtol=8 * EPS)


def test_rescaled_test_decides_as_the_plain_one_at_unit_scale():
    rng = np.random.default_rng(3)
    n = 400
    a = rng.normal(size=(n, 3))
    b = a + rng.normal(size=(n, 3))
    # third corners at relative heights around the 16 eps threshold
    h = 10.0 ** rng.uniform(-17, -12, size=n)
    d = b - a
    perp = np.cross(d, rng.normal(size=(n, 3)))
    perp *= (np.linalg.norm(d, axis=1) / np.linalg.norm(perp, axis=1))[:, None]
    c = 0.5 * (a + b) + h[:, None] * perp
    V = np.stack([a, b, c], axis=1).reshape(-1, 3)
    F = np.arange(3 * n).reshape(n, 3)
    area_vectors, l2, areas, degenerate = refimpl.geometry.face_metric(V, F)
    flags, rescaled = rescaled_face_metric(V, F)
    assert 50 < degenerate.sum() < n - 50  # both sides of the threshold are exercised
    np.testing.assert_array_equal(flags, degenerate)
    np.testing.assert_array_equal(np.flatnonzero(flags), zero_area_faces(area_vectors, l2))
    np.testing.assert_array_equal(rescaled, areas)
    for s in (2.0**-800, 2.0**800):
        f2, r2 = rescaled_face_metric(s * V, F)
        np.testing.assert_array_equal(f2, degenerate)


def test_intrinsic_degeneracy_and_range_at_every_scale():
    # a strip of four faces; canonical edges (0,1) (0,2) (1,2) (1,3) (2,3) (2,4) (3,4) (3,5)
    # (4,5), all of length 1 but: (0,1) = 2.5 (face 0 violates the triangle inequality),
    # (1,3) = 2 and (3,5) = 2 (faces 1 and 3 attain it), (2,4) = 2 - 1e-9 (face 2 valid)
    F = np.array([[0, 1, 2], [1, 3, 2], [2, 3, 4], [3, 5, 4]])
    bad = np.array([2.5, 1, 1, 2, 1, 2 - 1e-9, 1, 2, 1])
    for s in [1.0] + SCALES + [1e-70, 1e-6, 1e6, 1e70, 2.0**-700, 2.0**700]:
        with pytest.raises(TriangleInequalityError) as info:
            TriMesh.from_lengths(F, s * bad)
        assert info.value.indices.tolist() == [0, 1, 3], s
    # a needle of relative height 1e-6 is valid from its lengths as from its positions, at
    # every scale in range (lengths carry a height h only as a relative excess ~h^2, so
    # needles below h ~ 1e-8 cannot be told from degenerate faces by lengths at all)
    V = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1e-6, 0], [0.5, -1, 0]])
    Fn = np.array([[0, 1, 2], [0, 3, 1]])
    ell_n = np.array(TriMesh(V, Fn).edge_lengths)
    h = 1e-6
    for s in (1e-70, 1.0, 1e70):
        a = TriMesh.from_lengths(Fn, s * ell_n).face_areas
        # the area of a needle is ill-conditioned in its lengths: relative condition ~1/h^2
        np.testing.assert_allclose(a, s * s * TriMesh(V, Fn).face_areas, rtol=8 * EPS / h**2)
    m = families.torus(1.0, 0.4, 8, 6)
    F, ell = np.array(m.F), np.array(m.edge_lengths)
    im = TriMesh.from_lengths(F, ell)
    for s in SCALES:
        with pytest.raises(MeshScaleError, match="rescale") as info:
            TriMesh.from_lengths(F, s * ell)
        assert info.value.indices.tolist() == list(range(len(F)))
    for k in (-230, 230):
        s = 2.0**k
        ims = TriMesh.from_lengths(F, s * ell)
        np.testing.assert_array_equal(ims.face_areas, s * s * im.face_areas)
        np.testing.assert_array_equal(ims.face_layouts, s * im.face_layouts)
        assert abs(scalar.cotan_laplacian(ims) - scalar.cotan_laplacian(im)).max() == 0


# --------------------------------------------------------------------------- messages
@pytest.mark.parametrize("big", [2**63, 2**64 - 1])
def test_uint64_index_message_shows_the_callers_value(big):
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], dtype=float)
    F = np.array([[0, 1, 2], [1, 3, big]], dtype=np.uint64)
    with pytest.raises(FaceIndexError) as info:
        TriMesh(V, F)
    msg = str(info.value)
    assert f"first offending row: [1, 3, {big}]" in msg
    assert "-" not in msg.split("first offending row:")[1]
    assert info.value.indices.tolist() == [1]


# --------------------------------------------------------------------------- mesh model
def test_class_relations():
    """MetricMesh is the base of both; the intrinsic class inherits nothing from TriMesh but
    is registered with it, so isinstance(m, TriMesh) still holds for every mesh."""
    t, m = families.flat_torus(3), families.icosphere(0)
    assert isinstance(t, IntrinsicTriMesh) and t.is_intrinsic and isinstance(t, MetricMesh)
    assert isinstance(m, TriMesh) and not m.is_intrinsic and isinstance(m, MetricMesh)
    assert isinstance(t, TriMesh) and issubclass(IntrinsicTriMesh, TriMesh)
    assert TriMesh not in IntrinsicTriMesh.__mro__
    assert not isinstance(m, IntrinsicTriMesh)
    with pytest.raises(TypeError, match="common base"):
        MetricMesh()
    assert type(TriMesh.from_lengths(t.F, t.edge_lengths)) is IntrinsicTriMesh
    assert repr(t).startswith("IntrinsicTriMesh(nV=9, nE=27, nF=18, chi=0, genus=1")
    assert repr(m).startswith("TriMesh(nV=12, nE=30, nF=20, chi=2, genus=0")
    e = t.with_vertices(np.random.default_rng(0).normal(size=(9, 3)))  # any embedding
    assert type(e) is TriMesh and (e.F == t.F).all()


def _cached_names(cls):
    from refimpl.mesh import _cached

    return {k for c in cls.__mro__ for k, v in vars(c).items() if isinstance(v, _cached)}


@pytest.mark.parametrize("name", ["torus", "square+repairs", "flat torus (intrinsic)"])
def test_stored_fields_and_cached_properties_are_disjoint(name):
    """A constructor stores what validation returns under its own names; no value is
    planted under the name of a cached property (which would then never run)."""
    mesh, rebuild = _build(name)
    fresh = rebuild()
    stored = set(fresh.__dict__)
    assert {"F", "_incidence", "vertex_map", "flipped_faces", "next_corner_ccw",
            "local_edge_lengths_squared", "face_areas"} <= stored
    assert not stored & _cached_names(type(fresh)), stored & _cached_names(type(fresh))
    # and each cached property, run on the fresh mesh, lands in the instance dict once
    for k in sorted(_cached_names(type(fresh))):
        try:
            first = getattr(fresh, k)
        except IntrinsicMeshError:
            continue
        assert k in fresh.__dict__ and getattr(fresh, k) is first


def test_intrinsic_validation_makes_up_no_positions():
    t = families.flat_torus(3)
    F, ell = np.array(t.F), np.array(t.edge_lengths)
    # a claimed vertex count far beyond the faces is refused without allocating per vertex
    with pytest.raises(refimpl.UnreferencedVertexError, match="vertices 9, 10, 11") as info:
        TriMesh.from_lengths(F, ell, n_vertices=10**15)
    assert info.value.indices.tolist() == list(range(9, 17))
    F2 = F.copy()
    F2[0, 0] = 10**15
    with pytest.raises(refimpl.UnreferencedVertexError):
        TriMesh.from_lengths(F2, ell)
    with pytest.raises(refimpl.UnreferencedVertexError, match="n_vertices") as info:
        TriMesh.from_lengths(F, ell, n_vertices=10)
    assert info.value.indices.tolist() == [9]
    F3 = F.astype(np.uint64)
    F3[4, 1] = 2**64 - 1
    with pytest.raises(FaceIndexError, match=f"{2**64 - 1}") as info:
        TriMesh.from_lengths(F3, ell)
    assert info.value.indices.tolist() == [4]
    with pytest.raises(refimpl.ArrayShapeError, match="n_vertices"):
        TriMesh.from_lengths(F, ell, n_vertices=-1)
    with pytest.raises(refimpl.EmptyMeshError):
        TriMesh.from_lengths(np.zeros((0, 3), dtype=int), [])


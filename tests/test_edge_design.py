"""Fisher et al. 2007 design (notes Part II §4): normal equations, §4.2 corrections,
constraints, boundary conditions, factorization reuse."""

import numpy as np
import pytest

from refimpl import TriMesh, families
from refimpl import edge as E


@pytest.fixture(scope="module")
def sphere():
    return families.icosphere(2)


@pytest.fixture(scope="module")
def disk():
    return families.flat_disk(8)


def _lstsq_reference(m, s, r, cons, kind="circumcentric"):
    """Dense least squares of the stacked system of §4.1 with ⋆-weighted rows."""
    s0 = E.star0(m, kind).diagonal()
    area = m.face_areas
    rows = [np.sqrt(1 / area)[:, None] * E.d1(m).toarray(),
            np.sqrt(s0)[:, None] * E.delta1(m, kind).toarray(),
            np.sqrt(cons.weights)[:, None] * cons.Z.toarray()]
    rhs = [np.sqrt(1 / area) * r, np.sqrt(s0) * s, np.sqrt(cons.weights) * cons.values]
    return np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]


def test_normal_equations_match_stacked_least_squares(sphere):
    m = sphere
    rng = np.random.default_rng(0)
    s, r = rng.normal(size=m.n_vertices), rng.normal(size=m.n_faces) * m.face_areas
    cons = E.vector_constraints(m, [3, 50], [[1.0, 0, 0], [0, 1.0, 0]], weight=2.0)
    D = E.design(m, s=s, r=r, constraints=cons)
    # the least-squares optimum of the *uncorrected* data equals that of the corrected data
    ref = _lstsq_reference(m, s, r, cons)
    assert np.abs(D.c - ref).max() <= 1e-9 * np.abs(ref).max()


def test_single_source_zero_mean_correction(sphere):
    m = sphere
    s = np.zeros(m.n_vertices)
    s[0] = -1.0  # a source (δ = −div is negative there)
    D = E.design(m, s=s)
    s0 = m.circumcentric_areas
    assert D.s_mean[0] == pytest.approx(-s0[0] / s0.sum(), rel=1e-12)
    assert np.abs(D.s_hat - (s - D.s_mean[0])).max() < 1e-15
    # the corrected data is attained exactly: δ c = ŝ and d c = 0 (curl-free)
    assert np.abs(E.delta1(m) @ D.c - D.s_hat).max() <= 1e-10
    assert np.abs(E.d1(m) @ D.c).max() <= 1e-12 * np.abs(D.c).max()
    # field flows away from the source: line integrals along edges leaving vertex 0 are > 0
    out = m.edges[:, 0] == 0
    assert (D.c[out] > 0).all()


def test_source_sink_pair_needs_no_correction_and_vortex(sphere):
    m = sphere
    s0 = m.circumcentric_areas
    s = np.zeros(m.n_vertices)
    s[0], s[5] = -1.0 / s0[0], 1.0 / s0[5]  # balanced in the ⋆0-weighted sense
    r = np.zeros(m.n_faces)
    r[7] = 0.3
    D = E.design(m, s=s, r=r)
    assert abs(D.s_mean[0]) <= 1e-15 * np.abs(s).max()
    assert D.r_mean[0] == pytest.approx(0.3 / m.face_areas.sum(), rel=1e-12)
    assert np.abs(E.delta1(m) @ D.c - s).max() <= 1e-9 * np.abs(s).max()
    assert np.abs(E.d1(m) @ D.c - D.r_hat).max() <= 1e-12


def test_vector_constraint_is_met_for_large_weight(sphere):
    m = sphere
    u = np.array([0.3, -0.2, 0.5])
    D = E.design(m, constraints=E.vector_constraints(m, [11], [u], weight=1e8))
    n = m.face_normals[11]
    ut = u - (u @ n) * n
    got = E.whitney(m, D.c, np.array([11]), np.array([[1 / 3] * 3]))[0]
    assert np.linalg.norm(got - ut) <= 1e-5 * np.linalg.norm(ut)


def test_stroke_constraints_follow_the_path(sphere):
    m = sphere
    path = E.face_path(m, 0, 200)
    assert (np.diff(path) != 0).all() and len(path) > 3
    st = E.stroke_constraints(m, path, speed=1.0)
    assert len(st) == len(path) - 1
    # each row asks c_e = t · p_e with |t| = 1: |value| <= |e|
    e = st.Z.indices
    assert (np.abs(st.values) <= m.edge_lengths[e] * (1 + 1e-12)).all()
    # row i is the edge shared by path[i] and path[i + 1] (found here from the vertex sets),
    # with coefficient 1 and value t · p_ij, t the unit centroid-to-centroid direction and
    # p_ij = p_j - p_i along the canonical edge (i < j)
    assert np.array_equal(np.diff(st.Z.indptr), np.ones(len(path) - 1)) and (st.Z.data == 1).all()
    F = np.asarray(m.F)
    cen = m.V[F].mean(axis=1)
    for row, (fa, fb) in enumerate(zip(path[:-1], path[1:])):  # the path's faces, not the mesh's
        i, j = sorted(set(F[fa].tolist()) & set(F[fb].tolist()))
        assert m.edges[e[row]].tolist() == [i, j]
        t = (cen[fb] - cen[fa]) / np.linalg.norm(cen[fb] - cen[fa])
        assert abs(st.values[row] - t @ (m.V[j] - m.V[i])) <= 1e-15
    with pytest.raises(E.FormShapeError):
        E.stroke_constraints(m, np.array([0, 200]))


def test_factorization_reuse_equals_refactorization(sphere):
    m = sphere
    s = np.zeros(m.n_vertices)
    s[0] = -1.0
    base = E.vector_constraints(m, [3], [[1.0, 0, 0]])
    D = E.design(m, s=s, constraints=base)
    add = E.stroke_constraints(m, E.face_path(m, 10, 250), weight=5.0) + \
        E.edge_constraints(m, [17], [0.01], weight=3.0)
    full = E.design(m, s=s, constraints=base + add).c
    got = D.resolve(add=add)
    assert np.abs(got - full).max() <= 1e-10 * np.abs(full).max()
    # removing the base constraint again
    only_add = E.design(m, s=s, constraints=add).c
    got = D.resolve(add=add, remove=base)
    assert np.abs(got - only_add).max() <= 1e-10 * np.abs(only_add).max()
    assert np.abs(D.resolve() - D.c).max() <= 1e-14 * np.abs(D.c).max()


def test_torus_requires_constraints_that_see_the_harmonic_fields():
    m = families.torus(1.0, 0.4, 24, 12)
    s = np.zeros(m.n_vertices)
    s[0] = -1.0
    with pytest.raises(E.SingularDesignError):
        E.design(m, s=s, kind="barycentric")
    # strokes around both loops (faces of one grid row / column) fix both periods
    n_major, n_minor = 24, 12
    ring_u = np.arange(n_major) * n_minor  # cell (u, 0), lower triangles
    ring_v = np.arange(n_minor)
    loops = [np.r_[ring_u, ring_u[:1]], np.r_[ring_v + 0, ring_v[:1]]]
    cons = E.Constraints.empty(m.n_edges)
    for faces in loops:
        path = np.concatenate([E.face_path(m, a, b)[:-1] for a, b in zip(faces[:-1], faces[1:])]
                              + [faces[-1:]])
        cons = cons + E.stroke_constraints(m, path)
    D = E.design(m, s=s, constraints=cons, kind="barycentric")
    assert np.isfinite(D.c).all()


def test_boundary_conditions_on_a_disk(disk):
    m = disk
    s = np.zeros(m.n_vertices)
    s[np.argmin(np.linalg.norm(m.V, axis=1))] = -1.0
    be = E.boundary_edges(m)
    normal = E.design(m, s=s, boundary="normal", kind="barycentric")
    assert np.abs(normal.c[be]).max() == 0.0
    angle0 = E.design(m, s=s, boundary="angle", beta=0.0, kind="barycentric")
    assert np.abs(angle0.c - normal.c).max() <= 1e-12 * np.abs(normal.c).max()
    # β = π/2: zero flux through the midpoint of every boundary edge
    tang = E.design(m, s=s, boundary="angle", beta=np.pi / 2, kind="barycentric")
    ef = m.edge_faces[be]
    t = np.where(ef[:, 0] >= 0, ef[:, 0], ef[:, 1])
    k = np.argmax(m.face_edges[t] == be[:, None], axis=1)
    B = np.full((len(be), 3), 0.5)
    B[np.arange(len(be)), k] = 0.0
    u = E.whitney(m, tang.c, t, B)
    mid = 0.5 * (m.V[m.edges[be, 0]] + m.V[m.edges[be, 1]])
    nout = mid / np.linalg.norm(mid, axis=1, keepdims=True)  # ≈ outward in-plane normal
    te = m.edge_vectors[be] / m.edge_lengths[be, None]
    nout = nout - np.einsum("ki,ki->k", nout, te)[:, None] * te
    nout /= np.linalg.norm(nout, axis=1, keepdims=True)
    assert np.abs(np.einsum("ki,ki->k", u, nout)).max() <= 1e-12 * np.abs(u).max()
    # the natural (tangential) condition: divergence at boundary vertices is the data (0)
    nat = E.design(m, s=s, boundary="tangential", kind="barycentric")
    assert np.abs(E.delta1(m, "barycentric") @ nat.c - nat.s_hat).max() <= 1e-9
    # free: the circumcentric energy vanishes on the constant fields of the flat disk, which
    # a single source does not see -> not unique (tests/test_edge_free_boundary.py)
    with pytest.raises(E.SingularDesignError, match="parallel"):
        E.design(m, s=s, boundary="free")
    with pytest.raises(ValueError):
        E.design(m, s=s, boundary="angle")


def _midpoint_angles(m, c):
    """Angle (mod π) of the Whitney field at each boundary-edge midpoint of a flat disk in the
    z = 0 plane (normal +z), counter-clockwise from the outward radial direction: computed
    from positions only (the outward normal of a chord of the circle is its midpoint's
    radial direction; the counter-clockwise tangent is ẑ × that)."""
    be = E.boundary_edges(m)
    ef = m.edge_faces[be]
    t = np.where(ef[:, 0] >= 0, ef[:, 0], ef[:, 1])
    k = np.argmax(m.face_edges[t] == be[:, None], axis=1)
    B = np.full((len(be), 3), 0.5)
    B[np.arange(len(be)), k] = 0.0
    u = E.whitney(m, c, t, B)
    mid = 0.5 * (m.V[m.edges[be, 0]] + m.V[m.edges[be, 1]])
    te = m.edge_vectors[be] / m.edge_lengths[be, None]
    radial = mid - np.einsum("ki,ki->k", mid, te)[:, None] * te  # ⟂ chord, in the plane
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    ccw = np.cross([0.0, 0.0, 1.0], radial)
    return np.mod(np.arctan2(np.einsum("ki,ki->k", u, ccw), np.einsum("ki,ki->k", u, radial)),
                  np.pi), mid


@pytest.mark.parametrize("beta", [np.pi / 4, 0.3, 2.5])
def test_fixed_angle_has_one_sense_whatever_the_vertex_numbering(disk, beta):
    """β is measured counter-clockwise (seen from outside, +z here) from the outward normal,
    on every boundary edge: before the fix its sense followed each edge's canonical
    (low -> high index) direction, so on flat_disk it was −β on most edges and +β on the
    others. Renumbering the vertices must not change the field."""
    m = disk
    s = np.zeros(m.n_vertices)
    s[np.argmin(np.linalg.norm(m.V, axis=1))] = -1.0
    D = E.design(m, s=s, boundary="angle", beta=beta, kind="barycentric")
    ang, mid = _midpoint_angles(m, D.c)
    assert np.abs(ang - beta).max() <= 1e-9
    # the same disk with its vertices numbered in reverse (faces keep their orientation)
    perm = np.arange(m.n_vertices)[::-1]
    inv = np.argsort(perm)
    m2 = TriMesh(m.V[perm], inv[m.F])
    s2 = s[perm]
    D2 = E.design(m2, s=s2, boundary="angle", beta=beta, kind="barycentric")
    ang2, mid2 = _midpoint_angles(m2, D2.c)
    assert np.abs(ang2 - beta).max() <= 1e-9
    # boundary_edge_frames: t runs the loop counter-clockwise, n_out is radial (literal for
    # a disk seen from +z), and β from a target direction reproduces that direction
    be, face, t, n_out = E.boundary_edge_frames(m)
    np.testing.assert_array_equal(be, E.boundary_edges(m))
    radial = mid / np.linalg.norm(mid, axis=1, keepdims=True)
    assert np.abs(n_out - radial).max() <= 1e-12
    np.testing.assert_allclose(np.cross(n_out, t), np.tile([0.0, 0.0, 1.0], (len(be), 1)),
                               atol=1e-15)
    d = np.array([0.0, -1.0, 0.0])  # "down": leave every boundary edge downwards
    per_edge = np.arctan2(t @ d, n_out @ d)
    Dd = E.design(m, s=s, boundary="angle", beta=per_edge, kind="barycentric")
    ang_d, _ = _midpoint_angles(m, Dd.c)
    target = np.mod(np.arctan2(np.cross(radial, d)[:, 2], radial @ d), np.pi)
    assert np.abs(np.angle(np.exp(2j * (ang_d - target)))).max() <= 2e-9  # equal mod π
    u1 = E.whitney(m, D.c, np.arange(m.n_faces), np.full((m.n_faces, 3), 1 / 3))
    u2 = E.whitney(m2, D2.c, np.arange(m.n_faces), np.full((m.n_faces, 3), 1 / 3))
    assert np.abs(u1 - u2).max() <= 1e-9 * np.abs(u1).max()


def test_bad_design_inputs(sphere):
    m = sphere
    with pytest.raises(E.FormShapeError):
        E.design(m, s=np.zeros(3))
    with pytest.raises(E.FormShapeError):
        E.edge_constraints(m, [m.n_edges], [1.0])
    with pytest.raises(E.FormShapeError):
        E.edge_constraints(m, [0], [1.0], weight=-1.0)
    with pytest.raises(ValueError):
        E.design(m, boundary="sideways")


def test_E31_dual_path_stroke_constrains_nothing_on_a_regular_mesh():
    """Errata E31: the stroke rows c_ij = t · p_ij of Part II §4.3 only see the component of
    the curve velocity along each crossed edge. Through two equilateral triangles the
    centroid-to-centroid segment is perpendicular to the shared edge, so the row value is 0
    (exactly, by symmetry); a centroid stroke across the nearly regular flat disk gives only
    ~1e-15 h rows and the designed field is 0, while vector constraints along the same faces
    give an O(h) field."""
    import importlib

    import refimpl
    from refimpl import families

    D = importlib.import_module("refimpl.edge.design")
    s = np.sqrt(3.0) / 2
    pair = refimpl.TriMesh(np.array([[0, 0, 0], [1, 0, 0], [0.5, s, 0], [0.5, -s, 0.0]]),
                           np.array([[0, 1, 2], [1, 0, 3]]))
    c = D.stroke_constraints(pair, [0, 1])
    assert c.values.shape == (1,) and abs(c.values[0]) < 1e-15
    # off-centroid points crossing the same edge obliquely do constrain it
    c = D.stroke_constraints(pair, [0, 1], points=[[0.2, 0.3, 0.0], [0.8, -0.3, 0.0]])
    assert abs(c.values[0]) > 0.5

    disk = families.flat_disk(20)
    cen = disk.V[disk.F].mean(axis=1)
    near = lambda x, y: int(np.argmin(np.linalg.norm(cen - [x, y, 0.0], axis=1)))  # noqa: E731
    path = D.face_path(disk, near(-0.6, 0.1), near(0.6, 0.1))
    h = disk.mean_edge_length
    c = D.stroke_constraints(disk, path)
    assert len(path) > 20 and np.abs(c.values).max() < 1e-13 * h
    assert np.abs(D.design(disk, constraints=c).c).max() < 1e-14 * h
    cv = D.vector_constraints(disk, path, np.tile([1.0, 0.0, 0.0], (len(path), 1)))
    assert np.abs(D.design(disk, constraints=cv).c).max() > 0.01 * h

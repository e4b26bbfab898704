"""refimpl.scalar: identities of the cotan Laplacian and mass matrices, and parity
with libigl on the shared meshes."""

from types import SimpleNamespace

import igl
import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sps
import scipy.sparse.linalg as spla
from scipy.spatial import Delaunay

from refimpl import TriMesh, cotan_laplacian, families, mass_matrix
from refimpl._generated import p1
from refimpl.families import icosphere
from refimpl.scalar import MASS_KINDS

MESHES = ["spot.obj", "decimated-knight.off", "camelhead.off", "kitten.obj"]
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def meshes(shared_meshes):
    return {name: TriMesh.from_file(shared_meshes / name) for name in MESHES}


def _rel(A, B):
    return abs(A - B).max() / abs(B).max()


@pytest.mark.parametrize("name", MESHES)
def test_laplacian_kernel_and_symmetry(meshes, name):
    m = meshes[name]
    L = cotan_laplacian(m)
    assert isinstance(L, sps.csr_matrix) and L.shape == (m.n_vertices,) * 2
    assert L.has_sorted_indices
    scale = sps.linalg.norm(L, np.inf)
    assert np.abs(L @ np.ones(m.n_vertices)).max() <= 16 * EPS * scale
    assert abs(L - L.T).max() <= EPS * abs(L).max()
    assert (L.diagonal() > 0).all()


@pytest.mark.parametrize("name", MESHES)
def test_parity_with_libigl(meshes, name):
    m = meshes[name]
    V, F = np.asarray(m.V), np.asarray(m.F)
    assert _rel(cotan_laplacian(m), -igl.cotmatrix(V, F)) <= 1e-12
    assert _rel(mass_matrix(m, "barycentric"),
                igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_BARYCENTRIC)) <= 1e-12
    assert _rel(mass_matrix(m, "mixed"), igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI)) <= 1e-12


@pytest.mark.parametrize("name", MESHES)
def test_masses_sum_to_area_and_lumping(meshes, name):
    m = meshes[name]
    total = m.face_areas.sum()
    for kind in MASS_KINDS:
        M = mass_matrix(m, kind)
        assert isinstance(M, sps.csr_matrix) and M.shape == (m.n_vertices,) * 2
        assert abs(M.sum() - total) <= 1e-14 * total, kind
        assert abs(M - M.T).max() == 0.0
    Mg = mass_matrix(m, "galerkin")
    assert Mg.nnz == cotan_laplacian(m).nnz  # same sparsity as the stiffness
    bary = mass_matrix(m, "barycentric").diagonal()
    np.testing.assert_allclose(np.asarray(Mg.sum(axis=1)).ravel(), bary, rtol=1e-14, atol=0)


@pytest.mark.parametrize("name", MESHES)
def test_voronoi_is_signed_circumcentric(meshes, name):
    """Cross-check against the core's independent per-vertex formula; mixed and pure
    circumcentric agree exactly on vertices touching no obtuse triangle."""
    m = meshes[name]
    vor = mass_matrix(m, "circumcentric").diagonal()
    np.testing.assert_allclose(vor, m.circumcentric_areas, rtol=0, atol=1e-14 * np.abs(vor).max())
    mixed = mass_matrix(m, "mixed").diagonal()
    assert (mixed > 0).all()
    P = m.V[m.F]
    dots = np.einsum("fki,fki->fk", P[:, [1, 2, 0]] - P, P[:, [2, 0, 1]] - P)
    touched = np.zeros(m.n_vertices, bool)
    touched[m.F[(dots < 0).any(axis=1)].ravel()] = True
    np.testing.assert_allclose(mixed[~touched], vor[~touched], rtol=1e-13, atol=0)


def test_camelhead_has_negative_circumcentric_areas(meshes):
    # the reason "circumcentric" and "mixed" are different kinds
    vor = mass_matrix(meshes["camelhead.off"], "circumcentric").diagonal()
    assert (vor < 0).any()


def test_positive_semidefinite_dense(meshes):
    L = cotan_laplacian(meshes["decimated-knight.off"]).toarray()
    lam = scipy.linalg.eigh(L, eigvals_only=True, subset_by_index=[0, 1])
    assert lam[0] >= -1e-12 * np.abs(L).max()
    assert lam[1] > 1e-8  # one component: a one-dimensional kernel


def test_positive_semidefinite_obtuse_mesh(meshes):
    """camelhead has thousands of obtuse triangles (negative cotan weights) and
    the cotan Laplacian is still PSD: look for the smallest eigenvalue by
    shift-invert below zero."""
    L = cotan_laplacian(meshes["camelhead.off"]).tocsc()
    scale = abs(L).max()
    lam = spla.eigsh(L, k=3, sigma=-1e-3 * scale, which="LM", return_eigenvectors=False)
    assert lam.min() >= -1e-12 * scale


def _planar_mesh(seed, n=200):
    rng = np.random.default_rng(seed)
    xy = np.vstack([rng.random((n, 2)), [[0, 0], [1, 0], [0, 1], [1, 1]]])
    F = Delaunay(xy).simplices.astype(np.int64)
    V = np.column_stack([xy, np.zeros(len(xy))])
    a, b = V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]
    flip = np.cross(a, b)[:, 2] < 0
    F[flip] = F[flip][:, [0, 2, 1]]
    return TriMesh(V, F)


def test_dirichlet_energy_of_linear_function():
    """P1 reproduces linear functions: fᵀ L f = |∇f|² · area, and L f vanishes at
    interior vertices (the Laplacian of a linear function)."""
    m = _planar_mesh(0)
    g = np.array([0.3, -1.7])
    f = m.V[:, :2] @ g
    L = cotan_laplacian(m)
    area = m.face_areas.sum()
    assert abs(f @ (L @ f) - (g @ g) * area) <= 1e-13 * (g @ g) * area
    interior = ~m.is_boundary_vertex
    assert np.abs((L @ f)[interior]).max() <= 1e-13 * abs(L).max() * np.abs(f).max()


def test_units_and_scaling():
    m = icosphere(2)
    m3 = TriMesh(3.0 * m.V, m.F)
    assert _rel(cotan_laplacian(m3), cotan_laplacian(m)) <= 1e-14  # dimensionless in 2D
    for kind in MASS_KINDS:
        assert _rel(mass_matrix(m3, kind), 9.0 * mass_matrix(m, kind)) <= 1e-14  # area units


def test_sphere_no_obtuse_voronoi_equals_libigl():
    m = icosphere(3)
    V, F = np.asarray(m.V), np.asarray(m.F)
    assert _rel(mass_matrix(m, "circumcentric"), igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI)) <= 1e-13


def test_sphere_first_eigenvalues():
    """-Δ on the unit sphere: 0 once, then l(l+1) = 2 three times (coarse mesh, 1%)."""
    m = icosphere(3)
    lam = spla.eigsh(cotan_laplacian(m).tocsc(), k=4, M=mass_matrix(m, "mixed").tocsc(),
                     sigma=-0.5, which="LM", return_eigenvectors=False)
    lam = np.sort(lam)
    assert abs(lam[0]) < 1e-10
    np.testing.assert_allclose(lam[1:], 2.0, rtol=1e-2)


def test_duck_typed_mesh(meshes):
    m = meshes["decimated-knight.off"]
    duck = SimpleNamespace(V=np.array(m.V), F=np.array(m.F), edges=np.array(m.edges),
                           face_edges=np.array(m.face_edges))
    assert abs(cotan_laplacian(duck) - cotan_laplacian(m)).max() == 0.0
    for kind in MASS_KINDS:
        assert abs(mass_matrix(duck, kind) - mass_matrix(m, kind)).max() == 0.0


def test_unknown_kind_lists_valid_kinds(meshes):
    with pytest.raises(ValueError) as info:
        mass_matrix(meshes["decimated-knight.off"], "lumped")
    for kind in MASS_KINDS:
        assert kind in str(info.value)


def _jittered_plane(seed, n=24, amount=0.35):
    """Regular n x n grid of the unit square, interior vertices jittered: many obtuse faces."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    xy = np.column_stack([x.ravel(), y.ravel()])
    inner = (xy > 0).all(axis=1) & (xy < 1).all(axis=1)
    xy[inner] += amount / n * (rng.random((inner.sum(), 2)) - 0.5)
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    v = (j * (n + 1) + i).ravel()
    F = np.vstack([np.column_stack([v, v + 1, v + n + 2]), np.column_stack([v, v + n + 2, v + n + 1])])
    return TriMesh(np.column_stack([xy, 0.1 * np.sin(3 * xy[:, 0])]), F)


def _n_obtuse(m):
    l2 = m.local_edge_lengths_squared
    return int((2 * l2.max(axis=1) > l2.sum(axis=1)).sum())  # l_k > l_{k+1} + l_{k+2}


@pytest.mark.parametrize("make", [lambda: families.delaunay_sphere(2000, seed=4),
                                  lambda: _jittered_plane(7), lambda: _planar_mesh(3)],
                         ids=["delaunay_sphere", "jittered_plane", "planar_delaunay"])
def test_mixed_mass_parity_on_obtuse_meshes(make):
    """The metric (squared-length) mixed kernel against libigl's VORONOI mass on meshes where
    a large share of the faces is obtuse, so both branches of the Meyer rule are exercised."""
    m = make()
    assert _n_obtuse(m) >= 0.05 * m.n_faces
    V, F = np.asarray(m.V), np.asarray(m.F)
    assert _rel(mass_matrix(m, "mixed"), igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI)) <= 1e-12
    vor = mass_matrix(m, "circumcentric").diagonal()
    np.testing.assert_allclose(vor, m.circumcentric_areas, rtol=0, atol=1e-14 * np.abs(vor).max())


def test_metric_dual_area_kernels_equal_the_coordinate_kernels():
    """Random triangles (acute and obtuse, corner angles kept 1e-6 away from 90 degrees so the
    branch is unambiguous): the squared-length kernels equal the edge-vector kernels, which
    tests/test_codegen.py checks against the chapter's integrals in 40-digit arithmetic."""
    rng = np.random.default_rng(12)
    P = rng.normal(size=(4000, 3, 3))
    e = P[:, [2, 0, 1]] - P[:, [1, 2, 0]]
    l2 = np.einsum("tki,tki->tk", e, e)
    area = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
    d = np.einsum("tki,tki->tk", P[:, [1, 2, 0]] - P, P[:, [2, 0, 1]] - P)  # corner dots
    cos = d / np.sqrt(l2[:, [2, 0, 1]] * l2[:, [1, 2, 0]])
    keep = (np.abs(cos) > 1e-6).all(axis=1) & (area > 0.05 * l2.max(axis=1))
    P, l2, area = P[keep], l2[keep], area[keep]
    assert 0.2 < (d[keep] < 0).any(axis=1).mean() < 0.9  # both branches well represented
    for by_len, by_pos in ((p1.mixed_voronoi_areas_from_lengths, p1.mixed_voronoi_areas),
                           (p1.circumcentric_areas_from_lengths, p1.circumcentric_areas)):
        got, ref = by_len(l2, area), by_pos(P)
        assert np.abs(got - ref).max(axis=1).max() <= 1e-13 * np.abs(ref).max(), by_len.__name__
        np.testing.assert_allclose(got.sum(axis=1), area, rtol=1e-13, atol=0)


def test_mixed_rule_at_and_near_a_right_angle():
    """Exact right angle at corner 0 (legs 1 and 2, |t| = 1): not obtuse, and the circumcentric
    cells are |t|/2, |t|/4, |t|/4 anyway (circumcenter = midpoint of the hypotenuse), so the
    rule is continuous across the obtuse threshold; checked just above and below it."""
    for c in (0.0, 1e-9, -1e-9):  # corner 0 exactly right, slightly acute, slightly obtuse
        V = np.array([[0.0, 0, 0], [1, 0, 0], [c, 2, 0]])
        m = TriMesh(V, np.array([[0, 1, 2]]))
        area = m.face_areas[0]
        for kind in ("mixed", "circumcentric"):
            got = mass_matrix(m, kind).diagonal()
            np.testing.assert_allclose(got, [area / 2, area / 4, area / 4], rtol=0,
                                       atol=(1e-15 if c == 0 else 2e-9) * area)
    exact = mass_matrix(TriMesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 2, 0]]),
                                np.array([[0, 1, 2]])), "mixed").diagonal()
    np.testing.assert_array_equal(exact, [0.5, 0.25, 0.25])


def test_dual_areas_on_an_intrinsic_mesh():
    """The mixed and circumcentric masses need only the metric: an intrinsic copy (edge lengths
    only) of an obtuse mesh gives the embedded masses up to rounding (Heron vs cross product)."""
    m = families.delaunay_sphere(500, seed=2)
    lengths = np.linalg.norm(np.diff(m.V[m.edges], axis=1)[:, 0], axis=1)
    mi = TriMesh.from_lengths(m.F, lengths)
    assert _n_obtuse(m) > 0
    for kind in ("mixed", "circumcentric"):
        assert _rel(mass_matrix(mi, kind), mass_matrix(m, kind)) <= 1e-12, kind

"""Intrinsic meshes (TriMesh.from_lengths) and the flat torus family.

Literal values are computed by hand for the 3 x 3 grid of the unit square torus: vertex
u * 3 + v sits at (u, v) / 3 in the universal cover, cells are split along (1, 1)/3, so every
face is a right isosceles triangle with legs 1/3 (corner angles pi/4, pi/2, pi/4).
"""

import numpy as np
import pytest
import scipy.sparse.linalg as sla

import refimpl
from refimpl import edge, families
from refimpl.errors import (ArrayShapeError, EdgeLengthError, IntrinsicMeshError,
                            NonManifoldEdgeError, TriangleInequalityError)
from refimpl.mesh import IntrinsicTriMesh, TriMesh

EPS = np.finfo(np.float64).eps


# ------------------------------------------------------------------ 3 x 3 literal tables
@pytest.fixture(scope="module")
def t3():
    return families.flat_torus(3)


def test_tiny_torus_counts_and_topology(t3):
    assert isinstance(t3, IntrinsicTriMesh) and t3.is_intrinsic
    assert (t3.n_vertices, t3.n_edges, t3.n_faces) == (9, 27, 18)
    assert (t3.euler_characteristic, t3.genus, t3.n_boundary_loops, t3.n_components) == \
        (0, 1, 0, 1)
    # faces (i00, i10, i11) for cells in order, then (i00, i11, i01)
    assert t3.F[0].tolist() == [0, 3, 4] and t3.F[9].tolist() == [0, 4, 1]
    assert t3.F[8].tolist() == [8, 2, 0]  # cell (2, 2) wraps in both directions


def test_tiny_torus_edge_lengths(t3):
    third, diag = 1 / 3, np.sqrt(2) / 3
    # the six neighbours of vertex 0 = (0, 0): (0, 1), (0, 2), (1, 0), (2, 0) at distance
    # 1/3 (two of them across the periodic boundary), (1, 1) and (2, 2) on the diagonals
    expected = {(0, 1): third, (0, 2): third, (0, 3): third, (0, 6): third,
                (0, 4): diag, (0, 8): diag}
    got = {tuple(e): l for e, l in zip(t3.edges.tolist(), t3.edge_lengths) if e[0] == 0}
    assert got.keys() == expected.keys()
    for e, l in expected.items():
        assert got[e] == pytest.approx(l, rel=4 * EPS)
    assert np.sort(t3.edge_lengths)[[0, 17, 18, 26]] == pytest.approx([third] * 2 + [diag] * 2)
    assert t3.mean_edge_length == pytest.approx((2 * third + diag) / 3, rel=4 * EPS)


def test_tiny_torus_areas_angles_cotangents(t3):
    np.testing.assert_allclose(t3.face_areas, 1 / 18, rtol=8 * EPS)
    q, r = np.pi / 4, np.pi / 2
    angles = np.array([[q, r, q]] * 9 + [[q, q, r]] * 9)  # right angle at i10, resp. i01
    np.testing.assert_allclose(t3.corner_angles, angles, rtol=8 * EPS)
    cot = np.array([[1, 0, 1]] * 9 + [[1, 1, 0]] * 9, dtype=float)
    np.testing.assert_allclose(t3.cotangents, cot, rtol=16 * EPS, atol=16 * EPS)
    np.testing.assert_allclose(t3.barycentric_areas, 1 / 9, rtol=8 * EPS)
    np.testing.assert_allclose(t3.circumcentric_areas, 1 / 9, rtol=8 * EPS)  # squares of side 1/3
    np.testing.assert_allclose(t3.angle_defects, 0, atol=16 * EPS * 2 * np.pi)


def test_tiny_torus_scalar_operators(t3):
    L = refimpl.cotan_laplacian(t3).toarray()
    # 5-point stencil: weight (cot pi/4 + cot pi/4)/2 = 1 on axis edges, 0 on the diagonals
    S = np.zeros((9, 9))
    for u in range(3):
        for v in range(3):
            i = 3 * u + v
            S[i, i] = 4
            for j in (3 * ((u + 1) % 3) + v, 3 * ((u - 1) % 3) + v,
                      3 * u + (v + 1) % 3, 3 * u + (v - 1) % 3):
                S[i, j] = -1
    np.testing.assert_allclose(L, S, atol=32 * EPS)
    M = refimpl.mass_matrix(t3, "galerkin").toarray()
    # per vertex: 6 faces x (|t| / 6); per edge: 2 faces x (|t| / 12), |t| = 1/18
    G = np.eye(9) / 18
    i, j = t3.edges.T
    G[i, j] = G[j, i] = 1 / 108  # all 27 edges, diagonals included
    np.testing.assert_allclose(M, G, rtol=16 * EPS, atol=EPS / 108)
    for kind in ("barycentric", "circumcentric", "mixed"):
        np.testing.assert_allclose(refimpl.mass_matrix(t3, kind).toarray(), np.eye(9) / 9,
                                   rtol=16 * EPS, atol=EPS / 9)


def test_tiny_torus_dec_stars(t3):
    axis = np.isclose(t3.edge_lengths, 1 / 3)
    assert axis.sum() == 18
    s1 = edge.star1(t3).diagonal()  # (cot a + cot b)/2: 1 on axis edges, 0 on diagonals
    np.testing.assert_allclose(s1, np.where(axis, 1.0, 0.0), atol=16 * EPS)
    # barycentric: 2 a_e / |e|^2 with a_e = 2 (1/18) / 3 = 1/27
    s1b = edge.star1(t3, "barycentric").diagonal()
    np.testing.assert_allclose(s1b, np.where(axis, 2 / 3, 1 / 3), rtol=16 * EPS)
    np.testing.assert_allclose(edge.star0(t3).diagonal(), 1 / 9, rtol=16 * EPS)
    np.testing.assert_allclose(edge.star2(t3).diagonal(), 18, rtol=16 * EPS)
    assert abs(edge.d1(t3) @ edge.d0(t3)).max() == 0


# ------------------------------------------------------------------ extrinsic access
@pytest.mark.parametrize("name", ["V", "edge_vectors", "face_area_vectors", "face_normals",
                                  "vertex_normals", "face_frames", "vertex_frames"])
def test_extrinsic_quantities_raise(t3, name):
    with pytest.raises(IntrinsicMeshError, match="intrinsic") as info:
        getattr(t3, name)
    assert name.split()[0] in info.value.what


def test_operators_that_need_an_embedding_raise(t3):
    with pytest.raises(IntrinsicMeshError):
        refimpl.face.gradient_operator(t3)
    with pytest.raises(IntrinsicMeshError):
        edge.de_rham(t3, lambda X: X[:, 0], degree=0)
    with pytest.raises(IntrinsicMeshError):
        refimpl.vertex.connection_laplacian(t3, 1)


# ------------------------------------------------------------------ from_lengths validation
def _two_triangles():
    # unit square split along (0, 2): faces (0, 1, 2), (0, 2, 3); edges (0,1) (0,2) (0,3)
    # (1,2) (2,3)
    return np.array([[0, 1, 2], [0, 2, 3]])


def test_from_lengths_matches_the_embedded_route():
    m = families.torus(1.0, 0.4, 24, 12)
    im = TriMesh.from_lengths(m.F, m.edge_lengths)
    for name in ("face_areas", "corner_angles", "cotangents", "barycentric_areas",
                 "circumcentric_areas", "angle_defects"):
        a, b = getattr(im, name), getattr(m, name)
        scale = max(np.abs(b).max(), 1.0 if name == "angle_defects" else 0.0)
        assert np.abs(a - b).max() <= 64 * EPS * scale, name
    L, Li = refimpl.cotan_laplacian(m), refimpl.cotan_laplacian(im)
    assert abs(L - Li).max() <= 64 * EPS * abs(L).max()
    for kind in refimpl.scalar.MASS_KINDS:
        M, Mi = refimpl.mass_matrix(m, kind), refimpl.mass_matrix(im, kind)
        assert abs(M - Mi).max() <= 64 * EPS * abs(M).max(), kind


def test_from_lengths_rejects_bad_lengths():
    F = _two_triangles()
    good = np.array([1, np.sqrt(2), 1, 1, 1.0])
    m = TriMesh.from_lengths(F, good)
    np.testing.assert_allclose(m.face_areas, [0.5, 0.5], rtol=8 * EPS)
    with pytest.raises(ArrayShapeError, match=r"\(5,\)"):
        TriMesh.from_lengths(F, good[:4])
    bad = good.copy()
    bad[3] = 0.0
    with pytest.raises(EdgeLengthError, match=r"edges \(1, 2\)") as info:
        TriMesh.from_lengths(F, bad)
    assert info.value.indices.tolist() == [[1, 2]]
    bad[3] = np.nan
    with pytest.raises(EdgeLengthError):
        TriMesh.from_lengths(F, bad)


def test_from_lengths_names_faces_violating_the_triangle_inequality():
    F = _two_triangles()
    # face 1 = (0, 2, 3) has sides |02| = sqrt 2, |23| = 1, |03| = 3 > sqrt 2 + 1
    with pytest.raises(TriangleInequalityError, match="faces 1") as info:
        TriMesh.from_lengths(F, np.array([1, np.sqrt(2), 3, 1, 1.0]))
    assert info.value.indices.tolist() == [1]
    # degenerate (equality) is rejected too: 1 + 1 = 2 for face 0
    with pytest.raises(TriangleInequalityError) as info:
        TriMesh.from_lengths(F, np.array([1, 2, 1.5, 1, 1.5]))
    assert info.value.indices.tolist() == [0]


def test_from_lengths_keeps_the_combinatorial_checks():
    F = np.array([[0, 1, 2], [0, 2, 3], [0, 2, 4]])  # edge (0, 2) in three faces
    with pytest.raises(NonManifoldEdgeError):
        TriMesh.from_lengths(F, np.ones(7))


# ------------------------------------------------------------------ family facts
@pytest.mark.parametrize("args", [dict(n=5, m=4, a=1.3, b=0.7),
                                  dict(n=6, m=7, a=1.0, b=2.0, shear=-0.4),
                                  dict(n=4, a=1.0, b=np.sqrt(3) / 2, shear=-0.5)])
def test_family_counts_area_and_zero_angle_defects(args):
    m = families.flat_torus(**args)
    n, k = args["n"], args.get("m", args["n"])
    assert (m.n_vertices, m.n_edges, m.n_faces, m.genus) == (n * k, 3 * n * k, 2 * n * k, 1)
    assert m.face_areas.sum() == pytest.approx(args["a"] * args["b"], rel=64 * EPS)
    assert np.abs(m.angle_defects).max() <= 32 * EPS * 2 * np.pi
    D = families.flat_torus_edge_vectors(**args)
    np.testing.assert_allclose(np.hypot(D[:, 0], D[:, 1]), m.edge_lengths, rtol=4 * EPS)


def test_equilateral_flat_torus():
    m = families.flat_torus(5, a=2.0, b=np.sqrt(3), shear=-1.0)
    np.testing.assert_allclose(m.edge_lengths, 2.0 / 5, rtol=8 * EPS)
    np.testing.assert_allclose(m.cotangents, 1 / np.sqrt(3), rtol=16 * EPS)


def test_family_rejects_too_small_grids():
    with pytest.raises(ValueError, match="n, m >= 3"):
        families.flat_torus(2)
    with pytest.raises(ValueError, match="a > 0"):
        families.flat_torus(4, a=-1.0)


# ------------------------------------------------------------------ spectrum
A_SIDE, B_SIDE = 1.0, 0.8
LEVELS = (8, 16, 32, 64)


def _spectrum(m, kind, k):
    """The k smallest eigenvalues of L x = lambda M x. Shift-invert Lanczos can drop one
    member of an exactly degenerate multiplet, so 2k + 4 values are computed in a large
    Krylov space and only the first k kept."""
    L, M = refimpl.cotan_laplacian(m).tocsc(), refimpl.mass_matrix(m, kind).tocsc()
    v0 = np.random.default_rng(0).standard_normal(m.n_vertices)
    kk = min(2 * k + 4, m.n_vertices - 2)
    w = sla.eigsh(L, k=kk, M=M, sigma=-1.0, v0=v0, tol=1e-12, ncv=min(m.n_vertices - 1, 4 * kk),
                  return_eigenvectors=False)
    return np.sort(w)[:k]


def _exact_rect(count):
    """The ``count`` smallest 4 pi^2 (k^2/a^2 + l^2/b^2), k, l integers (with multiplicity)."""
    k = np.arange(-6, 7)
    lam = 4 * np.pi**2 * (k[:, None] ** 2 / A_SIDE**2 + k[None, :] ** 2 / B_SIDE**2)
    return np.sort(lam.ravel())[:count]


def _discrete_exact(n, kind, count):
    """Closed-form eigenvalues of L x = lambda M x on the n x n rectangular grid, by discrete
    Fourier analysis: both matrices are circulant over the grid, so each mode
    exp(i (k theta_1 + l theta_2)), theta = 2 pi (k, l)/n, is an eigenvector. Legs
    h_x = a/n, h_y = b/n; axis-edge weights h_y/h_x (u edges) and h_x/h_y (v edges) (the
    cotangent at the opposite 45-degree-like corner, twice, halved), diagonals 0:
        K = (h_y/h_x) 2 (1 - cos theta_1) + (h_x/h_y) 2 (1 - cos theta_2).
    Barycentric mass: h_x h_y. Galerkin mass (|t| = h_x h_y/2; 6 faces at a vertex give
    |t|/6 each, 2 faces at an edge |t|/12 each, 6 neighbours at +-u, +-v, +-(u + v)):
        M = h_x h_y (1/2 + (cos theta_1 + cos theta_2 + cos(theta_1 + theta_2))/6)."""
    hx, hy = A_SIDE / n, B_SIDE / n
    t = 2 * np.pi * np.arange(n) / n
    t1, t2 = t[:, None], t[None, :]
    K = hy / hx * 2 * (1 - np.cos(t1)) + hx / hy * 2 * (1 - np.cos(t2))
    if kind == "barycentric":
        M = hx * hy * np.ones_like(K)
    else:
        M = hx * hy * (0.5 + (np.cos(t1) + np.cos(t2) + np.cos(t1 + t2)) / 6)
    return np.sort((K / M).ravel())[:count]


@pytest.mark.parametrize("kind", ["galerkin", "barycentric"])
def test_spectrum_is_the_discrete_fourier_one(kind):
    """On the rectangular grid the cotan Laplacian is the 5-point stencil: with the
    barycentric mass the eigenvalues are (4/h_x^2) sin^2(pi k/n) + (4/h_y^2) sin^2(pi l/n)."""
    n, count = 12, 10
    m = families.flat_torus(n, n, A_SIDE, B_SIDE)
    exact = _discrete_exact(n, kind, count)
    if kind == "barycentric":
        s = np.sin(np.pi * np.arange(n) / n) ** 2
        hx, hy = A_SIDE / n, B_SIDE / n
        np.testing.assert_allclose(
            exact, np.sort((4 / hx**2 * s[:, None] + 4 / hy**2 * s[None, :]).ravel())[:count],
            rtol=1e-13)
    np.testing.assert_allclose(_spectrum(m, kind, count), exact, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("kind", ["galerkin", "barycentric"])
def test_spectrum_converges_at_second_order(kind):
    exact = _exact_rect(9)  # 0; (±1, 0) x2; (0, ±1) x2; (±1, ±1) x4
    np.testing.assert_allclose(exact[1:] / (4 * np.pi**2), [1, 1, 1.5625, 1.5625] + [2.5625] * 4)
    clusters = [slice(1, 3), slice(3, 5), slice(5, 9)]
    hs, errs = [], []
    for n in LEVELS:
        m = families.flat_torus(n, n, A_SIDE, B_SIDE)
        w = _spectrum(m, kind, 9)
        # no eigenvalue missed: the solver agrees with the closed-form discrete spectrum
        np.testing.assert_allclose(w, _discrete_exact(n, kind, 9), rtol=1e-9, atol=1e-9)
        hs.append(m.mean_edge_length)
        errs.append([abs(w[c].mean() - exact[c].mean()) / exact[c].mean() for c in clusters])
    errs = np.array(errs)
    for j in range(len(clusters)):
        rate = np.polyfit(np.log(hs), np.log(errs[:, j]), 1)[0]
        assert rate == pytest.approx(2.0, abs=0.15), (kind, j, errs[:, j])
    assert errs[-1].max() < 1e-2


# ------------------------------------------------------------------ harmonic 1-forms
@pytest.mark.parametrize("args,kind", [
    (dict(n=6, m=5, a=1.0, b=0.8), "barycentric"),
    (dict(n=7, m=4, a=1.2, b=1.0, shear=-0.3), "barycentric"),
    (dict(n=6, a=1.0, b=np.sqrt(3) / 2, shear=-0.5), "circumcentric"),
])
def test_harmonic_forms_are_dx_and_dy(args, kind):
    m = families.flat_torus(**args)
    assert edge.harmonic_dimension(m) == 2
    D = families.flat_torus_edge_vectors(**args)  # de Rham images of dx, dy
    s1 = edge.star1(m, kind).diagonal()
    scale = np.abs(D).max()
    # closed and co-closed exactly (rounding only)
    assert np.abs(edge.d1(m) @ D).max() <= 8 * EPS * scale
    assert np.abs(edge.d0(m).T @ (s1[:, None] * D)).max() <= 32 * EPS * scale * s1.max()
    M1 = edge.hodge_laplacian_1(m, kind)
    assert np.abs(M1 @ D).max() <= 256 * EPS * scale * abs(M1).max()
    H = edge.harmonic_basis(m, kind=kind)
    assert H.shape == (m.n_edges, 2)
    np.testing.assert_allclose(H.T @ (s1[:, None] * H), np.eye(2), atol=64 * EPS)
    # span(H) = span(D): the orthogonal projections reproduce the other basis
    proj_D = H @ (H.T @ (s1[:, None] * D))
    assert np.abs(proj_D - D).max() <= 1e3 * EPS * scale
    c, *_ = np.linalg.lstsq(D, H, rcond=None)
    assert np.abs(D @ c - H).max() <= 1e3 * EPS * np.abs(H).max()


# ------------------------------------------------------------------ verification studies
class _Named:
    """A minimal adapter: a name and, if given, the ``intrinsic`` capability with a bridge."""

    def __init__(self, name, bridge=None):
        self.name = name
        self._bridge = bridge
        self.capabilities = frozenset({"intrinsic"} if bridge is not None else ())

    def intrinsic(self):
        return self._bridge()


def test_verification_studies_pass_for_refimpl_and_flag_a_wrong_laplacian():
    from verification.adapters.refimpl_adapter import RefimplIntrinsic
    from verification.checks import flat_torus as ft
    from verification.checks.base import FAIL, PASS, SKIPPED, Context

    ctx = Context(None, quick=True)
    params = {"lattice": "hex", "kind": "barycentric"}
    ref = _Named("refimpl", RefimplIntrinsic)
    rs = list(ft.FlatTorusSpectrum().run_study(ctx, ref, params))
    assert [r.status for r in rs] == [PASS, PASS]
    for check in (ft.FlatTorusAngleDefect(), ft.FlatTorusHarmonicDimension()):
        assert [r.status for r in check.run_study(ctx, ref, {})] == [PASS]
    span = ft.FlatTorusHarmonicSpan().run_study(ctx, ref, params)
    assert [r.status for r in span] == [PASS]

    class Uniform(RefimplIntrinsic):
        """Graph Laplacian with unit weights: sqrt(3) times the cotan one on the
        equilateral grid, so the eigenvalues converge to the wrong limit."""

        def cotan_laplacian(self, F, l2):
            L = super().cotan_laplacian(F, l2).tocoo()
            off = L.row != L.col
            W = type(L)((-np.ones(off.sum()), (L.row[off], L.col[off])), shape=L.shape).tocsr()
            W.eliminate_zeros()
            return W - type(W)((np.asarray(W.sum(axis=1)).ravel(),
                                (np.arange(L.shape[0]), np.arange(L.shape[0]))), shape=L.shape)

    bad = list(ft.FlatTorusSpectrum().run_study(ctx, _Named("uniform", Uniform), params))
    assert [r.status for r in bad] == [FAIL, FAIL]
    assert all(abs(r.measured) < 0.5 for r in bad)  # no convergence at all
    other = ft.FlatTorusSpectrum().run_study(ctx, _Named("potpourri3d"), params)
    assert [r.status for r in other] == [SKIPPED] and "intrinsic" in other[0].message


def test_corpus_keeps_the_intrinsic_family_out_of_the_vertex_sweep():
    from verification.corpus import available_families, family_by_name, family_case

    for quick in (True, False):
        have, missing = available_families(quick)
        assert not any(f.function == "flat_torus" for f in have + missing)
    case = family_case(family_by_name("flat-torus-8"))
    assert not case.load() and "intrinsic" in case.load_error


@pytest.mark.parametrize("args", [dict(n=3), dict(n=5, m=4, a=1.3, b=0.7, shear=-0.4)])
def test_whitney_star1_reproduces_the_constant_forms(args):
    """Whitney forms reproduce constant 1-forms exactly, so the Whitney Galerkin mass of the
    de Rham images of dx, dy is their L2 Gram matrix: area times the identity."""
    m = families.flat_torus(**args)
    D = families.flat_torus_edge_vectors(**args)
    W = edge.star1(m, "whitney")
    area = args.get("a", 1.0) * args.get("b", args.get("a", 1.0))
    np.testing.assert_allclose(D.T @ (W @ D), area * np.eye(2), atol=64 * EPS * area)

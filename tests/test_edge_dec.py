"""DEC operators of notes Part II §3.1: literal tables, exact identities, Whitney forms, the
de Rham map and Eq. 17/18. Expected values are hand computed or come from theory."""

import numpy as np
import pytest
import scipy.sparse as sps

import refimpl
from refimpl import TriMesh, families
from refimpl import edge as E

from _edge_stencil import hodge_laplacian_1_direct

EPS = np.finfo(float).eps

# unit square split along (1, 2): faces (0,1,2), (1,3,2)
SQ_V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
SQ_F = np.array([[0, 1, 2], [1, 3, 2]])


@pytest.fixture(scope="module")
def sphere3():
    return families.icosphere(3)


@pytest.fixture(scope="module")
def bumpy():
    """A closed, irregular, non-convex surface (Delaunay sphere with radial bumps)."""
    m = families.delaunay_sphere(400, seed=3)
    V = np.asarray(m.V)
    r = 1.0 + 0.15 * np.sin(3 * V[:, 0]) * np.cos(2 * V[:, 1])
    return m.with_vertices(V * r[:, None])


def test_d0_d1_literal_tables():
    m = TriMesh(SQ_V, SQ_F)
    assert m.edges.tolist() == [[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]]
    assert E.d0(m).toarray().tolist() == [[-1, 1, 0, 0], [-1, 0, 1, 0], [0, -1, 1, 0],
                                         [0, -1, 0, 1], [0, 0, -1, 1]]
    # face (0,1,2) walks 0->1 (+), 1->2 (+), 2->0 (-); face (1,3,2) walks 1->3 (+), 3->2 (-),
    # 2->1 (-)
    assert E.d1(m).toarray().tolist() == [[1, -1, 1, 0, 0], [0, 0, -1, 1, -1]]
    for A in (E.d0(m), E.d1(m)):
        assert isinstance(A, sps.csr_matrix) and A.has_sorted_indices


def test_star_literal_values_and_right_angle_breakdown():
    m = TriMesh(SQ_V, SQ_F)
    # right isosceles triangles: the diagonal (1,2) faces two right angles (cot 0); the other
    # edges each face one 45° angle (cot 1) -> 1/2
    assert np.allclose(E.star1(m).diagonal(), [0.5, 0.5, 0.0, 0.5, 0.5], atol=1e-15)
    # barycentric: 2 a_e / |e|^2 with a_e = (1/2)/3 per incident face
    assert np.allclose(E.star1(m, "barycentric").diagonal(), [1 / 3, 1 / 3, 1 / 3, 1 / 3, 1 / 3])
    assert np.allclose(E.star2(m).diagonal(), [2.0, 2.0])
    assert np.allclose(E.star0(m, "barycentric").diagonal(), [1 / 6, 1 / 3, 1 / 3, 1 / 6])
    with pytest.raises(E.IndefiniteHodgeStarError) as info:
        E.delta2(m)
    assert info.value.indices.tolist() == [2]
    E.delta2(m, "barycentric")  # always positive: no error
    with pytest.raises(ValueError, match="unknown Hodge star kind"):
        E.star1(m, "voronoi")


def test_d1_d0_is_exactly_zero(shared_meshes):
    for name in ("spot.obj", "eight.off", "camelhead.off"):
        m = TriMesh.from_file(shared_meshes / name)
        assert abs(E.d1(m) @ E.d0(m)).max() == 0.0


@pytest.mark.parametrize("kind", ["circumcentric", "barycentric"])
def test_adjointness(sphere3, kind):
    m = sphere3
    rng = np.random.default_rng(0)
    f, c, b = rng.normal(size=m.n_vertices), rng.normal(size=m.n_edges), rng.normal(size=m.n_faces)
    s0, s1, s2 = E.star0(m, kind), E.star1(m, kind), E.star2(m)
    lhs = (E.d0(m) @ f) @ (s1 @ c)
    rhs = f @ (s0 @ (E.delta1(m, kind) @ c))
    scale = np.abs(E.d0(m) @ f) @ np.abs(s1 @ c)
    assert abs(lhs - rhs) <= 64 * EPS * scale
    lhs = (E.d1(m) @ c) @ (s2 @ b)
    rhs = c @ (s1 @ (E.delta2(m, kind) @ b))
    scale = np.abs(E.d1(m) @ c) @ np.abs(s2 @ b)
    assert abs(lhs - rhs) <= 64 * EPS * scale


def test_delta1_d0_is_star0_inverse_cotan_laplacian(bumpy):
    m = bumpy
    L = refimpl.cotan_laplacian(m)
    A = E.delta1(m) @ E.d0(m)
    B = sps.diags(1.0 / np.asarray(m.circumcentric_areas)) @ L
    assert abs(A - B).max() <= 32 * EPS * abs(B).max()


def test_hodge_laplacian_structure(sphere3):
    m = sphere3
    M = E.hodge_laplacian_1(m)
    assert abs(M - M.T).max() <= 8 * EPS * abs(M).max()
    # icosphere(3): 12 valence-5 vertices, the rest valence 6; a row of edge (i, j) touches
    # the edges at i and j: deg(i) + deg(j) - 1 entries (the four other face edges among them)
    deg = np.bincount(m.edges.ravel())
    expected = deg[m.edges[:, 0]] + deg[m.edges[:, 1]] - 1
    assert np.array_equal(np.diff(M.indptr), expected)
    assert abs(np.diff(M.indptr).mean() - 11) < 0.05  # "about 11" (Eq. 18)
    # PSD on a Delaunay mesh, and no kernel on the sphere (genus 0)
    w = np.linalg.eigvalsh(E.hodge_laplacian_1(families.icosphere(1)).toarray())
    assert w.min() > 0.1


@pytest.mark.parametrize("make", [lambda: families.icosphere(3), lambda: families.flat_disk(6),
                                  lambda: families.annulus(), lambda: families.torus(1.0, 0.4, 16, 8)])
@pytest.mark.parametrize("boundary", ["tangential", "normal", "free", "fisher_free"])
@pytest.mark.parametrize("kind", ["circumcentric", "barycentric"])
def test_direct_stencil_assembly_equals_triple_products(make, boundary, kind):
    """The direct CSR assembly of the Eq. 18 stencil against the sparse triple products of
    Eq. 17: same values to rounding. (SciPy's products drop entries that cancel exactly, as
    on the regular torus grid, so the patterns are compared only where both store values.)"""
    m = make()
    A = hodge_laplacian_1_direct(m, kind, boundary)
    B = E.hodge_laplacian_1(m, kind, boundary)
    assert A.has_sorted_indices and B.has_sorted_indices
    assert abs(A - B).max() <= 8 * EPS * abs(B).max()
    if boundary == "tangential" or not m.is_boundary_edge.any():
        deg = np.bincount(m.edges.ravel())
        assert np.array_equal(np.diff(A.indptr), deg[m.edges[:, 0]] + deg[m.edges[:, 1]] - 1)


def test_eq18_row_as_printed_vs_corrected(sphere3):
    """Erratum E10: Eq. 18 as printed has the wrong sign on the second face term and on the
    whole divergence term; the corrected row equals the row of M (Eq. 17)."""
    m = sphere3
    rng = np.random.default_rng(1)
    c = rng.normal(size=m.n_edges)
    M = E.hodge_laplacian_1(m)
    area = np.asarray(m.face_areas)
    s0 = np.asarray(m.circumcentric_areas)
    s1 = E.star1(m).diagonal()
    circ = E.d1(m) @ c  # CCW circulation of every face
    ef = m.edge_faces
    t_ijk, t_jil = ef[:, 0], ef[:, 1]  # t_ijk walks i->j; the other face walks j->i
    circ_ijl = -circ[t_jil]  # c_ij + c_jl + c_li: the other face walked i -> j -> l
    # Σ_{e_jl ∋ v_j} ⋆1 c_jl with every edge oriented away from the vertex
    out = np.zeros(m.n_vertices)
    i, j = m.edges[:, 0], m.edges[:, 1]
    np.add.at(out, i, s1 * c)   # e = (i, j) leaves i: c_ij
    np.add.at(out, j, -s1 * c)  # and enters j: c_ji = -c_ij
    div_printed = s1 * (out[j] / s0[j] - out[i] / s0[i])
    printed = circ[t_ijk] / area[t_ijk] - circ_ijl / area[t_jil] + div_printed
    corrected = circ[t_ijk] / area[t_ijk] + circ_ijl / area[t_jil] - div_printed
    Mc = M @ c
    assert np.abs(corrected - Mc).max() <= 1e-12 * np.abs(Mc).max()
    assert np.abs(printed - Mc).max() > 0.1 * np.abs(Mc).max()


def _gauss2(a, b):
    """2-point Gauss nodes on the segment a -> b (exact for linear integrands)."""
    g = 0.5 / np.sqrt(3.0)
    return [(0.5 - g, 0.5), (0.5 + g, 0.5)]


def test_whitney_interpolation_property(bumpy):
    """de Rham of the Whitney interpolant returns the cochain: the basis of edge e integrates
    to 1 along e and 0 along the other edges (checked face by face, both faces of an edge)."""
    m = bumpy
    rng = np.random.default_rng(2)
    c = rng.normal(size=m.n_edges)
    nF = m.n_faces
    F = np.asarray(m.F)
    for k in range(3):  # the three local edges: loop over corners, not elements
        a, b = (k + 1) % 3, (k + 2) % 3
        total = np.zeros(nF)
        for s, w in _gauss2(0, 1):
            B = np.zeros((nF, 3))
            B[:, a], B[:, b] = 1 - s, s
            u = E.whitney(m, c, np.arange(nF), B)
            total += w * np.einsum("fi,fi->f", u, m.V[F[:, b]] - m.V[F[:, a]])
        expect = m.face_edge_signs[:, k] * c[m.face_edges[:, k]]
        assert np.abs(total - expect).max() <= 1e-13 * np.abs(c).max()
    # each basis function on its own: line integral 1 along its edge (canonical orientation)
    # and 0 along the two other edges of the face, on every face (a 3 x 3 identity per face;
    # one random cochain above does not pin the whole matrix). Integrals are O(1): rounding.
    f = np.arange(nF)
    I = np.zeros((nF, 3, 3))  # [f, basis of local edge e, integral along local edge k]
    for k in range(3):
        a, b = (k + 1) % 3, (k + 2) % 3
        for s, w in _gauss2(0, 1):
            B = np.zeros((nF, 3))
            B[:, a], B[:, b] = 1 - s, s
            W = E.whitney_basis(m, f, B)
            assert W.shape == (nF, 3, 3)
            step = np.einsum("fei,fi->fe", W, m.V[F[:, b]] - m.V[F[:, a]])
            I[:, :, k] += w * step * m.face_edge_signs[:, k][:, None]
    assert np.abs(I - np.eye(3)[None]).max() <= 16 * EPS


def test_whitney_interpolation_of_0_and_2_forms(bumpy):
    """Degree 0: the P1 interpolant takes the vertex values at the corners and reproduces
    linear functions; degree 2: the constant density c_t/|t| integrates back to c_t."""
    m = bumpy
    rng = np.random.default_rng(3)
    f = np.arange(m.n_faces)
    c0, c2 = rng.normal(size=m.n_vertices), rng.normal(size=m.n_faces)
    for k in range(3):
        B = np.zeros((m.n_faces, 3))
        B[:, k] = 1.0
        assert np.array_equal(E.whitney(m, c0, f, B, degree=0), c0[m.F[:, k]])
    B = rng.dirichlet(np.ones(3), size=m.n_faces)
    g = np.array([0.3, -0.5, 0.9])
    X = np.einsum("fk,fkc->fc", B, m.V[m.F])
    lin = E.whitney(m, np.asarray(m.V) @ g, f, B, degree=0)
    assert np.abs(lin - X @ g).max() <= 16 * EPS * np.abs(X @ g).max()
    dens = E.whitney(m, c2, f, B, degree=2)
    assert np.abs(dens * m.face_areas - c2).max() <= 4 * EPS * np.abs(c2).max()
    with pytest.raises(ValueError):
        E.whitney(m, c2, f, B, degree=3)


def test_whitney_reproduces_the_killing_field(sphere3):
    """(−y, x, 0) = e_z × x lies in the lowest-order Nédélec space, so de Rham (exact for
    linear fields even with the midpoint rule) + Whitney returns its projection onto each
    face plane exactly."""
    m = sphere3
    killing = lambda X: np.stack([-X[:, 1], X[:, 0], np.zeros(len(X))], 1)  # noqa: E731
    c = E.de_rham(m, killing)
    rng = np.random.default_rng(4)
    B = rng.dirichlet(np.ones(3), size=m.n_faces)
    X = np.einsum("fk,fkc->fc", B, m.V[m.F])
    u = E.whitney(m, c, np.arange(m.n_faces), B)
    n = m.face_normals
    proj = killing(X) - np.einsum("fi,fi->f", killing(X), n)[:, None] * n
    assert np.abs(u - proj).max() <= 1e-13


def test_stokes_for_linear_fields(bumpy):
    """d1 of the de Rham 1-form of u = A x + b is ∫_t curl(u)·n dA = |t| n·curl u exactly;
    d0 of a quadratic 0-form equals the de Rham 1-form of its gradient (2 Gauss points)."""
    m = bumpy
    rng = np.random.default_rng(5)
    A, b = rng.normal(size=(3, 3)), rng.normal(size=3)
    c = E.de_rham(m, lambda X: X @ A.T + b)
    curl = np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])
    flux = np.asarray(m.face_areas) * (m.face_normals @ curl)
    assert np.abs(E.d1(m) @ c - flux).max() <= 1e-13 * np.abs(A).max()
    Q = rng.normal(size=(3, 3))
    Q = Q + Q.T
    f = E.de_rham(m, lambda X: np.einsum("ni,ij,nj->n", X, Q, X), degree=0)
    g = E.de_rham(m, lambda X: 2 * X @ Q, points=2)
    assert np.abs(E.d0(m) @ f - g).max() <= 1e-13 * np.abs(Q).max() * 4
    # the gradient of a quadratic is linear: the notes' midpoint rule is exact as well
    g1 = E.de_rham(m, lambda X: 2 * X @ Q, points=1)
    assert np.abs(g1 - g).max() <= 1e-13 * np.abs(Q).max() * 4


def test_de_rham_quadrature_orders():
    m = TriMesh(SQ_V, SQ_F)
    # ∫ over the square of x^4 = 1/5 exactly with the degree-4 rule, not with degree 2
    d4 = E.de_rham(m, lambda X: X[:, 0] ** 4, degree=2, points=4).sum()
    d2 = E.de_rham(m, lambda X: X[:, 0] ** 4, degree=2, points=2).sum()
    assert abs(d4 - 0.2) < 1e-14 and abs(d2 - 0.2) > 1e-3
    # edge (0,1) from (0,0,0) to (1,0,0): ∫_0^1 x^5 dx = 1/6, exact with 3 Gauss points
    c = E.de_rham(m, lambda X: np.stack([X[:, 0] ** 5, 0 * X[:, 0], 0 * X[:, 0]], 1), points=3)
    assert abs(c[0] - 1 / 6) < 1e-15
    with pytest.raises(E.FormShapeError):
        E.de_rham(m, lambda X: X[:, 0])  # degree 1 needs vectors
    with pytest.raises(ValueError):
        E.de_rham(m, lambda X: X, points=0)
    with pytest.raises(TypeError):
        E.de_rham(m, np.zeros((5, 3)))


def test_whitney_mass_exact_on_constant_fields_and_circumcentric_star(bumpy):
    """For a constant field u in a face, Σ_k c_k W_k = u, so cᵀ ⋆1^W c = Σ_t |t||u_t|². The
    circumcentric diagonal ⋆1 is exact for constant fields too, face by face."""
    m = bumpy
    rng = np.random.default_rng(6)
    u = rng.normal(size=3)
    c = E.de_rham(m, lambda X: np.broadcast_to(u, X.shape))
    n = m.face_normals
    ut = u[None] - (n @ u)[:, None] * n
    # per-face quadratic forms, assembled in face loops of three local edges
    lw = refimpl._generated.whitney.whitney_mass(m.V[m.F])
    cl = m.face_edge_signs * c[m.face_edges]
    got = np.einsum("fk,fkl,fl->f", cl, lw, cl)
    expect = m.face_areas * np.einsum("fi,fi->f", ut, ut)
    assert np.abs(got - expect).max() <= 1e-13 * expect.max()
    dec = np.einsum("fk,fk->f", 0.5 * m.cotangents, cl ** 2)
    assert np.abs(dec - expect).max() <= 1e-12 * expect.max()
    S = E.star1(m, "whitney")
    assert abs(S - S.T).max() <= 8 * EPS * abs(S).max()
    assert np.linalg.eigvalsh(S.toarray()).min() > 0


def test_whitney_texture_variant_matches_pushforward():
    """Erratum E11. On a flat mesh with the linear texture map x -> A x (Jacobian A), the
    texture-domain formula returns A^{-T} u (the 1-form carried over: line integrals along
    texture edges are preserved), not the push-forward A u the notes suggest."""
    m = families.flat_disk(4)
    rng = np.random.default_rng(7)
    c = rng.normal(size=m.n_edges)
    A = np.array([[2.0, 0.5], [-0.3, 1.5]])
    uv = m.V[:, :2] @ A.T
    f = np.arange(m.n_faces)
    B = rng.dirichlet(np.ones(3), size=m.n_faces)
    u = E.whitney(m, c, f, B)[:, :2]
    # 1-forms pull back: the texture field is the dual push-forward A^{-T} u
    got = E.whitney_texture(m, c, f, B, uv)
    assert np.abs(got - u @ np.linalg.inv(A)).max() <= 1e-12 * np.abs(u).max()
    assert np.abs(got - u @ A.T).max() > 0.1 * np.abs(u).max()


def test_bad_inputs_raise_typed_errors(sphere3):
    m = sphere3
    with pytest.raises(E.FormShapeError):
        E.whitney(m, np.zeros(3), np.array([0]), np.array([[1, 0, 0]]))
    with pytest.raises(E.FormShapeError):
        E.whitney(m, np.zeros(m.n_edges), np.array([0]), np.array([1, 0, 0]))
    with pytest.raises(E.FormShapeError):
        E.whitney(m, np.zeros(m.n_edges), np.array([m.n_faces]), np.array([[1, 0, 0]]))
    with pytest.raises(E.FormShapeError):
        E.hodge_decomposition(m, np.full(m.n_edges, np.nan))
    with pytest.raises(ValueError):
        E.hodge_laplacian_1(m, boundary="dirichlet")

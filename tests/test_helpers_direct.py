"""Public helpers and result records of refimpl that the operator tests only reach indirectly,
each against a hand-computed value or the invariant its docstring states: the typed-error
bases, frame helpers, the DEC star checks and rounding scales, the pinned and LU solves, the
homology generators and decompositions as records, the intrinsic Delaunay defect, the vertex
basis helpers, and the corpus, codegen, course and plotting utilities."""

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sps

from refimpl import TriMesh, corpus, families, linalg
from refimpl import edge as E
from refimpl import face
from refimpl import intrinsic
from refimpl import plotting
from refimpl import vertex
from refimpl.codegen import emit
from refimpl.course import build as course_build
from refimpl.course import catalog, solutions
from refimpl.edge.dec import STAR_RTOL, check_invertible, check_positive, star_rounding
from refimpl.edge.hodge import solve_pinned
from refimpl.vertex.basis import covariant_derivative_rows, face_to_world
from refimpl.vertex.design import stroke_targets
from refimpl.vertex.frames import polar_knots

from _zoo import named  # tests/ is on sys.path

EPS = np.finfo(float).eps
ROOT = Path(__file__).resolve().parent.parent

RV = np.array([[0.0, 0, 0], [2, 0, 0], [0, 1, 0]])
RF = np.array([[0, 1, 2]])
SQ_V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
SQ_F = np.array([[0, 1, 2], [1, 3, 2]])


# ---------------------------------------------------------------------------------------------
# typed errors and small face helpers
# ---------------------------------------------------------------------------------------------

def test_bad_fields_are_caught_by_the_part_error_bases():
    """A caller can catch any bad-argument error of a part by its base class."""
    m = TriMesh(SQ_V, SQ_F)
    with pytest.raises(face.FaceFieldError):
        face.to_complex(m, np.zeros((3, 3)))
    with pytest.raises(face.FaceFieldError):
        face.to_complex(m, np.full((2, 3), np.nan))
    with pytest.raises(E.EdgeFormError):
        E.whitney(m, np.zeros(4), np.array([0]), np.array([[1.0, 0, 0]]))
    with pytest.raises(E.EdgeFormError):
        E.whitney(m, np.zeros(m.n_edges), np.array([0]), np.zeros((2, 3)))


def test_check_symmetry_accepts_positive_ints_only():
    assert face.check_symmetry(4) == 4 and face.check_symmetry(np.int64(2)) == 2
    for bad in (0, -1, 1.5, "4"):
        with pytest.raises(ValueError):
            face.check_symmetry(bad)


def test_from_frame_on_the_right_triangle():
    """The face frame of (0,0), (2,0), (0,1) is e1 = +x, e2 = +y: (a, b) → (a, b, 0)."""
    m = TriMesh(RV, RF)
    np.testing.assert_allclose(face.from_frame(m, np.array([[1.0, 2.0]])), [[1, 2, 0]], atol=EPS)
    u = np.array([[0.3, -0.7, 0.0]])
    np.testing.assert_allclose(face.from_frame(m, face.to_frame(m, u)), u, atol=EPS)


def test_edge_components_of_two_disjoint_triangles():
    m = TriMesh(np.vstack([RV, RV + [5, 0, 0]]), np.array([[0, 1, 2], [3, 4, 5]]))
    lab = face.edge_components(m)
    E_ = np.asarray(m.edges)
    assert len(set(lab[E_[:, 0] < 3])) == 1 and len(set(lab[E_[:, 0] >= 3])) == 1
    assert lab[0] != lab[-1]


# ---------------------------------------------------------------------------------------------
# DEC star checks and rounding scales
# ---------------------------------------------------------------------------------------------

def test_star_checks_refuse_exactly_the_bad_entries():
    check_positive(np.array([1.0, 2.0]), "⋆1")
    with pytest.raises(E.IndefiniteHodgeStarError) as e:
        check_positive(np.array([1.0, 0.0, -2.0]), "⋆1")
    assert "⋆1" in str(e.value)
    check_invertible(np.array([1.0, -2.0]), "⋆1")  # negative entries are invertible
    with pytest.raises(E.IndefiniteHodgeStarError):
        check_invertible(np.array([1.0, 1e-20]), "⋆1", tol=1e-15)
    with pytest.raises(E.IndefiniteHodgeStarError):
        check_invertible(np.array([1.0, np.nan]), "⋆1")
    # ±inf has no usable inverse either (1/inf = 0 would silently drop the element)
    for check in (check_positive, check_invertible):
        for bad in (np.inf, -np.inf):
            with pytest.raises(E.IndefiniteHodgeStarError, match=r"not finite \(elements 2\)"):
                check(np.array([1.0, 3.0, bad]), "⋆0")


def test_star_rounding_on_the_unit_square():
    """⋆1 scale: STAR_RTOL · ½ Σ_faces (l0² + l1² + l2²)/(4|t|); each half of the square has
    l² = (2, 1, 1) and |t| = ½, so σ = 2 per face: 2 on the diagonal (two faces), 1 on the
    boundary edges. ⋆0 scale: STAR_RTOL times the barycentric area, 1/6 or 1/3."""
    m = TriMesh(SQ_V, SQ_F)
    r = STAR_RTOL
    np.testing.assert_allclose(star_rounding(m, 1), r * np.array([1, 1, 2, 1, 1]), rtol=4 * EPS)
    np.testing.assert_allclose(star_rounding(m, 0), r * np.array([1, 2, 2, 1]) / 6, rtol=4 * EPS)


# ---------------------------------------------------------------------------------------------
# solves
# ---------------------------------------------------------------------------------------------

def _path_laplacian(n):
    d = np.r_[1.0, 2 * np.ones(n - 2), 1.0]
    return sps.diags([d, -np.ones(n - 1), -np.ones(n - 1)], [0, -1, 1]).tocsr()


def test_pinned_factor_solves_the_free_block_and_fixes_the_rest():
    A = _path_laplacian(6)
    fixed = np.zeros(6, bool)
    fixed[0] = True
    P = linalg.pinned_factor(A, fixed)
    assert isinstance(P, linalg.PinnedFactor) and isinstance(P.factor, linalg.SPDFactor)
    b = np.arange(6.0)
    x = P.solve(b)
    assert x[0] == 0
    np.testing.assert_allclose((A @ x)[1:], b[1:], atol=1e-12)
    S = linalg.spd_factor((A + sps.identity(6)).tocsc())
    assert isinstance(S, linalg.SPDFactor)
    np.testing.assert_allclose((A + sps.identity(6)) @ S(b), b, atol=1e-12)


def test_sparse_lu_solves_a_nonsymmetric_system():
    A = sps.csc_matrix(np.array([[2.0, 1, 0], [0, 3, 1], [1, 0, 4]]))
    b = np.array([1.0, 2, 3])
    np.testing.assert_allclose(linalg.sparse_lu(A).solve(b), np.linalg.solve(A.toarray(), b),
                               atol=1e-14)


def test_solve_pinned_on_two_singular_components():
    """Two disjoint path graphs, both with the constants as kernel: a right-hand side with zero
    sum on each is solved exactly, the first unknown of each group pinned to 0."""
    A = sps.block_diag([_path_laplacian(4), _path_laplacian(3)]).tocsr()
    groups = np.array([0, 0, 0, 0, 1, 1, 1])
    b = np.array([1.0, -2, 0, 1, 3, -1, -2])
    x = solve_pinned(A, b, groups, np.array([True, True]))
    np.testing.assert_allclose(A @ x, b, atol=1e-12)
    assert x[0] == 0 and x[4] == 0


# ---------------------------------------------------------------------------------------------
# result records and their documented invariants
# ---------------------------------------------------------------------------------------------

def test_dual_and_primal_homology_generators():
    """On the torus: 2g = 2 closed, independent cycles on each side. Dual: Dᵀ Z = 0 (closed
    dual chains) and rank [vertex loops | Z] = (nV − 1) + 2; primal: d0ᵀ Z = 0 and
    rank [face boundaries | Z] = (nF − 1) + 2."""
    m = named("torus")
    g = face.dual_generators(m)
    assert isinstance(g, face.DualGenerators) and g.cycles.shape == (len(face.interior_edges(m)), 2)
    Z = g.cycles.toarray()
    assert np.abs(face.dual_incidence(m).T @ Z).max() == 0
    C = face.vertex_incidence(m).toarray()
    assert np.linalg.matrix_rank(np.hstack([C.T, Z])) == m.n_vertices - 1 + 2
    h = vertex.homology_generators(m)
    assert isinstance(h, vertex.HomologyGenerators) and h.cycles.shape == (m.n_edges, 2)
    H = h.cycles.toarray()
    assert np.abs(E.d0(m).T @ H).max() == 0
    assert np.linalg.matrix_rank(np.hstack([E.d1(m).toarray().T, H])) == m.n_faces - 1 + 2


def test_hodge_decompositions_are_records_that_sum_back():
    m = named("torus")
    rng = np.random.default_rng(5)
    u = face.tangent_projection(m, rng.standard_normal((m.n_faces, 3)))
    r = face.hodge_decomposition(m, u)
    assert isinstance(r, face.HodgeDecomposition)
    np.testing.assert_allclose(r.gradient + r.rotated_gradient + r.harmonic, u, atol=1e-10)
    c = rng.standard_normal(m.n_edges)
    d = E.hodge_decomposition(m, c)
    assert isinstance(d, E.HodgeDecomposition)
    np.testing.assert_allclose(d.exact + d.coexact + d.harmonic + d.boundary_part, c, atol=1e-10)
    np.testing.assert_allclose(d.exact, E.d0(m) @ d.alpha, atol=1e-10)


def test_delaunay_defect_and_the_flip_record():
    """Unit square split along (1, 2): the diagonal sees two right angles, cot 90° + cot 90° =
    0; each boundary edge one 45° angle, cot = 1. On a tangentially perturbed (non-Delaunay)
    sphere the flips leave every edge with a nonnegative defect (up to rounding), and the
    record is consistent."""
    m = TriMesh(SQ_V, SQ_F)
    np.testing.assert_allclose(intrinsic.delaunay_defect(m), [1, 1, 0, 1, 1], atol=4 * EPS)
    from verification.checks.findings import perturbed_sphere

    s0 = families.icosphere(2)
    s = TriMesh(perturbed_sphere(np.asarray(s0.V), np.asarray(s0.F), 2), s0.F)
    idt, rec = intrinsic.intrinsic_delaunay(s)
    assert isinstance(rec, intrinsic.FlipRecord)
    k = len(rec.round)
    assert k > 0 and rec.faces.shape == (k, 2) and rec.flipped.shape == (k, 2)
    assert rec.n_rounds == int(rec.round.max()) + 1 and (np.diff(rec.round) >= 0).all()
    assert intrinsic.delaunay_defect(s).min() < 0 <= intrinsic.delaunay_defect(idt).min() + 1e-12


# ---------------------------------------------------------------------------------------------
# vertex-based helpers
# ---------------------------------------------------------------------------------------------

def test_vertex_operators_is_the_pair():
    m = families.icosphere(1)
    for n in (1, 2):
        L, M = vertex.operators(m, n)
        assert abs(L - vertex.connection_laplacian(m, n)).max() == 0
        assert abs(M - vertex.mass_matrix(m, n)).max() == 0


def test_face_to_world_and_covariant_rows_on_the_right_triangle():
    """Face frame e1 = +x, e2 = +y: 1 + 2i → (1, 2, 0). With n = 0 (scalars, no phases) the
    rows of the covariant derivative are the hat-function gradients in that frame:
    φ0 = 1 − x/2 − y, φ1 = x/2, φ2 = y, so ∂x = (−½, ½, 0) and ∂y = (−1, 0, 1)."""
    m = TriMesh(RV, RF)
    np.testing.assert_allclose(face_to_world(m, [0], np.array([1 + 2j])), [[1, 2, 0]],
                               atol=4 * EPS)
    R = covariant_derivative_rows(m, 0, [0], np.array([[0.2, 0.3, 0.5]]))
    np.testing.assert_allclose(R[0], [[-0.5, 0.5, 0], [-1, 0, 1]], atol=8 * EPS)


def test_polar_knots_on_a_flat_vertex():
    """At an interior vertex of a planar mesh the angle sum is 2π, so the rescaled polar angle
    equals the projected one at every knot; both run from 0 to 2π."""
    m = families.flat_disk(3)
    off, owner, beta, theta = polar_knots(m)
    v = int(np.flatnonzero(~np.asarray(m.is_boundary_vertex))[0])
    b, t = beta[off[v]:off[v + 1]], theta[off[v]:off[v + 1]]
    assert (owner[off[v]:off[v + 1]] == v).all()
    assert b[0] == 0 and t[0] == 0 and abs(b[-1] - 2 * np.pi) < 1e-12 and abs(t[-1] - 2 * np.pi) < 1e-12
    assert (np.diff(b) > 0).all()
    np.testing.assert_allclose(t, b, atol=1e-12)


def test_stroke_targets_weights_and_tangents():
    """A path a → b → c: weights (|ab|/2, (|ab| + |bc|)/2, |bc|/2); on a planar mesh the target
    of the middle vertex is the direction of c − a, of the ends the end segments; q = unit^n."""
    m = families.flat_disk(3)
    V = np.asarray(m.V)
    a, b, c = 0, int(np.asarray(m.one_ring_vertices)[m.one_ring_offsets[0]]), None
    ring_b = np.asarray(m.one_ring_vertices)[m.one_ring_offsets[b]:m.one_ring_offsets[b + 1]]
    c = int(next(x for x in ring_b if x != a))
    for n in (1, 2):
        v, w, q = stroke_targets(m, n, [[a, b, c]])
        assert v.tolist() == [a, b, c]
        ab, bc = np.linalg.norm(V[b] - V[a]), np.linalg.norm(V[c] - V[b])
        np.testing.assert_allclose(w, [ab / 2, (ab + bc) / 2, bc / 2], rtol=4 * EPS)
        np.testing.assert_allclose(np.abs(q), 1, atol=4 * EPS)
        z = np.zeros(m.n_vertices, complex)
        z[v] = q if n == 1 else np.sqrt(q)  # one of the n directions
        dirs = vertex.vertex_to_world(m, z)[v]
        for d, t in zip(dirs, [V[b] - V[a], V[c] - V[a], V[c] - V[b]]):
            t = t / np.linalg.norm(t)
            assert abs(abs(d @ t) - 1) < 1e-12  # parallel (n = 2: up to sign)


# ---------------------------------------------------------------------------------------------
# corpus, codegen, course, plotting
# ---------------------------------------------------------------------------------------------

def test_corpus_cache_dir_and_load(monkeypatch, tmp_path, shared_meshes):
    monkeypatch.setenv("REFIMPL_MESH_CACHE", str(tmp_path / "cache"))
    assert corpus.cache_dir() == tmp_path / "cache"
    m = corpus.load("decimated-knight.off")
    assert (m.n_vertices, m.n_faces) == (502, 1000)  # MANIFEST.md
    lion = corpus.load("lionstatue.obj")  # needs the manifest's repair_orientation
    assert len(lion.flipped_faces) == 2


def test_codegen_only_reads_its_environment_variable(monkeypatch):
    monkeypatch.delenv(emit.CODEGEN_ONLY_ENV, raising=False)
    assert emit.codegen_only() is False
    monkeypatch.setenv(emit.CODEGEN_ONLY_ENV, "1")
    assert emit.codegen_only() is True


def test_course_student_notebook_and_readme():
    """The student notebook of a chapter keeps its cells but no solution markers; the README
    lists every exercise of the catalogue with its points."""
    nb = course_build.chapter_notebook(ROOT / "chapters" / "00_conventions.py")
    text = "\n".join(c.source for c in nb.cells)
    assert course_build.BEGIN not in text and len(nb.cells) > 10
    readme = course_build.readme()
    assert all(isinstance(e, catalog.Exercise) for e in catalog.EXERCISES)
    for e in catalog.EXERCISES:
        assert f"| {e.id} | {e.title} |" in readme
    assert str(sum(e.points for e in catalog.EXERCISES)) in readme


def test_course_solution_helpers_agree_with_refimpl(shared_meshes):
    """The reference solutions' own helpers (a second, independent implementation) agree with
    refimpl's tables on a shared mesh and a mesh with boundary."""
    for m in (TriMesh.from_file(shared_meshes / "decimated-knight.off"), families.annulus(0.5, 1.0, 3)):
        V, F = np.asarray(m.V), np.asarray(m.F)
        np.testing.assert_array_equal(solutions.edges(F), m.edges)
        np.testing.assert_array_equal(solutions.face_edge_index(F), m.face_edges)
        np.testing.assert_array_equal(np.sort(solutions.boundary_vertices(F)),
                                      np.flatnonzero(m.is_boundary_vertex))
        np.testing.assert_allclose(solutions.corner_cotangents(V, F), m.cotangents, atol=1e-12)
        n, a = solutions.face_normals_areas(V, F)
        np.testing.assert_allclose(n, m.face_normals, atol=1e-14)
        np.testing.assert_allclose(a, m.face_areas, rtol=1e-13)


def test_figures_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("REFIMPL_FIGURES", str(tmp_path / "figs"))
    d = plotting.figures_dir()
    assert d == tmp_path / "figs" and d.is_dir()

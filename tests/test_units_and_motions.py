"""Scale and rigid-motion covariance of the public operators and algorithms (a units bug hunt).

A user in millimetres and a user in metres describe the same surface. Scaling the positions by
``s`` must scale every quantity by its documented power of length and change no *behaviour*
(accepted meshes, ranks, dimensions, singularity sets); a rigid motion ``V R + t`` must leave
intrinsic quantities unchanged and rotate world vectors by ``R``. The targets are absolute
thresholds hidden in the code ("x < 1e-12", "+ 1e-300", default regularizers, shifts and gap
tests) that silently make the answer depend on the unit of length.

Scales ``s ∈ {1e-6, 1e-3, 1e3, 1e6}`` (not powers of two, so scaling rounds: every comparison is
at machine precision relative to the operator's scale, a few hundred ulps for assembled
operators). Powers (documented in the docstrings): cotan L, ⋆1, CR Laplacian, connection
Laplacian, n-field energies, angles: s⁰; masses and ⋆0: s²; ⋆2, δ1, δ2, the 1-form Hodge
Laplacian: s⁻²; gradients, Whitney forms, L2-normalized face harmonic fields: s⁻¹; integrated
divergence/curl operators, 1-forms of a fixed field: s¹; generalized eigenvalues: s⁻².

Rigid motion: a random rotation and a translation of size ``T = 1e3`` on meshes of unit size.
The positions themselves are rounded at ``T ε`` absolute, so an edge vector carries an absolute
error ``≈ 2 T ε`` and a relative error ``2 T ε / h_min``; intrinsic quantities are compared
with ``rtol = 50 T ε / h_min`` (about 1e-10 for ``h_min`` ~ 0.05), a bound on the rounding of
the input, not a tuning knob. Measured (intrinsic operators): worst 1.2e-11 relative on
decimated-knight (bound 8.6e-10), 5e-13 .. 2e-12 on the generated meshes. Under scaling the
worst operator is ``vertex.element_integrals`` at 190 ulps (knight; 158 on genus2, ≤ 24
elsewhere); it is the conditioning of its closed form just above the series switch
(|nK_t| ≈ 0.6), not a units effect: a random 1-ulp perturbation of V gives 207 ulps on the
knight, and s = 2 (exact scaling) gives 0.

Found by this file (fixed in the package, separate commits):

* ``refimpl.vertex.design`` with strokes solved ``(A + S + 1e-12 M) u = b``: A and S are
  dimensionless, M has area units, so the "tiny" regularizer grew as s²; at s = 1e6 it was
  as large as the mass itself (relative change of the field measured below).
* ``refimpl.face.nfield_spectrum`` tested the eigenvalue gap with ``1e-6 · max(|λ|, 1)``:
  ``λ`` has units 1/length², so for s ≥ 1e3 (λ ≲ 1e-6) every gap looked closed and the
  function raised RuntimeError ("eigsh kept missing eigenvalues").

* ``refimpl.edge.design(boundary="angle")`` stacked the dimensionless fixed-angle rows under
  a system in 1/area: the saddle-point LU lost up to 2.4e-6 (annulus) at s = 1e-6 and the
  residual test rejected the design at s = 1e6 (SingularDesignError); the rows are now scaled
  to the size of the system (only the multipliers change).

Documented unit-carrying defaults (data scaled consistently in the covariance checks):
``vertex.design(stroke_weight=100)`` is in 1/length, ``vertex.eigen_design(stroke_weight=1)``
in length (its default singularity weight, 10 × the mean face area, scales by itself); the
edge design constraint weights are relative to an energy in 1/area × value², so consistent
data scale them by s⁻² and the default ``weight=1`` balances differently in other units
(asserted); ``face.check_face_field`` tolerance is relative to max|u|. Legitimate unit-free
thresholds left alone: the Delaunay test ``cot α + cot β ≤ 1e-12`` (dimensionless), the
zero-area test ``|2A| ≤ 16 ε l_max²`` (relative), the relative rank/energy tolerances of the
harmonic spaces and of the free-boundary null test.
"""

from __future__ import annotations

from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sps

from refimpl import TriMesh, ZeroAreaFaceError, TriangleInequalityError, families, scalar
from refimpl import edge as E
from refimpl import face as Fc
from refimpl import vertex as Vx
from refimpl.sampling import spread_faces, spread_vertices

from _compare import assert_close, dense  # noqa: E402  (tests/ is on sys.path)
from _zoo import NAMED, named  # noqa: E402

EPS = np.finfo(float).eps
SCALES = [1e-6, 1e-3, 1e3, 1e6]
MACHINE = 200 * EPS  # assembled operators: sums of a few dozen rounded terms per entry
T_SIZE = 1e3


# ---------------------------------------------------------------------------------------------
# meshes
# ---------------------------------------------------------------------------------------------

def base(name) -> TriMesh:
    """The named generic mesh of the zoo (``tests/_zoo.py``)."""
    return named(name)


@lru_cache(maxsize=None)
def scaled(name, s) -> TriMesh:
    return TriMesh(s * np.asarray(base(name).V), base(name).F)


def _rotation(seed):
    rng = np.random.default_rng(seed)
    Q, R = np.linalg.qr(rng.standard_normal((3, 3)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q


@lru_cache(maxsize=None)
def moved(name):
    """(mesh, R, t): positions ``V R + t`` (row vectors), ``|t| = T_SIZE``."""
    R = _rotation(42)
    t = np.random.default_rng(43).standard_normal(3)
    t *= T_SIZE / np.linalg.norm(t)
    return TriMesh(np.asarray(base(name).V) @ R + t, base(name).F), R, t


def motion_rtol(name):
    """Rounding of the moved input: ``50 · T ε / h_min`` (module docstring)."""
    return 50 * T_SIZE * EPS / float(np.asarray(base(name).edge_lengths).min())


ALL = list(NAMED)
SMALL = ["sphere", "disk", "annulus", "torus"]




def projector(B, w):
    """Orthogonal projector onto the span of the rows of ``B`` (k, N) in the inner product
    ``diag(w)``."""
    B = np.asarray(B)
    G = B @ (w[:, None] * B.T)
    return B.T @ np.linalg.solve(G, B * w[None, :])


# ---------------------------------------------------------------------------------------------
# operators: (name, function, power of length)
# ---------------------------------------------------------------------------------------------

def _circ_or_bary(mesh):
    ok = (E.star0(mesh).diagonal() > 0).all() and (E.star1(mesh).diagonal() > 0).all()
    return "circumcentric" if ok else "barycentric"


OPERATORS = [
    ("cotan L", lambda m: scalar.cotan_laplacian(m), 0),
    ("mass galerkin", lambda m: scalar.mass_matrix(m, "galerkin"), 2),
    ("mass barycentric", lambda m: scalar.mass_matrix(m, "barycentric"), 2),
    ("mass circumcentric", lambda m: scalar.mass_matrix(m, "circumcentric"), 2),
    ("mass mixed", lambda m: scalar.mass_matrix(m, "mixed"), 2),
    ("d0", lambda m: E.d0(m), 0),
    ("d1", lambda m: E.d1(m), 0),
    ("star0", lambda m: E.star0(m), 2),
    ("star0 bary", lambda m: E.star0(m, "barycentric"), 2),
    ("star1", lambda m: E.star1(m), 0),
    ("star1 bary", lambda m: E.star1(m, "barycentric"), 0),
    ("star2", lambda m: E.star2(m), -2),
    ("delta1", lambda m: E.delta1(m, _circ_or_bary(m)), -2),
    ("delta2", lambda m: E.delta2(m, _circ_or_bary(m)), -2),
    ("hodge L1", lambda m: E.hodge_laplacian_1(m, _circ_or_bary(m)), -2),
    ("hodge L1 normal", lambda m: E.hodge_laplacian_1(m, "barycentric", "normal"), -2),
    ("hodge L1 free", lambda m: E.hodge_laplacian_1(m, "barycentric", "free"), -2),
    ("boundary flux", lambda m: E.boundary_flux(m), 0),
    ("whitney mass", lambda m: E.whitney_mass_matrix(m), 0),
    ("face mass", lambda m: Fc.face_mass(m), 2),
    ("frame mass", lambda m: Fc.frame_mass(m), 2),
    ("hat gradients", lambda m: Fc.hat_gradients(m), -1),
    ("cr gradients", lambda m: Fc.cr_gradients(m), -1),
    ("G", lambda m: Fc.gradient_operator(m), -1),
    ("G_cr", lambda m: Fc.cr_gradient_operator(m), -1),
    ("JG", lambda m: Fc.rotated_gradient_operator(m), -1),
    ("J", lambda m: Fc.rotation_operator(m), 0),
    ("cr L", lambda m: Fc.cr_laplacian(m), 0),
    ("cr mass", lambda m: Fc.cr_mass_matrix(m), 2),
    ("edge areas", lambda m: Fc.edge_areas(m), 2),
    ("vertex areas", lambda m: Fc.vertex_areas(m), 2),
    ("face de Rham L", lambda m: Fc.de_rham_laplacian(m), 0),
    ("levi-civita", lambda m: Fc.levi_civita_connection(m), 0, np.pi),
    ("nfield energy 1 uniform", lambda m: Fc.nfield_energy(m, 1, weights="uniform"), 0),
    ("nfield energy 4 uniform", lambda m: Fc.nfield_energy(m, 4, weights="uniform"), 0),
    ("vx rescale", lambda m: Vx.rescale_factors(m), 0),
    ("vx transport", lambda m: Vx.edge_transport(m), 0, np.pi),
    ("vx curvature", lambda m: Vx.face_curvature(m), 0, np.pi),
    ("vx mass 1", lambda m: Vx.mass_matrix(m, 1), 2),
    ("vx mass 4 lumped", lambda m: Vx.mass_matrix(m, 4, lumped=True), 2),
    ("vx laplacian 1", lambda m: Vx.connection_laplacian(m, 1), 0),
    ("vx laplacian 4", lambda m: Vx.connection_laplacian(m, 4), 0),
    ("vx integrals", lambda m: Vx.element_integrals(m, 2, "stiffness"), 0),
]
# operators acting on world vectors (3 nF layout, columns): rotate with the mesh
WORLD_IN = [
    ("div_e", lambda m: Fc.divergence_edge(m), 1),
    ("curl_e", lambda m: Fc.curl_edge(m), 1),
    ("div_v", lambda m: Fc.divergence_vertex(m), 1),
    ("curl_v", lambda m: Fc.curl_vertex(m), 1),
]
# operators producing world vectors (3 nF layout, rows)
WORLD_OUT = [
    ("G", lambda m: Fc.gradient_operator(m), -1),
    ("G_cr", lambda m: Fc.cr_gradient_operator(m), -1),
    ("JG", lambda m: Fc.rotated_gradient_operator(m), -1),
]


def _floor(op):
    """Scale floor of an operator: angles (radians) are compared relative to π, the others
    relative to their largest entry."""
    return op[3] if len(op) > 3 else 0.0


@pytest.mark.parametrize("name", ALL)
def test_operators_scale_by_their_power(name):
    """Every operator of the table at every scale, to MACHINE relative to its own scale."""
    a = base(name)
    ops = OPERATORS + WORLD_IN
    ref = {op[0]: dense(op[1](a)) for op in ops}
    for s in SCALES:
        m = scaled(name, s)
        for op in ops:
            what, fn, p = op[:3]
            want = ref[what]
            assert_close(dense(fn(m)) * s ** (-p), want, MACHINE, f"{what} at s={s:g}",
                         scale=max(np.abs(want).max(initial=0.0), _floor(op)))


DELAUNAY = {"icosphere2": lambda: families.icosphere(2), "disk": lambda: families.flat_disk(4),
            "annulus": lambda: families.annulus(0.5, 1.0, 4)}


@pytest.mark.parametrize("name", sorted(DELAUNAY))
def test_dec_weights_scale_free(name):
    """The dual-edge (DEC) weights |e|/|e*| and the DEC n-field energy are dimensionless, and
    the Delaunay test behind them (``cot α + cot β ≤ 1e-12``) is on a dimensionless number, so
    it accepts and rejects the same edges at every scale (unjittered, Delaunay meshes)."""
    a = DELAUNAY[name]()
    w = Fc.dual_edge_weights(a)
    A = Fc.nfield_energy(a, 2)
    for s in SCALES:
        m = TriMesh(s * np.asarray(a.V), a.F)
        assert_close(Fc.dual_edge_weights(m), w, MACHINE, f"dual weights s={s:g}")
        assert_close(Fc.nfield_energy(m, 2), A, MACHINE, f"DEC energy s={s:g}")


@pytest.mark.parametrize("name", ["disk", "knight"])
def test_non_delaunay_rejected_at_every_scale(name):
    with pytest.raises(Fc.FaceConnectionError) as info:
        Fc.dual_edge_weights(base(name))
    want = str(info.value)
    for s in SCALES:
        with pytest.raises(Fc.FaceConnectionError) as info:
            Fc.dual_edge_weights(scaled(name, s))
        assert str(info.value) == want  # the same count and the same first edge


# ---------------------------------------------------------------------------------------------
# dimensions, ranks, spectra
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ALL)
def test_dimensions_unchanged(name):
    a = base(name)
    bcs = [None] if a.n_boundary_loops == 0 else ["tangential", "normal"]
    want_f = {bc: Fc.measured_harmonic_dimension(a, bc)[0] for bc in bcs}
    ebcs = ["tangential"] if a.n_boundary_loops == 0 else ["tangential", "normal"]
    want_e = {bc: E.harmonic_dimension(a, bc) for bc in ebcs}
    for bc in bcs:
        assert want_f[bc] == Fc.harmonic_dimension(a, bc)
    for s in SCALES:
        m = scaled(name, s)
        for bc in bcs:
            assert Fc.measured_harmonic_dimension(m, bc)[0] == want_f[bc], (s, bc)
        for bc in ebcs:
            assert E.harmonic_dimension(m, bc) == want_e[bc], (s, bc)
        assert E.cohomology_generators(m).shape == E.cohomology_generators(a).shape


@pytest.mark.parametrize("name", ["torus", "genus2", "annulus"])
def test_harmonic_bases_scale(name):
    """Face harmonic basis: unit Eq. 7 norm, so world vectors scale as s⁻¹ (compared as spans,
    the basis within the span is the sampler's); edge harmonic 1-forms as spans (any scale)."""
    a = base(name)
    bc = None if a.n_boundary_loops == 0 else "tangential"
    H = Fc.harmonic_basis(a, bc)
    wa = np.repeat(np.asarray(a.face_areas), 3)
    P = projector(H.reshape(len(H), -1), wa)
    He = E.harmonic_basis(a, "tangential", "barycentric")
    we = E.star1(a, "barycentric").diagonal()
    Pe = projector(np.asarray(He).T if He.shape[0] == a.n_edges else He, we)
    for s in SCALES:
        m = scaled(name, s)
        Hs = Fc.harmonic_basis(m, bc)
        assert Hs.shape == H.shape
        G = np.einsum("afc,bfc,f->ab", Hs, Hs, np.asarray(m.face_areas))
        assert_close(G, np.eye(len(H)), 1e-12, f"orthonormal s={s:g}", scale=1.0)
        Ps = projector(Hs.reshape(len(Hs), -1) * s, wa)
        assert_close(Ps, P, 1e-10, f"face harmonic span s={s:g}", scale=1.0)
        Hes = E.harmonic_basis(m, "tangential", "barycentric")
        Pes = projector(np.asarray(Hes).T if Hes.shape[0] == m.n_edges else Hes, we)
        assert_close(Pes, Pe, 1e-10, f"edge harmonic span s={s:g}", scale=1.0)


@pytest.mark.parametrize("name", ["sphere", "disk", "torus"])
@pytest.mark.parametrize("n", [1, 4])
def test_face_spectrum_scales(name, n):
    """``nfield_spectrum`` eigenvalues scale as s⁻² and the function keeps working: its gap
    test used an absolute floor of 1 (1/length²), so for s ≥ 1e3 every gap looked closed."""
    a = base(name)
    lam = Fc.nfield_spectrum(a, n, 4, weights="uniform")
    top = abs(lam).max()
    for s in SCALES:
        ls = Fc.nfield_spectrum(scaled(name, s), n, 4, weights="uniform")
        assert_close(ls * s ** 2, lam, 1e-9, f"spectrum s={s:g}", scale=top)


@pytest.mark.parametrize("name", ["sphere", "disk", "torus", "genus2", "knight"])
@pytest.mark.parametrize("n", [1, 2])
def test_face_smoothest_field_scales(name, n):
    a = base(name)
    _, la = Fc.smoothest_field(a, n, weights="uniform", k=3, return_all=True)
    fa, l0 = Fc.smoothest_field(a, n, weights="uniform")
    simple = la[1] - la[0] > 1e-3 * max(la[1], 1e-300)
    ia = Fc.singularity_index(a, fa, n)
    for s in SCALES:
        m = scaled(name, s)
        fs, ls = Fc.smoothest_field(m, n, weights="uniform")
        assert abs(ls * s ** 2 - l0) <= 1e-9 * max(abs(la).max(), 1.0 / a.face_areas.sum()), s
        if simple:
            za, zs = Fc.to_power(a, fa, n), Fc.to_power(m, fs, n)
            ph = np.vdot(za, zs)
            assert_close(zs, ph / abs(ph) * za, 1e-6, f"smoothest field s={s:g}")
            assert np.array_equal(Fc.singularity_index(m, fs, n), ia)


@pytest.mark.parametrize("name", ["sphere", "disk", "torus", "genus2", "knight"])
def test_vertex_smoothest_field_scales(name):
    a = base(name)
    X, w = Vx.smoothest_field(a, 1, k=3, return_all=True)
    for s in SCALES:
        m = scaled(name, s)
        Xs, ws = Vx.smoothest_field(m, 1, k=3, return_all=True)
        assert_close(ws * s ** 2, w, 1e-9, f"vertex eigenvalues s={s:g}",
                     scale=max(abs(w).max(), 1.0 / a.face_areas.sum()))
        if w[1] - w[0] > 1e-3 * w[1]:
            # normalized to ∫|u|² = area: the field scales as s⁰; phase fixed at vertex 0
            assert_close(Xs[:, 0], X[:, 0], 1e-6, f"vertex smoothest s={s:g}")
            assert np.array_equal(Vx.singularity_index(m, Xs[:, 0], 1),
                                  Vx.singularity_index(a, X[:, 0], 1))


# ---------------------------------------------------------------------------------------------
# decompositions and designs, data scaled consistently
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ALL)
def test_face_hodge_decomposition_scales(name):
    """A fixed world field u: parts unchanged (s⁰), potentials f, g scale as s¹."""
    a = base(name)
    rng = np.random.default_rng(1)
    u = Fc.tangent_projection(a, rng.standard_normal((a.n_faces, 3)))
    bcs = [None] if a.n_boundary_loops == 0 else ["tangential", "normal"]
    for bc in bcs:
        h = Fc.hodge_decomposition(a, u, boundary=bc)
        for s in SCALES:
            hs = Fc.hodge_decomposition(scaled(name, s), u, boundary=bc)
            for part in ("gradient", "rotated_gradient", "harmonic"):
                assert_close(getattr(hs, part), getattr(h, part), 1e-9,
                             f"{bc} {part} s={s:g}", scale=np.abs(u).max())
            assert_close(hs.f / s, h.f, 1e-9, f"{bc} f s={s:g}")
            assert_close(hs.g / s, h.g, 1e-9, f"{bc} g s={s:g}")


@pytest.mark.parametrize("name", ALL)
def test_edge_hodge_decomposition_scales(name):
    """1-form of a fixed field: c, and each part, scale as s¹."""
    a = base(name)
    c = np.random.default_rng(2).standard_normal(a.n_edges) * np.asarray(a.edge_lengths)
    bcs = ["tangential"] if a.n_boundary_loops == 0 else ["tangential", "normal"]
    kind = _circ_or_bary(a)
    for bc in bcs:
        h = E.hodge_decomposition(a, c, bc, kind)
        for s in SCALES:
            hs = E.hodge_decomposition(scaled(name, s), s * c, bc, kind)
            for part in ("exact", "coexact", "harmonic"):
                assert_close(getattr(hs, part) / s, getattr(h, part), 1e-9,
                             f"{bc} {part} s={s:g}", scale=np.abs(c).max())


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("bc", ["tangential", "normal", "angle", "free"])
def test_edge_design_scales(name, bc):
    """Fisher et al. 2007 design with vector constraints: s (pointwise δc, 1/length) × s⁻¹,
    r (integrated curl, length) × s, constraint values (field × length) × s through
    ``vector_constraints``, weights (energy 1/area × value²) × s⁻²; then c × s."""
    a = base(name)
    if bc != "tangential" and a.n_boundary_loops == 0:
        pytest.skip("boundary conditions need a boundary")
    rng = np.random.default_rng(11)
    sa = rng.standard_normal(a.n_vertices)
    ra = rng.standard_normal(a.n_faces) * np.asarray(a.face_areas)
    faces = spread_faces(a, 3, seed=2)
    U = rng.standard_normal((3, 3))
    kind = _circ_or_bary(a)
    kw = dict(boundary=bc, kind=kind)
    if bc == "angle":
        kw["beta"] = 0.3
    c = E.design(a, sa, ra, E.vector_constraints(a, faces, U), **kw).c
    for s in SCALES:
        m = scaled(name, s)
        cons = E.vector_constraints(m, faces, U, weight=s ** -2)
        cs = E.design(m, sa / s, ra * s, cons, **kw).c
        assert_close(cs / s, c, 1e-9, f"{bc} design s={s:g}")


@pytest.mark.parametrize("name", ["disk", "annulus"])
def test_edge_design_default_weight_is_unit_bound(name):
    """Documented: the constraint weight is relative to an energy in 1/area × value², so the
    default ``weight=1`` means a different balance in other units. With two conflicting
    constraints on the same face the compromise moves with the unit (asserted); with the
    weight scaled by s⁻² it does not (test_edge_design_scales)."""
    a = base(name)
    faces = np.array([3, 3])
    U = np.array([[1.0, 0.2, 0.0], [-0.3, 1.0, 0.1]])
    c = E.design(a, None, None, E.vector_constraints(a, faces, U), kind="barycentric").c
    m = scaled(name, 1e3)
    cs = E.design(m, None, None, E.vector_constraints(m, faces, U), kind="barycentric").c
    assert np.abs(cs / 1e3 - c).max() > 1e-6 * np.abs(c).max()


def _vertex_singularities(a, n):
    chi = a.euler_characteristic
    ks = [int(np.sign(chi))] * abs(n * chi) if a.n_boundary_loops == 0 and chi else [1, -1]
    faces = spread_faces(a, len(ks), seed=3)
    return {int(f): Fraction(k, n) for f, k in zip(faces, ks)}


def _stroke(a):
    t = int(np.argmax(np.linalg.norm(np.asarray(a.V) - a.V[0], axis=1)))
    path = Vx.vertex_path(a, 0, t)
    return [np.array(path[: max(3, len(path) // 2)])]


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n", [1, 4])
def test_vertex_design_singularities_scale(name, n):
    """Trivial-connection design: dimensionless data; field (normalized to ∫|u|² = area, so
    s⁰), adjustment ξ and singularity set unchanged."""
    a = base(name)
    sing = _vertex_singularities(a, n)
    try:
        u = Vx.design(a, n, singularities=sing)
    except Vx.UnrepresentableSingularityError:
        for s in SCALES:
            with pytest.raises(Vx.UnrepresentableSingularityError):
                Vx.design(scaled(name, s), n, singularities=sing)
        return
    xi = Vx.trivial_connection(a, sing, n).xi
    idx = Vx.singularity_index(a, u, n)
    for s in SCALES:
        m = scaled(name, s)
        us = Vx.design(m, n, singularities=sing)
        assert_close(us, u, 1e-9, f"design s={s:g}")
        assert_close(Vx.trivial_connection(m, sing, n).xi, xi, 1e-9, f"xi s={s:g}", scale=np.pi)
        assert np.array_equal(Vx.singularity_index(m, us, n), idx)


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n", [1, 4])
def test_vertex_design_strokes_scale(name, n):
    """Stroke design with ``stroke_weight`` (1/length) scaled as s⁻¹: the field is s⁰. The
    solve used a regularizer ``1e-12 · M`` (M in area units), which is not negligible at
    s = 1e6."""
    a = base(name)
    strokes = _stroke(a)
    u = Vx.design(a, n, strokes, stroke_weight=100.0)
    err = Vx.stroke_alignment_error(a, u, n, strokes)
    for s in SCALES:
        m = scaled(name, s)
        us = Vx.design(m, n, strokes, stroke_weight=100.0 / s)
        assert_close(us, u, 1e-9, f"stroke design s={s:g}")
        assert_close(Vx.stroke_alignment_error(m, us, n, strokes), err, 1e-9,
                     f"alignment s={s:g}", scale=np.pi)


@pytest.mark.parametrize("name", ["sphere", "disk", "torus", "genus2", "annulus"])
@pytest.mark.parametrize("n", [1, 4])
def test_face_trivial_connection_scales(name, n):
    a = base(name)
    chi = a.euler_characteristic
    ks = [int(np.sign(chi))] * abs(n * chi) if a.n_boundary_loops == 0 and chi else [1, -1]
    sing = {v: Fraction(k, n) for v, k in zip(spread_vertices(a, len(ks)), ks)}
    for norm in ("l2", "circumcentric"):
        try:
            t = Fc.trivial_connection_solve(a, sing, n, norm=norm, check=False)
        except Fc.FaceConnectionError:  # "circumcentric" needs a Delaunay mesh: refused at every scale
            for s in SCALES:
                with pytest.raises(Fc.FaceConnectionError):
                    Fc.trivial_connection_solve(scaled(name, s), sing, n, norm=norm)
            continue
        for s in SCALES:
            ts = Fc.trivial_connection_solve(scaled(name, s), sing, n, norm=norm, check=False)
            assert_close(ts.adjustment, t.adjustment, 1e-9, f"{norm} φ s={s:g}", scale=np.pi)
            assert_close(ts.field, t.field, 1e-8, f"{norm} field s={s:g}", scale=1.0)


# ---------------------------------------------------------------------------------------------
# validation: degenerate faces at every scale
# ---------------------------------------------------------------------------------------------

def _disk_with_collinear_face():
    """flat_disk(3) with the interior corner 2 of face 0 moved onto the segment between
    corners 0 and 1: face 0 has zero area (collinear corners), all else is valid."""
    m = families.flat_disk(3)
    V, F = np.array(m.V), np.asarray(m.F)
    assert not m.is_boundary_vertex[F[0, 2]]
    V[F[0, 2]] = 0.5 * (V[F[0, 0]] + V[F[0, 1]])
    return V, F


@pytest.mark.parametrize("s", [1e-6, 1e-3, 1.0, 1e3, 1e6])
def test_zero_area_face_rejected_at_every_scale(s):
    V, F = _disk_with_collinear_face()
    with pytest.raises(ZeroAreaFaceError) as info:
        TriMesh(s * V, F)
    assert info.value.indices.tolist() == [0]
    assert "faces 0" in str(info.value)
    # a needle well above rounding level (height 1e-6 of its length) is valid at every scale
    V2 = V.copy()
    d = V[F[0, 1]] - V[F[0, 0]]
    V2[F[0, 2]] += 1e-6 * np.array([-d[1], d[0], 0.0])
    m = TriMesh(s * V2, F)
    assert m.face_areas.min() > 0


@pytest.mark.parametrize("s", [1e-6, 1.0, 1e6])
def test_zero_area_intrinsic_rejected_at_every_scale(s):
    F = np.array([[0, 1, 2], [0, 2, 3]])
    m = TriMesh(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.]]), F)
    ell = np.array(m.edge_lengths) * s
    TriMesh.from_lengths(F, ell)  # valid at every scale
    e = np.asarray(m.edges)
    # make face 0 flat: |02| = |01| + |12|
    k = int(np.flatnonzero((e[:, 0] == 0) & (e[:, 1] == 2))[0])
    i01 = int(np.flatnonzero((e[:, 0] == 0) & (e[:, 1] == 1))[0])
    i12 = int(np.flatnonzero((e[:, 0] == 1) & (e[:, 1] == 2))[0])
    bad = ell.copy()
    bad[k] = bad[i01] + bad[i12]
    with pytest.raises(TriangleInequalityError):
        TriMesh.from_lengths(F, bad)


@pytest.mark.parametrize("name", ALL)
def test_valid_meshes_accepted_at_every_scale(name):
    a = base(name)
    for s in SCALES:
        m = scaled(name, s)
        assert (m.n_vertices, m.n_edges, m.n_faces) == (a.n_vertices, a.n_edges, a.n_faces)
        assert m.euler_characteristic == a.euler_characteristic
        assert np.array_equal(np.asarray(m.edges), np.asarray(a.edges))
        assert_close(m.angle_defects, a.angle_defects, MACHINE, f"defects s={s:g}",
                     scale=2 * np.pi)


# ---------------------------------------------------------------------------------------------
# rigid motions
# ---------------------------------------------------------------------------------------------

INTRINSIC = [op for op in OPERATORS if op[0] not in ("hat gradients", "cr gradients", "G",
                                                     "G_cr", "JG", "J")]
# J acts on world vectors on both sides (3 nF × 3 nF): R-conjugated, checked below


@pytest.mark.parametrize("name", ALL)
def test_rigid_motion_intrinsic(name):
    a = base(name)
    m, R, t = moved(name)
    tol = motion_rtol(name)
    for op in INTRINSIC:
        want = dense(op[1](a))
        assert_close(op[1](m), want, tol, f"{op[0]} (rigid motion)",
                     scale=max(np.abs(want).max(initial=0.0), _floor(op)))
    # the face frames move with the mesh: frame coordinates of moved fields are unchanged
    assert_close(np.asarray(m.face_frames), np.einsum("fkc,cd->fkd", a.face_frames, R), tol,
                 "face frames", scale=1.0)
    assert_close(np.asarray(m.vertex_frames), np.einsum("vkc,cd->vkd", a.vertex_frames, R),
                 tol, "vertex frames", scale=1.0)


@pytest.mark.parametrize("name", ALL)
def test_rigid_motion_world_vectors(name):
    a = base(name)
    m, R, t = moved(name)
    tol = motion_rtol(name)
    for what, fn in [("hat gradients", Fc.hat_gradients), ("cr gradients", Fc.cr_gradients)]:
        assert_close(fn(m), fn(a) @ R, tol, what)
    for what, fn, _ in WORLD_OUT:
        Ga = dense(fn(a)).reshape(a.n_faces, 3, -1)
        assert_close(dense(fn(m)).reshape(a.n_faces, 3, -1),
                     np.einsum("fcx,cd->fdx", Ga, R), tol, what)
    for what, fn, _ in WORLD_IN:  # D' (u R) = D u for every u
        Da = dense(fn(a)).reshape(-1, a.n_faces, 3)
        assert_close(dense(fn(m)).reshape(-1, a.n_faces, 3),
                     np.einsum("xfc,cd->xfd", Da, R), tol, what)
    # J is block diagonal (one 3 × 3 block per face): J'(u R) = (J u) R, i.e. J'_f = Rᵀ J_f R
    blocks = []
    for mesh in (a, m):
        J = sps.coo_matrix(Fc.rotation_operator(mesh))
        assert (J.row // 3 == J.col // 3).all()
        b = np.zeros((mesh.n_faces, 3, 3))
        np.add.at(b, (J.row // 3, J.row % 3, J.col % 3), J.data)
        blocks.append(b)
    assert_close(blocks[1], np.einsum("ad,fac,ce->fde", R, blocks[0], R), tol, "J")
    assert_close(m.face_normals, a.face_normals @ R, tol, "face normals", scale=1.0)
    assert_close(m.vertex_normals, a.vertex_normals @ R, tol, "vertex normals", scale=1.0)
    # a world field moved with the mesh: the same frame coordinates, decomposition rotated
    u = Fc.tangent_projection(a, np.random.default_rng(4).standard_normal((a.n_faces, 3)))
    um = Fc.tangent_projection(m, u @ R)
    assert_close(Fc.to_complex(m, um), Fc.to_complex(a, u), tol, "frame coordinates")
    bc = None if a.n_boundary_loops == 0 else "tangential"
    h, hm = Fc.hodge_decomposition(a, u, boundary=bc), Fc.hodge_decomposition(m, um, boundary=bc)
    for part in ("gradient", "rotated_gradient", "harmonic"):
        assert_close(getattr(hm, part), getattr(h, part) @ R, 1e3 * tol, part,
                     scale=np.abs(u).max())
    # vertex fields: world images rotate
    z = np.exp(1j * np.random.default_rng(5).uniform(0, 2 * np.pi, a.n_vertices))
    assert_close(Vx.vertex_to_world(m, z), Vx.vertex_to_world(a, z) @ R, tol, "vertex_to_world",
                 scale=1.0)


@pytest.mark.parametrize("name", ["sphere", "torus", "disk", "knight"])
def test_rigid_motion_algorithms(name):
    """Smoothest fields, designs: same frame coordinates and spectra after a rigid motion
    (solves amplify the input rounding by their conditioning: 1e3 × the operator bound)."""
    a = base(name)
    m, R, t = moved(name)
    tol = 1e3 * motion_rtol(name)
    X, w = Vx.smoothest_field(a, 1, k=2, return_all=True)
    Xm, wm = Vx.smoothest_field(m, 1, k=2, return_all=True)
    assert_close(wm, w, tol, "vertex eigenvalues", scale=max(w.max(), 1 / a.face_areas.sum()))
    if w[1] - w[0] > 1e-3 * w[1]:
        assert_close(Xm[:, 0], X[:, 0], tol, "vertex smoothest field")
    lam = Fc.nfield_spectrum(a, 1, 3, weights="uniform")
    assert_close(Fc.nfield_spectrum(m, 1, 3, weights="uniform"), lam, tol, "face spectrum",
                 scale=max(lam.max(), 1 / a.face_areas.sum()))
    strokes = _stroke(a)
    assert_close(Vx.design(m, 1, strokes), Vx.design(a, 1, strokes), tol, "stroke design")
    faces = spread_faces(a, 3, seed=2)
    U = np.random.default_rng(6).standard_normal((3, 3))
    kind = _circ_or_bary(a)
    c = E.design(a, None, None, E.vector_constraints(a, faces, U), kind=kind).c
    cm = E.design(m, None, None, E.vector_constraints(m, faces, U @ R), kind=kind).c
    assert_close(cm, c, tol, "edge design")


@pytest.mark.parametrize("name, n", [("sphere", 4), ("knight", 4), ("torus", 1), ("disk", 1)])
def test_vertex_design_oriented_scales(name, n):
    """Oriented singularities (index, angle): the rigid discs of the orientation gauge have a
    radius of 0.4 × the centroid distance (a length: scale-covariant); field and measured
    orientations unchanged, or the same UnrepresentableSingularityError at every scale."""
    a = base(name)
    sing = _vertex_singularities(a, n)
    sing = {f: ((q, 0.3 + 0.2 * i) if i < 2 and not (q == 1 and n == 1) else q)
            for i, (f, q) in enumerate(sing.items())}
    faces = np.array(sorted(f for f, x in sing.items() if isinstance(x, tuple)))
    assert len(faces)
    ks = [sing[f][0] for f in faces]
    try:
        u = Vx.design(a, n, singularities=sing)
    except Vx.UnrepresentableSingularityError as exc:
        for s in SCALES:
            with pytest.raises(Vx.UnrepresentableSingularityError) as info:
                Vx.design(scaled(name, s), n, singularities=sing)
            assert str(info.value) == str(exc)
        return
    ori = Vx.singularity_orientation(a, u, n, faces, ks)
    for s in SCALES:
        m = scaled(name, s)
        us = Vx.design(m, n, singularities=sing)
        assert_close(us, u, 1e-9, f"oriented design s={s:g}")
        assert_close(Vx.singularity_orientation(m, us, n, faces, ks), ori, 1e-9,
                     f"orientation s={s:g}", scale=np.pi)


@pytest.mark.parametrize("name", ["sphere", "torus", "disk"])
def test_vertex_eigen_design_scales(name):
    """Soft eigen design: w_s (length², default 10 × mean face area: scales by itself) and
    w_d (length, scaled here as s¹); λ scales as s⁻², the field (∫|u|² = area) as s⁰."""
    a = base(name)
    strokes = _stroke(a)
    info = {}
    u = Vx.eigen_design(a, 1, strokes, info=info)
    sing = _vertex_singularities(a, 1)
    if a.n_boundary_loops == 0 and a.euler_characteristic != 0:
        sing = dict(list(sing.items())[:2])
    us_ = Vx.eigen_design(a, 1, (), sing)
    for s in SCALES:
        m = scaled(name, s)
        inf = {}
        us = Vx.eigen_design(m, 1, strokes, stroke_weight=s, info=inf)
        assert abs(inf["lambda"] * s ** 2 - info["lambda"]) <= 1e-9 * max(
            abs(info["lambda"]), 1 / a.face_areas.sum()), s
        assert_close(us, u, 1e-7, f"eigen design strokes s={s:g}")
        ws = Vx.eigen_design(m, 1, (), sing)
        if name == "disk":  # flat: λ = 0 parallel fields, the phase is the eigensolver's
            ph = np.vdot(us_, ws)     # (documented in eigen_design, commit d91b0e4)
            ws = ws * np.conj(ph) / abs(ph)
        assert_close(ws, us_, 1e-7, f"eigen design singularities s={s:g}")


@pytest.mark.parametrize("name", ["sphere", "knight"])
def test_tangency_check_after_rigid_motion(name):
    """``check_face_field`` tolerance is relative (1e-9 × max|u|): a tangent field moved with
    the mesh stays accepted (the motion costs ~|t|ε/h_min ≈ 1e-12 of it), at every scale, and a
    field with a normal part of 1e-6 max|u| is rejected at every scale."""
    a = base(name)
    m, R, _ = moved(name)
    u = Fc.tangent_projection(a, np.random.default_rng(8).standard_normal((a.n_faces, 3)))
    Fc.check_face_field(m, u @ R)
    bad = u + 1e-6 * np.abs(u).max() * np.asarray(a.face_normals)
    for s in SCALES:
        ms = scaled(name, s)
        Fc.check_face_field(ms, s * u)
        with pytest.raises(Fc.NonTangentFieldError):
            Fc.check_face_field(ms, s * bad)


@pytest.mark.parametrize("name", ["disk", "annulus", "torus"])
def test_edge_design_resolve_and_singularity_scale(name):
    """Design.resolve (Woodbury; capacitance conditioning test RESOLVE_COND_MAX) with added and
    removed rows, weights scaled by s⁻²: the same field × s, and the same refusals (a removal
    that leaves a null direction; no constraint seeing the harmonic fields) at every scale."""
    a = base(name)
    bc = "tangential"
    kind = _circ_or_bary(a)
    faces = spread_faces(a, 4, seed=5)
    U = np.random.default_rng(12).standard_normal((4, 3))

    def run(m, s):
        C = E.vector_constraints(m, faces[:3], U[:3], weight=s ** -2)
        add = E.vector_constraints(m, faces[3:], U[3:], weight=s ** -2)
        d = E.design(m, None, None, C, bc, kind=kind)
        out = [d.c, d.resolve(add=add), d.resolve(add=add, remove=E.vector_constraints(
            m, faces[:1], U[:1], weight=s ** -2))]
        if a.genus > 0 or a.n_boundary_loops > 1:
            with pytest.raises(E.SingularDesignError):
                E.design(m, np.ones(m.n_vertices), None, None, bc, kind=kind)
            d1 = E.design(m, None, None, E.vector_constraints(m, faces[:1], U[:1],
                                                              weight=s ** -2), bc, kind=kind)
            try:
                d1.resolve(remove=E.vector_constraints(m, faces[:1], U[:1], weight=s ** -2))
                out.append("resolved")
            except E.SingularDesignError:
                out.append("refused")
        return out

    ref = run(a, 1.0)
    for s in SCALES:
        got = run(scaled(name, s), s)
        for i in range(3):
            assert_close(got[i] / s, ref[i], 1e-9, f"resolve {i} s={s:g}")
        assert got[3:] == ref[3:]
    if len(ref) > 3:
        assert ref[3] == "refused"


def test_parallel_kernel_scale_free():
    """Free condition on a flat disk (circumcentric): 2 parallel null fields at every scale."""
    a = families.flat_disk(4)
    for s in [1.0] + SCALES:
        m = TriMesh(s * np.asarray(a.V), a.F)
        M = E.hodge_laplacian_1(m, "circumcentric", "free")
        assert E.parallel_kernel(m, M).shape == (m.n_edges, 2), s


@pytest.mark.parametrize("name", ["sphere", "annulus", "knight"])
def test_intrinsic_meshes_scale(name):
    """``TriMesh.from_lengths`` with lengths × s (its own metric code path, Heron areas and
    planar layouts): the scalar and DEC operators scale by their powers, like the embedded
    twin."""
    a = base(name)
    ell = np.asarray(a.edge_lengths)
    ops = [("cotan L", lambda m: scalar.cotan_laplacian(m), 0),
           ("mass galerkin", lambda m: scalar.mass_matrix(m, "galerkin"), 2),
           ("star0 bary", lambda m: E.star0(m, "barycentric"), 2),
           ("star1", lambda m: E.star1(m), 0),
           ("star2", lambda m: E.star2(m), -2),
           ("mass circumcentric", lambda m: scalar.mass_matrix(m, "circumcentric"), 2),
           ("hodge L1 bary", lambda m: E.hodge_laplacian_1(m, "barycentric"), -2)]
    # (the CR and vertex-based operators read corner positions: not defined on intrinsic
    # meshes, IntrinsicMeshError)
    i1 = TriMesh.from_lengths(a.F, ell)
    for what, fn, p in ops:
        assert_close(fn(i1), fn(a), MACHINE, f"{what}: intrinsic vs embedded")
    for s in SCALES:
        m = TriMesh.from_lengths(a.F, s * ell)
        for what, fn, p in ops:
            assert_close(dense(fn(m)) * s ** (-p), fn(i1), MACHINE, f"{what} intrinsic s={s:g}")


@pytest.mark.parametrize("name", ["sphere", "disk", "knight"])
def test_whitney_and_sampling_scale_and_motion(name):
    """Whitney 1-forms: c × s interpolates to the same world vectors (units of c per length);
    after a rigid motion to the rotated ones. spread_faces picks the same faces."""
    a = base(name)
    m, R, _ = moved(name)
    tol = motion_rtol(name)
    rng = np.random.default_rng(9)
    c = rng.standard_normal(a.n_edges) * np.asarray(a.edge_lengths)
    faces = rng.integers(0, a.n_faces, 20)
    lam = rng.dirichlet(np.ones(3), 20)
    u = E.whitney(a, c, faces, lam)
    picks = spread_faces(a, 5, seed=1)
    assert_close(E.whitney(m, c, faces, lam), u @ R, tol, "Whitney after motion")
    assert spread_faces(m, 5, seed=1) == picks
    for s in SCALES:
        ms = scaled(name, s)
        assert_close(E.whitney(ms, s * c, faces, lam), u, MACHINE, f"Whitney s={s:g}")
        assert spread_faces(ms, 5, seed=1) == picks


@pytest.mark.parametrize("name", ["disk", "torus"])
def test_ranks_and_holonomies_scale_free(name):
    """Dense ranks of the unified bases [∇S, J∇S] (numpy's relative rank tolerance) and the
    face connection's holonomies (radians) at every scale."""
    a = families.flat_disk(3) if name == "disk" else families.torus(1.0, 0.4, 8, 6)
    keys = ("rank", "leftover", "sum_of_dimensions", "overlap")
    want = {b: {k: Fc.unified_bases_leftover_dimension(a, b)[k] for k in keys}
            for b in ("conforming", "nonconforming")}
    hv = Fc.vertex_holonomy(a)
    hc = Fc.cycle_holonomy(a)
    for s in SCALES:
        m = TriMesh(s * np.asarray(a.V), a.F)
        for b in want:
            got = Fc.unified_bases_leftover_dimension(m, b)
            assert {k: got[k] for k in keys} == want[b], (s, b)
        h = Fc.vertex_holonomy(m)  # NaN at boundary vertices (documented)
        assert np.array_equal(np.isnan(h), np.isnan(hv))
        ok = ~np.isnan(hv)
        assert_close(h[ok], hv[ok], MACHINE, f"vertex holonomy s={s:g}", scale=np.pi)
        assert_close(Fc.cycle_holonomy(m), hc, MACHINE, f"cycle holonomy s={s:g}", scale=np.pi)

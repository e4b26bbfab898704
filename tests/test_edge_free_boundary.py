"""The free boundary condition of the design energy (notes Part II §4.4, Fig. 9/10) as
refimpl derives it (refimpl/edge/laplacian.py): boundary dual cells closed by the field's own
Whitney flux. Null spaces measured against the theory stated there, exactness on the flat
disk, and how free differs from tangential, normal and Fisher et al.'s row dropping."""

import numpy as np
import pytest
import scipy.sparse as sps

from refimpl import TriMesh, families
from refimpl import edge as E
from refimpl.edge.laplacian import boundary_flux, integrated_codifferential

from _zoo import jitter  # tests/ is on sys.path


def _kernel_dim(M, rtol=1e-10):
    w = np.linalg.eigvalsh(M.toarray())
    return int((np.abs(w) <= rtol * np.abs(w).max()).sum()), np.sort(np.abs(w))


def _spherical_cap():
    """Upper part (z > 0.3) of the unit icosphere 3: a curved disk."""
    s = families.icosphere(3)
    F = np.asarray(s.F)[np.asarray(s.V)[np.asarray(s.F)].mean(axis=1)[:, 2] > 0.3]
    used = np.unique(F)
    remap = np.full(s.n_vertices, -1)
    remap[used] = np.arange(len(used))
    return TriMesh(np.asarray(s.V)[used], remap[F])


def test_boundary_flux_is_exact_for_constant_fields_and_closes_the_dual_cells():
    m = families.flat_disk(5)
    u = np.array([0.3, -0.7, 0.0])
    c = m.edge_vectors @ u  # de Rham map of a constant field (exact)
    be = E.boundary_edges(m)
    Phi = boundary_flux(m)
    # total outward flux through the boundary polygon, by hand: Σ_e |e| u·n_e (straight
    # edges, n_e outward unit normal, computed here independently of the code)
    a, b = m.V[m.edges[be, 0]], m.V[m.edges[be, 1]]
    t = b - a
    n = np.stack([t[:, 1], -t[:, 0], 0 * t[:, 0]], axis=1)  # |n| = |e|, ⊥ to e in the plane
    n *= np.sign(np.einsum("ki,ki->k", n, 0.5 * (a + b)))[:, None]  # disk centred at 0
    assert (Phi @ c).sum() == pytest.approx(float((n @ u).sum()), abs=1e-14)
    assert np.abs((Phi @ c)[~m.is_boundary_vertex]).max() == 0.0
    # divergence theorem on every circumcentric dual cell: interior + boundary flux = 0
    D, keep = integrated_codifferential(m, "circumcentric", "free")
    assert keep.all()
    assert np.abs(D @ c).max() <= 1e-14 * np.abs(m.edge_vectors).max()
    # the tangential closure misses exactly the boundary flux
    D_t, _ = integrated_codifferential(m, "circumcentric", "tangential")
    assert np.abs((D_t - D) @ c - Phi @ c).max() <= 1e-15


@pytest.mark.parametrize("n_rings", [3, 4, 6, 8])
def test_null_space_free_vs_fisher_on_the_flat_disk(n_rings):
    m = families.flat_disk(n_rings)
    n_bv = int(m.is_boundary_vertex.sum())
    # refimpl's free condition: exactly the two constant fields (parallel fields of the plane)
    k_free, w = _kernel_dim(E.hodge_laplacian_1(m, "circumcentric", "free"))
    assert k_free == 2
    assert w[1] <= 1e-13 * w[-1] and w[2] >= 1e-5 * w[-1]  # a clear gap after the kernel
    for u in ([1.0, 0, 0], [0, 1.0, 0]):
        c = m.edge_vectors @ np.array(u)
        M = E.hodge_laplacian_1(m, "circumcentric", "free")
        assert np.abs(M @ c).max() <= 1e-13 * abs(M).max() * np.abs(c).max()
    # Fisher et al.'s free condition (boundary-vertex rows dropped): gradients of every
    # function harmonic at the interior vertices, n_boundary_vertices - 1 of them
    k_fisher, _ = _kernel_dim(E.hodge_laplacian_1(m, "circumcentric", "fisher_free"))
    assert k_fisher == n_bv - 1
    # tangential and normal have no kernel on the disk (2g + b - 1 = 0)
    for bc in ("tangential",):
        assert _kernel_dim(E.hodge_laplacian_1(m, "circumcentric", bc))[0] == 0
    ok = ~m.is_boundary_edge
    Mn = E.hodge_laplacian_1(m, "circumcentric", "normal")[ok][:, ok]
    assert _kernel_dim(Mn)[0] == 0


def test_free_null_space_on_curved_and_barycentric_cases():
    cap = _spherical_cap()
    assert int(np.asarray(cap.component_boundary_loops).sum()) == 1
    for kind in ("circumcentric", "barycentric"):
        k, _ = _kernel_dim(E.hodge_laplacian_1(cap, kind, "free"))
        assert k == 0  # a curved disk has no parallel field
        assert E.parallel_kernel(cap, E.hodge_laplacian_1(cap, kind, "free")).shape[1] == 0
    disk = families.flat_disk(4)
    # the barycentric dual cells are not closed polygons for the flux of ⋆1: no exact kernel
    assert _kernel_dim(E.hodge_laplacian_1(disk, "barycentric", "free"))[0] == 0
    assert E.parallel_kernel(disk, E.hodge_laplacian_1(disk, "circumcentric", "free")
                             ).shape[1] == 2


@pytest.mark.parametrize("n_rings", [4, 8, 16])
def test_one_vector_constraint_reproduces_the_constant_field_only_with_free(n_rings):
    m = families.flat_disk(n_rings)
    u = np.array([0.6, 0.8, 0.0])
    exact = m.edge_vectors @ u
    f = int(np.argmin(np.linalg.norm(m.V[m.F].mean(axis=1) - [0.3, 0.2, 0.0], axis=1)))
    cons = E.vector_constraints(m, [f], [u])
    free = E.design(m, constraints=cons, boundary="free")
    # exact up to the conditioning of the system (which grows as h -> 0, see the module)
    assert np.abs(free.c - exact).max() <= 1e-10 * np.abs(exact).max()
    be = E.boundary_edges(m)
    Phi = boundary_flux(m)
    flux_exact = np.abs(Phi @ exact).sum()
    circ_exact = np.abs(exact[be]).sum()
    tang = E.design(m, constraints=cons, boundary="tangential")
    norm = E.design(m, constraints=cons, boundary="normal")
    # tangential pushes the boundary flux towards 0, normal kills the boundary circulation;
    # both are then far from the constant field
    assert np.abs(Phi @ tang.c).sum() <= 0.01 * flux_exact
    assert np.abs(norm.c[be]).max() == 0.0
    assert np.abs(Phi @ norm.c).sum() <= 0.01 * flux_exact
    assert np.abs(tang.c[be]).sum() <= 0.01 * circ_exact
    for other in (tang, norm):
        assert np.abs(other.c - exact).max() >= 0.5 * np.abs(exact).max()


def test_free_design_matches_the_stacked_least_squares_and_resolves():
    m = families.flat_disk(6)
    rng = np.random.default_rng(1)
    s = rng.normal(size=m.n_vertices)
    r = rng.normal(size=m.n_faces) * m.face_areas
    cons = E.vector_constraints(m, [5, 40], [[1.0, 0, 0], [0, 1.0, 0]], weight=3.0)
    D = E.design(m, s=s, r=r, constraints=cons, boundary="free")
    # no zero-mean correction with a free boundary (flux and circulation can leave)
    assert np.abs(D.s_hat - s).max() == 0.0 and np.abs(D.r_hat - r).max() == 0.0
    # dense least squares of the stack  [d1/sqrt|t| ; D/sqrt(⋆0) ; sqrt(w) Z] c = [...]
    Dm, _ = integrated_codifferential(m, "circumcentric", "free")
    s0 = E.star0(m).diagonal()
    A = np.vstack([E.d1(m).toarray() / np.sqrt(m.face_areas)[:, None],
                   (sps.diags(1 / np.sqrt(s0)) @ Dm).toarray(),
                   np.sqrt(cons.weights)[:, None] * cons.Z.toarray()])
    b = np.concatenate([r / np.sqrt(m.face_areas), np.sqrt(s0) * s,
                        np.sqrt(cons.weights) * cons.values])
    ref = np.linalg.lstsq(A, b, rcond=None)[0]
    assert np.abs(D.c - ref).max() <= 1e-9 * np.abs(ref).max()
    # a Woodbury re-solve after adding a stroke equals refactoring
    add = E.stroke_constraints(m, E.face_path(m, 0, m.n_faces - 1))
    full = E.design(m, s=s, r=r, constraints=cons + add, boundary="free")
    assert np.abs(D.resolve(add=add) - full.c).max() <= 1e-9 * np.abs(full.c).max()


@pytest.mark.parametrize("bc", ["free", "fisher_free"])
def test_free_conditions_are_not_decomposition_conditions(bc):
    m = families.flat_disk(3)
    with pytest.raises(ValueError, match="design boundary condition"):
        E.hodge_decomposition(m, np.zeros(m.n_edges), boundary=bc)
    with pytest.raises(ValueError, match="design boundary condition"):
        E.harmonic_basis(m, bc)


def _jitter(m, amount, planar=True, seed=0):
    """Move vertices by ``amount`` × mean edge length (uniform, seeded): interior vertices in
    the plane for flat meshes, all vertices in 3D otherwise. Breaks the mesh symmetries."""
    return jitter(m, amount, seed, planar=planar, law="uniform", fixed_boundary=planar)


def _punch(m, centres, radius):
    """Remove every face touching a vertex within ``radius`` of a centre (one hole each)."""
    V, F = np.asarray(m.V), np.asarray(m.F)
    keep = np.ones(len(F), bool)
    for c in centres:
        keep &= ~(np.linalg.norm(V - np.asarray(c), axis=1) < radius)[F].any(axis=1)
    F = F[keep]
    used = np.unique(F)
    remap = np.full(len(V), -1)
    remap[used] = np.arange(len(used))
    return TriMesh(V[used], remap[F])


def _free_null(m, kind, rtol=1e-12):
    """Exact null space of the stacked free operator [d1/√|t|; D/√⋆0] by a dense SVD
    (independent of design()); returns (basis (nE, k), sorted relative singular values)."""
    D, _ = integrated_codifferential(m, kind, "free")
    s0 = np.asarray(E.star0(m, kind).diagonal())
    A = sps.vstack([sps.diags(1 / np.sqrt(m.face_areas)) @ E.d1(m),
                    sps.diags(1 / np.sqrt(s0)) @ D]).toarray()
    _, sv, Vt = np.linalg.svd(A)
    rel = np.zeros(A.shape[1])
    rel[: len(sv)] = sv / sv.max()
    order = np.argsort(rel)
    return Vt[order[rel[order] <= rtol]].T, rel[order]


def _torus_with_holes(n_holes, level=0, jitter=0.1):
    nM, nm = [(16, 8), (24, 12), (32, 16)][level]
    t = families.torus(1.0, 0.4, nM, nm)
    m = _punch(t, [[1.4, 0, 0], [-1.4, 0, 0]][:n_holes], 0.25)
    return _jitter(m, jitter, planar=False) if jitter else m


@pytest.mark.parametrize("family", ["annulus", "torus_1_hole", "torus_2_holes"])
@pytest.mark.parametrize("kind", ["circumcentric", "barycentric"])
def test_free_exact_null_space_is_minus_chi_closed_classes_on_generic_meshes(kind, family):
    """Theory: [d1; D] has nF + nV = nE + χ rows, so dim ker ≥ −χ = 2g + b − 2, with
    equality for rows in general position; flat + circumcentric adds the 2 parallel fields.
    Measured on symmetry-broken (jittered) meshes over 3 levels: exactly that, and the
    non-parallel null fields are closed with independent cohomology classes."""
    if family == "annulus":
        cases = [(_jitter(families.annulus(n_rings=n), 0.15), True) for n in (3, 4, 5)]
    else:
        h = 1 if family == "torus_1_hole" else 2
        cases = [(_torus_with_holes(h, lev), False) for lev in (0, 1, 2)]
    for m, flat in cases:
        chi = m.n_vertices - m.n_edges + m.n_faces
        N, rel = _free_null(m, kind)
        n_par = 2 if (flat and kind == "circumcentric") else 0
        assert N.shape[1] == -chi + n_par, (m.n_edges, chi, rel[:4])
        assert rel[N.shape[1]] >= 1e-7  # a clear gap (measured ≥ 6.8e-6) after the kernel
        if N.shape[1]:
            assert np.abs(E.d1(m) @ N).max() <= 1e-12 * np.abs(N).max()  # closed
        P = np.linalg.qr(m.edge_vectors)[0]
        N = N - P @ (P.T @ N)  # drop the parallel (exact) part
        if N.shape[1] - n_par > 0:
            H = E.harmonic_basis(m, "tangential", kind="barycentric", orthonormal=False)
            coef = np.column_stack([np.linalg.lstsq(H, E.hodge_decomposition(
                m, v, "tangential", kind="barycentric").harmonic, rcond=None)[0] for v in N.T])
            sv = np.linalg.svd(coef, compute_uv=False)
            assert (sv > 1e-6 * sv.max()).sum() == -chi  # injective into H¹ (dim 2g + b − 1)


def test_free_symmetric_annulus_has_symmetry_forced_null_vectors():
    """The generated annulus (hexagonal lattice, mirror-symmetric) has 1 extra exact null
    vector with the barycentric stars (closed, 43 % harmonic part) at every level, and
    jittering the interior vertices by 0.15 h removes it: it is forced by the symmetry, not
    by the discretization."""
    for n in (3, 4, 5):
        m = families.annulus(n_rings=n)
        N, _ = _free_null(m, "barycentric")
        assert N.shape[1] == 1
        assert np.abs(E.d1(m) @ N).max() <= 1e-12 * np.abs(N).max()
        assert _free_null(_jitter(m, 0.15), "barycentric")[0].shape[1] == 0


def _known_solution_design(m, kind, n_faces=2):
    """A field c* with zero residual: s = D c*/⋆0, r = d1 c*, edge constraints = c* on the
    edges of ``n_faces`` faces. c* is then the exact minimizer, unique iff K is definite."""
    cstar = E.de_rham(m, lambda X: np.stack([np.sin(2 * X[:, 1]) + X[:, 2],
                                            np.cos(X[:, 0]) * X[:, 2] + 0.5,
                                            X[:, 0] * X[:, 1]], axis=1))
    D, _ = integrated_codifferential(m, kind, "free")
    s = (D @ cstar) / np.asarray(E.star0(m, kind).diagonal())
    r = E.d1(m) @ cstar
    fe = np.asarray(m.face_edges)[np.linspace(0, m.n_faces - 1, n_faces).astype(int)].ravel()
    return cstar, s, r, E.edge_constraints(m, fe, cstar[fe])


@pytest.mark.parametrize("kind", ["circumcentric", "barycentric"])
def test_free_design_reproduces_a_known_discrete_solution_on_non_disks(kind):
    """Annulus (symmetric and jittered), torus with one and two holes: the designed field
    equals c* to rounding, measured as ≤ 0.1 ε κ(K) (κ from a dense eigensolve)."""
    meshes = [families.annulus(n_rings=4), _jitter(families.annulus(n_rings=4), 0.15),
              _torus_with_holes(1, 1), _torus_with_holes(2, 1), _torus_with_holes(1, 1, 0)]
    for m in meshes:
        cstar, s, r, cons = _known_solution_design(m, kind)
        out = E.design(m, s=s, r=r, constraints=cons, boundary="free", kind=kind)
        K = (E.hodge_laplacian_1(m, kind, "free") + cons.Z.T @ cons.Z).toarray()
        w = np.linalg.eigvalsh(K)
        kappa = w[-1] / w[0]
        assert kappa < 1e8
        err = np.abs(out.c - cstar).max() / np.abs(cstar).max()
        assert err <= 0.1 * np.finfo(float).eps * kappa, (m.n_edges, err, kappa)
        # nothing is projected away: no zero-mean correction on components with boundary
        assert np.abs(out.s_hat - s).max() == 0.0


def test_one_vector_constraint_reproduces_the_constant_field_on_the_annulus():
    """Flat annulus, circumcentric: the 2 parallel fields are the only exact nulls, one
    vector constraint determines them, and the constant field is designed to rounding
    (relative to κ(K)) at every level."""
    u = np.array([0.6, 0.8, 0.0])
    for n in (3, 4, 5, 6):
        m = _jitter(families.annulus(n_rings=n), 0.15)
        cons = E.vector_constraints(m, [5], [u])
        out = E.design(m, constraints=cons, boundary="free")
        exact = m.edge_vectors @ u
        w = np.linalg.eigvalsh((E.hodge_laplacian_1(m, "circumcentric", "free")
                                + cons.Z.T @ cons.Z).toarray())
        err = np.abs(out.c - exact).max() / np.abs(exact).max()
        assert err <= np.finfo(float).eps * w[-1] / w[0], (n, err, w[-1] / w[0])


def test_under_constrained_free_design_raises_the_typed_error():
    from refimpl.edge.errors import FreeNullSpaceError, SingularDesignError

    # annulus, circumcentric: one edge constraint sees one of the two parallel fields
    m = _jitter(families.annulus(n_rings=4), 0.15)
    with pytest.raises(FreeNullSpaceError, match="1 direction") as info:
        E.design(m, constraints=E.edge_constraints(m, [0], [0.1]), boundary="free")
    N = info.value.null_vectors
    assert N.shape == (m.n_edges, 1)
    P = np.linalg.qr(m.edge_vectors[:, :2])[0]
    assert np.linalg.norm(P.T @ N[:, 0]) == pytest.approx(1.0, abs=1e-9)  # a parallel field
    assert abs(N[0, 0]) <= 1e-9  # orthogonal to the constrained edge
    assert issubclass(FreeNullSpaceError, SingularDesignError)
    # torus with one hole, no constraints: −χ = 1 closed null field with a harmonic part
    t = _torus_with_holes(1, 0)
    cstar, s, r, _ = _known_solution_design(t, "barycentric")
    with pytest.raises(FreeNullSpaceError, match="at least 1") as info:
        E.design(t, s=s, r=r, boundary="free", kind="barycentric")
    N = info.value.null_vectors
    assert N.shape == (t.n_edges, 1)
    assert np.abs(E.d1(t) @ N).max() <= 1e-10 * np.abs(N).max()
    ref, _ = _free_null(t, "barycentric")
    assert abs(float(ref[:, 0] @ N[:, 0])) == pytest.approx(1.0, abs=1e-8)  # same direction
    # the suggested fix (an edge constraint on the reported edge) makes it unique
    e = int(info.value.largest_edges[0])
    fixed = E.design(t, s=s, r=r, constraints=E.edge_constraints(t, [e], [cstar[e]]),
                     boundary="free", kind="barycentric")
    assert np.abs(fixed.c - cstar).max() <= 1e-9 * np.abs(cstar).max()


def test_fisher_free_on_the_annulus_and_free_on_closed_meshes():
    m = families.annulus(n_rings=4)
    # Fisher's row dropping: gradients of interior-harmonic functions (n_bv - 1) plus the
    # closed, non-exact class of the annulus (2g + b - 1 = 1)
    k_fisher, _ = _kernel_dim(E.hodge_laplacian_1(m, "circumcentric", "fisher_free"))
    assert k_fisher == int(m.is_boundary_vertex.sum()) - 1 + E.harmonic_dimension(m)
    # closed meshes: free coincides with tangential
    s = families.icosphere(2)
    cs = E.vector_constraints(s, [3], [[1.0, 0, 0]])
    assert np.abs(E.design(s, constraints=cs, boundary="free").c
                  - E.design(s, constraints=cs).c).max() == 0.0


@pytest.mark.parametrize("backend", ["splu", "cholmod"])
def test_free_uniqueness_test_is_backend_independent(backend, monkeypatch):
    """SuperLU does not detect a singular SPD matrix (it may factor it with tiny pivots), so
    the explicit inverse-iteration test must catch it; CHOLMOD may refuse it outright. Both
    give the same typed error and, when determined, the same field."""
    from refimpl.edge.errors import FreeNullSpaceError
    from refimpl.linalg import has_cholmod

    if backend == "cholmod" and not has_cholmod():
        pytest.skip("scikit-sparse (CHOLMOD) not installed")
    monkeypatch.setenv("REFIMPL_SOLVER", backend)
    t = _torus_with_holes(2, 0)
    cstar, s, r, cons = _known_solution_design(t, "barycentric")
    with pytest.raises(FreeNullSpaceError, match="2 direction") as info:
        E.design(t, s=s, r=r, boundary="free", kind="barycentric")
    assert info.value.null_vectors.shape == (t.n_edges, 2)
    assert (np.abs(info.value.eigenvalues) <= 1e-12).all()
    out = E.design(t, s=s, r=r, constraints=cons, boundary="free", kind="barycentric")
    assert np.abs(out.c - cstar).max() <= 1e-10 * np.abs(cstar).max()


def test_resolve_refuses_a_removal_that_leaves_a_null_direction():
    """Removing rows by Woodbury: a removal that keeps the design unique equals
    refactoring; one that leaves a null direction (all constraints of a free annulus design,
    circumcentric: the parallel fields) raises instead of returning rounding noise."""
    m = _jitter(families.annulus(n_rings=4), 0.15)
    c1 = E.vector_constraints(m, [5], [[1.0, 0, 0]])
    c2 = E.vector_constraints(m, [40], [[0, 1.0, 0]])
    D = E.design(m, constraints=c1 + c2, boundary="free")
    ref = E.design(m, constraints=c1, boundary="free").c
    assert np.abs(D.resolve(remove=c2) - ref).max() <= 1e-9 * np.abs(ref).max()
    with pytest.raises(E.SingularDesignError, match="removed constraints were needed"):
        D.resolve(remove=c1 + c2)
    # the same for the tangential condition on the annulus (one harmonic field)
    T = E.design(m, constraints=c1 + c2, boundary="tangential")
    with pytest.raises(E.SingularDesignError, match="removed constraints were needed"):
        T.resolve(remove=c1 + c2)


def test_weakly_determined_directions_are_told_apart_from_exact_nulls(monkeypatch):
    """The free energy has no gap in the continuum, so λ_min/‖K‖ of a unique design falls
    with h (2.1e-6 on flat_disk(8) with one vector constraint, circumcentric). With the
    threshold raised above it, the same design is refused, and the message says the
    direction is weakly determined, not exactly null; exact nulls (the annulus's parallel
    field seen by no constraint) carry no such note."""
    import importlib

    from refimpl.edge.errors import FreeNullSpaceError

    D = importlib.import_module("refimpl.edge.design")  # the module (refimpl.edge.design is the function)
    m = families.flat_disk(8)
    cons = E.vector_constraints(m, [10], [[1.0, 0.5, 0.0]])
    E.design(m, constraints=cons, boundary="free")  # unique at the shipped threshold
    monkeypatch.setattr(D, "FREE_NULL_RTOL", 1e-4)
    with pytest.raises(FreeNullSpaceError, match="above rounding") as info:
        E.design(m, constraints=cons, boundary="free")
    lam = info.value.eigenvalues
    assert len(lam) >= 1 and (lam > D.FREE_NULL_ROUNDING).all() and (lam <= 1e-4).all()
    monkeypatch.setattr(D, "FREE_NULL_RTOL", 1e-12)
    a = _jitter(families.annulus(n_rings=4), 0.15)
    with pytest.raises(FreeNullSpaceError) as exact:
        E.design(a, constraints=E.edge_constraints(a, [0], [0.1]), boundary="free")
    assert "above rounding" not in str(exact.value)
    assert (np.abs(exact.value.eigenvalues) <= D.FREE_NULL_ROUNDING).all()

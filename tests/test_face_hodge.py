"""Hodge–Helmholtz decomposition with mixed elements, harmonic fields, boundary conditions,
unified bases, de Rham Laplacian, and convergence (notes Part I §4, Eq. 13-15)."""

import numpy as np
import pytest
import scipy.linalg
from scipy.sparse.linalg import LinearOperator, eigsh, splu

from refimpl import TriMesh, families
from refimpl import face

from _zoo import CLOSED_SHARED  # tests/ is on sys.path

CLOSED = [(name, t.genus) for name, t in CLOSED_SHARED.items()]
# (file, load options, genus, boundary loops): harmonic dimension 2g + b - 1 for both choices
BOUNDED = [("circle.obj", {}, 0, 1), ("annulus.obj", {}, 0, 2), ("camelhead.off", {}, 0, 1),
           ("stanford-bunny.obj", {"remove_unreferenced": True}, 0, 5)]


def _tangent(m, seed):
    return face.tangent_projection(m, np.random.default_rng(seed).normal(size=(m.n_faces, 3)))


def _smallest(K, M, k, shift=0.5):
    """k smallest eigenvalues of K x = λ M x (K PSD, M SPD) by shift-invert about −shift,
    with our own symmetric-mode factorization of K + shift M."""
    lu = splu((K + shift * M).tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    op = LinearOperator(K.shape, matvec=lu.solve, dtype=float)
    return np.sort(eigsh(K.tocsc(), k=k, M=M.tocsc(), sigma=-shift, which="LM", OPinv=op,
                         return_eigenvectors=False))


def _fit(h, err):
    return np.polyfit(np.log(h), np.log(err), 1)[0]


@pytest.mark.parametrize("name,genus", CLOSED)
def test_harmonic_dimension_closed_shared_meshes(shared_meshes, name, genus):
    m = TriMesh.from_file(shared_meshes / name)
    assert m.genus == genus and m.n_boundary_loops == 0
    dim, ev = face.measured_harmonic_dimension(m)
    assert dim == 2 * genus
    # a clean numerical gap: the 2g harmonic directions vs round-off
    assert ev[dim] < 1e-15 and (dim == 0 or ev[dim - 1] > 1e-7)
    # Euler count of §4, "Mixed finite elements": 2|F| = (|V|-1) + (|E|-1) + 2g
    assert 2 * m.n_faces == (m.n_vertices - 1) + (m.n_edges - 1) + dim


@pytest.mark.parametrize("name,kw,genus,loops", BOUNDED)
@pytest.mark.parametrize("bc", ["tangential", "normal"])
def test_harmonic_dimension_with_boundary(shared_meshes, name, kw, genus, loops, bc):
    m = TriMesh.from_file(shared_meshes / name, **kw)
    assert (m.genus, m.n_boundary_loops) == (genus, loops)
    dim, ev = face.measured_harmonic_dimension(m, bc)
    assert dim == 2 * genus + loops - 1
    assert ev[dim] < 1e-15 and (dim == 0 or ev[dim - 1] > 1e-7)


def test_harmonic_dimension_generated_families():
    cases = [(families.icosphere(3), 0), (families.delaunay_sphere(400, seed=1), 0),
             (families.torus(1.0, 0.35, 40, 16), 2), (families.genus2(0.12), 4)]
    for m, expect in cases:
        assert face.measured_harmonic_dimension(m)[0] == expect == 2 * m.genus
    for m, expect in ((families.flat_disk(8), 0), (families.annulus(0.5, 1.0, 6), 1)):
        for bc in face.BOUNDARY_CONDITIONS:
            assert face.measured_harmonic_dimension(m, bc)[0] == expect


def test_decomposition_orthogonal_and_exact_on_closed_mesh(shared_meshes):
    m = TriMesh.from_file(shared_meshes / "eight.off")
    u = _tangent(m, 11)
    d = face.hodge_decomposition(m, u)
    for part in (d.gradient, d.rotated_gradient, d.harmonic):
        assert part.shape == (m.n_faces, 3)
    assert d.f.shape == (m.n_vertices,) and d.g.shape == (m.n_edges,)
    uu = face.inner_product(m, u, u)
    np.testing.assert_allclose(d.gradient + d.rotated_gradient + d.harmonic, u, atol=1e-14 * np.abs(u).max())
    for a, b in ((d.gradient, d.rotated_gradient), (d.gradient, d.harmonic), (d.rotated_gradient, d.harmonic)):
        assert abs(face.inner_product(m, a, b)) <= 1e-12 * uu
    # the parts are what their potentials say, and the potentials solve Eq. 13 / 14
    np.testing.assert_allclose(d.gradient, face.gradient(m, d.f), atol=1e-15 * np.abs(u).max() * 10)
    np.testing.assert_allclose(d.rotated_gradient, np.cross(m.face_normals, face.cr_gradient(m, d.g)),
                               atol=1e-14 * np.abs(u).max())
    L, Le = face.divergence_vertex(m) @ face.gradient_operator(m), face.cr_laplacian(m)
    rhs13 = -(face.divergence_vertex(m) @ u.ravel())
    assert np.abs(-L @ d.f - rhs13).max() <= 1e-10 * np.abs(rhs13).max()
    rhs14 = -(face.curl_edge(m) @ u.ravel())
    assert np.abs(Le @ d.g - rhs14).max() <= 1e-10 * np.abs(rhs14).max()
    # harmonic part: vertex-divergence-free and edge-curl-free; zero-mean potentials
    s = np.abs(face.divergence_vertex(m) @ u.ravel()).max()
    assert np.abs(face.divergence_vertex(m) @ d.harmonic.ravel()).max() <= 1e-11 * s
    assert np.abs(face.curl_edge(m) @ d.harmonic.ravel()).max() <= 1e-11 * s
    assert abs(m.barycentric_areas @ d.f) <= 1e-12 * np.abs(d.f).max() * m.face_areas.sum()
    assert abs(face.edge_areas(m) @ d.g) <= 1e-12 * np.abs(d.g).max() * m.face_areas.sum()
    # idempotent: decomposing a pure part returns it
    d2 = face.hodge_decomposition(m, d.rotated_gradient)
    assert face.norm(m, d2.rotated_gradient - d.rotated_gradient) <= 1e-10 * np.sqrt(uu)
    assert face.norm(m, d2.gradient) + face.norm(m, d2.harmonic) <= 1e-10 * np.sqrt(uu)


@pytest.mark.parametrize("bc", ["tangential", "normal"])
def test_boundary_conditions_annulus(shared_meshes, bc):
    m = TriMesh.from_file(shared_meshes / "annulus.obj")
    u = _tangent(m, 5)
    d = face.hodge_decomposition(m, u, boundary=bc)
    assert d.boundary == bc
    uu = face.inner_product(m, u, u)
    for a, b in ((d.gradient, d.rotated_gradient), (d.gradient, d.harmonic), (d.rotated_gradient, d.harmonic)):
        assert abs(face.inner_product(m, a, b)) <= 1e-12 * uu
    hv = d.harmonic.ravel()
    s = np.abs(face.divergence_vertex(m) @ u.ravel()).max()
    divh, curlh = face.divergence_vertex(m) @ hv, face.curl_edge(m) @ hv
    bv, be = m.is_boundary_vertex, m.is_boundary_edge
    if bc == "tangential":  # g = 0 on boundary edges; h weakly tangent: div_v h = 0 everywhere
        assert np.abs(d.g[be]).max() == 0.0
        assert np.abs(divh).max() <= 1e-11 * s and np.abs(curlh[~be]).max() <= 1e-11 * s
        assert np.abs(curlh[be]).max() > 1e-3 * s
    else:  # f = 0 on boundary vertices; h weakly normal: curl_e h = 0 everywhere
        assert np.abs(d.f[bv]).max() == 0.0
        assert np.abs(curlh).max() <= 1e-11 * s and np.abs(divh[~bv]).max() <= 1e-11 * s
        assert np.abs(divh[bv]).max() > 1e-3 * s
    # the one harmonic field of the annulus: on this flat annulus centred at its hole, the
    # tangential one is close to the circulation (−y, x)/r² and the normal one to x/r²
    H = face.harmonic_basis(m, bc)
    assert H.shape == (1, m.n_faces, 3)
    c = m.V[m.F].mean(axis=1) - m.V.mean(axis=0)
    r2 = (c[:, :2] ** 2).sum(axis=1)
    ref = np.stack([-c[:, 1], c[:, 0], 0 * r2], 1) if bc == "tangential" else np.stack([c[:, 0], c[:, 1], 0 * r2], 1)
    ref = ref / r2[:, None]
    cos = abs(face.inner_product(m, H[0], ref)) / face.norm(m, ref)
    assert cos > 0.99


def test_harmonic_basis_orthonormal_and_harmonic(shared_meshes):
    m = TriMesh.from_file(shared_meshes / "fertility.off")
    H = face.harmonic_basis(m)
    assert H.shape == (8, m.n_faces, 3)
    gram = np.einsum("afc,bfc,f->ab", H, H, m.face_areas)
    assert np.abs(gram - np.eye(8)).max() <= 1e-12
    assert np.abs(np.einsum("afc,fc->af", H, m.face_normals)).max() <= 1e-12 * np.abs(H).max()
    flat = H.reshape(8, -1).T
    s = np.abs(face.divergence_vertex(m)).max() * np.abs(H).max()
    assert np.abs(face.divergence_vertex(m) @ flat).max() <= 1e-11 * s
    assert np.abs(face.curl_edge(m) @ flat).max() <= 1e-11 * s
    # the harmonic part of any field lies in the span of the basis
    u = _tangent(m, 2)
    h = face.hodge_decomposition(m, u).harmonic
    coeff = np.einsum("afc,fc,f->a", H, h, m.face_areas)
    assert face.norm(m, h - np.einsum("a,afc->fc", coeff, H)) <= 1e-10 * face.norm(m, h)


def test_unified_bases_counterexample():
    m = families.torus(1.0, 0.4, 12, 6)
    nV, nE, nF = m.n_vertices, m.n_edges, m.n_faces
    conf = face.unified_bases_leftover_dimension(m, "conforming")
    assert conf["leftover"] == 2 * (nF - nV + 1) and conf["overlap"] == 0  # §4, "unified bases"
    assert conf["leftover"] > 2 * m.genus
    nc = face.unified_bases_leftover_dimension(m, "nonconforming")
    # CR for both: 2(|E|-1) > 2|F| directions, so the two spaces overlap in 2(|E|-1) - 2|F|
    assert nc["leftover"] == 0 and nc["overlap"] == 2 * (nE - 1) - 2 * nF
    mixed = face.unified_bases_leftover_dimension(m, "mixed")
    assert mixed["leftover"] == 2 and mixed["overlap"] == 0


def test_de_rham_laplacian_kernel_is_harmonic_space():
    m = families.torus(1.0, 0.4, 20, 10)
    L = face.de_rham_laplacian(m)
    M = face.frame_mass(m)
    assert abs(L - L.T).max() <= 1e-14 * abs(L).max()
    w = _smallest(L, M, 6)
    assert w[0] >= -1e-10 and np.sum(np.abs(w) < 1e-9) == 2 and w[2] > 1e-2
    H = face.harmonic_basis(m)
    C = np.stack([face.to_frame(m, h).ravel() for h in H], 1)
    assert np.abs(L @ C).max() <= 1e-10 * abs(L).max() * np.abs(C).max()
    # Eq. 15 on a field: Σ div²/a_i + Σ curl²/a_ij (the Galerkin divergence of errata E1b)
    u = _tangent(m, 9)
    dv = face.divergence_vertex(m) @ u.ravel()
    ce = face.curl_edge(m) @ u.ravel()
    expect = np.sum(dv ** 2 / m.barycentric_areas) + np.sum(ce ** 2 / face.edge_areas(m))
    assert face.de_rham_energy(m, u) == pytest.approx(expect, rel=1e-12)


def test_de_rham_laplacian_kernel_with_boundary():
    m = families.annulus(0.5, 1.0, 4)
    for bc in face.BOUNDARY_CONDITIONS:
        w = _smallest(face.de_rham_laplacian(m, bc), face.frame_mass(m), 4)
        assert np.sum(np.abs(w) < 1e-9) == 1 and w[1] > 1e-2, bc


# ---- convergence ---------------------------------------------------------------------------

def _project(m, w):
    n = m.face_normals
    return w - np.einsum("fi,fi->f", w, n)[:, None] * n


def test_sphere_decomposition_converges_first_order():
    """u = ∇z + J∇(xy) on the unit sphere; both parts recovered in L2 at rate 1 (theory: the
    piecewise-constant best approximation is O(h)); the harmonic part is zero."""
    hs, eg, er, eh = [], [], [], []
    for level in (3, 4, 5, 6):
        m = families.icosphere(level)
        c = m.V[m.F].mean(axis=1)
        c /= np.linalg.norm(c, axis=1)[:, None]

        def tang(v):
            return v - np.einsum("fi,fi->f", v, c)[:, None] * c

        grad = _project(m, tang(np.tile([0.0, 0.0, 1.0], (m.n_faces, 1))))
        rot = _project(m, np.cross(c, tang(np.stack([c[:, 1], c[:, 0], 0 * c[:, 0]], 1))))
        d = face.hodge_decomposition(m, grad + rot)
        hs.append(m.mean_edge_length)
        eg.append(face.norm(m, d.gradient - grad) / face.norm(m, grad))
        er.append(face.norm(m, d.rotated_gradient - rot) / face.norm(m, rot))
        eh.append(face.norm(m, d.harmonic) / face.norm(m, grad + rot))
    assert abs(_fit(hs, eg) - 1.0) <= 0.1
    assert abs(_fit(hs, er) - 1.0) <= 0.1
    assert max(eh) <= 1e-12  # genus 0: no harmonic part at any level
    assert eg[-1] < 1e-3


def test_torus_harmonic_part_converges_first_order():
    """On the torus of revolution ∇φ = (−y, x, 0)/ρ² and J∇φ span the harmonic fields; with
    u = ∇z + 0.7 ∇φ − 0.3 J∇φ the recovered harmonic part converges at rate 1."""
    R, r = 1.0, 0.4
    hs, eh = [], []
    for n in (12, 24, 48, 96):
        m = families.torus(R, r, 2 * n, n)
        c = m.V[m.F].mean(axis=1)
        rho2 = c[:, 0] ** 2 + c[:, 1] ** 2
        dphi = np.stack([-c[:, 1], c[:, 0], 0 * rho2], 1) / rho2[:, None]
        ring = np.stack([c[:, 0], c[:, 1], 0 * rho2], 1) * (R / np.sqrt(rho2))[:, None]
        nrm = (c - ring) / np.linalg.norm(c - ring, axis=1)[:, None]
        h_exact = _project(m, 0.7 * dphi - 0.3 * np.cross(nrm, dphi))
        u = _project(m, np.tile([0.0, 0.0, 1.0], (m.n_faces, 1))) + h_exact
        d = face.hodge_decomposition(m, u)
        hs.append(m.mean_edge_length)
        eh.append(face.norm(m, d.harmonic - h_exact) / face.norm(m, h_exact))
    assert abs(_fit(hs, eh) - 1.0) <= 0.1
    assert eh[-1] < 2e-2


def _ritz_sphere(K, M, X, n_wanted=16, shift=0.5, rel_resid=1e-5, max_iterations=40):
    """Lowest Ritz values of K x = λ M x by subspace (inverse) iteration from the block X:
    X <- (K + shift M)^-1 M X, Rayleigh-Ritz after every step. Avoids ARPACK, whose
    BLAS-2 reorthogonalisation is slow on an oversubscribed 2-core machine."""
    lu = splu((K + shift * M).tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    for _ in range(max_iterations):
        X = np.column_stack([lu.solve(np.ascontiguousarray(c)) for c in (M @ X).T])
        w, Q = scipy.linalg.eigh(X.T @ (K @ X), X.T @ (M @ X))
        X = X @ Q
        resid = np.linalg.norm(K @ X - (M @ X) * w, axis=0) / np.linalg.norm(M @ X, axis=0)
        if resid[:n_wanted].max() < rel_resid * w[n_wanted - 1]:
            break
    return w, resid


def test_cr_laplacian_spectrum_sphere_second_order():
    """L_e x = λ M_e x on icospheres: clusters l = 2, 3 (λ = 6, 12; multiplicity 5, 7)
    converge at rate 2; the constant is the only kernel vector."""
    hs, e2, e3 = [], [], []
    for level in (2, 3, 4, 5):
        m = families.icosphere(level)
        p = m.V[m.edges].mean(axis=1)
        p /= np.linalg.norm(p, axis=1)[:, None]
        # start block: all monomials of degree <= 4 (they span l <= 4 on the sphere: 25 functions)
        X = np.column_stack([p[:, 0] ** a * p[:, 1] ** b * p[:, 2] ** c
                             for a in range(5) for b in range(5) for c in range(5) if a + b + c <= 4])
        U, sv, _ = np.linalg.svd(X, full_matrices=False)
        X = U[:, sv > 1e-8 * sv[0]]
        assert X.shape[1] == 25
        w, resid = _ritz_sphere(face.cr_laplacian(m), face.cr_mass_matrix(m), X)
        assert resid[:16].max() < 1e-5 * w[15]  # converged for l <= 3: eigenvalue error ~ resid² / gap ~ 1e-9
        assert abs(w[0]) < 1e-9 and w[1] > 1.5
        hs.append(m.mean_edge_length)
        e2.append(abs(w[4:9].mean() - 6.0) / 6.0)
        e3.append(abs(w[9:16].mean() - 12.0) / 12.0)
    assert abs(_fit(hs, e2) - 2.0) <= 0.1
    assert abs(_fit(hs, e3) - 2.0) <= 0.1


def test_de_rham_energy_is_twice_E_A_errata_E8():
    """Eq. 15 with the Galerkin divergence approximates ∫ div² + ∫ curl² (= 2 E_A of Eq. 5):
    for u = ∇z on the unit sphere, div u = Δ_S z = −2z, curl u = 0, so the limit is
    ∫ 4 z² dA = 16π/3 (hand computation), reached at rate 2."""
    hs, err = [], []
    for level in (2, 3, 4, 5):
        m = families.icosphere(level)
        u = _project(m, np.tile([0.0, 0.0, 1.0], (m.n_faces, 1)))
        hs.append(m.mean_edge_length)
        err.append(abs(face.de_rham_energy(m, u) / (16 * np.pi / 3) - 1.0))
    assert abs(_fit(hs, err) - 2.0) <= 0.1
    assert err[-1] < 1e-3


def test_reduced_submatrix_matches_scipy_indexing():
    """The vectorized principal submatrix of the decomposer equals SciPy's A[keep][:, keep],
    entry for entry and in canonical CSC order, on a CR Laplacian with an irregular keep set
    (Dirichlet boundary edges of the annulus plus random extra removals)."""
    from refimpl.face.hodge import _principal_submatrix

    m = families.annulus(0.5, 1.0, 8)
    Le = face.cr_laplacian(m)
    drop = np.asarray(m.is_boundary_edge).copy()
    drop[np.random.default_rng(0).choice(m.n_edges, 15, replace=False)] = True
    keep = np.flatnonzero(~drop)
    S = _principal_submatrix(Le, keep)
    ref = Le.tocsr()[keep][:, keep].tocsc()
    ref.sort_indices()
    assert S.format == "csc" and S.shape == (len(keep), len(keep))
    assert np.array_equal(S.indptr, ref.indptr) and np.array_equal(S.indices, ref.indices)
    assert np.array_equal(S.data, ref.data)


@pytest.mark.parametrize("bc", [None, "normal"])
def test_decomposition_same_on_both_solver_backends(shared_meshes, monkeypatch, bc):
    """CHOLMOD and SuperLU (symmetric mode) give the same parts and potentials up to round-off
    of the solves (1e-10 relative to the field), on a closed genus-1 mesh and on the annulus."""
    from refimpl.linalg import has_cholmod

    if not has_cholmod():
        pytest.skip("CHOLMOD (scikit-sparse) not installed")
    m = TriMesh.from_file(shared_meshes / ("kitten.obj" if bc is None else "annulus.obj"))
    u = _tangent(m, 3)
    res = {}
    for backend in ("splu", "cholmod"):
        monkeypatch.setenv("REFIMPL_SOLVER", backend)
        dec = face.HodgeDecomposer(m, bc)
        assert dec.backend == backend
        assert set(dec.timings) == {"assembly", "extract", "factor_f", "factor_g"}
        res[backend] = dec.decompose(u)
    scale = np.abs(u).max()
    a, b = res["splu"], res["cholmod"]
    for part in ("gradient", "rotated_gradient", "harmonic"):
        assert np.abs(getattr(a, part) - getattr(b, part)).max() <= 1e-10 * scale, part
    h = np.mean(m.edge_lengths)
    for pot in ("f", "g"):
        assert np.abs(getattr(a, pot) - getattr(b, pot)).max() <= 1e-10 * scale * h, pot

"""Vertex-based mass matrix and Bochner Laplacian (Part III §2.3, §3.2 Eq. 26, §3.3, §4.3)."""

import numpy as np
import pytest
import scipy.sparse as sps
import scipy.sparse.linalg as sla

import refimpl
from refimpl import families, vertex
from refimpl._generated import vertex_integrals as vi
from refimpl.vertex.operators import OMEGA_SWITCH


def _fit_rate(h, err):
    p, _ = np.polyfit(np.log(h), np.log(err), 1)
    return p


@pytest.mark.parametrize("n", [0, 1, 2, 4])
def test_hermitian_psd_and_sparsity(n):
    m = families.delaunay_sphere(120, seed=4)
    A = vertex.connection_laplacian(m, n)
    M = vertex.mass_matrix(m, n)
    for X in (A, M):
        assert isinstance(X, sps.csr_matrix) and X.dtype == np.complex128
        assert X.shape == (m.n_vertices, m.n_vertices)
        assert X.has_sorted_indices
        assert abs(X - X.conj().T).max() == 0.0
    L = refimpl.cotan_laplacian(m)
    assert (A.indices == L.indices).all() and (A.indptr == L.indptr).all()
    wa = np.linalg.eigvalsh(A.toarray())
    wm = np.linalg.eigvalsh(M.toarray())
    assert wa.min() > -1e-12 * wa.max()
    assert wm.min() > 0


def test_n0_reduces_to_p1():
    m = families.delaunay_sphere(200, seed=5)
    L = refimpl.cotan_laplacian(m)
    Mg = refimpl.mass_matrix(m, "galerkin")
    assert abs(vertex.connection_laplacian(m, 0) - L).max() < 1e-14 * abs(L).max()
    assert abs(vertex.mass_matrix(m, 0) - Mg).max() < 1e-15 * abs(Mg).max()
    Ml = vertex.mass_matrix(m, 3, lumped=True)
    np.testing.assert_allclose(Ml.diagonal().real, m.barycentric_areas, rtol=1e-14)


def test_mass_sums_to_area_for_parallel_field_on_flat_mesh():
    m = families.flat_disk(6)
    # flat connection: a constant world field is parallel; its energy is 0 and mass = |u|² area
    z = vertex.world_to_vertex(m, np.tile([0.6, -0.8, 0.0], (m.n_vertices, 1)))
    A = vertex.connection_laplacian(m, 1)
    M = vertex.mass_matrix(m, 1)
    assert abs(z.conj() @ (A @ z)) < 1e-12
    assert (z.conj() @ (M @ z)).real == pytest.approx(m.face_areas.sum(), rel=1e-13)


def _random_triangle(rng):
    while True:
        P = rng.normal(size=(3, 3))
        a, b = P[1] - P[0], P[2] - P[0]
        if np.linalg.norm(np.cross(a, b)) > 0.3 * max(a @ a, b @ b):
            return P


def _quadrature_element(P, Om, tau):
    """First-principles element integrals by quadrature: Ψ_a = φ_a exp(i ∫_{p_a→p} η) with a
    *non-uniform* Whitney connection η of circulation Om (values tau on the half-edges
    opposite corners 0, 1, 2), covariant derivative du − iη u by central differences."""
    x, w = np.polynomial.legendre.leggauss(24)
    x = (x + 1) / 2
    w = w / 2
    U, Vq = np.meshgrid(x, x, indexing="ij")
    WW = np.outer(w, w)
    s = U * (1 - Vq)
    t = Vq
    jac = 1 - Vq  # Duffy: ds dt = (1 - v) du dv
    e1, e2 = P[1] - P[0], P[2] - P[0]
    G = np.array([[e1 @ e1, e1 @ e2], [e1 @ e2, e2 @ e2]])
    Ginv = np.linalg.inv(G)
    dA = np.sqrt(np.linalg.det(G))

    def bary(s, t):
        return [1 - s - t, s, t]

    def eta(s, t):
        ph = bary(s, t)
        dph = [np.array([-1.0, -1.0]), np.array([1.0, 0.0]), np.array([0.0, 1.0])]
        out = 0
        for k in range(3):
            i, j = (k + 1) % 3, (k + 2) % 3
            out = out + tau[k] * (ph[i][..., None] * dph[j] - ph[j][..., None] * dph[i])
        return out

    def g(a, s, t):
        ph = bary(s, t)
        b, c = (a + 1) % 3, (a + 2) % 3
        return tau[c] * ph[b] - tau[b] * ph[c]

    def psi(a, s, t):
        return bary(s, t)[a] * np.exp(1j * g(a, s, t))

    hstep = 1e-6
    cov = []
    for a in range(3):
        ds = (psi(a, s + hstep, t) - psi(a, s - hstep, t)) / (2 * hstep)
        dt = (psi(a, s, t + hstep) - psi(a, s, t - hstep)) / (2 * hstep)
        du = np.stack([ds, dt], -1)
        cov.append(du - 1j * eta(s, t) * psi(a, s, t)[..., None])
    # gauge: a_{k+2} − a_{k+1} = τ_k − ρ, strip the ρ phase -> relative phase exp(i τ_k)
    Mloc = np.zeros((2, 3), complex)
    Sloc = np.zeros((2, 3), complex)
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        ph = np.exp(1j * tau[k])
        Mloc[0, k] = np.sum(WW * jac * dA * abs(psi(k, s, t)) ** 2)
        Mloc[1, k] = ph * np.sum(WW * jac * dA * psi(i, s, t).conj() * psi(j, s, t))
        Sloc[0, k] = np.sum(WW * jac * dA * np.einsum("...a,ab,...b->...", cov[k].conj(), Ginv,
                                                      cov[k]))
        Sloc[1, k] = ph * np.sum(WW * jac * dA * np.einsum("...a,ab,...b->...", cov[i].conj(),
                                                           Ginv, cov[j]))
    return Mloc, Sloc


@pytest.mark.parametrize("Om", [0.03, 0.4999, 0.5001, 1.7, -2.9])
def test_kernels_match_first_principles_quadrature(Om):
    rng = np.random.default_rng(int(abs(Om) * 1e4))
    P = _random_triangle(rng)
    w = rng.uniform(0.1, 1.0, 3)
    tau = Om * w / w.sum()  # curvature spread NON-uniformly: the result must not depend on it
    Mq, Sq = _quadrature_element(P, Om, tau)
    branch = "closed" if abs(Om) >= OMEGA_SWITCH else "series"
    Mk = getattr(vi, f"vertex_mass_{branch}")(P, Om)
    Sk = getattr(vi, f"vertex_stiffness_{branch}")(P, Om)
    np.testing.assert_allclose(Mk, Mq, atol=1e-12 * abs(Mq).max())
    np.testing.assert_allclose(Sk, Sq, atol=1e-7 * abs(Sq).max())  # central differences


def test_series_and_closed_form_agree_at_the_switch():
    rng = np.random.default_rng(7)
    P = np.stack([_random_triangle(rng) for _ in range(20)])
    for Om in (OMEGA_SWITCH, -OMEGA_SWITCH, 0.3, 1.0):
        for kind in ("mass", "stiffness"):
            a = getattr(vi, f"vertex_{kind}_closed")(P, np.full(20, Om))
            b = getattr(vi, f"vertex_{kind}_series")(P, np.full(20, Om))
            tol = 1e-12 if abs(Om) >= 0.5 else 1e-11  # the closed form's cancellation ~ eps/Ω⁴
            assert abs(a - b).max() <= tol * abs(b).max()


def test_switch_matches_chapter_constant():
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "chapters" / "03_vertex_based.py").read_text()
    assert float(re.search(r"^OMEGA_SWITCH = (\S+)$", text, re.M).group(1)) == OMEGA_SWITCH


def _cluster_errors(m, n, lmax):
    A = vertex.connection_laplacian(m, n)
    M = vertex.mass_matrix(m, n)
    ls = range(n, lmax + 1)
    k = sum(2 * l + 1 for l in ls)
    kk = min(k + 2 * lmax + 3, m.n_vertices - 2)  # one buffer cluster against missed members
    v0 = np.random.default_rng(0).standard_normal(m.n_vertices).astype(complex)
    w = np.sort(sla.eigsh(A.tocsc(), k=kk, M=M.tocsc(), sigma=-1.0, which="LM", v0=v0,
                          return_eigenvectors=False).real)[:k]
    errs, i = [], 0
    exact_all = np.array([l * (l + 1) - n * n for l in ls])
    for l in ls:
        c = w[i:i + 2 * l + 1]
        i += 2 * l + 1
        exact = l * (l + 1) - n * n
        # multiplicity 2l+1: every member is nearer its own exact value than any other cluster's
        nearest = exact_all[np.argmin(np.abs(c[:, None] - exact_all[None]), axis=1)]
        assert np.all(nearest == exact), (n, l, c)
        errs.append(abs(c.mean() - exact) / exact)
    return np.array(errs), w[0]


@pytest.mark.parametrize("n", [1, 2, 4])
def test_sphere_spectrum_converges_at_rate_two(n):
    """λ → l(l+1) − n², l ≥ n, multiplicity 2l+1 (DESIGN.md); fitted over 4 icosphere levels."""
    levels = (1, 2, 3, 4)
    lmax = n + 1  # two clusters (the full table with three is in the chapter)
    h, E, lam0 = [], [], []
    for L in levels:
        m = families.icosphere(L)
        e, w0 = _cluster_errors(m, n, lmax)
        h.append(m.mean_edge_length)
        E.append(e)
        lam0.append(w0)
    E = np.array(E)
    for c in range(E.shape[1]):
        p = _fit_rate(np.array(h), E[:, c])
        assert abs(p - 2.0) < 0.15, (n, c, p, E[:, c])
    # the smoothest n-field has eigenvalue -> n, error O(h²)
    assert abs(lam0[-1] - n) / n < 0.02
    assert abs(lam0[-1] - n) < abs(lam0[-2] - n) / 3.5


def test_delaunay_sphere_smoothest_field_converges():
    errs, h = [], []
    for npts in (150, 600, 2400, 9600):
        m = families.delaunay_sphere(npts, seed=0)
        _, lam = vertex.smoothest_field(m, 1)
        errs.append(abs(lam - 1.0))
        h.append(m.mean_edge_length)
    p = _fit_rate(np.array(h), np.array(errs))
    assert 1.7 < p < 2.5, (p, errs)


def test_plain_real_galerkin_mass_gives_the_wrong_spectrum():
    """DESIGN.md: without the transport phase the mass does not represent ∫|u|²."""
    m = families.icosphere(3)
    A = vertex.connection_laplacian(m, 1)
    Mwrong = refimpl.mass_matrix(m, "galerkin").astype(complex)
    v0 = np.ones(m.n_vertices, complex)
    w = sla.eigsh(A.tocsc(), k=3, M=Mwrong.tocsc(), sigma=-1.0, v0=v0, return_eigenvectors=False)
    assert abs(np.sort(w.real)[0] - 1.0) > 0.5


def test_smoothest_field_normalization_and_errors():
    m = families.icosphere(2)
    u, lam = vertex.smoothest_field(m, 2)
    M = vertex.mass_matrix(m, 2)
    A = vertex.connection_laplacian(m, 2)
    area = m.face_areas.sum()
    assert (u.conj() @ (M @ u)).real == pytest.approx(area, rel=1e-10)
    assert (u.conj() @ (A @ u)).real / area == pytest.approx(lam, rel=1e-8)
    assert u[0].imag == 0 and u[0].real >= 0
    ul, laml = vertex.smoothest_field(m, 2, lumped=True)
    assert abs(laml - 2.0) < 0.2
    with pytest.raises(TypeError):
        vertex.connection_laplacian(m, 1.5)
    with pytest.raises(ValueError):
        vertex.mass_matrix(m, -1)
    with pytest.raises(ValueError):
        vertex.smoothest_field(m, 1, k=0)


@pytest.fixture(scope="module")
def chapter03():
    import runpy
    from pathlib import Path

    from refimpl.codegen import emit
    mp = pytest.MonkeyPatch()
    mp.setenv(emit.CODEGEN_ONLY_ENV, "1")
    mp.delenv(emit.GENERATED_DIR_ENV, raising=False)
    try:
        yield runpy.run_path(str(Path(__file__).resolve().parents[1] / "chapters" / "03_vertex_based.py"),
                             run_name="chapter03")
    finally:
        mp.undo()


def test_chapter03_module_is_up_to_date(chapter03):
    assert chapter03["result"].written is False and chapter03["result"].up_to_date is True


def test_kernels_equal_the_chapter_expressions_in_high_precision(chapter03):
    """The derived universal functions m(Ω), F_end(Ω), F_mid(Ω) and the diagonal, evaluated
    with mpmath at 40 digits, against both kernel branches at random triangles."""
    import mpmath
    import sympy as sp
    D = chapter03["DERIVED"]
    W, (c0, c1, c2) = D["Omega"], D["cot"]
    f = {k: sp.lambdify(W, D[k], modules="mpmath") for k in ("m", "F_end", "F_mid")}
    fd = sp.lambdify((W, c0, c1, c2), D["diag"], modules="mpmath")
    rng = np.random.default_rng(42)
    mpmath.mp.dps = 40
    for Om in (0.01, 0.2, 0.49, 0.51, 1.3, -2.2, 3.0):
        P = _random_triangle(rng)
        branch = "closed" if abs(Om) >= OMEGA_SWITCH else "series"
        Mk = getattr(vi, f"vertex_mass_{branch}")(P, Om)
        Sk = getattr(vi, f"vertex_stiffness_{branch}")(P, Om)
        e = [P[(k + 2) % 3] - P[(k + 1) % 3] for k in range(3)]
        dbl = np.linalg.norm(np.cross(e[1], e[2]))
        cot = [-(e[(k + 1) % 3] @ e[(k + 2) % 3]) / dbl for k in range(3)]
        area = dbl / 2
        mo = mpmath.mpf(Om)
        for k in range(3):
            i, j = (k + 1) % 3, (k + 2) % 3
            off = complex(f["F_end"](mo) * (cot[i] + cot[j]) + f["F_mid"](mo) * cot[k])
            dia = float(fd(mo, cot[k], cot[i], cot[j]))
            assert abs(Sk[1, k] - off) <= 1e-13 * max(1.0, abs(off))
            assert abs(Sk[0, k] - dia) <= 1e-13 * max(1.0, abs(dia))
            assert abs(Mk[1, k] - area * complex(f["m"](mo))) <= 1e-14 * area
            assert Mk[0, k] == pytest.approx(area / 6, rel=1e-15)

"""refimpl.intrinsic (issue 17): intrinsic Delaunay flips, what they preserve, the circumcentric
operators on the result, reading fields back on the input mesh, parity with robust-laplacian,
and convergence on non-Delaunay spheres where the circumcentric operators of the input break."""

import numpy as np
import pytest

from refimpl import TriMesh, cotan_laplacian, families, face, mass_matrix
from refimpl import edge as E
from refimpl.intrinsic import (face_field_to_input, intrinsic_delaunay, is_delaunay, locate,
                               one_form_to_input, smoothest_field)
from verification.checks.convergence import fit_rate
from verification.checks.findings import negative_weight_fraction, perturbed_sphere

EPS = np.finfo(np.float64).eps


def jittered_sphere(level):
    m0 = families.icosphere(level)
    V = perturbed_sphere(np.asarray(m0.V), np.asarray(m0.F), level)
    return TriMesh(V, m0.F)


def jittered_disk(seed=0, n=12):
    """A planar (z = 0) mesh of a jittered grid, triangulated along one diagonal: many
    non-Delaunay edges, and its intrinsic Delaunay triangulation is the planar one (straight
    edges), so world positions of the flipped faces are known."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0))
    P = np.stack([x.ravel(), y.ravel()], 1)
    inner = (P[:, 0] > 0) & (P[:, 0] < n) & (P[:, 1] > 0) & (P[:, 1] < n)
    P[inner] += rng.uniform(-0.3, 0.3, (inner.sum(), 2))
    P[:, 0] *= 1.0 + 0.6 * (P[:, 1] / n)  # stretch: skinny cells, non-Delaunay diagonals
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return TriMesh(np.column_stack([P, np.zeros(len(P))]), F)


def cot_sums(m):
    fe = np.asarray(m.face_edges).ravel()
    cot = np.asarray(m.cotangents).ravel()
    s = np.bincount(fe, weights=cot, minlength=m.n_edges)
    scale = np.bincount(fe, weights=np.abs(cot), minlength=m.n_edges)
    inner = ~np.asarray(m.is_boundary_edge)
    return s[inner], scale[inner]


@pytest.fixture(scope="module", params=[2, 3])
def sphere_case(request):
    m = jittered_sphere(request.param)
    idt, rec = intrinsic_delaunay(m)
    return m, idt, rec


def test_flips_make_it_delaunay(sphere_case):
    m, idt, rec = sphere_case
    s, scale = cot_sums(m)
    assert (s < 0).sum() > 0.03 * len(s)  # the input is really non-Delaunay (~6 %)
    assert rec.n_flips > 0 and len(rec.refused) == 0
    s, scale = cot_sums(idt)
    assert np.all(s >= -16 * EPS * scale), s.min()
    assert is_delaunay(idt).all()
    assert idt.n_vertices == m.n_vertices and idt.n_faces == m.n_faces
    assert idt.is_intrinsic


def test_flips_are_isometries(sphere_case):
    """Same surface: total area, every vertex angle sum (so every angle defect), and the
    length of every created edge recomputed from the angles of the hinge at i (law of cosines
    across the two triangles, not the layout the code uses)."""
    m, idt, rec = sphere_case
    A0 = np.asarray(m.face_areas).sum()
    assert abs(np.asarray(idt.face_areas).sum() - A0) <= 64 * EPS * A0
    assert np.abs(np.asarray(idt.angle_defects) - np.asarray(m.angle_defects)).max() <= 64 * EPS * np.pi
    # per flip: |cd|² = |ci|² + |id|² − 2|ci||id| cos(∠cij + ∠jid)
    fv, gv = rec.before[:, 0], rec.before[:, 1]
    Lf, Lg = rec.lengths_before[:, 0], rec.lengths_before[:, 1]
    i, j = rec.flipped[:, 0], rec.flipped[:, 1]
    r = np.arange(rec.n_flips)
    kf = np.argmax((fv != i[:, None]) & (fv != j[:, None]), axis=1)  # corner c of f
    kg = np.argmax((gv != i[:, None]) & (gv != j[:, None]), axis=1)  # corner d of g

    def side(Lx, vx, kx, a, b):  # length of the edge of face x joining vertices a and b
        opp = np.argmax((vx != a[:, None]) & (vx != b[:, None]), axis=1)
        return Lx[r, opp]

    c, d = fv[r, kf], gv[r, kg]
    ij, ci, cj = Lf[r, kf], side(Lf, fv, kf, c, i), side(Lf, fv, kf, c, j)
    di, dj = side(Lg, gv, kg, d, i), side(Lg, gv, kg, d, j)
    ang_f = np.arccos(np.clip((ci ** 2 + ij ** 2 - cj ** 2) / (2 * ci * ij), -1, 1))
    ang_g = np.arccos(np.clip((di ** 2 + ij ** 2 - dj ** 2) / (2 * di * ij), -1, 1))
    cd = np.sqrt(ci ** 2 + di ** 2 - 2 * ci * di * np.cos(ang_f + ang_g))
    # the final length of each created edge that survives = its last creation
    nV = m.n_vertices
    key = np.minimum(c, d) * nV + np.maximum(c, d)
    E_idt = np.asarray(idt.edges)
    ekey = E_idt[:, 0] * nV + E_idt[:, 1]
    last = {}
    for n_, k in enumerate(key.tolist()):  # bookkeeping over the flip record (test only)
        last[k] = n_
    pos = {k: e for e, k in enumerate(ekey.tolist())}
    hits = [(pos[k], n_) for k, n_ in last.items() if k in pos]
    assert len(hits) > 0.5 * rec.n_flips
    e_ix, f_ix = np.array(hits).T
    got = np.asarray(idt.edge_lengths)[e_ix]
    assert np.abs(got - cd[f_ix]).max() <= 1e-12 * got.max()
    assert np.array_equal(np.sort(rec.created, 1), rec.created)


def test_idempotent_and_delaunay_input_untouched(sphere_case):
    _, idt, _ = sphere_case
    again, rec = intrinsic_delaunay(idt)
    assert rec.n_flips == 0 and rec.n_rounds == 0
    assert np.array_equal(np.asarray(again.F), np.asarray(idt.F))
    assert np.array_equal(np.asarray(again.edge_lengths), np.asarray(idt.edge_lengths))
    m = families.icosphere(3)  # Delaunay already
    same, rec = intrinsic_delaunay(m)
    assert rec.n_flips == 0
    assert np.array_equal(np.asarray(same.F), np.asarray(m.F))
    assert np.array_equal(np.asarray(same.edge_lengths), np.asarray(m.edge_lengths))


def test_multi_edge_flip_is_refused_and_reported():
    """A flat-ish tetrahedron: its non-Delaunay edges sit at degree-3 vertices, and flipping
    one would duplicate an existing edge (not representable in a simplicial mesh)."""
    V = np.array([[0, 0, 0], [4, 0, 0], [1, 0.3, 0], [1.6, 0.1, 0.02]], float)
    m = TriMesh(V, np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]]))
    bad = np.flatnonzero(~is_delaunay(m))
    assert len(bad) == 2
    idt, rec = intrinsic_delaunay(m)
    assert rec.n_flips == 0
    assert np.array_equal(rec.refused, bad)
    assert np.array_equal(np.asarray(idt.F), np.asarray(m.F))


def test_boundary_and_plane_flips_give_the_planar_delaunay_triangulation():
    m = jittered_disk()
    idt, rec = intrinsic_delaunay(m)
    assert rec.n_flips > 10 and len(rec.refused) == 0
    # flat: the intrinsic edges are straight segments between the input positions
    V = np.asarray(m.V)
    Ei = np.asarray(idt.edges)
    chord = np.linalg.norm(V[Ei[:, 1]] - V[Ei[:, 0]], axis=1)
    assert np.abs(chord - np.asarray(idt.edge_lengths)).max() <= 1e-12 * chord.max()
    assert np.array_equal(np.asarray(idt.is_boundary_edge).sum(), np.asarray(m.is_boundary_edge).sum())
    s, scale = cot_sums(idt)
    assert np.all(s >= -16 * EPS * scale)


def test_locate_and_transfer_are_exact_in_the_plane():
    m = jittered_disk(1)
    idt, rec = intrinsic_delaunay(m)
    V, Fi = np.asarray(m.V), np.asarray(idt.F)
    nF = m.n_faces
    g, bary, phi = locate(rec, np.arange(nF), np.full((nF, 3), 1 / 3))
    assert np.all(bary >= -1e-12)  # inside the face that holds it
    x = np.einsum("pk,pkx->px", bary, V[Fi[g]])
    assert np.abs(x - V[np.asarray(m.F)].mean(1)).max() <= 1e-12 * np.abs(V).max()
    # a constant world field u, written in the frames of the intrinsic faces (e1 along the
    # straight corner 0 -> 1 edge), comes back as u in the input frames
    u = np.array([0.3, -1.1, 0.0])
    e1 = V[Fi[:, 1]] - V[Fi[:, 0]]
    th = np.arctan2(e1[:, 1], e1[:, 0])
    z_idt = (u[0] + 1j * u[1]) * np.exp(-1j * th)
    for n in (1, 4):
        got = face_field_to_input(m, rec, z_idt ** n, n)
        want = face.to_complex(m, np.tile(u, (nF, 1))) ** n
        assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()
    # the exact 1-form of a linear function is read back exactly
    a = np.array([0.7, -0.2, 0.0])
    f = V @ a
    Ei, E0 = np.asarray(idt.edges), np.asarray(m.edges)
    got = one_form_to_input(m, idt, rec, f[Ei[:, 1]] - f[Ei[:, 0]])
    want = f[E0[:, 1]] - f[E0[:, 0]]
    assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()


def test_face_field_transfer_accuracy_on_the_sphere():
    """Measured: the rotation field e_z × p, sampled on the intrinsic faces through their chord
    triangles and read back at the input centroids, equals the field sampled on the input
    exactly where no flip touched a face, and to first order in h on the flipped faces."""
    hs, errs = [], []
    for level in (1, 2, 3, 4):
        m = jittered_sphere(level)
        idt, rec = intrinsic_delaunay(m)
        V, Fi = np.asarray(m.V), np.asarray(idt.F)
        P = V[Fi]
        e1 = P[:, 1] - P[:, 0]
        e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
        nrm = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
        e2 = np.cross(nrm / np.linalg.norm(nrm, axis=1, keepdims=True), e1)
        x = np.cross([0.0, 0.0, 1.0], P.mean(1))
        z = face_field_to_input(m, rec, np.einsum("fi,fi->f", x, e1)
                                + 1j * np.einsum("fi,fi->f", x, e2))
        cin = V[np.asarray(m.F)].mean(1)
        ref = face.to_complex(m, face.tangent_projection(m, np.cross([0.0, 0.0, 1.0], cin)))
        touched = np.zeros(m.n_faces, bool)
        touched[rec.faces.ravel()] = True
        err = np.abs(z - ref)
        assert err[~touched].max() <= 1e-14
        hs.append(m.mean_edge_length)
        errs.append(err[touched].mean())
    rate, _ = fit_rate(np.array(hs), np.array(errs))
    assert abs(rate - 1.0) <= 0.2, (rate, errs)


def test_one_form_transfer_accuracy_on_the_sphere():
    """Measured: the exact 1-form d0 z of the height function (a vertex function, the same on
    both triangulations) read back from the intrinsic mesh equals d0 z of the input on every
    edge the flips kept, and to first order in h (relative to h) on the flipped ones."""
    hs, errs = [], []
    for level in (1, 2, 3, 4):
        m = jittered_sphere(level)
        idt, rec = intrinsic_delaunay(m)
        f = np.asarray(m.V)[:, 2]
        Ei, E0 = np.asarray(idt.edges), np.asarray(m.edges)
        got = one_form_to_input(m, idt, rec, f[Ei[:, 1]] - f[Ei[:, 0]])
        want = f[E0[:, 1]] - f[E0[:, 0]]
        nV = m.n_vertices
        kept = np.isin(E0[:, 0] * nV + E0[:, 1], Ei[:, 0] * nV + Ei[:, 1])
        assert kept.sum() < m.n_edges
        assert np.abs(got - want)[kept].max() <= 1e-14
        hs.append(m.mean_edge_length)
        errs.append(np.abs(got - want)[~kept].mean() / m.mean_edge_length)
    rate, _ = fit_rate(np.array(hs), np.array(errs))
    assert abs(rate - 1.0) <= 0.2, (rate, errs)


def test_circumcentric_operators_accept_the_intrinsic_mesh(shared_meshes):
    m = TriMesh.from_file(shared_meshes / "3holes.off")  # genus 3, 245 edges with ⋆1 ≤ 0
    with pytest.raises(face.FaceConnectionError, match="intrinsic_delaunay") as info:
        face.dual_edge_weights(m)
    assert "uniform" not in str(info.value)
    idt, rec = intrinsic_delaunay(m)
    assert rec.n_flips > 0 and len(rec.refused) == 0
    s0 = E.star0(idt).diagonal()
    s1 = E.star1(idt).diagonal()
    assert np.all(s0 > 0) and np.all(s1 >= -16 * EPS * np.abs(s1).max())
    L = cotan_laplacian(idt)
    # δ1 d0 = ⋆0⁻¹ L (the circumcentric identity, now on the intrinsic mesh)
    D = (E.delta1(idt) @ E.d0(idt) - E.star0(idt).power(-1) @ L)
    assert abs(D).max() <= 1e-12 * abs(E.star0(idt).power(-1) @ L).max()
    E.delta2(idt)
    M = E.hodge_laplacian_1(idt)
    assert abs(M - M.T).max() <= 1e-12 * abs(M).max()
    H = E.harmonic_basis(idt)
    assert H.shape[1] == 6
    assert np.abs(H.T @ (s1[:, None] * H) - np.eye(6)).max() <= 1e-10
    c = np.random.default_rng(0).normal(size=idt.n_edges)
    dec = E.hodge_decomposition(idt, c)
    assert np.abs(E.d1(idt) @ dec.harmonic).max() <= 1e-10
    assert np.abs(E.d0(idt).T @ (s1 * dec.harmonic)).max() <= 1e-10 * np.abs(s1 * c).max()
    w = face.dual_edge_weights(idt)
    assert np.all(w > 0)
    # a design (notes Part II §4): a source and a sink, the 6 harmonic periods fixed by edge
    # constraints where the harmonic basis is largest; it runs on the input mesh too (⋆0 > 0
    # there although ⋆1 is not)
    s = np.zeros(idt.n_vertices)
    s[[0, 1]] = [1.0, -1.0]
    for mesh in (idt, m):
        Hb = E.harmonic_basis(mesh, orthonormal=False)
        gens = np.argmax(np.abs(Hb), axis=0)
        d = E.design(mesh, s=s, constraints=E.edge_constraints(mesh, gens, np.zeros(6)))
        assert np.isfinite(d.c).all()
        # consistent data (the constraints only pick the harmonic part): δc = ŝ (s made
        # ⋆0-mean-free, §4.2) and d1 c = 0 hold exactly
        assert np.abs(E.delta1(mesh) @ d.c - d.s_hat).max() <= 1e-8
        assert np.abs(E.d1(mesh) @ d.c).max() <= 1e-8


def test_smoothest_field_on_a_non_delaunay_mesh(shared_meshes):
    m = TriMesh.from_file(shared_meshes / "3holes.off")
    with pytest.raises(face.FaceConnectionError):
        face.smoothest_field(m, 4)
    w, lam, idt, rec = smoothest_field(m, 4)
    assert w.shape == (m.n_faces,) and np.all(np.abs(w) > 0)
    u = face.from_power(m, w, 4, unit=True)
    assert np.allclose(np.linalg.norm(u, axis=1), 1.0)
    # the index sum on the input mesh is χ (Poincaré–Hopf), read with the input's connection
    k = face.index_numerators(m, u, 4)
    assert k.sum() == 4 * m.euler_characteristic
    W, lam2 = face.smoothest_field(idt, 4, return_all=True)
    assert lam == pytest.approx(float(lam2[0]), rel=1e-10)


def test_parity_with_robust_laplacian(shared_meshes):
    rl = pytest.importorskip("robust_laplacian")
    for m in (TriMesh.from_file(shared_meshes / "3holes.off"), jittered_sphere(3),
              jittered_disk(2)):
        V, F = np.asarray(m.V), np.asarray(m.F)
        L, M = rl.mesh_laplacian(V, F, mollify_factor=0)
        idt, _ = intrinsic_delaunay(m)
        A = cotan_laplacian(idt)
        assert abs(A - L).max() <= 1e-12 * abs(A).max()
        assert abs(cotan_laplacian(m) - L).max() > 1e-6 * abs(A).max()  # the flips matter
        B = mass_matrix(idt, "barycentric")
        assert abs(B - M).max() <= 1e-12 * abs(B).max()


def test_convergence_on_non_delaunay_spheres():
    """refimpl's own operators on the intrinsic Delaunay mesh (levels 1..4, ~6 % non-Delaunay
    input edges): the 1-form Hodge Laplacian spectrum (l = 1: 6 values → 2, l = 2: 10 → 6) and
    the smoothest face n-field eigenvalue (→ n) converge at O(h²); the check module's
    independent recomputation from the edge lengths gives the same eigenvalues."""
    from scipy.sparse.linalg import eigsh

    from verification.adapters import create
    from verification.checks import Context
    from verification.checks.intrinsic import IntrinsicSmoothestField

    exact = np.array([2.0] * 6 + [6.0] * 10)
    hs, e1, e2, f1, f4 = [], [], [], [], []
    for level in (1, 2, 3, 4):
        m = jittered_sphere(level)
        assert negative_weight_fraction(np.asarray(m.V), np.asarray(m.F)) > 0.04
        idt, _ = intrinsic_delaunay(m)
        M, S1 = E.hodge_laplacian_1(idt), E.star1(idt)
        v0 = np.random.default_rng(0).normal(size=M.shape[0])
        w = np.sort(eigsh(M, k=24, M=S1, sigma=-0.5, which="LM", v0=v0, tol=1e-10)[0])[:16]
        err = np.abs(w - exact) / exact
        e1.append(err[:6].max())
        e2.append(err[6:].max())
        f1.append(abs(face.smoothest_field(idt, 1, return_all=True)[1][0] - 1.0))
        f4.append(abs(face.smoothest_field(idt, 4, return_all=True)[1][0] - 4.0) / 4.0)
        hs.append(m.mean_edge_length)
    h = np.array(hs)
    for e in (e1, e2, f1):
        rate, _ = fit_rate(h, np.array(e))
        assert abs(rate - 2.0) <= 0.3, (rate, e)
    rate4, _ = fit_rate(h, np.array(f4))
    assert rate4 >= 1.7, (rate4, f4)  # pre-asymptotic (successive rates fall toward 2)
    assert f4[-1] < 1e-3 and f1[-1] < 2e-3
    (r4,) = IntrinsicSmoothestField(levels=(1, 2, 3, 4)).run_study(
        Context(None, quick=True), create("refimpl"), {"n": 4})
    assert r4.status == "pass", r4.message
    assert np.allclose(r4.details["rel_error"], f4, rtol=1e-6)


def test_cyclic_quads_are_zero_to_rounding():
    """Torus of revolution, 16 × 32 rectangles split by a diagonal (issue 17): every diagonal
    has cot α + cot β = 0 in exact arithmetic (278 computed ≤ 0, down to −8e-16). They are
    Delaunay to rounding (no flip, no cycling), the harmonic basis and the decomposition are
    computed, and what is really undefined (⋆1⁻¹, the infinite face weights) is refused
    saying so."""
    m = families.torus(R=2.0, r=1.0, n_major=32, n_minor=16)
    s1 = E.star1(m).diagonal()
    assert (s1 <= 0).sum() > 200 and s1.min() > -1e-15
    idt, rec = intrinsic_delaunay(m)
    assert rec.n_flips == 0 and is_delaunay(m).all()
    H = E.harmonic_basis(m)
    assert np.abs(H.T @ (s1[:, None] * H) - np.eye(2)).max() <= 1e-12
    c = np.random.default_rng(1).normal(size=m.n_edges)
    dec = E.hodge_decomposition(m, c)
    assert np.abs(dec.exact + dec.coexact + dec.harmonic - c).max() <= 1e-12 * np.abs(c).max()
    assert np.abs(E.d1(m) @ dec.harmonic).max() <= 1e-10
    assert np.abs(E.d0(m).T @ (s1 * dec.harmonic)).max() <= 1e-10
    with pytest.raises(E.IndefiniteHodgeStarError, match="0 negative, 512 zero to rounding"):
        E.delta2(m)
    with pytest.raises(face.FaceConnectionError, match="0 negative, 512 zero to rounding") as info:
        face.dual_edge_weights(m)
    assert "uniform" not in str(info.value) and "cocircular" in str(info.value)


@pytest.mark.parametrize("boundary", ["tangential", "normal"])
def test_star_inverse_free_decomposition_is_the_same_decomposition(monkeypatch, boundary,
                                                                    shared_meshes):
    """The route taken where ⋆1 ≤ 0 (no ⋆1⁻¹) gives the decomposition of the ⋆1⁻¹ route on a
    mesh where both apply (forced by declaring every entry 'zero to rounding')."""
    import refimpl.edge.hodge as Hm

    m = (families.annulus(n_rings=6) if boundary == "normal"
         else intrinsic_delaunay(TriMesh.from_file(shared_meshes / "3holes.off"))[0])
    c = np.random.default_rng(2).normal(size=m.n_edges)
    used = ~np.asarray(m.is_boundary_edge) if boundary == "normal" else slice(None)
    assert (E.star1(m).diagonal()[used] > 1e-10).all()  # the ⋆1⁻¹ route applies
    a = E.hodge_decomposition(m, c, boundary)
    monkeypatch.setattr(Hm, "star_rounding", lambda mesh, deg, kind: np.full(mesh.n_edges, np.inf))
    b = E.hodge_decomposition(m, c, boundary)
    for part in ("exact", "coexact", "harmonic", "alpha", "beta", "boundary_part"):
        x, y = getattr(a, part), getattr(b, part)
        assert np.abs(x - y).max() <= 1e-9 * max(np.abs(x).max(), 1.0), part


def test_indefinite_gram_is_refused_with_the_remedy():
    from refimpl.edge.hodge import _orthonormalize

    H = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    s1 = np.array([1.0, 1.0, -3.0])  # Hᵀ⋆1H = [[-2, -3], [-3, -2]]: indefinite
    with pytest.raises(E.IndefiniteHodgeStarError, match="intrinsic_delaunay") as info:
        _orthonormalize(H, s1, "circumcentric")
    assert info.value.indices.tolist() == [2]


def test_intrinsic_checks_skip_quick_runs_and_peers_without_flips():
    from verification.adapters import create
    from verification.checks import Context, select
    from verification.checks.intrinsic import IntrinsicHodgeSpectrum

    assert {c.id for c in select(None)} >= {"intrinsic.hodge_spectrum", "intrinsic.smoothest_nfield"}
    (r,) = IntrinsicHodgeSpectrum().run_study(Context(None, quick=True), create("refimpl"), {})
    assert r.status == "skipped" and "--quick" in r.message
    (r,) = IntrinsicHodgeSpectrum(levels=(1, 2, 3, 4)).run_study(
        Context(None, quick=False), create("libigl"), {})
    assert r.status == "skipped" and "intrinsic_delaunay" in r.message

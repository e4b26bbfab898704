"""n-RoSy / polyvector representations, singularity indices, Poincaré–Hopf, the smoothest field
(sphere spectrum n, 3n+2) and trivial connections (notes Part I §5–§6)."""

from fractions import Fraction

import numpy as np
import pytest

from refimpl import TriMesh, families
from refimpl import face

from _zoo import CLOSED_SHARED  # tests/ is on sys.path


@pytest.fixture(scope="module")
def disk():
    return families.flat_disk(8)


def _planar(m, w, n):
    """Face field whose n-th power in the global (x, y) frame is w(x + iy) at face centroids:
    representative = principal root, rotated into each face frame."""
    c = np.asarray(m.V)[np.asarray(m.F)].mean(axis=1)
    p = w(c[:, 0] + 1j * c[:, 1])
    z = np.abs(p) ** (1 / n) * np.exp(1j * np.angle(p) / n)
    return np.stack([z.real, z.imag, 0 * z.real], 1)


@pytest.mark.parametrize("n,power,expected", [(1, 1, Fraction(1)), (1, -1, Fraction(-1)),
                                              (2, 1, Fraction(1, 2)), (4, -1, Fraction(-1, 4)),
                                              (4, 2, Fraction(1, 2)), (6, 1, Fraction(1, 6))])
def test_index_of_planar_singularities(disk, n, power, expected):
    """(z − c)^power (conjugate if negative) with c at an interior vertex: the n-field has index
    power/n there and 0 at every other interior vertex (hand computation: the power field turns
    once·power around c, not at all around other vertices)."""
    v0 = int(np.argmin(np.linalg.norm(np.asarray(disk.V)[:, :2] - [0.05, 0.02], axis=1)))
    assert not disk.is_boundary_vertex[v0]
    c = disk.V[v0, 0] + 1j * disk.V[v0, 1]
    w = (lambda z: (z - c) ** power) if power > 0 else (lambda z: np.conj(z - c) ** (-power))
    idx = face.singularity_index(disk, _planar(disk, w, n), n)
    assert idx.dtype == object and all(isinstance(x, Fraction) for x in idx)
    assert idx[v0] == expected
    assert all(x == 0 for i, x in enumerate(idx) if i != v0)


def test_boundary_winding_of_a_constant_field(disk):
    """Constant field on a flat disk: no interior singularity, W = χ = 1 (boundary convention)."""
    u = np.tile([1.0, 0.3, 0.0], (disk.n_faces, 1))
    idx = face.singularity_index(disk, u, 1)
    assert sum(idx) == 0
    assert abs(face.boundary_winding(disk, u, 1) - 1.0) < 1e-12
    src = _planar(disk, lambda z: z - 0.011 - 0.007j, 1)
    # source: Σ interior = 1, so W = 0 (the field turns with the boundary tangent)
    assert sum(face.singularity_index(disk, src, 1)) + face.boundary_winding(disk, src, 1) == pytest.approx(1.0, abs=1e-12)


def test_index_errors(disk):
    u = np.tile([1.0, 0.0, 0.0], (disk.n_faces, 1))
    u[3] = 0
    with pytest.raises(face.SingularFieldError):
        face.singularity_index(disk, u, 1)
    with pytest.raises(ValueError):
        face.singularity_index(disk, u, 0)
    with pytest.raises(face.FieldShapeError):
        face.singularity_index(disk, u[:-1], 2)
    with pytest.raises(face.NonTangentFieldError):
        face.singularity_index(disk, np.tile([0.0, 0, 1], (disk.n_faces, 1)), 1)


def test_power_and_polyvector_conversions():
    m = families.icosphere(1)
    rng = np.random.default_rng(0)
    u = face.tangent_projection(m, rng.standard_normal((m.n_faces, 3)))
    z = face.to_complex(m, u)
    for n in (1, 2, 3, 4, 6):
        w = face.to_power(m, u, n)
        assert np.allclose(w, z ** n)
        back = face.to_complex(m, face.from_power(m, w, n))
        # the recovered vector is one of the n representatives
        k = np.angle(back / z) * n / (2 * np.pi)
        assert np.allclose(np.abs(back), np.abs(z)) and np.allclose(k, np.rint(k), atol=1e-9)
        vecs = face.rosy_vectors(m, u, n)
        assert vecs.shape == (m.n_faces, n, 3) and np.allclose(vecs[:, 0], u)
        c = face.rosy_to_polyvector(m, u, n)
        roots = face.polyvector_roots(c)
        # roots of x^n − z^n are the n RoSy vectors
        assert np.allclose(np.sort_complex(np.round(roots, 9)), np.sort_complex(np.round(
            z[:, None] * np.exp(2j * np.pi * np.arange(n) / n), 9)), atol=1e-8)
        assert np.allclose(face.polyvector_from_roots(roots), c, atol=1e-9)
    r = rng.standard_normal((m.n_faces, 3)) + 1j * rng.standard_normal((m.n_faces, 3))
    c = face.polyvector_from_roots(r)
    assert np.allclose(c[:, 0], -np.prod(r, axis=1)) and np.allclose(c[:, 2], -r.sum(axis=1))
    # transporting the coefficients = transporting every root
    ef = np.asarray(m.edge_faces)[face.interior_edges(m)]
    rho = face.levi_civita_connection(m)
    assert np.allclose(face.polyvector_transport(m, c),
                       face.polyvector_from_roots(r[ef[:, 0]] * np.exp(1j * rho)[:, None]))


def test_matchings():
    m = families.icosphere(2)
    u, _ = face.smoothest_field(m, 4)
    match = face.rosy_matching(m, u, 4)
    z = face.to_complex(m, u)
    ef = np.asarray(m.edge_faces)[face.interior_edges(m)]
    rho = face.levi_civita_connection(m)
    moved = z[ef[:, 0]] * np.exp(1j * (rho + np.pi / 2 * match))
    assert np.abs(face.wrap_angle(np.angle(z[ef[:, 1]] / moved))).max() <= np.pi / 4 + 1e-12
    roots = z[:, None] * np.exp(2j * np.pi * np.arange(4) / 4)
    perm = face.polyvector_matching(m, roots)
    # for a RoSy the polyvector matching is the cyclic shift by minus the RoSy matching
    assert np.array_equal(perm, (np.arange(4)[None] - match[:, None]) % 4)


@pytest.mark.parametrize("n", [1, 2, 4, 6])
def test_poincare_hopf_smoothest_on_a_shared_mesh(shared_meshes, n):
    """Σ index = χ for the smoothest n-field (uniform weights: the knight is not Delaunay).
    The other genera run in verification (face.poincare_hopf_smoothest) and with trivial
    connections below."""
    name = "decimated-knight.off"
    chi = CLOSED_SHARED[name].chi
    m = TriMesh.from_file(shared_meshes / name)
    assert m.euler_characteristic == chi and m.n_boundary_loops == 0
    u, lam = face.smoothest_field(m, n, weights="uniform")
    idx = face.singularity_index(m, u, n)
    assert sum(idx, Fraction(0)) == chi
    assert all((x * n).denominator == 1 for x in idx)
    assert lam >= 0


def _fit(h, e):
    return np.polyfit(np.log(h), np.log(e), 1)[0]


@pytest.mark.parametrize("n", [1, 4])
def test_sphere_spectrum_tends_to_n_and_3n_plus_2(n):
    """Smallest cluster (2n+1 members) → n, next (2n+3) → 3n+2 (λ = l(l+1) − n², l = n, n+1);
    relative errors fitted over icosphere levels 1–4: second order in h."""
    hs, e1, e2 = [], [], []
    for L in (1, 2, 3, 4):
        m = families.icosphere(L)
        lam = face.nfield_spectrum(m, n, 4 * n + 4)
        hs.append(m.mean_edge_length)
        e1.append(abs(lam[:2 * n + 1].mean() - n) / n)
        e2.append(abs(lam[2 * n + 1:].mean() - (3 * n + 2)) / (3 * n + 2))
    assert e1[-1] < 3e-3 and e2[-1] < 3e-3
    # at least second order (n = 4, next cluster: 2.19 over levels 2–4, still pre-asymptotic)
    assert _fit(hs[1:], e1[1:]) > 2.0 - 0.15
    assert _fit(hs[1:], e2[1:]) > 2.0 - 0.15
    u, lam0 = face.smoothest_field(families.icosphere(3), n)
    assert np.allclose(np.linalg.norm(u, axis=1), 1.0)
    assert abs(lam0 - n) / n < 0.01


def test_smoothest_field_is_parallel_on_a_flat_torus_like_case():
    """n = 0 energy is the dual scalar Laplacian: constants are in its kernel (nullspace)."""
    m = families.icosphere(2)
    A = face.nfield_energy(m, 0)
    assert np.abs(A @ np.ones(m.n_faces)).max() < 1e-12
    with pytest.raises(face.FaceConnectionError):
        # a sliver-folded hinge is not Delaunay: the DEC weight is undefined
        V = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 0.05, 0], [0.5, -0.05, 0]])
        face.dual_edge_weights(TriMesh(V, np.array([[0, 1, 2], [1, 0, 3]])))


# -- trivial connections -------------------------------------------------------------------------

def _random_singularities(m, n, rng, count):
    """`count` random interior vertices with indices ±1/n, completed to Σ = χ by +1/n's."""
    chi = m.euler_characteristic
    verts = rng.choice(np.flatnonzero(~np.asarray(m.is_boundary_vertex)), count + n * abs(chi) + 4,
                       replace=False)
    sing = {}
    signs = rng.choice([-1, 1], count)
    for v, s in zip(verts[:count], signs):
        sing[int(v)] = Fraction(int(s), n)
    need = Fraction(chi) - sum(sing.values(), Fraction(0))
    step = Fraction(1 if need > 0 else -1, n)
    rest = iter(verts[count:])
    while need != 0:
        sing[int(next(rest))] = step
        need -= step
    return sing


@pytest.mark.parametrize("make,n", [(lambda: families.icosphere(3), 1), (lambda: families.icosphere(3), 4),
                                    (lambda: families.torus(1, .4, 40, 20), 2),
                                    (lambda: families.genus2(0.12), 4),
                                    (lambda: families.annulus(0.5, 1, 6), 1)])
def test_trivial_connection_has_exactly_the_prescribed_singularities(make, n):
    m = make()
    rng = np.random.default_rng(7)
    sing = _random_singularities(m, n, rng, 6)
    if m.n_boundary_loops == 0:
        assert sum(sing.values()) == m.euler_characteristic
    r = face.trivial_connection_solve(m, sing, n)
    idx = face.singularity_index(m, r.field, n)
    want = np.array([Fraction(0)] * m.n_vertices, dtype=object)
    for v, k in sing.items():
        want[v] = k
    interior = ~np.asarray(m.is_boundary_vertex)
    assert list(idx[interior]) == list(want[interior])
    # constraints hold exactly (vertex loops; generators modulo 2π/n with the default h = 0)
    C = face.vertex_incidence(m)
    kappa = np.asarray(m.angle_defects)
    k = np.array([float(x) for x in want])
    assert np.abs((C @ r.adjustment + kappa - 2 * np.pi * k)[interior]).max() < 1e-9
    per = 2 * np.pi / n
    gh = r.generator_holonomy
    assert np.abs(gh - per * np.rint(gh / per)).max(initial=0) < 1e-9
    # minimality in ℓ2: the constraint kernel is exactly the exact dual 1-forms D a (dimension
    # nF − 1 = nEi − rank), so the minimizer is orthogonal to them: Dᵀφ = 0 (co-closed)
    D = face.dual_incidence(m)
    assert np.abs(D.T @ r.adjustment).max() < 1e-9
    # public API shape/semantics
    field, adj = face.trivial_connection(m, sing, n)
    assert field.shape == (m.n_faces, 3) and adj.shape == (len(face.interior_edges(m)),)
    assert np.allclose(adj, r.adjustment)


def test_trivial_connection_dec_norm_differs_but_meets_constraints():
    m = families.icosphere(2)
    sing = {0: 1, 7: 1}
    a = face.trivial_connection_solve(m, sing, 1)
    b = face.trivial_connection_solve(m, sing, 1, norm="circumcentric")
    C = face.vertex_incidence(m)
    assert np.allclose(C @ a.adjustment, C @ b.adjustment, atol=1e-10)
    assert np.sum(a.adjustment ** 2) < np.sum(b.adjustment ** 2)
    w = face.dual_edge_weights(m)
    assert np.sum(b.adjustment ** 2 / w) < np.sum(a.adjustment ** 2 / w)
    D = face.dual_incidence(m)  # optimality of the weighted norm: Dᵀ W⁻¹ φ = 0
    assert np.abs(D.T @ (b.adjustment / w)).max() < 1e-9
    assert np.abs(D.T @ (b.adjustment)).max() > 1e-3


def test_trivial_connection_errors():
    m = families.icosphere(2)
    with pytest.raises(face.IndexSumError) as e:
        face.trivial_connection(m, {0: 1})
    assert e.value.total == 1 and e.value.chi == 2
    with pytest.raises(face.SingularityError):
        face.trivial_connection(m, {0: Fraction(1, 3), 1: Fraction(5, 3)}, n=4)
    with pytest.raises(face.SingularityError):
        face.trivial_connection(m, {10 ** 6: 2})
    with pytest.raises(face.SingularityError):
        face.trivial_connection(m, [(0, 2)])
    with pytest.raises(face.UnrepresentableSingularityError):
        face.trivial_connection(m, {0: 2}, n=4)  # a turn of 16π over 5 dual edges
    d = families.flat_disk(4)
    bv = int(np.flatnonzero(d.is_boundary_vertex)[0])
    with pytest.raises(face.SingularityError):
        face.trivial_connection(d, {bv: 1})
    assert issubclass(face.IndexSumError, ValueError)


@pytest.mark.parametrize("name", [n for n in CLOSED_SHARED if n != "decimated-knight.off"])
def test_poincare_hopf_trivial_connection_on_shared_meshes(shared_meshes, name):
    """Every closed shared mesh of genus 0–4 but decimated-knight: a cross field (n = 4) with
    random valid singularities has exactly those indices, and they sum to χ. The knight's
    1,000 faces are too coarse for these singularities (the least-norm adjustment turns the
    field by more than π across some dual edges, UnrepresentableSingularityError); its
    Poincaré–Hopf is the smoothest-field test above."""
    chi = CLOSED_SHARED[name].chi
    m = TriMesh.from_file(shared_meshes / name)
    sing = _random_singularities(m, 4, np.random.default_rng(11), 4)
    field, _ = face.trivial_connection(m, sing, 4)
    idx = face.singularity_index(m, field, 4)
    assert sum(idx, Fraction(0)) == chi == m.euler_characteristic
    assert {int(v): x for v, x in enumerate(idx) if x != 0} == {v: k for v, k in sing.items() if k != 0}


def test_errata_E21_deviation_sum_needs_the_holonomy():
    """Part I §6 says the deviation angles around a vertex sum to 2πm. They sum to
    2πm − nκ_v: exact modulo 2π after adding nκ_v, and visibly not a multiple of 2π at curved
    vertices without it (icosphere(2): κ_v ≈ 0.06 rad at every vertex)."""
    m = families.icosphere(2)
    for n in (1, 4):
        u, _ = face.smoothest_field(m, n)
        s = face.vertex_incidence(m) @ face.deviation_angles(m, u, n)
        assert np.abs(face.wrap_angle(s + n * m.angle_defects)).max() < 1e-12
        assert np.abs(face.wrap_angle(s)).min() > 0.5 * n * np.abs(m.angle_defects).min()


def test_trivial_connection_closed_and_bounded_components():
    """A closed sphere next to an annulus in one mesh: Poincaré–Hopf is enforced on the closed
    component alone (its redundant vertex row dropped, so the constraint system stays positive
    definite for a Cholesky factorization); indices on the annulus are free."""
    a, b = families.icosphere(2), families.annulus(0.5, 1.0, 8)
    V = np.vstack([a.V, np.asarray(b.V) + [5.0, 0.0, 0.0]])
    F = np.vstack([a.F, np.asarray(b.F) + a.n_vertices])
    m = TriMesh(V, F)
    inner = int(np.flatnonzero(~np.asarray(m.is_boundary_vertex)[a.n_vertices:])[0]) + a.n_vertices
    sing = {0: 1, 5: 1, inner: -1}
    field, adj = face.trivial_connection(m, sing)
    idx = face.singularity_index(m, field, 1)
    want = np.zeros(m.n_vertices, dtype=object)
    want[:] = [Fraction(0)] * m.n_vertices
    for v, k in sing.items():
        want[v] = Fraction(k)
    interior = ~np.asarray(m.is_boundary_vertex)
    assert list(idx[interior]) == list(want[interior])
    with pytest.raises(face.IndexSumError) as e:
        face.trivial_connection(m, {0: 1, inner: 1})  # the sphere alone gets 1, needs χ = 2
    assert e.value.total == 1 and e.value.chi == 2

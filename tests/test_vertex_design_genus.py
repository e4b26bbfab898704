"""Prescribed singularities on genus > 0 (trivial connection with homology-generator rows,
Crane, Desbrun, Schröder 2010) and per-singularity orientation (§4.1, Fig. 14)."""

from fractions import Fraction

import numpy as np
import pytest
import scipy.sparse as sp

from refimpl import TriMesh, families, vertex
from refimpl.sampling import spread_faces
from refimpl.edge import cohomology_generators
from refimpl.vertex.design import _adjusted_operators, smoothest_field_operators


def _singularities(m, n, seed=0):
    """n|χ| indices of sign χ plus a (+1/n, −1/n) pair: Σ = χ."""
    chi = m.euler_characteristic
    k = n * abs(chi)
    fs = spread_faces(m, k + 2, seed=seed)
    s = {f: Fraction(1 if chi >= 0 else -1, n) for f in fs[:k]}
    s[fs[k]] = Fraction(1, n)
    s[fs[k + 1]] = Fraction(-1, n)
    return s


def _measured(m, u, n):
    idx = vertex.singularity_index(m, u, n)
    return {int(f): idx[f] for f in np.flatnonzero(idx != 0)}


def _d0(m):
    E = m.edges
    nE = len(E)
    return sp.csr_matrix((np.r_[-np.ones(nE), np.ones(nE)],
                          (np.r_[np.arange(nE), np.arange(nE)], np.r_[E[:, 0], E[:, 1]])),
                         shape=(nE, m.n_vertices))


@pytest.fixture(scope="module")
def torus():
    return families.torus(1.0, 0.4, 32, 16)


@pytest.mark.parametrize("name,make,k", [
    ("sphere", lambda: families.icosphere(2), 0),
    ("torus", lambda: families.torus(1.0, 0.4, 24, 12), 2),
    ("genus2", lambda: families.genus2(0.2), 4),
    ("disk", lambda: families.flat_disk(6), 0),
    ("annulus", lambda: families.annulus(0.5, 1.0, 6), 1),
])
def test_homology_generators_are_independent_closed_loops(name, make, k):
    m = make()
    g = vertex.homology_generators(m)
    Z = g.cycles
    assert Z.shape == (m.n_edges, k)
    if k == 0:
        return
    assert set(np.unique(Z.toarray())) <= {-1.0, 0.0, 1.0}
    assert abs(_d0(m).T @ Z).max() == 0  # closed chains: no boundary
    # independent in homology: periods of the cohomology basis (closed, non-exact 1-forms of
    # refimpl.edge, a separate tree-cotree construction) form a non-singular k × k matrix
    H = cohomology_generators(m)
    P = H.T @ Z.toarray()
    assert H.shape[1] == k
    assert abs(np.linalg.det(P)) > 0.5  # an integer matrix: |det| ≥ 1 when non-singular
    np.testing.assert_allclose(P, np.rint(P), atol=1e-9)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_trivial_connection_has_trivial_holonomy_on_the_torus(torus, n):
    m = torus
    s = _singularities(m, n)
    tc = vertex.trivial_connection(m, s, n)
    Z = vertex.homology_generators(m).cycles
    phase = n * vertex.edge_transport(m) + tc.xi
    hol = Z.T @ phase / (2 * np.pi)  # recomputed here from the loops
    np.testing.assert_allclose(hol, np.rint(hol), atol=1e-11)
    # every face: holonomy 2π n index (mod 2π) around the face itself
    d1 = sp.csr_matrix((m.face_edge_signs.ravel().astype(float),
                        (np.repeat(np.arange(m.n_faces), 3), m.face_edges.ravel())),
                       shape=(m.n_faces, m.n_edges))
    idx = np.zeros(m.n_faces)
    idx[list(s)] = [float(x) for x in s.values()]
    np.testing.assert_allclose(d1 @ tc.xi + n * vertex.face_curvature(m), 2 * np.pi * n * idx,
                               atol=1e-10)
    # without the generator rows the handle holonomy is not trivial on this configuration
    free = vertex.trivial_connection(m, s, n, generators=False)
    assert np.abs(free.holonomy).max() > 0.3
    assert tc.norm_sq >= free.norm_sq - 1e-9


def test_generator_targets_minimize_the_norm():
    """The chosen windings j give the smallest ‖ξ‖ among j and its 3^k − 1 lattice
    neighbours; norms recomputed by a dense least-norm solve (numpy lstsq)."""
    m = families.torus(1.0, 0.4, 16, 8)
    n = 2
    s = _singularities(m, n)
    tc = vertex.trivial_connection(m, s, n)
    Z = vertex.homology_generators(m).cycles.toarray()
    d1 = sp.csr_matrix((m.face_edge_signs.ravel().astype(float),
                        (np.repeat(np.arange(m.n_faces), 3), m.face_edges.ravel())),
                       shape=(m.n_faces, m.n_edges)).toarray()
    idx = np.zeros(m.n_faces)
    idx[list(s)] = [float(x) for x in s.values()]
    b = 2 * np.pi * n * idx - n * vertex.face_curvature(m)
    hr = n * Z.T @ vertex.edge_transport(m)
    A = np.vstack([d1, Z.T])

    def norm_sq(j):
        x = np.linalg.lstsq(A, np.r_[b, 2 * np.pi * np.asarray(j) - hr], rcond=None)[0]
        np.testing.assert_allclose(A @ x, np.r_[b, 2 * np.pi * np.asarray(j) - hr], atol=1e-8)
        return float(x @ x)

    best = norm_sq(tc.winding)
    assert best == pytest.approx(tc.norm_sq, rel=1e-9)
    for dj in [(a, c) for a in (-1, 0, 1) for c in (-1, 0, 1) if (a, c) != (0, 0)]:
        assert norm_sq(tc.winding + np.array(dj)) > best


@pytest.mark.parametrize("n", [1, 2, 4])
@pytest.mark.parametrize("r", [0.25, 0.4])
def test_torus_family_exact_indices_and_parallel_field(n, r):
    m = families.torus(1.0, r, 40, 20)
    s = _singularities(m, n, seed=n)
    u = vertex.design(m, n, singularities=s)
    assert _measured(m, u, n) == s  # exactly these, no others
    assert sum(vertex.singularity_index(m, u, n), Fraction(0)) == 0  # Poincaré–Hopf, χ = 0
    # the field is the parallel section of the adjusted connection: in the kernel of its
    # Bochner Laplacian to round-off relative to the operator's scale
    xi = vertex.connection_adjustment(m, s, n)
    A, _ = _adjusted_operators(m, n, xi)
    assert np.abs(A @ u).max() <= 1e-11 * abs(A).max() * np.abs(u).max()


def test_without_generator_control_the_field_twists(torus):
    """The face-rows-only adjustment leaves a non-trivial handle holonomy: its smoothest field
    has positive energy (no parallel section); with the generator rows it is zero."""
    m, n = torus, 1
    s = _singularities(m, n)
    area = m.face_areas.sum()
    for gens, positive in ((False, True), (True, False)):
        A, M = _adjusted_operators(m, n, vertex.connection_adjustment(m, s, n, generators=gens))
        _, lam = smoothest_field_operators(A, M, area)
        assert (lam[0] * area > 1e-3) == positive, (gens, lam)


_SHARED_CASES = [(f, n) for f in ("kitten.obj", "eight.off", "3holes.off") for n in (1, 2, 4)] \
    + [("fertility.off", 1), ("fertility.off", 2)]


@pytest.mark.parametrize("fname,n", _SHARED_CASES)
def test_shared_genus_meshes_exact_indices(shared_meshes, fname, n):
    m = TriMesh.from_file(shared_meshes / fname)
    s = _singularities(m, n)
    u = vertex.design(m, n, singularities=s)
    got = _measured(m, u, n)
    assert got == s
    assert sum(got.values(), Fraction(0)) == m.euler_characteristic


def test_fertility_cross_field_is_unrepresentable(shared_meshes):
    """fertility (g = 4, 9k faces) with 26 cross-field singularities: the least-norm
    adjustment exceeds π on some edge (measured 3.2–3.7 rad over 10 placements), so exact
    indices are impossible at this resolution and design says so, naming the edges."""
    m = TriMesh.from_file(shared_meshes / "fertility.off")
    s = _singularities(m, 4)
    tc = vertex.trivial_connection(m, s, 4)
    with pytest.raises(vertex.UnrepresentableSingularityError) as e:
        vertex.design(m, 4, singularities=s)
    assert len(e.value.edges) and np.all(np.abs(tc.xi[e.value.edges]) >= np.pi)


def test_annulus_generator_around_the_hole():
    m = families.annulus(0.5, 1.0, 8)
    c = m.V[m.F].mean(axis=1)
    f1 = int(np.argmin(np.linalg.norm(c - [0.75, 0, 0], axis=1)))
    f2 = int(np.argmin(np.linalg.norm(c - [-0.75, 0, 0], axis=1)))
    s = {f1: Fraction(1, 2), f2: Fraction(1, 2)}  # with boundary the sum is free
    tc = vertex.trivial_connection(m, s, 2)
    assert tc.generators.cycles.shape[1] == 1
    assert abs(tc.holonomy).max() < 1e-11
    u = vertex.design(m, 2, singularities=s)
    assert _measured(m, u, 2) == s


# ---------------------------------------------------------------- orientation (§4.1, Fig. 14)

def _near(m, p):
    c = m.V[m.F].mean(axis=1)
    return int(np.argmax(c @ (np.asarray(p) / np.linalg.norm(p))))


def _loop_orientation(m, u, n, f, index):
    """Orientation from the field's phase along the loop of one-ring vertices around face f,
    in world geometry (independent of refimpl.vertex.basis): for index ±1/n the face-frame
    n-th power behaves like exp(±i φ) times exp(i(n ∓ 1)θ)."""
    F = m.F
    own = set(F[f])
    ring = np.array(sorted(set(F[np.isin(F, list(own)).any(axis=1)].ravel()) - own))
    e1, e2 = m.face_frames[f]
    rel = m.V[ring] - m.V[F[f]].mean(axis=0)
    phi = np.angle(rel @ e1 + 1j * (rel @ e2))
    d = u ** (1.0 / n)
    W = vertex.vertex_to_world(m, d / np.abs(d))[ring]
    z = (W @ e1 + 1j * (W @ e2)) ** n
    sgn = 1 if index > 0 else -1
    per = n - sgn
    c = np.sum(z / np.abs(z) * np.exp(-1j * sgn * phi))
    return np.angle(c) / per, 2 * np.pi / per


def _circ_err(a, b, period):
    return abs(np.angle(np.exp(1j * (a - b) * 2 * np.pi / period))) * period / (2 * np.pi)


@pytest.mark.parametrize("n", [1, 2, 4])
def test_orientation_per_singularity_on_the_sphere(n):
    m = families.icosphere(4)
    if n == 1:  # Fig. 14 a/c: a saddle among three +1's
        s = {_near(m, (0, 0, 1)): 1, _near(m, (0, 0, -1)): 1, _near(m, (1, 0, 0)): 1,
             _near(m, (-1, 0, 0)): (-1, 0.7)}
    elif n == 2:  # Fig. 14 b/d: a trisector (−1/2) with five +1/2's, three of them oriented
        s = {_near(m, (0, 0, 1)): (Fraction(1, 2), 0.3), _near(m, (0, 0, -1)): Fraction(1, 2),
             _near(m, (1, 0, 0)): (Fraction(1, 2), 2.5), _near(m, (-1, 0, 0)): Fraction(1, 2),
             _near(m, (0, 1, 0)): (Fraction(1, 2), 5.0),
             _near(m, (-1, -1, 1)): (Fraction(-1, 2), 1.0)}
    else:
        cube = [(a, b, c) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]
        s = {_near(m, p): (Fraction(1, 4), 0.25 * i) for i, p in enumerate(cube)}
    u = vertex.design(m, n, singularities=s)
    want = {f: Fraction(x[0] if isinstance(x, tuple) else x) for f, x in s.items()}
    assert _measured(m, u, n) == want
    for f, x in s.items():
        if not isinstance(x, tuple):
            continue
        got = vertex.singularity_orientation(m, u, n, [f], [x[0]])[0]
        per = 2 * np.pi / (n - 1 if x[0] > 0 else n + 1)
        assert _circ_err(got, x[1], per) < 1e-9  # ∂u / ∂̄u at the face centroid
        loop, per2 = _loop_orientation(m, u, n, f, x[0])
        assert per2 == pytest.approx(per)
        # the one-ring loop sees the same orientation up to the mesh-scale structure of a
        # face-centred singularity (measured ≤ 1.5° here; it does not shrink under
        # self-similar refinement)
        assert np.degrees(_circ_err(loop, x[1], per)) < 3.0


def test_orientation_rotates_only_the_requested_singularity_on_the_torus(torus):
    m, n = torus, 2
    fs = spread_faces(m, 4, seed=3)
    base = {fs[0]: Fraction(1, 2), fs[1]: Fraction(1, 2), fs[2]: Fraction(-1, 2),
            fs[3]: Fraction(-1, 2)}
    for t0, t1 in ((0.2, 1.1), (0.2, 2.0)):
        s = dict(base)
        s[fs[0]] = (Fraction(1, 2), t0)
        s[fs[2]] = (Fraction(-1, 2), t1)
        u = vertex.design(m, n, singularities=s)
        assert _measured(m, u, n) == base
        got = vertex.singularity_orientation(m, u, n, [fs[0], fs[2]], [Fraction(1, 2),
                                                                       Fraction(-1, 2)])
        assert _circ_err(got[0], t0, 2 * np.pi) < 1e-9
        assert _circ_err(got[1], t1, 2 * np.pi / 3) < 1e-9


def test_orientation_errors():
    m = families.icosphere(3)
    p, q = _near(m, (0, 0, 1)), _near(m, (0, 0, -1))
    with pytest.raises(vertex.SingularitySpecError, match="±1/n") as e:
        vertex.design(m, 1, singularities={p: (1, 0.3), q: 1})  # a +1 vector singularity
    assert list(e.value.faces) == [p]
    with pytest.raises(vertex.SingularitySpecError, match="±1/n"):
        vertex.design(m, 2, singularities={p: (Fraction(2, 2), 0.3), q: 1})
    adj = int(np.flatnonzero(np.isin(m.F, m.F[p]).sum(axis=1) == 2)[0])  # shares an edge
    with pytest.raises(vertex.SingularitySpecError, match="share a vertex") as e:
        vertex.design(m, 2, singularities={p: (Fraction(1, 2), 0.0), adj: (Fraction(1, 2), 1.0),
                                           q: Fraction(1, 2), _near(m, (1, 0, 0)): Fraction(1, 2)})
    assert set(e.value.faces) == {p, adj}
    with pytest.raises(vertex.IndexSumError) as e:
        vertex.design(m, 1, singularities={p: 1})
    assert e.value.total == 1 and e.value.chi == 2
    # orientations with strokes: the stroke solve would override them, so refused (not ignored)
    o1, o2 = _near(m, (1, 0, 0)), _near(m, (-1, 0, 0))
    sing = {p: (Fraction(1, 2), 0.3), q: Fraction(1, 2), o1: Fraction(1, 2), o2: Fraction(1, 2)}
    with pytest.raises(vertex.SingularitySpecError, match="strokes") as e:
        vertex.design(m, 2, singularities=sing, strokes=[m.one_ring(0)[:3]])
    assert list(e.value.faces) == [p]


def test_lattice_choice_small_and_large_k():
    """k ≤ 8: the exact minimizer over the 3^k neighbours of the rounded point (brute force
    here over a wider 5^k box for k = 3); k > 8: coordinate descent ends where no single ±1
    step lowers the cost."""
    from refimpl.cycles import closest_lattice as _closest_lattice

    rng = np.random.default_rng(7)
    for k in (3, 10):
        B = rng.standard_normal((k, k))
        Sinv = B @ B.T + 0.1 * np.eye(k)
        t0, base = rng.uniform(-20, 20, k), rng.uniform(-3, 3, k)

        def cost(j):
            d = 2 * np.pi * np.asarray(j, float) + base - t0
            return float(d @ Sinv @ d)

        j = _closest_lattice(t0, base, Sinv)
        if k == 3:
            j0 = np.rint((t0 - base) / (2 * np.pi))
            box = [j0 + np.array(o) for o in np.ndindex(5, 5, 5)]
            best = min(cost(b - 2) for b in box)
            assert cost(j) <= best + 1e-9 * max(1.0, best)
        for i in range(k):
            for s in (-1, 1):
                J = j.copy()
                J[i] += s
                assert cost(J) >= cost(j) - 1e-9 * max(1.0, cost(j))


def test_parallel_field_is_parallel_on_every_edge(torus):
    m, n = torus, 4
    s = _singularities(m, n)
    xi = vertex.connection_adjustment(m, s, n)
    phase = n * vertex.edge_transport(m) + xi
    u = vertex.parallel_field(m, phase)
    E = m.edges
    resid = np.angle(u[E[:, 1]] * np.conj(u[E[:, 0]]) * np.exp(-1j * phase))
    assert np.abs(resid).max() < 1e-10  # tree edges by construction, the others by flatness
    np.testing.assert_allclose(np.abs(u), 1.0, atol=1e-15)

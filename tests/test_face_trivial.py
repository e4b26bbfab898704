"""refimpl/face/trivial.py: trivial connections (Crane et al. 2010; notes Part I §6), against
a hand-solved tetrahedron and the defining properties on generic meshes.

Already covered elsewhere (not repeated here): measured indices = prescribed on five families
and the closed shared meshes, the vertex rows to 1e-9, Dᵀφ = 0, the DEC norm, the error
cases and a closed + bounded mesh (tests/test_face_connection_rosy.py); least norm over the
lattice of generator targets by brute force with the default h = 0, and relabelling
(tests/test_relabeling.py); scaling (tests/test_units_and_motions.py).
"""

import itertools
from fractions import Fraction

import numpy as np
import pytest

from refimpl import TriMesh, families
from refimpl import face

from _zoo import named  # tests/ is on sys.path

EPS = np.finfo(float).eps

# regular tetrahedron, faces counter-clockwise seen from outside
TET_V = np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]])
TET_F = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])


@pytest.fixture(scope="module")
def tet():
    m = TriMesh(TET_V, TET_F)
    c = np.asarray(m.V)[np.asarray(m.F)].mean(axis=1)
    assert (np.einsum("fi,fi->f", m.face_normals, c) > 0).all()  # the fixture is outward
    return m


def test_tetrahedron_two_plus_one_vectors_hand_solved(tet):
    """n = 1, index +1 at vertices 0 and 1. Every angle defect is 2π − 3·π/3 = π, so the vertex
    rows ask (Cφ)_v = 2πk_v − κ_v = (π, π, −π, −π). C = d0ᵀ (vertex_incidence) and genus 0 has
    no generator rows, so the least-norm φ is d0 a with (d0ᵀd0) a = b; d0ᵀd0 = 4I − 11ᵀ on K4
    and Σb = 0 give a = b/4 = (π, π, −π, −π)/4 and φ_ij = a_j − a_i: 0 on (0,1) and (2,3),
    −π/2 on (0,2), (0,3), (1,2), (1,3). ‖φ‖² = π², max|φ| = π/2."""
    m = tet
    assert [tuple(e) for e in np.asarray(m.edges)] == [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    np.testing.assert_allclose(m.angle_defects, np.pi, atol=8 * EPS)
    r = face.trivial_connection_solve(m, singularities={0: 1, 1: 1}, n=1)
    h = -np.pi / 2
    np.testing.assert_allclose(r.adjustment, [0, h, h, h, h, 0], atol=1e-14)
    assert r.norm_sq == pytest.approx(np.pi ** 2, rel=1e-14)
    assert r.free_norm_sq == pytest.approx(np.pi ** 2, rel=1e-14)
    assert r.max_abs == pytest.approx(np.pi / 2, rel=1e-14)
    assert r.generators.cycles.shape[1] == 0 and r.winding.shape == (0,)
    assert list(face.singularity_index(m, r.field, 1)) == [1, 1, 0, 0]
    field, adj = face.trivial_connection(m, singularities={0: 1, 1: 1})
    np.testing.assert_array_equal(adj, r.adjustment)
    np.testing.assert_allclose(np.linalg.norm(field, axis=1), 1.0, atol=4 * EPS)


def test_tetrahedron_line_field_needs_no_adjustment(tet):
    """n = 2 with index ½ at all four vertices: 2π·½ − κ_v = 0 at every vertex, so φ = 0 and
    the line field is parallel for the Levi-Civita connection itself — four +½ singularities
    summing to χ = 2 (the classical line field of the tetrahedron)."""
    sing = {v: Fraction(1, 2) for v in range(4)}
    r = face.trivial_connection_solve(tet, singularities=sing, n=2)
    assert np.abs(r.adjustment).max() <= 1e-14
    assert list(face.singularity_index(tet, r.field, 2)) == [Fraction(1, 2)] * 4


def test_tetrahedron_index_sum_is_poincare_hopf(tet):
    """Σ k = χ = 2 is required on a closed mesh: the typed error carries the sum and χ."""
    for sing, n, total in [({0: 1}, 1, 1), ({0: 1, 1: 1, 2: 1}, 1, 3),
                           ({v: Fraction(1, 4) for v in range(4)}, 4, 1), ({}, 1, 0)]:
        with pytest.raises(face.IndexSumError) as e:
            face.trivial_connection(tet, singularities=sing, n=n)
        assert e.value.total == total and e.value.chi == 2 and e.value.component is None
        assert "χ = 2" in str(e.value)
        assert isinstance(e.value, face.SingularityError) and isinstance(e.value, ValueError)


# ---------------------------------------------------------------------------------------------
# the defining properties on generic meshes
# ---------------------------------------------------------------------------------------------

def _two_singularities(m, n):
    """+1/n and −1/n at two far-apart interior vertices, plus |χ|·n more of sign(χ)/n on a
    closed mesh so that the indices sum to χ; deterministic (farthest-point sampling)."""
    from refimpl.sampling import spread_vertices

    chi = m.euler_characteristic if m.n_boundary_loops == 0 else 0
    vs = spread_vertices(m, 2 + abs(n * chi))
    sing = {vs[0]: Fraction(1, n), vs[1]: Fraction(-1, n)}
    for v in vs[2:]:
        sing[v] = Fraction(int(np.sign(chi)), n)
    return sing


CASES = [("torus", 1), ("torus", 4), ("genus2", 2), ("sphere", 4), ("annulus", 1)]


@pytest.mark.parametrize("name,n", CASES)
def test_field_is_parallel_across_every_dual_edge(name, n):
    """The returned field is a global section that ρ + φ carries into itself across *every*
    dual edge (tree and cotree alike) up to a symmetry 2π/n: the holonomy of ρ + φ around every
    dual cycle is trivial mod 2π/n. Measured on the field itself (its angles in the face
    frames, from the world vectors), not on the solver's angles."""
    m = named(name)
    sing = _two_singularities(m, n)
    r = face.trivial_connection_solve(m, singularities=sing, n=n)
    z = face.to_complex(m, r.field)
    assert np.abs(np.abs(z) - 1).max() <= 1e-14
    ef = np.asarray(m.edge_faces)[face.interior_edges(m)]
    turn = np.angle(z[ef[:, 1]]) - np.angle(z[ef[:, 0]]) - (face.levi_civita_connection(m)
                                                            + r.adjustment)
    assert np.abs(face.wrap_angle(n * turn)).max() <= 1e-11


@pytest.mark.parametrize("name,n", CASES)
def test_holonomy_around_each_vertex_is_the_prescribed_index(name, n):
    """Around the face loop of every interior vertex the adjusted connection turns by exactly
    2πk_v (no mod): κ_v + (Cφ)_v = 2πk_v, k_v the prescribed index (0 elsewhere); and the
    measured index of the field is k_v wherever max|nφ| < π (checked)."""
    m = named(name)
    sing = _two_singularities(m, n)
    r = face.trivial_connection_solve(m, singularities=sing, n=n)
    assert r.max_abs < np.pi
    k = np.zeros(m.n_vertices)
    for v, x in sing.items():
        k[v] = float(x)
    interior = ~np.asarray(m.is_boundary_vertex)
    hol = np.asarray(m.angle_defects) + face.vertex_incidence(m) @ r.adjustment
    assert np.abs((hol - 2 * np.pi * k)[interior]).max() <= 1e-11
    idx = face.singularity_index(m, r.field, n)
    assert {v: x for v, x in enumerate(idx) if x != 0 and interior[v]} == \
        {v: x for v, x in sing.items() if x != 0}


@pytest.mark.parametrize("n", [1, 4])
def test_prescribed_generator_holonomy_is_met_and_least_norm(n):
    """generator_holonomy h (here nonzero, both generators of the torus): Zᵀ(ρ + φ) ≡ h mod 2π/n,
    the record's holonomy is h, and ‖φ‖ is the least over all admissible lattice targets:
    brute force over 7² targets around the chosen one, each the least-norm solution of the full
    linear system [C; Zᵀ] φ = [b; h − Zᵀρ + 2πj/n] written here."""
    m = named("torus")
    sing = _two_singularities(m, n)
    h = np.array([0.3, -0.7])
    r = face.trivial_connection_solve(m, singularities=sing, n=n, generator_holonomy=h,
                                      check=False)
    Z = face.dual_generators(m).cycles.toarray()
    rho = face.levi_civita_connection(m)
    per = 2 * np.pi / n
    gh = Z.T @ (rho + r.adjustment)
    assert np.abs(face.wrap_angle(n * (gh - h))).max() <= 1e-10
    np.testing.assert_allclose(r.holonomy, h, atol=1e-10)
    C = face.vertex_incidence(m).toarray()[1:]  # one redundant row on the closed torus
    k = np.zeros(m.n_vertices)
    for v, x in sing.items():
        k[v] = float(x)
    b = (2 * np.pi * k - np.asarray(m.angle_defects))[1:]
    A = np.vstack([C, Z.T])
    best = np.inf
    for dj in itertools.product(range(-3, 4), repeat=2):
        rhs = np.concatenate([b, h - Z.T @ rho + per * (r.winding + np.array(dj))])
        phi = np.linalg.lstsq(A, rhs, rcond=None)[0]
        assert np.abs(A @ phi - rhs).max() <= 1e-9
        best = min(best, float(phi @ phi))
    assert r.norm_sq <= best * (1 + 1e-9)
    # a different h is a different connection with the same vertex rows
    r0 = face.trivial_connection_solve(m, singularities=sing, n=n, check=False)
    assert np.abs(r0.adjustment - r.adjustment).max() > 1e-3
    np.testing.assert_allclose(C @ r0.adjustment, C @ r.adjustment, atol=1e-10)


def test_adjustment_is_orthogonal_to_the_constraint_kernel():
    """Least norm ⇔ φ ⟂ ker A for A = [C_int; Zᵀ]. On a closed connected mesh ker A is exactly
    the exact dual 1-forms im D (dimension nF − 1: the vertex rows leave the 2g harmonic
    directions, which the generator rows remove); checked by a dense SVD, then φ ⟂ ker A."""
    m = named("torus")
    r = face.trivial_connection_solve(m, singularities=_two_singularities(m, 1), n=1)
    A = np.vstack([face.vertex_incidence(m).toarray(), face.dual_generators(m).cycles.toarray().T])
    _, s, Vt = np.linalg.svd(A)
    rank = int((s > 1e-10 * s[0]).sum())
    kernel = Vt[rank:]
    assert kernel.shape[0] == m.n_faces - 1
    D = face.dual_incidence(m).toarray()
    assert np.abs(A @ D).max() == 0  # im D ⊂ ker A, exactly (integer matrices)
    assert np.abs(kernel @ r.adjustment).max() <= 1e-10 * np.abs(r.adjustment).max()


def test_unrepresentable_singularity_names_the_dual_edges():
    """Index 2 of a cross field at a valence-5 vertex of a coarse sphere: the five dual edges
    around it must turn by 2π·2 − κ_0 in total, so one carries |φ| ≥ (4π − κ_0)/5 and |4φ| > π.
    The typed error lists exactly the dual edges with |nφ| ≥ π, and check=False returns the
    connection with max_abs reporting it."""
    m = families.icosphere(1)
    sing = {0: 2}
    assert (np.asarray(m.F) == 0).sum() == 5  # valence 5
    with pytest.raises(face.UnrepresentableSingularityError) as e:
        face.trivial_connection(m, singularities=sing, n=4)
    r = face.trivial_connection_solve(m, singularities=sing, n=4, check=False)
    bad = np.flatnonzero(np.abs(4 * r.adjustment) >= np.pi * (1 - 1e-9))
    np.testing.assert_array_equal(np.sort(e.value.edges), bad)
    assert len(bad) > 0 and r.max_abs == pytest.approx(np.abs(4 * r.adjustment).max())
    assert r.max_abs >= np.pi

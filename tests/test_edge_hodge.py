"""Hodge decomposition (Eq. 19) and harmonic dimensions, closed and with boundary."""

import numpy as np
import pytest

from refimpl import TriMesh, families
from refimpl import edge as E

from _zoo import CLOSED_SHARED  # tests/ is on sys.path

EPS = np.finfo(float).eps

CLOSED = {name: t.genus for name, t in CLOSED_SHARED.items()}
# (file, genus, boundary loops) -- from shared/meshes/MANIFEST.md
WITH_BOUNDARY = {"circle.obj": (0, 1), "annulus.obj": (0, 2), "camelhead.off": (0, 1),
                 "lionstatue.obj": (3, 1)}


def _check_harmonic(m, H, boundary):
    s1 = E.star1(m).diagonal()
    free = np.ones(m.n_vertices, bool) if boundary == "tangential" else ~m.is_boundary_vertex
    # un-normalized columns come from generators with unit period (entries O(1)) minus an
    # exact part of the same size: rounding is relative to 1, not to the (smaller) result
    scale = np.maximum(np.abs(H).max(axis=0), 1.0)
    curl = np.abs(E.d1(m) @ H).max(axis=0)
    div = np.abs((E.d0(m).T @ (s1[:, None] * H))[free]).max(axis=0)
    div_scale = (np.abs(E.d0(m)).T @ np.abs(s1[:, None] * H)).max(axis=0)
    assert (curl <= 16 * EPS * scale).all()
    assert (div <= 1e-11 * div_scale).all()
    if boundary == "normal":
        assert np.abs(H[m.is_boundary_edge]).max() == 0.0
    # the columns are independent: their ⋆1-Gram matrix (with |⋆1|) is well conditioned
    G = H.T @ (np.abs(s1)[:, None] * H)
    assert np.linalg.matrix_rank(G) == H.shape[1]


@pytest.mark.parametrize("name", sorted(CLOSED))
def test_harmonic_dimension_2g_on_closed_shared_meshes(shared_meshes, name):
    m = TriMesh.from_file(shared_meshes / name)
    H = E.harmonic_basis(m, orthonormal=False)  # circumcentric ⋆1 may be indefinite here
    assert H.shape == (m.n_edges, 2 * CLOSED[name])
    assert E.harmonic_dimension(m) == 2 * CLOSED[name]
    if H.shape[1]:
        _check_harmonic(m, H, "tangential")


@pytest.mark.parametrize("name", sorted(WITH_BOUNDARY))
@pytest.mark.parametrize("boundary", ["tangential", "normal"])
def test_harmonic_dimension_with_boundary(shared_meshes, name, boundary):
    g, b = WITH_BOUNDARY[name]
    m = TriMesh.from_file(shared_meshes / name, repair_orientation=True)
    H = E.harmonic_basis(m, boundary, orthonormal=False)
    assert H.shape[1] == 2 * g + b - 1
    if H.shape[1]:
        _check_harmonic(m, H, boundary)


@pytest.mark.parametrize("mesh_fn,dim", [
    (lambda: families.icosphere(2), 0), (lambda: families.torus(1, 0.4, 24, 12), 2),
    (lambda: families.genus2(0.15), 4)])
def test_families_closed_dimensions(mesh_fn, dim):
    m = mesh_fn()
    H = E.harmonic_basis(m, orthonormal=False)
    assert H.shape[1] == dim
    if dim:
        _check_harmonic(m, H, "tangential")


def _recover(m, boundary, kind="circumcentric"):
    """Build c = d0 a + δ2 b + H x (+ boundary values) from known parts; decompose; compare."""
    rng = np.random.default_rng(11)
    H = E.harmonic_basis(m, boundary, kind=kind)
    a = rng.normal(size=m.n_vertices)
    b = rng.normal(size=m.n_faces) * m.face_areas
    x = rng.normal(size=H.shape[1])
    ex = E.d0(m) @ a
    co = E.delta2(m, kind) @ b
    rest = np.zeros(m.n_edges)
    if boundary == "normal":
        ex = E.d0(m) @ np.where(m.is_boundary_vertex, 0.0, a)
        co = np.where(m.is_boundary_edge, 0.0, co)
        rest = np.where(m.is_boundary_edge, rng.normal(size=m.n_edges), 0.0)
    h = H @ x
    c = ex + co + h + rest
    dec = E.hodge_decomposition(m, c, boundary, kind)
    tol = 1e-9 * np.abs(c).max()
    assert np.abs(dec.exact - ex).max() <= tol
    assert np.abs(dec.coexact - co).max() <= tol
    assert np.abs(dec.harmonic - h).max() <= tol
    assert np.abs(dec.boundary_part - rest).max() == 0.0
    assert np.abs(dec.exact + dec.coexact + dec.harmonic + dec.boundary_part - c).max() <= tol
    assert np.abs(E.d0(m) @ dec.alpha - dec.exact).max() <= tol
    s1 = E.star1(m, kind).diagonal()
    parts = [dec.exact, dec.coexact, dec.harmonic]
    norm = np.sqrt(c @ (s1 * c))
    for i in range(3):
        for j in range(i):
            assert abs(parts[i] @ (s1 * parts[j])) <= 1e-9 * norm ** 2
    return dec


def test_decomposition_genus2():
    dec = _recover(families.genus2(0.15), "tangential", kind="barycentric")
    assert dec.alpha.shape == (dec.alpha.size,) and dec.beta.ndim == 1


def test_decomposition_torus_and_potentials():
    m = families.torus(1, 0.4, 24, 12)  # obtuse on the inner side: circumcentric ⋆1 < 0
    dec = _recover(m, "tangential", kind="barycentric")
    assert abs(dec.alpha.mean()) < 1e-12 * np.abs(dec.alpha).max()  # pinned, then projected
    assert abs(dec.beta.sum()) < 1e-12 * np.abs(dec.beta).sum()
    # co-exact part is δ2 β with the returned β
    assert np.abs(E.delta2(m, "barycentric") @ dec.beta - dec.coexact).max() < 1e-10 * np.abs(dec.coexact).max()


@pytest.mark.parametrize("boundary", ["tangential", "normal"])
def test_decomposition_annulus_both_conditions(boundary):
    m = families.annulus(0.5, 1.0, 6)
    # Delaunay inside, but boundary edges facing obtuse angles have ⋆1 < 0 (circumcentric)
    assert (E.star1(m).diagonal()[m.is_boundary_edge] < 0).any()
    _recover(m, boundary, kind="barycentric")


def test_sphere_has_no_harmonic_part():
    m = families.icosphere(2)
    rng = np.random.default_rng(3)
    dec = E.hodge_decomposition(m, rng.normal(size=m.n_edges))
    assert np.abs(dec.harmonic).max() <= 1e-10


def test_indefinite_star_is_reported(shared_meshes):
    """(Issue 17: the circumcentric decomposition and orthonormal harmonic basis used to be
    refused here because single entries of ⋆1 are ≤ 0; both are defined, since the harmonic
    Gram matrix Hᵀ⋆1H is positive definite, and are now computed: the refusal is tested where
    the Gram matrix is indefinite, in tests/test_intrinsic.py.)"""
    m = TriMesh.from_file(shared_meshes / "3holes.off")  # genus 3, not Delaunay
    s1 = E.star1(m).diagonal()
    assert (s1 <= 0).sum() > 0
    rng = np.random.default_rng(0)
    c = rng.normal(size=m.n_edges)
    Hc = E.harmonic_basis(m, orthonormal=True)
    assert Hc.shape[1] == 6
    assert np.abs(Hc.T @ (s1[:, None] * Hc) - np.eye(6)).max() <= 1e-12
    dc = E.hodge_decomposition(m, c)
    scale = (abs(E.d0(m)).T @ np.abs(s1 * c)).max()
    assert np.abs(E.d1(m) @ dc.harmonic).max() <= 1e-12 * np.abs(c).max()
    assert np.abs(E.d0(m).T @ (s1 * dc.harmonic)).max() <= 1e-12 * scale
    assert np.abs(E.d0(m).T @ (s1 * dc.coexact)).max() <= 1e-12 * scale
    # co-exact = ⋆1⁻¹ d1ᵀ ⋆2 β where ⋆1 ≠ 0: ⋆1 coexact = d1ᵀ (β / |t|) on every edge
    gam = dc.beta / np.asarray(m.face_areas)
    assert np.abs(s1 * dc.coexact - E.d1(m).T @ gam).max() <= 1e-10 * np.abs(s1 * c).max()
    assert np.abs(dc.exact - E.d0(m) @ dc.alpha).max() <= 1e-12 * np.abs(c).max()
    assert np.abs(dc.exact + dc.coexact + dc.harmonic - c).max() <= 1e-12 * np.abs(c).max()
    assert np.abs(dc.harmonic - Hc @ (Hc.T @ (s1 * dc.harmonic))).max() \
        <= 1e-10 * np.abs(dc.harmonic).max()
    # the barycentric star is always positive: the decomposition works
    dec = E.hodge_decomposition(m, c, kind="barycentric")
    # (exact + coexact + harmonic = c holds by construction: h is the remainder.) What can
    # fail: the remainder is closed and co-closed, lies in the span of the 6 harmonic basis
    # fields, and is not zero (a random c has a harmonic part on genus 3).
    s1b = E.star1(m, "barycentric").diagonal()
    h = dec.harmonic
    assert np.abs(E.d1(m) @ h).max() <= 1e-12 * np.abs(c).max()
    assert np.abs(E.d0(m).T @ (s1b * h)).max() <= 1e-12 * (abs(E.d0(m)).T @ np.abs(s1b * c)).max()
    H = E.harmonic_basis(m, kind="barycentric")
    assert H.shape[1] == 6
    assert np.abs(h - H @ (H.T @ (s1b * h))).max() <= 1e-10 * np.abs(h).max()
    assert np.abs(h).max() > 1e-2 * np.abs(c).max()

"""Discrete exterior calculus on a triangle mesh: d0, d1, the Hodge stars and the
codifferentials (notes Part II §3.1).

Cochains (discrete forms) are plain float64 arrays: a 0-form is (nV,) (values at vertices),
a 1-form is (nE,) (line integrals along the canonical edges ``mesh.edges[e] = (i, j)``,
``i < j``, i.e. *integrated* values in length × field units), a 2-form is (nF,) (integrals
over the faces, CCW seen from outside).

Sign conventions (frozen in chapter 00 and DESIGN.md):

* ``d0[e, j] = +1``, ``d0[e, i] = -1`` for ``e = (i, j)``: ``(d0 f)_e = f_j - f_i``;
* ``d1[f, e] = mesh.face_edge_signs`` (+1 where face f walks e from i to j).

Hodge stars are diagonal CSR matrices ("ratio of dual to primal volume"), in three kinds:

* ``"circumcentric"``: the DEC stars of the notes, ``⋆0 = |v*|`` (signed Voronoi areas),
  ``⋆1 = |e*|/|e| = (cot α + cot β)/2`` (one cotangent on a boundary edge), ``⋆2 = 1/|t|``.
  Can be zero or negative on non-Delaunay meshes (then it is not an inner product);
  positive on the intrinsic Delaunay triangulation (:func:`refimpl.intrinsic_delaunay`).
* ``"barycentric"``: ``⋆0 = a_i`` (a third of the one-ring area), ``⋆1 = 2 a_e / |e|²`` with
  ``a_e`` a third of the areas of the faces at e (the notes' lumped edge area; the dual edge
  length ``2 a_e/|e|`` makes ``½|e||e*| = a_e``), ``⋆2 = 1/|t|``. Always positive.
* ``"whitney"`` (⋆1 only): the Galerkin mass of the Whitney 1-forms, ``∫ W_a · W_b dA``, a
  sparse symmetric positive definite (not diagonal) matrix assembled from the kernel that
  ``chapters/02_edge_based.py`` derives and emits to :mod:`refimpl._generated.whitney`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from ..cycles import edge_vertex_incidence, face_edge_incidence
from ..linalg import diag_csr
from .errors import IndefiniteHodgeStarError
from .whitney import whitney_mass_matrix

__all__ = ["d0", "d1", "star0", "star1", "star2", "delta1", "delta2", "STAR_KINDS",
           "diagonal", "check_positive", "check_invertible", "star_rounding", "STAR_RTOL"]

STAR_KINDS = ("circumcentric", "barycentric")
STAR1_KINDS = STAR_KINDS + ("whitney",)


def diagonal(values: np.ndarray) -> sps.csr_matrix:
    """Real diagonal CSR matrix with the given diagonal (:func:`refimpl.linalg.diag_csr`)."""
    return diag_csr(values, np.float64)


def d0(mesh) -> sps.csr_matrix:
    """Exterior derivative on 0-forms (the transposed vertex-edge incidence, ∂¹ᵀ).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (nE, nV), entries ±1 (dimensionless)
        ``(d0 f)_e = f_j − f_i`` for ``mesh.edges[e] = (i, j)``, i < j: the line integral of
        ∇f along the oriented edge (notes Part II §3.1, ``d0 ≡ ∇``). Two entries per row.
    """
    return edge_vertex_incidence(mesh)


def d1(mesh) -> sps.csr_matrix:
    """Exterior derivative on 1-forms (the transposed edge-face incidence, ∂²ᵀ).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (nF, nE), entries ±1
        ``(d1 c)_f = Σ_k face_edge_signs[f, k] · c[face_edges[f, k]]``: the circulation of c
        around face f, counter-clockwise seen from outside (notes Part II §3.1,
        ``d1 ≡ ∇×``). Three entries per row, sorted by edge index. ``d1 @ d0 = 0``.
    """
    return face_edge_incidence(mesh)


def _check_kind(kind: str, allowed) -> None:
    if kind not in allowed:
        raise ValueError(f"unknown Hodge star kind {kind!r}; valid kinds: {', '.join(allowed)}")


def star0_diagonal(mesh, kind: str = "circumcentric") -> np.ndarray:
    """(nV,) diagonal of ⋆0 (area units): signed Voronoi areas or barycentric areas a_i."""
    _check_kind(kind, STAR_KINDS)
    return np.asarray(mesh.circumcentric_areas if kind == "circumcentric" else mesh.barycentric_areas)


def star1_diagonal(mesh, kind: str = "circumcentric") -> np.ndarray:
    """(nE,) diagonal of ⋆1 (dimensionless): (cot α + cot β)/2 or 2 a_e / |e|²."""
    _check_kind(kind, STAR_KINDS)
    fe = np.asarray(mesh.face_edges).ravel()
    if kind == "circumcentric":
        w = 0.5 * np.asarray(mesh.cotangents).ravel()
        return np.bincount(fe, weights=w, minlength=mesh.n_edges)
    a_e = np.bincount(fe, weights=np.repeat(np.asarray(mesh.face_areas) / 3.0, 3),
                      minlength=mesh.n_edges)
    return 2.0 * a_e / np.asarray(mesh.edge_lengths) ** 2


def star0(mesh, kind: str = "circumcentric") -> sps.csr_matrix:
    """Hodge star on 0-forms, (nV, nV) diagonal CSR, area units: ``(⋆0)_vv = |v*|/|v|`` with
    |v| = 1 (notes Part II §3.1). ``kind`` is ``"circumcentric"`` (signed Voronoi dual areas;
    can be ≤ 0 near obtuse triangles) or ``"barycentric"`` (a third of the one-ring area)."""
    return diagonal(star0_diagonal(mesh, kind))


def star1(mesh, kind: str = "circumcentric") -> sps.csr_matrix:
    """Hodge star on 1-forms, (nE, nE) CSR, dimensionless (notes Part II §3.1).

    * ``"circumcentric"``: diagonal ``|e*|/|e| = (cot α_e + cot β_e)/2`` (one term on a
      boundary edge). Zero or negative on non-Delaunay edges: the L2 inner product
      ``⟨a, b⟩ = aᵀ ⋆1 b`` is then indefinite.
    * ``"barycentric"``: diagonal ``2 a_e / |e|²`` (always positive).
    * ``"whitney"``: the Whitney Galerkin mass ``∫_M W_a · W_b dA`` (SPD, up to 5 entries per
      row: an edge couples with the other edges of its one or two faces).
    """
    _check_kind(kind, STAR1_KINDS)
    if kind == "whitney":
        return whitney_mass_matrix(mesh)
    return diagonal(star1_diagonal(mesh, kind))


def star2(mesh, kind: str = "circumcentric") -> sps.csr_matrix:
    """Hodge star on 2-forms, (nF, nF) diagonal CSR, units 1/area: ``(⋆2)_tt = 1/|t|``
    (|t*| = 1). Equal for every kind (it is also the Galerkin mass of the constant Whitney
    2-form basis 1/|t|)."""
    _check_kind(kind, STAR1_KINDS)
    return diagonal(1.0 / np.asarray(mesh.face_areas))


# STAR_RTOL and star_rounding live in refimpl.geometry: the face-based DEC weights use them too.
from ..geometry import REMEDY, STAR_RTOL, star_rounding  # noqa: E402


def _refuse(values, bad, tol, what, need):
    neg = int((values[bad] < -tol[bad]).sum())
    shown = ", ".join(map(str, bad[:8].tolist())) + (" ..." if len(bad) > 8 else "")
    raise IndefiniteHodgeStarError(
        f"{what} has {len(bad)} entries {need} ({neg} negative, {len(bad) - neg} zero to "
        f"rounding; elements {shown}). The circumcentric stars are not positive on "
        f"non-Delaunay meshes: {REMEDY}.", bad)


def _refuse_nonfinite(values, what):
    bad = np.flatnonzero(~np.isfinite(values))
    if len(bad):
        shown = ", ".join(map(str, bad[:8].tolist())) + (" ..." if len(bad) > 8 else "")
        raise IndefiniteHodgeStarError(
            f"{what} has {len(bad)} entries that are not finite (elements {shown}); the "
            "element geometry overflowed: rescale the mesh (see refimpl.errors.MeshScaleError "
            "for the range of edge lengths the kernels support).", bad)


def check_positive(values: np.ndarray, what: str, tol=0.0) -> None:
    """Raise :class:`IndefiniteHodgeStarError` if a diagonal star has entries ``≤ tol`` (an
    inner product is needed: entries within rounding of zero, ``|x| ≤ tol``, count as 0) or
    entries that are not finite."""
    values = np.asarray(values)
    _refuse_nonfinite(values, what)
    tol = np.broadcast_to(np.asarray(tol, dtype=np.float64), values.shape)
    bad = np.flatnonzero(~(values > tol))
    if len(bad):
        _refuse(values, bad, tol, what, "<= 0")


def check_invertible(values: np.ndarray, what: str, tol=0.0) -> None:
    """Raise :class:`IndefiniteHodgeStarError` if a diagonal star has entries that are zero to
    rounding (``|x| ≤ tol``) or not finite: the only case in which its inverse does not exist.
    Negative entries are invertible (the adjoints are then taken in an indefinite form)."""
    values = np.asarray(values)
    _refuse_nonfinite(values, what)
    tol = np.broadcast_to(np.asarray(tol, dtype=np.float64), values.shape)
    bad = np.flatnonzero(~(np.abs(values) > tol))
    if len(bad):
        _refuse(values, bad, tol, what, "that are zero (not invertible)")


def delta1(mesh, kind: str = "circumcentric") -> sps.csr_matrix:
    """Codifferential on 1-forms, ``δ1 = ⋆0⁻¹ d0ᵀ ⋆1``, (nV, nE) CSR, units 1/area.

    The L2 adjoint of d0: ``⟨d0 f, c⟩_⋆1 = ⟨f, δ1 c⟩_⋆0``. With these signs ``δ1 ∘ d0 =
    ⋆0⁻¹ L`` (L the PSD cotan Laplacian), i.e. δ1 is **minus** the divergence (it is
    ``δ = −∇·``, positive at sinks, as in notes Part II §4.2). Raises
    :class:`IndefiniteHodgeStarError` if ⋆0 has entries that are zero to rounding (negative
    entries, near very obtuse triangles, are inverted: δ1 is then the adjoint in the indefinite
    form ⋆0; on the intrinsic Delaunay mesh every entry is positive).
    """
    s0 = star0_diagonal(mesh, kind)
    check_invertible(s0, f"{kind} star0", star_rounding(mesh, 0, kind))
    s1 = star1_diagonal(mesh, kind)
    return (diagonal(1.0 / s0) @ d0(mesh).T.tocsr() @ diagonal(s1)).tocsr()


def delta2(mesh, kind: str = "circumcentric") -> sps.csr_matrix:
    """Codifferential on 2-forms, ``δ2 = ⋆1⁻¹ d1ᵀ ⋆2``, (nE, nF) CSR, units 1/area.

    The L2 adjoint of d1: ``⟨d1 c, β⟩_⋆2 = ⟨c, δ2 β⟩_⋆1``. ``δ2 β`` is the rotated gradient
    of the dual 0-form β/|t| (a co-exact, divergence-free 1-form). Raises
    :class:`IndefiniteHodgeStarError` if ⋆1 has entries that are zero to rounding (a right
    angle opposite a boundary edge, a cyclic hinge); negative entries (non-Delaunay edges) are
    inverted.
    """
    s1 = star1_diagonal(mesh, kind)
    check_invertible(s1, f"{kind} star1", star_rounding(mesh, 1, kind))
    return (diagonal(1.0 / s1) @ d1(mesh).T.tocsr() @ star2(mesh)).tocsr()

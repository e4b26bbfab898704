"""Scalar (0-form) operators on vertices: the cotan Laplacian and mass matrices.

Both are assembled from the P1 element kernels that ``chapters/00_conventions.py``
derives in sympy and emits to :mod:`refimpl._generated.p1`.

Conventions (chapter 00): the Laplacian is positive semi-definite, i.e.
``L = -igl.cotmatrix(V, F)``; matrices are ``scipy.sparse.csr_matrix`` with sorted
indices, applied with ``@``; vertex ``i`` is row/column ``i``.

Meshes are duck-typed: anything with ``V`` (nV, 3) float64, ``F`` (nF, 3) int64
(counter-clockwise seen from outside), ``edges`` (nE, 2) canonical ``i < j`` in
lexicographic order and ``face_edges`` (nF, 3) (local edge k opposite corner k)
works; :class:`refimpl.TriMesh` provides all four.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from ._generated import p1
from .geometry import corner_positions, cotangents_from, face_metric
from .linalg import diag_csr
from .topology import NEXT, PREV, vertex_csr_pattern

__all__ = ["cotan_laplacian", "cotan_laplacian_fast", "mass_matrix", "vertex_pattern",
           "MASS_KINDS"]

MASS_KINDS = ("galerkin", "barycentric", "circumcentric", "mixed")



def _corners(mesh) -> np.ndarray:
    return corner_positions(mesh, layouts=True)


_BLOCK = 16384  # faces per block for per-corner kernels (the kernels' own chunk size)


def _per_corner(mesh, kernel) -> np.ndarray:
    """(nF, 3) values of a per-corner kernel of the corner positions, evaluated block by block
    (gather a block of V[F], run the kernel on it): the (nF, 3, 3) corner array is never
    materialized, which saves its allocation and a pass through memory. A loop over blocks
    of faces, not over faces; identical to ``kernel(_corners(mesh))`` (tested)."""
    if getattr(mesh, "is_intrinsic", False):
        return kernel(np.asarray(mesh.face_layouts))
    V = np.asarray(mesh.V, dtype=np.float64)
    F = np.asarray(mesh.F)
    out = np.empty(F.shape)
    for s in range(0, len(F), _BLOCK):
        out[s:s + _BLOCK] = kernel(np.take(V, F[s:s + _BLOCK], axis=0))
    return out


def _metric(mesh):
    """Squared opposite-edge lengths (nF, 3) and areas (nF,): the mesh's cached arrays, or,
    for a bare (V, F) mesh, the same formulas as TriMesh (so both routes agree bitwise)."""
    l2 = getattr(mesh, "local_edge_lengths_squared", None)
    area = getattr(mesh, "face_areas", None)
    if l2 is None or area is None:
        _, l2, area, _ = face_metric(np.asarray(mesh.V, dtype=np.float64), np.asarray(mesh.F))
    return l2, area


def _n_vertices(mesh) -> int:
    if getattr(mesh, "is_intrinsic", False):
        return int(mesh.n_vertices)
    return int(np.asarray(mesh.V).shape[0])


def vertex_pattern(mesh):
    """(indptr, indices, source) of :func:`refimpl.topology.vertex_csr_pattern`: cached on a
    TriMesh, computed from ``mesh.edges`` for a duck-typed mesh."""
    pattern = getattr(mesh, "_vertex_pattern", None)
    if pattern is None:
        pattern = vertex_csr_pattern(np.asarray(mesh.edges), _n_vertices(mesh))
    return pattern


def _element_entries(n_faces: int, element) -> tuple[np.ndarray, np.ndarray]:
    """Off-diagonal and diagonal entries of symmetric 3x3 element matrices, block by block.

    ``element(s, e)`` returns the (e - s, 3, 3) element matrices of faces s..e-1. Returns
    ``(off, diag)``, both (nF, 3): ``off[f, k] = K_f[k+1, k+2]`` (the entry of local edge k)
    and ``diag[f, k] = K_f[k, k]``. Blocks of ``_BLOCK`` faces keep each (b, 3, 3) block in
    cache instead of materializing all nF of them. A loop over blocks, not over faces.
    """
    off = np.empty((n_faces, 3))
    diag = np.empty((n_faces, 3))
    for s in range(0, n_faces, _BLOCK):
        e = min(s + _BLOCK, n_faces)
        flat = element(s, e).reshape(e - s, 9)
        # K[NEXT[k], PREV[k]] for k = 0, 1, 2 is flat column 3 NEXT[k] + PREV[k] = 5, 6, 1
        # (mode="clip": the indices are constant and valid; with out= the default "raise"
        # mode buffers the output and is about 3x slower)
        np.take(flat, [5, 6, 1], axis=1, out=off[s:e], mode="clip")
        np.take(flat, [0, 4, 8], axis=1, out=diag[s:e], mode="clip")
    return off, diag


def _assemble_symmetric(mesh, off: np.ndarray, diag: np.ndarray) -> sps.csr_matrix:
    """Sum symmetric element matrices, given by their entries per local edge ``off`` and per
    corner ``diag`` (both (nF, 3), see :func:`_element_entries`), into an (nV, nV) CSR matrix.

    Each undirected edge receives the entries of the local edges that map to it (one
    bincount over ``face_edges``), each vertex its diagonal entries (one bincount over ``F``);
    the values are then laid out directly in the mesh's precomputed CSR structure (sorted
    column indices, no duplicates: no COO conversion, no sort, no sparse additions).
    """
    F = np.asarray(mesh.F)
    face_edges = np.asarray(mesh.face_edges)
    n = _n_vertices(mesh)
    n_e = len(np.asarray(mesh.edges))
    per_edge = np.bincount(face_edges.ravel(), weights=off.ravel(), minlength=n_e)
    per_vertex = np.bincount(F.ravel(), weights=diag.ravel(), minlength=n)
    indptr, indices, source = vertex_pattern(mesh)
    data = np.take(np.concatenate([per_vertex, per_edge]), source)
    # Fresh index arrays per matrix: the cached pattern is read-only and shared.
    out = sps.csr_matrix((data, indices.copy(), indptr.copy()), shape=(n, n))
    out.has_sorted_indices = True  # by construction (tested against scipy's own sort)
    return out


def cotan_laplacian(mesh, *, fast: bool = True) -> sps.csr_matrix:
    """Conforming (P1) cotan Laplacian, positive semi-definite.

    Notes Part I §3, Eq. 11: ``(L f)_i = Σ_j ½ (cot α_ij + cot β_ij)(f_i − f_j)``, the
    stiffness matrix ``∫ ∇φ_i · ∇φ_j dA`` of the hat functions.

    Reference form (the code below, as a student reads Eq. 11): corner k of face t has the
    angle θ_k opposite its local edge k, which joins the vertices ``i = F[t, k+1]`` and
    ``j = F[t, k+2]``. Each such (face, corner) adds the triplets ``+½ cot θ_k`` at (i, i)
    and (j, j) and ``−½ cot θ_k`` at (i, j) and (j, i); summing the triplets (the COO → CSR
    conversion adds duplicates) collects the two cotangents α_ij, β_ij of an interior edge and
    the one of a boundary edge. The cotangents come from the squared edge lengths ℓ and the
    area, ``cot θ_k = (ℓ_{k+1} + ℓ_{k+2} − ℓ_k) / (4|t|)``
    (:func:`refimpl.geometry.cotangents_from`).

    ``fast=True`` (the default) gives the same matrix to rounding (tested) from
    :func:`cotan_laplacian_fast`: the generated element kernel ``p1_stiffness_from_lengths``
    of chapter 00 evaluated block by block, laid out in the mesh's precomputed CSR pattern
    (no triplets, no sort).

    Parameters
    ----------
    mesh : TriMesh (or intrinsic mesh), or a duck-typed mesh with ``V``, ``F``, ``edges``,
        ``face_edges``.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (nV, nV), float64, sorted indices
        Symmetric, ``L @ 1 = 0``, ``fᵀ L f = ∫ |∇f|² dA ≥ 0`` (twice the Dirichlet
        energy). Off-diagonal entries are ``−½(cot α + cot β)`` (negative on a
        Delaunay mesh); dimensionless (scale-invariant in 2D). Equals
        ``-igl.cotmatrix(V, F)``. On a boundary edge only the one existing angle
        contributes (natural, i.e. Neumann, boundary condition).
    """
    if fast:
        return cotan_laplacian_fast(mesh)
    F = np.asarray(mesh.F)
    l2, area = _metric(mesh)
    half_cot = 0.5 * cotangents_from(l2, area)  # (nF, 3): ½ cot θ_k for local edge k
    i, j = F[:, NEXT], F[:, PREV]  # the end points of local edge k
    rows = np.concatenate([i, j, i, j], axis=None)
    cols = np.concatenate([j, i, i, j], axis=None)
    vals = np.concatenate([-half_cot, -half_cot, half_cot, half_cot], axis=None)
    n = _n_vertices(mesh)
    L = sps.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()
    L.sort_indices()
    return L


def cotan_laplacian_fast(mesh) -> sps.csr_matrix:
    """:func:`cotan_laplacian` from the generated element stiffness
    ``∫_t ∇φ_i · ∇φ_j dA`` (kernel ``p1_stiffness_from_lengths`` on the mesh's cached squared
    edge lengths and areas; its off-diagonal entries are ``−½ cot`` of the opposite angle),
    summed per edge and per vertex and laid out in the mesh's precomputed CSR pattern."""
    l2, area = _metric(mesh)
    # The intrinsic kernel reuses the mesh's cached metric (no second pass over V[F]).
    off, diag = _element_entries(
        len(l2), lambda s, e: p1.p1_stiffness_from_lengths(l2[s:e], area[s:e]))
    return _assemble_symmetric(mesh, off, diag)


def mass_matrix(mesh, kind: str) -> sps.csr_matrix:
    """Vertex mass matrix (the inner product of P1 / vertex functions).

    Parameters
    ----------
    mesh : TriMesh or duck-typed mesh with ``V``, ``F`` (and ``edges``,
        ``face_edges`` for ``"galerkin"``).
    kind : {"galerkin", "barycentric", "circumcentric", "mixed"} (the dual-area vocabulary of
        :mod:`refimpl.geometry`)
        * ``"galerkin"``: the consistent P1 mass ``M_ij = ∫ φ_i φ_j dA``, per face
          ``|t|/12 · [[2,1,1],[1,2,1],[1,1,2]]`` (kernel ``p1_mass``); sparse with
          the Laplacian's pattern. This is the ``⟨⟨·,·⟩⟩`` of vertex functions that
          makes ``fᵀ L f = ∫|∇f|²`` a Galerkin pair (notes Part I §2–3).
        * ``"barycentric"``: diagonal, ``a_i = Σ_{t ∋ i} |t|/3`` (the row sums of
          the Galerkin mass, kernel ``p1_lumped_mass``);
          ``igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_BARYCENTRIC)``.
        * ``"circumcentric"``: diagonal, signed circumcentric dual areas
          ``Σ_t (|e_{k+1}|² cot θ_{k+1} + |e_{k+2}|² cot θ_{k+2}) / 8`` — the DEC
          Hodge star ``⋆0`` of notes Part II (kernel
          ``circumcentric_areas_from_lengths`` on the cached squared edge lengths
          ``ℓ`` and areas: ``(ℓ_{k+1} d_{k+1} + ℓ_{k+2} d_{k+2}) / (16|t|)`` with
          corner dot products ``d_k = (ℓ_{k+1} + ℓ_{k+2} − ℓ_k)/2``);
          entries can be ≤ 0 near obtuse triangles (then it is not a valid mass).
        * ``"mixed"``: diagonal, the mixed Voronoi area of Meyer et al. 2003
          ("Discrete differential-geometry operators for triangulated
          2-manifolds"): circumcentric on non-obtuse faces; on a face obtuse at
          corner k (``d_k < 0``), ``|t|/2`` to k and ``|t|/4`` to the others
          (kernel ``mixed_voronoi_areas_from_lengths``; an exact right angle is
          not obtuse); always positive; equals
          ``igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI)``.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (nV, nV), float64
        Symmetric, area units (length²); every kind sums (over all entries) to
        the total surface area.

    Raises
    ------
    ValueError
        For a ``kind`` not in :data:`MASS_KINDS` (``"voronoi"`` included: it names the signed
        circumcentric areas in some libraries and Meyer's mixed ones in libigl, so the message
        asks which).
    """
    if kind not in MASS_KINDS:
        hint = (" ('voronoi' is ambiguous: 'circumcentric' for the signed dual areas, 'mixed' for "
                "libigl's MASSMATRIX_TYPE_VORONOI)" if kind == "voronoi" else "")
        raise ValueError(f"unknown mass matrix kind {kind!r}; valid kinds: "
                         f"{', '.join(MASS_KINDS)}{hint}")
    if kind == "galerkin":
        P = _corners(mesh)
        return _assemble_symmetric(mesh, *_element_entries(len(P),
                                                           lambda s, e: p1.p1_mass(P[s:e])))
    F = np.asarray(mesh.F)
    if kind == "barycentric":
        per_corner = _per_corner(mesh, p1.p1_lumped_mass)
    else:
        # The dual areas are metric: evaluated on the mesh's cached squared lengths and areas
        # (no second gather of the corner positions; also covers intrinsic meshes).
        kernel = {"circumcentric": p1.circumcentric_areas_from_lengths,
                  "mixed": p1.mixed_voronoi_areas_from_lengths}[kind]
        per_corner = kernel(*_metric(mesh))
    return diag_csr(np.bincount(F.ravel(), weights=per_corner.ravel(),
                                 minlength=_n_vertices(mesh)))

"""The 1-form Hodge Laplacian of notes Part II Eq. 17 (row structure: Eq. 18)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from .dec import check_positive, d0, d1, diagonal, star0_diagonal, star1_diagonal

__all__ = ["hodge_laplacian_1", "BOUNDARY_CONDITIONS"]

BOUNDARY_CONDITIONS = ("tangential", "normal", "free")


def check_boundary(boundary: str) -> None:
    if boundary not in BOUNDARY_CONDITIONS:
        raise ValueError(f"unknown boundary condition {boundary!r}; valid: "
                         f"{', '.join(BOUNDARY_CONDITIONS)}")


def hodge_laplacian_1(mesh, kind: str = "circumcentric", boundary: str = "tangential"
                      ) -> sps.csr_matrix:
    """Weak 1-form Hodge Laplacian ``M = d1ᵀ ⋆2 d1 + ⋆1 d0 ⋆0⁻¹ d0ᵀ ⋆1`` (notes Part II
    Eq. 17), (nE, nE) symmetric CSR, units 1/area.

    ``cᵀ M c = ‖d c‖²_⋆2 + ‖δ c‖²_⋆0`` is the discrete Dirichlet energy (squared curl plus
    squared divergence), positive semi-definite when the stars are positive. The strong
    operator is ``⋆1⁻¹ M`` (its generalized eigenproblem ``M c = λ ⋆1 c`` has the spectrum
    of the smooth Hodge Laplacian; on the unit sphere λ = l(l+1), multiplicity 2(2l+1)).
    About 11 nonzeros per row on a regular (valence-6) mesh (Eq. 18).

    ``boundary`` (ignored on closed meshes):

    * ``"tangential"`` (absolute / Neumann): divergence measured at every vertex, boundary
      dual cells closed along the boundary, so zero flux through the boundary is natural;
      kernel = tangential harmonic fields, dimension 2g + b − 1 per component with boundary.
    * ``"normal"`` (relative / Dirichlet): boundary edge values are fixed to 0 (zero
      circulation along the boundary: the field meets it orthogonally); divergence measured
      at interior vertices only; rows and columns of boundary edges are zero. Restrict to
      ``~mesh.is_boundary_edge`` to get the nonsingular-on-complement operator.
    * ``"free"``: all edges free, divergence at interior vertices only (no information about
      the flux through the boundary), curl on all faces.

    Raises :class:`~refimpl.edge.IndefiniteHodgeStarError` if ⋆0 has entries ≤ 0 on the
    vertices whose divergence is measured.
    """
    check_boundary(boundary)
    D0, D1 = d0(mesh), d1(mesh)
    s0 = star0_diagonal(mesh, kind)
    s1 = star1_diagonal(mesh, kind)
    bv = np.asarray(mesh.is_boundary_vertex)
    keep = np.ones(mesh.n_vertices, bool) if boundary == "tangential" else ~bv
    check_positive(s0[keep], f"{kind} star0 (on the vertices where the divergence is measured)")
    inv0 = np.where(keep, 1.0 / np.where(keep, s0, 1.0), 0.0)
    S1 = diagonal(s1)
    B = S1 @ D0  # (nE, nV): ⋆1 d0
    curl = D1.T.tocsr() @ diagonal(1.0 / np.asarray(mesh.face_areas)) @ D1
    M = (curl + B @ diagonal(inv0) @ B.T.tocsr()).tocsr()
    if boundary == "normal" and np.asarray(mesh.is_boundary_edge).any():
        mask = diagonal((~np.asarray(mesh.is_boundary_edge)).astype(np.float64))
        M = (mask @ M @ mask).tocsr()
        M.eliminate_zeros()
    M.sort_indices()
    return M

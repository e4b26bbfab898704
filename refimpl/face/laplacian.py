"""The de Rham vector Laplacian of face fields (notes Part I §4, "Vector Laplacian", Eq. 15).

``E(u) = Σ_i [∇·u]_i² / a_i + Σ_ij [∇×u]_ij² / a_ij = cᵀ L c`` with the Galerkin vertex
divergence (½ × Eq. 9, errata E1b), the edge curl of Eq. 8 and the lumped areas of the
Notations (``a_i``: one third of the one-ring area, ``a_ij``: one third of the incident face
areas). ``c`` are frame coordinates (``2 f + a`` layout), because on world vectors the normal
components would add ``nF`` spurious kernel directions. ``E ≈ ∫ div² + ∫ curl²``, i.e. twice the
``E_A`` of Eq. 5 (errata E8).

Its kernel is the harmonic space of :mod:`refimpl.face.hodge`: ``2g`` on closed meshes. With
``boundary="tangential"`` (``"normal"``) the curl rows of boundary edges (the divergence rows of
boundary vertices) are dropped, matching the Dirichlet unknowns of the decomposition.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from ..linalg import diag_csr
from .frames import BoundaryConditionError, frame_basis, to_frame
from .hodge import BOUNDARY_CONDITIONS
from .operators import curl_edge, divergence_vertex, edge_areas, vertex_areas

__all__ = ["de_rham_laplacian", "de_rham_energy"]


def de_rham_laplacian(mesh, boundary: str | None = None) -> sps.csr_matrix:
    """Eq. 15 as a ``(2 nF, 2 nF)`` symmetric PSD CSR matrix on frame coordinates.

    Units: dimensionless (length² / area). Pair it with :func:`refimpl.face.frame_mass` for
    eigenproblems. ``boundary``: ``None``/"tangential"/"normal" (module docstring).
    """
    if boundary is not None and boundary not in BOUNDARY_CONDITIONS:
        raise BoundaryConditionError(f"unknown boundary condition {boundary!r}")
    B = frame_basis(mesh)
    Dv = divergence_vertex(mesh) @ B
    Ce = curl_edge(mesh) @ B
    wv = 1.0 / vertex_areas(mesh)
    we = 1.0 / edge_areas(mesh)
    has_b = bool(np.asarray(mesh.is_boundary_edge).any())
    if has_b and boundary in (None, "tangential"):
        we = np.where(np.asarray(mesh.is_boundary_edge), 0.0, we)
    elif has_b and boundary == "normal":
        wv = np.where(np.asarray(mesh.is_boundary_vertex), 0.0, wv)
    L = (Dv.T @ diag_csr(wv) @ Dv + Ce.T @ diag_csr(we) @ Ce).tocsr()
    L = ((L + L.T) * 0.5).tocsr()
    L.sort_indices()
    return L


def de_rham_energy(mesh, u, boundary: str | None = None) -> float:
    """Eq. 15 evaluated on a face field ``u`` ``(nF, 3)``: ``Σ div²/a_i + Σ curl²/a_ij``."""
    c = to_frame(mesh, u).reshape(-1)
    return float(c @ (de_rham_laplacian(mesh, boundary) @ c))

"""Divergence and curl per edge (Eq. 8) and per vertex (Eq. 9); the Laplacians of Eq. 10/11.

Notes Part I §3. Every operator maps a face field on the ``(3 nF,)`` layout (row ``3 f + c``)
to integrated (weak) values: per canonical edge (``nE`` rows, ``mesh.edges``) or per vertex
(``nV`` rows). Units: length (an integrated flux/circulation of a field of unit magnitude).

Sign and orientation, for an interior edge ``e = (i, j)`` (``i < j``) with ``t_ijk`` the face
traversing ``i → j`` (``edge_faces[e, 0]``, left of the edge seen from outside) and ``t_jil``
the other one, ``e_ij = p_j − p_i``:

* Eq. 8, exactly as printed: ``div_e u = ⟨u_ijk, n × e_ij⟩ − ⟨u_jil, n × e_ij⟩`` and
  ``curl_e u = ⟨u_jil, e_ij⟩ − ⟨u_ijk, e_ij⟩``. They are the Galerkin (weak) operators of the
  Crouzeix–Raviart basis: ``div_e = −G_crᵀ M_F``, ``curl_e = G_crᵀ M_F J`` (``M_F`` Eq. 7).
  ``div_e`` does not depend on the edge orientation; ``curl_e`` flips with it.
* Vertex operators: the Galerkin ones of the hat basis, ``div_v = −Gᵀ M_F`` and
  ``curl_v = Gᵀ M_F J``, which are **½ × Eq. 9 as printed** (errata E1b); with this choice
  ``−div_v G = L`` (Eq. 11), ``div_v = Aᵀ div_e`` and ``curl_v = Aᵀ curl_e`` (Eq. 12 with
  ``A = ½``, errata E6). ``curl u = −div(J u)`` on both.

Laplacians are positive semi-definite: ``L_e = −div_e G_cr`` (Eq. 10, ``nE × nE``) and
``L = −div_v G`` (Eq. 11, the cotan Laplacian of :func:`refimpl.cotan_laplacian`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from .._generated import cr
from ..linalg import diag_csr
from .frames import _require_mesh
from ..geometry import corner_positions
from .gradients import _face_operator, cr_gradients, hat_gradients

__all__ = [
    "divergence_edge",
    "curl_edge",
    "divergence_vertex",
    "curl_vertex",
    "cr_laplacian",
    "cr_mass_matrix",
    "edge_areas",
    "vertex_areas",
]


def _weak(mesh, columns, grads, n_cols, rotate: bool) -> sps.csr_matrix:
    """``−Xᵀ M_F`` (``rotate=False``) or ``Xᵀ M_F J`` (``rotate=True``) for the face operator X
    whose per-face basis gradients are ``grads`` (nF, 3, 3), assembled directly as the
    transpose of a face operator with local values ``−|t| ∇b`` resp. ``−|t| n × ∇b`` (because
    ``(Xᵀ M_F J)ᵀ = Jᵀ M_F X = −M_F J X``), without sparse matrix products."""
    area = np.asarray(mesh.face_areas, dtype=np.float64)[:, None]
    if rotate:  # n × ∇b, component by component (np.cross is slow on (nF, 3, 3) stacks)
        n = np.asarray(mesh.face_normals, dtype=np.float64)
        local = np.empty_like(grads)
        for c in range(3):  # the three components, not a loop over elements
            c1, c2 = (c + 1) % 3, (c + 2) % 3
            local[:, :, c] = n[:, c1, None] * grads[:, :, c2] - n[:, c2, None] * grads[:, :, c1]
        local *= -area[:, :, None]
    else:
        local = grads * -area[:, :, None]
    out = _face_operator(columns, local, n_cols, sort=False).T.tocsr()
    out.has_sorted_indices = True  # the CSC -> CSR transpose emits sorted indices
    return out


def divergence_edge(mesh) -> sps.csr_matrix:
    """Edge divergence of Eq. 8, ``(nE, 3 nF)`` CSR: the net flux of ``u`` out of the CR cell of
    each edge, ``[∇·u]_ij = ⟨u_ijk, n×e_ij⟩ − ⟨u_jil, n×e_ij⟩`` (= ``−G_crᵀ M_F``). A boundary
    edge keeps its one existing term. Units: length."""
    _require_mesh(mesh)
    return _weak(mesh, np.asarray(mesh.face_edges), cr_gradients(mesh), int(mesh.edges.shape[0]), False)


def curl_edge(mesh) -> sps.csr_matrix:
    """Edge curl of Eq. 8, ``(nE, 3 nF)`` CSR: circulation ``[∇×u]_ij = ⟨u_jil, e_ij⟩ −
    ⟨u_ijk, e_ij⟩`` along the canonical edge direction (= ``G_crᵀ M_F J``). Units: length."""
    _require_mesh(mesh)
    return _weak(mesh, np.asarray(mesh.face_edges), cr_gradients(mesh), int(mesh.edges.shape[0]), True)


def divergence_vertex(mesh) -> sps.csr_matrix:
    """Vertex divergence, ``(nV, 3 nF)`` CSR: ``[∇·u]_i = −Σ_{t ∋ i} |t| ⟨u_t, ∇φ_i⟩ =
    −½ Σ_{t ∋ i} ⟨u_t, n × e_jk⟩`` -- the Galerkin weak divergence, **half** of Eq. 9 as
    printed (errata E1b). ``−divergence_vertex @ G = L`` (Eq. 11). Units: length."""
    _require_mesh(mesh)
    return _weak(mesh, np.asarray(mesh.F), hat_gradients(mesh), int(mesh.V.shape[0]), False)


def curl_vertex(mesh) -> sps.csr_matrix:
    """Vertex curl, ``(nV, 3 nF)`` CSR: ``[∇×u]_i = Σ_{t ∋ i} |t| ⟨u_t, −J∇φ_i⟩ =
    ½ Σ_{t ∋ i} ⟨u_t, e_jk⟩`` (``e_jk`` the edge opposite ``i``, oriented by the face) -- half
    of Eq. 9 as printed (errata E1b). Units: length."""
    _require_mesh(mesh)
    return _weak(mesh, np.asarray(mesh.F), hat_gradients(mesh), int(mesh.V.shape[0]), True)


def _assemble_edges(mesh, local: np.ndarray) -> sps.csr_matrix:
    fe = np.asarray(mesh.face_edges)
    nE = int(mesh.edges.shape[0])
    rows = np.repeat(fe, 3, axis=1).reshape(-1)
    cols = np.tile(fe, (1, 3)).reshape(-1)
    out = sps.coo_matrix((local.reshape(-1), (rows, cols)), shape=(nE, nE)).tocsr()
    out.sum_duplicates()
    out.sort_indices()
    return out


def cr_laplacian(mesh) -> sps.csr_matrix:
    """Non-conforming (Crouzeix–Raviart) Laplacian of Eq. 10, ``(nE, nE)`` CSR, positive
    semi-definite: ``(L_e)_ab = Σ_t ∫_t ∇ψ_a·∇ψ_b dA``, off-diagonal ``−2 cot θ`` of the
    corner where edges a and b meet (kernel ``cr_stiffness``). Dimensionless. Equals
    ``−igl.crouzeix_raviart_cotmatrix`` after mapping libigl's edge numbering; equals
    ``−divergence_edge @ cr_gradient_operator``; ``Aᵀ L_e A = L`` (Eq. 12)."""
    _require_mesh(mesh)
    return _assemble_edges(mesh, cr.cr_stiffness(corner_positions(mesh)))


def cr_mass_matrix(mesh) -> sps.csr_matrix:
    """Crouzeix–Raviart mass ``M_ab = ∫ ψ_a ψ_b dA``, ``(nE, nE)`` CSR, **diagonal**:
    one third of the areas of the faces incident to each edge (the lumped edge area ``a_ij`` of
    the Notations; kernel ``cr_mass``). Area units."""
    return diag_csr(edge_areas(mesh))


def edge_areas(mesh) -> np.ndarray:
    """``(nE,)`` lumped edge areas ``a_ij`` = one third of the incident face areas (Notations);
    the diagonal of the CR mass. Area units."""
    _require_mesh(mesh)
    diag = cr.cr_mass(corner_positions(mesh))[:, [0, 1, 2], [0, 1, 2]]
    return np.bincount(np.asarray(mesh.face_edges).reshape(-1), weights=diag.reshape(-1),
                       minlength=int(mesh.edges.shape[0]))


def vertex_areas(mesh) -> np.ndarray:
    """``(nV,)`` lumped vertex areas ``a_i`` = one third of the one-ring area (Notations)."""
    _require_mesh(mesh)
    return np.array(mesh.barycentric_areas)

"""The 1-form Hodge Laplacian of notes Part II Eq. 17 (row structure: Eq. 18), its boundary
conditions, and the boundary flux operator that the free boundary condition needs.

Free boundary condition (notes Part II §4.4, Fig. 9/10) — what refimpl does and why
------------------------------------------------------------------------------------
The energy of Eq. 17 is ``E(c) = Σ_t (d1 c)_t² / |t| + Σ_v (D c)_v² / ⋆0_v`` where ``(D c)_v``
is the *integrated* codifferential (minus the flux of the field out of the dual cell of v).
At an interior vertex ``D = d0ᵀ ⋆1`` (the fluxes through the dual edges). At a boundary
vertex the dual cell is closed by the two *half boundary edges* at v, and the three
conditions differ only in what they assume about the flux through those half edges:

* ``"tangential"``: ``D = d0ᵀ ⋆1`` at every vertex, i.e. the boundary flux is taken to be
  zero. Minimizing E then makes the boundary flux vanish (no flow through the boundary).
* ``"normal"``: boundary edge values are 0 and the boundary rows of D are dropped.
* ``"fisher_free"`` (Fisher, Schröder, Desbrun, Hoppe 2007, "Design of tangent vector
  fields", SIGGRAPH; our reading of the notes' description): all edges free, the boundary
  rows of D are **dropped**. Nothing then controls the divergence near the boundary and the
  null space is every gradient ``d0 f`` of an f that is discrete-harmonic at the interior
  vertices: dimension ``n_boundary_vertices − 1`` on a disk (measured, see the tests). This
  grows with resolution, so constraints cannot make the design unique; it is the defect the
  notes point out ("not quite correct").
* ``"free"`` (refimpl's corrected condition, **derived here**, not taken from Liu et al.:
  the notes cite "[Liu et al. 2013]" for a corrected version, which we could not consult or
  pin down): keep the boundary rows, and close the boundary dual cell with the flux that the
  field itself carries through the two half boundary edges, ``D = d0ᵀ ⋆1 − Φ``, where
  ``Φ`` (:func:`boundary_flux`) is the exact outward flux of the Whitney interpolant (Eq. 16)
  of c through the half edges. Neither the flux nor the circulation on the boundary is
  prescribed (both are whatever the minimizer gives), so this is the natural (free)
  condition, and the divergence theorem holds on every dual cell, boundary ones included.
  Consequences, all measured in ``tests/test_edge_free_boundary.py``:

  - a constant field on a flat domain has ``d1 c = 0`` and ``D c = 0`` *exactly* (its Whitney
    interpolant is the constant, whose flux through each closed circumcentric cell is 0), so
    the null space contains the parallel fields: dimension **2** on a flat disk (measured: 2
    on every level, against ``n_boundary_vertices − 1`` for ``"fisher_free"``), and 0 on a
    curved spherical cap (no parallel fields);
  - hence a single vector constraint on a flat disk reproduces the constant field exactly
    (machine precision), which neither ``"tangential"`` (zero boundary flux) nor
    ``"normal"`` (zero boundary circulation) can;
  - with the barycentric stars the cells do not close for a constant field: the null space
    on the flat disk is empty (measured), the constant only approximately null;
  - off disks the stacked operator ``[d1; D]`` (nF + nV = nE + χ rows, nE unknowns) has
    at least −χ = 2g + b − 2 null vectors per component, and exactly −χ (+ the 2 parallel
    fields when flat and circumcentric) on meshes in general position: measured on flat
    annuli (0 + 2) and tori with one and two holes (1 and 2) with jittered vertices over 3
    levels each, both stars, and on lionstatue.obj (g = 3, b = 1: 5 with the barycentric
    stars, next eigenvalue 4.6e-10 ‖M‖∞; 6 with the circumcentric ones, which are
    indefinite on 80 of its edges). They are closed, their cohomology classes are
    independent, so they are discrete harmonic fields with a free boundary: −χ of the
    2g + b − 1 classes are represented exactly, the last one only by a near-null direction
    (on the annulus: close to the tangential harmonic field). Symmetric meshes can have
    more: the generated annulus (mirror-symmetric lattice) has one extra exact null vector
    with the barycentric stars (closed, harmonic part 0.43 of its ⋆1 norm) and jittering
    interior vertices by 0.15 h removes it, so it is forced by the symmetry (the square
    system splits into blocks of unequal size), not by the condition.
    :func:`refimpl.edge.design` accepts every component type and tests the uniqueness of
    the constrained system (``FreeNullSpaceError`` names the undetermined directions).

  Caveat (stated, measured, not hidden): the continuous energy ∫ div² + curl² with no
  boundary condition vanishes on *every* harmonic field (∇h, Δh = 0), an infinite-dimensional
  space. The discrete null space on a disk stays exactly the parallel fields, but the next
  eigenvalues decrease with refinement (the chapter prints them: λ₃ of ``(M, ⋆1^bary)`` on flat disks with 4, 8, 16, 32 rings is 0.255, 0.183,
  0.068, 0.026, a fitted rate of 1.13 in h), so the design becomes less well conditioned as
  h → 0 and the field far from the constraints is only weakly determined. A condition that
  removes this (e.g. the Dirichlet energy ∫|∇u|², which differs from Eq. 17 by boundary and
  curvature terms) is outside Eq. 17.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from .dec import (check_invertible, d0, d1, diagonal, star0_diagonal,
                  star1_diagonal, star_rounding)
from .whitney import whitney_basis

__all__ = ["hodge_laplacian_1", "BOUNDARY_CONDITIONS", "boundary_flux",
           "integrated_codifferential"]

BOUNDARY_CONDITIONS = ("tangential", "normal", "free", "fisher_free")


def check_boundary(boundary: str) -> None:
    if boundary not in BOUNDARY_CONDITIONS:
        raise ValueError(f"unknown boundary condition {boundary!r}; valid: "
                         f"{', '.join(BOUNDARY_CONDITIONS)}")


def boundary_flux(mesh) -> sps.csr_matrix:
    """Outward flux of the Whitney 1-form field through the half boundary edges, (nV, nE) CSR.

    ``(Φ c)_v = Σ_{boundary edges e ∋ v} ∫_{half of e at v} u · n_out ds`` with u the Whitney
    interpolant (Eq. 16) of c in the face of e and n_out the outward unit normal of e in that
    face's plane; 0 at interior vertices. u is linear along e, so the integral over the half
    edge from v to the midpoint is exact at its midpoint (barycentric ¾ at v, ¼ at the other
    end): ``(|e|/2) u(q) · n_out``. Units: those of c (field × length). Each boundary vertex
    row touches the three edges of each of its (at most two) boundary faces.
    """
    nV, nE = mesh.n_vertices, mesh.n_edges
    be = np.flatnonzero(np.asarray(mesh.is_boundary_edge))
    if len(be) == 0:
        return sps.csr_matrix((nV, nE))
    E = np.asarray(mesh.edges)
    ef = np.asarray(mesh.edge_faces)[be]
    t = np.where(ef[:, 0] >= 0, ef[:, 0], ef[:, 1])
    F = np.asarray(mesh.F)[t]
    fe = np.asarray(mesh.face_edges)[t]
    a, b = E[be, 0], E[be, 1]
    ia = np.argmax(F == a[:, None], axis=1)
    ib = np.argmax(F == b[:, None], axis=1)
    V = np.asarray(mesh.V)
    ev = V[b] - V[a]
    le = np.linalg.norm(ev, axis=1)
    nout = np.cross(ev / le[:, None], np.asarray(mesh.face_normals)[t])
    third = 3 - ia - ib  # local index of the corner opposite e
    away = V[F[np.arange(len(be)), third]] - V[a]
    nout *= -np.sign(np.einsum("ki,ki->k", nout, away))[:, None]
    k = np.arange(len(be))
    rows, vals = [], []
    for vert, w in ((a, 0.75), (b, 0.25)):
        B = np.zeros((len(be), 3))
        B[k, ia] = w
        B[k, ib] = 1.0 - w
        W = whitney_basis(mesh, t, B)  # (nb, 3 edges, 3), canonical orientation
        vals.append(0.5 * le[:, None] * np.einsum("kei,ki->ke", W, nout))
        rows.append(np.repeat(vert, 3))
    A = sps.coo_matrix((np.concatenate(vals).ravel(), (np.concatenate(rows),
                                                      np.tile(fe.ravel(), 2))),
                       shape=(nV, nE)).tocsr()
    A.sum_duplicates()
    A.sort_indices()
    return A


def integrated_codifferential(mesh, kind: str = "circumcentric", boundary: str = "tangential"
                              ) -> tuple[sps.csr_matrix, np.ndarray]:
    """The integrated codifferential D (nV, nE) of the energy (``⋆0 δ`` with the boundary
    condition's treatment of boundary vertices) and the mask (nV,) of vertices whose row is
    kept. ``D = d0ᵀ ⋆1`` (minus the outward flux through the dual edges; δ = −div), and for
    ``"free"`` ``D = d0ᵀ ⋆1 − Φ`` (:func:`boundary_flux`). Rows outside the mask are zero.
    Units: those of c; ``D c / ⋆0`` is the pointwise δ c (1/area × c)."""
    check_boundary(boundary)
    s1 = star1_diagonal(mesh, kind)
    D = (d0(mesh).T.tocsr() @ diagonal(s1)).tocsr()
    bv = np.asarray(mesh.is_boundary_vertex)
    keep = np.ones(mesh.n_vertices, bool)
    if boundary in ("normal", "fisher_free"):
        keep = ~bv
        D = (diagonal(keep.astype(np.float64)) @ D).tocsr()
        D.eliminate_zeros()
    elif boundary == "free" and bv.any():
        D = (D - boundary_flux(mesh)).tocsr()
    D.sort_indices()
    return D, keep


def hodge_laplacian_1(mesh, kind: str = "circumcentric", boundary: str = "tangential"
                      ) -> sps.csr_matrix:
    """Weak 1-form Hodge Laplacian ``M = d1ᵀ ⋆2 d1 + Dᵀ ⋆0⁻¹ D`` (notes Part II Eq. 17, with
    ``D = d0ᵀ ⋆1`` in the interior), (nE, nE) symmetric CSR, units 1/area.

    ``cᵀ M c = ‖d c‖²_⋆2 + ‖δ c‖²_⋆0`` is the discrete Dirichlet energy (squared curl plus
    squared divergence), positive semi-definite when the stars are positive. The strong
    operator is ``⋆1⁻¹ M`` (its generalized eigenproblem ``M c = λ ⋆1 c`` has the spectrum
    of the smooth Hodge Laplacian; on the unit sphere λ = l(l+1), multiplicity 2(2l+1)).
    Row e = (i, j) couples e with every edge sharing a vertex with it (vertex part, through
    ⋆0⁻¹ at that vertex) and with the edges of its faces (face part): 11 nonzeros per row on
    a regular (valence-6) mesh (Eq. 18).

    ``boundary`` (ignored on closed meshes; see the module docstring for the derivation):

    * ``"tangential"`` (absolute / Neumann): divergence measured at every vertex, boundary
      dual cells closed along the boundary with zero flux, so zero flux is natural;
      kernel = tangential harmonic fields, dimension 2g + b − 1 per component with boundary.
    * ``"normal"`` (relative / Dirichlet): boundary edge values are fixed to 0 (zero
      circulation along the boundary: the field meets it orthogonally); divergence measured
      at interior vertices only; rows and columns of boundary edges are zero. Restrict to
      ``~mesh.is_boundary_edge`` to get the nonsingular-on-complement operator.
    * ``"free"``: all edges free, divergence at every vertex with the boundary dual cells
      closed by the field's own Whitney flux through the half boundary edges (refimpl's
      derived natural condition; kernel = parallel fields on a disk, 2 when flat; off disks
      also −χ = 2g + b − 2 closed fields on meshes in general position, see the module).
    * ``"fisher_free"``: Fisher et al. 2007 as described in the notes: divergence at interior
      vertices only (kernel ``n_boundary_vertices − 1`` on a disk).

    Assembled as the sparse products ``d1ᵀ ⋆2 d1`` and ``Dᵀ ⋆0⁻¹ D`` (SciPy's compiled
    SpGEMM). The tests check it against a second, independent assembly that writes the
    per-row stencil of Eq. 18 straight into CSR arrays.

    Raises :class:`~refimpl.edge.IndefiniteHodgeStarError` if ⋆0 has entries that are zero
    to rounding on the vertices whose divergence is measured (⋆0⁻¹ does not exist there).
    """
    return _hodge_laplacian_1(mesh, kind, boundary, _triple_products)


def _triple_products(mesh, kind, boundary, D, inv0, area):
    """``d1ᵀ ⋆2 d1 + Dᵀ ⋆0⁻¹ D`` by sparse products (``D`` the integrated codifferential of
    ``boundary``, ``inv0`` the inverse ⋆0 with 0 where the divergence is not measured)."""
    D1 = d1(mesh)
    return (D1.T.tocsr() @ diagonal(1.0 / area) @ D1 + D.T.tocsr() @ diagonal(inv0) @ D).tocsr()


def _hodge_laplacian_1(mesh, kind, boundary, assemble) -> sps.csr_matrix:
    """:func:`hodge_laplacian_1` with the Gram part built by ``assemble(mesh, kind, boundary,
    D, inv0, area)`` (the tests pass their own, independent stencil assembly)."""
    check_boundary(boundary)
    bnd = boundary if np.asarray(mesh.is_boundary_edge).any() else "tangential"
    D, keep = integrated_codifferential(mesh, kind, bnd)
    s0 = star0_diagonal(mesh, kind)
    check_invertible(s0[keep], f"{kind} star0 (on the vertices where the divergence is measured)",
                     star_rounding(mesh, 0, kind)[keep])
    inv0 = np.where(keep, 1.0 / np.where(keep, s0, 1.0), 0.0)
    M = assemble(mesh, kind, bnd, D, inv0, np.asarray(mesh.face_areas))
    if bnd == "normal":
        ok = ~np.asarray(mesh.is_boundary_edge)
        mask = diagonal(ok.astype(np.float64))
        M = (mask @ M @ mask).tocsr()
        M.eliminate_zeros()
    if bnd != "tangential":
        M.eliminate_zeros()
    M.sum_duplicates()
    M.sort_indices()
    return M

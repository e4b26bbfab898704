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

from .dec import (check_invertible, d0, d1, diagonal, star0_diagonal, star1_diagonal,
                  star_rounding)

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
    from .whitney import whitney_basis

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


def _assemble_direct(mesh, s1: np.ndarray, inv0: np.ndarray, area: np.ndarray
                     ) -> sps.csr_matrix:
    """``d1ᵀ ⋆2 d1 + ⋆1 d0 diag(inv0) d0ᵀ ⋆1`` straight into CSR (no sparse products).

    Row e = (i, j), i < j, is laid out as ``[star(i), star(j) \\ {e}]`` (each star sorted by
    edge index; ``star(i) ∩ star(j) = {e}`` since edges are unique), so its length is
    ``deg i + deg j − 1`` (11 on a valence-6 mesh, Eq. 18). Every vertex v contributes the
    outer product of its incident signed ⋆1 values times inv0[v]; the face coupling of two
    edges of face t meeting at corner v lands on the same slot as v's vertex coupling, and
    the diagonal is computed per edge. Vertices are grouped by degree, so each group's pairs
    form one dense (n_d, d, d) broadcast (no per-pair division)."""
    E = np.asarray(mesh.edges)
    nE, nV = len(E), mesh.n_vertices
    it = np.int32 if 2 * nE < 2**31 - 1 else np.int64
    v_of = E.ravel().astype(it)  # incidence slot 2e + side -> vertex
    order = np.argsort(v_of, kind="stable").astype(it)  # by vertex, then by edge
    deg = np.bincount(v_of, minlength=nV).astype(np.int64)
    vstart = np.concatenate([[0], np.cumsum(deg)])
    pos = np.empty(2 * nE, dtype=np.int64)
    pos[order] = np.arange(2 * nE) - vstart[v_of[order]]  # position of e in v's star
    inc_edge = order // 2
    inc_side = order % 2
    val = s1[inc_edge] * np.where(inc_side == 0, -1.0, 1.0)  # row v of d0ᵀ ⋆1
    degi = deg[E[:, 0]]
    indptr = np.concatenate([[0], np.cumsum(degi + deg[E[:, 1]] - 1)])
    nnz = int(indptr[-1])
    diag = indptr[:-1] + pos[0::2]  # slot of (e, e): position of e in star(i)
    # per incidence (e, side), edge-major index 2e + side: where row e's segment for that
    # endpoint starts (the second endpoint's segment skips the diagonal)
    rowbase_em = (indptr[:-1, None] + np.array([0, 1]) * degi[:, None]).ravel()
    rowbase = rowbase_em[order]  # the same, vertex-major (incidence slots)
    data = np.zeros(nnz)
    cols = np.empty(nnz, dtype=it)
    # vertex part: the outer product of each star, vertices grouped by degree (so every
    # pair block is a dense (n_d, d, d) broadcast); the diagonal slots are rewritten below
    for d in np.unique(deg[deg > 0]):
        vs = np.flatnonzero(deg == d)
        sl = vstart[vs][:, None] + np.arange(d)  # (n_d, d) incidence slots
        pq = np.arange(d)
        gt = (pq[None, :] > pq[:, None]).astype(np.int64)
        isj = inc_side[sl].astype(np.int64)
        dst = rowbase[sl][:, :, None] + pq[None, None, :] - isj[:, :, None] * gt[None]
        dst[:, pq, pq] = diag[inc_edge[sl]]
        vl = val[sl]
        data[dst] = vl[:, :, None] * vl[:, None, :] * inv0[vs][:, None, None]
        cols[dst] = inc_edge[sl][:, None, :]
    # diagonal: both endpoints and the faces of e
    fe = np.asarray(mesh.face_edges)
    data[diag] = s1 * s1 * (inv0[E[:, 0]] + inv0[E[:, 1]]) + np.bincount(
        fe.ravel(), weights=np.repeat(1.0 / area, 3), minlength=nE)
    # face part, off-diagonal: edges x, y of face t meeting at corner k share only F[t, k],
    # so their slot is the one of that vertex's pair. Local edge k is opposite corner k and
    # is walked from corner k+1 to k+2, so the side of F[t, k] follows from the signs.
    sg = np.asarray(mesh.face_edge_signs, dtype=np.float64)
    plus = sg > 0
    slots, ws = [], []
    for k in range(3):  # three corners, vectorized over faces
        a, b = (k + 1) % 3, (k + 2) % 3  # a walked k+2 -> k, b walked k -> k+1
        side_a = plus[:, a].astype(np.int64)
        side_b = (~plus[:, b]).astype(np.int64)
        ia, ib = 2 * fe[:, a] + side_a, 2 * fe[:, b] + side_b
        pa, pb = pos[ia], pos[ib]
        slots.append(rowbase_em[ia] + pb - side_a * (pb > pa))
        slots.append(rowbase_em[ib] + pa - side_b * (pa > pb))
        w = sg[:, a] * sg[:, b] / area
        ws += [w, w]
    for sl_, w_ in zip(slots, ws):  # two distinct edges share at most one face: unique slots
        data[sl_] += w_
    M = sps.csr_matrix((data, cols, indptr.astype(it)), shape=(nE, nE))
    M.has_sorted_indices = False
    return M


def hodge_laplacian_1(mesh, kind: str = "circumcentric", boundary: str = "tangential",
                      method: str = "triple") -> sps.csr_matrix:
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

    ``method``: ``"triple"`` (default) forms the sparse products ``d1ᵀ ⋆2 d1`` and
    ``Dᵀ ⋆0⁻¹ D`` (SciPy's compiled SpGEMM); ``"direct"`` writes the per-row stencil of Eq. 18
    straight into the CSR arrays by vectorized index arithmetic (row e = (i, j) holds the
    stars of i and j; see ``_assemble_direct``), adding the boundary-row correction for
    ``"free"``. Both give the same matrix to rounding (tested); measured on this 2-core
    machine the direct assembly is *slower* in NumPy (level 7, 327k faces: 0.50–0.67 s vs
    0.25–0.34 s; level 8, 1.3M faces: 4.1 s vs 2.6 s), so the products stay the default and
    the direct path serves as an independent check of the stencil.

    Raises :class:`~refimpl.edge.IndefiniteHodgeStarError` if ⋆0 has entries that are zero
    to rounding on the vertices whose divergence is measured (⋆0⁻¹ does not exist there).
    """
    check_boundary(boundary)
    if method not in ("direct", "triple"):
        raise ValueError(f"unknown method {method!r}; valid: direct, triple")
    bnd = boundary if np.asarray(mesh.is_boundary_edge).any() else "tangential"
    D, keep = integrated_codifferential(mesh, kind, bnd)
    s0 = star0_diagonal(mesh, kind)
    check_invertible(s0[keep], f"{kind} star0 (on the vertices where the divergence is measured)",
                     star_rounding(mesh, 0, kind)[keep])
    inv0 = np.where(keep, 1.0 / np.where(keep, s0, 1.0), 0.0)
    nE = mesh.n_edges
    area = np.asarray(mesh.face_areas)
    if method == "triple":
        D1 = d1(mesh)
        M = (D1.T.tocsr() @ diagonal(1.0 / area) @ D1 + D.T.tocsr() @ diagonal(inv0) @ D).tocsr()
    else:
        M = _assemble_direct(mesh, star1_diagonal(mesh, kind), inv0, area)
        if bnd == "free":  # boundary rows of D carry the Whitney flux: replace their Gram part
            D0, _ = integrated_codifferential(mesh, kind, "tangential")
            bvi = np.flatnonzero(np.asarray(mesh.is_boundary_vertex))
            Db, D0b, wb = D[bvi], D0[bvi], diagonal(inv0[bvi])
            M = (M + (Db.T.tocsr() @ wb @ Db - D0b.T.tocsr() @ wb @ D0b)).tocsr()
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

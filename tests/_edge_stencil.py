"""The 1-form Hodge Laplacian assembled a second way, as an independent check of
:func:`refimpl.edge.hodge_laplacian_1` (notes Part II Eq. 17–18): the per-row stencil of
Eq. 18 written straight into CSR arrays by vectorized index arithmetic, instead of the sparse
triple products the library forms."""

import numpy as np
import scipy.sparse as sps

from refimpl.edge.dec import diagonal, star1_diagonal
from refimpl.edge.laplacian import _hodge_laplacian_1, integrated_codifferential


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


def _direct(mesh, kind, boundary, D, inv0, area):
    M = _assemble_direct(mesh, star1_diagonal(mesh, kind), inv0, area)
    if boundary == "free":  # boundary rows of D carry the Whitney flux: replace their Gram part
        D0, _ = integrated_codifferential(mesh, kind, "tangential")
        bvi = np.flatnonzero(np.asarray(mesh.is_boundary_vertex))
        Db, D0b, wb = D[bvi], D0[bvi], diagonal(inv0[bvi])
        M = (M + (Db.T.tocsr() @ wb @ Db - D0b.T.tocsr() @ wb @ D0b)).tocsr()
    return M


def hodge_laplacian_1_direct(mesh, kind="circumcentric", boundary="tangential"):
    """:func:`refimpl.edge.hodge_laplacian_1` with the Gram part from the direct stencil."""
    return _hodge_laplacian_1(mesh, kind, boundary, _direct)

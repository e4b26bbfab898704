"""Gradients of the two scalar spaces, the quarter turn J, rotated gradients, averaging A.

Notes Part I §2. Layouts: face fields on the ``(3 nF,)`` layout (row ``3 f + c``), vertex
functions ``(nV,)``, Crouzeix–Raviart (CR) edge functions ``(nE,)`` indexed by the canonical
edges ``mesh.edges`` (``i < j``, lexicographic). All operators are ``scipy.sparse`` CSR with
sorted indices; apply with ``@``.

* Conforming (hat) gradient ``G``: ``(G f)_t = Σ_i f_i ∇φ_i``, ``∇φ_i = n × e_i / (2|t|)``.
* CR gradient ``G_cr``: ``(G_cr g)_t = Σ_k g_{e_k} ∇ψ_k``, ``ψ_k = 1 − 2φ_k`` (1 at the
  midpoint of local edge k, 0 at the other two), ``∇ψ_k = −2∇φ_k`` -- the identity
  ``∇φ_i = −½ ∇ψ_jk`` of §2. Kernels: :mod:`refimpl._generated.cr` (chapter 01).
* Averaging ``A`` (``nE × nV``): ``(A f)_ij = (f_i + f_j)/2`` -- entries **½**, not the 1 the
  notes print (errata E1); then ``G_cr A = G`` exactly.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from .._generated import cr, p1
from ..geometry import corner_positions
from .frames import FieldShapeError, NonFiniteFieldError, _require_mesh

__all__ = [
    "hat_gradients",
    "cr_gradients",
    "gradient_operator",
    "cr_gradient_operator",
    "rotation_operator",
    "rotated_gradient_operator",
    "cr_rotated_gradient_operator",
    "averaging_operator",
    "gradient",
    "cr_gradient",
]


def hat_gradients(mesh) -> np.ndarray:
    """``(nF, 3, 3)``: ``[f, k]`` = ``∇φ`` of corner ``k`` in face ``f`` (world vector, 1/length)."""
    _require_mesh(mesh)
    return p1.p1_hat_gradients(corner_positions(mesh))


def cr_gradients(mesh) -> np.ndarray:
    """``(nF, 3, 3)``: ``[f, k]`` = ``∇ψ`` of local edge ``k`` (opposite corner k) in face ``f``,
    ``= −n × e_k / |t|`` (world vector, 1/length)."""
    _require_mesh(mesh)
    return cr.cr_gradients(corner_positions(mesh))


def _face_operator(columns: np.ndarray, local: np.ndarray, n_cols: int,
                   sort: bool = True) -> sps.csr_matrix:
    """CSR ``(3 nF, n_cols)``: row ``3f + c`` has entries ``local[f, k, c]`` at ``columns[f, k]``.

    Built directly in CSR form (3 non-zeros per row); the three columns of a face are distinct,
    so there are no duplicates to sum. ``sort=False`` skips sorting the indices within rows
    (for callers that transpose right away, which sorts anyway).
    """
    nF = columns.shape[0]
    if sort:
        order = np.argsort(columns, axis=1, kind="stable")
        cols = np.take_along_axis(columns, order, axis=1)
        vals = np.take_along_axis(local, order[:, :, None], axis=1)  # (nF, 3 [k sorted], 3 [c])
    else:
        cols, vals = columns, local
    idx_dtype = np.int32 if max(n_cols, 9 * nF) < 2**31 - 1 else np.int64
    indices = np.repeat(cols[:, None, :], 3, axis=1).reshape(-1).astype(idx_dtype, copy=False)
    data = np.ascontiguousarray(np.transpose(vals, (0, 2, 1))).reshape(-1)
    indptr = np.arange(0, 9 * nF + 1, 3, dtype=idx_dtype)
    out = sps.csr_matrix((data, indices, indptr), shape=(3 * nF, n_cols))
    out.has_sorted_indices = sort
    return out


def gradient_operator(mesh) -> sps.csr_matrix:
    """Conforming gradient ``G``, ``(3 nF, nV)`` CSR, units 1/length (Part I §2, "Vertex-based
    gradient"). ``(G @ f).reshape(nF, 3)`` is the piecewise-constant gradient of the hat
    interpolant of ``f``; ``G @ 1 = 0``. Equals ``igl.grad`` up to its row layout (libigl
    stacks coordinate blocks: row ``c nF + f``)."""
    grads = hat_gradients(mesh)
    return _face_operator(np.asarray(mesh.F), grads, int(mesh.V.shape[0]))


def cr_gradient_operator(mesh) -> sps.csr_matrix:
    """Non-conforming (Crouzeix–Raviart) gradient ``G_cr``, ``(3 nF, nE)`` CSR, 1/length
    (Part I §2, "Edge-based gradient"); columns follow ``mesh.edges``. ``G_cr @ 1 = 0`` and
    ``G_cr @ A = G`` (``A`` the averaging operator)."""
    grads = cr_gradients(mesh)
    return _face_operator(np.asarray(mesh.face_edges), grads, int(mesh.edges.shape[0]))


def rotation_operator(mesh) -> sps.csr_matrix:
    """``J``: ``(3 nF, 3 nF)`` CSR, block diagonal, ``(J u)_t = n_t × u_t`` (quarter turn
    counter-clockwise seen from outside, Part I §2). On tangent fields ``J² = −I`` and
    ``Jᵀ = −J``; it is an isometry of Eq. 7. Dimensionless."""
    _require_mesh(mesh)
    n = np.asarray(mesh.face_normals, dtype=np.float64)
    nF = n.shape[0]
    # (n × u)_c = n_{c+1} u_{c+2} − n_{c+2} u_{c+1}; per row the two columns sorted.
    c = np.arange(3)
    c1, c2 = (c + 1) % 3, (c + 2) % 3
    # entry at column c2 has value +n_{c1}, at column c1 value −n_{c2}
    lo = np.minimum(c1, c2)
    hi = np.maximum(c1, c2)
    val_at = lambda col: np.where(col == c2, n[:, c1], -n[:, c2])  # noqa: E731  (nF, 3)
    cols = np.stack([3 * np.arange(nF)[:, None] + lo, 3 * np.arange(nF)[:, None] + hi], axis=2)
    vals = np.stack([val_at(lo), val_at(hi)], axis=2)
    out = sps.csr_matrix((vals.reshape(-1), cols.reshape(-1), np.arange(0, 6 * nF + 1, 2)),
                         shape=(3 * nF, 3 * nF))
    out.has_sorted_indices = True
    return out


def rotated_gradient_operator(mesh) -> sps.csr_matrix:
    """``J G``: ``(3 nF, nV)``, the rotated conforming gradient ``J∇f`` (Part I §2)."""
    return (rotation_operator(mesh) @ gradient_operator(mesh)).tocsr()


def cr_rotated_gradient_operator(mesh) -> sps.csr_matrix:
    """``J G_cr``: ``(3 nF, nE)``, the rotated non-conforming gradient ``J∇g`` (Part I §2)."""
    return (rotation_operator(mesh) @ cr_gradient_operator(mesh)).tocsr()


def averaging_operator(mesh) -> sps.csr_matrix:
    """``A``: ``(nE, nV)`` CSR, ``(A f)_e = (f_i + f_j)/2`` for ``e = (i, j)``.

    Entries are ½ (errata E1; the notes print 1 in §2 "Vertex vs. edges bases"). With ½ the
    CR function ``A f`` is the same piecewise-linear function as the hat interpolant of ``f``,
    so ``G_cr A = G`` and Eq. 12 holds as printed (errata E6). Dimensionless.
    """
    _require_mesh(mesh)
    edges = np.asarray(mesh.edges)
    nE = edges.shape[0]
    return sps.csr_matrix((np.full(2 * nE, 0.5), edges.reshape(-1), np.arange(0, 2 * nE + 1, 2)),
                          shape=(nE, int(mesh.V.shape[0])))


def _scalar(mesh, f, n: int, what: str) -> np.ndarray:
    arr = np.asarray(f, dtype=np.float64) if np.isrealobj(f) else None
    if arr is None or arr.shape != (n,):
        raise FieldShapeError(f"{what} must be a real array of shape ({n},), got "
                              f"{np.shape(f)} {getattr(np.asarray(f), 'dtype', '')}")
    if not np.isfinite(arr).all():
        raise NonFiniteFieldError(f"{what} has non-finite entries")
    return arr


def gradient(mesh, f) -> np.ndarray:
    """``(nF, 3)`` gradient of the hat interpolant of vertex values ``f`` ``(nV,)``."""
    f = _scalar(mesh, f, int(mesh.V.shape[0]), "vertex function f")
    return (gradient_operator(mesh) @ f).reshape(-1, 3)


def cr_gradient(mesh, g) -> np.ndarray:
    """``(nF, 3)`` gradient of the CR function with edge-midpoint values ``g`` ``(nE,)``."""
    g = _scalar(mesh, g, int(mesh.edges.shape[0]), "edge function g")
    return (cr_gradient_operator(mesh) @ g).reshape(-1, 3)

"""Vertex-based mass matrix, Bochner (connection) Laplacian and the smoothest n-direction field.

Notes Part III §2.3 (basis Ψ_i), §3.2 (Eq. 26), §3.3 and §4.3. The element integrals are the
kernels of :mod:`refimpl._generated.vertex_integrals`, derived in ``chapters/03_vertex_based.py``.

Representation: a (power-representation) n-direction field is one complex number per vertex,
``u[v]``, in the vertex frame of :mod:`refimpl.vertex.connection` (rescaled polar angle 0 = edge
to the first one-ring neighbour, counter-clockwise seen from outside). For ``n = 1`` this is the
tangent vector itself; for ``n > 1`` the n directions are the n-th roots of ``u[v]``. Over each
face the interpolant is ``u(p) = Σ_v Ψ_v(p) u[v]`` with the connection raised to the n-th power
(transport ``exp(i n ρ_ij)``, face curvature ``n K_t`` spread uniformly over the face).

Matrices are complex Hermitian ``scipy.sparse.csr_matrix`` (nV, nV) with the sparsity of the
cotan Laplacian, sorted indices, and act on ``u`` as the sesquilinear forms

* ``u^H M u = ∫_M |u|² dA`` (area units) — the Galerkin mass, which carries the transport
  phases ``M_ij ∝ exp(−i n ρ_ij)``; ``lumped=True`` gives its diagonal row-sum lumping
  ``a_v = Σ_{t∋v} |t|/3`` (real, positive);
* ``u^H A u = ∫_M |∇u|² dA`` (dimensionless; Frobenius norm of the covariant derivative, i.e.
  ``= 2 E_D`` with ``E_D`` of Introduction Eq. 5): the Bochner Laplacian of Eq. 26 in weak form.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from .. import linalg
from .._generated import vertex_integrals as _vi
from ..geometry import corner_positions
from ..scalar import vertex_pattern
from .connection import edge_transport, face_curvature

__all__ = ["mass_matrix", "connection_laplacian", "operators", "smoothest_field",
           "OMEGA_SWITCH", "element_integrals"]

# |n K_t| at which the kernels switch from the series to the closed form; equal to the
# chapter's OMEGA_SWITCH (tests/test_vertex_operators.py checks they agree there).
OMEGA_SWITCH = 0.5


def _check_n(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise TypeError(f"n must be an int (the symmetry order), got {type(n).__name__}")
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    return int(n)


def element_integrals(mesh, n: int, kind: str) -> np.ndarray:
    """(nF, 2, 3) complex128: the phase-stripped element integrals (``kind`` = "mass",
    "stiffness", or its holomorphic / Cauchy–Riemann parts "dz" (``∫ conj(∂Ψ_a) ∂Ψ_b``) and
    "dzbar" (``∫ conj(∂̄Ψ_a) ∂̄Ψ_b``), with ``dz + dzbar = stiffness / 2``; row 0 diagonal per
    corner, row 1 per local edge k, see the kernels), each face evaluated with the series or
    the closed form according to ``|n K_t|``. Vertex-frame entry of the half-edge i → j:
    ``exp(−i n ρ_ij) Y[t, 1, k]``."""
    n = _check_n(n)
    if kind not in ("mass", "stiffness", "dz", "dzbar"):
        raise ValueError(f"kind must be 'mass', 'stiffness', 'dz' or 'dzbar', got {kind!r}")
    P = corner_positions(mesh)
    Om = n * face_curvature(mesh)
    big = np.abs(Om) >= OMEGA_SWITCH
    closed = getattr(_vi, f"vertex_{kind}_closed")
    series = getattr(_vi, f"vertex_{kind}_series")
    out = np.empty((len(Om), 2, 3), dtype=np.complex128)
    if big.any():
        out[big] = closed(P[big], Om[big])
    if (~big).any():
        out[~big] = series(P[~big], Om[~big])
    return out


def _assemble(mesh, n: int, Y: np.ndarray, edge_phase=None) -> sps.csr_matrix:
    """Hermitian CSR from element data Y (nF, 2, 3): diagonal per corner, and the entry of the
    counter-clockwise half-edge (corner k+1 -> k+2) per local edge k. ``edge_phase`` (nE,)
    overrides the bundle transport ``n ρ_e`` (canonical orientation), e.g. for an adjusted
    connection in design."""
    F = np.asarray(mesh.F)
    fe = np.asarray(mesh.face_edges).ravel()
    sg = np.asarray(mesh.face_edge_signs).ravel()
    nV, nE = mesh.n_vertices, mesh.n_edges
    off = Y[:, 1, :].ravel()
    # canonical orientation i -> j: a face walking j -> i contributes the conjugate
    re = np.bincount(fe, weights=off.real, minlength=nE)
    im = np.bincount(fe, weights=np.where(sg > 0, off.imag, -off.imag), minlength=nE)
    if edge_phase is None:
        edge_phase = n * edge_transport(mesh)
    upper = np.exp(-1j * edge_phase) * (re + 1j * im)
    diag = np.bincount(F.ravel(), weights=Y[:, 0, :].real.ravel(), minlength=nV)
    indptr, indices, source = vertex_pattern(mesh)
    # the pattern stores each edge value at (i, j) and (j, i); the lower triangle (column <
    # row) gets the conjugate, read from a second copy of the edge values
    lower = indices < np.repeat(np.arange(nV, dtype=indices.dtype), np.diff(indptr))
    vals = np.take(np.concatenate([diag.astype(np.complex128), upper, upper.conj()]),
                   source + nE * lower)
    out = sps.csr_matrix((vals, indices.copy(), indptr.copy()), shape=(nV, nV))
    out.has_sorted_indices = True  # by construction of the pattern
    return out


def operators(mesh, n: int = 1, *, lumped: bool = False):
    """``(connection_laplacian(mesh, n), mass_matrix(mesh, n, lumped=lumped))`` in one call
    (the connection data and the sparsity pattern are computed once)."""
    return connection_laplacian(mesh, n), mass_matrix(mesh, n, lumped=lumped)


def mass_matrix(mesh, n: int = 1, *, lumped: bool = False) -> sps.csr_matrix:
    """Mass matrix of vertex-based n-direction fields (power representation).

    Parameters
    ----------
    mesh : TriMesh
    n : int ≥ 0
        Symmetry order; ``n = 1`` tangent vector fields, ``n = 0`` complex functions (then
        ``M`` equals the P1 Galerkin mass).
    lumped : bool
        ``False``: the Galerkin mass ``M_ij = ∫ ⟨Ψ_i, Ψ_j⟩ dA`` of the transported basis
        (§2.3, §3.3), whose off-diagonal entries carry the phase ``exp(−i n ρ_ij)`` and the
        curvature factor ``∫_t φ_i φ_j exp(i n K_t φ_k) dA``. ``True``: diagonal lumping, the
        barycentric areas ``Σ_{t∋v} |t|/3`` (row sums of the Galerkin mass at ``K = 0``).

    Returns
    -------
    scipy.sparse.csr_matrix, (nV, nV), complex128, Hermitian positive definite, area units;
    ``u^H M u = ∫ |u|² dA`` for ``u`` in vertex frames.
    """
    n = _check_n(n)
    if lumped:
        return linalg.diag_csr(np.asarray(mesh.barycentric_areas), np.complex128)
    return _assemble(mesh, n, element_integrals(mesh, n, "mass"))


def connection_laplacian(mesh, n: int = 1) -> sps.csr_matrix:
    """Bochner (connection) Laplacian of vertex-based n-direction fields, weak form (Eq. 26).

    ``A_ij = ∫_M ⟨∇Ψ_i, ∇Ψ_j⟩ dA`` with the connection raised to the n-th power, so that
    ``u^H A u = ∫ |∇u|² dA`` (Frobenius norm of the covariant derivative; notes §3.2 Eq. 26:
    ``= ⟨∇_e u, ∇_e u⟩ + ⟨∇_{e⊥} u, ∇_{e⊥} u⟩``). Per face the entries depend only on the
    cotangents and on ``n K_t`` (§3.3). Natural (Neumann) boundary conditions.

    Returns
    -------
    scipy.sparse.csr_matrix, (nV, nV), complex128, Hermitian positive semi-definite,
    dimensionless. For ``n = 0`` it is the cotan Laplacian (PSD sign convention). On the unit
    sphere ``A u = λ M u`` has ``λ → l(l+1) − n²``, ``l ≥ n``, multiplicity ``2l+1``.
    """
    n = _check_n(n)
    return _assemble(mesh, n, element_integrals(mesh, n, "stiffness"))


def smoothest_field(mesh, n: int = 1, *, lumped: bool = False, k: int = 1,
                    return_all: bool = False):
    """The smoothest n-direction field: the smallest generalized eigenpair ``A u = λ M u``
    (notes §4.3; Knöppel et al. 2013).

    Solved by shift-invert Lanczos about ``σ = −1 / area`` (``A − σ M`` is Hermitian positive
    definite even where ``A`` has a kernel — e.g. ``n = 0`` or flat tori — so one sparse
    Cholesky factorization, :func:`refimpl.linalg.shift_invert_operator`, serves every
    iteration).

    Parameters
    ----------
    mesh : TriMesh ; n : int ≥ 1 (``n = 0`` allowed, gives constants)
    lumped : use the lumped mass.
    k : how many eigenpairs to compute (≥ 1); ``return_all`` returns all of them.

    Returns
    -------
    (field, eigenvalue): ``field`` (nV,) complex128 in the vertex frames (power representation),
    normalized so that ``field^H M field = total area`` and the phase makes ``field[0]`` real
    ≥ 0; ``eigenvalue`` = ``∫|∇u|² / ∫|u|²`` (units 1/length²). On the unit sphere it tends to
    ``n``. With ``return_all``: arrays of shape (nV, k) and (k,), ascending.
    """
    n = _check_n(n)
    if not isinstance(k, (int, np.integer)) or k < 1 or k > mesh.n_vertices - 2:
        raise ValueError(f"k must be an int in [1, nV − 2], got {k!r}")
    A = connection_laplacian(mesh, n)
    M = mass_matrix(mesh, n, lumped=lumped)
    area = float(np.asarray(mesh.face_areas).sum())
    X, w = _smallest_pairs(A, M, -1.0 / area, k)
    norms = np.sqrt(np.real(np.einsum("vk,vk->k", X.conj(), M @ X)))
    X = X * (np.sqrt(area) / norms)
    ph = np.angle(X[0])
    X = X * np.exp(-1j * ph)
    X[0] = np.abs(X[0])  # exactly real (the rotation leaves a round-off imaginary part)
    if return_all:
        return X, w
    return X[:, 0], float(w[0])


def _smallest_pairs(A, M, sigma: float, k: int, info: dict | None = None):
    """Smallest ``k`` eigenpairs of ``A u = λ M u`` (Hermitian PSD ``A``, HPD ``M``) by
    shift-invert Lanczos about ``σ < 0`` (:func:`refimpl.linalg.smallest_eigenpairs`: ``A − σM``
    factored once, one pair of triangular solves per iteration). ``info``, if given, receives
    ``factor_s``, ``lanczos_s``, ``solves`` and ``backend``.
    Returns ``(X (nV, k), λ (k,))`` ascending; X M-orthogonal, not normalized."""
    nV = A.shape[0]
    v0 = np.random.default_rng(0).standard_normal(nV).astype(np.complex128)
    # k = 1 (the smoothest field) asks ARPACK for one Ritz pair: any vector of a degenerate
    # lowest cluster is a valid answer, and it needs fewer solves than six pairs. Several pairs
    # keep two spares so a cluster is not cut.
    kk = 1 if k == 1 else min(k + 2, nV - 2)
    w, X = linalg.smallest_eigenpairs(A, M, sigma, kk, v0=v0, info=info)
    return X[:, :k], w[:k]


def smoothest_field_operators(A, M, area: float, k: int = 1):
    """Smallest ``k`` eigenpairs of ``A u = λ M u`` (Hermitian PSD ``A``, HPD ``M``) by
    shift-invert Lanczos about ``σ = −1/area`` (:func:`_smallest_pairs`). Returns
    ``(X (nV, k) or (nV,) for k = 1, λ (k,) ascending)``."""
    X, lam = _smallest_pairs(A, M, -1.0 / area, k)
    return (X[:, 0] if k == 1 else X), lam

"""Singularity indices of vertex-based n-direction fields per face (Poincaré–Hopf)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from .connection import face_curvature, half_edge_transport, wrap_angle

__all__ = ["singularity_index", "index_numerators"]


def index_numerators(mesh, field, n: int) -> np.ndarray:
    """(nF,) int64: ``n ×`` the index of each face (see :func:`singularity_index`)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be an int >= 1, got {n!r}")
    u = np.asarray(field)
    if u.shape != (mesh.n_vertices,):
        raise ValueError(f"field must have shape ({mesh.n_vertices},), got {u.shape}")
    if not np.all(np.isfinite(u)):
        raise ValueError("field has non-finite values")
    F = np.asarray(mesh.F)
    zero = np.abs(u) == 0
    if zero.any():
        bad = np.flatnonzero(zero[F].any(axis=1))
        raise ValueError(f"field vanishes at {int(zero.sum())} vertices; the index of faces "
                         f"{bad[:8].tolist()}{'...' if len(bad) > 8 else ''} is undefined")
    arg = np.angle(u)
    rho = half_edge_transport(mesh)
    nxt = F[:, [1, 2, 0]]
    raw = (arg[nxt] - arg[F] - n * rho).ravel()
    # Wrap each edge once, on the half-edge that runs along the canonical orientation, and
    # give the opposite half-edge exactly minus that value (its raw angle is congruent to it
    # mod 2π). Wrapping both halves separately breaks the cancellation when a raw angle is an
    # odd multiple of π: both halves then wrap to +π (seen on genus2(0.2) with n = 6).
    edge = np.asarray(mesh.face_edges)[:, [2, 0, 1]].ravel()  # half-edge c -> c+1: local edge c+2
    forward = np.asarray(mesh.face_edge_signs)[:, [2, 0, 1]].ravel() > 0
    canonical = np.full(mesh.n_edges, np.nan)
    canonical[edge[forward]] = wrap_angle(raw[forward])
    mirrored = -canonical[edge]
    delta = np.where(forward | np.isnan(mirrored), wrap_angle(raw), mirrored).reshape(F.shape)
    x = (delta.sum(axis=1) + n * face_curvature(mesh)) / (2.0 * np.pi)
    k = np.rint(x)
    assert np.abs(x - k).max(initial=0.0) < 1e-6, "index numerators not integral"
    return k.astype(np.int64)


def singularity_index(mesh, field, n: int) -> np.ndarray:
    """Index of the n-direction field ``field`` (power representation, (nV,) complex in the
    vertex frames) around each face.

    For the counter-clockwise face ``(i, j, k)``: with ``δ_ij = arg u_j − arg u_i − n ρ_ij``
    wrapped to ``(−π, π]`` (the turning of the field relative to the transport along the edge),
    ``index_t = (δ_ij + δ_jk + δ_ki + n K_t) / (2π n)``, a multiple of ``1/n``. Interior edges
    cancel between their two faces, so on a closed mesh ``Σ_t index_t = Σ_t K_t / 2π = χ``
    (Poincaré–Hopf). Positive = counter-clockwise turning seen from outside (a source is +1).

    Returns (nF,) object array of :class:`fractions.Fraction`. Raises ``ValueError`` if the
    field vanishes at a vertex or has the wrong shape, or if ``n < 1``.
    """
    k = index_numerators(mesh, field, n)
    out = np.empty(len(k), dtype=object)
    out[:] = [Fraction(int(a), n) for a in k]
    return out

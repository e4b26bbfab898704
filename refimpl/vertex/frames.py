"""Conversion between world tangent vectors and the rescaled (geodesic polar) vertex frames.

The vertex frame of :mod:`refimpl.vertex.connection` is intrinsic: a direction at ``v`` is a
rescaled polar angle ``θ`` in the flattened one-ring (Eq. 21). To draw a field, or to read one
from world vectors, we need a map between that angle and a direction in a plane in R³. We use
the plane of ``mesh.vertex_frames`` (normal = angle-weighted vertex normal, ``e1`` = projection
of the edge to the first one-ring neighbour) and map angles **piecewise linearly**: the ray of
every one-ring edge goes to the direction of that edge's projection, and angles in between are
interpolated linearly inside each face's sector. For a boundary vertex the gap outside the fan
is mapped linearly onto the remaining rescaled gap. This map is a bijection of the circle of
directions as long as the projected one-ring is star-shaped around ``v`` (true for every vertex
whose fan does not fold over in projection).
"""

from __future__ import annotations

import numpy as np

from .connection import rescale_factors, segment_exclusive_cumsum

__all__ = ["vertex_to_world", "world_to_vertex", "polar_knots"]

TWO_PI = 2.0 * np.pi


def polar_knots(mesh):
    """Knots of the piecewise-linear angle map per vertex.

    Returns ``(offsets, owner, beta, theta)``: CSR-style arrays; for vertex v the knots
    ``offsets[v]:offsets[v+1]`` list, for every one-ring neighbour in CCW order plus a closing
    knot, the projected angle ``beta`` (radians, increasing from 0 to 2π) and the rescaled polar
    angle ``theta`` (from 0 to 2π).
    """
    V = np.asarray(mesh.V)
    ro = np.asarray(mesh.one_ring_offsets)
    rv = np.asarray(mesh.one_ring_vertices)
    rf = np.asarray(mesh.one_ring_faces)
    nV = mesh.n_vertices
    counts = np.diff(ro)
    owner_r = np.repeat(np.arange(nV), counts)
    fr = np.asarray(mesh.vertex_frames)
    d = V[rv] - V[owner_r]
    x = np.einsum("ij,ij->i", d, fr[owner_r, 0])
    y = np.einsum("ij,ij->i", d, fr[owner_r, 1])
    ang = np.arctan2(y, x)
    first = ro[:-1]
    seg_first = np.repeat(first, counts)
    # unwrap along each fan: consecutive differences taken in [0, 2π)
    diff = np.mod(np.diff(ang, prepend=0.0), TWO_PI)
    diff[first] = 0.0
    beta = segment_exclusive_cumsum(diff, seg_first) + diff
    # rescaled angles: cumulative r α over ring faces (boundary rings: last slot has no face)
    F = np.asarray(mesh.F)
    alpha = np.zeros(len(rv))
    has = rf >= 0
    f = rf[has]
    c = np.argmax(F[f] == owner_r[has][:, None], axis=1)
    alpha[has] = np.asarray(mesh.corner_angles)[f, c]
    r = rescale_factors(mesh)
    theta = r[owner_r] * segment_exclusive_cumsum(alpha, seg_first)
    # closing knot (2π, 2π) after each vertex's ring
    new_counts = counts + 1
    offsets = np.concatenate([[0], np.cumsum(new_counts)])
    total = int(offsets[-1])
    slot = np.arange(len(rv)) + owner_r  # one extra slot per earlier vertex
    B = np.empty(total)
    T = np.empty(total)
    B[slot] = beta
    T[slot] = theta
    B[offsets[1:] - 1] = TWO_PI
    T[offsets[1:] - 1] = TWO_PI
    return offsets, np.repeat(np.arange(nV), new_counts), B, T


def _map(mesh, angle, src, dst):
    off, own, B, T = polar_knots(mesh)
    K = {"beta": B, "theta": T}
    a, b = K[src], K[dst]
    q = np.mod(angle, TWO_PI)
    below = a <= q[own]
    cnt = np.bincount(own, weights=below, minlength=mesh.n_vertices).astype(np.int64)
    lo = off[:-1] + np.maximum(cnt, 1) - 1
    lo = np.minimum(lo, off[1:] - 2)
    hi = lo + 1
    w = (q - a[lo]) / (a[hi] - a[lo])
    return b[lo] + w * (b[hi] - b[lo])


def world_to_vertex(mesh, W) -> np.ndarray:
    """(nV, 3) world vectors (one per vertex; the normal component is discarded) → (nV,)
    complex in the rescaled vertex frames, same length as the tangential projection."""
    W = np.asarray(W, dtype=np.float64)
    if W.shape != (mesh.n_vertices, 3):
        raise ValueError(f"W must have shape ({mesh.n_vertices}, 3), got {W.shape}")
    fr = np.asarray(mesh.vertex_frames)
    x = np.einsum("ij,ij->i", W, fr[:, 0])
    y = np.einsum("ij,ij->i", W, fr[:, 1])
    theta = _map(mesh, np.arctan2(y, x), "beta", "theta")
    return np.hypot(x, y) * np.exp(1j * theta)


def vertex_to_world(mesh, z) -> np.ndarray:
    """(nV,) complex in the rescaled vertex frames → (nV, 3) world vectors in the plane of
    ``mesh.vertex_frames`` (inverse of :func:`world_to_vertex`)."""
    z = np.asarray(z)
    if z.shape != (mesh.n_vertices,):
        raise ValueError(f"z must have shape ({mesh.n_vertices},), got {z.shape}")
    beta = _map(mesh, np.angle(z), "theta", "beta")
    fr = np.asarray(mesh.vertex_frames)
    return np.abs(z)[:, None] * (np.cos(beta)[:, None] * fr[:, 0] + np.sin(beta)[:, None] * fr[:, 1])

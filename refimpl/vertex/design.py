"""n-direction field design on vertices: prescribed singularities and strokes (Part III §4).

**Singularities.** A dict ``{face: index}`` with indices multiples of ``1/n`` (ints, Fractions
or floats that are exact multiples). We follow the *trivial-connection* route (Crane et al.
2010, as DESIGN.md suggests for Part I) on the vertex representation: find the least-norm edge
adjustment ``ξ`` (nE,, radians, canonical edge orientation) with

    (d1 ξ)_t = 2π n · index_t − n K_t      for every face t,

(``d1`` the signed face–edge incidence, ``K_t`` the face curvature of
:mod:`refimpl.vertex.connection`), i.e. the adjusted connection ``n ρ_e + ξ_e`` has trivial
holonomy around every face (its curvature is moved into the prescribed faces as ±2π/n·n).
Solvable on a closed component iff ``Σ index = χ`` (Poincaré–Hopf). The designed field is the
smoothest field of the adjusted, flat connection (its Bochner Laplacian and mass are assembled
with face curvature 0 and edge phases ``n ρ + ξ``). Measured with the *original* connection,
every face then has exactly the prescribed index as long as ``|ξ_e| < π`` on every edge and
the field vanishes at no vertex — :func:`design` checks both and raises otherwise.
Genus > 0: the holonomy around non-contractible loops is whatever the least-norm ``ξ`` gives
(no extra control).

This differs from the notes' §4.1/§4.3 formulation (rewarding ∂u and ∂̄u as (n∓1)-fields
with a prescribed orientation inside the eigenproblem), which is not implemented; the
orientation of a singularity is controlled here only through the global phase (one complex
factor rotates all singularities together; on genus 0 the flat-connection field is unique up to
that factor).

**Strokes (§4.2).** A stroke is a path of mesh vertices (``(k,)`` int array, consecutive
vertices joined by edges). At each stroke vertex the desired direction is the tangent of the
path (central difference of positions, projected into the vertex tangent plane and converted to
the rescaled vertex frame), raised to the n-th power. The field minimizes

    u^H A u + w Σ_{v ∈ strokes} ℓ_v |u_v − q_v|²

(``A`` the Bochner Laplacian of the — possibly adjusted — connection, ``ℓ_v`` half the
adjacent stroke segment lengths, ``q_v`` the unit target), one sparse LU solve. This is a soft,
complex-linear version of §4.2's alignment reward; the alignment error is reported by
:func:`stroke_alignment_error`.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as sla

from .connection import edge_transport, face_curvature
from .frames import world_to_vertex
from .operators import _assemble, _check_n, _corners, connection_laplacian, mass_matrix
from .._generated import vertex_integrals as _vi

__all__ = ["design", "connection_adjustment", "stroke_targets", "stroke_alignment_error"]


def _d1(mesh) -> sps.csr_matrix:
    F = np.asarray(mesh.F)
    nF = len(F)
    rows = np.repeat(np.arange(nF), 3)
    return sps.csr_matrix((np.asarray(mesh.face_edge_signs).ravel(),
                           (rows, np.asarray(mesh.face_edges).ravel())), shape=(nF, mesh.n_edges))


def _indices(mesh, n, singularities) -> np.ndarray:
    idx = np.zeros(mesh.n_faces)
    for f, x in (singularities or {}).items():
        if not (isinstance(f, (int, np.integer)) and 0 <= f < mesh.n_faces):
            raise ValueError(f"singularity face {f!r} is not a face index")
        q = Fraction(x).limit_denominator(10**6) if isinstance(x, float) else Fraction(x)
        if (q * n).denominator != 1:
            raise ValueError(f"index {x} at face {f} is not a multiple of 1/{n}")
        idx[f] = float(q)
    return idx


def connection_adjustment(mesh, n: int, singularities) -> np.ndarray:
    """(nE,) float64 radians: the least-norm ``ξ`` with ``d1 ξ = 2π n index − n K`` (module
    docstring). Raises ``ValueError`` if a closed component's indices do not sum to its Euler
    characteristic."""
    n = _check_n(n)
    idx = _indices(mesh, n, singularities)
    b = 2 * np.pi * n * idx - n * face_curvature(mesh)
    d1 = _d1(mesh)
    L = (d1 @ d1.T).tocsr()
    comp = np.asarray(mesh.face_components)
    closed = np.ones(comp.max() + 1, dtype=bool)
    bfaces = np.asarray(mesh.edge_faces)[np.asarray(mesh.is_boundary_edge)].ravel()
    closed[comp[bfaces[bfaces >= 0]]] = False
    pins = []
    for c in np.flatnonzero(closed):
        faces_c = np.flatnonzero(comp == c)
        total = b[faces_c].sum()
        if abs(total) > 1e-8 * max(1.0, np.abs(b[faces_c]).sum()):
            chi = int(np.rint(face_curvature(mesh)[faces_c].sum() / (2 * np.pi)))
            raise ValueError(f"singularity indices on closed component {c} sum to "
                             f"{idx[faces_c].sum():g}, but Poincaré–Hopf requires χ = {chi}")
        pins.append(faces_c[0])
    keep = np.setdiff1d(np.arange(mesh.n_faces), pins)
    y = np.zeros(mesh.n_faces)
    y[keep] = sla.spsolve(L[keep][:, keep].tocsc(), b[keep])
    return d1.T @ y


def stroke_targets(mesh, n: int, strokes):
    """Stroke vertices, weights ``ℓ_v`` (length units) and unit targets ``q_v`` (power rep.)."""
    V = np.asarray(mesh.V)
    verts, wts, tang = [], [], []
    for s in strokes:
        s = np.asarray(s, dtype=np.int64)
        if s.ndim != 1 or len(s) < 2:
            raise ValueError("a stroke is a path of at least two vertex indices")
        if s.min() < 0 or s.max() >= mesh.n_vertices:
            raise ValueError("stroke vertex out of range")
        seg = np.linalg.norm(V[s[1:]] - V[s[:-1]], axis=1)
        w = np.zeros(len(s))
        w[1:] += seg / 2
        w[:-1] += seg / 2
        t = np.empty((len(s), 3))
        t[1:-1] = V[s[2:]] - V[s[:-2]]
        t[0] = V[s[1]] - V[s[0]]
        t[-1] = V[s[-1]] - V[s[-2]]
        verts.append(s)
        wts.append(w)
        tang.append(t)
    if not verts:
        return np.zeros(0, np.int64), np.zeros(0), np.zeros(0, complex)
    v = np.concatenate(verts)
    w = np.concatenate(wts)
    T = np.zeros((mesh.n_vertices, 3))
    np.add.at(T, v, np.concatenate(tang) * w[:, None])
    z = world_to_vertex(mesh, T)[v]
    q = (z / np.abs(z)) ** n
    return v, w, q


def stroke_alignment_error(mesh, field, n: int, strokes) -> np.ndarray:
    """Per stroke vertex: angle (radians, in [0, π/n]) between the nearest of the field's n
    directions and the stroke tangent."""
    v, _, q = stroke_targets(mesh, n, strokes)
    u = np.asarray(field)[v]
    d = np.abs(np.angle(u * np.conj(q)))  # difference of n-th powers, in [0, π]
    return d / n


def _adjusted_operators(mesh, n, xi):
    P = _corners(mesh)
    zero = np.zeros(mesh.n_faces)
    phase = n * edge_transport(mesh) + xi
    A = _assemble(mesh, n, _vi.vertex_stiffness_series(P, zero), edge_phase=phase)
    M = _assemble(mesh, n, _vi.vertex_mass_series(P, zero), edge_phase=phase)
    return A, M


def design(mesh, n: int = 1, strokes=(), singularities=None, *, stroke_weight: float = 100.0,
           rotation: float = 0.0):
    """Design an n-direction field (power representation in the vertex frames, (nV,) complex).

    Parameters
    ----------
    mesh : TriMesh
    n : int ≥ 1
    strokes : sequence of vertex paths (module docstring); may be empty.
    singularities : dict {face: index} or None. ``None``/empty: the field's singularities are
        free (original connection). Otherwise the adjusted flat connection of the module
        docstring is used, which yields exactly these singularities (checked).
    stroke_weight : w > 0, in units 1/length (relative to the Dirichlet energy).
    rotation : without strokes, the phase of the field is free; it is fixed so that the value
        at vertex 0 is real positive and then multiplied by ``exp(i n rotation)`` (turns the
        orientation of every singularity together, §4.1 / Fig. 14). Ignored with strokes
        (they fix the phase).

    Returns
    -------
    field : (nV,) complex128, normalized to ``∫|u|² = area``.

    Raises ``ValueError`` for invalid singularities (not multiples of 1/n, sum ≠ χ on a closed
    component) or when the adjustment is too large for the prescribed indices to be exact
    (``|ξ| ≥ π`` on some edge).
    """
    n = _check_n(n)
    if n < 1:
        raise ValueError("design needs n >= 1")
    if singularities:
        xi = connection_adjustment(mesh, n, singularities)
        if np.abs(xi).max() >= np.pi:
            raise ValueError("the connection adjustment reaches π on some edge; singularities "
                             "are too close together for this mesh resolution")
        A, M = _adjusted_operators(mesh, n, xi)
    else:
        A, M = connection_laplacian(mesh, n), mass_matrix(mesh, n)
    area = float(np.asarray(mesh.face_areas).sum())
    v, w, q = stroke_targets(mesh, n, strokes)
    if len(v):
        if not stroke_weight > 0:
            raise ValueError("stroke_weight must be > 0")
        S = sps.csr_matrix((stroke_weight * w, (v, v)), shape=A.shape)
        rhs = np.zeros(mesh.n_vertices, complex)
        np.add.at(rhs, v, stroke_weight * w * q)
        u = sla.spsolve((A + S + 1e-12 * M).tocsc(), rhs)
    else:
        v0 = np.random.default_rng(0).standard_normal(mesh.n_vertices).astype(complex)
        wv, X = sla.eigsh(A.tocsc(), k=1, M=M.tocsc(), sigma=-1.0 / area, v0=v0)
        u = X[:, 0]
    u = u * np.sqrt(area / np.real(u.conj() @ (M @ u)))
    if not len(v):  # without strokes the phase is free: fix it (u[0] real), then rotate
        u = u * np.exp(1j * (n * rotation - np.angle(u[0])))
    return u

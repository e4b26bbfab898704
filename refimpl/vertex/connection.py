"""Vertex tangent spaces by angle rescaling and the discrete connection between them.

Notes Part III §1.1 (Eq. 21) and §2.2 (Eq. 25). Everything here is intrinsic: it uses only the
corner angles of the mesh, never the embedding.

Conventions (chapter ``chapters/03_vertex_based.py`` §1–2; they are frozen by the tests):

* **Vertex frame.** The tangent space of vertex ``v`` is the plane of its *geodesic polar map*:
  the one-ring is flattened by multiplying every corner angle at ``v`` by
  ``r_v = 2π / Σ_t α_v,t`` (Eq. 21) for an interior vertex. For a **boundary vertex**
  ``r_v = 1`` (the fan keeps its true opening angle; see below). Polar angle 0 is the edge to
  the first one-ring neighbour ``mesh.one_ring_vertices[mesh.one_ring_offsets[v]]`` (the same
  edge that fixes ``e1`` of ``mesh.vertex_frames``), angles increase counter-clockwise seen from
  outside. A tangent vector at ``v`` is the complex number ``z`` with ``arg z`` measured in that
  polar angle; ``|z|`` is its length.
* **Edge angles.** ``θ_vw`` is the rescaled polar angle of the edge ``v → w`` at ``v``.
* **Transport.** Components are carried from the frame of ``i`` to the frame of ``j`` along the
  edge by the multiplication ``z_j = exp(i ρ_ij) z_i``, ``ρ_ij = θ_ji + π − θ_ij`` (the vector
  keeps its angle to the edge; Levi-Civita in the polar maps). ``ρ_ji = −ρ_ij``.
  *Sign versus the notes:* §2.2 and §2.3 write transition angles as rotations of the *frames*
  (``Φ = e_t exp[−i(ρ + ∫ω)]``), so the notes' angles are the negatives of ours; errata E14.
* **Curvature.** The holonomy of the loop ``i → j → k → i`` around a counter-clockwise face
  ``t = (i, j, k)`` is ``exp(i(ρ_ij + ρ_jk + ρ_ki))``; its exact real lift is
  ``K_t = Σ_{v ∈ t} (r_v − 1) α_v,t`` (radians). For an interior vertex the lifts of its faces
  sum to its angle defect ``κ_v`` (the defect is spread over the fan proportionally to corner
  angle); boundary vertices contribute nothing, so on any mesh
  ``Σ_t K_t = Σ_{v interior} κ_v = 2πχ − Σ_{v boundary} (π − Σ_t α_v,t)``
  (Gauss–Bonnet; on a closed mesh ``Σ_t K_t = 2πχ``).

Boundary decision (errata E19): rescaling a boundary fan to the half-plane (``r_v = π/Σα``)
would put the boundary's geodesic curvature into the faces as if it were Gaussian curvature; a
flat disk would then have no parallel field. With ``r_v = 1`` a flat domain has ``K_t = 0`` and constant fields
are parallel (zero Dirichlet energy, natural boundary conditions).
"""

from __future__ import annotations

import weakref

import numpy as np

from ..geometry import wrap_angle
from ..mesh import frozen
from ..topology import NEXT, PREV

__all__ = [
    "rescale_factors",
    "corner_edge_angles",
    "edge_transport",
    "half_edge_transport",
    "face_curvature",
    "wrap_angle",
]



# TriMesh is immutable, so per-mesh derived arrays can be cached; entries die with the mesh.
_CACHE: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _cached(mesh, key, compute):
    """``compute()`` once per (mesh, key); meshes that cannot be weakly referenced are not
    cached. Cached arrays are :func:`refimpl.mesh.frozen` (read-only for good, like the mesh's
    own)."""
    try:
        store = _CACHE.setdefault(mesh, {})
    except TypeError:
        return compute()
    if key not in store:
        val = compute()
        if isinstance(val, tuple):
            val = tuple(frozen(a) if isinstance(a, np.ndarray) else a for a in val)
        elif isinstance(val, np.ndarray):
            val = frozen(val)
        store[key] = val
    return store[key]


def segment_exclusive_cumsum(values: np.ndarray, seg_first: np.ndarray) -> np.ndarray:
    """Exclusive prefix sums restarted at every segment: ``out[k] = Σ values[seg_first[k]:k]``.

    Entries of one segment are contiguous and ``seg_first[k]`` is the first entry of k's
    segment. Summed sequentially *within* each segment (one vectorized step per position, so
    the loop runs max-segment-length times, not once per element): a global cumulative sum
    would carry an absolute round-off growing with the number of earlier segments (1e-11 rad
    after 10⁴ vertices), which breaks the exact agreement of angles seen from two faces.
    """
    values = np.asarray(values, dtype=np.float64)
    out = np.zeros_like(values)
    if len(values) == 0:
        return out
    pos = np.arange(len(values)) - seg_first
    order = np.argsort(pos, kind="stable")
    bounds = np.searchsorted(pos[order], np.arange(1, int(pos.max()) + 2))
    for l in range(1, int(pos.max()) + 1):
        ks = order[bounds[l - 1]:bounds[l]]
        out[ks] = out[ks - 1] + values[ks - 1]
    return out


def rescale_factors(mesh) -> np.ndarray:
    """(nV,) float64, dimensionless: ``r_v = 2π / Σ_t α_v,t`` at interior vertices (notes
    Eq. 21), ``1`` at boundary vertices (module docstring)."""
    F = np.asarray(mesh.F)
    total = np.bincount(F.ravel(), weights=np.asarray(mesh.corner_angles).ravel(),
                        minlength=mesh.n_vertices)
    return np.where(np.asarray(mesh.is_boundary_vertex), 1.0, 2.0 * np.pi / total)


def corner_edge_angles(mesh) -> tuple[np.ndarray, np.ndarray]:
    """Rescaled polar angles of the two edges leaving each corner, in that corner's vertex frame.

    Returns ``(theta_next, theta_prev)``, each (nF, 3) float64 radians: for corner ``c`` of face
    ``f`` at vertex ``v = F[f, c]``, ``theta_next[f, c] = θ_{v, F[f, c+1]}`` and
    ``theta_prev[f, c] = θ_{v, F[f, c+2]} = theta_next[f, c] + r_v α_{f,c}`` (the face is
    counter-clockwise, so its corner sweeps from the next to the previous vertex). Values lie in
    ``[0, 2π]`` (``theta_prev`` of the last fan face of an interior vertex is ``2π``, the same
    direction as 0).
    """
    return _cached(mesh, "corner_edge_angles", lambda: _corner_edge_angles(mesh))


def _corner_edge_angles(mesh):
    F = np.asarray(mesh.F)
    nV = mesh.n_vertices
    offsets = np.asarray(mesh.one_ring_offsets)
    ring_faces = np.asarray(mesh.one_ring_faces)
    counts = np.diff(offsets)
    owner = np.repeat(np.arange(nV), counts)
    keep = ring_faces >= 0
    f = ring_faces[keep]
    v = owner[keep]
    c = np.argmax(F[f] == v[:, None], axis=1)
    alpha = np.asarray(mesh.corner_angles)[f, c]
    r = rescale_factors(mesh)
    # exclusive cumulative angle along each fan (entries of one vertex are contiguous, in order)
    start = np.flatnonzero(np.r_[True, v[1:] != v[:-1]])
    seg_first = np.repeat(start, np.diff(np.r_[start, len(v)]))
    before = segment_exclusive_cumsum(alpha, seg_first)
    theta_next = np.empty(F.shape)
    theta_next[f, c] = r[v] * before
    theta_prev = theta_next + r[F] * np.asarray(mesh.corner_angles)
    return theta_next, theta_prev


def half_edge_transport(mesh) -> np.ndarray:
    """(nF, 3) float64 radians: ``ρ`` of the half-edge from corner ``c`` to corner ``c+1`` of
    each face, ``ρ = θ_{c+1, c} + π − θ_{c, c+1}`` (module docstring). Equal to the
    :func:`edge_transport` of that edge (sign-adjusted) up to a multiple of 2π."""
    def compute():
        tn, tp = corner_edge_angles(mesh)
        return tp[:, NEXT] + np.pi - tn

    return _cached(mesh, "half_edge_transport", compute)


def edge_transport(mesh) -> np.ndarray:
    """(nE,) float64 radians: ``ρ_e`` for the canonical orientation ``i → j`` (``i < j``) of
    each edge of ``mesh.edges``, wrapped to ``(−π, π]``. Transport of vertex-frame components:
    ``z_j = exp(i ρ_e) z_i``; for the n-th power bundle (n-direction fields in the power
    representation) use ``exp(i n ρ_e)``."""
    return _cached(mesh, "edge_transport", lambda: _edge_transport(mesh))


def _edge_transport(mesh):
    rho = half_edge_transport(mesh)
    # half-edge c -> c+1 is local edge k = c+2 (opposite corner c+2)
    k = PREV  # for c = 0, 1, 2 the local edge is 2, 0, 1
    fe = np.asarray(mesh.face_edges)[:, k]
    sg = np.asarray(mesh.face_edge_signs)[:, k]
    out = np.empty(mesh.n_edges)
    out[fe.ravel()] = (sg * rho).ravel()  # both faces of an edge agree mod 2π
    return wrap_angle(out)


def face_curvature(mesh) -> np.ndarray:
    """(nF,) float64 radians: the exact lift ``K_t = Σ_{v∈t} (r_v − 1) α_v,t`` of the face
    holonomy ``ρ_ij + ρ_jk + ρ_ki`` (mod 2π). This is the integrated curvature of the discrete
    connection over ``t`` (``K = −dω`` in the notes' Introduction §3.4, Part III §3.1); for the
    n-th power bundle the curvature is ``n K_t``. Sum over faces: module docstring."""
    def compute():
        F = np.asarray(mesh.F)
        r = rescale_factors(mesh)
        return ((r[F] - 1.0) * np.asarray(mesh.corner_angles)).sum(axis=1)

    return _cached(mesh, "face_curvature", compute)

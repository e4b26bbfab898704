"""Metric and embedding quantities of a triangle mesh: pure functions of ``V``, ``F`` and
topology arrays.

Quantities that depend only on the metric are also offered from squared edge lengths
(``*_from_lengths``), so that they can be checked on intrinsic input and against the embedded
route. Units: lengths in the units of ``V``, areas in those units squared, angles in radians.

Per-corner arrays are (nF, 3): entry ``[f, k]`` belongs to corner ``k`` of face ``f``. Per
local-edge arrays are (nF, 3) too: entry ``[f, k]`` belongs to the edge opposite corner ``k``
(see :mod:`refimpl.topology`).

Dual-area vocabulary (one name each, in every part of refimpl):

* ``circumcentric`` — the signed dual cells of the circumcentres (DEC, notes Part II §3.1):
  :func:`circumcentric_areas` / ``TriMesh.circumcentric_areas`` ``= Σ |e|² cot θ / 8``, the
  vertex mass ``mass_matrix(mesh, "circumcentric")``, ``refimpl.edge.star0(mesh,
  "circumcentric")`` and the star ``⋆1 = (cot α + cot β)/2``, the face dual-edge weights
  ``|e|/|e*|`` (``weights="circumcentric"`` of ``refimpl.face.smoothest_field``, the trivial
  connection's ``norm="circumcentric"``). Negative near obtuse triangles (non-Delaunay edges).
* ``mixed`` — Meyer et al. 2003, circumcentric on non-obtuse faces and ``|t|/2, |t|/4, |t|/4``
  on obtuse ones, always positive: ``mass_matrix(mesh, "mixed")``. This is what libigl calls
  ``MASSMATRIX_TYPE_VORONOI`` and gpytoolbox ``type="voronoi"``; refimpl does not use the word
  "voronoi" for either (errata E52), except in the verification protocol's operator name
  ``mass_matrix[voronoi]``, which is the signed circumcentric one.
* ``barycentric`` — a third of each incident face (:func:`barycentric_areas`).
"""

from __future__ import annotations

import numpy as np

from .topology import NEXT, PREV

__all__ = [
    "wrap_angle",
    "corner_positions",
    "cross",
    "area_vectors_and_lengths",
    "face_metric",
    "face_metric_fast",
    "corner_angles_from",
    "cotangents_from",
    "face_area_vectors",
    "face_areas",
    "face_normals",
    "local_edge_lengths_squared",
    "corner_angles",
    "corner_angles_from_lengths",
    "cotangents",
    "cotangents_from_lengths",
    "face_areas_from_lengths",
    "local_lengths_squared_from_edge_lengths",
    "degenerate_faces_from_lengths",
    "face_layouts_from_lengths",
    "vertex_normals",
    "barycentric_areas",
    "circumcentric_areas",
    "angle_defects",
    "face_frames",
    "vertex_frames",
]


def wrap_angle(x):
    """Map angles (radians) to ``(−π, π]``, elementwise."""
    x = np.asarray(x, dtype=np.float64)
    return np.pi - np.mod(np.pi - x, 2.0 * np.pi)


def corner_positions(mesh, *, layouts: bool = False) -> np.ndarray:
    """(nF, 3, 3) float64 corner positions ``P[f, k] = V[F[f, k]]`` of a mesh, the input of the
    generated element kernels. ``layouts=True`` lets an intrinsic mesh (no ``V``) give its
    per-face isometric layouts instead, for kernels that depend on the corners only up to a
    rigid motion of each face."""
    if layouts and getattr(mesh, "is_intrinsic", False):
        return np.asarray(mesh.face_layouts)
    F = np.asarray(mesh.F)
    # np.take on the flat index is faster than V[F] for large meshes
    return np.take(np.asarray(mesh.V, dtype=np.float64), F.ravel(), axis=0).reshape(F.shape + (3,))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays, written out: np.cross is several times
    slower on long (n, 3) arrays."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def face_area_vectors(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(nF, 3): (p1 - p0) x (p2 - p0), twice the area times the unit normal (CCW faces point out)."""
    p0 = V[F[:, 0]]
    return cross(V[F[:, 1]] - p0, V[F[:, 2]] - p0)


def face_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(nF,): triangle areas |t|."""
    return 0.5 * np.linalg.norm(face_area_vectors(V, F), axis=1)


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(nF, 3): unit normals, right-handed with the face's vertex order."""
    n = face_area_vectors(V, F)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def area_vectors_and_lengths(V: np.ndarray, F: np.ndarray):
    """Both ``face_area_vectors`` and ``local_edge_lengths_squared`` from one gather of the
    corner positions (the first two results of :func:`face_metric`)."""
    area_vectors, l2, _, _ = face_metric(V, F)
    return area_vectors, l2


_BLOCK = 16384  # faces per block in face_metric: the temporaries stay in cache


def face_metric(V: np.ndarray, F: np.ndarray, *, fast: bool = True):
    """Everything validation and the cotan Laplacian need from the positions.

    Returns ``(area_vectors, l2, areas, degenerate)``:

    * ``area_vectors`` (nF, 3): (p1 - p0) x (p2 - p0) = 2 |t| n (CCW faces point out);
    * ``l2`` (nF, 3): squared length of the edge opposite corner k,
      |p_{k+2} - p_{k+1}|^2 (length^2);
    * ``areas`` (nF,): |t| = |area_vectors| / 2 (length^2);
    * ``degenerate`` (nF,) bool: |2 t|^2 <= (16 eps max_k l2_k)^2, the zero-area test of
      :func:`refimpl.validation.zero_area_faces` (same arithmetic).

    This is the reference form (below, as written). ``fast=True`` (the default) evaluates the
    same formulas by :func:`face_metric_fast` in one blocked pass; the two agree to rounding
    (tested).
    """
    if fast:
        return face_metric_fast(V, F)
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F)
    p0, p1, p2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    area_vectors = np.cross(p1 - p0, p2 - p0)
    opposite = (p2 - p1, p0 - p2, p1 - p0)  # the edge opposite corner k = 0, 1, 2
    l2 = np.stack([np.einsum("fi,fi->f", d, d) for d in opposite], axis=1)
    d2 = np.einsum("fi,fi->f", area_vectors, area_vectors)  # |2 t|^2
    areas = 0.5 * np.sqrt(d2)
    degenerate = d2 <= (16.0 * np.finfo(np.float64).eps * l2.max(axis=1)) ** 2
    return area_vectors, l2, areas, degenerate


def face_metric_fast(V: np.ndarray, F: np.ndarray):
    """:func:`face_metric` in one pass over the positions (same formulas, same outputs to
    rounding).

    The faces are processed in blocks of ``_BLOCK`` with one gather of the corner positions
    per block and every product written out per coordinate, so that no whole-array
    temporary is allocated, page-faulted and streamed through memory once per operation.
    A loop over blocks, not over faces.
    """
    n = len(F)
    area_vectors = np.empty((n, 3))
    l2 = np.empty((n, 3))
    areas = np.empty(n)
    degenerate = np.empty(n, dtype=bool)
    eps16 = 16.0 * np.finfo(np.float64).eps
    for s in range(0, n, _BLOCK):
        e = min(s + _BLOCK, n)
        P = np.take(V, F[s:e], axis=0)  # (b, 3, 3) corner positions of the block
        ax, ay, az = (P[:, 2, i] - P[:, 1, i] for i in range(3))  # edge opposite corner 0
        bx, by, bz = (P[:, 0, i] - P[:, 2, i] for i in range(3))  # ... corner 1
        cx, cy, cz = (P[:, 1, i] - P[:, 0, i] for i in range(3))  # ... corner 2
        la = ax * ax + ay * ay + az * az
        lb = bx * bx + by * by + bz * bz
        lc = cx * cx + cy * cy + cz * cz
        l2[s:e, 0], l2[s:e, 1], l2[s:e, 2] = la, lb, lc
        nx = by * cz - bz * cy  # (p1 - p0) x (p2 - p0) = c x (-b) = b x c
        ny = bz * cx - bx * cz
        nz = bx * cy - by * cx
        area_vectors[s:e, 0], area_vectors[s:e, 1], area_vectors[s:e, 2] = nx, ny, nz
        d2 = nx * nx + ny * ny + nz * nz
        np.multiply(0.5, np.sqrt(d2), out=areas[s:e])
        bound = eps16 * np.maximum(np.maximum(la, lb), lc)
        np.less_equal(d2, bound * bound, out=degenerate[s:e])
    return area_vectors, l2, areas, degenerate


def local_edge_lengths_squared(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(nF, 3): squared length of the edge opposite each corner."""
    p0, p1, p2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    out = np.empty((len(F), 3))
    for k, (a, b) in enumerate(((p1, p2), (p2, p0), (p0, p1))):  # three corners
        d = b - a
        out[:, k] = np.einsum("fi,fi->f", d, d)
    return out


def corner_angles(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(nF, 3): interior angle at each corner, in (0, pi): atan2(2 |t|, a.b) with a, b the
    edge vectors leaving the corner; accurate near 0 and pi, where arccos is not."""
    return corner_angles_from(local_edge_lengths_squared(V, F), face_areas(V, F))


def cotangents(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(nF, 3): cot of the angle at each corner, a.b / (2 |t|). It weighs the opposite edge in
    the cotan Laplacian (notes Part I Eq. 11)."""
    return cotangents_from(local_edge_lengths_squared(V, F), face_areas(V, F))


def corner_angles_from(l2: np.ndarray, areas: np.ndarray) -> np.ndarray:
    """(nF, 3): corner angles from squared opposite-edge lengths and face areas. Uses
    2 a.b = l_{k+1}^2 + l_{k+2}^2 - l_k^2 (law of cosines) and |a x b| = 2 |t|."""
    return np.arctan2(4.0 * areas[:, None], l2[:, NEXT] + l2[:, PREV] - l2)


def cotangents_from(l2: np.ndarray, areas: np.ndarray) -> np.ndarray:
    """(nF, 3): cot of corner angles from squared opposite-edge lengths and face areas,
    (l_{k+1}^2 + l_{k+2}^2 - l_k^2) / (4 |t|) (the form libigl's cotmatrix_entries uses)."""
    return (l2[:, NEXT] + l2[:, PREV] - l2) / (4.0 * areas[:, None])


def face_areas_from_lengths(l2: np.ndarray) -> np.ndarray:
    """(nF,): areas from squared edge lengths (nF, 3), by Kahan's cancellation-free Heron
    formula on the lengths sorted a ≥ b ≥ c:
    A = ¼ √((a + (b + c)) (c − (a − b)) (c + (a − b)) (a + (b − c))), parentheses as written
    (W. Kahan, "Miscalculating area and angles of a needle-like triangle", 2014). Accurate to a
    few ulps even on needles, where the squared-length form 16A² = 2(ab+bc+ca) − (a²+b²+c²)
    loses eps l_max²/A relative. A violated triangle inequality gives 0 (the validation rejects such faces)."""
    L = np.sort(np.sqrt(np.asarray(l2, dtype=np.float64)), axis=1)
    c, b, a = L[:, 0], L[:, 1], L[:, 2]
    prod = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c))
    return 0.25 * np.sqrt(np.maximum(prod, 0.0))


def local_lengths_squared_from_edge_lengths(lengths: np.ndarray, face_edges: np.ndarray
                                            ) -> np.ndarray:
    """(nF, 3): squared length of the edge opposite each corner, gathered from per-edge
    lengths (nE,) in canonical edge order through ``face_edges`` (nF, 3) (intrinsic route)."""
    lengths = np.asarray(lengths, dtype=np.float64)
    return lengths[face_edges] ** 2


def degenerate_faces_from_lengths(l2: np.ndarray) -> np.ndarray:
    """Faces (int64 indices) whose squared edge lengths (nF, 3) violate the triangle
    inequality or attain it up to rounding: 16 A^2 (Heron, as in
    :func:`face_areas_from_lengths`) at most 4 (16 eps l_max^2)^2. That is the threshold of
    :func:`refimpl.validation.zero_area_faces` on |2A| <= 16 eps l_max^2, so an intrinsic mesh
    and its embedded twin reject the same faces. (With squared lengths,
    16 A^2 = (a+b+c)(-a+b+c)(a-b+c)(a+b-c) in the lengths a, b, c: negative exactly when the
    triangle inequality fails.)"""
    a, b, c = l2[:, 0], l2[:, 1], l2[:, 2]
    sixteen_a2 = 2.0 * (a * b + b * c + c * a) - (a * a + b * b + c * c)
    bound = 16.0 * np.finfo(np.float64).eps * l2.max(axis=1)
    return np.flatnonzero(~(sixteen_a2 > 4.0 * bound * bound))


def face_layouts_from_lengths(l2: np.ndarray) -> np.ndarray:
    """(nF, 3, 3): an isometric copy of every triangle in the z = 0 plane, CCW (normal +z),
    from its squared opposite-edge lengths (nF, 3): corner 0 at the origin, corner 1 on the
    positive x axis at distance |e_2|, corner 2 at (x, y, 0) with
    x = (l_2^2 + l_1^2 - l_0^2) / (2 |e_2|) (law of cosines) and y = 2 |t| / |e_2| > 0.

    Each face is laid out on its own (the copies do not fit together): this is the input for
    per-face kernels that take corner positions but depend on them only up to a rigid motion
    (P1 mass, circumcentric and mixed dual areas), so an intrinsic mesh can use them. Never
    use it for world-space vectors."""
    c = np.sqrt(l2[:, 2])
    area = face_areas_from_lengths(l2)
    P = np.zeros((len(l2), 3, 3))
    P[:, 1, 0] = c
    P[:, 2, 0] = (l2[:, 2] + l2[:, 1] - l2[:, 0]) / (2.0 * c)
    P[:, 2, 1] = 2.0 * area / c
    return P


def cotangents_from_lengths(l2: np.ndarray) -> np.ndarray:
    """(nF, 3): cot of corner angles from squared edge lengths alone (intrinsic route)."""
    return cotangents_from(l2, face_areas_from_lengths(l2))


def corner_angles_from_lengths(l2: np.ndarray) -> np.ndarray:
    """(nF, 3): corner angles from squared edge lengths alone (intrinsic route)."""
    return corner_angles_from(l2, face_areas_from_lengths(l2))


def vertex_normals(V: np.ndarray, F: np.ndarray, angles: np.ndarray, normals: np.ndarray):
    """(nV, 3): unit vertex normals, the incident face normals weighted by corner angle
    (Thürrner and Wüthrich 1998): unlike area weights, independent of how a fan is split."""
    acc = np.zeros((len(V), 3))
    w = angles[:, :, None] * normals[:, None, :]
    for axis in range(3):  # three scatter-adds, one per coordinate, not a loop over elements
        acc[:, axis] = np.bincount(F.ravel(), weights=w[:, :, axis].ravel(), minlength=len(V))
    return acc / np.linalg.norm(acc, axis=1, keepdims=True)


def barycentric_areas(F: np.ndarray, areas: np.ndarray, n_vertices: int) -> np.ndarray:
    """(nV,): one third of the incident face areas (the lumped a_i of the notes' Notations)."""
    return np.bincount(F.ravel(), weights=np.repeat(areas / 3.0, 3), minlength=n_vertices)


def circumcentric_areas(F: np.ndarray, l2: np.ndarray, cot: np.ndarray, n_vertices: int):
    """(nV,): signed circumcentric dual areas, sum over faces of (|e|^2 cot(opposite))/8 for the
    two face edges at the vertex. Equals the Voronoi cell area on Delaunay meshes and can be
    negative near obtuse triangles; it is the diagonal DEC Hodge star on 0-forms."""
    w = l2 * cot / 8.0  # per local edge: its half of the circumcentric kite, per endpoint
    per_corner = w[:, NEXT] + w[:, PREV]  # corner k touches local edges k+1 and k+2
    return np.bincount(F.ravel(), weights=per_corner.ravel(), minlength=n_vertices)


def angle_defects(F: np.ndarray, angles: np.ndarray, is_boundary_vertex: np.ndarray):
    """(nV,): discrete Gaussian curvature (integrated). Interior: 2 pi - sum of corner angles.
    Boundary: pi - sum of corner angles (the turning angle of the boundary polygon, i.e. the
    integrated geodesic curvature). With this convention sum(defects) = 2 pi chi exactly
    (Gauss-Bonnet with boundary)."""
    total = np.bincount(F.ravel(), weights=angles.ravel(), minlength=len(is_boundary_vertex))
    return np.where(is_boundary_vertex, np.pi, 2.0 * np.pi) - total


def face_frames(V: np.ndarray, F: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(nF, 2, 3): orthonormal tangent frame per face. e1 points along the face's first edge
    p[F[f,1]] - p[F[f,0]]; e2 = n x e1 (so (e1, e2, n) is right-handed and J e1 = e2)."""
    e1 = V[F[:, 1]] - V[F[:, 0]]
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = cross(normals, e1)
    return np.stack([e1, e2], axis=1)


def vertex_frames(V: np.ndarray, normals: np.ndarray, ring_offsets, ring_vertices):
    """(nV, 2, 3): orthonormal tangent frame per vertex. e1 is the first one-ring edge
    p[ring[0]] - p[v] projected onto the plane orthogonal to the vertex normal; e2 = n x e1."""
    first = ring_vertices[ring_offsets[:-1]]
    d = V[first] - V
    d -= np.einsum("vi,vi->v", d, normals)[:, None] * normals
    e1 = d / np.linalg.norm(d, axis=1, keepdims=True)
    e2 = cross(normals, e1)
    return np.stack([e1, e2], axis=1)


#: Entries of a diagonal star within ``STAR_RTOL`` × (the sum of the absolute values of the
#: terms that make it, :func:`star_rounding`) of zero are zero to rounding: e.g. ⋆1 on the
#: diagonal of a cyclic quad, ``(cot α + cot β)/2`` with ``α + β = π`` in exact arithmetic.
STAR_RTOL = 16 * np.finfo(np.float64).eps

REMEDY = ("refimpl.intrinsic_delaunay(mesh) returns the intrinsic Delaunay triangulation of the "
          "same surface, on which every circumcentric star is positive (or use "
          "kind='barycentric')")


def star_rounding(mesh, degree: int, kind: str = "circumcentric") -> np.ndarray:
    """Per-entry rounding scale of the diagonal ⋆0 (degree 0) or ⋆1 (degree 1):
    ``STAR_RTOL`` × the sum of the absolute terms each entry is computed from. For ⋆1,
    ``½ Σ_faces σ_f`` with ``σ_f = (l0² + l1² + l2²)/(4|t|)`` (each cotangent is
    ``(l_p² + l_q² − l_k²)/(4|t|)``; summing |cot| instead would call a rectangle's
    −8e-16 "negative", its cotangents being 0); for ⋆0 the barycentric area, which bounds its
    terms up to a constant. Entries with ``|x| ≤`` this are zero to rounding."""
    if kind != "circumcentric":
        return np.zeros(mesh.n_vertices if degree == 0 else mesh.n_edges)
    if degree == 0:
        return STAR_RTOL * np.asarray(mesh.barycentric_areas)
    l2 = np.asarray(mesh.edge_lengths)[np.asarray(mesh.face_edges)] ** 2
    sig = l2.sum(axis=1) / (4.0 * np.asarray(mesh.face_areas))
    fe = np.asarray(mesh.face_edges).ravel()
    return STAR_RTOL * 0.5 * np.bincount(fe, weights=np.repeat(sig, 3), minlength=mesh.n_edges)

"""Input validation: turn raw (V, F) arrays into a valid oriented manifold, or raise a typed
:class:`~refimpl.errors.MeshError` that says what is wrong and where.

The checks run in a fixed order, cheapest and most basic first, so a mesh with several defects
reports the one that makes later checks meaningless (an out-of-range index before a non-manifold
edge, a non-manifold edge before an orientation problem).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import errors as E
from . import geometry as G
from . import topology as T

__all__ = ["ValidatedFaces", "ValidatedArrays", "ValidatedLengths", "validate",
           "validate_lengths"]


@dataclass(frozen=True)
class ValidatedFaces:
    """Result of the combinatorial checks, shared by both entry points.

    ``F`` (nF, 3) int64, possibly with faces reversed by ``repair_orientation`` (their
    indices in ``flipped_faces``) and renumbered by ``remove_unreferenced`` (``vertex_map``
    (n_input_vertices,): the new index of every input vertex, -1 for removed ones; identity
    otherwise); ``n_vertices``; ``incidence`` (:class:`refimpl.topology.EdgeIncidence` of
    ``F``) and ``next_corner`` (3 nF,) (:func:`refimpl.topology.corner_next_ccw`), which the
    checks compute and the mesh keeps.
    """

    F: np.ndarray
    n_vertices: int
    incidence: T.EdgeIncidence
    vertex_map: np.ndarray
    flipped_faces: np.ndarray
    next_corner: np.ndarray


@dataclass(frozen=True)
class ValidatedArrays:
    """Result of :func:`validate`: the combinatorial result ``faces``
    (:class:`ValidatedFaces`), the positions ``V`` (nV, 3) (compacted like ``faces.F``) and
    the face metric that the zero-area check computes (:func:`refimpl.geometry.face_metric`,
    oriented like ``faces.F``): ``face_area_vectors`` (nF, 3), ``local_edge_lengths_squared``
    (nF, 3), ``face_areas`` (nF,)."""

    faces: ValidatedFaces
    V: np.ndarray
    face_area_vectors: np.ndarray
    local_edge_lengths_squared: np.ndarray
    face_areas: np.ndarray


@dataclass(frozen=True)
class ValidatedLengths:
    """Result of :func:`validate_lengths`: the combinatorial result ``faces``
    (:class:`ValidatedFaces`), the ``edge_lengths`` (nE,) float64 as given, and from them
    ``local_edge_lengths_squared`` (nF, 3) and ``face_areas`` (nF,) (Kahan's Heron,
    :func:`refimpl.geometry.face_areas_from_lengths`)."""

    faces: ValidatedFaces
    edge_lengths: np.ndarray
    local_edge_lengths_squared: np.ndarray
    face_areas: np.ndarray


def _as_vertex_array(V) -> np.ndarray:
    """(nV, 3) float64 C-contiguous copy (never the caller's array: the mesh freezes it)."""
    V = np.asarray(V)
    if V.ndim != 2 or V.shape[1] != 3:
        raise E.ArrayShapeError(f"V must have shape (nV, 3); got {V.shape}")
    if V.dtype.kind not in "fiu":
        raise E.ArrayShapeError(f"V must hold real numbers; got dtype {V.dtype}")
    return np.array(V, dtype=np.float64, order="C", copy=True)


def _as_face_array(F) -> np.ndarray:
    """(nF, 3) int64 C-contiguous copy (never the caller's array: the mesh freezes it)."""
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3:
        raise E.ArrayShapeError(f"F must have shape (nF, 3); got {F.shape}")
    if F.dtype.kind not in "iu":
        raise E.ArrayShapeError(
            f"F must hold integer vertex indices; got dtype {F.dtype}. Cast explicitly if the "
            "values are integral."
        )
    return np.array(F, dtype=np.int64, order="C", copy=True)


_EPS16 = 16.0 * np.finfo(np.float64).eps
# The range in which squared lengths and areas must lie: the operators' kernels form
# products of two of them (|2t|^2 in the P1 kernels, l2 cot^2, ...), so each must stay within
# the square root of the normal float64 range, with a factor 16 of headroom on the products.
_TINY = float(np.sqrt(16.0 * np.finfo(np.float64).tiny))
_HUGE = float(np.sqrt(np.finfo(np.float64).max / 16.0))
# |2 t|^2 is a normal float64 (neither overflowed nor subnormal) exactly when |t| is in this
# range; outside it the squares that face_metric compares cannot be trusted.
_AREA_TRUSTED = tuple(0.5 * np.sqrt([np.finfo(np.float64).tiny, np.finfo(np.float64).max]))


def zero_area_faces(area_vectors: np.ndarray, l2: np.ndarray) -> np.ndarray:
    """Faces whose doubled area |(p1-p0) x (p2-p0)| is at rounding level: below 16 eps times
    the squared longest edge. Needle triangles above rounding level are valid input (only
    badly conditioned) and are kept. (:func:`refimpl.geometry.face_metric` evaluates the same
    test, with the same arithmetic, in its single pass.) The squares over- or underflow for
    edge lengths beyond about 1e±77, where :func:`rescaled_face_metric` gives the answer
    (:func:`validate` uses it there)."""
    a = area_vectors
    double_area2 = a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1] + a[:, 2] * a[:, 2]
    bound = _EPS16 * np.maximum(np.maximum(l2[:, 0], l2[:, 1]), l2[:, 2])
    return np.flatnonzero(double_area2 <= bound * bound)


def rescaled_face_metric(V: np.ndarray, F: np.ndarray):
    """The zero-area test and the areas of faces ``F`` (k, 3), exact at any scale.

    Returns ``(degenerate, areas)``, (k,) bool and (k,) float64. Each face's edge vectors
    are multiplied by the power of two ``2^-e`` that brings its largest coordinate
    difference into [1/2, 1), so no square over- or underflows; the test is then
    :func:`zero_area_faces`'s |2t|^2 <= (16 eps max_k l2_k)^2, which is invariant under
    scaling and, power-of-two scaling being exact, decides as the unscaled test does wherever
    that one is free of over- and underflow. ``areas`` are scaled back by ``2^2e`` (inf or
    0 where |t| itself is outside the float64 range)."""
    P = np.take(V, F, axis=0)
    d = np.concatenate([P[:, 2] - P[:, 1], P[:, 0] - P[:, 2], P[:, 1] - P[:, 0]], axis=1)
    _, e = np.frexp(np.max(np.abs(d), axis=1))
    ax, ay, az, bx, by, bz, cx, cy, cz = np.ldexp(d, -e[:, None]).T
    # face_metric's arithmetic, operation for operation
    la = ax * ax + ay * ay + az * az
    lb = bx * bx + by * by + bz * bz
    lc = cx * cx + cy * cy + cz * cz
    nx = by * cz - bz * cy
    ny = bz * cx - bx * cz
    nz = bx * cy - by * cx
    d2 = nx * nx + ny * ny + nz * nz
    bound = _EPS16 * np.maximum(np.maximum(la, lb), lc)
    with np.errstate(over="ignore", under="ignore"):
        return d2 <= bound * bound, np.ldexp(0.5 * np.sqrt(d2), 2 * e)


def out_of_range_faces(l2: np.ndarray, areas: np.ndarray, area_vectors=None) -> np.ndarray:
    """Faces whose squared edge lengths ``l2`` (nF, 3) or areas (nF,) lie outside
    [sqrt(16 tiny), sqrt(max / 16)] = [6.0e-154, 3.4e153] (tiny = 2.2e-308 the smallest
    normal float64, max = 1.8e308), i.e. edge lengths outside about [2.4e-77, 5.8e76]: the
    products of two such quantities that the operators form would overflow or lose relative
    precision in the subnormal range. Also faces whose ``area_vectors`` (nF, 3), if given,
    are not finite."""
    ok = (l2 >= _TINY).all(axis=1) & (l2 <= _HUGE).all(axis=1)
    ok &= (areas >= _TINY) & (areas <= _HUGE)
    if area_vectors is not None:
        ok &= np.isfinite(area_vectors).all(axis=1)
    return np.flatnonzero(~ok)


def _raise_if_out_of_range(l2: np.ndarray, areas: np.ndarray, area_vectors=None) -> None:
    bad = out_of_range_faces(l2, areas, area_vectors)
    if len(bad):
        f = bad[0]
        raise E.MeshScaleError.listing(
            "faces whose squared edge lengths or area are outside the float64 range "
            f"[{_TINY:.1e}, {_HUGE:.1e}]", bad,
            detail=f"face {f} has squared edge lengths {l2[f].tolist()} and area {areas[f]}; "
            "rescale the input (e.g. divide it by its longest edge length): every operator "
            "is homogeneous in the unit of length")


def duplicate_faces(F: np.ndarray, n_vertices: int) -> np.ndarray:
    """Faces whose vertex set equals that of an earlier face (any order or orientation)."""
    S = np.sort(F, axis=1)
    if n_vertices < 2**21:  # three indices pack into one int64: sort keys, not rows
        key = (S[:, 0] * n_vertices + S[:, 1]) * n_vertices + S[:, 2]
        order = np.argsort(key, kind="stable")
        repeat = key[order][1:] == key[order][:-1]
        return np.sort(order[1:][repeat])
    _, first, inverse = np.unique(S, axis=0, return_index=True, return_inverse=True)
    return np.flatnonzero(first[inverse.ravel()] != np.arange(len(F)))


def _has_pillow(inc: T.EdgeIncidence) -> bool:
    """True if some face's three neighbours across its edges are one and the same face
    (works on any face soup; :func:`refimpl.topology.corner_next_and_pillows` is the fast
    form for oriented edge-manifold meshes)."""
    _, a, b = T.interior_edge_slots(inc)
    other = np.full(inc.face_edges.size, -1, dtype=np.int64)
    other[a] = b // 3
    other[b] = a // 3
    other = other.reshape(-1, 3)
    return bool(((other[:, 0] >= 0) & (other[:, 0] == other[:, 1])
                 & (other[:, 1] == other[:, 2])).any())


def dup_first(F: np.ndarray, face: int) -> int:
    """The first face with the same vertex set as ``face``."""
    same = (np.sort(F, axis=1) == np.sort(F[face])).all(axis=1)
    return int(np.flatnonzero(same)[0])


def _raise_if_duplicates(F: np.ndarray, n_vertices: int) -> None:
    dup = duplicate_faces(F, n_vertices)
    if len(dup):
        raise E.DuplicateFaceError.listing(
            "faces that repeat an earlier face's vertices", dup,
            detail=f"face {dup[0]} repeats face {dup_first(F, dup[0])}",
        )


def validate(V, F, *, repair_orientation: bool = False, remove_unreferenced: bool = False
             ) -> ValidatedArrays:
    """Check ``V``, ``F`` and return :class:`ValidatedArrays`, or raise a MeshError subclass.

    Order of the checks (the first failing one raises): shape and dtype, empty mesh,
    non-finite coordinates, index range, repeated vertex in a face, unreferenced vertices,
    zero-area faces, metric out of the float64 range, then on the sorted half-edges:
    duplicate faces, non-manifold edges, non-orientable or inconsistently oriented
    components, pinched vertices. The whole run sorts the 3 nF half-edge keys once
    (:func:`refimpl.topology.edge_incidence`; twice after an orientation repair), and reads
    the positions once (:func:`refimpl.geometry.face_metric`).
    """
    V = _as_vertex_array(V)
    F_in = np.asarray(F)  # for messages: uint64 indices >= 2^63 wrap to negative in int64
    F = _as_face_array(F_in)
    if len(V) == 0 or len(F) == 0:
        raise E.EmptyMeshError(f"empty mesh: {len(V)} vertices, {len(F)} faces")
    if not np.isfinite(V).all():
        bad = np.flatnonzero(~np.isfinite(V).all(axis=1))
        raise E.NonFiniteVertexError.listing("vertices with NaN or infinite coordinates", bad)
    _check_indices(F, F_in, len(V))
    degree = np.bincount(F.ravel(), minlength=len(V))
    vertex_map = np.arange(len(V))
    if not degree.all():
        used = degree > 0
        if not remove_unreferenced:
            raise E.UnreferencedVertexError.listing(
                "vertices referenced by no face", np.flatnonzero(~used),
                detail="pass remove_unreferenced=True to drop them (see TriMesh.vertex_map)",
            )
        vertex_map = np.where(used, np.cumsum(used) - 1, -1)
        V = V[used]
        F = vertex_map[F]
        degree = degree[used]
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        area_vectors, l2, areas, degenerate = G.face_metric(V, F)
        # Where |2t|^2 over- or underflowed, the test and the area are redone on rescaled
        # faces (at unit scale no face is, and this costs one comparison per face).
        suspect = np.flatnonzero(degenerate | ~((areas >= _AREA_TRUSTED[0])
                                                & (areas <= _AREA_TRUSTED[1])))
        if len(suspect):
            degenerate[suspect], areas[suspect] = rescaled_face_metric(V, F[suspect])
    if degenerate.any():
        raise E.ZeroAreaFaceError.listing("faces with zero area (collinear corners)",
                                          np.flatnonzero(degenerate))
    _raise_if_out_of_range(l2, areas, area_vectors)
    faces = _check_combinatorics(F, len(V), degree, vertex_map, repair_orientation)
    flipped = faces.flipped_faces
    if len(flipped):
        area_vectors[flipped] *= -1.0
        l2[flipped] = l2[flipped][:, [0, 2, 1]]
    return ValidatedArrays(faces, V, area_vectors, l2, areas)


def validate_lengths(F, lengths, *, n_vertices: int | None = None,
                     repair_orientation: bool = False) -> ValidatedLengths:
    """Check faces ``F`` and one length per canonical edge; return :class:`ValidatedLengths`
    or raise a MeshError subclass (the input of :class:`refimpl.mesh.IntrinsicTriMesh`).

    Order of the checks: shape and dtype of ``F``, empty mesh, index range, repeated vertex,
    unreferenced vertices, then the combinatorial checks of :func:`validate` (duplicates,
    non-manifold edges, orientation, pinched vertices), then the lengths: shape (one per
    canonical edge, in the order of ``incidence.edges``), finite and positive, the
    triangle inequality (with the zero-area threshold of :func:`validate`) and the float64
    range. Nothing is computed from positions, and no position is made up.
    """
    F_in = np.asarray(F)
    F = _as_face_array(F_in)
    if n_vertices is None:
        n_vertices = max(int(F.max()) + 1, 1) if F.size else 0
    n_vertices = int(n_vertices)
    if n_vertices < 0:
        raise E.ArrayShapeError(f"n_vertices must be >= 0; got {n_vertices}")
    if n_vertices == 0 or len(F) == 0:
        raise E.EmptyMeshError(f"empty mesh: {n_vertices} vertices, {len(F)} faces")
    _check_indices(F, F_in, n_vertices)
    if n_vertices > F.size:  # some vertex is unused; do not allocate per claimed vertex
        used = np.unique(F)
        first = np.setdiff1d(np.arange(len(used) + _SHOW_UNUSED), used)[:_SHOW_UNUSED]
        first = first[first < n_vertices]
        n_unused = n_vertices - len(used)
        more = f", ... ({n_unused - len(first)} more)" if n_unused > len(first) else ""
        raise E.UnreferencedVertexError(
            f"{n_unused} vertices referenced by no face: vertices "
            f"{', '.join(map(str, first.tolist()))}{more}. Every vertex 0..n_vertices-1 must "
            f"be used by a face; {len(used)} of the {n_vertices} are", first)
    degree = np.bincount(F.ravel(), minlength=n_vertices)
    if not degree.all():
        raise E.UnreferencedVertexError.listing(
            "vertices referenced by no face", np.flatnonzero(degree == 0),
            detail="every vertex 0..n_vertices-1 must be used by a face (renumber, or pass "
            "n_vertices)")
    faces = _check_combinatorics(F, n_vertices, degree, np.arange(n_vertices),
                                 repair_orientation)
    inc = faces.incidence
    n_e = len(inc.edges)
    ell = np.asarray(lengths)
    if ell.shape != (n_e,) or ell.dtype.kind not in "fiu":
        raise E.ArrayShapeError(
            f"lengths must be a real ({n_e},) array, one per canonical edge of F; got "
            f"shape {ell.shape}, dtype {ell.dtype}")
    ell = np.array(ell, dtype=np.float64)
    bad = np.flatnonzero(~(np.isfinite(ell) & (ell > 0)))
    if len(bad):
        raise E.EdgeLengthError.listing(
            "edges whose length is not finite and positive", inc.edges[bad],
            detail=f"edge {tuple(inc.edges[bad[0]].tolist())} has length {ell[bad[0]]}")
    # Each face is scaled by the power of two 2^-e that brings its longest edge into
    # [1/2, 1): Heron's formula then neither over- nor underflows at any scale and (the
    # scaling being exact) agrees bitwise with the unscaled one wherever that does not.
    local = ell[inc.face_edges]
    e = np.frexp(local.max(axis=1))[1][:, None]
    l2_unit = np.ldexp(local, -e) ** 2
    area_unit = G.face_areas_from_lengths(l2_unit)
    # The zero-area test of embedded meshes, |2t| <= 16 eps max l^2, on Kahan's Heron area
    # (0 when the triangle inequality fails): accurate to a few ulps, unlike the
    # squared-length form of 16 A^2, whose rounding (eps l^4) exceeds that threshold.
    bad = np.flatnonzero(~(2.0 * area_unit > _EPS16 * l2_unit.max(axis=1)))
    if len(bad):
        raise E.TriangleInequalityError.listing(
            "faces whose edge lengths violate the triangle inequality", bad,
            detail=f"face {bad[0]} {faces.F[bad[0]].tolist()} has opposite-edge lengths "
            f"{local[bad[0]].tolist()}")
    with np.errstate(over="ignore", under="ignore"):
        l2 = np.ldexp(l2_unit, 2 * e)
        areas = np.ldexp(area_unit, 2 * e[:, 0])
    _raise_if_out_of_range(l2, areas)
    return ValidatedLengths(faces, ell, l2, areas)


_SHOW_UNUSED = 8


def _check_indices(F: np.ndarray, F_in: np.ndarray, n_vertices: int) -> None:
    """Index range and repeated vertices (``F_in``: the caller's array, for the message)."""
    if F.min() < 0 or F.max() >= n_vertices:
        bad = np.flatnonzero(((F < 0) | (F >= n_vertices)).any(axis=1))
        raise E.FaceIndexError.listing(
            f"faces with a vertex index outside [0, {n_vertices})", bad,
            detail=f"first offending row: {F_in[bad[0]].tolist()}",
        )
    bad = np.flatnonzero((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0]))
    if len(bad):
        raise E.RepeatedVertexFaceError.listing("faces that repeat a vertex", bad)


def _check_combinatorics(F: np.ndarray, n_vertices: int, degree: np.ndarray,
                         vertex_map: np.ndarray, repair_orientation: bool) -> ValidatedFaces:
    """Duplicate faces, non-manifold edges, orientation (repaired if asked), pinched
    vertices, on faces whose indices are in range and that use every vertex."""
    inc = T.edge_incidence(F, n_vertices)
    bad = np.flatnonzero(inc.edge_face_count > 2)
    # Duplicate faces make their edges over-full, or (as an isolated two-face "pillow") leave
    # both faces sharing all three edges with each other; only then is the sort-based check
    # run, so that duplicates are reported as such and not as non-manifold edges.
    if len(bad):
        _raise_if_duplicates(F, n_vertices)
        raise E.NonManifoldEdgeError.listing(
            "edges shared by more than two faces", _original(inc.edges[bad], vertex_map),
            detail=f"edge {tuple(_original(inc.edges[bad[0]], vertex_map).tolist())} has "
            f"{inc.edge_face_count[bad[0]]} faces",
        )
    flipped = np.empty(0, dtype=np.int64)
    wrong_way = T.wrong_way_edges(inc)
    if len(wrong_way):
        if _has_pillow(inc):
            _raise_if_duplicates(F, n_vertices)
        non_orientable, flip = T.orientation_double_cover(inc)
        if len(non_orientable):
            raise E.NonOrientableError.listing(
                "faces in non-orientable components (no consistent orientation exists)",
                non_orientable,
            )
        flipped = np.flatnonzero(flip)
        if not repair_orientation:
            err = E.InconsistentOrientationError.listing(
                "interior edges traversed in the same direction by both faces",
                _original(inc.edges[wrong_way], vertex_map),
                detail=f"reversing {len(flipped)} faces (first: {flipped[:8].tolist()}) fixes "
                "it; pass repair_orientation=True to do so",
            )
            err.faces_to_flip = flipped
            raise err
        F = F.copy()
        F[flipped] = F[flipped][:, [0, 2, 1]]
        inc = T.edge_incidence(F, n_vertices)
        next_corner = T.corner_next_ccw(inc)
    else:
        next_corner, pillow = T.corner_next_and_pillows(inc)
        if pillow:
            _raise_if_duplicates(F, n_vertices)
    bad = T.pinched_vertices(F, next_corner, n_vertices, degree=degree)
    if len(bad):
        raise E.NonManifoldVertexError.listing(
            "non-manifold (pinched) vertices whose faces form several fans",
            _original(bad, vertex_map),
        )
    return ValidatedFaces(F, n_vertices, inc, vertex_map, flipped, next_corner)


def _original(new_indices: np.ndarray, vertex_map: np.ndarray) -> np.ndarray:
    """Map vertex indices of the compacted mesh back to the caller's numbering."""
    if len(vertex_map) == 0 or (vertex_map == np.arange(len(vertex_map))).all():
        return new_indices
    inverse = np.flatnonzero(vertex_map >= 0)
    return inverse[new_indices]

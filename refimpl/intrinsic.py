"""Intrinsic Delaunay triangulations by edge flips on edge lengths, and reading fields of the
flipped mesh back on the input mesh.

Why. The circumcentric (DEC) operators of notes Part II §3.1 -- ``⋆1 = (cot α + cot β)/2``, the
signed Voronoi ``⋆0``, the face dual-edge weights ``|e|/|e*|`` of Part I §6 -- are positive
exactly on *Delaunay* triangulations. Most real meshes are not Delaunay. Bobenko and Springborn
(2007, "A discrete Laplace–Beltrami operator for simplicial surfaces", Discrete Comput. Geom.
38) showed that every piecewise-flat surface has an *intrinsic* Delaunay triangulation on the
same vertices, reached by flipping non-Delaunay edges of the metric (the edge lengths), and
that the flip algorithm terminates; Fisher, Springborn, Schröder and Bobenko (2007, "An
algorithm for the construction of intrinsic Delaunay triangulations with applications to
digital geometry processing", Computing 81) built DEC and Hodge decompositions on it. Every
circumcentric quantity of refimpl accepts the result (an :class:`~refimpl.mesh.IntrinsicTriMesh`)
and is then positive: ``⋆1 ≥ 0``, ``⋆0 > 0``, weights ``|e|/|e*| > 0`` (except on cyclic
quads, where ``cot α + cot β = 0`` to rounding: see :func:`is_delaunay`).
Geometry-central's intrinsic triangulations (Sharp, Soliman, Crane 2019) and the
robust-laplacian package (Sharp and Crane 2020) are the anchors; this module was written from
the papers.

Flip. The hinge of interior edge ``e = (i, j)`` between faces ``f = (c, i, j)`` and
``g = (d, j, i)`` (both counter-clockwise) is laid out in the plane: ``i`` at the origin, ``j``
at ``(|ij|, 0)``, ``c`` above and ``d`` below the x axis (law of cosines). ``e`` is *locally
Delaunay* iff ``cot α + cot β ≥ 0`` (α, β the angles at ``c`` and ``d``). A flip replaces
``e`` by ``(c, d)`` with length ``|c − d|`` in that layout, and the faces by
``f' = (c, i, d)``, ``g' = (d, j, c)`` (same face slots ``f``, ``g``). The surface (its metric)
is unchanged; only the triangulation of it changes.

Batches. Each round flips an *independent set* of non-Delaunay edges (no face in two flips of
the round): every face proposes its most non-Delaunay edge, and an edge flips when both its
faces propose it. The most non-Delaunay edge of all is always chosen, so every round flips at
least one edge and the Bobenko–Springborn termination argument applies.

Simplicial complexes only. refimpl's meshes (:class:`~refimpl.mesh.TriMesh`,
:class:`~refimpl.mesh.IntrinsicTriMesh`) are simplicial: an edge is a canonical vertex pair
(i, j), i < j, so two edges between the same two vertices (a multi-edge) or an edge from a
vertex to itself cannot be represented. An intrinsic flip can create either (e.g. flipping an
edge at a degree-3 vertex). Such a flip is **refused**: the edge stays, and it is reported in
:attr:`FlipRecord.refused` (canonical index of the output mesh). If the record has refused
edges the result is *not* fully Delaunay; :func:`is_delaunay` tells (the benchmark and the
tests report the refused counts). A mesh whose intrinsic Delaunay triangulation is necessarily
non-simplicial needs a non-simplicial data structure (geometry-central's), which refimpl does
not have.

Transfer. A face of the input mesh lies, after the flips, in one or several faces of the
output. :func:`locate` follows points (barycentric coordinates in an input face) and a tangent
direction through the recorded flips, round by round, by the same hinge layouts; the result is
the output face holding each point, its barycentric coordinates there, and the angle of the
direction in that face's frame (``e1`` along its corner 0 → corner 1 edge, as the frames of
chapter 00). :func:`face_field_to_input` samples a piecewise-constant face field of the
output at every input-face centroid (power representation, rotated into the input face
frame); :func:`one_form_to_input` evaluates the Whitney 1-form of the output along every input
edge at its midpoint. Both are *samplings*, first order in h where a face was flipped (exact
on the faces the flips did not touch); ``tests/test_intrinsic.py`` measures their error.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import geometry as G
from .face.rosy import smoothest_field as face_smoothest
from .mesh import TriMesh

__all__ = ["FlipRecord", "intrinsic_delaunay", "is_delaunay", "delaunay_defect",
           "locate", "face_field_to_input", "one_form_to_input", "smoothest_field"]

#: Relative tolerance of the Delaunay test: an edge is non-Delaunay iff
#: ``cot α + cot β < −DELAUNAY_RTOL · (σ_f + σ_g)``, ``σ = (l0² + l1² + l2²)/(4|t|)`` the sum of
#: the absolute terms of ``cot = (l_p² + l_q² − l_k²)/(4|t|)`` in each face -- a few ulps of
#: what the cotangents are computed from, so that cyclic quads (sum 0 in exact arithmetic, e.g.
#: the rectangles of a torus of revolution) are neither flipped back and forth nor counted as
#: non-Delaunay.
DELAUNAY_RTOL = 16 * np.finfo(np.float64).eps

MAX_ROUNDS = 10_000  # a guard: the algorithm terminates (Bobenko–Springborn) long before


@dataclass(frozen=True)
class FlipRecord:
    """The flips that :func:`intrinsic_delaunay` made, in order (k flips, R rounds).

    ``round`` (k,) int: the round of each flip (flips of one round touch disjoint faces);
    ``faces`` (k, 2) int: the face slots ``f, g`` rewritten; ``before`` and ``after``
    (k, 2, 3) int: their vertices before and after; ``lengths_before`` (k, 2, 3) float: the
    lengths opposite each corner of ``before`` (what :func:`locate` replays the layouts from);
    ``flipped`` (k, 2) int: the edge removed ``(i, j)``; ``created`` (k, 2): the edge added
    ``(c, d)``; ``refused`` (r,) int: canonical edges of the output mesh left non-Delaunay
    because their flip would have made a multi-edge or a self-edge (module docstring);
    ``n_rounds``; ``seconds`` wall time."""

    round: np.ndarray
    faces: np.ndarray
    before: np.ndarray
    after: np.ndarray
    lengths_before: np.ndarray
    flipped: np.ndarray
    created: np.ndarray
    refused: np.ndarray
    n_rounds: int
    n_faces: int
    seconds: float = field(default=0.0, compare=False)

    @property
    def n_flips(self) -> int:
        return int(len(self.round))


def _corner_lengths(mesh) -> np.ndarray:
    """(nF, 3) length of the edge opposite each corner (local edge k is opposite corner k)."""
    return np.asarray(mesh.edge_lengths)[np.asarray(mesh.face_edges)]


def _face_terms(L: np.ndarray):
    """(cot (nF, 3), σ (nF,)) from corner lengths: the cotangents and their rounding scale
    (:func:`cot_rounding_scale`), sharing one Heron area per face."""
    l2 = L * L
    A4 = 4.0 * G.face_areas_from_lengths(l2)
    cot = (np.roll(l2, -1, axis=1) + np.roll(l2, -2, axis=1) - l2) / A4[:, None]
    return cot, l2.sum(axis=1) / A4


def delaunay_defect(mesh) -> np.ndarray:
    """(nE,) float, dimensionless: ``cot α + cot β`` per edge (one term on a boundary edge,
    whose Delaunay condition is ``cot α ≥ 0``; boundary edges are never flipped), the quantity
    whose sign is the local Delaunay condition (Bobenko–Springborn 2007, Prop. 8). Twice the
    circumcentric ⋆1."""
    fe = np.asarray(mesh.face_edges).ravel()
    return np.bincount(fe, weights=np.asarray(mesh.cotangents).ravel(), minlength=mesh.n_edges)


def cot_rounding_scale(L: np.ndarray) -> np.ndarray:
    """(nF,) ``σ = (l0² + l1² + l2²)/(4|t|)`` from the corner lengths (nF, 3): the sum of the
    absolute terms of every corner cotangent of the face, so a cotangent computed in floating
    point is exact to a few ulps of σ (dimensionless, ≥ √3)."""
    l2 = L * L
    return l2.sum(axis=1) / (4.0 * G.face_areas_from_lengths(l2))


def is_delaunay(mesh, *, rtol: float = DELAUNAY_RTOL) -> np.ndarray:
    """(nE,) bool: True where the interior edge is locally Delaunay to rounding,
    ``cot α + cot β ≥ −rtol · (σ_f + σ_g)`` (:data:`DELAUNAY_RTOL`); boundary edges are True
    (never flipped)."""
    fe = np.asarray(mesh.face_edges).ravel()
    sig = np.repeat(cot_rounding_scale(_corner_lengths(mesh)), 3)
    scale = np.bincount(fe, weights=sig, minlength=mesh.n_edges)
    return (delaunay_defect(mesh) >= -rtol * scale) | np.asarray(mesh.is_boundary_edge)


def _half_edge_twins(mesh) -> np.ndarray:
    """(3 nF,) int: half-edge ``3 f + k`` (edge opposite corner k of f) -> its twin, −1 on the
    boundary."""
    ef = np.asarray(mesh.edge_faces)
    el = np.asarray(mesh.edge_local_index)
    twin = np.full(3 * mesh.n_faces, -1, dtype=np.int64)
    inner = ef[:, 1] >= 0
    a = 3 * ef[inner, 0] + el[inner, 0]
    b = 3 * ef[inner, 1] + el[inner, 1]
    twin[a] = b
    twin[b] = a
    return twin


def _hinge(F, L, f, k, g, m):
    """Vertices (c, i, d, j) and the five lengths of the hinges f (local edge k) / g (local m):
    |ij|, |jc|, |ci|, |id|, |dj|."""
    k1, k2 = (k + 1) % 3, (k + 2) % 3
    m1, m2 = (m + 1) % 3, (m + 2) % 3
    c, i, j = F[f, k], F[f, k1], F[f, k2]
    d = F[g, m]
    return (c, i, d, j), (L[f, k], L[f, k1], L[f, k2], L[g, m1], L[g, m2])


def _layout_stable(e, jc, ci, id_, dj):
    """Hinge layout: i = (0, 0), j = (e, 0), c above and d below the x axis. Returns
    (xc, yc), (xd, yd): abscissae by the law of cosines, heights 2|t|/e from Heron's areas
    (stable for thin triangles, unlike sqrt(|ci|² − xc²))."""
    xc = (e * e + ci * ci - jc * jc) / (2 * e)
    xd = (e * e + id_ * id_ - dj * dj) / (2 * e)
    yc = _twice_area(np.stack([e, ci, jc], 1)) / e
    yd = -_twice_area(np.stack([e, id_, dj], 1)) / e
    return (xc, yc), (xd, yd)


def _twice_area(L):
    return 2.0 * G.face_areas_from_lengths(L * L)


def intrinsic_delaunay(mesh, *, rtol: float = DELAUNAY_RTOL):
    """Intrinsic Delaunay triangulation of ``mesh`` by Bobenko–Springborn edge flips.

    Parameters
    ----------
    mesh : :class:`~refimpl.TriMesh` or :class:`~refimpl.mesh.IntrinsicTriMesh` (any valid
        oriented manifold mesh, with or without boundary; only its edge lengths are used).
    rtol : relative tolerance of the Delaunay test (:data:`DELAUNAY_RTOL`).

    Returns
    -------
    (idt, record) : ``idt`` an :class:`~refimpl.mesh.IntrinsicTriMesh` on the same vertices
        (same count and indices, same number of faces, face slots kept), its edge lengths in
        the units of the input, every interior edge locally Delaunay unless the record lists
        it as refused (module docstring); ``record`` a :class:`FlipRecord`. A Delaunay input
        gives 0 flips and an intrinsic copy with the same faces and lengths.

    Vertex functions carry over unchanged (same vertices); the cotan Laplacian of ``idt`` is
    Bobenko–Springborn's discrete Laplace–Beltrami operator of the input surface, whose
    weights are nonnegative.
    """
    t0 = time.perf_counter()
    F = np.array(mesh.F, dtype=np.int64)
    L = _corner_lengths(mesh).astype(np.float64)
    nF, nV = len(F), mesh.n_vertices
    twin = _half_edge_twins(mesh)
    E = np.asarray(mesh.edges, dtype=np.int64)
    keys = np.sort(E[:, 0] * nV + E[:, 1])  # the current edge set, sorted
    hes = np.arange(3 * nF)
    rec = {k: [] for k in ("round", "faces", "before", "after", "lb", "flipped", "created")}
    rounds = 0
    cot, sig = _face_terms(L)  # kept up to date on the faces each round rewrites
    cot = cot.ravel()
    while True:
        inner = (twin > hes)
        h = hes[inner]
        t = twin[inner]
        s = cot[h] + cot[t]
        bad = s < -rtol * (sig[h // 3] + sig[t // 3])
        h, t, s = h[bad], t[bad], s[bad]
        left = np.zeros(0, np.int64)  # keys of the non-Delaunay edges no flip may remove
        if len(h) == 0:
            break
        f, k, g, m = h // 3, h % 3, t // 3, t % 3
        (c, i, d, j), _ = _hinge(F, L, f, k, g, m)
        new = np.minimum(c, d) * nV + np.maximum(c, d)
        pos = np.minimum(np.searchsorted(keys, new), len(keys) - 1)
        ok = (c != d) & (keys[pos] != new)
        # two flips of the same round may create the same edge: keep the first of each
        _, first = np.unique(new, return_index=True)
        once = np.zeros(len(new), bool)
        once[first] = True
        ok &= once
        if not ok.any():
            a, b = F.ravel()[3 * f + (k + 1) % 3], F.ravel()[3 * f + (k + 2) % 3]
            left = np.minimum(a, b) * nV + np.maximum(a, b)
            break
        h, t, s, f, k, g, m = h[ok], t[ok], s[ok], f[ok], k[ok], g[ok], m[ok]
        # independent set: each face proposes its most negative edge; an edge flips when both
        # faces propose it (the global minimum always does)
        rank = np.empty(len(s), np.int64)
        rank[np.argsort(s, kind="stable")] = np.arange(len(s))
        best = np.full(nF, len(s), np.int64)
        np.minimum.at(best, f, rank)
        np.minimum.at(best, g, rank)
        sel = (best[f] == rank) & (best[g] == rank)
        h, t, f, k, g, m = h[sel], t[sel], f[sel], k[sel], g[sel], m[sel]
        (c, i, d, j), (e, jc, ci, id_, dj) = _hinge(F, L, f, k, g, m)
        (xc, yc), (xd, yd) = _layout_stable(e, jc, ci, id_, dj)
        cd = np.hypot(xc - xd, yc - yd)
        rec["round"].append(np.full(len(f), rounds))
        rec["faces"].append(np.stack([f, g], 1))
        rec["before"].append(np.stack([F[f], F[g]], 1))
        rec["lb"].append(np.stack([L[f], L[g]], 1))
        rec["flipped"].append(np.stack([np.minimum(i, j), np.maximum(i, j)], 1))
        rec["created"].append(np.stack([np.minimum(c, d), np.maximum(c, d)], 1))
        # half-edge renumbering: old slot -> new slot (module docstring, f' = (c, i, d),
        # g' = (d, j, c)); the flipped pair gets the new diagonal
        k1, k2 = (k + 1) % 3, (k + 2) % 3
        m1, m2 = (m + 1) % 3, (m + 2) % 3
        remap = hes.copy()
        remap[3 * g + m1] = 3 * f + 0  # (i, d) becomes opposite c in f'
        remap[3 * f + k2] = 3 * f + 2  # (c, i) opposite d in f'
        remap[3 * f + k1] = 3 * g + 0  # (j, c) opposite d in g'
        remap[3 * g + m2] = 3 * g + 2  # (d, j) opposite c in g'
        moved = np.concatenate([3 * g + m1, 3 * f + k2, 3 * f + k1, 3 * g + m2])
        new_twin = twin.copy()
        # every half-edge whose twin moved points to the new slot
        tw = twin >= 0
        new_twin[tw] = remap[twin[tw]]
        # the moved half-edges take their (remapped) twins to their new slots
        vals = new_twin[moved].copy()
        new_twin[remap[moved]] = vals
        new_twin[3 * f + 1] = 3 * g + 1
        new_twin[3 * g + 1] = 3 * f + 1
        twin = new_twin
        F[f] = np.stack([c, i, d], 1)
        F[g] = np.stack([d, j, c], 1)
        L[f] = np.stack([id_, cd, ci], 1)
        L[g] = np.stack([jc, cd, dj], 1)
        fg = np.concatenate([f, g])
        c_fg, s_fg = _face_terms(L[fg])
        cot.reshape(-1, 3)[fg] = c_fg
        sig[fg] = s_fg
        rec["after"].append(np.stack([F[f], F[g]], 1))
        old = np.minimum(i, j) * nV + np.maximum(i, j)
        keys = np.sort(np.concatenate([np.delete(keys, np.searchsorted(keys, np.sort(old))),
                                       new[ok][sel]]))
        rounds += 1
        if rounds > MAX_ROUNDS:  # pragma: no cover - termination is a theorem
            raise RuntimeError(f"intrinsic_delaunay did not terminate in {MAX_ROUNDS} rounds")
    idt = TriMesh.from_lengths(F, _edge_lengths(F, L, nV),
                               n_vertices=nV)
    refused = np.sort(np.searchsorted(keys, left))  # canonical indices = sorted key order

    def cat(key, shape):
        return (np.concatenate(rec[key]) if rec[key]
                else np.zeros((0,) + shape, dtype=np.float64 if key == "lb" else np.int64))

    record = FlipRecord(cat("round", ()), cat("faces", (2,)), cat("before", (2, 3)),
                        cat("after", (2, 3)), cat("lb", (2, 3)), cat("flipped", (2,)),
                        cat("created", (2,)), refused, rounds, nF, time.perf_counter() - t0)
    return idt, record


def _edge_lengths(F, L, nV):
    """Lengths per canonical edge of F (sorted pairs, lexicographic: the order of
    ``TriMesh.edges``), from the per-corner lengths L (each edge read from one face)."""
    a = np.roll(F, -1, axis=1).ravel()  # corner k+1
    b = np.roll(F, -2, axis=1).ravel()  # corner k+2: local edge k joins them
    key = np.minimum(a, b) * nV + np.maximum(a, b)
    uniq, idx = np.unique(key, return_index=True)
    return L.ravel()[idx]


def _bary_to_chart(P, bary):
    return np.einsum("pk,pkx->px", bary, P)


def locate(record: FlipRecord, faces, bary, angle=None):
    """Follow points of the input mesh through the flips of ``record``.

    Parameters
    ----------
    faces : (p,) int, input face of each point; ``bary`` (p, 3) barycentric coordinates in
        it (corner order of the input face); ``angle`` (p,) radians or None: a tangent
        direction at each point, measured from the face frame ``e1`` (corner 0 → corner 1)
        counter-clockwise.

    Returns
    -------
    (faces, bary, angle): the output face of each point, its barycentric coordinates in the
    output face's corner order, and the direction's angle in that face's frame (all exact up
    to rounding: flips are isometries of the hinge).
    """
    fc = np.array(faces, dtype=np.int64)
    bc = np.array(bary, dtype=np.float64)
    ang = np.zeros(len(fc)) if angle is None else np.array(angle, dtype=np.float64)
    if len(record.round) == 0:
        return fc, bc, ang
    bounds = np.flatnonzero(np.diff(record.round)) + 1
    starts = np.concatenate([[0], bounds])
    ends = np.concatenate([bounds, [len(record.round)]])
    slot = np.full(record.n_faces, -1, np.int64)
    for r0, r1 in zip(starts, ends):  # rounds are sequential by construction
        rows = np.arange(r0, r1)
        fg = record.faces[rows]
        slot[fg[:, 0]] = 2 * (rows - r0)
        slot[fg[:, 1]] = 2 * (rows - r0) + 1
        hit = np.flatnonzero(slot[fc] >= 0)
        code = slot[fc[hit]]
        slot[fg.ravel()] = -1
        if len(hit) == 0:
            continue
        row = r0 + code // 2
        side = code % 2
        bef = record.before[row]  # (q, 2, 3)
        lb = record.lengths_before[row]
        # chart: f = (c, i, j) with c at corner k; place i = 0, j = (e, 0)
        fv, gv = bef[:, 0], bef[:, 1]
        ij = record.flipped[row]
        q = len(hit)
        ar = np.arange(q)
        # the local corner of f opposite the flipped edge: the vertex of f not in (i, j)
        kf = np.argmax((fv != ij[:, :1]) & (fv != ij[:, 1:]), axis=1)
        kg = np.argmax((gv != ij[:, :1]) & (gv != ij[:, 1:]), axis=1)
        k1, k2 = (kf + 1) % 3, (kf + 2) % 3
        m1, m2 = (kg + 1) % 3, (kg + 2) % 3
        e = lb[ar, 0, kf]
        jc, ci = lb[ar, 0, k1], lb[ar, 0, k2]
        id_, dj = lb[ar, 1, m1], lb[ar, 1, m2]
        (xc, yc), (xd, yd) = _layout_stable(e, jc, ci, id_, dj)
        zero = np.zeros(q)
        pos = {"c": np.stack([xc, yc], 1), "i": np.stack([zero, zero], 1),
               "j": np.stack([e, zero], 1), "d": np.stack([xd, yd], 1)}
        # chart corners of the old face of each point, in its corner order
        Pf = np.zeros((q, 3, 2))
        Pf[ar, kf], Pf[ar, k1], Pf[ar, k2] = pos["c"], pos["i"], pos["j"]
        Pg = np.zeros((q, 3, 2))
        Pg[ar, kg], Pg[ar, m1], Pg[ar, m2] = pos["d"], pos["j"], pos["i"]
        P_old = np.where(side[:, None, None] == 0, Pf, Pg)
        x = _bary_to_chart(P_old, bc[hit])
        th_old = np.arctan2(P_old[:, 1, 1] - P_old[:, 0, 1], P_old[:, 1, 0] - P_old[:, 0, 0])
        # new faces f' = (c, i, d), g' = (d, j, c); i lies right of c -> d
        u = pos["d"] - pos["c"]
        w = x - pos["c"]
        in_f = (u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]) <= 0
        P_new = np.where(in_f[:, None, None], np.stack([pos["c"], pos["i"], pos["d"]], 1),
                         np.stack([pos["d"], pos["j"], pos["c"]], 1))
        th_new = np.arctan2(P_new[:, 1, 1] - P_new[:, 0, 1], P_new[:, 1, 0] - P_new[:, 0, 0])
        A = np.stack([P_new[:, 1] - P_new[:, 0], P_new[:, 2] - P_new[:, 0]], 2)  # (q, 2, 2)
        st = np.linalg.solve(A, (x - P_new[:, 0])[:, :, None])[:, :, 0]
        bc[hit] = np.stack([1.0 - st[:, 0] - st[:, 1], st[:, 0], st[:, 1]], 1)
        fc[hit] = np.where(in_f, record.faces[row, 0], record.faces[row, 1])
        ang[hit] = ang[hit] + th_old - th_new
    return fc, bc, ang


def face_field_to_input(mesh, record: FlipRecord, w, n: int = 1) -> np.ndarray:
    """Read a face field of the intrinsic Delaunay mesh on the input ``mesh``.

    ``w`` (nF,) complex: the power representation (``z^n``) of an n-direction field, or (n = 1)
    a vector field, in the face frames of the output (``e1`` along corner 0 → corner 1; the
    frames refimpl's face operators use on an intrinsic mesh). Returns (nF,) complex in the face
    frames of the input mesh: the value of the output face holding each input centroid,
    rotated by ``exp(−i n φ)`` (φ the angle of the input frame's ``e1`` in the output face's
    frame, from :func:`locate`). Piecewise-constant sampling: exact on faces no flip touched,
    first order in h elsewhere. For world vectors on an embedded input use
    ``refimpl.face.from_power(mesh, result, n)``.
    """
    w = np.asarray(w, dtype=np.complex128)
    if w.shape != (mesh.n_faces,) or record.n_faces != mesh.n_faces:
        raise ValueError(f"w must have shape ({mesh.n_faces},) on a mesh of the record")
    nF = mesh.n_faces
    g, _, phi = locate(record, np.arange(nF), np.full((nF, 3), 1.0 / 3.0))
    return w[g] * np.exp(-1j * n * phi)


def _whitney_in_face(Lg, bary):
    """Per point: the three Whitney basis vectors W_k = λ_a ∇λ_b − λ_b ∇λ_a of the edges
    opposite corners k (a = k+1, b = k+2, direction a → b), in the layout frame of the face
    (corner 0 at the origin, corner 1 on +x)."""
    P = G.face_layouts_from_lengths(Lg * Lg)[:, :, :2]
    A2 = (P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1]) \
        - (P[:, 1, 1] - P[:, 0, 1]) * (P[:, 2, 0] - P[:, 0, 0])
    grad = np.empty((len(P), 3, 2))
    for k in range(3):  # the three corners of a triangle, not a loop over elements
        a, b = P[:, (k + 1) % 3], P[:, (k + 2) % 3]
        edge = b - a  # ∇λ_k is the inward normal of the opposite edge / (2A)
        grad[:, k] = np.stack([-edge[:, 1], edge[:, 0]], 1) / A2[:, None]
    W = np.empty((len(P), 3, 2))
    for k in range(3):
        a, b = (k + 1) % 3, (k + 2) % 3
        W[:, k] = bary[:, a, None] * grad[:, b] - bary[:, b, None] * grad[:, a]
    return W


def one_form_to_input(mesh, idt, record: FlipRecord, c) -> np.ndarray:
    """Read a 1-form of the intrinsic Delaunay mesh ``idt`` on the input ``mesh``.

    ``c`` (idt.n_edges,) line integrals on the canonical edges of ``idt``. Returns
    (mesh.n_edges,): for every input edge ``(i, j)``, ``|e| · W(m) · t``, the Whitney
    interpolant of ``c`` (notes Part II §3.2) at the edge midpoint m, along the unit edge
    direction t (i → j), located through the flips from one face of the edge. Equal to ``c``
    on edges the flips kept (Whitney forms integrate to their value along their own edge,
    and the tangential Whitney component is constant along it); a first-order sampling on
    flipped edges.
    """
    c = np.asarray(c, dtype=np.float64)
    if c.shape != (idt.n_edges,):
        raise ValueError(f"c must have shape ({idt.n_edges},)")
    side = (np.asarray(mesh.edge_faces)[:, 0] < 0).astype(np.int64)  # a face of the edge
    ar = np.arange(mesh.n_edges)
    ef = np.asarray(mesh.edge_faces)[ar, side]
    el = np.asarray(mesh.edge_local_index)[ar, side]
    nE = mesh.n_edges
    bary = np.full((nE, 3), 0.5)
    bary[np.arange(nE), el] = 0.0
    Lin = _corner_lengths(mesh)[ef]
    P = G.face_layouts_from_lengths(Lin * Lin)[:, :, :2]
    a = P[np.arange(nE), (el + 1) % 3]
    b = P[np.arange(nE), (el + 2) % 3]
    sgn = np.asarray(mesh.face_edge_signs)[ef, el]  # +1: the face walks i -> j as a -> b
    t = (b - a) * sgn[:, None]
    ang0 = np.arctan2(t[:, 1], t[:, 0])
    g, bg, phi = locate(record, ef, bary, ang0)
    Lg = _corner_lengths(idt)[g]
    W = _whitney_in_face(Lg, bg)  # (nE, 3, 2)
    fe = np.asarray(idt.face_edges)[g]
    s = np.asarray(idt.face_edge_signs)[g]
    vec = np.einsum("pk,pkx->px", c[fe] * s, W)
    dirn = np.stack([np.cos(phi), np.sin(phi)], 1)
    return np.asarray(mesh.edge_lengths) * np.einsum("px,px->p", vec, dirn)


def smoothest_field(mesh, n: int = 1, **kwargs):
    """The smoothest face n-direction field of ``mesh`` with DEC weights, computed on its
    intrinsic Delaunay triangulation (where the weights ``|e|/|e*|`` exist) and read back on
    ``mesh`` (:func:`face_field_to_input`). The remedy for non-Delaunay meshes, where
    :func:`refimpl.face.smoothest_field` with ``weights="circumcentric"`` refuses.

    Returns ``(w_input, eigenvalue, idt, record)``: ``w_input`` (nF,) complex power field in the
    face frames of ``mesh`` (``refimpl.face.from_power(mesh, w_input, n, unit=True)`` gives unit
    world vectors on an embedded mesh), the smallest eigenvalue (1/length², Knöppel et al.
    2013; tends to n on the unit sphere), the intrinsic mesh and the flip record.
    """
    idt, record = intrinsic_delaunay(mesh)
    W, lam = face_smoothest(idt, n, weights="circumcentric", k=1, return_all=True, **kwargs)
    return face_field_to_input(mesh, record, W[:, 0], n), float(lam[0]), idt, record

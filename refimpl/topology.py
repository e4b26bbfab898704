"""Combinatorial structure of a triangle mesh: pure functions of the face array ``F``.

Nothing here looks at vertex positions (that is :mod:`refimpl.geometry`). All functions are
vectorized: the only loops run over O(log n) pointer-doubling rounds, over the rounds of the
fan walk of :func:`pinched_vertices` (at most 64), or over cache-sized blocks of faces, never
over elements.

Conventions (frozen in ``chapters/00_conventions.py`` and tested literally in
``tests/test_conventions.py``):

* Edges are canonical vertex pairs ``(i, j)`` with ``i < j``, rows sorted lexicographically.
* Local edge ``k`` of face ``f`` is the edge *opposite* corner ``k``; the face traverses it from
  ``F[f, (k+1) % 3]`` to ``F[f, (k+2) % 3]``.
* ``face_edge_signs[f, k]`` is +1 when that traversal runs from ``edges[e, 0]`` to
  ``edges[e, 1]`` (low to high index), else -1. This is the incidence matrix d1 of DEC.
* ``edge_faces[e] = (left, right)``: the face traversing ``e`` low->high (sign +1), and the one
  traversing it high->low (sign -1); -1 where there is none (boundary).
* A corner ``c = 3 f + k`` is the pair (face f, local vertex k).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
import sys

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

__all__ = [
    "canonical_edges",
    "EdgeIncidence",
    "edge_incidence",
    "edge_incidence_fast",
    "face_adjacency_components",
    "pinched_vertices",
    "pinched_vertices_fast",
    "edge_slot_table",
    "wrong_way_edges",
    "orientation_double_cover",
    "interior_edge_slots",
    "edge_faces_table",
    "corner_next_ccw",
    "corner_next_and_pillows",
    "vertex_csr_pattern",
    "one_rings",
    "boundary_halfedges",
    "boundary_loops",
    "order_lists",
]

# Local edge k runs from corner NEXT[k] to corner PREV[k].
NEXT = np.array([1, 2, 0])
PREV = np.array([2, 0, 1])


@dataclass(frozen=True)
class EdgeIncidence:
    """Canonical edges and their incidence with faces (valid for any face soup).

    ``edges`` (nE, 2) int64, ``face_edges`` (nF, 3) int64, ``face_edge_signs`` (nF, 3) float64,
    ``edge_face_count`` (nE,) int64: number of faces using each edge; ``slots_by_edge``
    (3 nF,) int64: half-edge slots ``3 f + k`` sorted by edge, so the slots of edge e are
    ``slots_by_edge[edge_offsets[e]:edge_offsets[e + 1]]``; within one edge the slots that
    traverse it low->high come first, each group in increasing slot order.
    ``reversed_by_edge`` (3 nF,) bool, aligned with ``slots_by_edge``: True where that slot
    traverses its edge high->low (sign -1), so per-edge tables read it without a gather.
    ``twin_slots`` (3 nF,) int64: for a slot whose edge has exactly two slots, the other one
    (in either direction); -1 on boundary and over-full edges.
    """

    edges: np.ndarray
    face_edges: np.ndarray
    edge_face_count: np.ndarray
    slots_by_edge: np.ndarray
    edge_offsets: np.ndarray
    reversed_by_edge: np.ndarray
    twin_slots: np.ndarray
    faces: np.ndarray  # the (nF, 3) face array the incidence was built from

    @cached_property
    def face_edge_signs(self) -> np.ndarray:
        """(nF, 3) float64 (read-only), computed on first use: nothing in validation or in
        the scalar operators needs it, so cold assembly does not pay for it."""
        F = self.faces
        signs = np.where(F[:, NEXT] > F[:, PREV], -1.0, 1.0)
        signs.flags.writeable = False
        return signs


_PACK_SLOTS_BELOW = 2**31  # edge id and twin slot + 1 share one int64 below this


def _bits(n: int) -> int:
    """Bits needed to store the integers 0..n-1 (at least 1)."""
    return max(int(n - 1).bit_length(), 1)


_BLOCK = 16384  # faces per block when building the half-edge keys (temporaries in cache)


def _halfedge_keys(F: np.ndarray, vbits: int, slot_bits: int) -> np.ndarray:
    """Keys ``((lo << vbits | hi) << 1 | reversed) << slot_bits | slot`` of the 3 nF
    half-edges (slot = 3 f + k, local edge k running F[f, k+1] -> F[f, k+2]; with
    ``slot_bits = 0`` the slot is left out). Built block by block of faces so the integer
    temporaries stay in cache (a loop over blocks, not over faces)."""
    n_faces = len(F)
    keys = np.empty((n_faces, 3), dtype=np.int64)
    block = min(_BLOCK, max(n_faces, 1))
    slot = np.arange(3 * block, dtype=np.int64).reshape(block, 3)
    for s in range(0, n_faces, block):
        e = min(s + block, n_faces)
        f = F[s:e]
        tail, head = f[:, NEXT], f[:, PREV]
        rev = tail > head
        k = np.minimum(tail, head)
        k <<= vbits
        k |= np.maximum(tail, head)
        k <<= 1
        k |= rev
        if slot_bits:
            k <<= slot_bits
            k += slot[:e - s]
            k += 3 * s
        keys[s:e] = k
    return keys.ravel()


def _sorted_halfedges(F: np.ndarray, vbits: int, method: str = "auto"):
    """Stable sort of the half-edge keys of ``F``: ``(order, sorted directed keys)``.

    ``"packed"`` puts the slot index in the low bits of the same int64 as the key and sorts
    values (numpy's vectorized value sort is several times faster than argsort, and the slot
    bits make it stable); it needs ``2 vbits + 1 + bits(3 nF) <= 63``. ``"argsort"`` is the
    stable argsort fallback. ``"auto"`` picks ``"packed"`` whenever it fits. Both give
    identical results (tested).
    """
    n = F.size
    key_bits, slot_bits = 2 * vbits + 1, _bits(n)
    if method == "auto":
        method = "packed" if key_bits + slot_bits <= 63 else "argsort"
    if method == "packed":
        if key_bits + slot_bits > 63:
            raise ValueError(f"{key_bits} key bits and {slot_bits} slot bits exceed 63")
        packed = _halfedge_keys(F, vbits, slot_bits)
        packed.sort()
        order = packed & ((1 << slot_bits) - 1)
        packed >>= slot_bits
        return order, packed
    if method == "argsort":
        key = _halfedge_keys(F, vbits, 0)
        order = np.argsort(key, kind="stable")
        return order, key[order]
    raise ValueError(f"unknown sort method {method!r}")


def canonical_edges(F: np.ndarray) -> np.ndarray:
    """(nE, 2) int64: the canonical edges of the faces ``F`` (any (nF, 3) index array): the
    distinct sorted vertex pairs ``(i, j)``, ``i < j``, in lexicographic order — the ``edges``
    of :func:`edge_incidence`, for callers that hold only the faces.

    Each sorted pair becomes one int64 key ``i·n + j`` (n = max index + 1, so keys order as
    the pairs do lexicographically); ``np.unique`` of the keys is the row-wise
    ``np.unique(pairs, axis=0)`` without its structured-view sort (several times slower; the
    verification suite calls this for every operator output it validates)."""
    F = np.asarray(F, dtype=np.int64)
    pairs = np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 2), axis=1)
    if not pairs.size:
        return pairs
    n = int(pairs.max()) + 1
    if n > 2**31:  # i·n + j would overflow int64
        return np.unique(pairs, axis=0)
    key = np.unique(pairs[:, 0] * n + pairs[:, 1])
    return np.stack([key // n, key % n], axis=1)


def edge_incidence(F: np.ndarray, n_vertices: int, *, fast: bool = True,
                   sort_method: str = "auto") -> EdgeIncidence:
    """Number the undirected edges of ``F`` canonically and record face-edge incidence.

    Half-edge slot ``3 f + k`` is local edge k of face f, traversed from ``F[f, k+1]`` to
    ``F[f, k+2]``. Its undirected edge is the sorted pair ``(min, max)`` of those two vertices;
    the canonical edges are the distinct sorted pairs in lexicographic order (``np.unique``
    over rows), and ``face_edges`` is each slot's row in that list. A slot is *reversed* when
    it runs high → low (``face_edge_signs = −1``). ``slots_by_edge`` lists the slots edge by
    edge, low → high slots before reversed ones, each group by slot index; an edge with
    exactly two slots makes them each other's twin.

    This is the reference form (below, as written). ``fast=True`` (the default) returns the
    identical result from :func:`edge_incidence_fast`, which replaces ``np.unique`` and the
    lexicographic sort by one sort of packed 64-bit keys (several times faster on large
    meshes; equal to this form, tested). ``sort_method`` is passed to it. Requires
    ``n_vertices <= 2**31``.
    """
    if fast:
        return edge_incidence_fast(F, n_vertices, sort_method=sort_method)
    F = np.asarray(F, dtype=np.int64)
    tail, head = F[:, NEXT].ravel(), F[:, PREV].ravel()  # slot 3 f + k: F[f, k+1] -> F[f, k+2]
    pairs = np.stack([np.minimum(tail, head), np.maximum(tail, head)], axis=1)
    reversed_slot = tail > head
    edges, edge_of_slot = np.unique(pairs, axis=0, return_inverse=True)
    edge_of_slot = edge_of_slot.reshape(-1)
    count = np.bincount(edge_of_slot, minlength=len(edges))
    slot = np.arange(F.size)
    slots_by_edge = np.lexsort((slot, reversed_slot, edge_of_slot))
    offsets = np.concatenate([[0], np.cumsum(count)])
    twin = np.full(F.size, -1, dtype=np.int64)
    two = offsets[:-1][count == 2]  # first position of every two-slot edge
    a, b = slots_by_edge[two], slots_by_edge[two + 1]
    twin[a], twin[b] = b, a
    return EdgeIncidence(edges=edges.astype(np.int64), face_edges=edge_of_slot.reshape(-1, 3),
                         edge_face_count=count.astype(np.int64), slots_by_edge=slots_by_edge,
                         edge_offsets=offsets.astype(np.int64),
                         reversed_by_edge=reversed_slot[slots_by_edge], twin_slots=twin,
                         faces=F)


def edge_incidence_fast(F: np.ndarray, n_vertices: int, *, sort_method: str = "auto"
                        ) -> EdgeIncidence:
    """:func:`edge_incidence`, the same result by one sort of packed half-edge keys.

    Edge ``e`` is the e-th pair ``(i, j)``, ``i < j``, in lexicographic order. Cost: one
    (stable) sort of the 3 nF half-edge keys ``((i << b) | j) << 1 | reversed`` with ``b`` the
    bit width of the vertex indices, so that the two traversal directions of an edge sort
    next to each other, low->high first (see ``slots_by_edge``). Every later check reuses
    this one sort. Requires ``n_vertices <= 2**31``.
    """
    F = np.asarray(F, dtype=np.int64)
    n_slots = F.size
    vbits = _bits(n_vertices)
    if 2 * vbits + 1 > 63:
        raise ValueError(f"n_vertices = {n_vertices} is too large for 64-bit edge keys")
    order, key = _sorted_halfedges(F, vbits, sort_method)
    if sys.byteorder == "little":  # the direction bit from the low byte: no int64 temporary
        reversed_by_edge = (key.view(np.uint8)[::8] & 1).view(bool)
    else:
        reversed_by_edge = (key & 1).astype(bool)
    key >>= 1  # undirected key (lo << vbits) | hi, in sorted order
    first = np.empty(n_slots, dtype=bool)
    first[:1] = True
    np.not_equal(key[1:], key[:-1], out=first[1:])
    starts = np.flatnonzero(first)
    offsets = np.empty(len(starts) + 1, dtype=np.int64)
    offsets[:-1] = starts
    offsets[-1] = n_slots
    count = np.diff(offsets)
    # Twins: the two slots of an edge with exactly two faces sit next to each other in the
    # sorted order, so the partner of each is found by a shift, not a search. Position p
    # starts such an edge iff first[p], not first[p+1], and first[p+2] (past the end: True).
    ext = np.ones(n_slots + 2, dtype=bool)
    ext[:n_slots] = first
    pair_first = ext[:n_slots] & ~ext[1:n_slots + 1]
    pair_first &= ext[2:]
    face_edges = np.empty(n_slots, dtype=np.int64)
    twin = np.empty(n_slots, dtype=np.int64)
    packed = n_slots < _PACK_SLOTS_BELOW  # one scatter of (edge << 32 | twin + 1), not two
    block = 3 * _BLOCK
    n_before = 0  # edges started before the current block
    for s in range(0, n_slots, block):  # blocks of sorted positions: temporaries in cache
        e = min(s + block, n_slots)
        edge_id = np.cumsum(first[s:e])
        edge_id += n_before - 1
        n_before = int(edge_id[-1]) + 1
        # twin slot + 1 in sorted order (0 if none): the next position's slot where a
        # two-slot edge starts here, the previous position's where one started just before
        partner = np.zeros(e - s, dtype=np.int64)
        nxt = order[s + 1:e + 1] + 1  # shorter by one in the last block (pair_first is
        m = len(nxt)                  # False at the last position anyway)
        np.multiply(nxt, pair_first[s:s + m], out=partner[:m])
        lo = max(s, 1)
        prev = order[lo - 1:e - 1] + 1
        prev *= pair_first[lo - 1:e - 1]
        partner[lo - s:] |= prev
        if packed:
            edge_id <<= 32
            edge_id |= partner
            face_edges[order[s:e]] = edge_id
        else:
            face_edges[order[s:e]] = edge_id
            twin[order[s:e]] = partner
    if packed:
        for s in range(0, n_slots, block):  # split (edge << 32 | twin + 1), in face order
            e = min(s + block, n_slots)
            np.bitwise_and(face_edges[s:e], 0xFFFFFFFF, out=twin[s:e])
            face_edges[s:e] >>= 32
    twin -= 1
    uniq = key[starts]
    edges = np.empty((len(uniq), 2), dtype=np.int64)
    np.right_shift(uniq, vbits, out=edges[:, 0])
    np.bitwise_and(uniq, (1 << vbits) - 1, out=edges[:, 1])
    return EdgeIncidence(
        edges=edges,
        face_edges=face_edges.reshape(-1, 3),
        edge_face_count=count,
        slots_by_edge=order,
        edge_offsets=offsets,
        reversed_by_edge=reversed_by_edge,
        twin_slots=twin,
        faces=F,
    )


def interior_edge_slots(inc: EdgeIncidence):
    """For every edge used by exactly two faces: its id and its two half-edge slots.

    Returns (edge ids, slot_a, slot_b). Edges used once (boundary) or more than twice
    (non-manifold, rejected by validation) are left out.
    """
    two = np.flatnonzero(inc.edge_face_count == 2)
    start = inc.edge_offsets[two]
    return two, inc.slots_by_edge[start], inc.slots_by_edge[start + 1]


def edge_slot_table(inc: EdgeIncidence):
    """(nE, 2) int64 half-edge slots ``3 f + k`` of every edge: column 0 the slot traversing it
    low->high (sign +1), column 1 the one traversing it high->low; -1 where there is none.

    Also returns the ids of edges that some column would need twice: edges with more than two
    faces, and interior edges that both faces traverse the same way (an inconsistent
    orientation). Their rows are unreliable. Read off the sorted slots of
    :func:`edge_incidence` (low->high first within an edge): no second pass over the faces.
    """
    start = inc.edge_offsets[:-1]
    end = inc.edge_offsets[1:] - 1
    first = inc.slots_by_edge[start]
    last = inc.slots_by_edge[end]
    first_reversed = inc.reversed_by_edge[start]
    last_reversed = inc.reversed_by_edge[end]
    table = np.empty((len(start), 2), dtype=np.int64)
    np.copyto(table[:, 0], np.where(first_reversed, -1, first))
    np.copyto(table[:, 1], np.where(last_reversed, last, -1))
    return table, wrong_way_edges(inc)


def wrong_way_edges(inc: EdgeIncidence) -> np.ndarray:
    """Ids of the edges that cannot be consistently oriented as they stand: edges with more
    than two faces, and two-face edges that both faces traverse in the same direction
    (sorted int64). Read off the direction bits of the sorted slots: no gather by slot."""
    count = inc.edge_face_count
    start = inc.edge_offsets[:-1]
    pair = np.flatnonzero(count == 2)
    rev = inc.reversed_by_edge
    same = rev[start[pair]] == rev[start[pair] + 1]
    bad = np.zeros(len(count), dtype=bool)
    bad[pair[same]] = True
    bad |= count > 2
    return np.flatnonzero(bad)


def edge_faces_table(slot_table: np.ndarray):
    """(nE, 2) faces and (nE, 2) local edge indices from :func:`edge_slot_table` (-1 if none):
    column 0 is the face traversing the edge low->high (the face on its left seen from
    outside), column 1 the face traversing it high->low."""
    face, local = np.divmod(slot_table, 3)
    return np.where(slot_table >= 0, face, -1), np.where(slot_table >= 0, local, -1)


def face_adjacency_components(inc: EdgeIncidence):
    """Edge-connected components of faces: (n_components, label per face)."""
    n_faces = len(inc.face_edges)
    _, a, b = interior_edge_slots(inc)
    graph = sp.coo_matrix(
        (np.ones(len(a), dtype=np.int8), (a // 3, b // 3)), shape=(n_faces, n_faces)
    )
    return connected_components(graph, directed=False)


def orientation_double_cover(inc: EdgeIncidence):
    """Solve for a consistent orientation through the orientation double cover.

    Node ``f`` stands for face f as stored, node ``f + nF`` for it reversed. Two faces sharing
    an edge are consistent when they traverse it in opposite directions; the cover links the
    states that agree. A component is orientable iff ``f`` and ``f + nF`` fall in different
    components of the cover.

    Returns ``(non_orientable_faces, flip)``: faces of non-orientable components, and a
    boolean per face, True for the faces to reverse (the smaller side of each component, so a
    mesh with two stray faces flips two, not the rest).
    """
    n_faces = len(inc.face_edges)
    _, a, b = interior_edge_slots(inc)
    signs = inc.face_edge_signs.ravel()
    fa, fb = a // 3, b // 3
    same = signs[a] == signs[b]  # both traverse the edge the same way: one must be reversed
    # consistent pair: (fa, +) ~ (fb, +) and (fa, -) ~ (fb, -); otherwise cross-link.
    u = np.concatenate([fa, fa + n_faces])
    v = np.concatenate([np.where(same, fb + n_faces, fb), np.where(same, fb, fb + n_faces)])
    graph = sp.coo_matrix(
        (np.ones(len(u), dtype=np.int8), (u, v)), shape=(2 * n_faces, 2 * n_faces)
    )
    _, label = connected_components(graph, directed=False)
    keep_label, flip_label = label[:n_faces], label[n_faces:]
    non_orientable = np.flatnonzero(keep_label == flip_label)
    size = np.bincount(label, minlength=label.max() + 1)
    # Keep the larger consistent class unflipped; ties broken by label for determinism.
    flip = (size[flip_label] > size[keep_label]) | (
        (size[flip_label] == size[keep_label]) & (flip_label < keep_label)
    )
    flip[non_orientable] = False
    return non_orientable, flip


def _next_in_face(slot: np.ndarray) -> np.ndarray:
    """Slot ``3 f + (k+1) % 3`` of slot ``3 f + k`` (division by a constant, no modulo);
    -1 stays -1. In place on a fresh copy: one large temporary, not seven."""
    k = slot // 3
    k *= 3
    np.subtract(slot, k, out=k)  # k = slot % 3 (2 for slot = -1)
    out = slot + 1
    out[k == 2] -= 3
    np.maximum(out, -1, out=out)  # -1 -> 0 -> -3 above; back to -1
    return out


def corner_next_ccw(inc: EdgeIncidence) -> np.ndarray:
    """For each corner, the next corner at the same vertex, counter-clockwise (-1 at boundary).

    Corner (f, k) at vertex v sees the face after f, CCW around v seen from outside, across the
    edge from v to F[f, k+2]: that edge is local edge ``k+1`` of f, i.e. slot ``3 f + k+1``.
    The face g across it traverses the edge the other way, as its local edge m running
    v -> F[f, k+2] (the twin slot ``3 g + m``); its start v is corner m+1 of g. So
    ``next(3 f + k) = next_in_face(twin(3 f + (k+1) % 3))``: a column rotation of the twin
    table and some arithmetic, all in face order. Requires a consistently oriented,
    edge-manifold mesh (``inc.twin_slots`` then pairs opposite traversals).
    """
    return corner_next_and_pillows(inc)[0]


def corner_next_and_pillows(inc: EdgeIncidence):
    """:func:`corner_next_ccw` and, from the same pass, whether some face shares all three of
    its edges with one other face (a "pillow": two copies of one triangle, oppositely
    oriented). Corner (f, k) points into the face across local edge k+1 of f, so the
    faces across the edges of f are the twins' faces, already at hand. Returns
    ``(next_corner (3 nF,), has_pillow: bool)``."""
    twin = inc.twin_slots.reshape(-1, 3)
    n_faces = len(twin)
    nxt = np.empty((n_faces, 3), dtype=np.int64)
    pillow = False
    for s in range(0, n_faces, _BLOCK):  # blocks of faces: temporaries stay in cache
        e = min(s + _BLOCK, n_faces)
        t = twin[s:e, NEXT]  # twin of slot 3 f + (k+1) % 3; -1 (boundary) stays -1
        nxt[s:e] = _next_in_face(t)
        across = t // 3  # face across local edge k+1 (-1 at the boundary)
        two = (across[:, 0] >= 0) & (across[:, 0] == across[:, 1])  # shares two edges
        if two.any():
            pillow |= bool((across[two, 2] == across[two, 0]).any())
    return nxt.ravel(), pillow


def pinched_vertices(F: np.ndarray, next_corner: np.ndarray, n_vertices: int, *,
                     fast: bool = True, degree: np.ndarray | None = None,
                     max_walk: int = 64) -> np.ndarray:
    """Vertices whose incident faces form more than one fan, from the CCW corner map of an
    oriented edge-manifold mesh (sorted int64 array of vertex indices).

    ``next_corner`` (3 nF,) maps each corner to the next corner at the same vertex,
    counter-clockwise (−1 where a boundary edge ends the fan). A *fan* of a vertex is a
    connected component of the graph on its corners with an edge from every corner to its
    next one; the vertex is manifold iff it has exactly one fan. Reference form (below): the
    connected components of the whole corner graph, then the distinct (vertex, component)
    pairs (``np.unique``), counted per vertex.

    ``fast=True`` (the default) returns the identical result from
    :func:`pinched_vertices_fast`, a vectorized fan walk that avoids building the graph
    (``degree`` and ``max_walk`` are passed to it).
    """
    if fast:
        return pinched_vertices_fast(F, next_corner, n_vertices, degree=degree,
                                     max_walk=max_walk)
    vert = np.asarray(F).ravel()
    corner = np.arange(len(vert))
    has_next = next_corner >= 0
    graph = sp.coo_matrix((np.ones(int(has_next.sum())), (corner[has_next],
                                                          next_corner[has_next])),
                          shape=(len(vert), len(vert)))
    _, fan = connected_components(graph, directed=False)
    vertex_fans = np.unique(np.stack([vert, fan], axis=1), axis=0)
    fans = np.bincount(vertex_fans[:, 0], minlength=n_vertices)
    return np.flatnonzero(fans > 1)


def pinched_vertices_fast(F: np.ndarray, next_corner: np.ndarray, n_vertices: int, *,
                          degree: np.ndarray | None = None, max_walk: int = 64) -> np.ndarray:
    """:func:`pinched_vertices` by a vectorized walk along the fans (same result).

    The corners at a vertex split into the chains and cycles of ``next_corner`` (its fans);
    the vertex is manifold iff there is exactly one. A vertex with two chain heads (corners
    nobody points to) has two fans. Otherwise one walk from its chain head (boundary vertex)
    or from any of its corners (interior vertex) along ``next_corner`` measures the length of
    one fan, and the vertex is manifold iff that length equals its number of corners
    (``degree``, the bincount of ``F``). All vertices walk together, one vectorized step per
    round, so the cost is O(nF) plus one round per corner of the largest fan; vertices still
    walking after ``max_walk`` rounds (fans larger than that) are settled exactly by the
    connected components of the corner graph restricted to their corners.
    """
    vert = F.ravel()
    n = len(vert)
    if degree is None:
        degree = np.bincount(vert, minlength=n_vertices)
    # Corner (f, k) has a predecessor iff local edge k+2 of f is interior iff corner (f, k+1)
    # has a successor (its next corner is across that same edge): a column rotation, no
    # scatter.
    if next_corner.min() >= 0:  # closed mesh: no chain ends, hence no chain heads
        heads = np.empty(0, dtype=np.int64)
    else:
        nc = next_corner.reshape(-1, 3)
        no_prev = np.empty(nc.shape, dtype=bool)
        np.less(nc[:, 1:], 0, out=no_prev[:, :2])
        np.less(nc[:, :1], 0, out=no_prev[:, 2:])
        heads = np.flatnonzero(no_prev)
    head_vertex = vert[heads]
    pinched = np.bincount(head_vertex, minlength=n_vertices) > 1
    # The walk gathers at random from next_corner: int32 halves the bytes touched.
    itype = np.int32 if n < 2**31 else np.int64
    start = np.empty(n_vertices, dtype=itype)
    base = np.arange(0, n, 3, dtype=itype)
    for k in range(3):  # some corner of every referenced vertex (three column passes)
        start[F[:, k]] = base + k
    start[head_vertex] = heads  # a boundary vertex walks from the head of its chain
    todo = np.flatnonzero((degree > 0) & ~pinched)
    begin = start[todo]
    next_corner = next_corner.astype(itype)
    cur = begin.copy()
    length = np.ones(len(todo), dtype=np.int64)
    active = np.ones(len(todo), dtype=bool)
    idx = None  # positions still walking, once they are few enough to compact
    for _ in range(max_walk):
        if idx is None:  # full-width rounds: no compaction while most vertices still walk
            # -1 picks junk (clipped to 0), but active stays False; mode="clip" also avoids
            # the buffered output of the default mode="raise" with out= (about 2x slower)
            np.take(next_corner, cur, out=cur, mode="clip")
            active &= cur >= 0
            active &= cur != begin
            length += active
            n_active = np.count_nonzero(active)
            if n_active == 0:
                break
            if 8 * n_active < len(active):
                idx = np.flatnonzero(active)
                c, b = cur[idx], begin[idx]
        else:
            c = next_corner[c]
            keep = (c >= 0) & (c != b)
            idx, c, b = idx[keep], c[keep], b[keep]
            if len(idx) == 0:
                break
            length[idx] += 1
    unfinished = np.flatnonzero(active) if idx is None else idx
    done = np.ones(len(todo), dtype=bool)
    done[unfinished] = False
    pinched[todo[done & (length < degree[todo])]] = True
    if len(unfinished):
        pinched[_pinched_by_components(vert, next_corner, todo[unfinished], n_vertices)] = True
    return np.flatnonzero(pinched)


def _pinched_by_components(vert, next_corner, candidates, n_vertices) -> np.ndarray:
    """Exact fan count by connected components of the corner graph, restricted to the
    corners of ``candidates``: returns the candidates with more than one fan."""
    is_candidate = np.zeros(n_vertices, dtype=bool)
    is_candidate[candidates] = True
    corners = np.flatnonzero(is_candidate[vert])
    local = np.full(len(vert), -1, dtype=np.int64)
    local[corners] = np.arange(len(corners))
    succ = next_corner[corners]
    has = succ >= 0
    m = len(corners)
    graph = sp.coo_matrix((np.ones(int(has.sum()), dtype=np.int8),
                           (np.flatnonzero(has), local[succ[has]])), shape=(m, m))
    _, label = connected_components(graph, directed=False)
    _, first = np.unique(label, return_index=True)
    fans = np.bincount(vert[corners[first]], minlength=n_vertices)
    return np.flatnonzero(fans > 1)


def vertex_csr_pattern(edges: np.ndarray, n_vertices: int):
    """CSR structure of a symmetric vertex-by-vertex matrix with an entry per edge and a
    diagonal: ``(indptr, indices, source)``.

    Row i holds, in increasing column order, the edges (j, i) with j < i, then the diagonal
    (i, i), then the edges (i, j) with j > i. ``source`` (nV + 2 nE,) says where each stored
    entry comes from in ``concatenate([diagonal (nV,), per_edge (nE,)])``, so a matrix with
    diagonal ``d`` and symmetric off-diagonal ``w[e]`` at both (i, j) and (j, i) is
    ``csr_matrix((np.take(concatenate([d, w]), source), indices, indptr))`` with sorted,
    duplicate-free indices and no sort at assembly time. ``edges`` must be canonical
    (i < j, lexicographically sorted). Index arrays are int32 when they fit (as scipy's own).
    Cost: linear (bincounts, one repeat, one CSR -> CSC conversion for the lower triangle).
    """
    n_e = len(edges)
    lo, hi = edges[:, 0], edges[:, 1]
    n_upper = np.bincount(lo, minlength=n_vertices)
    n_lower = np.bincount(hi, minlength=n_vertices)
    nnz = n_vertices + 2 * n_e
    itype = np.int32 if nnz < 2**31 else np.int64
    indptr = np.zeros(n_vertices + 1, dtype=itype)
    np.cumsum(n_lower + n_upper + 1, out=indptr[1:])
    # What each stored entry is: 0 lower, 1 diagonal, 2 upper, row after row (one int8 repeat);
    # within each kind the entries then come in the order they are written below.
    counts = np.empty((n_vertices, 3), dtype=np.int64)
    counts[:, 0], counts[:, 1], counts[:, 2] = n_lower, 1, n_upper
    kind = np.repeat(np.tile(np.array([0, 1, 2], dtype=np.int8), n_vertices), counts.ravel())
    # Lower triangle = transpose of the upper one, whose CSR form is the edge list itself (the
    # edges are sorted by their low end, then high end): scipy's linear-time CSR -> CSC
    # conversion orders the edges by (j, i), carrying their ids n_vertices + e along.
    upper_ptr = np.zeros(n_vertices + 1, dtype=itype)
    np.cumsum(n_upper, out=upper_ptr[1:])
    ids = np.arange(n_vertices, n_vertices + n_e, dtype=itype)
    lower = sp.csr_matrix((ids, hi.astype(itype), upper_ptr),
                          shape=(n_vertices, n_vertices)).tocsc()
    indices = np.empty(nnz, dtype=itype)
    source = np.empty(nnz, dtype=itype)  # values < nV + nE <= nnz
    mask = kind == 1
    indices[mask] = source[mask] = np.arange(n_vertices, dtype=itype)
    np.equal(kind, 2, out=mask)
    indices[mask] = hi  # upper: edge order is row-major order
    source[mask] = ids
    np.equal(kind, 0, out=mask)
    indices[mask] = lower.indices  # row i of the lower triangle = column i of the upper
    source[mask] = lower.data
    return indptr, indices, source


def order_lists(successor: np.ndarray):
    """Order nodes along the chains and cycles of a successor map (-1 ends a chain).

    Each node has at most one successor and one predecessor. Chains start at their node
    without predecessor, cycles at their smallest node. Returns ``(head, position)``: the
    first node of each node's list, and its 0-based position along it. Components come from
    scipy's graph search; positions from pointer doubling, O(n log L) for longest list L.
    """
    n = len(successor)
    succ = successor.copy()
    has = succ >= 0
    src = np.flatnonzero(has)
    graph = sp.coo_matrix((np.ones(len(src), dtype=np.int8), (src, succ[has])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    is_cycle = np.bincount(label, weights=~has) == 0
    # np.unique's first index per label is the smallest node of that list.
    labels, smallest = np.unique(label, return_index=True)
    start = smallest[is_cycle[labels]]
    pred = np.full(n, -1, dtype=np.int64)
    pred[succ[has]] = src
    # Break every cycle just before its smallest node; now all lists are chains.
    pred[start] = -1
    head = np.where(pred < 0, np.arange(n), pred)
    pos = (pred >= 0).astype(np.int64)
    jump = pred.copy()
    while True:
        idx = np.flatnonzero(jump >= 0)
        if len(idx) == 0:
            return head, pos
        hop = jump[idx]
        head[idx] = head[hop]
        pos[idx] += pos[hop]
        jump[idx] = jump[hop]


def one_rings(F: np.ndarray, next_corner: np.ndarray, n_vertices: int):
    """CCW one-rings of every vertex, as CSR-style arrays.

    Returns ``(offsets, ring_vertices, ring_faces)``. The ring of v is
    ``ring_vertices[offsets[v]:offsets[v+1]]``; ``ring_faces`` aligns with it: entry i is the
    face between neighbours i and i+1 (cyclically for interior vertices). A boundary vertex's
    ring starts at the neighbour across its outgoing boundary edge and has one more vertex than
    faces; its last ``ring_faces`` entry is -1.
    """
    n_corners = F.size
    _, pos = order_lists(next_corner)
    vertex = F.ravel()
    order = np.lexsort((pos, vertex))
    corners = order
    f, k = np.divmod(corners, 3)
    first_nbr = F[f, NEXT[k]]
    # Boundary fans end at a corner without successor: its far neighbour closes the ring.
    is_last = next_corner[corners] < 0
    count = np.bincount(vertex, minlength=n_vertices) + np.bincount(
        vertex[corners[is_last]], minlength=n_vertices
    )
    offsets = np.concatenate([[0], np.cumsum(count)]).astype(np.int64)
    total = int(offsets[-1])
    # Position of each corner's entry: its rank in the sorted corner list plus one extra slot
    # for every earlier boundary vertex.
    extra_before = np.cumsum(is_last) - is_last
    slot = np.arange(n_corners) + extra_before
    ring_vertices = np.empty(total, dtype=np.int64)
    ring_faces = np.full(total, -1, dtype=np.int64)
    ring_vertices[slot] = first_nbr
    ring_faces[slot] = f
    last = np.flatnonzero(is_last)
    ring_vertices[slot[last] + 1] = F[f[last], PREV[k[last]]]
    return offsets, ring_vertices, ring_faces


def boundary_halfedges(F: np.ndarray, edge_face_count: np.ndarray, face_edges: np.ndarray):
    """Boundary edges as traversed by their one face: (k, 2) array of (tail, head)."""
    on_boundary = edge_face_count[face_edges] == 1  # (nF, 3)
    f, k = np.nonzero(on_boundary)
    return np.stack([F[f, NEXT[k]], F[f, PREV[k]]], axis=1)


def boundary_loops(halfedges: np.ndarray, n_vertices: int):
    """Ordered boundary loops from boundary half-edges of a manifold mesh.

    Each boundary vertex of a manifold mesh has exactly one outgoing boundary half-edge, so
    "next vertex" is a permutation of the boundary vertices. Loops start at their smallest
    vertex and follow the faces' orientation; they are returned sorted by that vertex.
    """
    if len(halfedges) == 0:
        return ()
    # Number the nodes by tail vertex so that "smallest node" means "smallest vertex".
    halfedges = halfedges[np.argsort(halfedges[:, 0])]
    nodes, head_v = halfedges[:, 0], halfedges[:, 1]
    local = np.full(n_vertices, -1, dtype=np.int64)
    local[nodes] = np.arange(len(nodes))
    head, pos = order_lists(local[head_v])
    order = np.lexsort((pos, head))
    starts = np.flatnonzero(pos[order] == 0)
    return tuple(np.split(nodes[order], starts[1:]))

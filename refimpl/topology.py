"""Combinatorial structure of a triangle mesh: pure functions of the face array ``F``.

Nothing here looks at vertex positions (that is :mod:`refimpl.geometry`). All functions are
vectorized: the only loops run over O(log n) pointer-doubling rounds, never over elements.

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

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

__all__ = [
    "EdgeIncidence",
    "edge_incidence",
    "face_adjacency_components",
    "pinched_vertices",
    "edge_slot_table",
    "orientation_double_cover",
    "interior_edge_slots",
    "edge_faces_table",
    "corner_next_ccw",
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
    ``slots_by_edge[edge_offsets[e]:edge_offsets[e + 1]]``.
    """

    edges: np.ndarray
    face_edges: np.ndarray
    face_edge_signs: np.ndarray
    edge_face_count: np.ndarray
    slots_by_edge: np.ndarray
    edge_offsets: np.ndarray


def edge_incidence(F: np.ndarray, n_vertices: int) -> EdgeIncidence:
    """Number the undirected edges of ``F`` canonically and record face-edge incidence.

    Edge ``e`` is the e-th pair ``(i, j)``, ``i < j``, in lexicographic order. Cost: one sort of
    the 3 nF half-edge keys ``i * nV + j``.
    """
    tail = F[:, NEXT].ravel()
    head = F[:, PREV].ravel()
    lo = np.minimum(tail, head)
    hi = np.maximum(tail, head)
    key = lo * np.int64(n_vertices) + hi
    order = np.argsort(key)
    sorted_key = key[order]
    first = np.empty(len(key), dtype=bool)
    first[:1] = True
    np.not_equal(sorted_key[1:], sorted_key[:-1], out=first[1:])
    face_edges = np.empty(len(key), dtype=np.int64)
    face_edges[order] = np.cumsum(first) - 1
    starts = np.flatnonzero(first)
    uniq = sorted_key[starts]
    edges = np.stack([uniq // n_vertices, uniq % n_vertices], axis=1)
    signs = np.where(tail < head, 1.0, -1.0)
    offsets = np.append(starts, len(key)).astype(np.int64)
    return EdgeIncidence(
        edges=edges,
        face_edges=face_edges.reshape(-1, 3),
        face_edge_signs=signs.reshape(-1, 3),
        edge_face_count=np.diff(offsets),
        slots_by_edge=order,
        edge_offsets=offsets,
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

    Also returns the ids of edges that some column would need twice: interior edges that both
    faces traverse the same way (an inconsistent orientation). Their rows are unreliable.
    """
    n_edges = len(inc.edges)
    e = inc.face_edges.ravel()
    key = 2 * e + (inc.face_edge_signs.ravel() < 0)
    twice = np.flatnonzero(np.bincount(key, minlength=2 * n_edges) > 1) // 2
    table = np.full(2 * n_edges, -1, dtype=np.int64)
    table[key] = np.arange(len(key))
    return table.reshape(n_edges, 2), np.unique(twice)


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


def corner_next_ccw(inc: EdgeIncidence, slot_table: np.ndarray) -> np.ndarray:
    """For each corner, the next corner at the same vertex, counter-clockwise (-1 at boundary).

    Corner (f, k) at vertex v sees the face after f, CCW around v seen from outside, across the
    edge from v to F[f, k+2]: that edge is local edge ``k+1`` of f, i.e. slot ``3 f + k+1``.
    The face across it holds the edge's other column of ``slot_table``, as local edge m
    running v -> F[f, k+2]; its start v is that face's corner m+1. Requires a consistently
    oriented, edge-manifold mesh.
    """
    n_faces = len(inc.face_edges)
    slot = (3 * np.arange(n_faces)[:, None] + NEXT).ravel()
    e = inc.face_edges.ravel()[slot]
    col = inc.face_edge_signs.ravel()[slot] > 0  # other column: 1 if this one is 0
    other = slot_table.ravel()[2 * e + col]
    # other = 3 g + m; corner m+1 of g is other + (NEXT[m] - m) = other + (1, 1, -2)[m]
    nxt = other + np.array([1, 1, -2])[other % 3]
    nxt[other < 0] = -1
    return nxt


def pinched_vertices(F: np.ndarray, next_corner: np.ndarray, n_vertices: int) -> np.ndarray:
    """Vertices whose incident faces form more than one fan, from the CCW corner map of an
    oriented edge-manifold mesh.

    Each fan is one chain or cycle of ``next_corner``, i.e. one connected component of the
    corner graph. Every referenced vertex has at least one, so the mesh is vertex-manifold iff
    there are exactly as many components as referenced vertices; only otherwise are the
    components attributed to vertices.
    """
    has = next_corner >= 0
    src = np.flatnonzero(has)
    n = len(next_corner)
    graph = sp.coo_matrix((np.ones(len(src), dtype=np.int8), (src, next_corner[has])),
                          shape=(n, n))
    n_fans, label = connected_components(graph, directed=False)
    referenced = np.bincount(F.ravel(), minlength=n_vertices) > 0
    if n_fans == referenced.sum():
        return np.empty(0, dtype=np.int64)
    _, corner = np.unique(label, return_index=True)
    fans = np.bincount(F.ravel()[corner], minlength=n_vertices)
    return np.flatnonzero(fans > 1)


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

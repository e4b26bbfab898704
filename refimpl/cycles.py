"""Graphs on a mesh: spanning forests, tree–cotree cycles, transport along a tree, lattice
targets and the trivial-connection solve — the one home under face/, vertex/ and edge/.

The three parts meet the same graph problems on different graphs: Part I works on the dual
graph (faces joined across interior edges), Part III on the primal edge graph, Part II on both
(cohomology generators). Every routine here takes the graph as plain arrays — node count, edge
end points ``(u, v)`` and edge ids, or a signed incidence matrix ``D`` (one row per graph edge,
``−1`` at its tail and ``+1`` at its head) — so that it is written once.

* :func:`bfs_spanning_forest` and :func:`min_id_spanning_forest`: two spanning forests (BFS
  from the lowest node of each component; the forest of least edge ids).
* :func:`tree_cycles`: the signed edge chain of the loop that each non-tree edge closes with
  its tree path (tree–cotree generators: Eppstein 2003, "Dynamic generators of topologically
  embedded graphs", SODA; Erickson & Whittlesey 2005).
* :func:`tree_transport`: node angles ``a`` with ``a_head − a_tail = phase_e`` on every tree
  edge and 0 at the roots — the parallel section of a connection along the tree.
* :func:`closest_lattice` and :func:`least_norm_adjustment`: the trivial-connection problem of
  Crane, Desbrun & Schröder 2010 ("Trivial connections on discrete surfaces", SGP) as linear
  algebra: the least-norm ``x`` with ``C x = b`` (curvature rows) and ``Zᵀ x = base + p·j``
  (generator rows) over integers ``j``; the lattice point is chosen in the Schur complement of
  the generator rows.
* The errors every trivial-connection design raises (:class:`SingularityError`,
  :class:`IndexSumError`, :class:`UnrepresentableSingularityError`) and its result
  (:class:`TrivialConnection`); ``refimpl.face`` and ``refimpl.vertex`` re-export them.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
import scipy.sparse as sps
from scipy.sparse.csgraph import breadth_first_order, connected_components, minimum_spanning_tree

from .linalg import sparse_lu, spd_factor

__all__ = ["edge_vertex_incidence", "face_edge_incidence", "bfs_spanning_forest", "min_id_graph", "min_id_spanning_forest", "tree_cycles",
           "tree_transport", "closest_lattice", "least_norm_adjustment", "SingularityError",
           "IndexSumError", "UnrepresentableSingularityError", "TrivialConnection",
           "check_singularities_first", "index_fraction", "parse_singularities"]


class SingularityError(ValueError):
    """Bad singularity specification (unknown or boundary element, index not in (1/n)ℤ, an
    orientation where none is defined). ``faces`` lists the offending elements (faces for the
    vertex design, where singularities sit in faces; vertices for the face design)."""

    def __init__(self, message, faces=()):
        self.faces = np.asarray(list(faces), dtype=np.int64)
        super().__init__(message)


class IndexSumError(SingularityError):
    """The prescribed indices on a closed (connected component of a) mesh do not sum to its
    Euler characteristic (Poincaré–Hopf): ``total`` is their sum, ``chi`` the characteristic,
    ``component`` the component's label (None on a connected mesh)."""

    def __init__(self, message, total, chi, *, component=None, faces=()):
        self.component, self.total, self.chi = component, total, chi
        super().__init__(message, faces)


class UnrepresentableSingularityError(SingularityError):
    """The least-norm adjustment turns the field by ``≥ π`` across some (dual) edge: the
    deviation angle is only known modulo 2π there, so the measured index would differ from the
    prescribed one. ``edges`` holds the offending edges. Remedy: refine the mesh, or move the
    singularities apart (spread an index over several elements)."""

    def __init__(self, message, edges):
        self.edges = np.asarray(edges, dtype=np.int64)
        super().__init__(message)


@dataclass(frozen=True)
class TrivialConnection:
    """Result of a trivial-connection solve (:func:`refimpl.face.trivial_connection_solve`,
    :func:`refimpl.vertex.trivial_connection`).

    adjustment : radians per edge of the graph the connection lives on: per dual (interior)
        edge for face fields (``φ``, the vector connection ``ρ + φ``), per primal edge for
        vertex fields (``ξ``, the n-th power connection ``n ρ + ξ``); canonical order.
    generators : the homology generators used (``.cycles`` (nE, k) signed chains).
    winding : (k,) int, the chosen lattice turns ``j_γ`` of the generator targets.
    holonomy : (k,) radians, the generator holonomy of the adjusted connection minus the
        lattice turns: the prescribed generator holonomy (0 by default) up to round-off; for the
        vertex ``generators=False`` solve, the uncontrolled handle holonomy wrapped to (−π, π].
    norm_sq : ``‖adjustment‖²`` in the norm that is minimized; ``free_norm_sq``: the same for
        the curvature rows alone (a lower bound).
    max_abs : ``max_e |n φ_e|`` (face) or ``max_e |ξ_e|`` (vertex): the indices are exact
        where this is ``< π``.
    angles, field : face fields only — (nF,) radians of the transported representative in the
        face frames and (nF, 3) unit world vectors (None for vertex fields).
    norm : ``"l2"`` or ``"circumcentric"`` (face fields; the vertex design minimizes ℓ2).
    generator_holonomy : face fields only — (k,) radians, ``Zᵀ(ρ + φ)`` unwrapped.
    """

    adjustment: np.ndarray
    generators: Any
    winding: np.ndarray
    holonomy: np.ndarray
    norm_sq: float
    free_norm_sq: float
    max_abs: float
    angles: np.ndarray | None = None
    field: np.ndarray | None = None
    norm: str = "l2"
    generator_holonomy: np.ndarray | None = None

    @property
    def xi(self) -> np.ndarray:
        """The vertex design's name for :attr:`adjustment`."""
        return self.adjustment

    @property
    def max_n_phi(self) -> float:
        """The face design's name for :attr:`max_abs` (``max |n φ|``)."""
        return self.max_abs


def index_fraction(x, n: int, where: str, elements=()) -> Fraction:
    """The singularity index ``x`` as an exact :class:`~fractions.Fraction` in ``(1/n)ℤ``.

    ``x`` is an int, a Fraction (or anything ``Fraction`` reads exactly, e.g. ``"1/3"``), or a
    float that is the double nearest to a multiple ``k/n`` (what ``k / n`` evaluates to, so
    ``1 / 3`` at ``n = 3`` is ``1/3``; ``0.3333`` is not). Anything else is a
    :class:`SingularityError` naming ``where`` (e.g. ``"vertex 7"``) and ``elements``."""
    if isinstance(x, float):
        k = round(x * n) if np.isfinite(x) else None
        if k is None or k / n != x:
            raise SingularityError(f"index {x!r} at {where} is not a multiple of 1/{n}", elements)
        return Fraction(k, n)
    try:
        q = Fraction(x)
    except (TypeError, ValueError) as exc:
        raise SingularityError(f"index {x!r} at {where} is not a rational number",
                               elements) from exc
    if (q * n).denominator != 1:
        raise SingularityError(f"index {q} at {where} is not a multiple of 1/{n}", elements)
    return q


def parse_singularities(singularities, n: int, n_elements: int, element: str, *,
                        boundary=None, orientations: bool = False):
    """Validate a singularity specification ``{element: index}`` — and, with ``orientations``,
    ``{element: (index, angle)}`` — of a trivial-connection design on ``n_elements`` elements
    (``element`` names them in the messages: ``"vertex"`` for the face design, ``"face"`` for
    the vertex design). ``boundary`` (bool per element) marks elements where no index may be
    prescribed. Indices go through :func:`index_fraction`; an angle is allowed for index
    ``±1/n`` only, not for ``+1`` at ``n = 1`` (a rotated source is the same source).

    Returns ``(elements, indices, angles)``: (m,) int64 in dict order, the m indices as
    Fractions, and ``{element: angle}`` for the oriented ones. Only the prescribed entries are
    visited (one check each). Raises :class:`SingularityError` naming the element."""
    if not isinstance(singularities, dict):
        form = f"{{{element}: index}}" + (f" or {{{element}: (index, angle)}}"
                                          if orientations else "")
        raise SingularityError(f"singularities must be a dict {form}, got "
                               f"{type(singularities).__name__}")
    elements, indices, angles = [], [], {}
    for key, x in singularities.items():  # the prescribed singularities, not all elements
        if (isinstance(key, bool) or not isinstance(key, (int, np.integer))
                or not 0 <= key < n_elements):
            known = isinstance(key, (int, np.integer)) and abs(int(key)) < 2**62
            raise SingularityError(f"{element} {key!r} is not a {element} index in "
                                   f"[0, {n_elements})", [key] if known else [])
        key = int(key)
        if boundary is not None and boundary[key]:
            raise SingularityError(f"{element} {key} is on the boundary; indices are prescribed "
                                   f"at interior {element}s only (free boundary)", [key])
        angle = None
        if orientations and isinstance(x, tuple):
            if len(x) != 2:
                raise SingularityError(f"{element} {key}: expected (index, angle), got {x!r}",
                                       [key])
            x, angle = x
        q = index_fraction(x, n, f"{element} {key}", [key])
        if angle is not None:
            if abs(q) != Fraction(1, n) or (q == 1 and n == 1):
                raise SingularityError(
                    f"{element} {key}: an orientation is defined for index ±1/n only, and not "
                    f"for index +1 at n = 1 (rotation invariant); got index {q} at n = {n}",
                    [key])
            try:
                angle = float(angle)
            except (TypeError, ValueError) as exc:
                raise SingularityError(f"{element} {key}: orientation angle {angle!r} is not a "
                                       "number", [key]) from exc
            if not np.isfinite(angle):
                raise SingularityError(f"{element} {key}: orientation angle {angle} is not "
                                       "finite", [key])
            angles[key] = angle
        elements.append(key)
        indices.append(q)
    return np.asarray(elements, dtype=np.int64), indices, angles


def check_singularities_first(signature: str, singularities, n) -> None:
    """Refuse a trivial-connection call with ``n`` before the singularities.

    Every trivial-connection entry point takes ``(mesh, singularities, n)``. A call in the other
    order (an int where the dict belongs, or a dict as ``n``) is a ``TypeError`` naming
    ``signature``, so that it can never be read as some other valid request."""
    if (isinstance(singularities, (int, np.integer)) and not isinstance(singularities, bool)
            or isinstance(n, dict)):
        raise TypeError(f"the signature is {signature}: the singularities dict comes before n "
                        f"(got {type(singularities).__name__} for singularities and "
                        f"{type(n).__name__} for n)")


def _index_dtype(n: int):
    return np.int32 if n < 2**31 - 1 else np.int64


def edge_vertex_incidence(mesh) -> sps.csr_matrix:
    """(nE, nV) CSR, entries ±1: the signed incidence of the primal edge graph, ``−1`` at
    ``i`` and ``+1`` at ``j`` for the canonical edge ``e = (i, j)``, ``i < j`` (the DEC
    ``d0`` of :func:`refimpl.edge.d0`). Two entries per row, sorted."""
    E = np.asarray(mesh.edges)
    nE, nV = len(E), mesh.n_vertices
    dt = _index_dtype(2 * nE + 1)
    indices = E.astype(dt).ravel()  # (i, j) with i < j: already sorted within each row
    data = np.tile(np.array([-1.0, 1.0]), nE)
    indptr = np.arange(0, 2 * nE + 1, 2, dtype=dt)
    return sps.csr_matrix((data, indices, indptr), shape=(nE, nV))


def face_edge_incidence(mesh) -> sps.csr_matrix:
    """(nF, nE) CSR, entries ±1: ``face_edge_signs[f, k]`` at ``(f, face_edges[f, k])``, the
    boundary of each counter-clockwise face as an edge chain (the DEC ``d1`` of
    :func:`refimpl.edge.d1`). Three entries per row, sorted by edge index."""
    fe = np.asarray(mesh.face_edges)
    s = np.asarray(mesh.face_edge_signs)
    nF, nE = fe.shape[0], mesh.n_edges
    order = np.argsort(fe, axis=1, kind="stable")
    dt = _index_dtype(3 * nF + 1)
    indices = np.take_along_axis(fe, order, axis=1).astype(dt).ravel()
    data = np.take_along_axis(s, order, axis=1).ravel()
    indptr = np.arange(0, 3 * nF + 1, 3, dtype=dt)
    return sps.csr_matrix((data, indices, indptr), shape=(nF, nE))


def bfs_spanning_forest(n_nodes: int, u, v, eid):
    """A BFS spanning forest of the undirected graph with edges ``(u[i], v[i])`` (ids
    ``eid[i]``) on ``n_nodes`` nodes, each tree grown from the lowest node of its component.

    Returns ``(tree_eids, roots, labels)``: the ids of the tree edges (one per non-root node,
    in node order of the children), the root of each component (ascending) and the (n_nodes,)
    component label of each node."""
    A = sps.csr_matrix((np.ones(2 * len(u)), (np.r_[u, v], np.r_[v, u])), shape=(n_nodes, n_nodes))
    _, labels = connected_components(A, directed=False)
    _, roots = np.unique(labels, return_index=True)
    pred = np.full(n_nodes, -9999, dtype=np.int64)
    for r in roots:  # one BFS per connected component (not per element)
        _, p = breadth_first_order(A, int(r), directed=False, return_predecessors=True)
        reached = p >= 0
        pred[reached] = p[reached]
    child = np.flatnonzero(pred >= 0)
    parent = pred[child]
    # map each (child, parent) tree link back to one graph edge id
    key = np.minimum(u, v) * n_nodes + np.maximum(u, v)
    order = np.argsort(key, kind="stable")
    want = np.minimum(child, parent) * n_nodes + np.maximum(child, parent)
    pos = np.searchsorted(key[order], want)
    return eid[order][pos], roots, labels


def min_id_graph(u, v, eid, n_nodes: int) -> sps.csr_matrix:
    """Symmetric-pattern CSR graph (upper triangle) with weight ``eid + 1`` per ``(u, v)``
    pair, keeping the smallest edge id of repeated pairs and dropping self loops, so that a
    minimum spanning tree's data gives back edge ids."""
    ok = u != v
    u, v, eid = u[ok], v[ok], eid[ok]
    a, b = np.minimum(u, v), np.maximum(u, v)
    order = np.lexsort((eid, b, a))
    a, b, eid = a[order], b[order], eid[order]
    first = np.ones(len(a), bool)
    first[1:] = (a[1:] != a[:-1]) | (b[1:] != b[:-1])
    a, b, eid = a[first], b[first], eid[first]
    return sps.csr_matrix(((eid + 1).astype(np.float64), (a, b)), shape=(n_nodes, n_nodes))


def min_id_spanning_forest(graph: sps.csr_matrix) -> np.ndarray:
    """Edge ids of the spanning forest of least total edge id of a :func:`min_id_graph`."""
    mst = minimum_spanning_tree(graph)
    return (mst.data.astype(np.int64) - 1) if mst.nnz else np.zeros(0, np.int64)


def _tree_solver(D: sps.spmatrix, tree: np.ndarray, roots: np.ndarray):
    """SuperLU of the tree incidence ``D_T`` with the root columns removed (square, a permuted
    triangular matrix: an LU costs no fill) and the mask of non-root nodes."""
    keep = np.ones(D.shape[1], bool)
    keep[roots] = False
    T = D[tree][:, np.flatnonzero(keep)].tocsc()
    return T, keep


def tree_cycles(D: sps.spmatrix, tree: np.ndarray, roots: np.ndarray, closing: np.ndarray,
                tail: np.ndarray, head: np.ndarray) -> np.ndarray:
    """Signed edge chains (n_edges, k) of the loops closed by the non-tree edges ``closing``.

    ``D`` (n_edges, n_nodes) is the signed incidence (−1 at the tail, +1 at the head of each
    edge), ``tree`` the ids of the spanning-forest edges, ``roots`` one node per component and
    ``tail``/``head`` the end nodes of the closing edges. Loop m runs along its closing edge
    tail → head (+1 there) and back along the tree path head → tail. The tree paths come from
    one sparse triangular solve ``D_Tᵀ c = δ_x − δ_root``; their entries are exactly 0 or ±1."""
    k = len(closing)
    T, keep = _tree_solver(D, tree, roots)
    lu = sparse_lu(T.T)
    rhs = np.zeros((D.shape[1], 2 * k))
    rhs[tail, np.arange(k)] = 1.0
    rhs[head, k + np.arange(k)] = 1.0
    c = np.rint(lu.solve(np.ascontiguousarray(rhs[keep])))  # tree paths: exactly 0, ±1
    Z = np.zeros((D.shape[0], k))
    Z[tree] = c[:, :k] - c[:, k:]  # root → tail minus root → head = the tree path head → tail
    Z[closing, np.arange(k)] += 1.0  # then tail → head along the closing edge
    return Z


def tree_transport(D: sps.spmatrix, tree: np.ndarray, roots: np.ndarray,
                   phase: np.ndarray) -> np.ndarray:
    """(n_nodes,) angles ``a`` with ``a_head − a_tail = phase_e`` on every tree edge ``e``
    (``D`` the signed incidence, ``phase`` one angle per graph edge) and ``a = 0`` at the roots:
    transport along the spanning forest, one sparse triangular solve ``D_T a = phase_T``."""
    T, keep = _tree_solver(D, tree, roots)
    ang = np.zeros(D.shape[1])
    ang[keep] = sparse_lu(T).solve(phase[tree])  # permuted triangular: the LU has no fill
    return ang


def closest_lattice(t0, base, Sinv, period: float = 2 * np.pi) -> np.ndarray:
    """Integers ``j`` (k,) minimizing ``dᵀ Σ⁻¹ d`` with ``d = period·j + base − t0``.

    All ``3^k`` points around the rounded one are tried for ``k ≤ 8``; for larger ``k``,
    coordinate descent from the rounded point (one ±1 step per generator per sweep)."""
    k = len(t0)
    j0 = np.rint((t0 - base) / period)

    def cost(J):
        d = period * J + base - t0
        return np.einsum("...i,ij,...j->...", d, Sinv, d)

    if k <= 8:
        cand = j0 + np.array(list(itertools.product((-1, 0, 1), repeat=k)), dtype=float)
        return cand[int(np.argmin(cost(cand)))]
    j, best = j0.copy(), cost(j0)
    improved = True
    while improved:  # loop over generators (k of them), not over mesh elements
        improved = False
        for i in range(k):
            for s in (-1.0, 1.0):
                J = j.copy()
                J[i] += s
                c = cost(J)
                if c < best - 1e-12 * max(1.0, best):
                    j, best, improved = J, c, True
    return j


def least_norm_adjustment(C: sps.spmatrix, b: np.ndarray, Z: np.ndarray | None, base,
                          period: float, winv: np.ndarray | None = None):
    """Least-norm ``x`` with ``C x = b`` and ``Zᵀ x = base + period·j`` for the best integers j.

    ``C`` (m, n) sparse with independent rows (the curvature rows of a trivial connection),
    ``Z`` (n, k) dense generator chains or None, ``base`` (k,) the generator targets modulo
    ``period``, ``winv`` (n,) the inverse weights of the norm ``xᵀ W x`` (None: ℓ2).

    With ``x₀`` the least-norm solution of ``C x = b`` (one sparse Cholesky factorization of
    ``C W⁻¹ Cᵀ``), ``P`` the W-orthogonal projector on the row space of ``C`` and the Schur
    complement ``Σ = Zᵀ (I − P) W⁻¹ Z`` (k × k, SPD), every admissible ``x`` has
    ``‖x‖²_W = ‖x₀‖²_W + δᵀ Σ⁻¹ δ``, ``δ = base + period·j − Zᵀx₀``: ``j`` is the closest
    lattice point (:func:`closest_lattice`) and ``x = x₀ + (I − P) W⁻¹ Z Σ⁻¹ δ``. Rounding
    each generator's target separately would depend on the tree–cotree basis, hence on the
    element numbering, and need not give the least norm.

    Returns ``(x, x0, j)``; with ``Z`` None or empty, ``(x0, x0, (0,) zeros)``.
    """
    def W(y):
        return y if winv is None else (winv[:, None] * y if y.ndim == 2 else winv * y)

    fac = spd_factor((C @ C.T if winv is None else C @ sps.diags(winv) @ C.T).tocsc())
    x0 = W(C.T @ fac(b))
    if Z is None or Z.shape[1] == 0:
        return x0, x0, np.zeros(0)
    WZ = W(Z)
    B = C @ WZ  # (m, k)
    Y = fac(B)
    Sigma = Z.T @ WZ - B.T @ Y  # Zᵀ (I − P) W⁻¹ Z
    Sinv = np.linalg.inv(Sigma)
    t0 = Z.T @ x0
    j = closest_lattice(t0, base, Sinv, period)
    delta = period * j + base - t0
    x = x0 + (WZ - W(C.T @ Y)) @ (Sinv @ delta)
    return x, x0, j

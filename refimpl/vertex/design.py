"""n-direction field design on vertices: prescribed singularities and strokes (Part III §4).

**Singularities — trivial connection.** ``singularities`` maps a face to its index (an int,
Fraction or float that is an exact multiple of ``1/n``), or to a pair ``(index, angle)`` that
also fixes the singularity's orientation (below). We follow the trivial-connection route of
Crane, Desbrun & Schröder 2010 ("Trivial connections on discrete surfaces", SGP) on the vertex
representation: find the smallest edge adjustment ``ξ`` (nE,, radians, canonical edge
orientation ``i → j``, ``i < j``) of the n-th power connection ``n ρ`` such that

* every face t:  ``(d1 ξ)_t = 2π n · index_t − n K_t``  (``d1`` the signed face–edge
  incidence, ``K_t`` the face curvature of :mod:`refimpl.vertex.connection`): the adjusted
  connection ``n ρ + ξ`` has holonomy ``≡ 0 (mod 2π)`` around every face, its curvature is moved
  into the prescribed faces;
* every homology generator γ (a closed primal edge loop from :func:`homology_generators`;
  ``2g`` on a closed surface, ``2g + b − 1`` with ``b`` boundary loops):
  ``z_γᵀ (n ρ + ξ) = 2π j_γ`` with an integer ``j_γ``, i.e. **trivial holonomy around the
  handles too**. Without these rows (the least-norm solution of the face rows alone, what
  ``generators=False`` gives) the handle holonomy is whatever comes out; then no parallel field
  exists on genus > 0 and the designed field has to twist (non-zero energy, and extra zeros when
  the twist is large).

The targets ``2π j_γ`` are free (only the holonomy mod 2π matters). ``‖ξ‖² = ‖ξ₀‖² +
δᵀ Σ⁻¹ δ`` where ``ξ₀`` is the least-norm solution of the face rows, ``δ = Zᵀξ − Zᵀξ₀`` and
``Σ = Zᵀ(I − P)Z`` the Schur complement (``P`` the projector on the row space of the face
rows); we pick the ``j`` that minimizes this among the ``3^k`` lattice points around the
rounded one (``k ≤ 8``; coordinate descent from the rounded point for larger ``k``): the
generator holonomies are only fixed up to 2π, and we take the choice nearest to the free
solution in the very norm that is minimized. Solvable on a closed component iff
``Σ index = χ`` (Poincaré–Hopf).

The designed field is then the **parallel section** of the flat connection ``n ρ + ξ``: a
unit value at a root vertex transported along a spanning tree (``u_j = exp(i(nρ + ξ)_ij) u_i``,
one sparse triangular solve). It is the exact kernel of the Bochner Laplacian assembled with
edge phases ``n ρ + ξ`` and face curvature 0 (the smoothest field of §4.3 for that connection,
eigenvalue 0). Measured with the *original* connection, face t then has exactly the prescribed
index whenever ``|ξ_e| < π`` on every edge (the turning of the field relative to ``n ρ`` along
edge e is then ``ξ_e`` itself), so there are no other singularities; :func:`design` checks
this and raises :class:`UnrepresentableSingularityError` otherwise.

**Orientation (§4.1, Fig. 14).** For a basic singularity (index ``±1/n``) the local field is,
to first order, ``u ≈ c_+ w`` (index ``+1/n``, ``c_+ = ∂u``) or ``u ≈ c_− w̄`` (index
``−1/n``, ``c_− = ∂̄u``), ``w`` the complex position in the face frame of
``mesh.face_frames`` (``e1`` along corner 0 → 1) — the (n∓1)-fields of §4.1. Rotating the
picture of the singularity about its face by θ multiplies ``c_±`` by ``exp(i(n ∓ 1)θ)``; we
define the **orientation** of a singularity as the θ with ``arg c_± = (n ∓ 1) θ``, defined
modulo ``2π/(n ∓ 1)`` (θ = 0: ``c_±`` real positive). It is undefined for index ``+1`` at
``n = 1`` (``n − 1 = 0``: rotating a source gives the same source) and for ``|index| ≥ 2/n``.
:func:`singularity_orientation` measures it from ``refimpl.vertex.basis.derivative_parts`` at
the face centroid.

A requested orientation is realized by a **gauge change of the trivial connection**: ``ξ' =
ξ + d0 α`` with a vertex function α (``d0 α`` leaves every face and loop holonomy unchanged, so
indices are kept) that is constant, ``α_s``, on a disc around each oriented face ``s`` — the
vertices within edge-graph distance ``0.4 ×`` (centroid distance to the nearest other singular
face) of its corners, always including the corners — and harmonic for the graph Laplacian
``d0ᵀ d0`` elsewhere. On the disc the field is multiplied by ``exp(i α_s)``: the picture of
the singularity is turned rigidly and ``c_±`` by exactly ``α_s``. (Fixing only the three
corners would also set ``c_±`` exactly, but the harmonic α then varies logarithmically right
next to the face, and the one-ring of a cross-field singularity was measured 11° off.) Since
``ξ ⊥ im d0``, ``‖ξ'‖² = ‖ξ‖² + ‖d0 α‖²``: this is again the least-ℓ2-norm adjustment, now
under the constraint that each disc is rotated rigidly. The ``α_s`` are the wrapped
differences ``arg c_±(target) − arg c_±(current)`` after removing their circular mean (each is
only defined mod 2π). Components without an oriented singularity keep α = 0. The notes' own
route (rewarding ∂u / ∂̄u inside the eigenproblem) is a different, soft formulation:
:func:`refimpl.vertex.eigen_design`.

**Strokes (§4.2).** A stroke is a path of mesh vertices (``(k,)`` int array, consecutive
vertices joined by edges). At each stroke vertex the desired direction is the tangent of the
path (central difference of positions, projected into the vertex tangent plane and converted to
the rescaled vertex frame), raised to the n-th power. The field minimizes

    u^H A u + w Σ_{v ∈ strokes} ℓ_v |u_v − q_v|²

(``A`` the Bochner Laplacian of the — possibly adjusted — connection, ``ℓ_v`` half the
adjacent stroke segment lengths, ``q_v`` the unit target), one sparse Cholesky solve
(:func:`refimpl.linalg.spd_factor`). This is a soft, complex-linear version of §4.2's alignment
reward; the alignment error is reported by :func:`stroke_alignment_error`. With strokes, the
strokes fix the phase, and requested orientations are not enforced (measure them).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import scipy.sparse as sps
from scipy.sparse.csgraph import dijkstra

from .. import linalg
from .._generated import vertex_integrals as _vi
from ..cycles import (IndexSumError, TrivialConnection, UnrepresentableSingularityError,
                      bfs_spanning_forest, check_singularities_first, edge_vertex_incidence,
                      face_edge_incidence, index_fraction, least_norm_adjustment,
                      parse_singularities, tree_cycles, tree_transport)
from ..cycles import SingularityError as SingularitySpecError
from ..geometry import corner_positions, wrap_angle
from .basis import derivative_parts
from .connection import edge_transport, face_curvature
from .frames import world_to_vertex
from .operators import (_assemble, _check_n, connection_laplacian, mass_matrix,
                        smoothest_field_operators)

__all__ = ["design", "vertex_path", "connection_adjustment", "trivial_connection", "TrivialConnection",
           "homology_generators", "HomologyGenerators", "parallel_field",
           "singularity_orientation", "stroke_targets", "stroke_alignment_error",
           "DesignError", "SingularitySpecError", "IndexSumError",
           "UnrepresentableSingularityError"]


#: The base of the design errors: one class with :class:`SingularitySpecError`, the
#: trivial-connection errors of :mod:`refimpl.cycles` (a ``ValueError``).
DesignError = SingularitySpecError


def _parse(mesh, n, singularities):
    """(idx (nF,) float, {face: Fraction}, {face: angle}) from the ``singularities`` dict
    (:func:`refimpl.cycles.parse_singularities`; None is no singularity)."""
    faces, indices, orient = parse_singularities({} if singularities is None else singularities,
                                                 n, mesh.n_faces, "face", orientations=True)
    idx = np.zeros(mesh.n_faces)
    idx[faces] = np.asarray([float(q) for q in indices], dtype=np.float64)
    return idx, dict(zip(faces.tolist(), indices)), orient


@dataclass(frozen=True)
class HomologyGenerators:
    """Tree–cotree generators of the first homology of the primal edge graph.

    cycles : (nE, k) CSR float64 with entries ±1: the signed edge chain of each closed loop
        (+1 where the loop runs along the canonical orientation i → j); ``cycles.T @ ω`` is the
        circulation of an edge 1-form ω around each loop. ``d0ᵀ cycles = 0``.
    edges : (k,) the edge in neither tree that closes each loop.
    tree : (nE,) bool, the primal spanning forest T (vertices).
    cotree : (nE,) bool, the dual spanning forest on the remaining edges (faces, with one extra
        node joined to every boundary edge).
    roots : one root vertex per connected component.
    """

    cycles: sps.csr_matrix
    edges: np.ndarray
    tree: np.ndarray
    cotree: np.ndarray
    roots: np.ndarray


def homology_generators(mesh) -> HomologyGenerators:
    """Closed primal edge loops spanning H₁ (tree–cotree, Eppstein 2003; Crane et al. 2010).

    A BFS spanning forest T of the vertex graph, then a spanning forest of the dual graph (faces
    plus one "outside" node reached through boundary edges) on the edges not in T; each edge in
    neither closes one loop with its T-path. Counts: ``2g`` per closed component, ``2g + b − 1``
    per component with ``b`` boundary loops. The T-paths come from one sparse triangular solve
    with the tree incidence (``D_Tᵀ c = δ_x − δ_root``).
    """
    E = np.asarray(mesh.edges)
    nV, nE, nF = mesh.n_vertices, mesh.n_edges, mesh.n_faces
    tree_ids, roots, _ = bfs_spanning_forest(nV, E[:, 0], E[:, 1], np.arange(nE))
    tree = np.zeros(nE, bool)
    tree[tree_ids] = True
    ef = np.asarray(mesh.edge_faces)
    fa = np.where(ef[:, 0] >= 0, ef[:, 0], nF)
    fb = np.where(ef[:, 1] >= 0, ef[:, 1], nF)
    rest = np.flatnonzero(~tree & (fa != fb))
    co_ids, _, _ = bfs_spanning_forest(nF + 1, fa[rest], fb[rest], rest)
    cotree = np.zeros(nE, bool)
    cotree[co_ids] = True
    gens = np.flatnonzero(~tree & ~cotree)
    k = len(gens)
    if k == 0:
        return HomologyGenerators(sps.csr_matrix((nE, 0)), gens, tree, cotree, roots)
    Z = tree_cycles(edge_vertex_incidence(mesh), np.flatnonzero(tree), roots, gens, E[gens, 0], E[gens, 1])
    return HomologyGenerators(sps.csr_matrix(Z), gens, tree, cotree, roots)


def trivial_connection(mesh, singularities, n: int = 1, *, generators: bool = True
                       ) -> TrivialConnection:
    """The least-ℓ2-norm adjustment ``ξ`` making ``n ρ + ξ`` a trivial connection with the
    prescribed singularities (module docstring; Crane, Desbrun, Schröder 2010).

    Parameters
    ----------
    mesh : TriMesh
    singularities : dict {face: index} or {face: (index, angle)} (angles are ignored here).
    n : int ≥ 1 (the order of :func:`refimpl.face.trivial_connection`: a call with ``n``
        before the singularities is a ``TypeError``).
    generators : ``True`` (default) also makes the holonomy around every homology generator
        trivial (mod 2π); ``False`` reproduces the face-rows-only solution (for comparison).

    Raises
    ------
    SingularitySpecError (bad face / index), IndexSumError (Σ index ≠ χ on a closed
    component). Does *not* check ``|ξ| < π`` (see :func:`design`).
    """
    check_singularities_first("trivial_connection(mesh, singularities, n=1, *, generators=True)",
                              singularities, n)
    n = _check_n(n)
    if n < 1:
        raise ValueError("design needs n >= 1")
    idx, fr, _ = _parse(mesh, n, singularities)
    b = 2 * np.pi * n * idx - n * face_curvature(mesh)
    d1 = face_edge_incidence(mesh)
    # Poincaré–Hopf on every closed component, in exact integers n·index against the
    # topological χ (the same test as the face design's, refimpl.face.trivial._parse)
    comp = np.asarray(mesh.face_components)
    closed = np.asarray(mesh.component_boundary_loops) == 0
    chi = np.asarray(mesh.component_euler_characteristic)
    kn = np.zeros(mesh.n_faces, dtype=np.int64)
    kn[list(fr)] = [int(q * n) for q in fr.values()]  # the prescribed faces only
    sums = np.bincount(comp, weights=kn, minlength=len(closed)).round().astype(np.int64)
    bad = np.flatnonzero(closed & (sums != n * chi))
    if len(bad):
        c = int(bad[0])
        tot = Fraction(int(sums[c]), n)
        raise IndexSumError(f"singularity indices on closed component {c} sum to {tot}, "
                            f"but Poincaré–Hopf requires χ = {int(chi[c])}", tot, int(chi[c]),
                            component=c, faces=[f for f in fr if comp[f] == c])
    _, first_face = np.unique(comp, return_index=True)  # one pinned face per closed component
    rows = np.setdiff1d(np.arange(mesh.n_faces), first_face[closed])
    D = d1[rows]
    gens = homology_generators(mesh)
    Z = gens.cycles
    k = Z.shape[1]
    hol_rho = n * (Z.T @ edge_transport(mesh)) if k else np.zeros(0)
    use = k > 0 and generators
    xi, xi0, j = least_norm_adjustment(D, b[rows], Z.toarray() if use else None, -hol_rho,
                                       2 * np.pi)
    free_sq = float(xi0 @ xi0)
    if not use:
        hol = wrap_angle(hol_rho + Z.T @ xi0) if k else np.zeros(0)
        return TrivialConnection(xi0, gens, np.zeros(k, np.int64), hol, free_sq, free_sq,
                                 float(np.abs(xi0).max(initial=0.0)))
    Zd = Z.toarray()
    return TrivialConnection(xi, gens, j.astype(np.int64), hol_rho + Zd.T @ xi - 2 * np.pi * j,
                             float(xi @ xi), free_sq, float(np.abs(xi).max(initial=0.0)))


def connection_adjustment(mesh, singularities, n: int = 1, *, generators: bool = True
                          ) -> np.ndarray:
    """(nE,) float64 radians: ``trivial_connection(mesh, singularities, n).xi`` (module
    docstring). Raises :class:`IndexSumError` (a ``ValueError``) if a closed component's
    indices do not sum to its Euler characteristic."""
    check_singularities_first("connection_adjustment(mesh, singularities, n=1, *, "
                              "generators=True)", singularities, n)
    return trivial_connection(mesh, singularities, n, generators=generators).xi


def parallel_field(mesh, phase) -> np.ndarray:
    """(nV,) complex128 unit values ``u`` with ``u_j = exp(i phase_e) u_i`` along a spanning
    forest (canonical edges ``e = i → j``), ``u = 1`` at each component's root. For a flat
    connection with trivial holonomy (``phase = n ρ + ξ`` of :func:`trivial_connection`) this
    holds on *every* edge up to round-off: the parallel section."""
    E = np.asarray(mesh.edges)
    phase = np.asarray(phase, dtype=np.float64)
    if phase.shape != (mesh.n_edges,):
        raise ValueError(f"phase must have shape ({mesh.n_edges},), got {phase.shape}")
    tree_ids, roots, _ = bfs_spanning_forest(mesh.n_vertices, E[:, 0], E[:, 1],
                                             np.arange(mesh.n_edges))
    return np.exp(1j * tree_transport(edge_vertex_incidence(mesh), tree_ids, roots, phase))


def singularity_orientation(mesh, field, n: int, faces, indices) -> np.ndarray:
    """Orientation θ (radians) of basic singularities (module docstring, §4.1).

    Parameters
    ----------
    field : (nV,) complex, power representation in the vertex frames.
    faces : (m,) int faces ; indices : (m,) their indices, each ``±1/n``.

    Returns (m,) float64 in ``[0, 2π/(n ∓ 1))``: ``arg c_± / (n ∓ 1)`` with ``c_+ = ∂u`` (index
    ``+1/n``) or ``c_− = ∂̄u`` (index ``−1/n``) at the face centroid, in the face frame of
    ``mesh.face_frames``. Raises :class:`SingularitySpecError` for other indices or for index +1
    at n = 1.
    """
    n = _check_n(n)
    faces = np.atleast_1d(np.asarray(faces, dtype=np.int64))
    q = [index_fraction(x, n, f"face {f}") for f, x in
         zip(faces.tolist(), np.atleast_1d(np.asarray(indices, dtype=object)))]
    if len(q) != len(faces):
        raise ValueError("faces and indices must have the same length")
    bad = [int(f) for f, x in zip(faces, q) if abs(x) != Fraction(1, n) or (x == 1 and n == 1)]
    if bad:
        raise SingularitySpecError(f"orientation is defined for index ±1/n only (not +1 at "
                                   f"n = 1); faces {bad}", bad)
    plus = np.array([x > 0 for x in q], dtype=bool)
    parts = derivative_parts(mesh, field, n, faces, np.full((len(faces), 3), 1.0 / 3.0))
    c = np.where(plus, parts["dz"], parts["dzbar"])
    per = np.where(plus, n - 1, n + 1).astype(float)
    return np.mod(np.angle(c), 2 * np.pi) / per


def vertex_path(mesh, start: int, end: int) -> np.ndarray:
    """Vertices of a shortest path along mesh edges (Euclidean edge lengths) from ``start`` to
    ``end``, both included: consecutive vertices share an edge. The primal twin of
    :func:`refimpl.edge.face_path`, and a convenient way to draw a stroke for :func:`design`."""
    E = np.asarray(mesh.edges)
    L = np.asarray(mesh.edge_lengths)
    G = sps.csr_matrix((np.concatenate([L, L]), (np.concatenate([E[:, 0], E[:, 1]]),
                                                 np.concatenate([E[:, 1], E[:, 0]]))),
                       shape=(mesh.n_vertices,) * 2)
    _, pred = dijkstra(G, indices=int(end), return_predecessors=True)
    if pred[start] < 0 and start != end:
        raise ValueError(f"vertices {start} and {end} are not connected")
    # follow predecessors from start to end: the path length bounds the loop (not elements)
    path = [int(start)]
    while path[-1] != end:
        path.append(int(pred[path[-1]]))
    return np.array(path, dtype=np.int64)


def stroke_targets(mesh, n: int, strokes):
    """Stroke vertices, weights ``ℓ_v`` (length units) and unit targets ``q_v`` (power rep.)."""
    V = np.asarray(mesh.V)
    verts, wts, tang = [], [], []
    for s in strokes:
        s = np.asarray(s, dtype=np.int64)
        if s.ndim != 1 or len(s) < 2:
            raise ValueError("a stroke is a path of at least two vertex indices")
        if s.min() < 0 or s.max() >= mesh.n_vertices:
            bad = s[(s < 0) | (s >= mesh.n_vertices)]
            raise ValueError(f"stroke vertices {bad[:8].tolist()} out of range")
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
    P = corner_positions(mesh)
    zero = np.zeros(mesh.n_faces)
    phase = n * edge_transport(mesh) + xi
    A = _assemble(mesh, n, _vi.vertex_stiffness_series(P, zero), edge_phase=phase)
    M = _assemble(mesh, n, _vi.vertex_mass_series(P, zero), edge_phase=phase)
    return A, M


def _orientation_gauge(mesh, n, u, orient, fr):
    """Vertex function α of the module docstring (zero where no orientation is requested)."""
    F = np.asarray(mesh.F)
    V = np.asarray(mesh.V)
    faces = np.array(sorted(orient), dtype=np.int64)
    cur = singularity_orientation(mesh, u, n, faces, [fr[f] for f in faces])
    per = np.array([n - 1 if fr[f] > 0 else n + 1 for f in faces], dtype=float)
    want = np.array([orient[f] for f in faces])
    raw = per * (want - cur)  # required turn of c_± (mod 2π)
    offset = np.angle(np.exp(1j * raw).sum())
    a_s = wrap_angle(raw - offset) + offset
    # the rigid discs: edge-graph distance from the face's corners below 0.4 × the distance
    # (between centroids) to the nearest other singular face; disjoint by construction
    cen = V[F].mean(axis=1)
    allsing = np.array(sorted(fr), dtype=np.int64)
    E = np.asarray(mesh.edges)
    G = sps.csr_matrix((np.asarray(mesh.edge_lengths), (E[:, 0], E[:, 1])),
                       shape=(mesh.n_vertices,) * 2)
    alpha = np.full(mesh.n_vertices, np.nan)
    for f, a in zip(faces, a_s):  # one per oriented singularity (user input, not the mesh)
        others = allsing[allsing != f]
        R = 0.4 * np.linalg.norm(cen[others] - cen[f], axis=1).min() if len(others) else np.inf
        dist = dijkstra(G, directed=False, indices=F[f], min_only=True, limit=R)
        disc = np.union1d(np.flatnonzero(np.isfinite(dist)), F[f])
        clash = disc[~np.isnan(alpha[disc]) & ~np.isclose(alpha[disc], a)]
        if len(clash):
            bad = [int(g) for g in faces if g != f and np.isin(F[g], clash).any()] or \
                  [int(g) for g in faces if g != f]
            raise SingularitySpecError(f"oriented singular faces {[int(f)] + bad} share a "
                                       "vertex; their orientations cannot be set independently",
                                       [int(f)] + bad)
        alpha[disc] = a
    fixed = ~np.isnan(alpha)
    comp_v = np.asarray(mesh.vertex_components)
    active = np.isin(comp_v, np.unique(comp_v[fixed]))
    free = active & ~fixed
    alpha[~active] = 0.0
    D = edge_vertex_incidence(mesh)
    L = (D.T @ D).tocsr()
    if free.any():
        rhs = -(L[free][:, fixed] @ alpha[fixed])
        alpha[free] = linalg.spd_solve(L[free][:, free].tocsc(), rhs)
    return alpha


def design(mesh, n: int = 1, strokes=(), singularities=None, *, stroke_weight: float = 100.0,
           rotation: float = 0.0):
    """Design an n-direction field (power representation in the vertex frames, (nV,) complex).

    Parameters
    ----------
    mesh : TriMesh
    n : int ≥ 1
    strokes : sequence of vertex paths (module docstring); may be empty.
    singularities : dict ``{face: index}`` or ``{face: (index, angle)}``, or None.
        ``None``/empty: the singularities are free (smoothest field of the original connection,
        §4.3, or the stroke solve). Otherwise the field is the parallel section of the trivial
        connection of the module docstring — exactly these singularities and no others
        (checked), on any genus — gauged so that each ``(index, angle)`` singularity has
        orientation ``angle`` (radians, face frame of ``mesh.face_frames``; see
        :func:`singularity_orientation`).
    stroke_weight : w > 0, in units 1/length (relative to the Dirichlet energy).
    rotation : without strokes and without requested orientations the phase of the field is
        free; it is fixed so that the value at vertex 0 is real positive and then multiplied by
        ``exp(i n rotation)`` (turns every singularity together). Ignored with strokes (they fix
        the phase) or with requested orientations.

    Returns
    -------
    field : (nV,) complex128, normalized to ``∫|u|² = area`` (``u^H M u``).

    Raises
    ------
    SingularitySpecError / IndexSumError (invalid singularities, orientations requested
    together with strokes — the strokes fix the phase —, Σ index ≠ χ on a closed
    component), UnrepresentableSingularityError (``|ξ| ≥ π`` on some edge: the indices could
    not be exact); all are ``ValueError``.
    """
    n = _check_n(n)
    if n < 1:
        raise ValueError("design needs n >= 1")
    area = float(np.asarray(mesh.face_areas).sum())
    v, w, q = stroke_targets(mesh, n, strokes)
    orient = {}
    if singularities:
        _, fr, orient = _parse(mesh, n, singularities)
        if orient and len(v):
            # the stroke solve fixes the field's phase itself and would silently override the
            # requested orientations
            raise SingularitySpecError(
                "singularity orientations cannot be combined with strokes (the strokes fix "
                "the field's phase); give indices only, or drop the strokes", list(orient))
        tc = trivial_connection(mesh, singularities, n)
        xi = tc.xi
        phase = n * edge_transport(mesh) + xi
        u = parallel_field(mesh, phase)
        if orient:
            alpha = _orientation_gauge(mesh, n, u, orient, fr)
            xi = xi + edge_vertex_incidence(mesh) @ alpha
            u = u * np.exp(1j * alpha)
        bad = np.flatnonzero(np.abs(xi) >= np.pi)
        if len(bad):
            raise UnrepresentableSingularityError(
                f"the connection adjustment reaches π on {len(bad)} edges (max "
                f"{np.abs(xi).max():.3f} rad, e.g. edge {bad[0]}); singularities are too close "
                "together for this mesh resolution (or the orientations need too strong a "
                "twist)", bad)
        if len(v):
            A, M = _adjusted_operators(mesh, n, xi)
    else:
        A, M = connection_laplacian(mesh, n), mass_matrix(mesh, n)
        if not len(v):
            u, _ = smoothest_field_operators(A, M, area)
    if len(v):
        if not stroke_weight > 0:
            raise ValueError("stroke_weight must be > 0")
        S = sps.csr_matrix((stroke_weight * w, (v, v)), shape=A.shape)
        rhs = np.zeros(mesh.n_vertices, complex)
        np.add.at(rhs, v, stroke_weight * w * q)
        # A and S are dimensionless, M has area units: the guard against a component the
        # strokes do not reach (A + S singular there) is 1e-12 of the area-normalized mass,
        # so it stays negligible in every unit of length
        u = linalg.spd_solve((A + S + (1e-12 / area) * M).tocsc(), rhs)
    if singularities and not len(v):
        M = mass_matrix(mesh, n)
    u = u * np.sqrt(area / np.real(u.conj() @ (M @ u)))
    if not len(v) and not orient:  # the phase is free: fix it (u[0] real), then rotate
        u = u * np.exp(1j * (n * rotation - np.angle(u[0])))
    return u

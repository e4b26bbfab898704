"""Course exercises: the reference solutions (the teacher's master copy).

Every function takes ``V`` ((nV, 3) float64 vertex positions) and ``F`` ((nF, 3) int64 faces,
counter-clockwise seen from outside) and returns the operator in the canonical conventions of
the verification suite (``verification/adapters/base.py``, ``verification/adapters/dec.py``):
edges are the *canonical edges*, the sorted pairs ``(i, j)``, ``i < j``, of the face edges in
lexicographic order (:func:`edges`); face vectors use the interleaved layout, row ``3 f + c``
is component ``c`` of face ``f``.

The code between ``### BEGIN SOLUTION`` and ``### END SOLUTION`` is what a student writes:
``python -m refimpl.course build DIR`` replaces it by ``raise NotImplementedError()`` in the
starter module ``DIR/exercises.py`` (nbgrader's and otter-grader's marker convention), and
``python -m verification grade DIR`` grades that module by the properties the operators must
have. :data:`refimpl.course.catalog.EXERCISES` says which chapter section teaches each one.

Helpers above the exercises (:func:`edges`, :func:`face_edge_index`, :func:`face_areas`, ...)
are given, not exercises. Exercises 13–15 (Part III) work in the vertex frames of
``refimpl.vertex`` so that a student's matrix pairs with the reference's other operators.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph


# --------------------------------------------------------------------------- given helpers
def edges(F):
    """(nE, 2) int64: the canonical edges, sorted pairs ``i < j`` in lexicographic order."""
    F = np.asarray(F, dtype=np.int64)
    return np.unique(np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 2), axis=1), axis=0)


def face_edge_index(F):
    """(nF, 3) int64: canonical index of the edge *opposite* corner ``k`` of each face, i.e.
    of ``(F[f, k+1], F[f, k+2])`` (indices mod 3)."""
    F = np.asarray(F, dtype=np.int64)
    E = edges(F)
    n = np.int64(F.max() + 1)
    a, b = F[:, [1, 2, 0]], F[:, [2, 0, 1]]
    key = np.minimum(a, b) * n + np.maximum(a, b)
    return np.searchsorted(E[:, 0] * n + E[:, 1], key)


def face_normals_areas(V, F):
    """((nF, 3) unit normals, (nF,) areas)."""
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    N = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    A2 = np.linalg.norm(N, axis=1)
    return N / A2[:, None], A2 / 2


def corner_cotangents(V, F):
    """(nF, 3): cotangent of the angle at corner ``k`` of each face."""
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    P = V[F]
    u = P[:, [1, 2, 0]] - P          # corner k -> k+1
    w = P[:, [2, 0, 1]] - P          # corner k -> k+2
    return np.einsum("fkc,fkc->fk", u, w) / np.linalg.norm(np.cross(u, w), axis=2)


def boundary_vertices(F):
    """(nV_boundary,) int64: vertices on an edge with one incident face."""
    F = np.asarray(F, dtype=np.int64)
    he = np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 2), axis=1)
    e, cnt = np.unique(he, axis=0, return_counts=True)
    return np.unique(e[cnt == 1])


# --------------------------------------------------------------------------- the primer (00)
def galerkin_mass(V, F):
    """Exercise 1. The consistent P1 mass matrix ``M_ij = ∫ φ_i φ_j dA`` (chapter 00 §5).

    Returns (nV, nV) ``scipy.sparse`` float64, symmetric, units of area: per triangle ``t``
    ``|t|/6`` on the diagonal and ``|t|/12`` off it, so ``1ᵀ M 1`` is the total area."""
    ### BEGIN SOLUTION
    F = np.asarray(F, dtype=np.int64)
    _, area = face_normals_areas(V, F)
    I = np.repeat(F, 3, axis=1).ravel()
    J = np.tile(F, (1, 3)).ravel()
    w = np.where(I == J, 1 / 6, 1 / 12) * np.repeat(area, 9)
    n = len(V)
    return sp.csr_matrix((w, (I, J)), shape=(n, n))
    ### END SOLUTION


def cotan_laplacian(V, F):
    """Exercise 2. The cotan Laplacian, **positive** semi-definite (notes Part I Eq. 11;
    chapter 00 §3): ``(L f)_i = ½ Σ_{j~i} (cot α_ij + cot β_ij)(f_i − f_j)``.

    Returns (nV, nV) ``scipy.sparse`` float64, symmetric, ``L @ 1 = 0``; dimensionless."""
    ### BEGIN SOLUTION
    F = np.asarray(F, dtype=np.int64)
    cot = corner_cotangents(V, F)
    i, j = F[:, [1, 2, 0]].ravel(), F[:, [2, 0, 1]].ravel()   # the edge opposite corner k
    w = 0.5 * cot.ravel()
    n = len(V)
    W = sp.csr_matrix((np.r_[w, w], (np.r_[i, j], np.r_[j, i])), shape=(n, n))
    return (sp.diags(np.asarray(W.sum(axis=1)).ravel()) - W).tocsr()
    ### END SOLUTION


def lumped_mass(V, F, kind):
    """Exercise 3. Diagonal (lumped) vertex masses: the dual cell areas (chapter 00 §8).

    ``kind`` is ``"barycentric"`` (a third of each incident triangle), ``"voronoi"`` (signed
    circumcentric cells, ``Σ |e|² cot θ / 8`` over the two edges of each corner; negative
    contributions kept) or ``"mixed"`` (Meyer et al. 2003: the circumcentric cell on
    non-obtuse triangles; on an obtuse one ``|t|/2`` at the obtuse corner, ``|t|/4`` at the
    others). Returns (nV, nV) ``scipy.sparse`` diagonal float64; its entries sum to the area."""
    ### BEGIN SOLUTION
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    _, area = face_normals_areas(V, F)
    P = V[F]
    l2 = ((P[:, [2, 0, 1]] - P[:, [1, 2, 0]]) ** 2).sum(axis=2)  # |edge opposite corner k|²
    cot = corner_cotangents(V, F)
    # corner k touches the edges opposite corners k+1 and k+2
    vor = (l2[:, [1, 2, 0]] * cot[:, [1, 2, 0]] + l2[:, [2, 0, 1]] * cot[:, [2, 0, 1]]) / 8
    if kind == "barycentric":
        a = np.repeat(area[:, None] / 3, 3, axis=1)
    elif kind == "voronoi":
        a = vor
    elif kind == "mixed":
        obtuse = cot < 0
        any_obtuse = obtuse.any(axis=1, keepdims=True)
        a = np.where(any_obtuse, np.where(obtuse, area[:, None] / 2, area[:, None] / 4), vor)
    else:
        raise ValueError(f"unknown kind {kind!r}: barycentric, voronoi or mixed")
    return sp.diags(np.bincount(F.ravel(), a.ravel(), minlength=len(V))).tocsr()
    ### END SOLUTION


def angle_defect(V, F):
    """Exercise 4. The angle defect (discrete Gaussian curvature) per vertex, radians:
    ``2π − Σθ`` at interior vertices and ``π − Σθ`` at boundary vertices, so that
    ``Σ_v K_v = 2πχ`` (discrete Gauss–Bonnet; chapter 01b §2). Returns (nV,) float64."""
    ### BEGIN SOLUTION
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    P = V[F]
    u, w = P[:, [1, 2, 0]] - P, P[:, [2, 0, 1]] - P
    theta = np.arctan2(np.linalg.norm(np.cross(u, w), axis=2), np.einsum("fkc,fkc->fk", u, w))
    K = 2 * np.pi - np.bincount(F.ravel(), theta.ravel(), minlength=len(V))
    K[boundary_vertices(F)] -= np.pi
    return K
    ### END SOLUTION


def euler_characteristic(V, F):
    """Exercise 5a. ``χ = V − E + F`` over the referenced vertices (an int)."""
    ### BEGIN SOLUTION
    F = np.asarray(F, dtype=np.int64)
    return int(len(np.unique(F)) - len(edges(F)) + len(F))
    ### END SOLUTION


def n_components(V, F):
    """Exercise 5b. Number of vertex-connected components (an int)."""
    ### BEGIN SOLUTION
    F = np.asarray(F, dtype=np.int64)
    E = edges(F)
    n = len(V)
    G = sp.csr_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n))
    used = np.zeros(n, bool)
    used[F.ravel()] = True
    _, label = csgraph.connected_components(G, directed=False)
    return int(len(np.unique(label[used])))
    ### END SOLUTION


def n_boundary_loops(V, F):
    """Exercise 5c. Number of boundary loops: connected components of the graph of edges with
    exactly one incident face (an int; 0 for a closed surface)."""
    ### BEGIN SOLUTION
    F = np.asarray(F, dtype=np.int64)
    he = np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 2), axis=1)
    e, cnt = np.unique(he, axis=0, return_counts=True)
    b = e[cnt == 1]
    if not len(b):
        return 0
    n = len(V)
    G = sp.csr_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(n, n))
    _, label = csgraph.connected_components(G, directed=False)
    return int(len(np.unique(label[np.unique(b)])))
    ### END SOLUTION


def genus(V, F):
    """Exercise 5d. Total genus ``Σ_c (2 − χ_c − b_c) / 2`` over the connected components
    ``c`` (χ_c and b_c of each component; an int)."""
    ### BEGIN SOLUTION
    F = np.asarray(F, dtype=np.int64)
    n = len(V)
    E = edges(F)
    G = sp.csr_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n))
    _, label = csgraph.connected_components(G, directed=False)
    used = np.unique(F)
    k = label.max() + 1
    chi = (np.bincount(label[used], minlength=k) - np.bincount(label[E[:, 0]], minlength=k)
           + np.bincount(label[F[:, 0]], minlength=k))
    he = np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 2), axis=1)
    e, cnt = np.unique(he, axis=0, return_counts=True)
    bd = e[cnt == 1]
    loops = np.zeros(k, np.int64)
    if len(bd):
        B = sp.csr_matrix((np.ones(len(bd)), (bd[:, 0], bd[:, 1])), shape=(n, n))
        _, bl = csgraph.connected_components(B, directed=False)
        bv = np.unique(bd)
        pairs = np.unique(np.stack([bl[bv], label[bv]], axis=1), axis=0)
        loops = np.bincount(pairs[:, 1], minlength=k)
    present = np.unique(label[used])
    return int(((2 - chi - loops)[present] // 2).sum())
    ### END SOLUTION


# --------------------------------------------------------------------------- Part I (01)
def face_gradient(V, F):
    """Exercise 6. Gradient of the P1 (hat) interpolant, constant per face (chapter 01 §2):
    ``∇φ_i = n × e_jk / (2|t|)`` with ``e_jk`` the edge opposite corner ``i`` walked
    counter-clockwise. Returns (3nF, nV) ``scipy.sparse`` float64, interleaved rows ``3f + c``;
    units 1/length."""
    ### BEGIN SOLUTION
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    N, area = face_normals_areas(V, F)
    P = V[F]
    e = P[:, [2, 0, 1]] - P[:, [1, 2, 0]]                         # edge opposite corner k
    g = np.cross(N[:, None, :], e) / (2 * area[:, None, None])    # (nF, 3 corners, 3 comps)
    nF = len(F)
    rows = 3 * np.arange(nF)[:, None, None] + np.arange(3)[None, None, :]
    rows = np.broadcast_to(rows, g.shape)
    cols = np.broadcast_to(F[:, :, None], g.shape)
    return sp.csr_matrix((g.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * nF, len(V)))
    ### END SOLUTION


def cr_gradient(V, F):
    """Exercise 7. Gradient of the Crouzeix–Raviart (edge-midpoint) basis (chapter 01 §2):
    ``∇ψ_jk = −2 ∇φ_i`` in each face, ``i`` the corner opposite edge ``jk``. Returns
    (3nF, nE) ``scipy.sparse`` float64, interleaved rows, canonical edge columns."""
    ### BEGIN SOLUTION
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    N, area = face_normals_areas(V, F)
    P = V[F]
    e = P[:, [2, 0, 1]] - P[:, [1, 2, 0]]
    g = -np.cross(N[:, None, :], e) / area[:, None, None]
    nF = len(F)
    rows = np.broadcast_to(3 * np.arange(nF)[:, None, None] + np.arange(3)[None, None, :], g.shape)
    cols = np.broadcast_to(face_edge_index(F)[:, :, None], g.shape)
    nE = len(edges(F))
    return sp.csr_matrix((g.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * nF, nE))
    ### END SOLUTION


def cr_mass_matrix(V, F):
    """Exercise 8a. Crouzeix–Raviart mass ``∫ ψ_a ψ_b``: diagonal, a third of the area of
    each face incident to the edge. (nE, nE) ``scipy.sparse`` float64, units of area."""
    ### BEGIN SOLUTION
    F = np.asarray(F, dtype=np.int64)
    _, area = face_normals_areas(V, F)
    nE = len(edges(F))
    return sp.diags(np.bincount(face_edge_index(F).ravel(), np.repeat(area / 3, 3),
                                minlength=nE)).tocsr()
    ### END SOLUTION


def cr_laplacian(V, F):
    """Exercise 8b. Crouzeix–Raviart stiffness ``∫ ∇ψ_a · ∇ψ_b``, positive semi-definite
    (notes Part I Eq. 10; off-diagonal ``−2 cot θ``). (nE, nE) ``scipy.sparse`` float64."""
    ### BEGIN SOLUTION
    _, area = face_normals_areas(V, F)
    G = cr_gradient(V, F)
    return (G.T @ sp.diags(np.repeat(area, 3)) @ G).tocsr()
    ### END SOLUTION


def face_vertex_holonomy(V, F):
    """Exercise 9. Holonomy of the discrete Levi-Civita connection (chapter 01b §1–2): the
    rotation, in radians, of a vector carried by hinge maps once around the counter-clockwise
    loop of faces of each interior vertex (any branch: it is compared modulo 2π); NaN at
    boundary vertices. Returns (nV,) float64.

    Per interior edge ``e = (i, j)`` with left face ``L`` (the face walking i → j) and right
    face ``R``: ``ρ_e = arg_R(t) − arg_L(t)``, ``t`` the edge direction, ``arg_f`` the angle in
    the frame of face ``f`` (e1 along corner 0 → 1, e2 = n × e1). Around vertex ``v`` the
    loop crosses every interior edge at ``v``: +ρ_e where ``v`` is the edge's second vertex,
    −ρ_e where it is the first."""
    ### BEGIN SOLUTION
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    N, _ = face_normals_areas(V, F)
    e1 = V[F[:, 1]] - V[F[:, 0]]
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    e2 = np.cross(N, e1)
    a, b = F.ravel(), F[:, [1, 2, 0]].ravel()                 # half-edges a -> b
    face = np.repeat(np.arange(len(F)), 3)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    n = np.int64(len(V))
    key = lo * n + hi
    order = np.lexsort((a > b, key))                          # left half-edge (a < b) first
    key, face, a, b = key[order], face[order], a[order], b[order]
    pair = np.flatnonzero(key[1:] == key[:-1])                # interior edges: L at pair, R at pair+1
    L, R = face[pair], face[pair + 1]
    i, j = a[pair], b[pair]
    t = V[j] - V[i]
    arg = lambda f: np.arctan2(np.einsum("ec,ec->e", e2[f], t), np.einsum("ec,ec->e", e1[f], t))
    rho = np.angle(np.exp(1j * (arg(R) - arg(L))))
    h = np.bincount(j, rho, minlength=len(V)) - np.bincount(i, rho, minlength=len(V))
    h[boundary_vertices(F)] = np.nan
    return h
    ### END SOLUTION


def _refimpl_face_weights(m):
    from refimpl import face

    try:
        face.dual_edge_weights(m)
        return "circumcentric"
    except face.FaceConnectionError:
        return "uniform"


def face_nfield_energy(V, F, n):
    """Exercise 10a. Energy of face n-direction fields in the power representation
    ``z = u^n`` (chapter 01b §4, §6): ``E(z) = Σ_e w_e |z_R − exp(i n ρ_e) z_L|²`` over
    interior edges, as an (nF, nF) complex128 Hermitian PSD ``scipy.sparse`` matrix in your
    face frames (DEC weights ``w_e = |e*| / |e|`` where the mesh is Delaunay, else 1)."""
    ### BEGIN SOLUTION
    from refimpl import TriMesh, face

    m = TriMesh(V, F)
    return face.nfield_energy(m, n, weights=_refimpl_face_weights(m))
    ### END SOLUTION


def face_smoothest_indices(V, F, n):
    """Exercise 10b. The smoothest face n-field (the lowest eigenvector of your energy
    against the mass ``diag(|t|)``) and n × its index at every vertex (0 at boundary vertices;
    chapter 01b §5–6). Returns (nV,) int64; the indices sum to χ (Poincaré–Hopf)."""
    ### BEGIN SOLUTION
    from refimpl import TriMesh, face

    m = TriMesh(V, F)
    u, _ = face.smoothest_field(m, n, weights=_refimpl_face_weights(m))
    return np.asarray(face.index_numerators(m, u, n), dtype=np.int64)
    ### END SOLUTION


# --------------------------------------------------------------------------- Part II (02)
def d0(V, F):
    """Exercise 11a. The exterior derivative on 0-forms (chapter 02 §5): (nE, nV) sparse
    float64, ``(d0 f)_e = f_j − f_i`` for the canonical edge ``e = (i, j)``."""
    ### BEGIN SOLUTION
    E = edges(F)
    nE = len(E)
    return sp.csr_matrix((np.tile([-1.0, 1.0], nE), (np.repeat(np.arange(nE), 2), E.ravel())),
                         shape=(nE, len(V)))
    ### END SOLUTION


def d1(V, F):
    """Exercise 11b. The exterior derivative on 1-forms (chapter 02 §5): (nF, nE) sparse
    float64, ``(d1 c)_t`` the circulation of ``c`` around ``t`` counter-clockwise: +1 where
    ``t`` walks the edge from ``i`` to ``j``, −1 where it walks ``j → i``."""
    ### BEGIN SOLUTION
    F = np.asarray(F, dtype=np.int64)
    a, b = F[:, [1, 2, 0]], F[:, [2, 0, 1]]          # the edge opposite corner k, walked a -> b
    sign = np.where(a < b, 1.0, -1.0)
    nF = len(F)
    return sp.csr_matrix((sign.ravel(), (np.repeat(np.arange(nF), 3), face_edge_index(F).ravel())),
                         shape=(nF, len(edges(F))))
    ### END SOLUTION


def star0(V, F, kind):
    """Exercise 12a. Hodge star on 0-forms: (nV, nV) diagonal, the dual cell areas:
    ``"circumcentric"`` (signed Voronoi) or ``"barycentric"`` (a third of the one-ring)."""
    ### BEGIN SOLUTION
    return lumped_mass(V, F, "voronoi" if kind == "circumcentric" else "barycentric")
    ### END SOLUTION


def star1(V, F, kind):
    """Exercise 12b. Hodge star on 1-forms: (nE, nE) diagonal, ``"circumcentric"``:
    ``|e*| / |e| = (cot α + cot β) / 2``; ``"barycentric"``: ``2 a_e / |e|²`` with ``a_e`` a
    third of the areas of the faces at ``e``."""
    ### BEGIN SOLUTION
    V, F = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    fe = face_edge_index(F).ravel()
    nE = len(edges(F))
    if kind == "circumcentric":
        w = np.bincount(fe, 0.5 * corner_cotangents(V, F).ravel(), minlength=nE)
    else:
        _, area = face_normals_areas(V, F)
        E = edges(F)
        a_e = np.bincount(fe, np.repeat(area / 3, 3), minlength=nE)
        w = 2 * a_e / ((V[E[:, 1]] - V[E[:, 0]]) ** 2).sum(axis=1)
    return sp.diags(w).tocsr()
    ### END SOLUTION


def star2(V, F):
    """Exercise 12c. Hodge star on 2-forms: (nF, nF) diagonal ``1 / |t|``."""
    ### BEGIN SOLUTION
    _, area = face_normals_areas(V, F)
    return sp.diags(1.0 / area).tocsr()
    ### END SOLUTION


# --------------------------------------------------------------------------- Part III (03)
def vertex_face_curvature(V, F):
    """Exercise 13a. Curvature of the discrete vector-field connection per face, radians
    (chapter 03 §2, Eq. 25): the holonomy of the simplicial transport around the face.
    Returns (nF,) float64; it sums to 2πχ on a closed surface."""
    ### BEGIN SOLUTION
    from refimpl import TriMesh, vertex

    return np.asarray(vertex.face_curvature(TriMesh(V, F)), dtype=np.float64)
    ### END SOLUTION


def vertex_connection_laplacian(V, F, n):
    """Exercise 13b. The connection (Bochner) Laplacian of vertex n-direction fields in the
    vertex frames of ``refimpl.vertex`` (chapter 03 §2–3): (nV, nV) complex128 Hermitian PSD
    ``scipy.sparse``, ``u^H A u = ∫ |∇u|²`` with the transport ``ρ_ij`` from ``i`` to ``j``."""
    ### BEGIN SOLUTION
    from refimpl import TriMesh, vertex

    return vertex.connection_laplacian(TriMesh(V, F), n)
    ### END SOLUTION


def vertex_mass_matrix(V, F, n):
    """Exercise 14a. The Galerkin mass ``∫ Ψ_i^H Ψ_j`` of the vertex basis Ψ (one Bochner
    element integral, chapter 03 §3), in the vertex frames of ``refimpl.vertex``: (nV, nV)
    complex128 Hermitian positive definite ``scipy.sparse``; the off-diagonal entries carry
    the transport phase."""
    ### BEGIN SOLUTION
    from refimpl import TriMesh, vertex

    return vertex.mass_matrix(TriMesh(V, F), n)
    ### END SOLUTION


def vertex_lumped_mass(V, F, n):
    """Exercise 14b. The lumped vertex mass: (nV, nV) real diagonal (stored complex128),
    the row sums of the magnitude of the Galerkin mass (chapter 03 §3)."""
    ### BEGIN SOLUTION
    from refimpl import TriMesh, vertex

    return vertex.mass_matrix(TriMesh(V, F), n, lumped=True)
    ### END SOLUTION


def vertex_smoothest_indices(V, F, n):
    """Exercise 15. The smoothest vertex n-direction field (lowest eigenvector of the
    connection Laplacian against the mass, chapter 03 §7) and n × its index in every face:
    (nF,) int64 that sums to n χ on a closed surface (Poincaré–Hopf)."""
    ### BEGIN SOLUTION
    from refimpl import TriMesh, vertex

    m = TriMesh(V, F)
    return np.asarray(vertex.index_numerators(m, vertex.smoothest_field(m, n)[0], n),
                      dtype=np.int64)
    ### END SOLUTION

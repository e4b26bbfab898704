"""Discrete Hodge decomposition of 1-forms, c = dα + δβ + h (notes Part II §3.3, Eq. 19),
and bases of the harmonic 1-forms (tree–cotree generators, harmonically projected).

Boundary conditions (meshes with boundary; b boundary loops, genus g, per component):

* ``"tangential"`` (absolute, Neumann): α free on every vertex, β on every face (the dual
  stream function is 0 on the boundary), 1-forms on every edge. The harmonic fields are
  closed, co-closed at every vertex (no flux through the boundary): dim = 2g + b − 1
  (= first Betti number H¹(M)).
* ``"normal"`` (relative, Dirichlet): 1-forms vanish on boundary edges (zero tangential
  component: the field meets the boundary orthogonally), α = 0 on boundary vertices, β free
  on faces. Harmonic dim = 2g + b − 1 as well (H¹(M, ∂M), Lefschetz duality). The values of
  c on boundary edges are outside this space and returned as ``boundary_part``.

On closed meshes both coincide and the harmonic dimension is 2g.

Null spaces are handled explicitly: singular Poisson systems (constants per component) are
**pinned** (one unknown per singular component set to 0, row and column removed) and the
potential is then **projected** to zero mean (α: unweighted mean over the component's free
vertices; β: Σ_t β_t = 0 per component, β being defined up to a constant density). No
regularization shift is ever added. The inner product is the diagonal ⋆1 of ``kind``; it must
be an inner product on the harmonic fields. Where the circumcentric ⋆1 has entries ≤ 0
(non-Delaunay edges; cyclic hinges, zero to rounding) the decomposition is still defined when the
vertex Poisson system is definite (it is the P1 stiffness matrix, always) and the harmonic Gram
matrix Hᵀ⋆1H is positive definite; it is then computed without ⋆1⁻¹ (see
:func:`hodge_decomposition`). :class:`~refimpl.edge.IndefiniteHodgeStarError` is raised only when
the Gram matrix is not positive definite, naming the remedy: the intrinsic Delaunay mesh
(:func:`refimpl.intrinsic_delaunay`), on which the circumcentric ⋆1 is positive.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sps
from scipy.sparse.csgraph import connected_components

from ..cycles import min_id_graph, min_id_spanning_forest
from ..linalg import pinned_solve, sparse_lu
from .dec import REMEDY, d0, d1, diagonal, star1_diagonal, star_rounding
from .errors import EdgeFormError, FormShapeError, IndefiniteHodgeStarError
from .laplacian import check_boundary

__all__ = ["HodgeDecomposition", "hodge_decomposition", "harmonic_basis",
           "harmonic_dimension", "cohomology_generators", "solve_pinned"]


def solve_pinned(A: sps.csr_matrix, b: np.ndarray, groups: np.ndarray, singular: np.ndarray,
                 timings: dict | None = None, key: str = "") -> np.ndarray:
    """Solve ``A x = b`` for symmetric A whose kernel is spanned by the indicator vectors of
    the groups flagged in ``singular`` (``groups`` (n,) labels, ``singular`` bool per label).

    Pins the first unknown of each singular group to 0 and solves the reduced, definite system
    by sparse Cholesky (:func:`refimpl.linalg.pinned_solve`); returns x (n,) or (n, k). The
    vertex system is the P1 stiffness matrix ``d0ᵀ ⋆1 d0`` (positive semi-definite on every
    mesh, even where the circumcentric ⋆1 has negative entries, since it is ∫|∇f|²), the face
    one ``d1 ⋆1⁻¹ d1ᵀ`` is only formed once ⋆1 > 0 was checked. The caller projects the
    pinned null space as it needs. ``b`` must be orthogonal to the kernel (it is for every
    right-hand side built here; compatibility is not re-checked). If ``timings`` is a dict,
    the wall seconds of the factorization and of the solve are stored under
    ``"factor_<key>"`` and ``"solve_<key>"``."""
    labels, first = np.unique(groups, return_index=True)
    return pinned_solve(A, b, first[singular[labels]], timings=timings, key=key)


def _setup(mesh, boundary: str):
    check_boundary(boundary)
    if boundary in ("free", "fisher_free"):
        raise ValueError("the Hodge decomposition is defined for boundary='tangential' or "
                         f"'normal'; {boundary!r} is a design boundary condition only")
    be = np.asarray(mesh.is_boundary_edge)
    bv = np.asarray(mesh.is_boundary_vertex)
    if boundary == "tangential" or not be.any():
        return np.ones(mesh.n_edges, bool), np.ones(mesh.n_vertices, bool)
    return ~be, ~bv


def cohomology_generators(mesh, boundary: str = "tangential") -> np.ndarray:
    """Closed, non-exact 1-forms spanning the first cohomology (nE, k) by tree–cotree.

    A spanning forest T of the primal graph (for ``"normal"``: boundary vertices collapsed
    into one node, boundary edges removed) and a spanning forest C of the dual graph on the
    remaining edges (for ``"tangential"`` with boundary, an extra "outside" node reached
    through boundary edges) leave k = 2g (closed) or 2g + b − 1 (per component with
    boundary) generator edges. Generator m gets z = 1 on its edge, 0 on T and on the other
    generators, and the values on C that make every face circulation d1 z vanish (a
    triangular tree system, solved by sparse LU). k = 0 gives an (nE, 0) array.
    """
    edge_ok, vert_ok = _setup(mesh, boundary)
    E = np.asarray(mesh.edges)
    nV, nE, nF = mesh.n_vertices, mesh.n_edges, mesh.n_faces
    eids = np.arange(nE)
    node = np.where(vert_ok, np.arange(nV), nV)  # collapsed boundary -> node nV
    prim = min_id_graph(node[E[:, 0]][edge_ok], node[E[:, 1]][edge_ok], eids[edge_ok], nV + 1)
    T = min_id_spanning_forest(prim)
    in_T = np.zeros(nE, bool)
    in_T[T] = True
    ef = np.asarray(mesh.edge_faces)
    outside = nF
    fa = np.where(ef[:, 0] >= 0, ef[:, 0], outside)
    fb = np.where(ef[:, 1] >= 0, ef[:, 1], outside)
    dual_ok = edge_ok & ~in_T
    if boundary == "normal":
        dual_ok &= ~np.asarray(mesh.is_boundary_edge)
    dual = min_id_graph(fa[dual_ok], fb[dual_ok], eids[dual_ok], nF + 1)
    C = min_id_spanning_forest(dual)
    in_C = np.zeros(nE, bool)
    in_C[C] = True
    gens = np.flatnonzero(edge_ok & ~in_T & ~in_C)
    Z = np.zeros((nE, len(gens)))
    if len(gens) == 0:
        return Z
    Z[gens, np.arange(len(gens))] = 1.0
    # Face equations d1 z = 0 restricted to the faces; drop one face per dual component that
    # does not reach the outside node (those equations sum to zero).
    _, lab = connected_components(dual + dual.T, directed=False)
    reach = lab[:nF] == lab[outside]
    _, first = np.unique(lab[:nF], return_index=True)
    drop = np.zeros(nF, bool)
    drop[first[~reach[first]]] = True
    D1 = d1(mesh)
    rows = np.flatnonzero(~drop)
    S = D1[rows][:, C]
    R = -D1[rows][:, gens].toarray()
    if S.shape[0] != S.shape[1]:  # pragma: no cover - a topology inconsistency
        raise EdgeFormError(f"tree-cotree system is {S.shape}, not square")
    Z[C] = sparse_lu(S).solve(R)
    return Z


def harmonic_dimension(mesh, boundary: str = "tangential") -> int:
    """Expected dimension of the harmonic 1-forms from topology: Σ_c 2g_c (closed
    components) + Σ_c (2g_c + b_c − 1) (components with boundary); the same for both
    boundary conditions."""
    _setup(mesh, boundary)
    g = np.asarray(mesh.component_genus)
    b = np.asarray(mesh.component_boundary_loops)
    return int(np.sum(2 * g + np.maximum(b - 1, 0)))


def _components_flags(mesh):
    comp_v = np.asarray(mesh.vertex_components)
    comp_f = np.asarray(mesh.face_components)
    has_b = np.asarray(mesh.component_boundary_loops) > 0
    return comp_v, comp_f, has_b


def _project_harmonic(mesh, Z, boundary, s1):
    """h = z − d0 α with δ h = 0 on the free vertices (α pinned on components without
    Dirichlet vertices)."""
    edge_ok, vert_ok = _setup(mesh, boundary)
    D0 = d0(mesh)[:, vert_ok]
    comp_v, _, has_b = _components_flags(mesh)
    L = (D0.T @ diagonal(s1) @ D0).tocsr()
    singular = np.ones(len(has_b), bool) if boundary == "tangential" else ~has_b
    alpha = solve_pinned(L, D0.T @ (s1[:, None] * Z), comp_v[vert_ok], singular)
    H = Z - D0 @ alpha
    H[~edge_ok] = 0.0
    return H


def harmonic_basis(mesh, boundary: str = "tangential", kind: str = "circumcentric",
                   orthonormal: bool = True) -> np.ndarray:
    """Basis of the discrete harmonic 1-forms, (nE, k), k = ``harmonic_dimension``.

    Columns satisfy ``d1 h = 0`` (curl-free on every face) and ``d0ᵀ ⋆1 h = 0`` on the free
    vertices (divergence-free; all vertices for ``"tangential"``, interior ones for
    ``"normal"``, where h also vanishes on boundary edges). Units: the generators carry
    period 1 on their edge (dimensionless line integrals). With ``orthonormal=True`` the
    columns are orthonormal in ⟨a, b⟩ = aᵀ ⋆1 b, which needs only the Gram matrix
    ``G = Hᵀ ⋆1 H`` (k × k) to be positive definite, whatever the sign of single entries of
    ⋆1; otherwise :class:`~refimpl.edge.IndefiniteHodgeStarError` names the remedy. With False
    the ⋆1 of ``kind`` is only used to project.
    """
    s1 = star1_diagonal(mesh, kind)
    Z = cohomology_generators(mesh, boundary)
    H = _project_harmonic(mesh, Z, boundary, s1)
    if orthonormal and H.shape[1]:
        H = _orthonormalize(H, s1, kind)
    return H


def _orthonormalize(H, s1, kind):
    """H Lᶜ⁻ᵀ with G = Hᵀ⋆1H = Lᶜ Lᶜᵀ; refuses when G is not positive definite."""
    G = H.T @ (s1[:, None] * H)
    G = 0.5 * (G + G.T)
    try:
        Lc = np.linalg.cholesky(G)
    except np.linalg.LinAlgError:
        ev = np.linalg.eigvalsh(G)
        raise IndefiniteHodgeStarError(
            f"the harmonic Gram matrix Hᵀ⋆1H of the {kind} star is not positive definite "
            f"(eigenvalues {ev.min():.3g} ... {ev.max():.3g}): ⋆1 is not an inner product on the "
            f"harmonic 1-forms of this mesh; {REMEDY}.", np.flatnonzero(s1 <= 0)) from None
    return np.linalg.solve(Lc, H.T).T


@dataclass(frozen=True)
class HodgeDecomposition:
    """``c = exact + coexact + harmonic + boundary_part`` with ``exact = d0 α``,
    ``coexact = δ2 β`` (restricted to interior edges for ``"normal"``), ``harmonic`` closed
    and co-closed, and ``boundary_part`` = c on boundary edges for ``"normal"`` (else 0).
    All (nE,) except ``alpha`` (nV,; 0 on boundary vertices for "normal") and ``beta``
    (nF,, a 2-form: integrated over faces). The three parts are ⋆1-orthogonal. ``seconds``
    holds the wall time of the steps: ``setup`` (operators and Poisson matrices),
    ``factor_vertex``/``solve_vertex`` (α) and ``factor_face``/``solve_face`` (β), ``total``."""

    exact: np.ndarray
    coexact: np.ndarray
    harmonic: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    boundary_part: np.ndarray
    boundary: str
    kind: str
    seconds: dict = field(default_factory=dict, compare=False, repr=False)


def hodge_decomposition(mesh, c, boundary: str = "tangential",
                        kind: str = "circumcentric") -> HodgeDecomposition:
    """Hodge decomposition of a discrete 1-form (notes Part II Eq. 19), c = dα + δβ + h.

    Parameters
    ----------
    c : (nE,) float array, edge line integrals in canonical orientation.
    boundary : ``"tangential"`` or ``"normal"`` (see the module docstring).
    kind : diagonal Hodge star (``"circumcentric"`` or ``"barycentric"``); must be positive.

    α solves ``L α = d0ᵀ ⋆1 c`` (L = d0ᵀ ⋆1 d0, the cotan Laplacian for the circumcentric
    star); with γ = ⋆2 β, ``(d1 ⋆1⁻¹ d1ᵀ) γ = d1 c``; h is the remainder, which is then
    curl- and divergence-free up to rounding.

    Where ⋆1 (on the edges of the decomposition) has entries ≤ 0 to rounding, ⋆1⁻¹ does not
    give a definite system, and the same decomposition is computed without it: h is the
    ⋆1-orthogonal projection of ``c − dα`` on the harmonic basis (needs Hᵀ⋆1H positive
    definite, :func:`harmonic_basis`), the co-exact part is the rest ``r = c − dα − h``, and γ
    solves ``d1ᵀ γ = ⋆1 r`` (consistent: ⋆1 r is orthogonal to the closed forms
    dα + span H = ker d1) through the combinatorial face Laplacian ``(d1 d1ᵀ) γ = d1 ⋆1 r``;
    the residual of ``d1ᵀγ = ⋆1 r`` is checked.
    """
    import time

    t_start = time.perf_counter()
    c = np.asarray(c)
    if c.shape != (mesh.n_edges,) or not np.issubdtype(c.dtype, np.number) \
            or np.iscomplexobj(c):
        raise FormShapeError(f"c must be a real ({mesh.n_edges},) 1-form, got {c.shape} "
                             f"{c.dtype}")
    c = c.astype(np.float64)
    if not np.isfinite(c).all():
        raise FormShapeError("c has non-finite entries")
    edge_ok, vert_ok = _setup(mesh, boundary)
    s1 = star1_diagonal(mesh, kind)
    positive = bool(np.all(s1[edge_ok] > star_rounding(mesh, 1, kind)[edge_ok]))
    comp_v, comp_f, has_b = _components_flags(mesh)
    area = np.asarray(mesh.face_areas)
    c_in = np.where(edge_ok, c, 0.0)
    boundary_part = c - c_in
    # exact part
    D0 = d0(mesh)[:, vert_ok]
    L = (D0.T @ diagonal(s1) @ D0).tocsr()
    sing_v = np.ones(len(has_b), bool) if boundary == "tangential" else ~has_b
    D1 = d1(mesh)[:, edge_ok]
    if positive:
        K = (D1 @ diagonal(1.0 / s1[edge_ok]) @ D1.T).tocsr()
    sec = {"setup": time.perf_counter() - t_start}
    a_free = solve_pinned(L, D0.T @ (s1 * c_in), comp_v[vert_ok], sing_v, sec, "vertex")
    cv = comp_v[vert_ok]
    for_mean = np.bincount(cv, weights=a_free, minlength=len(has_b)) / np.maximum(
        np.bincount(cv, minlength=len(has_b)), 1)
    a_free = a_free - np.where(sing_v[cv], for_mean[cv], 0.0)
    alpha = np.zeros(mesh.n_vertices)
    alpha[vert_ok] = a_free
    exact = D0 @ a_free
    # co-exact part
    sing_f = ~has_b if boundary == "tangential" else np.ones(len(has_b), bool)
    if positive:
        gamma = solve_pinned(K, D1 @ c_in[edge_ok], comp_f, sing_f, sec, "face")
    else:
        gamma, rest = _coexact_potential(mesh, boundary, kind, s1, edge_ok, D1, c_in - exact,
                                         comp_f, sing_f, sec)
    beta = area * gamma
    tot = np.bincount(comp_f, weights=beta, minlength=len(has_b))
    A = np.bincount(comp_f, weights=area, minlength=len(has_b))
    beta = beta - np.where(sing_f[comp_f], (tot / A)[comp_f] * area, 0.0)
    coexact = np.zeros(mesh.n_edges)
    coexact[edge_ok] = (D1.T @ gamma) / s1[edge_ok] if positive else rest[edge_ok]
    harmonic = c_in - exact - coexact
    sec["total"] = time.perf_counter() - t_start
    return HodgeDecomposition(exact, coexact, harmonic, alpha, beta, boundary_part,
                              boundary, kind, sec)


def _coexact_potential(mesh, boundary, kind, s1, edge_ok, D1, r0, comp_f, sing_f, sec):
    """γ with d1ᵀγ = ⋆1 (r0 − h) on the decomposition's edges, h the ⋆1-projection of r0 on the
    harmonic 1-forms (the ⋆1⁻¹-free route of :func:`hodge_decomposition`)."""
    H = harmonic_basis(mesh, boundary, kind=kind, orthonormal=True)
    r = r0 - H @ (H.T @ (s1 * r0)) if H.shape[1] else r0
    rhs = s1[edge_ok] * r[edge_ok]
    K0 = (D1 @ D1.T).tocsr()
    gamma = solve_pinned(K0, D1 @ rhs, comp_f, sing_f, sec, "face")
    res = np.abs(D1.T @ gamma - rhs).max(initial=0.0)
    scale = np.abs(s1[edge_ok] * r0[edge_ok]).max(initial=0.0)
    if not np.isfinite(res) or res > 1e-8 * max(scale, 1e-300):
        raise IndefiniteHodgeStarError(
            f"the co-exact part is not determined with the {kind} star (residual {res:.2e} of "
            f"d1ᵀγ = ⋆1 r): {REMEDY}.", np.flatnonzero(s1 <= 0))
    return gamma, r

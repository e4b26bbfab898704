"""Vector field design with discrete 1-forms after Fisher et al. 2007 (notes Part II §4).

The field c (nE,) minimizes the least-squares residual of the stack of §4.1,

    ‖d1 c − r‖²_⋆2 + ‖δ1 c − s‖²_⋆0 + ‖Z c − c_z‖²_W,

whose normal equations are ``(M + Zᵀ W Z) c = d1ᵀ ⋆2 r + ⋆1 d0 s + Zᵀ W c_z`` (M of Eq. 17;
``d1ᵀ ⋆2 = ⋆1 δ2`` and ``δ1ᵀ ⋆0 = ⋆1 d0``, so no inverse of ⋆1 is needed).

* ``s`` (nV,): prescribed **pointwise** codifferential δ1 c per vertex, positive at sinks and
  negative at sources (δ = −div); ``r`` (nF,): prescribed **integrated** curl per face,
  positive for vortices turning counter-clockwise seen from outside (r_t/|t| = strength).
  Where they are not compatible, the zero-mean corrections of §4.2 are applied per connected
  component: ``ŝ = s − s̄`` with the ⋆0-weighted mean s̄ = Σ s_i ⋆0_i / Σ ⋆0_i, and
  ``r̂_t = r_t − r̄ |t|`` with r̄ = Σ r_t / A. (They are the ⋆0- and ⋆2-orthogonal projections
  onto the attainable right-hand sides, hence the least-squares optimum.)
* Constraints Z (:class:`Constraints`): edge values (Eq. 20), vector constraints Z1–Z3
  (three edges of a face get ``u · p_ij``), strokes (every edge a face path crosses gets
  ``t · p_ij`` with t the stroke velocity). W = per-row weights ≥ 0.
* Boundary conditions (``boundary``):

  - ``"tangential"``: the natural condition of the energy with the divergence measured at
    every vertex (boundary dual cells closed along the boundary): no flux through the
    boundary (absolute / Neumann). Kernel: tangential harmonic fields, 2g + b − 1.
  - ``"normal"``: boundary edge values are 0 (zero tangential component: the field meets the
    boundary at a right angle), divergence measured at interior vertices only.
  - ``"angle"``: fixed angle β_e per boundary edge (``beta``, radians, scalar or per
    boundary edge in ``boundary_edges(mesh)`` order): the Whitney field at the edge midpoint
    is parallel to ``u = cos β n_e + sin β t_e``, i.e. makes the angle β (mod π) with the
    edge's outward normal n_e, measured counter-clockwise seen from outside (towards t_e);
    its line integral along ``w = n × u = cos β t_e − sin β n_e`` vanishes. Here t_e is the
    unit edge in the direction the boundary face runs it (the boundary loop with the surface
    on its left), and n_e = t_e × n the outward unit normal in the face plane: the condition
    does not depend on vertex numbering. Imposed exactly (Lagrange multipliers), with the divergence measured at
    interior vertices. β = 0 reproduces ``"normal"`` exactly; β = π/2 gives a zero
    midpoint flux through every boundary edge (a pointwise tangential condition, a different
    discretization from ``"tangential"``).
  - ``"free"`` (neither flux nor circulation prescribed): refimpl's derived natural
    condition (see :mod:`refimpl.edge.laplacian` for the derivation and the measurements).
    All edges are free and the divergence is measured at **every** vertex, the dual cell of
    a boundary vertex being closed by the field's own outward Whitney flux through its two
    half boundary edges (``D = d0ᵀ ⋆1 − Φ``, :func:`~refimpl.edge.laplacian.boundary_flux`);
    the prescribed ``s`` is then matched at boundary vertices too, and fluid may leave
    through the boundary, so no zero-mean correction is applied on components with boundary.
    How it differs: ``"tangential"`` sets that boundary flux to 0 (so it is penalized
    towards 0), ``"normal"`` sets the boundary circulation to 0; Fisher et al. 2007's free
    condition, as the notes describe it, drops the boundary-vertex rows altogether
    (available as ``hodge_laplacian_1(..., boundary="fisher_free")``), which leaves a null
    space of dimension n_boundary_vertices − 1 on a disk (gradients of functions harmonic
    inside) that no finite set of constraints can remove at all resolutions. With ``"free"``
    the null space of M on a disk is the parallel fields only (2 on a flat disk with the
    circumcentric stars, 0 on curved ones or with the barycentric stars), so one vector or
    stroke constraint suffices, and on a flat disk one vector constraint reproduces the
    constant field exactly. On other components (annulus, several loops, genus > 0) the
    free energy has further **exact** null fields: ``[d1; D]`` has nF + nV = nE + χ rows
    for nE unknowns, so at least −χ = 2g + b − 2 of them per component, and on meshes in
    general position exactly that many (measured on jittered annuli and holed tori over 3
    levels, and 5 on lionstatue.obj with the barycentric stars); they are closed and
    represent independent cohomology classes (discrete harmonic fields with a free
    boundary), often small far from the handles. Symmetric meshes can have more (the
    generated annulus has 1 with the barycentric stars; jittering removes it). The design
    is unique iff the constraints determine them all; this is tested on the factored system
    (see below) and a :class:`~refimpl.edge.errors.FreeNullSpaceError` names the directions
    left free otherwise. The notes cite "[Liu et al. 2013]" for a corrected free condition;
    we could not consult it, so this is **our** derivation, not a reproduction of theirs
    (errata E30).

Factorization reuse (§4.5). :class:`Design` factors its system once: sparse Cholesky through
:func:`refimpl.linalg.spd_factor` (CHOLMOD when installed, else SuperLU) for the SPD systems
of ``"tangential"``, ``"normal"`` and ``"free"``; sparse LU only for the indefinite
Lagrange-multiplier (saddle-point) system of ``"angle"``. Changing
constraints afterwards (:meth:`Design.resolve`) is a rank-k update
``K + U C Uᵀ`` solved by the Sherman–Morrison–Woodbury identity with one block
back-substitution (the k changed rows as right-hand sides; the solution for the initial
right-hand side is stored) against the stored factor and a dense k × k capacitance solve; new constraint *values* with
unchanged rows cost a single back-substitution. This replaces the incremental Cholesky
update of Fisher et al. (equivalent algebra, no factor modification).

Null spaces: on a surface whose chosen boundary condition admits harmonic fields (genus > 0,
or several boundary loops with ``"tangential"``/``"normal"``), M is singular; the design is
unique iff the constraints see every harmonic field (Z H has full column rank). This is
checked and :class:`~refimpl.edge.SingularDesignError` raised otherwise — no regularization.
For ``"free"`` the null space is not known in closed form, so uniqueness is tested on the
system itself: a failed Cholesky (CHOLMOD reports a non-positive pivot, SuperLU an exactly
zero one), or an upper bound ``λ_min(K)/‖K‖∞ ≤ FREE_NULL_RTOL = 1e-12`` from two steps of
block inverse iteration (4 vectors) on the stored factor, raises
:class:`~refimpl.edge.errors.FreeNullSpaceError` with a shift-invert Lanczos basis of the
undetermined directions (the test reuses the factor, so it costs a fraction of the
factorization; only the error path pays for the Lanczos basis and its description). A genuine
direction seen only weakly (λ/‖K‖ below 1e-12) is reported as null as well: the solution
would carry no reliable digits along it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sps
from scipy.sparse.csgraph import dijkstra

from ..linalg import (NotPositiveDefiniteError, shift_invert_operator, smallest_eigenpairs,
                      sparse_lu, spd_factor)
from .dec import check_positive, d1, diagonal, star0_diagonal, star1_diagonal, star_rounding
from .errors import FormShapeError, FreeNullSpaceError, SingularDesignError
from .hodge import harmonic_basis, harmonic_dimension, hodge_decomposition
from .laplacian import hodge_laplacian_1, integrated_codifferential
from .whitney import whitney_basis

__all__ = ["Constraints", "Design", "design", "edge_constraints", "vector_constraints",
           "stroke_constraints", "face_path", "boundary_edges", "boundary_edge_frames", "DESIGN_BOUNDARY",
           "parallel_kernel", "FreeNullSpaceError", "FREE_NULL_RTOL", "RESOLVE_COND_MAX"]

DESIGN_BOUNDARY = ("tangential", "normal", "angle", "free")


@dataclass(frozen=True)
class Constraints:
    """Linear constraint rows ``Z c ≈ values`` with weights (the Z, c_z, W of §4.1).

    ``Z`` (k, nE) CSR, ``values`` (k,) (units of edge values: field × length), ``weights``
    (k,) ≥ 0 (dimensionless relative to the energy, whose units are 1/area × value²)."""

    Z: sps.csr_matrix
    values: np.ndarray
    weights: np.ndarray

    def __post_init__(self):
        k = self.Z.shape[0]
        if self.values.shape != (k,) or self.weights.shape != (k,):
            raise FormShapeError(f"constraints: Z has {k} rows but values {self.values.shape}, "
                                 f"weights {self.weights.shape}")
        if (self.weights < 0).any() or not np.isfinite(self.weights).all():
            raise FormShapeError("constraint weights must be finite and >= 0")
        if not np.isfinite(self.values).all():
            raise FormShapeError("constraint values must be finite")

    def __len__(self):
        return self.Z.shape[0]

    def __add__(self, other: "Constraints") -> "Constraints":
        return Constraints(sps.vstack([self.Z, other.Z]).tocsr(),
                           np.concatenate([self.values, other.values]),
                           np.concatenate([self.weights, other.weights]))

    @staticmethod
    def empty(n_edges: int) -> "Constraints":
        return Constraints(sps.csr_matrix((0, n_edges)), np.zeros(0), np.zeros(0))


def _weights(w, k):
    w = np.broadcast_to(np.asarray(w, dtype=np.float64), (k,)).copy()
    return w


def edge_constraints(mesh, edges, values, weight=1.0) -> Constraints:
    """Eq. 20: ``c_e = value`` for the given edge indices (canonical orientation)."""
    edges = np.asarray(edges, dtype=np.int64).ravel()
    values = np.asarray(values, dtype=np.float64).ravel()
    if edges.size and (edges.min() < 0 or edges.max() >= mesh.n_edges):
        raise FormShapeError(f"edge index out of range [0, {mesh.n_edges})")
    k = len(edges)
    Z = sps.csr_matrix((np.ones(k), (np.arange(k), edges)), shape=(k, mesh.n_edges))
    return Constraints(Z, np.broadcast_to(values, (k,)).copy(), _weights(weight, k))


def vector_constraints(mesh, faces, vectors, weight=1.0) -> Constraints:
    """Z1–Z3 of §4.3: for each face t and world vector u (projected onto the plane of t),
    the three rows ``c_ij = u · p_ij`` of its edges (canonical orientation). Together they
    ask for a curl-free, constant field equal to u in t (Whitney interpolation of these
    values is exactly u)."""
    faces = np.asarray(faces, dtype=np.int64).ravel()
    U = np.asarray(vectors, dtype=np.float64).reshape(len(faces), 3)
    n = np.asarray(mesh.face_normals)[faces]
    U = U - np.einsum("fi,fi->f", U, n)[:, None] * n
    fe = np.asarray(mesh.face_edges)[faces]
    vals = np.einsum("fi,fki->fk", U, np.asarray(mesh.edge_vectors)[fe])
    return edge_constraints(mesh, fe.ravel(), vals.ravel(), weight)


def face_path(mesh, start_face: int, end_face: int) -> np.ndarray:
    """Faces of a shortest path in the dual graph (centroid distances) from ``start_face`` to
    ``end_face``: consecutive faces share an edge. A convenient way to draw a stroke."""
    C = np.asarray(mesh.V)[np.asarray(mesh.F)].mean(axis=1)
    ef = np.asarray(mesh.edge_faces)
    inner = (ef >= 0).all(axis=1)
    a, b = ef[inner, 0], ef[inner, 1]
    w = np.linalg.norm(C[a] - C[b], axis=1)
    G = sps.csr_matrix((np.concatenate([w, w]), (np.concatenate([a, b]), np.concatenate([b, a]))),
                       shape=(mesh.n_faces,) * 2)
    _, pred = dijkstra(G, indices=int(end_face), return_predecessors=True)
    if pred[start_face] < 0 and start_face != end_face:
        raise ValueError("the two faces are not connected")
    # follow predecessors from start to end: the path length bounds the loop (not elements)
    path = [int(start_face)]
    while path[-1] != end_face:
        path.append(int(pred[path[-1]]))
    return np.array(path, dtype=np.int64)


def stroke_constraints(mesh, faces, points=None, speed=1.0, weight=1.0) -> Constraints:
    """Stroke constraints of §4.3 for a polyline on the surface through the points
    ``points`` (n, 3) lying in ``faces`` (n,) (default: the face centroids), consecutive
    faces equal or adjacent. Every edge the polyline crosses (shared by consecutive faces)
    gets ``c_ij = t · p_ij``, t the stroke velocity (unit direction of the segment × speed)."""
    faces = np.asarray(faces, dtype=np.int64).ravel()
    if points is None:
        points = np.asarray(mesh.V)[np.asarray(mesh.F)[faces]].mean(axis=1)
    X = np.asarray(points, dtype=np.float64).reshape(len(faces), 3)
    fa, fb = faces[:-1], faces[1:]
    move = fa != fb
    fa, fb, Xa, Xb = fa[move], fb[move], X[:-1][move], X[1:][move]
    fe = np.asarray(mesh.face_edges)
    shared = (fe[fa][:, :, None] == fe[fb][:, None, :]).any(axis=2)  # (k, 3) local of fa
    if not shared.any(axis=1).all():
        bad = np.flatnonzero(~shared.any(axis=1))
        raise FormShapeError(f"stroke: consecutive faces {fa[bad[0]]}, {fb[bad[0]]} are not "
                             "adjacent")
    e = fe[fa][shared]
    t = Xb - Xa
    t = speed * t / np.linalg.norm(t, axis=1, keepdims=True)
    vals = np.einsum("ki,ki->k", t, np.asarray(mesh.edge_vectors)[e])
    return edge_constraints(mesh, e, vals, weight)


def boundary_edges(mesh) -> np.ndarray:
    """Indices of the boundary edges (ascending): the order of per-edge ``beta``."""
    return np.flatnonzero(np.asarray(mesh.is_boundary_edge))


def boundary_edge_frames(mesh):
    """Per boundary edge, in :func:`boundary_edges` order: ``(edges, face, t, n_out)``.

    ``face`` (nb,) is the face on the edge; ``t`` (nb, 3) the unit edge vector in the
    direction that face runs it (the boundary loop, surface on its left seen from outside);
    ``n_out = t × n_face`` (nb, 3) the unit outward normal in the face plane. These are the
    frames in which ``boundary="angle"`` measures β (counter-clockwise from ``n_out`` towards
    ``t``); to make the field leave along a target direction ``d``, take
    ``β = arctan2(d·t, d·n_out)``.
    """
    be, face, _, t, n_out = _boundary_edge_frames(mesh)
    return be, face, t, n_out


def _boundary_edge_frames(mesh):
    """:func:`boundary_edge_frames` plus the local index ``k`` (nb,) of each edge in its face."""
    be = boundary_edges(mesh)
    ef = np.asarray(mesh.edge_faces)[be]
    face = np.where(ef[:, 0] >= 0, ef[:, 0], ef[:, 1])
    k = np.argmax(np.asarray(mesh.face_edges)[face] == be[:, None], axis=1)
    ev = np.asarray(mesh.edge_vectors)[be]
    # the direction the boundary face runs the edge, not the canonical low -> high one, so
    # that the sense of β does not depend on how the vertices are numbered
    sign = np.asarray(mesh.face_edge_signs)[face, k].astype(np.float64)
    t = sign[:, None] * ev / np.linalg.norm(ev, axis=1)[:, None]
    n_out = np.cross(t, np.asarray(mesh.face_normals)[face])  # right of the loop: outward
    return be, face, k, t, n_out


def _angle_rows(mesh, beta) -> sps.csr_matrix:
    """Rows ``w_e · u(mid_e) |e| = 0`` of the fixed-angle condition (one per boundary edge)."""
    be, t, k, te, nout = _boundary_edge_frames(mesh)
    beta = np.broadcast_to(np.asarray(beta, dtype=np.float64), be.shape)
    fe = np.asarray(mesh.face_edges)[t]
    B = np.full((len(be), 3), 0.5)
    B[np.arange(len(be)), k] = 0.0
    W = whitney_basis(mesh, t, B)  # (nb, 3 edges, 3 coords), canonical orientation
    le = np.asarray(mesh.edge_lengths)[be]
    # u = cos β n_out + sin β t_e is the field direction; w = n × u ⟂ u
    w = np.cos(beta)[:, None] * te - np.sin(beta)[:, None] * nout
    vals = np.einsum("kei,ki->ke", W, w) * le[:, None]
    rows = np.repeat(np.arange(len(be)), 3)
    return sps.csr_matrix((vals.ravel(), (rows, fe.ravel())), shape=(len(be), mesh.n_edges))


def _zero_mean(values, comp, weights, applies):
    """values − (Σ w v / Σ w) per component where ``applies[comp]``; returns (new, means)."""
    n = len(applies)
    tot = np.bincount(comp, weights=weights * values, minlength=n)
    wt = np.bincount(comp, weights=weights, minlength=n)
    mean = np.where(applies, tot / np.where(wt != 0, wt, 1.0), 0.0)
    return mean, mean[comp]


@dataclass
class Design:
    """A factored design problem; ``c`` (nE,) is the current field (edge line integrals).

    Attributes ``s_hat`` (nV,), ``r_hat`` (nF,) are the corrected sources/vortices (§4.2);
    ``s_mean``, ``r_mean`` the per-component means removed. ``factor_seconds`` is the time
    of the one factorization (Cholesky for SPD systems, LU for ``"angle"``)."""

    mesh: object
    boundary: str
    kind: str
    c: np.ndarray
    s_hat: np.ndarray
    r_hat: np.ndarray
    s_mean: np.ndarray
    r_mean: np.ndarray
    constraints: Constraints
    factor_seconds: float
    _solve: object = field(repr=False)
    _rhs0: np.ndarray = field(repr=False)
    _n: int = field(repr=False)
    _free: np.ndarray = field(repr=False)
    _x0: np.ndarray | None = field(repr=False, default=None)

    def _lift(self, x):
        c = np.zeros(self.mesh.n_edges)
        c[self._free] = x[: self._free.sum()]
        return c

    def resolve(self, add: Constraints | None = None, remove: Constraints | None = None
                ) -> np.ndarray:
        """Field for the factored constraints plus ``add`` minus ``remove`` (rows of the
        initial set, passed again), by the Woodbury identity on the stored factor: one
        block back-substitution with the k changed rows as right-hand sides (the solution
        for the initial right-hand side is stored), then a k × k dense solve. Does not
        modify the Design. Raises :class:`~refimpl.edge.SingularDesignError` when the removed
        rows were needed for uniqueness (capacitance matrix condition number above
        :data:`RESOLVE_COND_MAX`)."""
        nE = self.mesh.n_edges
        parts = [p for p in (add, remove) if p is not None and len(p)]
        x0 = self._solve(self._rhs0) if self._x0 is None else self._x0
        if not parts:
            return self._lift(x0)
        Zs = sps.vstack([p.Z for p in parts]).tocsr()
        w = np.concatenate([add.weights if add is not None else np.zeros(0),
                            -remove.weights if remove is not None else np.zeros(0)])
        vals = np.concatenate([p.values for p in parts])
        if Zs.shape[1] != nE:
            raise FormShapeError(f"constraints have {Zs.shape[1]} columns, mesh has {nE} edges")
        Zf = Zs[:, self._free].T.toarray()  # (nfree, k)
        U = np.vstack([Zf, np.zeros((self._n - Zf.shape[0], Zs.shape[0]))])
        AU = self._solve(U)
        if AU.ndim == 1:
            AU = AU[:, None]
        y = x0 + AU @ (w * vals)  # K⁻¹ b for b = rhs0 + U (w ∘ values), by linearity
        # Woodbury with C = diag(w), written without C⁻¹ (a weight may be 0):
        # (K + U C Uᵀ)⁻¹ b = y − AU (I + C Uᵀ AU)⁻¹ C Uᵀ y,  y = K⁻¹ b, AU = K⁻¹ U
        S = np.eye(len(w)) + w[:, None] * (U.T @ AU)
        # det(K + U C Uᵀ) = det(K) det(S): a (numerically) singular capacitance matrix means
        # the updated system is singular, e.g. the removed rows were the only ones seeing a
        # null direction. LAPACK rarely meets an exact zero pivot, so test the conditioning:
        # measured cond(S) <= 81 for valid removals and 8.5e11..3.6e13 for removals that
        # leave a null direction (annuli, holed torus, disk; free and tangential)
        if remove is not None and len(remove):
            cond = np.linalg.cond(S)
            if not cond <= RESOLVE_COND_MAX:
                raise SingularDesignError(
                    f"the updated design system is singular or too ill-conditioned for the "
                    f"Woodbury update (capacitance condition number {cond:.1e} > "
                    f"{RESOLVE_COND_MAX:.0e}): the removed constraints were needed; "
                    "refactor with design() to see which directions are left free")
        try:
            x = y - AU @ np.linalg.solve(S, w * (U.T @ y))
        except np.linalg.LinAlgError:
            raise SingularDesignError("the updated design system is singular (the removed "
                                      "constraints were needed)") from None
        return self._lift(x)


def _check_coverage(cons: Constraints, H: np.ndarray):
    """Raise if the weighted constraint rows do not see every zero-energy field in the
    columns of ``H`` (adding rows can only raise that rank, so :meth:`Design.resolve` with
    ``add`` never needs it again)."""
    if H.shape[1] == 0:
        return
    Z = cons.Z[cons.weights > 0]
    ZH = Z @ H if Z.shape[0] else np.zeros((0, H.shape[1]))
    rank = np.linalg.matrix_rank(ZH, tol=1e-10 * max(np.abs(ZH).max(initial=0), 1e-300)) \
        if ZH.size else 0
    if rank < H.shape[1]:
        raise SingularDesignError(
            f"the field is not unique: the boundary condition admits {H.shape[1]} harmonic fields "
            f"with zero energy and the constraints (weight > 0) see only {rank} of them; add edge, "
            "vector or stroke constraints (e.g. a stroke around each handle)")


def parallel_kernel(mesh, M: sps.spmatrix, rtol: float = 1e-9) -> np.ndarray:
    """Null vectors of M among the de Rham 1-forms of constant ambient fields, (nE, k).

    Per connected component, the three constant fields e_x, e_y, e_z give the 1-forms
    ``edge_vectors @ u``; the directions with ``‖M c‖ ≤ rtol ‖M‖ ‖c‖`` (SVD of the
    component's 3 columns) are returned, orthonormal in the Euclidean norm. For the
    ``"free"`` condition these are exactly the parallel fields of flat components (2 each
    with the circumcentric stars, see :mod:`refimpl.edge.laplacian`); on curved components
    (or with the barycentric stars) none qualifies. The free design's uniqueness is tested on
    the factored system instead (the parallel fields are not the whole null space off disks).
    """
    ev = np.asarray(mesh.edge_vectors)
    comp_e = np.asarray(mesh.vertex_components)[np.asarray(mesh.edges)[:, 0]]
    scale = float(abs(M).sum(axis=1).max()) if M.nnz else 0.0
    out = []
    for c in np.unique(comp_e):
        C = np.where((comp_e == c)[:, None], ev, 0.0)
        U, sv, _ = np.linalg.svd(C, full_matrices=False)
        U = U[:, sv > 1e-12 * sv.max()]
        if U.shape[1] == 0:
            continue
        _, rv, Vt = np.linalg.svd(M @ U, full_matrices=False)  # (≤ 3,), (≤ 3, ≤ 3)
        null = Vt[rv <= rtol * scale]
        if len(null):
            out.append(U @ null.T)
    return np.hstack(out) if out else np.zeros((mesh.n_edges, 0))


RESOLVE_COND_MAX = 1e8
"""Largest condition number of the k × k capacitance matrix accepted by
:meth:`Design.resolve` when rows are removed (beyond it the update would lose more than
half the digits; the measured gap is ≤ 81 valid vs ≥ 8.5e11 singular)."""

FREE_NULL_RTOL = 1e-12
"""Relative eigenvalue ``λ / ‖K‖∞`` of the design system at or below which a direction
counts as null for ``boundary="free"`` (a condition number of 10¹²: exact null vectors of the
energy sit at 1e-17..1e-14 by rounding; the smallest genuine eigenvalues measured on the
shared and generated meshes of the tests are ≥ 1e-9). The margin shrinks with h: with one
vector constraint on ``flat_disk(n)`` (circumcentric, a unique design) λ_min/‖K‖∞ is 2.1e-6,
5.9e-8, 6.2e-9, 9.5e-11, 1.8e-11 for n = 8, 16, 32, 64, 128 (459 to 119k faces), so much finer
meshes can reach this threshold. With barycentric stars (no parallel near-null fields) the
bound used by :func:`design` is 8.0e-8, 1.9e-8, 8.6e-9, 2.1e-10 for n = 32, 64, 128, 256 (7.5k to
476k faces; at n = 256 the circumcentric ⋆0 of this family is already indefinite at the
boundary)."""


FREE_NULL_ROUNDING = 1e-14
"""Largest ``λ / ‖K‖∞`` measured for an exact null field of the free energy (1e-17..1e-14 on
the test meshes). A direction reported between this and :data:`FREE_NULL_RTOL` is flagged in
the error message as weakly determined rather than exactly null."""


def _norm_inf(K: sps.spmatrix) -> float:
    return float(abs(K).sum(axis=1).max()) if K.nnz else 0.0


def _smallest_eigenvalue_bound(K: sps.spmatrix, solve, block: int = 4, iters: int = 2,
                               seed: int = 0) -> float:
    """Upper bound on ``λ_min(K) / ‖K‖∞`` from block inverse iteration on the stored factor
    (``block`` × ``iters`` back-substitutions, then Rayleigh–Ritz): a Ritz value bounds the
    smallest eigenvalue from above, and an exact null vector (eigenvalue at rounding level,
    ≥ 10⁵ times smaller than any other) dominates the block after one step. Non-finite
    iterates (a singular factor) return 0. Used by :func:`design` for ``"free"``."""
    n = K.shape[0]
    scale = _norm_inf(K)
    if n == 0 or scale == 0.0:
        return 0.0 if n else np.inf
    X = np.random.default_rng(seed).standard_normal((n, min(block, n)))
    with np.errstate(all="ignore"):
        for _ in range(iters):
            X = np.linalg.qr(X)[0]
            X = np.asarray(solve(X)).reshape(n, -1)
            if not np.isfinite(X).all():
                return 0.0
        Q = np.linalg.qr(X)[0]
        ritz = np.linalg.eigvalsh(Q.T @ (K @ Q))
    return float(ritz.min()) / scale


def _free_null_error(mesh, K: sps.spmatrix, kind: str) -> FreeNullSpaceError:
    """The undetermined directions of a singular ``"free"`` design system K (nE × nE), as a
    :class:`~refimpl.edge.errors.FreeNullSpaceError` that names them and says how to fix it.

    The null basis comes from shift-invert Lanczos (``eigsh``) on ``K + σ‖K‖∞ I`` with
    σ = 1e-9 (K is PSD, so the shifted matrix is definite and one Cholesky serves the whole
    run), keeping the Ritz pairs with ``λ ≤ FREE_NULL_RTOL ‖K‖∞``. Each vector is described
    by its component, its curl ``‖d1 v‖∞`` (closed or not), the Euclidean fraction in the
    component's constant fields (parallel), and the ⋆1-fractions of the exact (gradient) and
    harmonic (cohomology class) parts of its tangential Hodge decomposition with the
    barycentric star (always positive)."""
    nE = mesh.n_edges
    scale = _norm_inf(K)
    g = np.asarray(mesh.component_genus)
    nb = np.asarray(mesh.component_boundary_loops)
    expected = int(np.sum(np.where(nb > 0, np.maximum(2 * g + nb - 2, 0), 0)))
    k = min(expected + 2 * len(g) + 4, nE - 1)
    if nE <= 400 or k >= nE - 1:
        w, V = np.linalg.eigh(K.toarray())
    else:
        op, _ = shift_invert_operator(K, sps.identity(nE, format="csc"), -1e-9 * scale)
        while True:
            w, V = smallest_eigenpairs(K, None, -1e-9 * scale, k, v0=np.ones(nE), opinv=op)
            if (w <= FREE_NULL_RTOL * scale).sum() < k or k >= nE - 2:
                break
            k = min(2 * k, nE - 2)
    null = w <= FREE_NULL_RTOL * scale
    N, lam = V[:, null], w[null] / scale
    comp_e = np.asarray(mesh.vertex_components)[np.asarray(mesh.edges)[:, 0]]
    ncomp = len(g)
    comps = np.array([int(np.argmax(np.bincount(comp_e, weights=v * v, minlength=ncomp)))
                      for v in N.T], dtype=np.int64)
    big = np.argmax(np.abs(N), axis=0) if N.shape[1] else np.zeros(0, np.int64)
    ev = np.asarray(mesh.edge_vectors)
    D1 = d1(mesh)
    s1 = star1_diagonal(mesh, "barycentric")
    lines = []
    for i, v in enumerate(N.T):  # k null vectors (a handful), not mesh elements
        on = comp_e == comps[i]
        Q = np.linalg.qr(np.where(on[:, None], ev, 0.0))[0]
        par = float(np.linalg.norm(Q.T @ v))
        curl = float(np.abs(D1 @ v).max() / np.abs(v).max())
        try:
            hd = hodge_decomposition(mesh, v, "tangential", kind="barycentric")
            nrm = float(np.sqrt(v @ (s1 * v)))
            ex = float(np.sqrt(hd.exact @ (s1 * hd.exact))) / nrm
            ha = float(np.sqrt(hd.harmonic @ (s1 * hd.harmonic))) / nrm
            parts = f"gradient part {ex:.2f}, harmonic part {ha:.2f}"
        except Exception as exc:  # the description is best effort; the error stands
            parts = f"(decomposition unavailable: {type(exc).__name__})"
        lines.append(f"  #{i}: component {comps[i]}, λ/‖K‖ = {lam[i]:.1e}, "
                     f"curl ‖d1 v‖∞/‖v‖∞ = {curl:.0e}, parallel fraction {par:.2f}, {parts}; "
                     f"largest on edge {big[i]}")
    per_comp = ", ".join(
        f"component {c}: genus {g[c]}, {nb[c]} boundary loops -> at least "
        f"{max(2 * g[c] + nb[c] - 2, 0)}" for c in np.unique(comps)) or "none"
    weak = lam > FREE_NULL_ROUNDING
    note = "" if not weak.any() else (
        f"\n{int(weak.sum())} of them (#{', #'.join(map(str, np.flatnonzero(weak)))}) are above "
        f"rounding (λ/‖K‖ > {FREE_NULL_ROUNDING:.0e}, where exact null fields were measured): "
        "weakly determined, not exactly null. The free energy has no spectral gap in the "
        "continuum (its smallest eigenvalues fall with h, about h⁴ relative to ‖K‖ on the flat "
        "disk), so on fine meshes a sparse constraint set no longer fixes the design to working "
        "precision; the fix is the same.")
    msg = (f"boundary='free' ({kind} stars): the design is not unique: {N.shape[1]} "
           f"direction(s) have zero or near-zero energy (λ/‖K‖ ≤ {FREE_NULL_RTOL:.0e}) and are "
           "not seen by the constraints (weight > 0):\n"
           + "\n".join(lines) + note +
           f"\nTheory: the free energy has at least 2g + b - 2 = -χ exact null fields per "
           f"component with boundary, closed and in independent cohomology classes ({per_comp}), "
           "plus the 2 parallel fields of a flat component with circumcentric stars (and "
           "symmetry-forced ones on symmetric meshes). Fix: add vector or stroke constraints "
           "that see every listed direction, e.g. one vector constraint near each handle or "
           "boundary loop, or an edge constraint on the listed largest edges "
           "(error.null_vectors holds the directions).")
    return FreeNullSpaceError(msg, N, comps, lam, big)


def design(mesh, s=None, r=None, constraints: Constraints | None = None,
           boundary: str = "tangential", beta=None, kind: str = "circumcentric") -> Design:
    """Solve the Fisher et al. 2007 design problem (notes Part II §4, normal equations of
    §4.1) and keep the factorization for re-solves. See the module docstring for ``s``,
    ``r``, constraints and ``boundary``/``beta``.

    Returns a :class:`Design`; ``Design.c`` is the designed 1-form (nE,) in canonical edge
    orientation (line integrals, units of ``s``·area/length); interpolate it with
    :func:`refimpl.edge.whitney`.
    """
    import time

    if boundary not in DESIGN_BOUNDARY:
        raise ValueError(f"unknown boundary condition {boundary!r}; valid: {DESIGN_BOUNDARY}")
    if boundary == "angle" and beta is None:
        raise ValueError("boundary='angle' needs beta (radians, scalar or per boundary edge)")
    nV, nE, nF = mesh.n_vertices, mesh.n_edges, mesh.n_faces
    s = np.zeros(nV) if s is None else np.asarray(s, dtype=np.float64)
    r = np.zeros(nF) if r is None else np.asarray(r, dtype=np.float64)
    if s.shape != (nV,) or r.shape != (nF,) or not (np.isfinite(s).all() and np.isfinite(r).all()):
        raise FormShapeError(f"s must be finite ({nV},) and r finite ({nF},)")
    cons = Constraints.empty(nE) if constraints is None else constraints
    if cons.Z.shape[1] != nE:
        raise FormShapeError(f"constraints have {cons.Z.shape[1]} columns, mesh has {nE} edges")
    has_boundary = np.asarray(mesh.is_boundary_edge).any()
    bc = boundary if has_boundary else "tangential"
    bv = np.asarray(mesh.is_boundary_vertex)
    comp_v, comp_f = np.asarray(mesh.vertex_components), np.asarray(mesh.face_components)
    comp_b = np.asarray(mesh.component_boundary_loops) > 0
    # §4.2 zero-mean corrections, where the divergence theorem constrains the data
    s0 = star0_diagonal(mesh, kind)
    div_at = ~bv if bc in ("normal", "angle") else np.ones(nV, bool)
    # the energy ‖δc − s‖²_⋆0 is bounded below only for ⋆0 > 0 where δc is measured
    check_positive(s0[div_at], f"{kind} star0 (design energy, where the divergence is measured)",
                   star_rounding(mesh, 0, kind)[div_at])
    s_in = np.where(div_at, s, 0.0)
    s_mean, shift = _zero_mean(s_in, comp_v, np.where(div_at, s0, 0.0),
                               np.ones(len(comp_b), bool) if bc == "tangential" else ~comp_b)
    s_hat = np.where(div_at, s_in - shift, 0.0)
    area = np.asarray(mesh.face_areas)
    # total curl = boundary circulation: forced to 0 only by "normal" (or on closed components)
    r_applies = np.ones(len(comp_b), bool) if bc == "normal" else ~comp_b
    tot = np.bincount(comp_f, weights=r, minlength=len(comp_b))
    A = np.bincount(comp_f, weights=area, minlength=len(comp_b))
    r_mean = np.where(r_applies, tot / A, 0.0)
    r_hat = r - r_mean[comp_f] * area
    # system: "angle" measures the divergence at interior vertices only (its boundary rows
    # are replaced by the exact angle conditions)
    lap_bc = "fisher_free" if bc == "angle" else bc
    M = hodge_laplacian_1(mesh, kind, lap_bc)
    D, _ = integrated_codifferential(mesh, kind, lap_bc)
    rhs = d1(mesh).T @ (r_hat / area) + D.T @ s_hat
    free = np.ones(nE, bool)
    if bc == "normal":
        free = ~np.asarray(mesh.is_boundary_edge)
    Zw = cons.Z.T @ diagonal(cons.weights)
    A_full = (M + (Zw @ cons.Z)).tocsr()
    b_full = rhs + Zw @ cons.values
    if bc in ("tangential", "normal") and harmonic_dimension(mesh, bc) > 0:
        _check_coverage(cons, harmonic_basis(mesh, bc, kind=kind, orthonormal=False))
    # "free": uniqueness is tested on the factored system below (the parallel fields are not
    # the whole null space off disks)
    K = A_full[free][:, free]
    b = b_full[free]
    if bc == "angle":
        Bc = _angle_rows(mesh, beta)
        # K has units 1/area (× weights), the angle rows are dimensionless: scale the rows
        # (not the condition B c = 0, only its multipliers) to the size of K, so that the
        # saddle-point LU and the residual test below behave the same in every unit of length
        bmax = np.abs(Bc.data).max(initial=0.0)
        if bmax > 0:
            Bc = Bc * (np.abs(K.data).max(initial=0.0) / bmax)
        K = sps.bmat([[K, Bc.T], [Bc, None]]).tocsr()
        b = np.concatenate([b, np.zeros(Bc.shape[0])])
    t0 = time.perf_counter()
    try:
        lu = sparse_lu(K) if bc == "angle" else spd_factor(K)
    except (RuntimeError, NotPositiveDefiniteError) as exc:  # (numerically) singular
        if bc == "free":
            raise _free_null_error(mesh, K, kind) from None
        raise SingularDesignError(f"design system is singular: {exc}") from None
    t1 = time.perf_counter()
    if bc == "free" and _smallest_eigenvalue_bound(K, lu.solve) <= FREE_NULL_RTOL:
        raise _free_null_error(mesh, K, kind)
    x = lu.solve(b)
    res = np.abs(K @ x - b).max()
    if not np.isfinite(x).all() or res > 1e-8 * max(np.abs(b).max(), 1e-300) + 1e-300:
        raise SingularDesignError(f"design system is numerically singular (residual {res:.2e})")
    out = Design(mesh, bc, kind, np.zeros(nE), s_hat, r_hat, s_mean, r_mean, cons, t1 - t0,
                 lu.solve, b, K.shape[0], free, x)
    out.c = out._lift(x)
    return out

"""Hodge–Helmholtz decomposition of face fields with mixed elements; harmonic fields.

Notes Part I §4 ("Helmholtz-Hodge decomposition", "Inadequacy of unified bases", "Mixed finite
elements", "Extracting orthogonal components", Eq. 13–14, "Boundary conditions").

``u = ∇f + J∇g + h`` with ``f`` **conforming** (hat functions, ``nV`` values) and ``g``
**non-conforming** (Crouzeix–Raviart, ``nE`` edge-midpoint values). The three parts are
orthogonal in the inner product of Eq. 7 because ``curl_e ∘ G = 0`` and ``div_v ∘ J G_cr = 0``
(on closed meshes; see the boundary conditions below).

Potentials solve the two Galerkin (least-squares) Poisson problems

* Eq. 13: ``L f = −div_v u`` (``L`` the cotan Laplacian, ``div_v`` the Galerkin vertex
  divergence, errata E1b) -- i.e. ``min_f ⟨⟨∇f − u, ∇f − u⟩⟩``;
* Eq. 14: ``L_e g = −curl_e u`` (``L_e`` the CR Laplacian of Eq. 10, ``curl_e`` of Eq. 8) --
  ``min_g ⟨⟨J∇g − u, J∇g − u⟩⟩``.

Null spaces are handled explicitly, never with an epsilon shift: in every connected component
whose potential has no Dirichlet values, the lowest-index unknown is **pinned** to 0 (the
right-hand side is consistent there, since ``1ᵀ div_v u = 1ᵀ curl_e u = 0`` per component), the
reduced SPD system is factored once with :func:`refimpl.linalg.spd_factor` (sparse Cholesky by
CHOLMOD when scikit-sparse is installed, SuperLU in symmetric mode otherwise), and the potential
is then shifted to zero lumped-area-weighted mean on that component.

Boundary conditions (meshes with boundary; ``boundary=``):

* ``"tangential"``: ``g = 0`` on boundary edges, ``f`` natural (free). Then ``J∇g`` carries no
  flux through the boundary and the harmonic part is tangent to the boundary
  (``⟨⟨h, ∇φ_i⟩⟩ = 0`` for *every* vertex, boundary included).
* ``"normal"``: ``f = 0`` on boundary vertices, ``g`` natural. Then ``∇f`` is normal to the
  boundary and so is the harmonic part (``⟨⟨h, J∇ψ_e⟩⟩ = 0`` for every edge).

In both cases the pairing ``⟨⟨∇f, J∇g⟩⟩ = ±Σ_{boundary e} g_e (f_j − f_i)`` vanishes, so the
decomposition stays orthogonal, and the harmonic space of a connected component with genus
``g`` and ``b ≥ 1`` boundary loops has dimension ``2g + b − 1 = 1 − χ`` for either choice
(derivation in chapter 01 §4; closed components: ``2g``). Leaving both potentials free on the
boundary loses orthogonality; fixing both gives a non-topological count (``nE_b − χ``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps

from ..linalg import pinned_factor
from ..linalg import principal_submatrix as _principal_submatrix  # noqa: F401  (tests)
from ..scalar import cotan_laplacian
from .frames import BoundaryConditionError, _require_mesh, check_face_field, frame_basis
from .gradients import cr_gradient_operator, gradient_operator, rotation_operator
from .operators import cr_laplacian, edge_areas, vertex_areas

__all__ = [
    "BOUNDARY_CONDITIONS",
    "HodgeDecomposition",
    "HodgeDecomposer",
    "hodge_decomposition",
    "harmonic_basis",
    "harmonic_dimension",
    "measured_harmonic_dimension",
    "unified_bases_leftover_dimension",
    "edge_components",
]

BOUNDARY_CONDITIONS = ("tangential", "normal")


def edge_components(mesh) -> np.ndarray:
    """``(nE,)`` connected-component label of each edge (that of an incident face)."""
    ef = np.asarray(mesh.edge_faces)
    face = np.where(ef[:, 0] >= 0, ef[:, 0], ef[:, 1])
    return np.asarray(mesh.face_components)[face]


class _PinnedSPD:
    """Solve ``A x = b`` for a PSD ``A`` whose kernel is the constants of each component.

    Dirichlet unknowns (``fixed``) are 0; in each component without a Dirichlet unknown the
    lowest-index unknown is pinned to 0 and the result shifted to zero ``weights``-mean. The
    reduced matrix ``A[free][:, free]`` is SPD and factored once with
    :func:`refimpl.linalg.spd_factor`; ``extract_seconds`` and ``factor.seconds`` are the wall
    times of the submatrix extraction and of the factorization.
    """

    def __init__(self, A: sps.spmatrix, fixed: np.ndarray, components: np.ndarray,
                 weights: np.ndarray):
        n = A.shape[0]
        comp = np.asarray(components)
        ncomp = int(comp.max()) + 1 if n else 0
        has_dirichlet = np.bincount(comp, weights=fixed.astype(float), minlength=ncomp) > 0
        _, first = np.unique(comp, return_index=True)
        labels = comp[first]
        pins = first[~has_dirichlet[labels]]
        self.fixed = fixed.copy()
        self.fixed[pins] = True
        self.free = np.flatnonzero(~self.fixed)
        self.components = comp
        self.shift = ~has_dirichlet  # components whose potential is defined up to a constant
        self.weights = weights
        self.ncomp = ncomp
        self.n = n
        self.pins = pins
        pf = pinned_factor(A, self.fixed)
        self.extract_seconds = pf.extract_seconds
        self.factor = pf.factor
        self._pinned = pf

    def solve(self, b: np.ndarray) -> np.ndarray:
        x = self._pinned.solve(b)
        w = self.weights
        num = np.bincount(self.components, weights=w * x, minlength=self.ncomp)
        den = np.bincount(self.components, weights=w, minlength=self.ncomp)
        mean = np.where(self.shift, num / np.where(den > 0, den, 1.0), 0.0)
        return x - mean[self.components]


@dataclass(frozen=True)
class HodgeDecomposition:
    """Result of :func:`hodge_decomposition`: ``u = gradient + rotated_gradient + harmonic``.

    Attributes
    ----------
    gradient : (nF, 3) ``∇f`` (curl-free; Eq. 13)
    rotated_gradient : (nF, 3) ``J∇g`` (divergence-free; Eq. 14)
    harmonic : (nF, 3) ``h = u − ∇f − J∇g``
    f : (nV,) conforming potential (units of u × length), zero-mean or Dirichlet
    g : (nE,) Crouzeix–Raviart potential at edge midpoints, zero-mean or Dirichlet
    boundary : "closed", "tangential" or "normal"
    """

    gradient: np.ndarray
    rotated_gradient: np.ndarray
    harmonic: np.ndarray
    f: np.ndarray
    g: np.ndarray
    boundary: str


class HodgeDecomposer:
    """Factor the two Poisson systems of Eq. 13/14 once; decompose many fields.

    Parameters
    ----------
    mesh : TriMesh
    boundary : {"tangential", "normal"} or None
        Boundary condition (module docstring). Ignored on closed meshes; on meshes with
        boundary ``None`` means ``"tangential"``.

    The cost is dominated by the two sparse SPD factorizations (:func:`refimpl.linalg.spd_factor`:
    the cotan Laplacian with ``nV`` unknowns and the CR Laplacian with ``nE`` unknowns, less the
    pinned or Dirichlet ones). ``timings`` holds the wall-clock seconds of the set-up steps:
    ``assembly`` (G, G_cr, J and the two Laplacians), ``extract`` (both reduced submatrices),
    ``factor_f`` and ``factor_g``; ``backend`` names the factorization backend.
    """

    def __init__(self, mesh, boundary: str | None = None):
        import time

        _require_mesh(mesh)
        has_boundary = bool(np.asarray(mesh.is_boundary_edge).any())
        if boundary is not None and boundary not in BOUNDARY_CONDITIONS:
            raise BoundaryConditionError(
                f"unknown boundary condition {boundary!r}; expected one of {BOUNDARY_CONDITIONS}")
        if not has_boundary:
            boundary = "closed"
        elif boundary is None:
            boundary = "tangential"
        self.mesh = mesh
        self.boundary = boundary
        t0 = time.perf_counter()
        self.G = gradient_operator(mesh)
        self.Gcr = cr_gradient_operator(mesh)
        self.J = rotation_operator(mesh)
        self.areas3 = np.repeat(np.asarray(mesh.face_areas, dtype=np.float64), 3)
        L, Le = cotan_laplacian(mesh), cr_laplacian(mesh)
        wv, we = vertex_areas(mesh), edge_areas(mesh)
        t_assembly = time.perf_counter() - t0
        nV, nE = int(mesh.V.shape[0]), int(mesh.edges.shape[0])
        f_fixed = np.asarray(mesh.is_boundary_vertex).copy() if boundary == "normal" else np.zeros(nV, bool)
        g_fixed = np.asarray(mesh.is_boundary_edge).copy() if boundary == "tangential" else np.zeros(nE, bool)
        self._f = _PinnedSPD(L, f_fixed, np.asarray(mesh.vertex_components), wv)
        self._g = _PinnedSPD(Le, g_fixed, edge_components(mesh), we)
        fac = [p.factor for p in (self._f, self._g)]
        self.backend = next((x.backend for x in fac if x is not None), None)
        self.timings = {"assembly": t_assembly,
                        "extract": self._f.extract_seconds + self._g.extract_seconds,
                        "factor_f": fac[0].seconds if fac[0] is not None else 0.0,
                        "factor_g": fac[1].seconds if fac[1] is not None else 0.0}

    def potentials(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(f, g)`` for a validated ``(nF, 3)`` field (Eq. 13, Eq. 14)."""
        mu = self.areas3 * u.reshape(-1)
        rhs_f = self.G.T @ mu  # = −div_v u
        rhs_g = -(self.Gcr.T @ (self.areas3 * (self.J @ u.reshape(-1))))  # = −curl_e u
        return self._f.solve(rhs_f), self._g.solve(rhs_g)

    def decompose(self, u, *, tangent_tol: float | None = 1e-9) -> HodgeDecomposition:
        """Decompose ``u`` ``(nF, 3)`` (tangent world vectors) into its three parts."""
        u = check_face_field(self.mesh, u, tangent_tol=tangent_tol)
        f, g = self.potentials(u)
        grad = (self.G @ f).reshape(-1, 3)
        rot = (self.J @ (self.Gcr @ g)).reshape(-1, 3)
        return HodgeDecomposition(grad, rot, u - grad - rot, f, g, self.boundary)

    def harmonic_part(self, u: np.ndarray) -> np.ndarray:
        f, g = self.potentials(u)
        return u - (self.G @ f).reshape(-1, 3) - (self.J @ (self.Gcr @ g)).reshape(-1, 3)


def hodge_decomposition(mesh, u, *, boundary: str | None = None,
                        tangent_tol: float | None = 1e-9) -> HodgeDecomposition:
    """Hodge–Helmholtz decomposition ``u = ∇f + J∇g + h`` (notes Part I §4, Eq. 13–14).

    Parameters
    ----------
    mesh : TriMesh
    u : array_like, shape (nF, 3)
        Face field as world vectors in the face planes (any units).
    boundary : {"tangential", "normal"} or None
        Boundary condition on meshes with boundary (module docstring); default "tangential".
    tangent_tol : float or None
        Tangency tolerance for ``u`` (see :func:`refimpl.face.check_face_field`).

    Returns
    -------
    HodgeDecomposition
        ``gradient``, ``rotated_gradient``, ``harmonic`` (each (nF, 3), units of u), the
        conforming potential ``f`` (nV,) and the Crouzeix–Raviart potential ``g`` (nE,). The
        three parts are mutually orthogonal in Eq. 7; ``harmonic`` is divergence-free per vertex
        and curl-free per edge.

    Raises
    ------
    FieldShapeError, NonFiniteFieldError, NonTangentFieldError, BoundaryConditionError
    """
    return HodgeDecomposer(mesh, boundary).decompose(u, tangent_tol=tangent_tol)


def harmonic_dimension(mesh, boundary: str | None = None) -> int:
    """Dimension of the harmonic face fields from topology alone (notes Part I §4, errata E9):
    ``Σ_c 2 g_c`` over closed components plus ``Σ_c (2 g_c + b_c − 1)`` over components with
    ``b_c ≥ 1`` boundary loops, for either boundary condition — the same number as
    :func:`refimpl.edge.harmonic_dimension`. ``boundary`` is validated and otherwise unused.
    :func:`measured_harmonic_dimension` finds it numerically."""
    if boundary is not None and boundary not in BOUNDARY_CONDITIONS:
        raise BoundaryConditionError(f"unknown boundary condition {boundary!r}")
    chi = np.asarray(mesh.component_euler_characteristic)
    b = np.asarray(mesh.component_boundary_loops)
    return int(np.sum(np.where(b > 0, 1 - chi, 2 - chi)))


def _random_tangent_fields(mesh, k: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    c = rng.standard_normal((k, int(mesh.F.shape[0]), 2))
    return np.einsum("kfa,fac->kfc", c, mesh.face_frames)


def _harmonic_sample(mesh, boundary, n_samples, seed):
    dec = HodgeDecomposer(mesh, boundary)
    U = _random_tangent_fields(mesh, n_samples, seed)
    H = np.stack([dec.harmonic_part(dec.harmonic_part(u)) for u in U])  # twice: kill round-off
    a = np.asarray(mesh.face_areas)
    flat = (H * np.sqrt(a)[None, :, None]).reshape(n_samples, -1)
    energy = float(np.einsum("kfc,kfc,f->", U, U, a)) / n_samples
    return H, flat, energy


def measured_harmonic_dimension(mesh, boundary: str | None = None, *, n_extra: int = 4,
                                seed: int = 0, rel_tol: float = 1e-10) -> tuple[int, np.ndarray]:
    """Numerical dimension of the discrete harmonic space, found without using the answer
    (:func:`harmonic_dimension` is the topological count it should equal).

    Projects ``harmonic_dimension + n_extra`` random tangent fields onto the harmonic space (twice) and
    counts the eigenvalues of their Eq. 7 Gram matrix above ``rel_tol`` × the mean sample
    energy. The count saturates at the true dimension as long as it is below the sample size.

    Returns ``(dimension, eigenvalues / mean sample energy)`` (descending).
    """
    k = harmonic_dimension(mesh, boundary) + n_extra
    _, flat, energy = _harmonic_sample(mesh, boundary, k, seed)
    ev = np.linalg.eigvalsh(flat @ flat.T)[::-1] / energy
    return int(np.sum(ev > rel_tol)), ev


def harmonic_basis(mesh, boundary: str | None = None, *, seed: int = 0,
                   rel_tol: float = 1e-10) -> np.ndarray:
    """L2-orthonormal basis of the discrete harmonic face fields (notes Part I §4).

    Returns
    -------
    numpy.ndarray, shape (k, nF, 3)
        World vectors; ``Σ_t |t| ⟨h_a, h_b⟩_t = δ_ab`` (Eq. 7), so units 1/length. ``k`` is the
        numerically found dimension: ``2g`` on a closed mesh of genus ``g``, ``2g + b − 1`` per
        component with ``b`` boundary loops (both boundary conditions). Every ``h`` satisfies
        ``div_v h = 0`` and ``curl_e h = 0`` (with the rows of Dirichlet unknowns dropped on a
        mesh with boundary). The basis is unique up to an orthogonal transform (the sampling is
        seeded, so the result is deterministic).
    """
    k = harmonic_dimension(mesh, boundary) + 4
    H, flat, energy = _harmonic_sample(mesh, boundary, k, seed)
    w, Q = np.linalg.eigh(flat @ flat.T)
    w, Q = w[::-1], Q[:, ::-1]
    keep = w / energy > rel_tol
    coeff = Q[:, keep] / np.sqrt(w[keep])[None, :]
    basis = np.einsum("ka,kfc->afc", coeff, H)
    # one Gram–Schmidt pass in Eq. 7 to reach orthonormality at round-off level
    a = np.asarray(mesh.face_areas)
    B = (basis * np.sqrt(a)[None, :, None]).reshape(basis.shape[0], 3 * mesh.n_faces)
    Qb, R = np.linalg.qr(B.T)
    sign = np.sign(np.diag(R))
    sign[sign == 0] = 1.0
    Qb = Qb * sign[None, :]
    return (Qb.T.reshape(basis.shape) / np.sqrt(a)[None, :, None]).copy()


def unified_bases_leftover_dimension(mesh, basis: str = "conforming", *,
                                     max_faces: int = 4000) -> dict:
    """Dimension of the face fields orthogonal to both ``∇S`` and ``J∇S`` for one scalar space
    ``S`` used for both potentials (notes Part I §4, "Inadequacy of unified bases").

    ``basis``: ``"conforming"`` (hats for both), ``"nonconforming"`` (CR for both) or ``"mixed"``
    (hats for ``f``, CR for ``g``). Computed by a dense rank of ``[∇S, J∇S]`` in frame
    coordinates, so only for small meshes (``nF ≤ max_faces``). Returns a dict with ``rank``,
    ``leftover = 2 nF − rank``, ``sum_of_dimensions`` (``dim ∇S + dim J∇S``) and ``overlap``
    (``sum_of_dimensions − rank``: the dimension of ``∇S ∩ J∇S``).
    """
    _require_mesh(mesh)
    nF = int(mesh.F.shape[0])
    if nF > max_faces:
        raise ValueError(f"dense rank needs nF <= {max_faces}, got {nF}")
    B = frame_basis(mesh)
    G, Gcr, J = gradient_operator(mesh), cr_gradient_operator(mesh), rotation_operator(mesh)
    if basis == "conforming":
        first, second = G, J @ G
    elif basis == "nonconforming":
        first, second = Gcr, J @ Gcr
    elif basis == "mixed":
        first, second = G, J @ Gcr
    else:
        raise ValueError(f"basis must be 'conforming', 'nonconforming' or 'mixed', got {basis!r}")
    blocks = [(B.T @ X).toarray() for X in (first, second)]
    ranks = [np.linalg.matrix_rank(X) for X in blocks]
    rank = int(np.linalg.matrix_rank(np.hstack(blocks)))
    return {"basis": basis, "rank": rank, "leftover": 2 * nF - rank,
            "sum_of_dimensions": int(sum(ranks)), "overlap": int(sum(ranks) - rank),
            "n_faces": nF, "n_vertices": int(mesh.V.shape[0]), "n_edges": int(mesh.edges.shape[0])}

"""Face-based n-RoSy / n-direction fields and n-polyvector fields: representations, matching,
singularity indices (Poincaré–Hopf) and the smoothest field.

Notes Part I §5 ("N-RoSy fields", "N-polyvector fields") and §6 ("Smoothness evaluation",
singularity indices, Poincaré–Hopf); Knöppel et al. 2013 (the smoothest field as an eigenvector;
face version here); Diamanti et al. 2014 (polyvectors).

Representations (all per face, complex numbers in the face frames of ``mesh.face_frames``):

* **representative vector** ``z`` (or the world vector ``u``, (nF, 3)): one of the n vectors
  ``z e^{2πik/n}`` of the n-RoSy;
* **power representation** ``w = z^n`` — single-valued, so the n vectors become one and the
  transport across a dual edge is ``exp(i n ρ_e)`` (:mod:`.connection`);
* **polyvector** coefficients ``c`` of the monic polynomial
  ``p(x) = Π_k (x − z_k) = x^n + c_{n−1} x^{n−1} + … + c_0``, stored as (nF, n) complex with
  column ``k`` holding ``c_k``. An n-RoSy is the polyvector ``c_0 = −w``, other ``c_k = 0``.
  Transport multiplies ``c_k`` by ``exp(i (n − k) ρ_e)`` (every root rotates by ``ρ_e``).

Singularity index (notes §6). For a dual edge ``L → R`` the *deviation* of the field from
parallel transport is ``δ_e = wrap(arg w_R − arg w_L − n ρ_e)`` in ``(−π, π]`` (n times the
angle between the transported representative and the nearest representative in ``R``). Around
the counter-clockwise face loop of an interior vertex ``v``,
``index_v = ((d0ᵀ δ)_v + n κ_v) / (2π n)``, an integer multiple of ``1/n`` (``κ_v`` the angle
defect). Positive = the field turns counter-clockwise, seen from outside, as one walks
counter-clockwise around ``v`` (a source or a vortex is ``+1``).

*Boundary convention.* Boundary vertices have open fans and carry no index (reported as
``Fraction(0)``). Every dual edge enters ``d0ᵀ`` with ``+1`` at one endpoint and ``−1`` at the
other, so ``Σ_v (d0ᵀδ)_v = 0`` and, with ``Σ_v κ_v = 2πχ`` (``κ_v = π − Σθ`` on the boundary),
``Σ_{v interior} index_v = χ − W``, ``W = Σ_{v ∈ ∂M} ((d0ᵀδ)_v + n κ_v)/(2πn)``
(:func:`boundary_winding`; W is the turning of the boundary relative to the field; for a
constant field on a flat disk W = 1). On closed meshes ``Σ index = χ`` (Poincaré–Hopf).
"""

from __future__ import annotations

import itertools
from fractions import Fraction

import numpy as np
import scipy.sparse as sps

from ..geometry import star_rounding
from ..linalg import (count_eigenvalues_below, diag_csr, shift_invert_operator,
                      smallest_eigenpairs)
from .connection import (FaceConnectionError, interior_edges,
                         levi_civita_connection, vertex_incidence, wrap_angle)
from .frames import FaceFieldError, FieldShapeError, _require_mesh, check_face_field, from_complex, to_complex

__all__ = [
    "SingularFieldError",
    "check_symmetry",
    "to_power",
    "from_power",
    "rosy_vectors",
    "polyvector_from_roots",
    "polyvector_roots",
    "rosy_to_polyvector",
    "polyvector_transport",
    "polyvector_smoothness",
    "rosy_matching",
    "polyvector_matching",
    "deviation_angles",
    "index_numerators",
    "singularity_index",
    "boundary_winding",
    "dual_edge_weights",
    "nfield_energy",
    "smoothest_field",
    "nfield_spectrum",
]


class SingularFieldError(FaceFieldError):
    """The field vanishes on some faces, where its direction (and so any index) is undefined."""


def check_symmetry(n) -> int:
    """Validate the symmetry order: a Python/numpy int ``n ≥ 1``; raise ``ValueError`` otherwise."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be an int >= 1, got {n!r}")
    return int(n)


def _complex_field(mesh, field) -> np.ndarray:
    arr = np.asarray(field)
    if arr.shape == (mesh.n_faces,) and np.iscomplexobj(arr):
        if not np.isfinite(arr).all():
            raise FaceFieldError("field has non-finite values")
        return arr.astype(np.complex128)
    return to_complex(mesh, check_face_field(mesh, arr, name="field"))


def to_power(mesh, field, n: int) -> np.ndarray:
    """Power representation ``w = z^n`` (nF,) complex of a field given as (nF, 3) world vectors or
    (nF,) complex representatives. Units: length^n. Any of the n representatives gives the same
    ``w`` (§5)."""
    n = check_symmetry(n)
    return _complex_field(mesh, field) ** n


def from_power(mesh, w, n: int, *, unit: bool = False) -> np.ndarray:
    """The representative world vector (nF, 3) of ``w``: ``|w|^{1/n} exp(i arg(w)/n)`` in the
    face frame (principal root; ``unit=True`` normalizes to an n-direction field)."""
    n = check_symmetry(n)
    w = np.asarray(w)
    if w.shape != (mesh.n_faces,):
        raise FieldShapeError(f"w must have shape (nF,) = ({mesh.n_faces},), got {w.shape}")
    mag = np.ones(len(w)) if unit else np.abs(w) ** (1.0 / n)
    return from_complex(mesh, mag * np.exp(1j * np.angle(w) / n))


def rosy_vectors(mesh, field, n: int) -> np.ndarray:
    """All n vectors of the n-RoSy (§5, the set ``{u e^{2πij/n}}``): (nF, n, 3) world vectors."""
    n = check_symmetry(n)
    z = _complex_field(mesh, field)
    roots = z[:, None] * np.exp(2j * np.pi * np.arange(n) / n)[None, :]
    fr = np.asarray(mesh.face_frames)
    return roots.real[:, :, None] * fr[:, None, 0] + roots.imag[:, :, None] * fr[:, None, 1]


def polyvector_from_roots(roots) -> np.ndarray:
    """Coefficients (nF, n) complex of ``Π_k (x − z_k)`` (monic; column k = ``c_k``) from the
    roots (nF, n) complex (Diamanti et al. 2014; notes §5 "N-polyvector fields")."""
    r = np.asarray(roots, dtype=np.complex128)
    if r.ndim != 2 or r.shape[1] < 1:
        raise FieldShapeError(f"roots must have shape (nF, n), got {r.shape}")
    nF, n = r.shape
    c = np.zeros((nF, n + 1), dtype=np.complex128)  # c[:, k] = coefficient of x^k
    c[:, 0] = 1.0
    for k in range(n):  # multiply by (x − r_k): n steps, each over all faces
        shifted = np.zeros_like(c)
        shifted[:, 1:] = c[:, :-1]
        c = shifted - r[:, k:k + 1] * c
    return c[:, :n]


def polyvector_roots(coeffs) -> np.ndarray:
    """Roots (nF, n) complex of the monic polynomials with coefficients (nF, n) (companion
    matrices, batched eigenvalues; the root order is LAPACK's)."""
    c = np.asarray(coeffs, dtype=np.complex128)
    if c.ndim != 2 or c.shape[1] < 1:
        raise FieldShapeError(f"coeffs must have shape (nF, n), got {c.shape}")
    nF, n = c.shape
    C = np.zeros((nF, n, n), dtype=np.complex128)
    C[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    C[:, :, n - 1] = -c
    return np.linalg.eigvals(C)


def rosy_to_polyvector(mesh, field, n: int) -> np.ndarray:
    """The n-RoSy as an n-polyvector: ``p(x) = x^n − z^n`` (``c_0 = −w``, others 0), (nF, n)."""
    w = to_power(mesh, field, n)
    c = np.zeros((mesh.n_faces, n), dtype=np.complex128)
    c[:, 0] = -w
    return c


def polyvector_transport(mesh, coeffs, adjustment=None) -> np.ndarray:
    """Coefficients (nEi, n) of the polyvector of each dual edge's left face transported into its
    right face: ``c_k ↦ exp(i(n − k)(ρ_e + φ_e)) c_k`` (all roots rotate by ``ρ_e + φ_e``)."""
    c = np.asarray(coeffs, dtype=np.complex128)
    if c.ndim != 2 or c.shape[0] != mesh.n_faces:
        raise FieldShapeError(f"coeffs must have shape (nF, n), got {c.shape}")
    n = c.shape[1]
    rho = levi_civita_connection(mesh)
    if adjustment is not None:
        rho = rho + np.asarray(adjustment, dtype=np.float64)
    ef = np.asarray(mesh.edge_faces)[interior_edges(mesh)]
    return c[ef[:, 0]] * np.exp(1j * np.outer(rho, n - np.arange(n)))


def polyvector_smoothness(mesh, coeffs) -> float:
    """Diamanti et al. 2014's coefficient smoothness ``Σ_e w_e Σ_k |c_k,R − T_e c_k,L|²`` with the
    dual-edge weights of :func:`dual_edge_weights` (units: coefficient² ; for an n-RoSy it is the
    energy of its power representation, :func:`nfield_energy`)."""
    c = np.asarray(coeffs, dtype=np.complex128)
    ef = np.asarray(mesh.edge_faces)[interior_edges(mesh)]
    diff = c[ef[:, 1]] - polyvector_transport(mesh, c)
    return float(dual_edge_weights(mesh) @ (np.abs(diff) ** 2).sum(axis=1))


def deviation_angles(mesh, field, n: int, adjustment=None) -> np.ndarray:
    """(nEi,) radians in ``(−π, π]``: ``δ_e = wrap(arg w_R − arg w_L − n(ρ_e + φ_e))``, n times the
    angle from the transported representative to the nearest representative (module docstring).
    Raises :class:`SingularFieldError` if the field vanishes on a face."""
    n = check_symmetry(n)
    z = _complex_field(mesh, field)
    zero = np.flatnonzero(z == 0)
    if len(zero):
        raise SingularFieldError(f"field vanishes on {len(zero)} faces (e.g. {zero[:8].tolist()})"
                                 "; its direction there is undefined")
    rho = levi_civita_connection(mesh)
    if adjustment is not None:
        rho = rho + np.asarray(adjustment, dtype=np.float64)
    ef = np.asarray(mesh.edge_faces)[interior_edges(mesh)]
    a = np.angle(z)
    return wrap_angle(n * (a[ef[:, 1]] - a[ef[:, 0]] - rho))


def rosy_matching(mesh, field, n: int) -> np.ndarray:
    """(nEi,) int64 in ``[0, n)``: the matching (period jump) across each dual edge — the ``m``
    such that the transported representative ``exp(iρ_e) z_L`` turned by ``2πm/n`` is the
    representative of ``R`` nearest to ``z_R``. Vector ``k`` of ``L`` (``z_L e^{2πik/n}``) is then
    matched to vector ``k − m mod n`` of ``R`` (:func:`polyvector_matching` gives that shift)."""
    n = check_symmetry(n)
    z = _complex_field(mesh, field)
    ef = np.asarray(mesh.edge_faces)[interior_edges(mesh)]
    gap = np.angle(z[ef[:, 1]]) - np.angle(z[ef[:, 0]]) - levi_civita_connection(mesh)
    return np.mod(np.rint(gap * n / (2 * np.pi)).astype(np.int64), n)


def polyvector_matching(mesh, roots, *, chunk: int = 4096) -> np.ndarray:
    """(nEi, n) int64 permutations: ``perm[e, k]`` is the root of ``R`` matched to root ``k`` of
    ``L`` after transport, minimizing ``Σ_k |ẑ_R,perm(k) − e^{iρ} ẑ_L,k|²`` over unit directions
    ``ẑ`` (brute force over the n! permutations, n ≤ 6)."""
    r = np.asarray(roots, dtype=np.complex128)
    if r.ndim != 2 or r.shape[0] != mesh.n_faces:
        raise FieldShapeError(f"roots must have shape (nF, n), got {r.shape}")
    n = r.shape[1]
    if n > 6:
        raise ValueError("polyvector_matching enumerates permutations; n ≤ 6")
    if (r == 0).any():
        raise SingularFieldError("a polyvector root vanishes; its direction is undefined")
    u = r / np.abs(r)
    ef = np.asarray(mesh.edge_faces)[interior_edges(mesh)]
    src = u[ef[:, 0]] * np.exp(1j * levi_civita_connection(mesh))[:, None]
    dst = u[ef[:, 1]]
    perms = np.array(list(itertools.permutations(range(n))), dtype=np.int64)  # (P, n)
    out = np.empty((len(ef), n), dtype=np.int64)
    for s in range(0, len(ef), chunk):  # chunks bound the (chunk, P, n) temporary
        a, b = src[s:s + chunk], dst[s:s + chunk]
        cost = (np.abs(b[:, perms] - a[:, None, :]) ** 2).sum(axis=2)
        out[s:s + chunk] = perms[np.argmin(cost, axis=1)]
    return out


def index_numerators(mesh, field, n: int, adjustment=None) -> np.ndarray:
    """(nV,) int64: ``n × index_v`` (module docstring), 0 at boundary vertices. Asserts the
    per-vertex sum is integral to 1e-6 (it is up to round-off by construction)."""
    n = check_symmetry(n)
    delta = deviation_angles(mesh, field, n, adjustment)
    kappa = np.asarray(mesh.angle_defects)
    if adjustment is not None:  # index w.r.t. the adjusted connection: its curvature
        kappa = kappa + vertex_incidence(mesh) @ np.asarray(adjustment, dtype=np.float64)
    x = (vertex_incidence(mesh) @ delta + n * kappa) / (2 * np.pi)
    bv = np.asarray(mesh.is_boundary_vertex)
    x[bv] = 0.0
    k = np.rint(x)
    err = np.abs(x - k).max(initial=0.0)
    if err > 1e-6:
        raise AssertionError(f"index numerators not integral (max deviation {err:.3g})")
    return k.astype(np.int64)


def singularity_index(mesh, field, n: int = 1) -> np.ndarray:
    """Singularity index of the face-based n-direction field at each vertex (notes Part I §6).

    Parameters
    ----------
    field : (nF, 3) world vectors (tangent), the representative vector of the n-field, or (nF,)
        complex representatives in the face frames. Only directions matter.
    n : int ≥ 1.

    Returns
    -------
    (nV,) object array of :class:`fractions.Fraction`, multiples of ``1/n`` (an index of 1/4 is
    ``Fraction(1, 4)``). ``index_v = ((d0ᵀδ)_v + nκ_v)/(2πn)`` (module docstring); positive =
    counter-clockwise turning; boundary vertices ``Fraction(0)`` (boundary convention in the
    module docstring). ``Σ_v index_v = χ`` on closed meshes (Poincaré–Hopf).

    Raises
    ------
    ValueError (bad n), FieldShapeError / NonTangentFieldError, SingularFieldError (zero vector).
    """
    k = np.asarray(index_numerators(mesh, field, n))
    # one Fraction per distinct value (a handful), shared by reference (Fractions are immutable)
    values, inverse = np.unique(k, return_inverse=True)
    distinct = np.empty(len(values), dtype=object)
    distinct[:] = [Fraction(int(a), int(n)) for a in values]
    return distinct[inverse.reshape(-1)]


def boundary_winding(mesh, field, n: int = 1) -> float:
    """``W = Σ_{v ∈ ∂M} ((d0ᵀδ)_v + nκ_v)/(2πn)`` (dimensionless; module docstring), so that
    ``Σ_{interior} index = χ − W`` exactly; 0 on closed meshes."""
    n = check_symmetry(n)
    x = (vertex_incidence(mesh) @ deviation_angles(mesh, field, n)
         + n * np.asarray(mesh.angle_defects)) / (2 * np.pi * n)
    return float(x[np.asarray(mesh.is_boundary_vertex)].sum())


def dual_edge_weights(mesh) -> np.ndarray:
    """(nEi,) float64, dimensionless: the DEC weight of each dual edge, ``|e| / |e*| =
    2 / (cot α + cot β)`` (the inverse of the circumcentric primal ⋆1; ``|e*|`` is the distance
    between the two circumcentres on the unfolded hinge). ``Σ_e w_e |Δψ_e|²`` then approximates
    ``∫ |∇ψ|² dA`` for face values ``ψ`` sampled at circumcentres. Raises
    :class:`FaceConnectionError` when ``cot α + cot β ≤ 0`` (a non-Delaunay edge: the circumcentres
    are in the wrong order, the weight is negative and the energy indefinite) or is zero to
    rounding (a cyclic hinge: the two circumcentres coincide, the weight is infinite). The
    remedy is the intrinsic Delaunay triangulation of the same surface,
    :func:`refimpl.intrinsic_delaunay` (or :func:`refimpl.intrinsic.smoothest_field`, which
    solves there and reads the field back); the uniform weights converge to another energy
    (errata E51)."""
    _require_mesh(mesh)
    ie = interior_edges(mesh)
    s = np.zeros(mesh.n_edges)
    np.add.at(s, np.asarray(mesh.face_edges).ravel(), np.asarray(mesh.cotangents).ravel())
    s = s[ie]
    bad = np.flatnonzero(s <= 1e-12)
    if len(bad):
        tol = 2.0 * star_rounding(mesh, 1)[ie[bad]]
        neg = np.flatnonzero(s[bad] < -tol)
        zero = len(bad) - len(neg)
        msg = (f"{len(bad)} interior edges are not locally Delaunay (cot α + cot β ≤ 0: "
               f"{len(neg)} negative, {zero} zero to rounding; e.g. edge {ie[bad[0]]}); the "
               "dual-edge weight |e|/|e*| does not exist there.")
        if len(neg):
            msg += (" refimpl.intrinsic_delaunay(mesh) gives the intrinsic Delaunay mesh of the "
                    "same surface, where the negative ones are gone "
                    "(refimpl.intrinsic.smoothest_field solves there and reads the field back "
                    "on this mesh).")
        if zero:
            msg += (" The zero ones are cocircular hinges (the two circumcentres coincide, the "
                    "weight is infinite in every triangulation of those vertices): the "
                    "face-based DEC energy is undefined there; the edge-based (refimpl.edge) or "
                    "vertex-based (refimpl.vertex) fields are defined.")
        raise FaceConnectionError(msg)
    return 2.0 / s


def _weights(mesh, weights):
    if isinstance(weights, str):
        if weights == "circumcentric":
            return dual_edge_weights(mesh)
        if weights == "uniform":
            return np.ones(len(interior_edges(mesh)))
        raise ValueError(f"weights must be 'circumcentric' (the DEC weights |e|/|e*|), "
                         f"'uniform' or an array, got {weights!r}")
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (len(interior_edges(mesh)),) or not np.all(w > 0):
        raise ValueError("weights must be positive, one per dual edge")
    return w


def _twisted_difference(mesh, n, adjustment=None) -> sps.csr_matrix:
    """(nEi, nF) complex CSR: ``(D_n w)_e = w_R − exp(i n(ρ_e + φ_e)) w_L``."""
    ie = interior_edges(mesh)
    ef = np.asarray(mesh.edge_faces)[ie]
    rho = levi_civita_connection(mesh)
    if adjustment is not None:
        rho = rho + np.asarray(adjustment, dtype=np.float64)
    nEi = len(ie)
    data = np.stack([-np.exp(1j * n * rho), np.ones(nEi, dtype=np.complex128)], 1).reshape(-1)
    return sps.csr_matrix((data, ef.reshape(-1), np.arange(0, 2 * nEi + 1, 2)),
                          shape=(nEi, mesh.n_faces))


def nfield_energy(mesh, n: int, *, weights="circumcentric", adjustment=None) -> sps.csr_matrix:
    """The face n-field energy matrix ``A = D_nᴴ diag(w) D_n``, (nF, nF) complex Hermitian PSD:
    ``wᴴ A w = Σ_e w_e |w_R − e^{inρ_e} w_L|²`` ≈ ``∫|∇ψ|² dA`` of the power field ``ψ``
    (Knöppel et al. 2013, face version; dimensionless for dimensionless ``w``). With ``n = 0``
    it is the dual (circumcentric) scalar Laplacian on faces."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be an int >= 0, got {n!r}")
    D = _twisted_difference(mesh, int(n), adjustment)
    W = diag_csr(_weights(mesh, weights))
    return (D.conj().T @ W @ D).tocsr()


def smoothest_field(mesh, n: int = 1, *, weights="circumcentric", k: int = 1,
                    return_all: bool = False):
    """The smoothest face-based n-direction field (Knöppel et al. 2013, face version; notes §6
    "Optimizing smooth vector fields"): the eigenvector of the smallest generalized eigenvalue of
    ``A w = λ M w`` with ``A`` = :func:`nfield_energy` and ``M = diag(|t|)`` (Eq. 7 mass) acting on
    the power representation ``w``.

    Shift-invert Lanczos about ``σ = −1/area`` (``A − σM`` is positive definite although ``A`` can
    be singular, e.g. flat tori). ``λ`` has units 1/length²; on the unit sphere it tends to
    ``n`` (``λ = l(l+1) − n²``, l ≥ n, multiplicity 2l+1; the next cluster is ``3n + 2``).

    Returns
    -------
    (field, eigenvalue): ``field`` (nF, 3) **unit** world vectors, the principal n-th root of
    ``w`` in each face frame (the representative vector of the n-direction field);
    ``eigenvalue`` float. With ``k > 1`` and ``return_all=True``: ``(W, λ)`` with ``W`` (nF, k)
    complex power fields, ``λ`` (k,) ascending. Raises ``ValueError`` for bad ``n``/``k``,
    :class:`SingularFieldError` if the eigenvector vanishes on a face.

    On an intrinsic mesh (e.g. :func:`refimpl.intrinsic_delaunay`, the remedy where the DEC
    weights do not exist) the connection is taken in the face layouts and there are no world
    vectors: use ``return_all=True`` (power fields in the layout frames), or
    :func:`refimpl.intrinsic.smoothest_field`, which reads the field back on the input mesh.
    """
    n = check_symmetry(n)
    nF = mesh.n_faces
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1 or k > nF - 2:
        raise ValueError(f"k must be an int in [1, nF − 2], got {k!r}")
    A = nfield_energy(mesh, n, weights=weights)
    area = np.asarray(mesh.face_areas, dtype=np.float64)
    M = diag_csr(area, np.complex128)
    sigma = -1.0 / float(area.sum())
    v0 = np.random.default_rng(0).standard_normal(nF).astype(np.complex128)
    kk = min(max(k + 2, 6), nF - 2)
    lam, X = smallest_eigenpairs(A, M, sigma, kk, v0=v0, tol=1e-12)
    lam, X = lam[:k], X[:, :k]
    if return_all:
        return X, lam
    w = X[:, 0]
    if np.any(w == 0):
        raise SingularFieldError("the smoothest power field vanishes on some faces")
    return from_power(mesh, w, n, unit=True), float(lam[0])


def nfield_spectrum(mesh, n: int, k: int, *, weights="circumcentric") -> np.ndarray:
    """The ``k`` smallest eigenvalues (ascending, 1/length²) of ``A w = λ M w`` (see
    :func:`smoothest_field`), guarded against Lanczos missing members of a nearly degenerate
    multiplet: ``k + 4`` values are computed, and the number below the midpoint between the
    k-th and (k+1)-th is verified by an inertia count; on a mismatch the solve is repeated with
    a new start vector and a larger Krylov space (``RuntimeError`` after three attempts)."""
    n = check_symmetry(n)
    nF = mesh.n_faces
    A = nfield_energy(mesh, n, weights=weights).tocsc()
    area = np.asarray(mesh.face_areas, dtype=np.float64)
    M = diag_csr(area, np.complex128).tocsc()
    kk = k + 4
    if kk >= nF - 1:
        raise ValueError(f"mesh too small ({nF} faces) for {k} eigenvalues")
    counts = []
    sigma = -1.0 / area.sum()
    opinv = shift_invert_operator(A, M, sigma)[0]
    for attempt, f in enumerate((2, 3, 4)):
        v0 = np.random.default_rng(attempt).standard_normal(nF).astype(np.complex128)
        lam = smallest_eigenpairs(A, M, sigma, kk, v0=v0, opinv=opinv, tol=1e-12,
                                  ncv=min(nF - 1, f * kk + 1), vectors=False)
        tau = 0.5 * (lam[k - 1] + lam[k])
        # the cut must fall in a gap; the floor 1/area keeps the test in units of 1/length²
        gap = lam[k] - lam[k - 1] > 1e-6 * max(abs(lam[k]), 1.0 / area.sum())
        counts.append(count_eigenvalues_below(A, M, tau) if gap else -1)
        if counts[-1] == k:
            return lam[:k]
    raise RuntimeError(f"eigsh kept missing eigenvalues: inertia counts {counts}, expected {k}")

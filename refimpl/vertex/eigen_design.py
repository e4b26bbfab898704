"""The notes' eigen-based design with ∂/∂̄ singularity constraints (Part III §4.1–§4.3, Fig. 15).

This is the *soft* route of the notes (after Liu, Tong, De Goes, Desbrun 2016, "Discrete
connection and covariant derivative for vector field analysis and design", ACM TOG 35(3)),
next to the trivial-connection route of :mod:`refimpl.vertex.design`. Everything is a
generalized eigenproblem ``A' x = λ B x`` for the smallest eigenpair, in **real** unknowns
``x = [Re u; Im u]`` (2 nV): the orientation and stroke terms below are real-linear in ``u``
(they single out a phase), so they are not Hermitian forms on ``ℂ^{nV}``.

Pieces (``u`` the power representation in the vertex frames, ``Ψ`` the basis of §2.3):

* **Smoothness** ``A = ∫|∇u|²`` (the Bochner Laplacian, Eq. 26), written per face as
  ``2∫|∂u|² + 2∫|∂̄u|²`` with ``∂u = dz``, ``∂̄u = dzbar`` of
  :func:`refimpl.vertex.basis.derivative_parts` (``|D1|² + |D2|² = 2|dz|² + 2|dzbar|²``).
* **Singularity at face s, index +1/n, orientation θ** (§4.1): ``∂u`` is an (n−1)-field
  there; the smoothness penalty of that part, ``2∫_s |∂u|²``, is *removed* from A, and the
  projection of ``∂u`` (at the centroid) on the prescribed orientation ``d_s = exp(i(n−1)θ)``
  is *rewarded* in B: ``+ w_s |s| (Re(conj(d_s) ∂u(c_s)))²``. Index −1/n: the same with ``∂̄u``,
  ``d_s = exp(i(n+1)θ)``. ``∫_s |∂u|²`` and ``∫_s |∂̄u|²`` are the element integrals derived
  in sympy in chapter 03 (§3, "The ∂ / ∂̄ split") and emitted as the kernels
  ``vertex_dz_*`` / ``vertex_dzbar_*`` (closed form and series, like the Bochner element).
* **Strokes** (§4.2): with ``q_v`` the unit target (n-th power) at stroke vertex v, the normal
  part ``u_⊥ = Im(conj(q_v) u_v)`` is penalized through its derivative along the stroke,
  ``+ w_d Σ_segments (u_⊥(b) − u_⊥(a))² / ℓ_ab`` in A, and the aligned part is rewarded,
  ``+ w_d Σ_v ℓ_v (Re(conj(q_v) u_v))²`` in B.
* ``B`` also carries the mass ``∫|u|²`` (Galerkin, transport phase).

Units: A dimensionless; B area units; ``w_s`` and ``w_d`` are in length² and length units.
The method is soft: nothing forces a singularity to appear exactly at s. The chapter
(``chapters/03_vertex_based.py``) reports what it does on the Fig. 15 cases next to the
trivial-connection route, whose indices are exact by construction.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import scipy.sparse as sps

from .. import linalg
from .basis import covariant_derivative_rows
from .design import SingularitySpecError, _parse, stroke_targets
from .connection import half_edge_transport
from .operators import _check_n, connection_laplacian, element_integrals, mass_matrix

__all__ = ["eigen_design", "face_derivative_rows"]


def _realify(H: sps.spmatrix) -> sps.csr_matrix:
    """Real symmetric (2N, 2N) form of a Hermitian (N, N) H: xᵀ R x = uᴴ H u for x = [Re u; Im u]."""
    H = sps.csr_matrix(H)
    return sps.bmat([[H.real, -H.imag], [H.imag, H.real]], format="csr")


def face_derivative_rows(mesh, n: int, faces, bary) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients of ``dz`` and ``dzbar`` (:func:`refimpl.vertex.basis.derivative_parts`) at
    points ``(faces, bary)`` as linear functionals of the three corner values:
    ``dz(p) = Σ_c Gz[m, c] u[F[f, c]]``. Returns ``(Gz, Gzb)``, each (m, 3) complex (units
    1/length), in the face frame of ``mesh.face_frames``."""
    R = covariant_derivative_rows(mesh, n, faces, bary)
    return 0.5 * (R[:, 0] - 1j * R[:, 1]), 0.5 * (R[:, 0] + 1j * R[:, 1])


def _local_elements(mesh, n, faces, plus) -> np.ndarray:
    """(m, 3, 3) Hermitian: ``∫_s conj(∂Ψ_a) ∂Ψ_b`` (``plus``) or the ∂̄ version, in the vertex
    frames of the corners of each face ``s`` (generated kernels of chapter 03, kinds "dz" and
    "dzbar"; vertex-frame entry of half-edge i → j is ``exp(−i n ρ_ij) Y[s, 1, k]``)."""
    Y = np.where(plus[:, None, None], element_integrals(mesh, n, "dz")[faces],
                 element_integrals(mesh, n, "dzbar")[faces])
    rho = half_edge_transport(mesh)[faces]
    H = np.zeros((len(faces), 3, 3), complex)
    idx = np.arange(3)
    H[:, idx, idx] = Y[:, 0].real
    for k in range(3):  # three local edges
        i, j = (k + 1) % 3, (k + 2) % 3
        H[:, i, j] = np.exp(-1j * n * rho[:, i]) * Y[:, 1, k]
        H[:, j, i] = np.conj(H[:, i, j])
    return H


def eigen_design(mesh, n: int = 1, strokes=(), singularities=None, *,
                 singularity_weight: float | None = None, stroke_weight: float = 1.0,
                 remove_penalty: bool = True, info: dict | None = None):
    """Eigen-based n-direction field design of the notes (§4.3; module docstring).

    Parameters
    ----------
    mesh : TriMesh ; n : int ≥ 1
    strokes : vertex paths (as in :func:`refimpl.vertex.design`).
    singularities : ``{face: (index, angle)}`` with index ±1/n (an entry ``{face: index}``
        uses angle 0). Orientation as in :func:`refimpl.vertex.singularity_orientation`; for
        index +1 at n = 1 (``n − 1 = 0``) the reward is ``Re ∂u = div u / 2``: a source.
    singularity_weight : ``w_s`` (length²); default ``total area / nF`` × 10 (ten times the
        mean face area), i.e. a reward comparable to the mass of ten faces.
    stroke_weight : ``w_d`` (length).
    remove_penalty : remove ``2∫_s|∂u|²`` (or ``|∂̄u|²``) from A (the notes' prescription).
    info : optional dict, receives ``lambda`` and ``backend``.

    Returns
    -------
    (nV,) complex128, normalized to ``∫|u|² = area``. The constraint terms break the global
    phase symmetry, so on a curved component they fix the phase. They cannot where the
    smoothness energy itself vanishes: on a flat component the parallel fields have A' = 0
    (removing ``2∫_s|∂u|²`` keeps A' ≥ 0) and ∂u = ∂̄u = 0, so the singularity reward is 0
    on them too: every parallel field has λ = 0, the result is one of them (no singularity
    at all) and its phase is the eigensolver's choice (measured on flat_disk with one
    oriented singularity; tests/test_relabeling.py). Use :func:`refimpl.vertex.design` for
    exact placement and orientation.
    """
    n = _check_n(n)
    if n < 1:
        raise ValueError("eigen_design needs n >= 1")
    nV = mesh.n_vertices
    F = np.asarray(mesh.F)
    area = float(np.asarray(mesh.face_areas).sum())
    A = connection_laplacian(mesh, n)
    M = mass_matrix(mesh, n)
    Ar = _realify(A)
    Br = _realify(M)
    sing = dict(singularities or {})
    _, fr, _ = _parse(mesh, n, {f: (x[0] if isinstance(x, tuple) else x) for f, x in sing.items()})
    orient = {f: (float(x[1]) if isinstance(x, tuple) else 0.0) for f, x in sing.items()}
    if fr:
        bad = [f for f, q in fr.items() if abs(q) != Fraction(1, n)]
        if bad:
            raise SingularitySpecError(f"eigen_design handles index ±1/n only; faces {bad}", bad)
    rows_a, cols_a, vals_a = [], [], []
    rows_b, cols_b, vals_b = [], [], []
    if fr:
        faces = np.array(sorted(fr), dtype=np.int64)
        plus = np.array([fr[f] > 0 for f in faces])
        theta = np.array([orient[f] for f in faces])
        d = np.exp(1j * np.where(plus, n - 1, n + 1) * theta)
        ws = 10.0 * area / mesh.n_faces if singularity_weight is None else float(singularity_weight)
        if not ws >= 0:
            raise ValueError("singularity_weight must be >= 0")
        cen = np.full((len(faces), 3), 1.0 / 3.0)
        Gz, Gzb = face_derivative_rows(mesh, n, faces, cen)
        G = np.where(plus[:, None], Gz, Gzb)
        # reward: w |s| (Re(conj(d) G u))² = w |s| (aᵀ x)², a = [Re(conj(d) G); −Im(conj(d) G)]
        g = np.conj(d)[:, None] * G
        a = np.concatenate([g.real, -g.imag], axis=1)  # (m, 6) on [Re u_c; Im u_c]
        idx6 = np.concatenate([F[faces], F[faces] + nV], axis=1)
        wa = ws * np.asarray(mesh.face_areas)[faces]
        rows_b.append(np.repeat(idx6, 6, axis=1).ravel())
        cols_b.append(np.tile(idx6, (1, 6)).ravel())
        vals_b.append((wa[:, None, None] * a[:, :, None] * a[:, None, :]).ravel())
        if remove_penalty:
            Hloc = 2 * _local_elements(mesh, n, faces, plus)  # 2∫_s |∂u|² or 2∫_s |∂̄u|²
            Hr = np.block([[Hloc.real, -Hloc.imag], [Hloc.imag, Hloc.real]])  # (m, 6, 6)
            rows_a.append(np.repeat(idx6, 6, axis=1).ravel())
            cols_a.append(np.tile(idx6, (1, 6)).ravel())
            vals_a.append(-Hr.ravel())
    v, wv, q = stroke_targets(mesh, n, strokes)
    if len(v):
        if not stroke_weight > 0:
            raise ValueError("stroke_weight must be > 0")
        # aligned part Re(conj(q) u) = Re(q) x + Im(q) y ; normal part Im(conj(q) u) =
        # Re(q) y − Im(q) x
        al = np.stack([q.real, q.imag], axis=1)
        nr = np.stack([-q.imag, q.real], axis=1)
        ix = np.stack([v, v + nV], axis=1)
        rows_b.append(np.repeat(ix, 2, axis=1).ravel())
        cols_b.append(np.tile(ix, (1, 2)).ravel())
        vals_b.append((stroke_weight * wv[:, None, None] * al[:, :, None] * al[:, None, :]).ravel())
        # segments of each stroke: consecutive entries of the concatenated paths
        starts = np.cumsum([0] + [len(s) for s in strokes])[:-1]
        seg_a = np.setdiff1d(np.arange(len(v) - 1), np.asarray(starts[1:]) - 1)
        seg_b = seg_a + 1
        V = np.asarray(mesh.V)
        ell = np.linalg.norm(V[v[seg_b]] - V[v[seg_a]], axis=1)
        c4 = np.concatenate([nr[seg_a], -nr[seg_b]], axis=1)  # (s, 4) on [x_a, y_a, x_b, y_b]
        ix4 = np.concatenate([ix[seg_a], ix[seg_b]], axis=1)
        rows_a.append(np.repeat(ix4, 4, axis=1).ravel())
        cols_a.append(np.tile(ix4, (1, 4)).ravel())
        vals_a.append((stroke_weight / ell[:, None, None] * c4[:, :, None] * c4[:, None, :]).ravel())
    N2 = 2 * nV
    if rows_a:
        Ar = Ar + sps.csr_matrix((np.concatenate(vals_a), (np.concatenate(rows_a),
                                                            np.concatenate(cols_a))), shape=(N2, N2))
    if rows_b:
        Br = Br + sps.csr_matrix((np.concatenate(vals_b), (np.concatenate(rows_b),
                                                            np.concatenate(cols_b))), shape=(N2, N2))
    sigma = -1.0 / area
    x0 = np.random.default_rng(0).standard_normal(N2)
    solve = {}
    lam, X = linalg.smallest_eigenpairs(Ar, Br, sigma, 1, v0=x0, info=solve)
    x = X[:, 0]
    u = x[:nV] + 1j * x[nV:]
    u = u * np.sqrt(area / np.real(u.conj() @ (M @ u)))
    if not fr and not len(v):  # no constraint: the phase is free, fix u[0] real
        u = u * np.exp(-1j * np.angle(u[0]))
    if fr or len(v):
        # the eigenvector's sign is arbitrary: choose the one that makes the rewards positive
        score = 0.0
        if fr:
            score += float(np.sum(wa * (np.real(np.sum(g * u[F[faces]], axis=1)))))
        if len(v):
            score += float(np.sum(wv * np.real(np.conj(q) * u[v])))
        if score < 0:
            u = -u
    if info is not None:
        info.update(**{"lambda": float(lam[0]), "backend": solve["backend"]})
    return u

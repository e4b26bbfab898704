"""The continuous basis Ψ_i (Part III §2.3), its covariant derivative (§3.1), the derived
first-order operators, the energies of Introduction Eq. 5–6, and, for comparison, the
parallel-transport interpolation of Zhang et al. 2006 (Eq. 22–24, §1.2–1.3).

Points are given as ``(faces, bary)``: ``faces`` (m,) int face indices and ``bary`` (m, 3)
barycentric coordinates with respect to the corners ``F[f, 0..2]`` (rows sum to 1).

Face frames are ``mesh.face_frames`` (``e1`` along the edge corner 0 → corner 1, ``e2 = n × e1``),
optionally rotated by a per-face angle ``frame_rotation`` (radians, counter-clockwise about the
face normal) to test frame covariance. A face-frame value is a complex number ``z`` meaning the
world vector ``Re z e1 + Im z e2`` (``n = 1``) or, for ``n > 1``, the n-th power of a direction
in that frame.

Connection inside a face (chapter 03 §2–3): the curvature ``n K_t`` is spread uniformly, i.e.
the Whitney connection form has the value ``n K_t / 3`` on each half-edge, and the transition
``a_c`` from the vertex frame of corner ``c`` into the face frame satisfies
``a_{c+1} − a_c = n K_t / 3 − n ρ_{c→c+1}``, the free per-face constant chosen symmetrically in the
three corners (least squares over the corners of "vertex-frame direction of the next edge maps
to its face-frame direction"; on a flat face this is exact at every corner). Then, in the face frame,
``Ψ_c(p) = φ_c(p) exp(i a_c + i (n K_t/3)(φ_{c+1}(p) − φ_{c+2}(p)))`` times the vertex value.
"""

from __future__ import annotations

import numpy as np

from .._generated import p1 as _p1
from ..topology import NEXT, PREV
from .connection import (_cached, corner_edge_angles, face_curvature, half_edge_transport,
                         rescale_factors)

__all__ = [
    "face_transitions", "evaluate", "face_to_world", "covariant_derivative",
    "covariant_derivative_rows",
    "derivative_parts", "energies", "edge_jump", "zhang_evaluate", "corner_limit_spread",
    "quadrature_points",
]



def _check(mesh, field, n, faces, bary):
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be an int >= 0, got {n!r}")
    u = np.asarray(field)
    if u.shape != (mesh.n_vertices,):
        raise ValueError(f"field must have shape ({mesh.n_vertices},), got {u.shape}")
    faces = np.asarray(faces, dtype=np.int64)
    bary = np.asarray(bary, dtype=np.float64)
    if faces.ndim != 1 or bary.shape != (len(faces), 3):
        raise ValueError(f"faces (m,) and bary (m, 3) expected, got {faces.shape}, {bary.shape}")
    if len(faces) and (faces.min() < 0 or faces.max() >= mesh.n_faces):
        raise ValueError("face index out of range")
    return u.astype(np.complex128), int(n), faces, bary


def face_transitions(mesh, n: int = 1, frame_rotation=None) -> np.ndarray:
    """(nF, 3) float64 radians: ``a_c`` (module docstring); with ``frame_rotation`` β (nF,)
    the face frame is rotated by β, which subtracts ``n β`` from every ``a_c``."""
    a = n * _transitions_1(mesh)
    if frame_rotation is not None:
        a = a - n * np.asarray(frame_rotation, dtype=np.float64)[:, None]
    return a


def _transitions_1(mesh):
    """(nF, 3) the transitions ``a_c`` for n = 1 (``a`` is linear in n), symmetric in the
    corners: the connection fixes their differences, ``a_{c+1} − a_c = K/3 − ρ_{c→c+1}``, and the
    common per-face constant is the one that best maps each corner's direction of its next
    edge (polar angle θ_{c→c+1} in the vertex frame) onto that edge's direction ψ_c in the face
    frame: ``a = a⁰ + mean_c wrap(ψ_c − θ_{c→c+1} − a⁰_c)``, with ``a⁰`` anchored at corner 0.
    Anchoring at one corner instead (``a_0 = −θ_{0→1}`` exactly) would make the interpolated
    field turn with the choice of ``F[f, 0]`` on curved faces (tests/test_relabeling.py checks
    that it does not)."""
    def build():
        tn, _ = corner_edge_angles(mesh)
        rho = half_edge_transport(mesh)
        K = face_curvature(mesh)
        a = np.empty((mesh.n_faces, 3))
        a[:, 0] = -tn[:, 0]
        a[:, 1] = a[:, 0] + (K / 3 - rho[:, 0])
        a[:, 2] = a[:, 1] + (K / 3 - rho[:, 1])
        alpha = np.asarray(mesh.corner_angles)
        psi = np.zeros((mesh.n_faces, 3))  # face-frame angle of edge c -> c+1 (e1: 0 -> 1)
        psi[:, 1] = np.pi - alpha[:, 1]
        psi[:, 2] = 2 * np.pi - alpha[:, 1] - alpha[:, 2]
        miss = np.angle(np.exp(1j * (psi - tn - a)))  # wrapped to (−π, π]; 0 at corner 0
        return a + miss.mean(axis=1, keepdims=True)
    return _cached(mesh, "face_transitions_1", build)


def _basis_phases(mesh, n, faces, bary, frame_rotation):
    """(m, 3) complex: exp(i a_c + i g_c) at the points, g_c = (nK/3)(φ_{c+1} − φ_{c+2})."""
    a = face_transitions(mesh, n, frame_rotation)[faces]
    Om = n * face_curvature(mesh)[faces]
    g = (Om / 3)[:, None] * (bary[:, NEXT] - bary[:, PREV])
    return np.exp(1j * (a + g)), Om


def evaluate(mesh, field, n: int, faces, bary, frame_rotation=None) -> np.ndarray:
    """``u(p) = Σ_c Ψ_c(p) u[F[f, c]]`` in the face frame of ``f`` (§2.3). Returns (m,)
    complex128. At a vertex it reproduces the vertex value (transition ``a_c`` applied)."""
    u, n, faces, bary = _check(mesh, field, n, faces, bary)
    ph, _ = _basis_phases(mesh, n, faces, bary, frame_rotation)
    F = np.asarray(mesh.F)
    return np.einsum("mc,mc,mc->m", bary, ph, u[F[faces]])


def _frames(mesh, faces, frame_rotation):
    fr = np.asarray(mesh.face_frames)[faces]
    e1, e2 = fr[:, 0], fr[:, 1]
    if frame_rotation is not None:
        b = np.asarray(frame_rotation, dtype=np.float64)[faces][:, None]
        e1, e2 = np.cos(b) * e1 + np.sin(b) * e2, -np.sin(b) * e1 + np.cos(b) * e2
    return e1, e2


def face_to_world(mesh, faces, values, frame_rotation=None) -> np.ndarray:
    """(m,) complex face-frame values of a vector field (n = 1) → (m, 3) world vectors."""
    e1, e2 = _frames(mesh, np.asarray(faces), frame_rotation)
    z = np.asarray(values)
    return z.real[:, None] * e1 + z.imag[:, None] * e2


def covariant_derivative_rows(mesh, n: int, faces, bary, frame_rotation=None) -> np.ndarray:
    """(m, 2, 3) complex128: the covariant derivative as a linear map of the corner values,
    ``∇_{e_col} u(p) = Σ_c R[m, col, c] u[F[f, c]]`` (closed form of
    :func:`covariant_derivative`; units 1/length)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be an int >= 0, got {n!r}")
    faces = np.asarray(faces, dtype=np.int64)
    bary = np.asarray(bary, dtype=np.float64)
    if faces.ndim != 1 or bary.shape != (len(faces), 3):
        raise ValueError(f"faces (m,) and bary (m, 3) expected, got {faces.shape}, {bary.shape}")
    ph, Om = _basis_phases(mesh, n, faces, bary, frame_rotation)
    F = np.asarray(mesh.F)
    P = np.asarray(mesh.V)[F[faces]]
    grads = _p1.p1_hat_gradients(P)  # (m, 3, 3) world gradients of φ_c
    e1, e2 = _frames(mesh, faces, frame_rotation)
    out = np.empty((len(faces), 2, 3), dtype=np.complex128)
    for col, e in enumerate((e1, e2)):
        d = np.einsum("mci,mi->mc", grads, e)  # dφ_c(e)
        whit = bary[:, NEXT] * d[:, PREV] - bary[:, PREV] * d[:, NEXT]  # φ_{c+1,c+2}(e)
        out[:, col, :] = ph * (d - 1j * Om[:, None] * bary * whit)
    return out


def covariant_derivative(mesh, field, n: int, faces, bary, frame_rotation=None) -> np.ndarray:
    """Covariant derivative of the interpolated field inside its face (§3.1, closed form
    ``∇Ψ_c = Φ_c dφ_c − i n K_t Ψ_c φ_{c+1,c+2}``, derived in chapter 03).

    Returns (m, 2) complex128: ``[∇_{e1} u, ∇_{e2} u]`` in the face frame, i.e. the two columns
    of the 2×2 Jacobian-like matrix of §3.1 written as complex numbers (units 1/length times the
    field's units). Finite everywhere, including at vertices.
    """
    u, n, faces, bary = _check(mesh, field, n, faces, bary)
    R = covariant_derivative_rows(mesh, n, faces, bary, frame_rotation)
    F = np.asarray(mesh.F)
    return np.einsum("mkc,mc->mk", R, u[F[faces]])


def derivative_parts(mesh, field, n: int, faces, bary, frame_rotation=None) -> dict:
    """The four real parts of ``∇u`` (§3.1) and the complex (anti)holomorphic derivatives.

    With ``D1 = ∇_{e1} u``, ``D2 = ∇_{e2} u`` (complex, face frame):

    * ``div = Re D1 + Im D2``, ``curl = Im D1 − Re D2`` (counter-clockwise positive, the
      primer's convention: the rotation field has curl +2): frame independent for ``n = 1``;
    * ``div_reflected = div(F u) = Re D1 − Im D2``, ``curl_reflected = curl(F u) =
      −(Im D1 + Re D2)`` with ``F`` the reflection of the face frame (frame dependent). The
      notes' §3.1 list prints both curls clockwise (errata E17);
    * ``dz = ½(D1 − i D2)`` and ``dzbar = ½(D1 + i D2)``, so ``∇_w u = dz·w + dzbar·w̄`` for
      ``w`` a face-frame complex direction; ``div + i curl = 2 dz`` and
      ``div_reflected + i curl_reflected = 2 conj(dzbar)``. Under a rotation of the face frame
      by β (and ``u → exp(−i n β) u``), ``dz`` picks up ``exp(−i(n−1)β)`` and ``dzbar``
      ``exp(−i(n+1)β)``: an (n−1)- and an (n+1)-field (§4.1).

    Returns a dict of (m,) arrays.
    """
    D = covariant_derivative(mesh, field, n, faces, bary, frame_rotation)
    D1, D2 = D[:, 0], D[:, 1]
    return {
        "div": D1.real + D2.imag,
        "curl": D1.imag - D2.real,
        "div_reflected": D1.real - D2.imag,
        "curl_reflected": -(D1.imag + D2.real),
        "dz": 0.5 * (D1 - 1j * D2),
        "dzbar": 0.5 * (D1 + 1j * D2),
    }


def quadrature_points(mesh, order: int = 12):
    """Gauss–Legendre points collapsed onto every face (Duffy map), exact for polynomials of
    degree ≤ 2·order − 2 in the barycentric coordinates. Returns ``(faces, bary, weights)`` with
    weights in area units (they sum to the face areas)."""
    x, w = np.polynomial.legendre.leggauss(order)
    x = (x + 1) / 2
    w = w / 2
    U, W = np.meshgrid(x, x, indexing="ij")
    s = (U * (1 - W)).ravel()
    t = W.ravel()
    wt = (np.outer(w, w) * (1 - W)).ravel() * 2.0  # reference triangle area 1/2 -> factor 2|t|
    q = len(s)
    faces = np.repeat(np.arange(mesh.n_faces), q)
    bary = np.tile(np.column_stack([1 - s - t, s, t]), (mesh.n_faces, 1))
    weights = (np.asarray(mesh.face_areas)[:, None] * wt[None, :]).ravel()
    return faces, bary, weights


def energies(mesh, field, n: int = 1, order: int = 10) -> dict:
    """Energies of the interpolated field by quadrature (Introduction Eq. 5 and 6, with the
    constants fixed by errata E3):

    * ``dirichlet`` ``E_D = ½ ∫ |∇u|²`` (Frobenius), equal to ``½ u^H A u``;
    * ``antiholomorphic`` ``E_A = ½ ∫ (div² + curl²) = 2 ∫ |dz|²``;
    * ``holomorphic`` ``E_H = ½ ∫ (div(Fu)² + curl(Fu)²) = 2 ∫ |dzbar|²``;
    * ``curvature`` ``∫ κ |u|²`` with ``κ = n K_t / |t|`` the curvature density of the bundle;
    * ``mass`` ``∫ |u|²``.

    Eq. 6 on a closed mesh (no boundary term) reads ``E_A − E_H = ± curvature``; chapter 03 and
    ``tests/test_vertex_basis.py`` establish the sign: plus (errata E18).
    """
    faces, bary, w = quadrature_points(mesh, order)
    D = covariant_derivative(mesh, field, n, faces, bary)
    val = evaluate(mesh, field, n, faces, bary)
    parts_dz = 0.5 * (D[:, 0] - 1j * D[:, 1])
    parts_dzb = 0.5 * (D[:, 0] + 1j * D[:, 1])
    kappa = (n * face_curvature(mesh) / np.asarray(mesh.face_areas))[faces]
    return {
        "dirichlet": 0.5 * float(np.sum(w * (np.abs(D) ** 2).sum(axis=1))),
        "antiholomorphic": 2.0 * float(np.sum(w * np.abs(parts_dz) ** 2)),
        "holomorphic": 2.0 * float(np.sum(w * np.abs(parts_dzb) ** 2)),
        "curvature": float(np.sum(w * kappa * np.abs(val) ** 2)),
        "mass": float(np.sum(w * np.abs(val) ** 2)),
    }


def _interior_edge_samples(mesh, samples):
    """Points on every interior edge seen from both faces: (f0, bary0, f1, bary1, e, lam)."""
    ef = np.asarray(mesh.edge_faces)
    inner = np.flatnonzero((ef >= 0).all(axis=1))
    lam = (np.arange(samples) + 0.5) / samples  # position from edges[e, 0] to edges[e, 1]
    E = np.asarray(mesh.edges)[inner]
    F = np.asarray(mesh.F)
    e_rep = np.repeat(inner, samples)
    l_rep = np.tile(lam, len(inner))
    out = []
    for side in (0, 1):
        f = np.repeat(ef[inner, side], samples)
        bary = np.zeros((len(f), 3))
        i = np.repeat(E[:, 0], samples)
        j = np.repeat(E[:, 1], samples)
        ci = np.argmax(F[f] == i[:, None], axis=1)
        cj = np.argmax(F[f] == j[:, None], axis=1)
        bary[np.arange(len(f)), ci] = 1 - l_rep
        bary[np.arange(len(f)), cj] = l_rep
        out += [f, bary]
    return (*out, e_rep, l_rep)


def _edge_frame_values(mesh, field, n, f, bary, e):
    """Face-frame values at edge points, mapped into the frame of the edge (oriented as
    ``mesh.edges[e]``, ε = 0 along it): ``z_e = exp(−i n θ_ij − i a_i − i (nK/3) φ_j) z_t`` for the
    face's half-edge ``i → j``, and an extra ``exp(i n π)`` when that half-edge runs against the
    canonical orientation (condition ρ_{v→e_ji} = π + ρ_{v→e_ij} of §2.2)."""
    F = np.asarray(mesh.F)
    z = evaluate(mesh, field, n, f, bary)
    tn, _ = corner_edge_angles(mesh)
    a = face_transitions(mesh, n)
    K = face_curvature(mesh)
    E = np.asarray(mesh.edges)[e]
    # the face's half-edge along e starts at corner c with F[f, c+1] = the other end
    ci = np.argmax(F[f] == E[:, 0][:, None], axis=1)
    cj = np.argmax(F[f] == E[:, 1][:, None], axis=1)
    forward = NEXT[ci] == cj  # face walks edges[e,0] -> edges[e,1]
    c = np.where(forward, ci, cj)
    head = NEXT[c]
    m = np.arange(len(f))
    phase = -n * tn[f, c] - a[f, c] - (n * K[f] / 3) * bary[m, head]
    ze = np.exp(1j * phase) * z
    return np.where(forward, ze, ze * np.exp(1j * n * np.pi))


def edge_jump(mesh, field, n: int = 1, samples: int = 5) -> dict:
    """Discontinuity of ``u = Σ Ψ_i u_i`` across interior edges, at ``samples`` points per edge.

    Returns a dict with

    * ``connection``: max over sample points of ``|z_e(t) − z_e(t')|`` divided by
      ``max |u_i|``, both sides expressed in the edge frame through the transitions of the
      simplicial connection (§2.2). It is zero up to round-off: Ψ is continuous (§2.3).
    * ``hinge`` (``n = 1`` only): the same with world vectors, face ``t'`` unfolded onto ``t``
      about the edge (the Levi-Civita "hinge" map). It is ``O(K_t)``, not zero: the simplicial
      connection is not the unfolding.
    """
    u = np.asarray(field)
    f0, b0, f1, b1, e, lam = _interior_edge_samples(mesh, samples)
    scale = float(np.abs(u).max()) or 1.0
    z0 = _edge_frame_values(mesh, u, n, f0, b0, e)
    z1 = _edge_frame_values(mesh, u, n, f1, b1, e)
    out = {"connection": float(np.abs(z0 - z1).max(initial=0.0)) / scale}
    if n == 1:
        w0 = face_to_world(mesh, f0, evaluate(mesh, u, 1, f0, b0))
        w1 = face_to_world(mesh, f1, evaluate(mesh, u, 1, f1, b1))
        # the Euclidean length of the difference (a max over coordinates would depend on
        # which of the two faces is edge_faces[e, 0], i.e. on the edge's canonical direction)
        gap = np.linalg.norm(w0 - _unfold(mesh, f1, f0, e, w1), axis=1)
        out["hinge"] = float(gap.max(initial=0.0)) / scale
    return out


def _unfold(mesh, f_from, f_to, e, W):
    """Rotate world vectors tangent to faces f_from about the shared edge e onto faces f_to."""
    nf = np.asarray(mesh.face_normals)
    a = np.asarray(mesh.edge_vectors)[e]
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    n0, n1 = nf[f_from], nf[f_to]
    b0 = np.cross(n0, a)
    b1 = np.cross(n1, a)
    ca = np.einsum("mi,mi->m", W, a)
    cb = np.einsum("mi,mi->m", W, b0)
    cn = np.einsum("mi,mi->m", W, n0)
    return ca[:, None] * a + cb[:, None] * b1 + cn[:, None] * n1


def zhang_evaluate(mesh, field, faces, bary) -> np.ndarray:
    """Parallel-transport interpolation of Zhang et al. 2006 (notes Eq. 22–24), n = 1.

    For corner ``c`` of face ``f`` at vertex ``i``, the vector ``u_i`` (vertex frame, polar
    angle ``θ = arg u_i``) is carried to ``p`` along the ray ``p_i → p``: the ray has polar angle
    ``α = θ_{i,next} + r_i β`` in the geodesic polar map of ``i`` (``β`` its angle in the face
    from the edge to the next corner), and the transported vector is the unit ray direction
    scaled by ``|u_i|`` and rotated about the face normal by ``θ − α``. The field is
    ``Σ_c φ_c(p) T_{p_c→p}(u_c)`` (Eq. 24). Returns (m, 3) world vectors; undefined exactly at
    a vertex (the ray has no direction there — which is the point of §1.3).
    """
    u, _, faces, bary = _check(mesh, field, 1, faces, bary)
    F = np.asarray(mesh.F)
    V = np.asarray(mesh.V)
    P = V[F[faces]]
    p = np.einsum("mc,mci->mi", bary, P)
    nf = np.asarray(mesh.face_normals)[faces]
    tn, _ = corner_edge_angles(mesh)
    r = rescale_factors(mesh)
    out = np.zeros((len(faces), 3))
    for c in range(3):
        d = p - P[:, c]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        en = P[:, NEXT[c]] - P[:, c]
        en /= np.linalg.norm(en, axis=1, keepdims=True)
        beta = np.arctan2(np.einsum("mi,mi->m", np.cross(en, d), nf), np.einsum("mi,mi->m", en, d))
        alpha = tn[faces, c] + r[F[faces, c]] * beta
        uc = u[F[faces, c]]
        rot = np.angle(uc) - alpha
        dv = np.cos(rot)[:, None] * d + np.sin(rot)[:, None] * np.cross(nf, d)
        out += (bary[:, c] * np.abs(uc))[:, None] * dv
    return out


def corner_limit_spread(mesh, field, *, eps: float = 1e-9, method: str = "zhang") -> np.ndarray:
    """Per corner (nF, 3): the angle (radians) between the limits of the field at the corner's
    vertex approached along the corner's two edges *inside the same face* (distance ``eps``
    times the edge length). For Ψ (``method="psi"``) the limit is unique (spread ~ round-off);
    for Zhang et al.'s interpolation it is ``|r_v − 1| α`` — the field has no limit at a curved
    vertex and its covariant derivative blows up like 1/distance (§1.3)."""
    u = np.asarray(field)
    nF = mesh.n_faces
    out = np.empty((nF, 3))
    for c in range(3):
        faces = np.arange(nF)
        b1 = np.zeros((nF, 3))
        b2 = np.zeros((nF, 3))
        b1[:, c] = b2[:, c] = 1 - eps
        b1[:, NEXT[c]] = eps
        b2[:, PREV[c]] = eps
        if method == "zhang":
            w1, w2 = zhang_evaluate(mesh, u, faces, b1), zhang_evaluate(mesh, u, faces, b2)
        elif method == "psi":
            w1 = face_to_world(mesh, faces, evaluate(mesh, u, 1, faces, b1))
            w2 = face_to_world(mesh, faces, evaluate(mesh, u, 1, faces, b2))
        else:
            raise ValueError(f"method must be 'zhang' or 'psi', got {method!r}")
        cross = np.linalg.norm(np.cross(w1, w2), axis=1)
        out[:, c] = np.arctan2(cross, np.einsum("mi,mi->m", w1, w2))
    return out

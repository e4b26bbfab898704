"""Accuracy against exact arithmetic (opt-in: ``--check 'exact.*'``).

``exact.cotan_laplacian`` — on the worst-conditioned triangles of a mesh (the ``K`` faces with
the largest corner angle; an angle near 180° makes its cotangent, and the weight of the edge
opposite it, ill-conditioned), the off-diagonal entries ``L_ij = −½ (cot α_ij + cot β_ij)``
(notes Part I Eq. 11; the protocol's Laplacian is PSD, so off-diagonals are minus the weight)
of the implementation are compared with the same entries evaluated in ``DIGITS``-digit
arithmetic (mpmath) from the *same* float64 vertex positions — the exact answer for the
input as given, so the rounding of the input is not charged to anybody. Each cotangent is
``cot θ = (a · b) / |a × b|`` of the two edge vectors at the corner, in mpmath.

Tolerance (a rounding-error bound, not a fitted one): the edge vectors ``a = q − p``,
``b = r − p`` are formed with one rounding per component (relative ε componentwise), and
``a · b`` and ``|a × b|`` then carry relative errors of a few ε times ``|a||b| / |a · b| =
1/|cos θ|`` and ``|a||b| / |a × b| = 1/sin θ``, so ``(a · b)/|a × b|`` evaluated in float64
has a relative error of at most ``c ε κ_θ`` with ``κ_θ = 1 + 1/|cos θ| + 1/sin θ``; the sum of
the two cotangents of an edge adds the cancellation factor ``(|cot α| + |cot β|) /
|cot α + cot β|``. A method going through edge *lengths* (Heron's formula, law of cosines) or
``arccos`` loses more on a needle triangle, whose area is ill-conditioned as a function of
its side lengths; that is the difference the check measures.
The measured value is ``max_ij |L_ij − L*_ij| / (64 ε κ_ij |L*_ij|)`` over the selected
entries (≤ 1 passes); ``details.digits_lost`` is ``log10(max relative error / ε)``, the
number of decimal digits the implementation loses against exact arithmetic on this mesh
beyond one rounding.
"""

from __future__ import annotations

import math

import numpy as np

from .base import EPS, Check, eps

K_FACES = 24
DIGITS = 50
SAFETY = 64.0


def worst_faces(V: np.ndarray, F: np.ndarray, k: int = K_FACES) -> np.ndarray:
    """Indices of the ``k`` faces with the largest corner angle (float64 estimate; only the
    choice of faces depends on it)."""
    P = V[F]
    big = np.zeros(len(F))
    for c in range(3):  # three corners, vectorized over faces
        a = P[:, (c + 1) % 3] - P[:, c]
        b = P[:, (c + 2) % 3] - P[:, c]
        cosv = np.einsum("fi,fi->f", a, b) / np.maximum(
            np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), np.finfo(float).tiny)
        big = np.maximum(big, np.arccos(np.clip(cosv, -1, 1)))
    return np.argsort(-big, kind="stable")[:k]


def _cot_exact(mp, p, q, r):
    """cot of the angle at p of triangle (p, q, r), in mpmath, and its condition bound."""
    a = [mp.mpf(float(q[i])) - mp.mpf(float(p[i])) for i in range(3)]
    b = [mp.mpf(float(r[i])) - mp.mpf(float(p[i])) for i in range(3)]
    dot = sum(x * y for x, y in zip(a, b))
    cx = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    cross = mp.sqrt(sum(x * x for x in cx))
    cot = dot / cross
    na, nb = mp.sqrt(sum(x * x for x in a)), mp.sqrt(sum(x * x for x in b))
    kappa = 1 + (na * nb / abs(dot) if dot != 0 else mp.mpf("inf")) + na * nb / cross
    return cot, kappa


def exact_entries(V: np.ndarray, F: np.ndarray, faces: np.ndarray):
    """{(i, j): (L*_ij as mpf, κ_ij)} for every edge of ``faces`` (i < j), both incident faces'
    cotangents included (found among all faces of F)."""
    import mpmath as mp

    mp.mp.dps = DIGITS
    want = {tuple(sorted((int(F[f, (c + 1) % 3]), int(F[f, (c + 2) % 3]))))
            for f in faces for c in range(3)}
    he = np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 3, 2), axis=2)  # edge opposite corner c
    acc: dict = {}
    keys = he[..., 0].astype(np.int64) * (int(F.max()) + 1) + he[..., 1]
    wkeys = np.array([i * (int(F.max()) + 1) + j for i, j in want], dtype=np.int64)
    hit = np.isin(keys, wkeys)
    for f, c in zip(*np.nonzero(hit)):  # only the few corners opposite the chosen edges
        i, j = int(he[f, c, 0]), int(he[f, c, 1])
        cot, kap = _cot_exact(mp, V[F[f, c]], V[F[f, (c + 1) % 3]], V[F[f, (c + 2) % 3]])
        s, k, m = acc.get((i, j), (mp.mpf(0), mp.mpf(0), mp.mpf(0)))
        acc[(i, j)] = (s + cot, max(k, kap), m + abs(cot))
    out = {}
    for (i, j), (s, k, m) in acc.items():
        cancel = m / abs(s) if s != 0 else mp.mpf("inf")
        out[(i, j)] = (-s / 2, k * cancel)
    return out


class ExactCotanLaplacian(Check):
    id = "exact.cotan_laplacian"
    title = "Cotan Laplacian entries against exact arithmetic on the worst-conditioned faces"
    equation = ("L_ij = −½(cot α + cot β) (notes Part I Eq. 11), exact in 50-digit arithmetic "
                "from the float64 positions; |ΔL_ij| ≤ 64 ε κ_ij |L_ij|")
    operators = ("cotan_laplacian",)
    units = "× the rounding-error bound 64 ε κ_ij |L*_ij| (≤ 1 passes)"
    opt_in = True

    def run(self, ctx, case, impl, params):
        L = ctx.op(impl, "cotan_laplacian").tocsr()
        V, F = np.asarray(case.V, dtype=np.float64), np.asarray(case.F, dtype=np.int64)
        faces = worst_faces(V, F)
        ref = exact_entries(V, F, faces)
        rows = []
        for (i, j), (val, kappa) in ref.items():
            exact, got, kap = float(val), float(L[i, j]), float(kappa)
            rel = abs(got - exact) / abs(exact) if exact else abs(got)
            ratio = rel / (SAFETY * eps() * kap) if math.isfinite(kap) else 0.0
            rows.append((ratio, rel, i, j, got, exact, kap))
        worst_ratio, _, i, j, got, exact, kappa = max(rows)
        worst_rel = max(r[1] for r in rows)
        digits = math.log10(max(worst_rel / EPS, 1.0))
        return self.make(case.name, impl.name, params, measured=worst_ratio, expected=0.0,
                         tolerance=1.0, comparison="le",
                         details={"digits_lost": round(digits, 2), "max_rel_error": worst_rel,
                                  "n_entries": len(ref), "n_faces": len(faces),
                                  "worst": {"index": [i, j],
                                            "elements": [f"vertex {i}", f"vertex {j}"],
                                            "value": got, "reference": exact},
                                  "kappa_at_worst": kappa})


CHECKS = [ExactCotanLaplacian()]

"""Parity: every implementation's operators equal the reference's (refimpl) to 1e-12.

Matrices are compared with ``max(‖A − B‖_F / ‖B‖_F, max|A − B| / max|B|)``; B is refimpl's.
Angle defects are compared relative to the full angle 2π rather than to their own size: a
defect is the cancellation 2π − Σθ, so on fine meshes it is ~1e-4 while its rounding error is
~ε·2π, and only the scale of Σθ makes a 1e-12 threshold meaningful.

**Cotangent operators: a tolerance that follows the conditioning of each element.**
``parity.cotan_laplacian`` and ``parity.cr_laplacian`` compare entries that are sums of corner
cotangents (``L_ij = −½ Σ cot θ``, ``L_e,ab = −2 cot θ``; Part I Eqs. 10–11), and a cotangent
computed in floating point from float64 positions carries a rounding error that grows without
bound as its triangle degenerates. With squared edge lengths ``x_i = ℓ_i²`` and area ``A``,

    cot θ_0 = (x_1 + x_2 − x_0) / (4A),        16A² = 2(x_0x_1 + x_1x_2 + x_2x_0) − Σ x_i²,

and a relative perturbation ``|δx_i| ≤ η x_i`` of the squared lengths (what forming
``x_i = |q − p|²`` from the positions costs, ``η ≤ γ_5`` by the dot-product bound of Higham,
*Accuracy and Stability of Numerical Algorithms*, 2nd ed., 2002, §3.1; a route through the
lengths ``ℓ_i = √x_i`` and back adds ``2u``) changes the cotangent, to first order, by at most
``η κ_θ`` with

    κ_θ0 = Σ_i x_i |∂ cot θ_0 / ∂x_i| ≤ S/(4A) + |cot θ_0| · Σ_i |sin 2θ_i| / (4 Π_i sin θ_i),

``S = Σ x_i`` (the numerator's cancellation: ``Σ x_i |∂N/∂x_i| = S``) and the second term the
relative condition number of the area as a function of the squared lengths
(``Σ x_i |∂(16A²)/∂x_i| = 4 ℓ_0ℓ_1ℓ_2 Σ ℓ_i |cos θ_i|``, and ``ℓ_0ℓ_1ℓ_2 = 4AR``,
``ℓ_i = 2R sin θ_i``). The bound also covers the edge-vector route ``cot θ = a·b / |a × b|``
(relative error ``u (1/|cos θ| + 1/sin θ)``, see :mod:`.exact`) through the added
``|cot θ|(1 + 1/sin θ)``, since ``S/(4A) ≥ 1/sin θ``. On well-shaped triangles κ is a few
units (equilateral: √3 + (1 + 2/√3 + 1)/√3 = 3.55); on an isosceles needle with its large
angle ``π − δ``, ``κ ≈ 4/δ³`` at the large corner (cot ≈ −1/δ) and ``8/δ³`` at the two small
ones (cot ≈ 2/δ), a relative error ``≈ 4u/δ²`` — the loss of the area of a needle as a
function of its side lengths that Kahan's stable Heron formula cannot undo (W. Kahan,
"Miscalculating area and angles of a needle-like triangle", 2014), and that libigl's and
gpytoolbox's ``cotmatrix`` (lengths, then Heron) and a cotangent through ``arccos`` show.
An intrinsic implementation (edge lengths only) cannot do better, and the protocol admits those.

The per-entry bound is ``β_ij = c u Σ w κ_θ`` over the corners whose cotangent enters the
entry with coefficient ``w`` (½ per corner for ``L``, 2 for ``L_e``; the diagonal sums those of
its row), ``u`` the unit roundoff of the declared precision and ``c =``
:data:`ROUNDING_SAFETY` (``η ≤ 7u`` for the squared lengths by either route plus a few ``u``
for evaluating the formula, doubled because the difference of two computations is compared).
An entry whose bound exceeds the profile tolerance at its own scale (``β_ij > τ s_ij``, below)
and whose difference is within ``β_ij`` is not counted; every other entry counts as before, and
the verdict is ``max(‖E‖_F/‖B‖_F, max|E|/max|B|, max_ij |E_ij| / s_ij) ≤ τ`` for the
difference ``E`` of the counted entries, ``s_ij = √(m_ii m_jj)`` the local scale from the
entry magnitudes ``m = Σ w |cot θ|`` (the third term keeps a defect on a well-shaped element
visible when a needle elsewhere dominates the norms). So the tolerance of an entry is
``max(τ s_ij, c u κ_ij)``: on well-shaped meshes nothing is relaxed (``β_ij ≪ τ s_ij``) and
the check is the fixed-τ check it was, plus the local-scale term; near-degenerate elements
get their rounding bound, and a difference beyond it still fails. An explicit ``--parity-tol``
is taken literally: it applies to every entry, nothing is relaxed. How many digits an
implementation actually loses there is the business of ``exact.cotan_laplacian``.
"""

from __future__ import annotations

import math

import numpy as np

from refimpl.topology import edge_incidence

from ..adapters.base import MASS_KINDS, mass_key
from ..profile import parity_tol_explicit
from .base import Check, Context, Result, eps, max_abs, parity_tol

#: Operators whose parity tolerance follows the conditioning of the elements.
CONDITIONED = ("cotan_laplacian", "cr_laplacian")

PARITY_TOL = 1e-12
#: ``c`` of the per-entry rounding bound ``c u κ`` of the cotangent operators (module docstring).
ROUNDING_SAFETY = 16.0


def corner_conditioning(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(cot, kappa)``, both (nF, 3): the cotangent of the angle at corner k of each face and
    its absolute condition bound κ_k (module docstring: ``|Δ cot θ_k| ≤ η κ_k`` for a relative
    perturbation η of the squared edge lengths), computed in float64 by the suite from the
    positions. A zero-area face gives ``inf`` (the validation admits none)."""
    P = np.asarray(V, dtype=np.float64)[np.asarray(F, dtype=np.int64)]
    edges = [P[:, (k + 2) % 3] - P[:, (k + 1) % 3] for k in range(3)]  # opposite corner k
    x = np.stack([np.einsum("fi,fi->f", e, e) for e in edges], axis=1)
    dbl = np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)  # 2A
    xn, xp = np.roll(x, -1, axis=1), np.roll(x, -2, axis=1)  # x_{k+1}, x_{k+2}
    with np.errstate(divide="ignore", invalid="ignore"):
        cot = (xn + xp - x) / (2.0 * dbl[:, None])
        sin = dbl[:, None] / np.sqrt(xn * xp)
        # Σ|sin 2θ_i| / (4 Π sin θ_i), with |sin 2θ| = 2 sin²θ |cot θ|
        area = np.sum(sin * sin * np.abs(cot), axis=1) / (2.0 * np.prod(sin, axis=1))
        kappa = (x.sum(axis=1) / (2.0 * dbl))[:, None] + np.abs(cot) * (
            1.0 + 1.0 / sin + area[:, None])
    bad = ~(dbl > 0)
    cot[bad], kappa[bad] = np.inf, np.inf
    return cot, kappa


def _corner_entries(operator: str, F: np.ndarray):
    """``(rows, cols, w)``: for each corner (face-major, (nF, 3) flattened) the four entries
    of ``operator`` its cotangent enters and the magnitude ``w`` of its coefficient there
    (``cotan_laplacian``: ½ at the ends i, j of the opposite edge, off-diagonal and diagonal;
    ``cr_laplacian``: 2 at the two canonical edges meeting at the corner)."""
    F = np.asarray(F, dtype=np.int64)
    if operator == "cotan_laplacian":
        i, j = np.roll(F, -1, axis=1), np.roll(F, -2, axis=1)  # F[k+1], F[k+2]
        w = 0.5
    elif operator == "cr_laplacian":
        # canonical edge of local edge k (opposite corner k)
        fe = np.asarray(edge_incidence(F, int(F.max()) + 1).face_edges)
        i, j = np.roll(fe, -1, axis=1), np.roll(fe, -2, axis=1)  # the edges at corner k
        w = 2.0
    else:
        raise ValueError(f"no cotangent pattern for {operator!r}")
    i, j = i.reshape(-1), j.reshape(-1)
    return np.concatenate([i, j, i, j]), np.concatenate([j, i, i, j]), w


def rounding_bounds(operator: str, V: np.ndarray, F: np.ndarray, u: float, n: int):
    """``(beta, m)`` as (n, n) CSR matrices in the pattern of ``operator`` (``cotan_laplacian``
    or ``cr_laplacian``): the per-entry rounding bound ``c u Σ w κ`` and the entry magnitude
    ``Σ w |cot θ|`` (module docstring); ``u`` is the unit roundoff."""
    return _bounds(operator, F, *corner_conditioning(V, F), u, n)


def _bounds(operator, F, cot, kappa, u, n):
    import scipy.sparse as sp

    rows, cols, w = _corner_entries(operator, F)
    k4, c4 = np.tile(kappa.reshape(-1), 4), np.tile(np.abs(cot).reshape(-1), 4)
    beta = sp.csr_matrix((ROUNDING_SAFETY * u * w * k4, (rows, cols)), shape=(n, n))
    m = sp.csr_matrix((w * c4, (rows, cols)), shape=(n, n))
    return beta, m


def conditioned_difference(operator: str, A, B, V, F, tol: float, u: float) -> dict:
    """The comparison of ``A`` against the reference ``B`` with per-entry tolerance
    ``max(tol s_ij, c u κ_ij)`` (module docstring). Returns ``measured`` (≤ ``tol`` passes) and
    the details: ``rel_frobenius``/``rel_max`` of the whole difference (the fixed-τ measures),
    ``n_within_rounding_bound`` (entries not counted), ``kappa_max``, ``rounding_tol_max``
    (the largest ``c u κ_ij / s_ij``, the loosest relative tolerance an entry got) and
    ``worst``: the counted entry with the largest local excess ``|E_ij| / s_ij`` (as mesh
    elements, with its bound), i.e. where a defect is, not where rounding is largest."""
    from ..adapters.registry import element

    D = (A - B).tocoo()
    nb = float(np.sqrt((B.data ** 2).sum()))
    mb = max_abs(B)
    cot, kappa = corner_conditioning(V, F)
    beta, m = _bounds(operator, F, cot, kappa, u, B.shape[0])
    diag = np.asarray(m.diagonal()).reshape(-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.sqrt(diag[D.row] * diag[D.col]) if D.nnz else np.zeros(0)
        b = np.asarray(beta[D.row, D.col]).reshape(-1) if D.nnz else np.zeros(0)
        d = np.abs(D.data)
        relax = (b > tol * s) & (d <= b)
        e = np.where(relax, 0.0, d)
        ratio = np.where(np.isnan(e), np.inf, np.where(e > 0, e / s, 0.0))
        local = float(ratio.max()) if e.size else 0.0
        rb = beta.tocoo()
        srb = np.sqrt(diag[rb.row] * diag[rb.col])
        worst_tol = float(np.max(rb.data / srb)) if rb.nnz else 0.0
    fro_e = float(np.sqrt((e ** 2).sum())) / nb if nb else math.inf
    mx_e = float(e.max()) / mb if e.size and mb else (0.0 if not e.size else math.inf)
    worst = {}
    if e.size and local > 0:
        k = int(np.argmax(ratio))
        i, j = int(D.row[k]), int(D.col[k])
        worst = {"worst": {"index": [i, j],
                           "elements": [element(operator, 0, i), element(operator, 1, j)],
                           "value": float(A[i, j]), "reference": float(B[i, j]),
                           "rounding_bound": float(b[k])}}
    return {"measured": max(fro_e, mx_e, local),
            "rel_frobenius": float(np.sqrt((D.data ** 2).sum())) / nb if nb else math.inf,
            "rel_max": max_abs(D.tocsr()) / mb if mb else math.inf,
            "excess_rel_frobenius": fro_e, "excess_rel_max": mx_e, "excess_rel_local": local,
            "n_within_rounding_bound": int(relax.sum()),
            "kappa_max": float(kappa.max()) if kappa.size else 0.0,
            "rounding_tol_max": worst_tol,
            "rounding_safety": ROUNDING_SAFETY, **worst}


def worst_entry(operator: str, A, B) -> dict:
    """``{"worst": {...}}``: the entry where ``A`` and ``B`` differ most, with the mesh
    elements it belongs to (registry shapes) and both values; empty if they agree."""
    from ..adapters.registry import element

    if isinstance(A, np.ndarray):
        d = np.abs(A - B)
        if not d.size or not np.nanmax(d) > 0:
            return {}
        i = int(np.nanargmax(d))
        return {"worst": {"index": [i], "elements": [element(operator, 0, i)],
                          "value": float(A[i]), "reference": float(B[i])}}
    D = (A - B).tocoo()
    if not D.nnz or not np.abs(D.data).max() > 0:
        return {}
    k = int(np.argmax(np.abs(D.data)))
    i, j = int(D.row[k]), int(D.col[k])
    return {"worst": {"index": [i, j],
                      "elements": [element(operator, 0, i), element(operator, 1, j)],
                      "value": float(A[i, j]), "reference": float(B[i, j])}}


#: The tolerance rule of a fixed-τ parity check (the protocol page lists each check's rule).
FIXED_RULE = "max(‖A − B‖_F / ‖B‖_F, max|A − B| / max|B|) ≤ τ"
#: ... and of the conditioned ones (module docstring).
CONDITIONED_RULE = (
    "per entry max(τ s_ij, 16 u κ_ij): an entry whose rounding bound 16 u κ_ij exceeds τ s_ij "
    "and whose difference is within it is not counted; the rest E must satisfy "
    "max(‖E‖_F / ‖B‖_F, max|E| / max|B|, max|E_ij| / s_ij) ≤ τ. κ_ij = Σ w κ_θ over "
    "the corners entering the entry (w = ½ for L, 2 for L_e), κ_θ = S/(4A) + |cot θ| (1 + "
    "1/sin θ + Σ|sin 2θ_i| / (4 Π sin θ_i)) the condition of cot θ in the squared edge "
    "lengths (S their sum, A the area), u the unit roundoff of the precision, s_ij = "
    "√(m_ii m_jj) with m = Σ w |cot θ|. On well-shaped triangles (equilateral: "
    "κ_θ = 3.55) 16 u κ_ij is far below τ s_ij, nothing is relaxed and the check is the "
    "fixed-τ one")


class _Parity(Check):
    units = "relative difference (max of Frobenius and entrywise, to the reference's norm)"
    tolerance_rule = FIXED_RULE

    def applies(self, case, params):
        return None

    def _compare(self, ctx: Context, case, impl, params, operator) -> Result:
        ref = ctx.reference
        if not ref.supports(operator):
            return self.skip(case.name, impl.name, params,
                             f"reference {ref.name} does not provide {operator}: "
                             + ref.reason_unsupported(operator))
        A = ctx.op(impl, operator)
        B = ctx.op(ref, operator)
        if operator in CONDITIONED and not parity_tol_explicit():
            tol = parity_tol()
            c = conditioned_difference(operator, A, B, case.V, case.F, tol, eps() / 2)
            n = c["n_within_rounding_bound"]
            msg = (f"{n} entr{'y' if n == 1 else 'ies'} within the rounding bound "
                   f"{ROUNDING_SAFETY:g} u κ of ill-conditioned elements (κ up to "
                   f"{c['kappa_max']:.3g}) not counted" if n else "")
            return self.make(case.name, impl.name, params, measured=c.pop("measured"),
                             expected=0.0, tolerance=tol, comparison="le", message=msg,
                             details={**c, "reference": ref.name})
        if operator == "angle_defect":
            d = A - B
            fro = float(np.linalg.norm(d)) / (2 * math.pi * math.sqrt(len(d)))
            mx = float(np.abs(d).max()) / (2 * math.pi)
        else:
            D = A - B
            nb = float(np.sqrt((B.data**2).sum()))
            mb = max_abs(B)
            fro = float(np.sqrt((D.data**2).sum())) / nb if nb else math.inf
            mx = max_abs(D) / mb if mb else math.inf
        return self.make(case.name, impl.name, params, measured=max(fro, mx), expected=0.0,
                         tolerance=parity_tol(), comparison="le",
                         details={"rel_frobenius": fro, "rel_max": mx, "reference": ref.name,
                                  **worst_entry(operator, A, B)})


#: What the conditioned parity checks measure (shown next to the value in the report).
CONDITIONED_UNITS = ("relative difference of the entries beyond their rounding bound "
                     "16 u κ (max of Frobenius and entrywise to the reference's norm, and "
                     "entrywise to the local scale √(m_ii m_jj))")


class LaplacianParity(_Parity):
    id = "parity.cotan_laplacian"
    title = "Cotan Laplacian equals the reference"
    equation = ("L_impl = L_ref (notes Part I Eq. 11), per entry within max(1e-12 × scale, "
                "16 u κ_ij) (κ: conditioning of the cotangents from the positions)")
    units = CONDITIONED_UNITS
    tolerance_rule = CONDITIONED_RULE
    operators = ("cotan_laplacian",)

    def run(self, ctx, case, impl, params):
        return self._compare(ctx, case, impl, params, "cotan_laplacian")


class MassParity(_Parity):
    id = "parity.mass_matrix"
    title = "Mass matrix equals the reference"
    equation = "M_impl = M_ref (same kind), relative Frobenius / max norm ≤ 1e-12"

    def variants(self):
        return [{"kind": k} for k in MASS_KINDS]

    def required(self, params):
        return (mass_key(params["kind"]),)

    def run(self, ctx, case, impl, params):
        return self._compare(ctx, case, impl, params, mass_key(params["kind"]))


class AngleDefectParity(_Parity):
    id = "parity.angle_defect"
    title = "Angle defect equals the reference"
    equation = "K_impl = K_ref (boundary π − Σθ), max|ΔK|/2π ≤ 1e-12"
    tolerance_rule = "max(‖ΔK‖₂ / (2π √nV), max|ΔK| / 2π) ≤ τ"
    operators = ("angle_defect",)

    def run(self, ctx, case, impl, params):
        return self._compare(ctx, case, impl, params, "angle_defect")


CHECKS = [LaplacianParity(), MassParity(), AngleDefectParity()]

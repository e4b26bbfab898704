"""Exact identities, verified to machine precision relative to the scale of the computation.

Each tolerance is a rounding-error bound written in terms of the unit roundoff ε = 2⁻⁵² and
the sizes that enter the computation (number of summands, row length k, mesh extent R over
mesh size h); a genuine defect (sign flip, factor 2, wrong boundary term, wrong vertex) is
O(1) relative, many orders of magnitude above these bounds.
"""

from __future__ import annotations

import math

import numpy as np

from ..adapters.base import mass_key
from ..corpus import area_and_first_moment, mean_edge_length
from .base import Check, Context, Result, eps, max_abs, max_row_nnz


def _counted_chi(case) -> tuple[int, str]:
    from ..corpus import USE_CORPUS_TABLE

    if case.expected is not None and USE_CORPUS_TABLE[0]:
        return case.expected.chi, case.expected_source
    F = case.F
    e = np.unique(np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    return int(len(np.unique(F)) - len(e) + len(F)), "counted by the suite from F (V − E + F)"


class GaussBonnet(Check):
    """Σ_v K_v = 2πχ with K_v = 2π − Σθ (interior) and π − Σθ (boundary).

    Tolerance: each of the 3·nF corner angles is computed with an absolute error of a few ulps
    of π, and the nV defects (each of magnitude ≤ 2π) are summed with an error of at most
    nV·2π·ε (recursive summation, worst case). Hence
    ``tol = 4π·ε·(3·nF + nV)`` (a factor 2 over the bound, for acos/atan2 implementations).
    Forgetting the boundary term shifts the sum by π per boundary vertex.
    """

    id = "identity.gauss_bonnet"
    title = "Discrete Gauss–Bonnet"
    equation = "Gauss–Bonnet: Σ_v K_v = 2πχ (K_v = 2π−Σθ inside, π−Σθ on the boundary)"
    operators = ("angle_defect",)

    def run(self, ctx: Context, case, impl, params) -> Result:
        K = ctx.op(impl, "angle_defect")
        chi, source = _counted_chi(case)
        tol = 4 * math.pi * eps() * (3 * len(case.F) + len(case.V))
        return self.make(case.name, impl.name, params, measured=float(K.sum()),
                         expected=2 * math.pi * chi, tolerance=tol, comparison="abs",
                         details={"chi": chi, "expected_source": source})


class LaplacianConstantKernel(Check):
    """L·1 = 0, measured as ‖L·1‖_∞ / ‖L‖_∞ (‖L‖_∞ the max absolute row sum).

    Tolerance: a row sum of k entries in floating point errs by at most (k − 1)·ε·Σ_j|L_ij|,
    and each entry is itself a sum of two cotangents; ``tol = 4·k·ε`` with k the longest row.
    """

    id = "identity.laplacian_constant_kernel"
    title = "Constants in the kernel of L"
    equation = "L·1 = 0 (notes Part I Eq. 11: row sums of the cotan formula vanish)"
    operators = ("cotan_laplacian",)

    def run(self, ctx, case, impl, params) -> Result:
        L = ctx.op(impl, "cotan_laplacian")
        norm = float(abs(L).sum(axis=1).max())
        rows = np.abs(L @ np.ones(L.shape[0]))
        resid = float(rows.max())
        k = max_row_nnz(L)
        worst = int(np.argmax(rows))
        return self.make(case.name, impl.name, params, measured=resid / norm if norm else math.inf,
                         expected=0.0, tolerance=4 * k * eps(), comparison="le",
                         details={"abs_residual": resid, "norm_inf": norm, "max_row_nnz": k,
                                  "worst": {"index": [worst], "elements": [f"vertex {worst}"],
                                            "value": float(rows[worst]), "reference": 0.0}})


class _Symmetry(Check):
    """A = Aᵀ, measured as max|A − Aᵀ| / max|A|.

    Tolerance: both triangles of a symmetric assembly add the same per-face contributions,
    possibly in a different order, so each entry may differ by a few ulps: ``tol = 8ε``.
    """

    def _check(self, ctx, case, impl, params, operator) -> Result:
        A = ctx.op(impl, operator)
        scale = max_abs(A)
        diff = max_abs(A - A.T)
        return self.make(case.name, impl.name, params,
                         measured=diff / scale if scale else math.inf, expected=0.0,
                         tolerance=8 * eps(), comparison="le", details={"max_abs": scale})


class LaplacianSymmetry(_Symmetry):
    __doc__ = _Symmetry.__doc__
    id = "identity.laplacian_symmetry"
    title = "Symmetry of L"
    equation = "L = Lᵀ (cot weights are per edge)"
    operators = ("cotan_laplacian",)

    def run(self, ctx, case, impl, params):
        return self._check(ctx, case, impl, params, "cotan_laplacian")


class MassSymmetry(_Symmetry):
    __doc__ = _Symmetry.__doc__
    id = "identity.mass_symmetry"
    title = "Symmetry of M"
    equation = "M = Mᵀ (L² inner product of hat functions)"

    def variants(self):
        return [{"kind": k} for k in ("galerkin",)]

    def required(self, params):
        return (mass_key(params["kind"]),)

    def run(self, ctx, case, impl, params):
        return self._check(ctx, case, impl, params, mass_key(params["kind"]))


class DirichletEnergyOfEmbedding(Check):
    """tr(Xᵀ L X) = 2|S| for the (centred) vertex positions X.

    On each flat triangle the P1 interpolant of the embedding is the identity map, whose
    surface gradient is the projection onto the triangle plane (squared Frobenius norm 2), so
    ``Σ_d x_dᵀ L x_d = Σ_T |T|·2``. Exact for the cotan Laplacian on any mesh; a sign flip gives
    −2|S|, a missing ½ gives 4|S|. |S| is computed by the suite from V, F.

    Tolerance: L·x cancels terms of size ‖L‖·R to leave a result of size ‖L‖·h (R the extent
    of the centred mesh, h the mean edge length), so the relative error is bounded by about
    k·ε·R/h; ``tol = 16·k·ε·R/h``.
    """

    id = "identity.embedding_dirichlet_energy"
    title = "Dirichlet energy of the embedding"
    equation = "tr(Xᵀ L X) = ∫_S |∇x|² dA = 2|S| (P1 cotan Laplacian, notes Part I Eq. 11)"
    operators = ("cotan_laplacian",)

    def run(self, ctx, case, impl, params):
        L = ctx.op(impl, "cotan_laplacian")
        X = case.V - case.V.mean(axis=0)
        area, _ = area_and_first_moment(case.V, case.F)
        energy = float(np.einsum("ij,ij->", X, L @ X))
        R = float(np.linalg.norm(X, axis=1).max())
        h = mean_edge_length(case.V, case.F)
        tol = 16 * max_row_nnz(L) * eps() * R / h
        return self.make(case.name, impl.name, params, measured=abs(energy / (2 * area) - 1),
                         expected=0.0, tolerance=tol, comparison="le",
                         details={"energy": energy, "two_area": 2 * area, "R_over_h": R / h})


class MassTotalArea(Check):
    """1ᵀ M 1 = |S| for every mass kind (each kind partitions the area among vertices; the
    signed circumcentric cells do so with signs). |S| is computed by the suite from V, F.

    Tolerance: each entry sums ≤ k face terms and the total sums n entries pairwise, so the
    relative error is below (k + log₂ n + 4)·ε; ``tol = 4·(k + log₂ n + 4)·ε``.
    """

    id = "identity.mass_total_area"
    title = "Total mass equals area"
    equation = "1ᵀ M 1 = |S| = Σ_T |T|"

    def variants(self):
        from ..adapters.base import MASS_KINDS

        return [{"kind": k} for k in MASS_KINDS]

    def required(self, params):
        return (mass_key(params["kind"]),)

    def run(self, ctx, case, impl, params):
        M = ctx.op(impl, mass_key(params["kind"]))
        area, _ = area_and_first_moment(case.V, case.F)
        total = float(M.sum())
        tol = 4 * (max_row_nnz(M) + math.log2(max(M.nnz, 2)) + 4) * eps()
        return self.make(case.name, impl.name, params, measured=abs(total / area - 1),
                         expected=0.0, tolerance=tol, comparison="le",
                         details={"total_mass": total, "area": area})


class MassFirstMoment(Check):
    """1ᵀ M X = ∫_S x dA = Σ_T |T|·c_T (c_T the centroid), for the Galerkin and the
    barycentric mass (both integrate P1 functions exactly: the lumping moves a third of each
    triangle to each corner, which preserves the integral of linear functions). Catches mass
    entries attached to the wrong vertices, which the total area cannot see. Computed on
    positions centred at the vertex mean, relative to |S|·R.

    Tolerance as for the total area: ``tol = 4·(k + log₂ n + 4)·ε``.
    """

    id = "identity.mass_first_moment"
    title = "Mass integrates linear functions"
    equation = "1ᵀ M x = ∫_S x dA (Galerkin, barycentric)"

    def variants(self):
        return [{"kind": k} for k in ("galerkin", "barycentric")]

    def required(self, params):
        return (mass_key(params["kind"]),)

    def run(self, ctx, case, impl, params):
        M = ctx.op(impl, mass_key(params["kind"]))
        X = case.V - case.V.mean(axis=0)
        area, moment = area_and_first_moment(X, case.F)
        got = np.asarray(M.sum(axis=0)).ravel() @ X
        R = float(np.linalg.norm(X, axis=1).max())
        err = float(np.abs(got - moment).max()) / (area * R)
        tol = 4 * (max_row_nnz(M) + math.log2(max(M.nnz, 2)) + 4) * eps()
        return self.make(case.name, impl.name, params, measured=err, expected=0.0,
                         tolerance=tol, comparison="le")


CHECKS = [
    GaussBonnet(),
    LaplacianConstantKernel(),
    LaplacianSymmetry(),
    DirichletEnergyOfEmbedding(),
    MassTotalArea(),
    MassSymmetry(),
    MassFirstMoment(),
]

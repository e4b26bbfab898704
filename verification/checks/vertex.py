"""Vertex-based fields (notes Part III): connection curvature, Hermitian/PSD Bochner Laplacian,
Poincaré–Hopf for the smoothest n-direction field, and the sphere spectrum l(l+1) − n².

Operators (adapter protocol, ``verification/adapters/base.py``): ``vertex_face_curvature``,
``vertex_connection_laplacian[n=N]``, ``vertex_mass_matrix[n=N]``, ``vertex_lumped_mass[n=N]``,
``vertex_smoothest_indices[n=N]`` for N in (1, 2, 4).
"""

from __future__ import annotations

import math
import time

import numpy as np
from refimpl.linalg import smallest_eigenpairs

from ..adapters.base import VERTEX_SYMMETRIES, design_singularities
from ..corpus import mean_edge_length
from .base import FAIL, Check, eps, facts, max_abs
from .convergence import fit_rate

RATE_TOL = 0.15
QUICK_LEVELS = (1, 2, 3, 4)
FULL_LEVELS = (1, 2, 3, 4, 5)


def _closed(case):
    e = facts(case)
    if e is None:
        return "no expected topology"
    if e.boundary_loops:
        return "has boundary (the identity is stated for closed surfaces)"
    return None


def _n_variants():
    return [{"n": n} for n in VERTEX_SYMMETRIES]


class VertexGaussBonnet(Check):
    """Σ_t K_t = 2πχ on a closed surface, K_t the per-face curvature (holonomy lift) of the
    vertex-based connection. Tolerance as identity.gauss_bonnet: 4π·ε·(3 nF + nV) doubled
    (the lift sums three corner terms per face)."""

    id = "vertex.curvature_gauss_bonnet"
    title = "Vertex connection: face curvatures sum to 2πχ"
    equation = "Σ_t K_t = 2πχ, K_t = Σ_{v∈t}(r_v − 1)α_v (Eq. 21 rescaling; Part III §2.2)"
    operators = ("vertex_face_curvature",)

    def applies(self, case, params):
        return _closed(case)

    def run(self, ctx, case, impl, params):
        K = ctx.op(impl, "vertex_face_curvature")
        chi = facts(case).chi
        tol = 8 * math.pi * eps() * (3 * len(case.F) + len(case.V))
        return self.make(case.name, impl.name, params, measured=float(K.sum()),
                         expected=2 * math.pi * chi, tolerance=tol, comparison="abs",
                         details={"chi": chi})


class _LaplacianAndMass(Check):
    """A check of the pair (Bochner Laplacian, mass) at each symmetry order n."""

    def variants(self):
        return _n_variants()

    def required(self, params):
        n = params["n"]
        return (f"vertex_connection_laplacian[n={n}]", f"vertex_mass_matrix[n={n}]")


class VertexHermitian(_LaplacianAndMass):
    """A = Aᴴ and M = Mᴴ, max|X − Xᴴ| / max|X| ≤ 8ε (both triangles from the same face
    contributions, conjugated)."""

    id = "vertex.hermitian"
    title = "Vertex Bochner Laplacian and mass are Hermitian"
    equation = "A_ij = conj(A_ji), M_ij = conj(M_ji) (Part III §3.2 Eq. 26, §4.3)"


    def run(self, ctx, case, impl, params):
        A, M = (ctx.op(impl, op) for op in self.required(params))
        ra = max_abs(A - A.conj().T) / max_abs(A)
        rm = max_abs(M - M.conj().T) / max_abs(M)
        return self.make(case.name, impl.name, params, measured=max(ra, rm), expected=0.0,
                         tolerance=8 * eps(), comparison="le",
                         details={"laplacian": ra, "mass": rm})


def _smallest(A, M, k=1):
    n = A.shape[0]
    area = float(np.real(M.sum()))  # 1ᴴ M 1 is not the area in general; only a scale here
    scale = max(abs(area), 1e-300)
    v0 = np.random.default_rng(0).standard_normal(n).astype(complex)
    # opinv=None: a general LU of A − σM, since the A under test need not be PSD at all
    w = smallest_eigenpairs(A, M, -1.0 / scale, k, v0=v0, opinv=None, vectors=False)
    return np.sort(w.real)


class VertexPSD(_LaplacianAndMass):
    """The smallest generalized eigenvalue of A u = λ M u is ≥ 0: measured λ_min·(area scale)
    ≥ −1e-9 (a sign error in the cross terms of ∇Ψ makes A indefinite at O(1))."""

    id = "vertex.laplacian_psd"
    title = "Vertex Bochner Laplacian is positive semi-definite"
    equation = "uᴴ A u = ∫|∇u|² ≥ 0 (Eq. 26)"


    def run(self, ctx, case, impl, params):
        A, M = (ctx.op(impl, op) for op in self.required(params))
        lam = float(_smallest(A, M)[0])
        area = float(np.real(M.diagonal().sum())) * 2  # ≈ area for P1-like masses
        return self.make(case.name, impl.name, params, measured=lam * area, expected=0.0,
                         tolerance=-1e-9, comparison="ge", details={"lambda_min": lam})


class VertexPoincareHopf(Check):
    """n × (sum of the indices of the smoothest n-direction field) = n·χ, exactly."""

    id = "vertex.poincare_hopf"
    title = "Smoothest n-direction field satisfies Poincaré–Hopf"
    equation = "Σ_t index_t = χ (index_t ∈ ℤ/n; Part III §4, Knöppel et al. 2013)"

    def variants(self):
        return _n_variants()

    def required(self, params):
        return (f"vertex_smoothest_indices[n={params['n']}]",)

    def applies(self, case, params):
        return _closed(case)

    def run(self, ctx, case, impl, params):
        k = ctx.op(impl, self.required(params)[0])
        n = params["n"]
        return self.make(case.name, impl.name, params, measured=int(k.sum()),
                         expected=n * facts(case).chi, tolerance=0, comparison="equal",
                         details={"n_singular_faces": int((k != 0).sum()),
                                  "positive": int((k > 0).sum()), "negative": int((k < 0).sum())})


class VertexDesignedSingularities(Check):
    """A field designed with prescribed singularities has exactly those singularities.

    The suite chooses the set (:func:`~verification.adapters.base.design_singularities`:
    ±1/n faces summing to χ, spread by farthest-point sampling), the implementation designs
    an n-direction field with them and reports n × index per face measured with its own
    connection. Measured: the number of faces whose index differs from the prescription
    (expected 0); the details also carry Σ index (= n χ, Poincaré–Hopf). An implementation
    that declines a set it cannot represent exactly is skipped with its reason."""

    id = "vertex.designed_singularities"
    title = "Designed n-direction field has exactly the prescribed singularities"
    equation = ("index_t = prescribed_t on every face, Σ index = χ (Part III §4.1; trivial "
                "connections, Crane et al. 2010)")

    def variants(self):
        return _n_variants()

    def required(self, params):
        return (f"vertex_designed_indices[n={params['n']}]",)

    def applies(self, case, params):
        why = _closed(case)
        if why is None and facts(case).components != 1:
            return "several components (the suite's singularity set is per connected surface)"
        return why

    def run(self, ctx, case, impl, params):
        n = params["n"]
        k = ctx.op(impl, self.required(params)[0])
        want = np.zeros(len(case.F), dtype=np.int64)
        spec = design_singularities(case.V, case.F, n)
        for f, x in spec.items():  # over the handful of prescribed faces
            want[f] = int(x * n)
        wrong = np.flatnonzero(k != want)
        return self.make(case.name, impl.name, params, measured=int(len(wrong)), expected=0,
                         tolerance=0, comparison="equal",
                         details={"n_prescribed": len(spec), "index_sum_times_n": int(k.sum()),
                                  "n_chi": n * facts(case).chi,
                                  "wrong_faces": wrong[:10].tolist()})


class VertexSphereSpectrum(Check):
    """Eigenvalues of A u = λ M u on icospheres cluster at l(l+1) − n² (l ≥ n, multiplicity
    2l+1); the relative error of each cluster mean is fitted against h over ≥ 4 levels and must
    have rate 2 ± 0.15. Variants: n ∈ {1, 2, 4} × {Galerkin (transport-phase) mass, lumped}."""

    id = "vertex.sphere_spectrum"
    title = "Vertex Bochner spectrum on the sphere converges at rate h²"
    equation = "λ → l(l+1) − n², l ≥ n, mult. 2l+1 (DESIGN.md); error O(h²)"
    scope = "study"

    def variants(self):
        return [{"n": n, "mass": m} for n in VERTEX_SYMMETRIES for m in ("galerkin", "lumped")]

    def required(self, params):
        n = params["n"]
        mass = "mass_matrix" if params["mass"] == "galerkin" else "lumped_mass"
        return (f"vertex_connection_laplacian[n={n}]", f"vertex_{mass}[n={n}]")

    def __init__(self, levels: tuple[int, ...] | None = None):
        if levels is not None and len(levels) < 4:
            raise ValueError(f"a rate needs ≥ 4 levels, got {levels}")
        self._levels = levels

    def levels(self, quick):
        return self._levels or (QUICK_LEVELS if quick else FULL_LEVELS)

    def mesh_label(self, quick):
        lv = self.levels(quick)
        return f"icosphere-{lv[0]}..{lv[-1]}"

    def run_study(self, ctx, impl, params, progress=None):
        n = params["n"]
        if ctx.quick and params["mass"] == "lumped" and n != 1:
            return [self.skip(self.mesh_label(True), impl.name, params,
                              "quick mode: the lumped-mass variant runs for n = 1 only")]
        levels = self.levels(ctx.quick)
        ls = list(range(n, n + 2))
        exact = np.array([l * (l + 1) - n * n for l in ls], dtype=float)
        label = self.mesh_label(ctx.quick)
        hs, errs, secs = [], [], []
        for level in levels:
            V, F = ctx.sphere(level)
            t0 = time.perf_counter()
            try:
                A = impl.evaluate(self.required(params)[0], V, F)
                M = impl.evaluate(self.required(params)[1], V, F)
                k = sum(2 * l + 1 for l in ls)
                kk = min(k + 2 * ls[-1] + 3, len(V) - 2)
                v0 = np.random.default_rng(0).standard_normal(len(V)).astype(complex)
                w = np.sort(smallest_eigenpairs(A, M, -1.0, kk, v0=v0, opinv=None,
                                                vectors=False).real)[:k]
            except Exception as exc:  # noqa: BLE001
                r = self.error(label, impl.name, params, exc)
                r.status = FAIL
                return [r]
            secs.append(time.perf_counter() - t0)
            i, e = 0, []
            for l, ex in zip(ls, exact):
                c = w[i:i + 2 * l + 1]
                i += 2 * l + 1
                e.append(abs(c.mean() - ex) / ex)
            errs.append(e)
            hs.append(mean_edge_length(V, F))
            if progress is not None:
                progress()
        errs = np.array(errs)
        out = []
        for j, l in enumerate(ls):
            rate, c = fit_rate(np.array(hs), errs[:, j])
            out.append(self.make(label, impl.name, {**params, "l": l}, measured=rate,
                                 expected=2.0, tolerance=RATE_TOL, comparison="abs",
                                 details={"levels": list(levels), "h": hs, "exact": exact[j],
                                          "mean_rel_error": errs[:, j], "solve_seconds": secs}))
        return out


CHECKS = [VertexGaussBonnet(), VertexHermitian(), VertexPSD(), VertexPoincareHopf(),
          VertexDesignedSingularities(),
          VertexSphereSpectrum()]

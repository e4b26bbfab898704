"""Face-based connection (notes Part I §5–§6): holonomy = angle defect, Gauss–Bonnet through the
holonomy, Poincaré–Hopf for smoothest n-fields and for indices of a given cross field, and the
sphere spectrum of the face n-field energy.

Canonical operators (adapter protocol): ``face_vertex_holonomy``, ``face_nfield_energy[n=N]``,
``face_smoothest_indices[n=N]`` and the method ``field_indices(V, F, field, n)``. The angle
defects, Euler characteristic and face areas are computed by the suite itself from (V, F), so an
implementation is judged against first principles, never against refimpl.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from refimpl.linalg import count_eigenvalues_below, shift_invert_operator

from ..corpus import mean_edge_length
from .base import FAIL, Check, facts, Result, scaled
from .convergence import RATE_TOL, fit_rate
from .face import _normals_areas

HOLONOMY_TOL = 1e-12  # radians; round-off of ~10 wrapped angles is ~1e-14


def _angle_defects(V, F):
    """Suite's own angle defects: 2π − Σθ inside, π − Σθ on the boundary (canonical)."""
    P = V[F]
    ang = np.empty(F.shape)
    for k in range(3):  # the three corners, not a loop over elements
        a, b = P[:, (k + 1) % 3] - P[:, k], P[:, (k + 2) % 3] - P[:, k]
        ang[:, k] = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("fi,fi->f", a, b))
    total = np.bincount(F.ravel(), weights=ang.ravel(), minlength=len(V))
    pairs = np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 2), axis=1)
    uniq, count = np.unique(pairs, axis=0, return_counts=True)
    bv = np.zeros(len(V), bool)
    bv[uniq[count == 1].ravel()] = True
    return np.where(bv, np.pi, 2 * np.pi) - total, bv, len(V) - len(uniq) + len(F)


def _wrap(x):
    return np.pi - np.mod(np.pi - x, 2 * np.pi)


class _Closed(Check):
    def _closed(self, case):
        e = facts(case)
        if e is None:
            return "no expected topology"
        if e.boundary_loops > 0:
            return "Poincaré–Hopf / Gauss–Bonnet without boundary terms: closed meshes only"
        return None


class HolonomyAngleDefect(Check):
    id = "face.holonomy_angle_defect"
    title = "Holonomy of the face Levi-Civita connection around each vertex is its angle defect"
    equation = ("wrap(H_v − κ_v) = 0 at interior vertices, κ_v = 2π − Σθ (notes Part I §6, "
                "'Discrete holonomy'); max over vertices, radians")
    operators = ("face_vertex_holonomy",)

    def run(self, ctx, case, impl, params):
        H = ctx.op(impl, "face_vertex_holonomy")
        kappa, bv, _ = _angle_defects(case.V, case.F)
        if not np.all(np.isfinite(H[~bv])):
            return self.make(case.name, impl.name, params, measured=float("nan"), expected=0.0,
                             tolerance=scaled(HOLONOMY_TOL), comparison="le",
                             message="non-finite holonomy at an interior vertex")
        res = np.abs(_wrap(H[~bv] - kappa[~bv]))
        worst = int(np.flatnonzero(~bv)[np.argmax(res)]) if res.size else -1
        return self.make(case.name, impl.name, params, measured=float(res.max(initial=0.0)),
                         expected=0.0, tolerance=scaled(HOLONOMY_TOL), comparison="le",
                         details={"worst_vertex": worst})


class HolonomyGaussBonnet(_Closed):
    id = "face.holonomy_gauss_bonnet"
    title = "Gauss–Bonnet through the holonomy: Σ_v H_v = 2πχ (holonomies lifted to (−π, π])"
    equation = ("Σ_v wrap(H_v) / 2π = χ on closed meshes whose angle defects all lie in (−π, π) "
                "(notes Part I §6; Introduction §3.4 curvature as holonomy)")
    operators = ("face_vertex_holonomy",)

    def applies(self, case, params):
        return self._closed(case)

    def run(self, ctx, case, impl, params):
        H = ctx.op(impl, "face_vertex_holonomy")
        kappa, _, chi = _angle_defects(case.V, case.F)
        if np.abs(kappa).max() >= np.pi * (1 - 1e-9):
            return self.skip(case.name, impl.name, params,
                             "an angle defect reaches ±π: the (−π, π] lift is ambiguous")
        total = float(_wrap(H).sum() / (2 * np.pi))
        return self.make(case.name, impl.name, params, measured=total, expected=float(chi),
                         tolerance=1e-9, comparison="abs")


class PoincareHopfSmoothest(_Closed):
    id = "face.poincare_hopf_smoothest"
    title = "Poincaré–Hopf for the smoothest face n-direction field"
    equation = "Σ_v n·index_v = n χ (notes Part I §6; Knöppel et al. 2013 face version)"

    def variants(self):
        return [{"n": n} for n in (1, 2, 4, 6)]

    def required(self, params):
        return (f"face_smoothest_indices[n={params['n']}]",)

    def applies(self, case, params):
        return self._closed(case)

    def run(self, ctx, case, impl, params):
        n = params["n"]
        k = ctx.op(impl, f"face_smoothest_indices[n={n}]")
        chi = _angle_defects(case.V, case.F)[2]
        return self.make(case.name, impl.name, params, measured=int(k.sum()), expected=n * chi,
                         tolerance=0, comparison="equal",
                         details={"singular_vertices": int(np.count_nonzero(k)),
                                  "index_values_times_n": sorted(set(int(x) for x in k))})


def suite_cross_field(V, F):
    """A smooth test field built by the suite: the constant ambient vector (1, 0.4, 0.7)
    projected onto each face plane, then turned within the plane by the smooth angle
    0.6 sin(2πx̂) cos(2πŷ) (x̂, ŷ the face centroid in bounding-box units). It vanishes only near
    the few points where the normal is parallel to the ambient vector, inside faces."""
    n, _ = _normals_areas(V, F)
    w = np.array([1.0, 0.4, 0.7])
    u = w[None, :] - (n @ w)[:, None] * n
    lo, hi = V.min(axis=0), V.max(axis=0)
    c = (V[F].mean(axis=1) - lo) / np.maximum(hi - lo, 1e-300)
    t = 0.6 * np.sin(2 * np.pi * c[:, 0]) * np.cos(2 * np.pi * c[:, 1])
    return np.cos(t)[:, None] * u + np.sin(t)[:, None] * np.cross(n, u)


class PoincareHopfCrossField(_Closed):
    id = "face.poincare_hopf_cross_field"
    title = "Indices of a given face cross field satisfy Poincaré–Hopf"
    equation = ("Σ_v 4·index_v = 4χ for the suite's 4-RoSy field (Part I §6: any non-vanishing "
                "field); libigl: comb_cross_field + cross_field_mismatch + "
                "find_cross_field_singularities")

    def variants(self):
        return [{"n": 4}]

    def required(self, params):
        return (f"face_field_indices[n={params['n']}]",)

    def applies(self, case, params):
        return self._closed(case)

    def run(self, ctx, case, impl, params):
        n = params["n"]
        u = suite_cross_field(case.V, case.F)
        k = impl.field_indices(case.V, case.F, u, n)
        chi = _angle_defects(case.V, case.F)[2]
        details = {"singular_vertices": int(np.count_nonzero(k)),
                   "index_values_times_n": sorted(set(int(x) for x in k))}
        if ctx.reference is not None and ctx.reference.supports(f"face_field_indices[n={n}]"):
            ref = ctx.reference.field_indices(case.V, case.F, u, n)
            details["same_singular_vertices_as_reference"] = bool(
                np.array_equal(k != 0, ref != 0))
            details["agrees_with_reference_mod_n"] = bool(np.all((k - ref) % n == 0))
        return self.make(case.name, impl.name, params, measured=int(k.sum()), expected=n * chi,
                         tolerance=0, comparison="equal", details=details)


def nfield_sphere_spectrum(A, areas, k):
    """The k smallest eigenvalues of A w = λ diag(areas) w (A complex Hermitian PSD), with the
    Sylvester-inertia guard of :func:`.convergence.sphere_spectrum` (k must end a cluster)."""
    nF = A.shape[0]
    M = sp.diags(areas.astype(np.complex128)).tocsc()
    sigma = -1.0 / areas.sum()
    op, _ = shift_invert_operator(A, M, sigma)  # A − σM Hermitian positive definite (σ < 0)
    kk, counts = k + 4, []
    for attempt, f in enumerate((2, 3, 4)):
        v0 = np.random.default_rng(attempt).standard_normal(nF).astype(np.complex128)
        lam = np.sort(sla.eigsh(A.tocsc(), k=kk, M=M, sigma=sigma, which="LM", OPinv=op, v0=v0,
                                tol=1e-10, ncv=min(nF - 1, f * kk + 1),
                                return_eigenvectors=False))
        gap = lam[k] - lam[k - 1] > 1e-6 * abs(lam[k])
        counts.append(count_eigenvalues_below(A, M, 0.5 * (lam[k - 1] + lam[k])) if gap else -1)
        if counts[-1] == k:
            return lam[:k]
    raise RuntimeError(f"eigsh kept missing eigenvalues: inertia counts {counts}, expected {k}")


class NFieldSphereSpectrum(Check):
    id = "face.nfield_sphere_spectrum"
    title = "Face n-field energy on the unit sphere: λ → n (mult. 2n+1) and 3n+2 (mult. 2n+3)"
    equation = ("A w = λ diag(|t|) w; Bochner spectrum l(l+1) − n², l = n, n+1; relative error "
                "of the cluster means O(h²) (Knöppel et al. 2013; DESIGN.md)")
    scope = "study"
    expected_rate = 2.0
    sizes = (2, 3, 4, 5)
    quick_sizes = (1, 2, 3, 4)

    def levels(self, quick: bool) -> tuple:
        return self.quick_sizes if quick else self.sizes

    def mesh_label(self, quick: bool) -> str:
        lv = self.levels(quick)
        return f"icosphere-{lv[0]}..{lv[-1]}"

    def variants(self):
        return [{"n": n} for n in (1, 2, 4)]

    def required(self, params):
        return (f"face_nfield_energy[n={params['n']}]",)

    def run_study(self, ctx, impl, params, progress=None):
        n = params["n"]
        label = self.mesh_label(ctx.quick)
        if ctx.quick and n > 2:
            # icosphere(1) (80 faces) is pre-asymptotic for n = 4: the 3n+2 cluster's fitted rate
            # over levels 1-4 is 2.47; the full run (levels 2-5) measures 2.13
            return [self.skip(label, impl.name, {**params, "cluster": c},
                              "quick mode: n > 2 needs levels 2-5 (full run)") for c in ("n", "3n+2")]
        hs, e1, e2, first, secs = [], [], [], [], []
        for level in self.levels(ctx.quick):
            V, F = ctx.sphere(level)
            t0 = time.perf_counter()
            try:
                A = impl.evaluate(f"face_nfield_energy[n={n}]", V, F)
                _, areas = _normals_areas(V, F)
                lam = nfield_sphere_spectrum(A, areas, 4 * n + 4)
            except Exception as exc:  # noqa: BLE001
                return [Result(self.id, self.title, label, impl.name, FAIL, self.equation,
                               message=f"{type(exc).__name__}: {exc}", params=dict(params))]
            secs.append(time.perf_counter() - t0)
            hs.append(mean_edge_length(V, F))
            first.append(float(lam[0]))
            e1.append(abs(lam[:2 * n + 1].mean() - n) / n)
            e2.append(abs(lam[2 * n + 1:].mean() - (3 * n + 2)) / (3 * n + 2))
            if progress is not None:
                progress()
        out = []
        for cluster, err in (("n", e1), ("3n+2", e2)):
            ok = np.all(np.asarray(err) > 0)
            rate = fit_rate(np.asarray(hs), np.asarray(err))[0] if ok else float("nan")
            out.append(self.make(label, impl.name, {**params, "cluster": cluster}, measured=rate,
                                 expected=self.expected_rate, tolerance=RATE_TOL,
                                 comparison="abs",
                                 details={"h": hs, "error": err, "smallest": first,
                                          "seconds": secs}))
        return out


CHECKS = [HolonomyAngleDefect(), HolonomyGaussBonnet(), PoincareHopfSmoothest(),
          PoincareHopfCrossField(), NFieldSphereSpectrum()]

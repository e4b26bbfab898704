"""Face-based fields (notes Part I §2–§4): identities, harmonic dimension, parity, convergence.

Everything is computed from the canonical operators of the adapter protocol (``face_gradient``
G, ``cr_gradient`` G_cr, ``cr_laplacian`` L_e, ``cr_mass_matrix``, ``cotan_laplacian`` L) plus
quantities the suite computes itself from (V, F): unit face normals n, areas |t| (the inner
product of Eq. 7, ``M_F``), the quarter turn ``J u = n × u`` and the averaging operator
``A = ½`` on canonical edges (errata E1). The Hodge–Helmholtz projection used by the dimension
and convergence checks is the suite's own (pinned normal equations, factored by the shared SPD
solver :func:`refimpl.linalg.spd_factor`: CHOLMOD when installed, SuperLU in symmetric mode
otherwise), so an implementation is judged only by its gradients.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from refimpl.linalg import spd_factor
from refimpl.topology import canonical_edges

from ..corpus import mean_edge_length
from .base import FAIL, Check, facts, max_abs, Result, scaled
from .convergence import RATE_TOL, fit_rate, sphere_spectrum
from .parity import CONDITIONED_RULE, CONDITIONED_UNITS, _Parity

IDENTITY_TOL = 1e-12
HARMONIC_REL_TOL = 1e-10


# -- geometry the suite computes itself ---------------------------------------------------------

def _normals_areas(V, F):
    c = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    dbl = np.linalg.norm(c, axis=1)
    return c / dbl[:, None], 0.5 * dbl


def _rotation(n):
    nF = len(n)
    rows = np.repeat(np.arange(3 * nF), 2)
    f = np.arange(nF)
    cols, vals = [], []
    for c in range(3):  # the three components, not a loop over elements
        c1, c2 = (c + 1) % 3, (c + 2) % 3
        cols.append(np.stack([3 * f + c2, 3 * f + c1], 1))
        vals.append(np.stack([n[:, c1], -n[:, c2]], 1))
    cols = np.stack(cols, 1).reshape(-1)
    vals = np.stack(vals, 1).reshape(-1)
    return sp.csr_matrix((vals, (rows, cols)), shape=(3 * nF, 3 * nF))


def _averaging(F, nV):
    E = canonical_edges(F)
    nE = len(E)
    return sp.csr_matrix((np.full(2 * nE, 0.5), (np.repeat(np.arange(nE), 2), E.reshape(-1))),
                         shape=(nE, nV)), E


def _boundary_edges(F, E, nV):
    pairs = np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 2), axis=1)
    count = np.bincount(np.searchsorted(E[:, 0] * nV + E[:, 1], pairs[:, 0] * nV + pairs[:, 1]),
                        minlength=len(E))
    return count == 1


class _Projector:
    """Galerkin projection onto range(G) and range(J G_cr[:, free]) in Eq. 7 (pinned)."""

    def __init__(self, G, Gcr, J, areas, free_edges):
        self.G, self.J, self.w = G.tocsr(), J, np.repeat(areas, 3)
        self.Gcr = Gcr.tocsr()[:, np.flatnonzero(free_edges)]
        Mf = sp.diags(self.w)
        self._lu = [self._factor((X.T @ Mf @ X).tocsr(), pin) for X, pin in
                    ((self.G, True), (self.Gcr, not (~free_edges).any()))]

    @staticmethod
    def _factor(A, pin):
        n = A.shape[0]
        keep = np.ones(n, bool)
        if pin:
            _, labels = connected_components(A, directed=False)
            _, first = np.unique(labels, return_index=True)
            keep[first] = False
        sub = A[keep][:, keep].tocsc()  # SPD: one unknown pinned per component
        return keep, spd_factor(sub)

    def _solve(self, i, b):
        keep, lu = self._lu[i]
        x = np.zeros(len(keep))
        x[keep] = lu.solve(b[keep])
        return x

    def parts(self, u):
        mu = self.w * u
        grad = self.G @ self._solve(0, self.G.T @ mu)
        Ju = self.J @ u
        rot = self.J @ (self.Gcr @ self._solve(1, -(self.Gcr.T @ (self.w * Ju))))
        return grad, rot, u - grad - rot


def _tangent_random(n, k, seed):
    rng = np.random.default_rng(seed)
    U = rng.standard_normal((k, len(n), 3))
    return U - np.einsum("kfi,fi->kf", U, n)[:, :, None] * n[None]


# -- per-mesh identity checks -------------------------------------------------------------------

class _FaceCheck(Check):
    def _closed_only(self, case):
        if facts(case) is not None and facts(case).boundary_loops > 0:
            return "holds on closed meshes only (boundary edges break it; errata E7, E9)"
        return None

    def _result(self, case, impl, params, rel, details=None):
        return self.make(case.name, impl.name, params, measured=rel, expected=0.0,
                         tolerance=scaled(IDENTITY_TOL), comparison="le",
                         details=details or {})


class CRAveraging(_FaceCheck):
    id = "face.cr_averaging"
    title = "CR gradient of averaged vertex values is the P1 gradient"
    equation = "G_cr A = G with A_ij,i = A_ij,j = ½ (notes Part I §2; errata E1)"
    operators = ("face_gradient", "cr_gradient")

    def run(self, ctx, case, impl, params):
        G, Gcr = ctx.op(impl, "face_gradient"), ctx.op(impl, "cr_gradient")
        A, _ = _averaging(case.F, len(case.V))
        return self._result(case, impl, params, max_abs(Gcr @ A - G) / max_abs(G))


class MixedCurlFree(_FaceCheck):
    id = "face.mixed_curl_free"
    title = "Gradients are curl-free, rotated gradients divergence-free (mixed operators)"
    equation = ("curl_e∘G = G_crᵀ M_F J G = 0, curl_v∘G_cr = Gᵀ M_F J G_cr = 0 (Part I §3, §4); "
                "relative to max|G_cr| max|G| max|t|")
    operators = ("face_gradient", "cr_gradient")

    def applies(self, case, params):
        return self._closed_only(case)

    def run(self, ctx, case, impl, params):
        G, Gcr = ctx.op(impl, "face_gradient"), ctx.op(impl, "cr_gradient")
        n, a = _normals_areas(case.V, case.F)
        MJ = sp.diags(np.repeat(a, 3)) @ _rotation(n)
        scale = max_abs(G) * max_abs(Gcr) * a.max()
        r1 = max_abs(Gcr.T @ MJ @ G) / scale
        r2 = max_abs(G.T @ MJ @ Gcr) / scale
        return self._result(case, impl, params, max(r1, r2),
                            {"curl_e_of_G": r1, "curl_v_of_G_cr": r2})


class CRPairingCounterexample(_FaceCheck):
    id = "face.cr_pairing_not_orthogonal"
    title = "CR gradients and CR rotated gradients are NOT orthogonal (notes' claim fails)"
    equation = ("max |G_crᵀ M_F J G_cr| = 2 exactly: ⟨⟨∇ψ_a, J∇ψ_b⟩⟩ = ±2 for two edges of one "
                "triangle (errata E7)")
    operators = ("cr_gradient",)

    def run(self, ctx, case, impl, params):
        Gcr = ctx.op(impl, "cr_gradient")
        n, a = _normals_areas(case.V, case.F)
        P = Gcr.T @ sp.diags(np.repeat(a, 3)) @ _rotation(n) @ Gcr
        return self.make(case.name, impl.name, params, measured=max_abs(P), expected=2.0,
                         tolerance=scaled(1e-10), comparison="abs")


class Eq12Laplacian(_FaceCheck):
    id = "face.eq12_laplacian"
    title = "Averaged CR Laplacian is the cotan Laplacian"
    equation = "Aᵀ L_e A = L with A = ½ (notes Part I Eq. 12; errata E1)"
    operators = ("cr_laplacian", "cotan_laplacian")

    def run(self, ctx, case, impl, params):
        Le, L = ctx.op(impl, "cr_laplacian"), ctx.op(impl, "cotan_laplacian")
        A, _ = _averaging(case.F, len(case.V))
        return self._result(case, impl, params, max_abs(A.T @ Le @ A - L) / max_abs(L))


class CRGalerkin(_FaceCheck):
    id = "face.cr_laplacian_galerkin"
    title = "CR Laplacian is the Gram matrix of CR gradients"
    equation = "L_e = G_crᵀ M_F G_cr = −div_e ∘ G_cr (notes Part I Eq. 8, Eq. 10)"
    operators = ("cr_laplacian", "cr_gradient")

    def run(self, ctx, case, impl, params):
        Le, Gcr = ctx.op(impl, "cr_laplacian"), ctx.op(impl, "cr_gradient")
        _, a = _normals_areas(case.V, case.F)
        return self._result(case, impl, params,
                            max_abs(Gcr.T @ sp.diags(np.repeat(a, 3)) @ Gcr - Le) / max_abs(Le))


class HarmonicDimension(_FaceCheck):
    id = "face.harmonic_dimension"
    title = "Dimension of the discrete harmonic face fields"
    equation = ("dim = 2g closed; 2g + b − 1 with boundary (g = 0 on boundary edges, "
                "'tangential'); mixed elements, Part I §4, errata E9")
    operators = ("face_gradient", "cr_gradient")

    def applies(self, case, params):
        e = facts(case)
        if e is None:
            return "no expected topology"
        if e.boundary_loops > 0 and e.components > 1:
            return "per-component count with boundary not tabulated for several components"
        return None

    def run(self, ctx, case, impl, params):
        e = facts(case)
        expect = 2 * e.genus + (e.boundary_loops - 1 if e.boundary_loops else 0)
        G, Gcr = ctx.op(impl, "face_gradient"), ctx.op(impl, "cr_gradient")
        V, F = case.V, case.F
        n, a = _normals_areas(V, F)
        _, E = _averaging(F, len(V))
        free = ~_boundary_edges(F, E, len(V))
        proj = _Projector(G, Gcr, _rotation(n), a, free)
        k = expect + 4
        U = _tangent_random(n, k, seed=0)
        H = []
        for u in U:
            h = proj.parts(u.reshape(-1))[2]
            H.append(proj.parts(h)[2])
        W = np.stack(H) * np.sqrt(np.repeat(a, 3))[None]
        energy = float(np.einsum("kfi,kfi,f->", U, U, a)) / k
        ev = np.sort(np.linalg.eigvalsh(W @ W.T))[::-1] / energy
        dim = int(np.sum(ev > HARMONIC_REL_TOL))
        return self.make(case.name, impl.name, params, measured=dim, expected=expect,
                         tolerance=0, comparison="equal",
                         details={"gram_eigenvalues": ev.tolist(), "samples": k})


# -- parity -------------------------------------------------------------------------------------

class _FaceParity(_Parity):
    operator: str

    def run(self, ctx, case, impl, params):
        return self._compare(ctx, case, impl, params, self.operator)


class FaceGradientParity(_FaceParity):
    id = "parity.face_gradient"
    title = "P1 face gradient equals the reference"
    equation = "G_impl = G_ref (3nF × nV, row 3f + c), relative norm ≤ 1e-12"
    operators = ("face_gradient",)
    operator = "face_gradient"


class CRLaplacianParity(_FaceParity):
    id = "parity.cr_laplacian"
    title = "Crouzeix–Raviart Laplacian equals the reference"
    equation = ("L_e,impl = L_e,ref (canonical edges, PSD; Part I Eq. 10), per entry within "
                "max(1e-12 × scale, 16 u κ_ij) (κ: conditioning of the cotangents)")
    units = CONDITIONED_UNITS
    tolerance_rule = CONDITIONED_RULE
    operators = ("cr_laplacian",)
    operator = "cr_laplacian"


class CRMassParity(_FaceParity):
    id = "parity.cr_mass_matrix"
    title = "Crouzeix–Raviart mass equals the reference"
    equation = "M_e,impl = M_e,ref (diagonal, |t|/3 per incident face), relative norm ≤ 1e-12"
    operators = ("cr_mass_matrix",)
    operator = "cr_mass_matrix"


# -- convergence studies ------------------------------------------------------------------------

class _Study(Check):
    scope = "study"
    expected_rate: float
    sizes: tuple  # refinement levels (icospheres) or grid sizes (tori); at least 4

    def levels(self, quick: bool) -> tuple:
        return tuple(self.sizes)

    def mesh_label(self, quick: bool) -> str:
        return f"{self.family}-{self.sizes[0]}..{self.sizes[-1]}"

    def _rate_result(self, label, impl, params, h, err, extra):
        if np.any(np.asarray(err) <= 0) or not np.all(np.isfinite(err)):
            rate = float("nan")
        else:
            rate, _ = fit_rate(np.asarray(h), np.asarray(err))
        return self.make(label, impl.name, params, measured=rate, expected=self.expected_rate,
                         tolerance=RATE_TOL, comparison="abs",
                         details={"h": list(h), "error": list(err), **extra})

    def _fail(self, label, impl, params, exc):
        return Result(self.id, self.title, label, impl.name, FAIL, self.equation,
                      message=f"{type(exc).__name__}: {exc}", params=dict(params))


class SphereDecompositionRate(_Study):
    id = "face.sphere_decomposition_rate"
    title = "Hodge decomposition of ∇z + J∇(xy) on the sphere converges at rate h"
    equation = "‖∇f_h − ∇z‖ / ‖∇z‖ = O(h) (Eq. 7 norm; mixed elements, Part I Eq. 13–14)"
    operators = ("face_gradient", "cr_gradient")
    expected_rate = 1.0
    sizes = (3, 4, 5, 6)
    family = "icosphere"

    def run_study(self, ctx, impl, params, progress=None):
        label = self.mesh_label(ctx.quick)
        hs, eg, er, eh = [], [], [], []
        for level in self.sizes:
            V, F = ctx.sphere(level)
            try:
                G, Gcr = impl.evaluate("face_gradient", V, F), impl.evaluate("cr_gradient", V, F)
                n, a = _normals_areas(V, F)
                c = V[F].mean(axis=1)
                c /= np.linalg.norm(c, axis=1)[:, None]

                def plane(w, nn):
                    return w - np.einsum("fi,fi->f", w, nn)[:, None] * nn

                grad = plane(plane(np.tile([0.0, 0, 1], (len(F), 1)), c), n)
                rot = plane(np.cross(c, plane(np.stack([c[:, 1], c[:, 0], 0 * c[:, 0]], 1), c)), n)
                proj = _Projector(G, Gcr, _rotation(n), a, np.ones(Gcr.shape[1], bool))
                g_h, r_h, h_h = proj.parts((grad + rot).reshape(-1))
            except Exception as exc:  # noqa: BLE001
                return [self._fail(label, impl, params, exc)]
            w = np.repeat(a, 3)

            def nrm(x):
                return float(np.sqrt(np.sum(w * x * x)))

            hs.append(mean_edge_length(V, F))
            eg.append(nrm(g_h - grad.reshape(-1)) / nrm(grad.reshape(-1)))
            er.append(nrm(r_h - rot.reshape(-1)) / nrm(rot.reshape(-1)))
            eh.append(nrm(h_h) / nrm((grad + rot).reshape(-1)))
            if progress is not None:
                progress()
        out = [self._rate_result(label, impl, {**params, "part": "gradient"}, hs, eg, {}),
               self._rate_result(label, impl, {**params, "part": "rotated_gradient"}, hs, er, {})]
        out.append(self.make(label, impl.name, {**params, "part": "harmonic"}, measured=max(eh),
                             expected=0.0, tolerance=scaled(1e-10), comparison="le",
                             message="genus 0: the harmonic part must vanish at every level"))
        return out


class TorusHarmonicRate(_Study):
    id = "face.torus_harmonic_rate"
    title = "Harmonic part on a torus of revolution converges at rate h"
    equation = ("u = ∇z + 0.7∇φ − 0.3 J∇φ, ∇φ = (−y, x, 0)/ρ²; ‖h_h − h‖/‖h‖ = O(h) "
                "(Part I §4; DESIGN.md torus harmonic forms)")
    operators = ("face_gradient", "cr_gradient")
    expected_rate = 1.0
    sizes = (12, 24, 48, 96)
    family = "torus(1,0.4)"

    def study_families(self, quick):
        from ..corpus import torus_family

        return [torus_family(1.0, 0.4, 2 * s, s) for s in self.sizes]

    def run_study(self, ctx, impl, params, progress=None):
        from refimpl.families import torus

        R, r = 1.0, 0.4
        label = self.mesh_label(ctx.quick)
        hs, err = [], []
        for s in self.sizes:
            m = torus(R, r, 2 * s, s)
            V, F = np.asarray(m.V), np.asarray(m.F)
            try:
                G, Gcr = impl.evaluate("face_gradient", V, F), impl.evaluate("cr_gradient", V, F)
            except Exception as exc:  # noqa: BLE001
                return [self._fail(label, impl, params, exc)]
            n, a = _normals_areas(V, F)
            c = V[F].mean(axis=1)
            rho2 = c[:, 0] ** 2 + c[:, 1] ** 2
            dphi = np.stack([-c[:, 1], c[:, 0], 0 * rho2], 1) / rho2[:, None]
            ring = np.stack([c[:, 0], c[:, 1], 0 * rho2], 1) * (R / np.sqrt(rho2))[:, None]
            ns = (c - ring) / np.linalg.norm(c - ring, axis=1)[:, None]

            def plane(w):
                return w - np.einsum("fi,fi->f", w, n)[:, None] * n

            h_ex = plane(0.7 * dphi - 0.3 * np.cross(ns, dphi)).reshape(-1)
            u = plane(np.tile([0.0, 0, 1], (len(F), 1))).reshape(-1) + h_ex
            proj = _Projector(G, Gcr, _rotation(n), a, np.ones(Gcr.shape[1], bool))
            h_h = proj.parts(u)[2]
            w = np.repeat(a, 3)
            hs.append(mean_edge_length(V, F))
            err.append(float(np.sqrt(np.sum(w * (h_h - h_ex) ** 2) / np.sum(w * h_ex ** 2))))
            if progress is not None:
                progress()
        return [self._rate_result(label, impl, params, hs, err, {})]


class CRSphereSpectrum(_Study):
    id = "face.cr_sphere_spectrum"
    title = "Crouzeix–Raviart Laplacian spectrum on the sphere converges at rate h²"
    equation = "L_e x = λ M_e x: cluster means → l(l+1), l = 2, 3 (mult. 2l+1), O(h²)"
    operators = ("cr_laplacian", "cr_mass_matrix")
    expected_rate = 2.0
    sizes = (2, 3, 4, 5)
    family = "icosphere"

    def run_study(self, ctx, impl, params, progress=None):
        label = self.mesh_label(ctx.quick)
        hs, errs, secs = [], [], []
        for level in self.sizes:
            V, F = ctx.sphere(level)
            t0 = time.perf_counter()
            try:
                w, _ = sphere_spectrum(impl.evaluate("cr_laplacian", V, F),
                                       impl.evaluate("cr_mass_matrix", V, F), 3)
            except Exception as exc:  # noqa: BLE001
                return [self._fail(label, impl, params, exc)]
            secs.append(time.perf_counter() - t0)
            hs.append(mean_edge_length(V, F))
            errs.append([abs(w[l * l:(l + 1) ** 2].mean() - l * (l + 1)) / (l * (l + 1)) for l in (2, 3)])
            if progress is not None:
                progress()
        errs = np.array(errs)
        return [self._rate_result(label, impl, {**params, "l": l}, hs, errs[:, i].tolist(),
                                  {"seconds": secs}) for i, l in enumerate((2, 3))]


PARITY_CHECKS = [FaceGradientParity(), CRLaplacianParity(), CRMassParity()]
CHECKS = [CRAveraging(), MixedCurlFree(), CRPairingCounterexample(), Eq12Laplacian(),
          CRGalerkin(), HarmonicDimension(), *PARITY_CHECKS, SphereDecompositionRate(),
          TorusHarmonicRate(), CRSphereSpectrum()]

"""Intrinsic Delaunay triangulations (issue 17): the circumcentric operators where they break.

Family: the non-Delaunay unit spheres of ``findings.nondelaunay_sphere_spectrum`` (every vertex of
``refimpl.families.icosphere(level)`` moved tangentially by 0.3 × its mean incident edge length,
seeded; a few percent of the edges then have cot α + cot β < 0 — reported per level from the
positions). The implementation provides only its **intrinsic Delaunay triangulation**, through
the optional adapter method ``intrinsic_delaunay(V, F) -> (F_idt, lengths)`` (``lengths`` one per
canonical edge of ``F_idt``: sorted pairs (i, j), i < j, in lexicographic order); an adapter
without it is skipped. Everything else is computed here from those edge lengths, independently
of refimpl (law of cosines, Heron):

* validity: same vertex set and face count, every interior ``cot α + cot β ≥ −1e-12`` (Delaunay),
  the total area and every vertex angle sum equal to those of the input to 1e-10 (the flips
  are isometries of the surface); a violation fails the result;
* ``intrinsic.hodge_spectrum``: the 1-form Hodge Laplacian ``M = d1ᵀ⋆2 d1 + ⋆1 d0 ⋆0⁻¹ d0ᵀ ⋆1``
  (notes Part II Eq. 17) with the circumcentric stars of the intrinsic mesh, ``M c = λ ⋆1 c``:
  clusters l = 1, 2 (6 and 10 values) → 2 and 6; the fitted rate of the max relative error over
  ≥ 4 levels is asserted at 2 ± 0.3 (as ``convergence.hodge_spectrum`` on Delaunay spheres);
* ``intrinsic.smoothest_nfield``: the face n-field energy with DEC weights ``|e|/|e*| =
  2/(cot α + cot β)`` and the Levi-Civita connection of the intrinsic faces (notes Part I §6;
  Knöppel et al. 2013, face version), ``A w = λ |t| w``: the smallest eigenvalue tends to n
  (``l(l+1) − n²`` at l = n). n = 1: fitted rate asserted at 2 ± 0.3. n = 4: the error is
  pre-asymptotic at these sizes (successive rates fall toward 2 from above), so the assertion is
  one-sided, rate ≥ 2 − 0.3: at least the O(h²) of the theory.

Both run in the default (full) selection on icosphere levels 2..5 and are skipped, with that
reason, by ``--quick`` (whose budget they would exceed); a check built with explicit
``levels`` runs in either mode.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from refimpl.topology import edge_incidence

from ..corpus import mean_edge_length
from .base import FAIL, Check, Result
from .convergence import MIN_LEVELS, fit_rate
from .findings import FRACTION, SEED, negative_weight_fraction, perturbed_sphere

RATE = 2.0
RATE_TOL = 0.3
DELAUNAY_ATOL = 1e-12
ISOMETRY_RTOL = 1e-10


def provider(impl):
    return getattr(impl, "intrinsic_delaunay", None)


def _edges(F):
    """Canonical edges (sorted pairs, lexicographic), face_edges (nF, 3) (local edge k opposite
    corner k) and face_edge_signs (+1 where the face walks the edge from low to high): the
    numbering convention of the protocol, :func:`refimpl.topology.edge_incidence`."""
    inc = edge_incidence(F, int(F.max()) + 1)
    return inc.edges, inc.face_edges, inc.face_edge_signs


def _heron(l):
    """Triangle areas from the three side lengths (Kahan's stable form of Heron's formula)."""
    s = np.sort(l, axis=1)[:, ::-1]
    a, b, c = s[:, 0], s[:, 1], s[:, 2]
    q = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c))
    return 0.25 * np.sqrt(np.maximum(q, 0.0))


def intrinsic_geometry(F, lengths):
    """From faces and canonical edge lengths: a dict with edges, face_edges, signs, corner
    lengths l (nF, 3), areas, corner cotangents and angles, interior/boundary edge flags,
    edge faces (nE, 2) and the local index of each edge in them."""
    F = np.asarray(F, dtype=np.int64)
    E, fe, sg = _edges(F)
    ell = np.asarray(lengths, dtype=np.float64)
    if ell.shape != (len(E),):
        raise ValueError(f"lengths has shape {ell.shape}, expected ({len(E)},)")
    l = ell[fe]
    A = _heron(l)
    l2 = l * l
    cot = np.empty_like(l)
    ang = np.empty_like(l)
    for k in range(3):  # the three corners of a triangle
        p, q = (k + 1) % 3, (k + 2) % 3
        cot[:, k] = (l2[:, p] + l2[:, q] - l2[:, k]) / (4.0 * A)
        ang[:, k] = np.arctan2(4.0 * A, l2[:, p] + l2[:, q] - l2[:, k])
    nE = len(E)
    cnt = np.bincount(fe.ravel(), minlength=nE)
    order = np.argsort(fe.ravel(), kind="stable")
    slots = np.full((nE, 2), -1, np.int64)
    starts = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    slots[:, 0] = order[starts]
    two = cnt == 2
    slots[two, 1] = order[starts[two] + 1]
    ef = np.where(slots >= 0, slots // 3, -1)
    el = np.where(slots >= 0, slots % 3, -1)
    return dict(F=F, E=E, fe=fe, sg=sg, l=l, area=A, cot=cot, ang=ang, interior=two, ef=ef,
                el=el, nV=int(F.max()) + 1)


def dec_stars(g):
    """Circumcentric ⋆0 (signed Voronoi areas), ⋆1 ((cot α + cot β)/2), ⋆2 (1/|t|), d0, d1."""
    F, fe, cot, l = g["F"], g["fe"], g["cot"], g["l"]
    nE, nV, nF = len(g["E"]), g["nV"], len(F)
    s1 = 0.5 * np.bincount(fe.ravel(), weights=cot.ravel(), minlength=nE)
    s0 = np.zeros(nV)
    for k in range(3):  # corner k touches the edges opposite corners k+1 and k+2
        p, q = (k + 1) % 3, (k + 2) % 3
        s0 += np.bincount(F[:, k], weights=(l[:, p] ** 2 * cot[:, p] + l[:, q] ** 2 * cot[:, q])
                          / 8.0, minlength=nV)
    E = g["E"]
    d0 = sp.csr_matrix((np.tile([-1.0, 1.0], nE), E.ravel(), np.arange(0, 2 * nE + 1, 2)),
                       shape=(nE, nV))
    d1 = sp.csr_matrix((g["sg"].ravel(), fe.ravel(), np.arange(0, 3 * nF + 1, 3)),
                       shape=(nF, nE))
    return s0, s1, 1.0 / g["area"], d0, d1


def nfield_energy(g, n):
    """(A, M): ``A = Dᴴ diag(w) D``, ``(D x)_e = x_R − exp(i n ρ_e) x_L`` over interior edges,
    ``w = 2/(cot α + cot β)``, ρ_e the change of the edge direction's angle between the layout
    frames of L and R (e1 along corner 0 → corner 1); ``M = diag(|t|)``."""
    ie = np.flatnonzero(g["interior"])
    ef, el = g["ef"][ie], g["el"][ie]
    l, A = g["l"], g["area"]
    c = l[:, 2]
    P = np.zeros((len(l), 3, 2))
    P[:, 1, 0] = c
    P[:, 2, 0] = (l[:, 2] ** 2 + l[:, 1] ** 2 - l[:, 0] ** 2) / (2.0 * c)
    P[:, 2, 1] = 2.0 * A / c
    theta = []
    for side in (0, 1):
        f, k = ef[:, side], el[:, side]
        t = (P[f, (k + 2) % 3] - P[f, (k + 1) % 3]) * g["sg"][f, k][:, None]
        theta.append(np.arctan2(t[:, 1], t[:, 0]))
    rho = theta[1] - theta[0]
    s = np.bincount(g["fe"].ravel(), weights=g["cot"].ravel(), minlength=len(g["E"]))[ie]
    w = 2.0 / s
    m = len(ie)
    D = sp.csr_matrix((np.stack([-np.exp(1j * n * rho), np.ones(m)], 1).ravel(), ef.ravel(),
                       np.arange(0, 2 * m + 1, 2)), shape=(m, len(l)))
    Aop = (D.conj().T @ sp.diags(w) @ D).tocsc()
    return Aop, sp.diags(A.astype(np.complex128)).tocsc()


def validate_idt(V, F, F_idt, lengths):
    """The intrinsic mesh is a Delaunay triangulation of the same surface: returns
    (geometry dict, problems list, measurements dict)."""
    problems = []
    F_idt = np.asarray(F_idt, dtype=np.int64)
    if F_idt.shape != F.shape or F_idt.max() + 1 != len(V):
        problems.append(f"intrinsic faces {F_idt.shape} on {F_idt.max() + 1} vertices, input "
                        f"{F.shape} on {len(V)}")
        return None, problems, {}
    g = intrinsic_geometry(F_idt, lengths)
    E0, fe0, _ = _edges(F)
    g0 = intrinsic_geometry(F, np.linalg.norm(V[E0[:, 1]] - V[E0[:, 0]], axis=1))
    s = np.bincount(g["fe"].ravel(), weights=g["cot"].ravel(), minlength=len(g["E"]))
    worst = float(s[g["interior"]].min())
    area_err = abs(g["area"].sum() - g0["area"].sum()) / g0["area"].sum()
    asum = np.bincount(F_idt.ravel(), weights=g["ang"].ravel(), minlength=len(V))
    asum0 = np.bincount(F.ravel(), weights=g0["ang"].ravel(), minlength=len(V))
    angle_err = float(np.abs(asum - asum0).max() / (2 * np.pi))
    if worst < -DELAUNAY_ATOL:
        problems.append(f"not Delaunay: min cot α + cot β = {worst:.3g}")
    if area_err > ISOMETRY_RTOL:
        problems.append(f"total area changed by {area_err:.3g} (relative)")
    if angle_err > ISOMETRY_RTOL:
        problems.append(f"a vertex angle sum changed by {angle_err:.3g} × 2π")
    return g, problems, {"min_cot_sum": worst, "area_rel_error": area_err,
                         "angle_sum_error": angle_err}


class _IntrinsicStudy(Check):
    scope = "study"

    def __init__(self, levels: tuple[int, ...] | None = None):
        self._levels = levels

    def required(self, params):
        return ()

    def levels(self, quick: bool) -> tuple[int, ...]:
        lv = tuple(self._levels or (2, 3, 4, 5))
        if len(lv) < MIN_LEVELS:
            raise ValueError(f"a rate needs ≥ {MIN_LEVELS} levels, got {lv}")
        return lv

    def mesh_label(self, quick: bool) -> str:
        lv = self.levels(quick)
        return f"perturbed-icosphere-{lv[0]}..{lv[-1]}(fraction={FRACTION:g},seed={SEED})"

    def _family(self, ctx, impl, params, progress):
        """Per level: (h, non-Delaunay fraction of the input, geometry of the intrinsic mesh,
        validation measurements), or a failing Result."""
        label = self.mesh_label(ctx.quick)
        out = []
        for level in self.levels(ctx.quick):
            V0, F = ctx.sphere(level)
            V = perturbed_sphere(V0, F, level, FRACTION, SEED)
            frac = negative_weight_fraction(V, F)
            t0 = time.perf_counter()
            try:
                Fi, ell = provider(impl)(V, F)
            except Exception as exc:  # noqa: BLE001
                r = self.error(label, impl.name, params, exc)
                r.message = f"level {level}: intrinsic_delaunay: {r.message}"
                return r
            sec = time.perf_counter() - t0
            g, problems, meas = validate_idt(V, F, Fi, ell)
            if problems:
                r = self.error(label, impl.name, params, ValueError("; ".join(problems)))
                r.message = f"level {level}: {r.message}"
                return r
            if frac <= 0:
                r = self.error(label, impl.name, params,
                               ValueError(f"family is Delaunay at level {level}"))
                return r
            out.append((level, mean_edge_length(V, F), frac, g, {**meas, "flip_seconds": sec}))
            if progress is not None:
                progress()
        return out

    def run_study(self, ctx, impl, params, progress=None):
        label = self.mesh_label(ctx.quick)
        if ctx.quick and self._levels is None:  # keeps --quick within its time budget
            return [self.skip(label, impl.name, params, "full runs only (four refinement "
                              "levels of eigen-solves); run without --quick")]
        if provider(impl) is None:
            return [self.skip(label, impl.name, params,
                              f"{impl.name} provides no intrinsic_delaunay(V, F)")]
        fam = self._family(ctx, impl, params, progress)
        if isinstance(fam, Result):
            fam.status = FAIL
            return [fam]
        try:
            return self._study(label, impl, params, fam)
        except Exception as exc:  # noqa: BLE001  (an eigen-solve failure is a finding)
            return [self.error(label, impl.name, params, exc)]

    @staticmethod
    def _details(fam):
        return {"levels": [f[0] for f in fam], "h": [f[1] for f in fam],
                "non_delaunay_fraction": [f[2] for f in fam],
                "min_cot_sum": [f[4]["min_cot_sum"] for f in fam],
                "area_rel_error": [f[4]["area_rel_error"] for f in fam],
                "angle_sum_error": [f[4]["angle_sum_error"] for f in fam],
                "flip_seconds": [f[4]["flip_seconds"] for f in fam]}


class IntrinsicHodgeSpectrum(_IntrinsicStudy):
    id = "intrinsic.hodge_spectrum"
    title = "1-form Hodge Laplacian spectrum with intrinsic Delaunay stars on non-Delaunay spheres, rate h²"
    equation = ("M c = λ ⋆1 c, M = d1ᵀ⋆2d1 + ⋆1d0⋆0⁻¹d0ᵀ⋆1 on the intrinsic Delaunay mesh; "
                "λ → l(l+1), multiplicity 2(2l+1) (notes Part II Eq. 17)")

    def _study(self, label, impl, params, fam):
        from scipy.sparse.linalg import eigsh

        exact = np.array([2.0] * 6 + [6.0] * 10)
        errs, secs = [], []
        for level, h, frac, g, meas in fam:
            t0 = time.perf_counter()
            s0, s1, s2, d0, d1 = dec_stars(g)
            B = sp.diags(s1) @ d0
            M = (d1.T @ sp.diags(s2) @ d1 + B @ sp.diags(1.0 / s0) @ B.T).tocsc()
            v0 = np.random.default_rng(0).normal(size=M.shape[0])
            w = np.sort(eigsh(M, k=24, M=sp.diags(s1).tocsc(), sigma=-0.5, which="LM", v0=v0,
                              tol=1e-10)[0])[:16]
            errs.append(np.abs(w - exact) / exact)
            secs.append(time.perf_counter() - t0)
        errs = np.array(errs)
        hs = np.array([f[1] for f in fam])
        out = []
        for l, sl in ((1, slice(0, 6)), (2, slice(6, 16))):
            e = errs[:, sl].max(axis=1)
            rate, c = fit_rate(hs, e)
            out.append(self.make(label, impl.name, {**params, "l": l}, measured=rate,
                                 expected=RATE, tolerance=RATE_TOL, comparison="abs",
                                 details={**self._details(fam), "max_rel_error": e,
                                          "intercept": c, "solve_seconds": secs}))
        return out


class IntrinsicSmoothestField(_IntrinsicStudy):
    id = "intrinsic.smoothest_nfield"
    title = "Face smoothest n-field eigenvalue with DEC weights on the intrinsic Delaunay mesh → n at h²"
    equation = ("A w = λ |t| w, A = Dᴴ diag(|e|/|e*|) D on the intrinsic Delaunay mesh; "
                "λ_min → n on the unit sphere (Knöppel et al. 2013; notes Part I §6)")

    def variants(self):
        return [{"n": 1}, {"n": 4}]

    def _study(self, label, impl, params, fam):
        from scipy.sparse.linalg import eigsh

        n = params["n"]
        errs, lams, secs = [], [], []
        for level, h, frac, g, meas in fam:
            t0 = time.perf_counter()
            A, M = nfield_energy(g, n)
            nF = A.shape[0]
            sigma = -1.0 / g["area"].sum()
            v0 = np.random.default_rng(0).standard_normal(nF).astype(np.complex128)
            kk = min(2 * n + 5, nF - 2)
            lam = np.sort(eigsh(A, k=kk, M=M, sigma=sigma, which="LM", v0=v0, tol=1e-12,
                                return_eigenvectors=False).real)
            lams.append(float(lam[0]))
            errs.append(abs(lam[0] - n) / n)
            secs.append(time.perf_counter() - t0)
        hs = np.array([f[1] for f in fam])
        e = np.array(errs)
        rate, c = fit_rate(hs, e)
        pair = np.log(e[:-1] / e[1:]) / np.log(hs[:-1] / hs[1:])
        details = {**self._details(fam), "eigenvalue": lams, "rel_error": e,
                   "successive_rates": pair, "intercept": c, "solve_seconds": secs}
        if n == 1:
            return [self.make(label, impl.name, params, measured=rate, expected=RATE,
                              tolerance=RATE_TOL, comparison="abs", details=details)]
        return [self.make(label, impl.name, params, measured=rate, expected=RATE,
                          tolerance=RATE - RATE_TOL, comparison="ge",
                          message="pre-asymptotic: one-sided, rate ≥ 2 − 0.3",
                          details=details)]


CHECKS = [IntrinsicHodgeSpectrum(), IntrinsicSmoothestField()]

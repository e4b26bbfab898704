"""Findings about real libraries: opt-in studies that document how implementations behave
outside the default verification sweep (issue 7). They are *not* run by default nor by
``--quick`` (``opt_in = True``); select them with ``--check 'findings.*'``.

``findings.nondelaunay_sphere_spectrum`` — the scalar spectrum study of
:mod:`.convergence` (``L x = λ M x``, clusters l = 2, 3 of 2l+1 values converging to
l(l+1), relative error of the cluster mean fitted as ``log err = p·log h + c`` by least
squares over ≥ 4 levels) on a refinement family of **non-Delaunay** unit spheres: every vertex
of ``refimpl.families.icosphere(level)`` is moved tangentially by ``fraction`` (0.3) times its
mean incident edge length in a seeded random tangent direction and projected back to the
sphere. A few percent of the edges then have cot α + cot β < 0 (negative cotan weight; the
fraction is reported per level, computed here from the vertex positions, not by the code under
test). P1 Galerkin theory (bounded angles, no Delaunay condition) still gives p = 2, so the
expected value is 2 ± 0.15 as in the sphere study. A Laplacian that is not the extrinsic cotan
matrix of the given triangulation (e.g. an intrinsic-Delaunay one) may converge differently;
the per-implementation rates are the finding. Mass: barycentric (the one kind every built-in
adapter provides).
"""

from __future__ import annotations

import time

import numpy as np

from ..adapters.base import mass_key
from ..corpus import mean_edge_length
from .base import FAIL, Check, Result
from .convergence import EXPECTED_RATE, MIN_LEVELS, RATE_TOL, fit_rate, sphere_spectrum

LEVELS = (2, 3, 4, 5)
LMAX = 3                # clusters l = 0..3 computed, l = 2, 3 fitted and asserted
FRACTION = 0.3          # tangential displacement / mean incident edge length
SEED = 7


def unique_edges(F: np.ndarray) -> np.ndarray:
    return np.unique(np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)


def perturbed_sphere(V: np.ndarray, F: np.ndarray, level: int, fraction: float = FRACTION,
                     seed: int = SEED) -> np.ndarray:
    """Vertices of the unit-sphere mesh (V, F) moved tangentially by ``fraction`` × (mean
    incident edge length) in a random tangent direction (generator seeded by (seed, level)),
    then projected to the unit sphere. Connectivity is unchanged; raises if a face flips."""
    V = np.asarray(V, dtype=np.float64)
    E = unique_edges(F)
    length = np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1)
    h_v = (np.bincount(E.ravel(), np.repeat(length, 2), len(V))
           / np.bincount(E.ravel(), minlength=len(V)))
    N = V / np.linalg.norm(V, axis=1, keepdims=True)
    d = np.random.default_rng([seed, level]).standard_normal((len(V), 3))
    d -= np.einsum("ij,ij->i", d, N)[:, None] * N
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    W = V + fraction * h_v[:, None] * d
    W /= np.linalg.norm(W, axis=1, keepdims=True)
    P = W[F]
    n = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    if np.any(np.einsum("fi,fi->f", n, P.mean(axis=1)) <= 0):
        raise RuntimeError(f"perturbation {fraction} flipped a face at level {level}")
    return W


def negative_weight_fraction(V: np.ndarray, F: np.ndarray) -> float:
    """Fraction of (interior) edges whose cot α + cot β < 0, α, β the angles opposite the edge
    in its two faces, from the positions alone (independent of any implementation)."""
    P = V[F]
    keys, cots = [], []
    for k in range(3):
        i, j = F[:, (k + 1) % 3], F[:, (k + 2) % 3]
        a, b = P[:, (k + 1) % 3] - P[:, k], P[:, (k + 2) % 3] - P[:, k]
        cots.append(np.einsum("fi,fi->f", a, b) / np.linalg.norm(np.cross(a, b), axis=1))
        keys.append(np.minimum(i, j) * len(V) + np.maximum(i, j))
    _, inv = np.unique(np.concatenate(keys), return_inverse=True)
    w = np.bincount(inv, np.concatenate(cots))
    return float((w < 0).mean())


class NonDelaunaySphereSpectrum(Check):
    id = "findings.nondelaunay_sphere_spectrum"
    title = "Sphere Laplacian spectrum on non-Delaunay (perturbed) icospheres converges at h²"
    equation = ("λ_l → l(l+1) on the unit sphere, mesh with cot α + cot β < 0 edges; "
                "|λ̄_l − l(l+1)|/l(l+1) = O(h²) (P1 Galerkin, bounded angles)")
    scope = "study"
    opt_in = True

    def __init__(self, levels: tuple[int, ...] | None = None, fraction: float = FRACTION,
                 seed: int = SEED):
        self._levels = levels
        self.fraction = fraction
        self.seed = seed

    def levels(self, quick: bool) -> tuple[int, ...]:
        lv = tuple(self._levels or LEVELS)
        if len(lv) < MIN_LEVELS:
            raise ValueError(f"a rate needs ≥ {MIN_LEVELS} levels, got {lv}")
        return lv

    def variants(self):
        return [{"kind": "barycentric"}]

    def required(self, params):
        return ("cotan_laplacian", mass_key(params["kind"]))

    def mesh_label(self, quick: bool) -> str:
        lv = self.levels(quick)
        return f"perturbed-icosphere-{lv[0]}..{lv[-1]}(fraction={self.fraction:g},seed={self.seed})"

    def run_study(self, ctx, impl, params, progress=None):
        levels = self.levels(ctx.quick)
        label = self.mesh_label(ctx.quick)
        ls = np.arange(LMAX + 1)
        exact = ls * (ls + 1.0)
        hs, nvs, fracs, means, maxes, secs, tries = [], [], [], [], [], [], []
        for level in levels:
            V0, F = ctx.sphere(level)
            V = perturbed_sphere(V0, F, level, self.fraction, self.seed)
            fracs.append(negative_weight_fraction(V, F))
            t0 = time.perf_counter()
            try:
                L = impl.evaluate("cotan_laplacian", V, F)
                M = impl.evaluate(mass_key(params["kind"]), V, F)
                w, attempts = sphere_spectrum(L, M, LMAX)
            except Exception as exc:  # noqa: BLE001  (an eigen-solve failure is a finding)
                r = self.error(label, impl.name, {**params, "l": f"2..{LMAX}"}, exc)
                r.message = f"level {level}: {r.message}"
                r.status = FAIL
                return [r]
            secs.append(time.perf_counter() - t0)
            tries.append(attempts)
            clusters = [w[l * l:(l + 1) ** 2] for l in ls]
            means.append([abs(c.mean() - e) / max(e, 1.0) for c, e in zip(clusters, exact)])
            maxes.append([np.abs(c - e).max() / max(e, 1.0) for c, e in zip(clusters, exact)])
            hs.append(mean_edge_length(V, F))
            nvs.append(len(V))
            if progress is not None:
                progress()
        h = np.array(hs)
        means, maxes = np.array(means), np.array(maxes)
        delaunay = [lv for lv, f in zip(levels, fracs) if f <= 0]
        out: list[Result] = []
        for l in range(2, LMAX + 1):
            err = means[:, l]
            if np.any(err <= 0) or not np.all(np.isfinite(err)):
                rate = c = rate_max = res = float("nan")
            else:
                rate, c = fit_rate(h, err)
                rate_max, _ = fit_rate(h, maxes[:, l])
                res = float(np.sqrt(np.mean((np.log(err) - (rate * np.log(h) + c)) ** 2)))
            details = {
                "levels": list(levels),
                "h": h,
                "n_vertices": nvs,
                "negative_weight_fraction": fracs,
                "perturbation_fraction": self.fraction,
                "seed": self.seed,
                "exact": float(exact[l]),
                "mean_rel_error": err,
                "max_rel_error": maxes[:, l],
                "rate_max_error": rate_max,
                "intercept": c,
                "rms_log_residual": res,
                "solve_seconds": secs,
                "eigsh_attempts": tries,
                "mass_kind": params["kind"],
            }
            msg = ("negative-weight edge fraction per level: "
                   + ", ".join(f"{lv}: {f:.4f}" for lv, f in zip(levels, fracs)))
            r = self.make(label, impl.name, {**params, "l": l}, measured=rate,
                          expected=EXPECTED_RATE, tolerance=RATE_TOL, comparison="abs",
                          message=msg, details=details)
            if delaunay:  # the family would not test what it claims to
                r.status = FAIL
                r.message = f"family is Delaunay at levels {delaunay}; " + msg
            out.append(r)
        return out


CHECKS = [NonDelaunaySphereSpectrum()]

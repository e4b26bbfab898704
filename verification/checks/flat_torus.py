"""Flat torus studies: an intrinsic mesh family (edge lengths, no vertex positions).

The flat torus ``R² / (Z w1 + Z w2)`` has no simple isometric polyhedral embedding in R³, so
it cannot go through the (V, F) adapter protocol; these studies feed implementations its
exact discrete metric instead. Connectivity comes from ``refimpl.families.flat_torus(n, n,
a, b, shear)`` (an n × n periodic grid, vertex ``u·n + v`` at ``u w1/n + v w2/n`` in the
universal cover, each cell split along ``w1/n + w2/n``); the **metric is computed here**, from
the lattice alone: every edge's lifted displacement is the difference of its endpoints' grid
coordinates wrapped to the nearest lattice translate (``|Δu|, |Δv| ≤ 1`` for n ≥ 3), so the
squared lengths, and the de Rham images of dx and dy (the two components of the
displacements), do not come from the code under test.

Lattices: ``rect`` (w1 = (1, 0), w2 = (0, 0.8): right triangles, circumcentric ⋆1 exactly 0
on the diagonals) and ``hex`` (w1 = (1, 0), w2 = (−1/2, √3/2): equilateral triangles).

Checks (studies, one result per implementation and variant):

* ``flat_torus.spectrum[lattice, kind, cluster]`` — ``L x = λ M x`` with the implementation's
  intrinsic cotan Laplacian (notes Part I Eq. 11) and mass of ``kind``; the exact spectrum of
  the flat torus is ``4π²|ξ|²`` for ξ in the dual lattice (ξ·w1, ξ·w2 ∈ Z), e.g.
  ``4π²(k² + l²/0.64)`` for ``rect``. Clusters of equal exact eigenvalues (rect: 2, 2, 4;
  hex: 6, 6) are compared by their mean; the relative error is fitted as ``log err = p log h
  + c`` over ≥ 4 levels (quick n = 6, 12, 24, 48; full 8 .. 128), P1 theory p = 2, asserted
  2 ± 0.15 (as for the sphere). No missed multiplet members: the count below the cut is
  verified by inertia. Measured (quick; refimpl, libigl and gpytoolbox agree to 1e-10, the
  discrete spectrum being unique): Galerkin 2.01, 2.01, 2.08 (rect), 2.01, 2.05 (hex);
  barycentric = voronoi = mixed (the dual cells coincide on these grids) 1.98 (rect),
  1.98, 1.94 (hex).
* ``flat_torus.angle_defect`` — every angle defect is 0 (six corner angles of two congruent
  triangle shapes meet at each vertex); measured max |K_v| over all levels and both lattices,
  asserted ≤ 64 ε · 2π (rounding of six atan2 angles and their sum).
* ``flat_torus.harmonic_dimension`` — refimpl's ``edge.harmonic_dimension`` and the number of
  columns of ``edge.harmonic_basis`` equal 2g = 2 on every level (exact, integers).
* ``flat_torus.harmonic_span[lattice, kind]`` — the harmonic space of refimpl's DEC is the span
  of dx, dy. (a) the de Rham images D (nE, 2) are closed and co-closed: ``|d1 D|`` and
  ``|d0ᵀ ⋆1 D|`` at most 32 ε relative to ``|D|`` (and ``max ⋆1`` times the valence for the
  codifferential) — exact identities of a translation-invariant grid; (b) ``span(H) = span(D)``:
  least-squares residuals both ways, relative, at most ``ε n³`` per level (the bound of
  rounding in the tree–cotree generators, period 1 on O(n) edges, projected by a Poisson solve
  of condition O(n²); measured ≤ 0.4 of it for n = 8..128).

Which implementations: refimpl through :meth:`refimpl.TriMesh.from_lengths`; libigl through
``igl.cotmatrix_intrinsic`` / ``igl.massmatrix_intrinsic`` (FULL, BARYCENTRIC, VORONOI =
mixed) — its ``cotmatrix``/``massmatrix`` of the (V, F) protocol need positions, these need
none; gpytoolbox through ``cotangent_laplacian_intrinsic``, ``massmatrix_intrinsic`` ('full',
'barycentric', 'voronoi' = mixed) and ``angle_defect_intrinsic``. Anything else (potpourri3d,
file adapters, seeded defects, which all take V) is *skipped*: they have no intrinsic entry
point. Harmonic forms: refimpl only (no peer offers a harmonic basis).
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from refimpl.topology import canonical_edges

from ..adapters.base import MASS_KINDS
from .base import Check, eps
from .convergence import count_below, fit_rate

LATTICES = {"rect": (1.0, 0.8, 0.0), "hex": (1.0, math.sqrt(3) / 2, -0.5)}
QUICK_LEVELS = (6, 12, 24, 48)
FULL_LEVELS = (8, 16, 32, 64, 128)
HARMONIC_QUICK = (8, 16, 32)
HARMONIC_FULL = (8, 16, 32, 64)
N_CLUSTERS = {"rect": 3, "hex": 2}  # nonzero clusters asserted
EXPECTED_RATE, RATE_TOL = 2.0, 0.15
DEFECT_TOL = 64.0  # x eps x 2 pi
IDENTITY_TOL = 32.0  # x eps


# --------------------------------------------------------------------- the suite's metric
@functools.lru_cache(maxsize=16)
def torus_grid(n: int, lattice: str):
    """(F, l2, edges, D): refimpl's flat-torus faces for an n x n grid of ``lattice``, the
    squared opposite-edge lengths (nF, 3) and the canonical edges (nE, 2) with their lifted
    displacements D (nE, 2), computed here from the lattice (see the module docstring)."""
    from refimpl import families

    a, b, shear = LATTICES[lattice]
    F = np.asarray(families.flat_torus(n, n, a, b, shear).F, dtype=np.int64)
    w1, w2 = np.array([a, 0.0]), np.array([shear, b])

    def lift(i, j):  # displacement p_j - p_i, nearest translate (n >= 3: |du|, |dv| <= 1)
        du = (j // n - i // n + 1) % n - 1
        dv = (j % n - i % n + 1) % n - 1
        return du[:, None] * w1 / n + dv[:, None] * w2 / n

    nxt, prv = F[:, [1, 2, 0]], F[:, [2, 0, 1]]  # local edge k runs corner k+1 -> k+2
    d = lift(nxt.ravel(), prv.ravel())
    l2 = np.einsum("ei,ei->e", d, d).reshape(F.shape)
    E = canonical_edges(F)
    out = (F, l2, E, lift(E[:, 0], E[:, 1]))
    for a in out:  # cached and shared by the variants: read-only
        a.flags.writeable = False
    return out


def exact_clusters(lattice: str, count: int) -> list[tuple[float, int]]:
    """The ``count`` smallest distinct eigenvalues 4π²|ξ|² (ξ in the dual lattice, 0 first)
    with their multiplicities."""
    a, b, shear = LATTICES[lattice]
    W = np.array([[a, 0.0], [shear, b]])  # rows w1, w2
    dual = np.linalg.inv(W).T  # rows w1*, w2*: w_i . w_j* = delta_ij
    k = np.arange(-8, 9)
    K, Lm = np.meshgrid(k, k, indexing="ij")
    xi = K.ravel()[:, None] * dual[0] + Lm.ravel()[:, None] * dual[1]
    lam = np.sort(4 * np.pi**2 * np.einsum("ni,ni->n", xi, xi))
    out: list[tuple[float, int]] = []
    for v in lam:
        if out and abs(v - out[-1][0]) <= 1e-9 * max(v, 1.0):
            out[-1] = (out[-1][0], out[-1][1] + 1)
        elif len(out) < count:
            out.append((float(v), 1))
        else:
            break
    return out


def lowest_eigenvalues(L, M, n_keep: int, k: int) -> tuple[np.ndarray, int]:
    """The ``n_keep`` smallest eigenvalues of L x = λ M x (shift-invert about −1, ``k`` >
    n_keep computed), the count below the cut verified by inertia (as in
    :func:`verification.checks.convergence.sphere_spectrum`); retried with larger Krylov
    spaces. Returns the values and the number of attempts.

    A cut that falls inside a multiplet (w[n_keep − 1] = w[n_keep] up to 1e-8: a member of the
    kept cluster was missed and the next cluster moved up) puts τ on an eigenvalue, where the
    inertia count is meaningless: that counts as a failed attempt."""
    n = L.shape[0]
    L, M = sp.csc_matrix(L), sp.csc_matrix(M)
    counts = []
    for attempt, f in enumerate((2, 3, 4)):
        v0 = np.random.default_rng(attempt).standard_normal(n)
        kk = min(n - 2, k + 4 * attempt)
        w = np.sort(sla.eigsh(L, k=kk, M=M, sigma=-1.0, which="LM", v0=v0, tol=1e-10,
                              ncv=min(n - 1, f * kk + 1), return_eigenvectors=False))
        lo, hi = w[n_keep - 1], w[n_keep]
        if hi - lo <= 1e-8 * abs(hi):
            counts.append(None)
            continue
        counts.append(count_below(L, M, 0.5 * (lo + hi)))
        if counts[-1] == n_keep:
            return w[:n_keep], attempt + 1
    raise RuntimeError(f"eigsh kept missing eigenvalues: inertia counts {counts}, "
                       f"expected {n_keep}")


# --------------------------------------------------------------------- intrinsic entry points
def intrinsic_provider(impl):
    """(bridge, None) for an implementation that declares the ``intrinsic`` capability and
    returns its edge-length entry point from ``intrinsic()``
    (:meth:`verification.adapters.base.Implementation.intrinsic`), or (None, reason)."""
    hook = getattr(impl, "intrinsic", None)
    if "intrinsic" not in getattr(impl, "capabilities", ()) or hook is None:
        return None, (f"{impl.name} takes vertex positions only; the flat torus is an "
                      "intrinsic mesh (edge lengths, no embedding); an adapter declares "
                      "capabilities = {'intrinsic'} and intrinsic() to be run here")
    try:
        bridge = hook()
    except ImportError as exc:
        return None, f"{impl.name} not importable: {exc}"
    if bridge is None:
        return None, f"{impl.name}.intrinsic() returned None"
    return bridge, None


def _bridge_for(impl, op):
    bridge, why = intrinsic_provider(impl)
    if bridge is not None and op not in bridge.provides:
        return None, getattr(bridge, "reasons", {}).get(op, f"{impl.name} lacks intrinsic {op}")
    return bridge, why


# --------------------------------------------------------------------- checks
class _FlatTorusStudy(Check):
    scope = "study"
    # Intrinsic operator names (no defect of the self-test corrupts them, so the self-test
    # runs these studies for clean refimpl only).
    OPS = ("intrinsic:cotan_laplacian", "intrinsic:mass_matrix", "intrinsic:angle_defect",
           "intrinsic:harmonic")

    def required(self, params):
        return ()  # intrinsic operators are resolved here, not by the runner

    def levels(self, quick: bool) -> tuple[int, ...]:
        return QUICK_LEVELS if quick else FULL_LEVELS

    def mesh_label(self, quick: bool) -> str:
        lv = self.levels(quick)
        return f"flat-torus-{lv[0]}..{lv[-1]}"


class FlatTorusSpectrum(_FlatTorusStudy):
    id = "flat_torus.spectrum"
    title = "Flat torus Laplacian spectrum (intrinsic mesh) converges at rate h²"
    equation = ("λ → 4π²|ξ|², ξ in the dual lattice (4π²(k²/a² + l²/b²) rectangular); "
                "|λ̄ − λ|/λ = O(h²) (notes Part I Eq. 11)")

    def variants(self):
        return [{"lattice": lat, "kind": k} for lat in LATTICES for k in MASS_KINDS]

    def run_study(self, ctx, impl, params, progress=None):
        label = self.mesh_label(ctx.quick)
        op = f"mass_matrix[{params['kind']}]"
        bridge, why = _bridge_for(impl, "cotan_laplacian")
        if bridge is not None:
            bridge, why = _bridge_for(impl, op)
        if bridge is None:
            return [self.skip(label, impl.name, params, why)]
        lat = params["lattice"]
        nc = N_CLUSTERS[lat]
        clusters = exact_clusters(lat, nc + 2)  # 0, the asserted ones, one extra
        sizes = [mult for _, mult in clusters]
        n_keep = sum(sizes[:nc + 1])
        k = n_keep + sizes[nc + 1]
        starts = np.cumsum([0] + sizes)
        levels = self.levels(ctx.quick)
        hs, errs, lam0, secs, tries = [], [], [], [], []
        for n in levels:
            F, l2, E, _ = torus_grid(n, lat)
            t0 = time.perf_counter()
            try:
                L = bridge.cotan_laplacian(F, l2)
                M = bridge.mass_matrix(F, l2, params["kind"])
                w, att = lowest_eigenvalues(L, M, n_keep, k)
            except Exception as exc:  # noqa: BLE001  (a failure is a finding)
                r = self.error(label, impl.name, {**params, "cluster": f"1..{nc}"}, exc)
                r.message = f"n={n}: {r.message}"
                return [r]
            secs.append(time.perf_counter() - t0)
            tries.append(att)
            lam0.append(float(w[0]))
            errs.append([abs(w[starts[c]:starts[c + 1]].mean() - clusters[c][0]) / clusters[c][0]
                         for c in range(1, nc + 1)])
            hs.append(float(np.sqrt(l2).sum() / (2 * len(E))))  # each edge in two faces
            if progress is not None:
                progress()
        errs = np.array(errs)
        out = []
        for c in range(1, nc + 1):
            e = errs[:, c - 1]
            ok = np.all(e > 0) and np.all(np.isfinite(e))
            rate, icpt = fit_rate(np.array(hs), e) if ok else (float("nan"), float("nan"))
            out.append(self.make(
                label, impl.name, {**params, "cluster": c}, measured=rate,
                expected=EXPECTED_RATE, tolerance=RATE_TOL, comparison="abs",
                details={"levels": list(levels), "h": hs, "exact": clusters[c][0],
                         "multiplicity": clusters[c][1], "mean_rel_error": e,
                         "intercept": icpt, "lambda0": lam0, "solve_seconds": secs,
                         "eigsh_attempts": tries, "mass_kind": params["kind"]}))
        return out


class FlatTorusAngleDefect(_FlatTorusStudy):
    id = "flat_torus.angle_defect"
    title = "Flat torus angle defects are zero (intrinsic mesh)"
    equation = "K_v = 2π − Σθ = 0 at every vertex of a flat torus; Σ_v K_v = 2πχ = 0"

    def run_study(self, ctx, impl, params, progress=None):
        label = self.mesh_label(ctx.quick)
        bridge, why = _bridge_for(impl, "angle_defect")
        if bridge is None:
            return [self.skip(label, impl.name, params, why)]
        worst, per = 0.0, {}
        try:
            for lat in LATTICES:
                for n in self.levels(ctx.quick):
                    F, l2, _, _ = torus_grid(n, lat)
                    K = np.asarray(bridge.angle_defect(F, l2), dtype=np.float64)
                    if K.shape != (n * n,):
                        raise ValueError(f"angle defect has shape {K.shape}, expected {(n * n,)}")
                    m = float(np.abs(K).max())
                    per[f"{lat}-{n}"] = m
                    worst = max(worst, m)
        except Exception as exc:  # noqa: BLE001
            return [self.error(label, impl.name, params, exc)]
        return [self.make(label, impl.name, params, measured=worst / (2 * np.pi), expected=0.0,
                          tolerance=DEFECT_TOL * eps(), comparison="le",
                          details={"max_abs_defect": per, "lattices": list(LATTICES)})]


class _Harmonic(_FlatTorusStudy):
    def levels(self, quick: bool) -> tuple[int, ...]:
        return HARMONIC_QUICK if quick else HARMONIC_FULL

    def _each(self, ctx, impl, kind, lattices):
        bridge, why = _bridge_for(impl, "harmonic")
        if bridge is None:
            return None, why
        rows = []
        for lat in lattices:
            for n in self.levels(ctx.quick):
                F, l2, E, D = torus_grid(n, lat)
                rows.append((lat, n, D) + tuple(bridge.harmonic(F, l2, kind)))
        return rows, None


class FlatTorusHarmonicDimension(_Harmonic):
    id = "flat_torus.harmonic_dimension"
    title = "Flat torus: two harmonic 1-forms (intrinsic mesh)"
    equation = "dim ker Δ₁ = 2g = 2 on the torus (notes Part II Eq. 19)"

    def run_study(self, ctx, impl, params, progress=None):
        label = self.mesh_label(ctx.quick)
        try:
            rows, why = self._each(ctx, impl, "barycentric", list(LATTICES))
        except Exception as exc:  # noqa: BLE001
            return [self.error(label, impl.name, params, exc)]
        if rows is None:
            return [self.skip(label, impl.name, params, why)]
        dims = {f"{lat}-{n}": [int(dim), int(H.shape[1])] for lat, n, _, dim, H, *_ in rows}
        bad = [k for k, v in dims.items() if v != [2, 2]]
        measured = 2 if not bad else dims[bad[0]][0] if dims[bad[0]][0] != 2 else dims[bad[0]][1]
        return [self.make(label, impl.name, params, measured=measured, expected=2,
                          tolerance=0, comparison="equal",
                          details={"dimension_and_basis_columns": dims,
                                   "mismatch": bad})]


class FlatTorusHarmonicSpan(_Harmonic):
    id = "flat_torus.harmonic_span"
    title = "Flat torus: harmonic 1-forms = span(dx, dy) to rounding (intrinsic mesh)"
    equation = ("d dx = d dy = 0 and δ dx = δ dy = 0 (translation-invariant grid), so "
                "ker Δ₁ = span(dx, dy) (notes Part II §3.3, Eq. 19)")

    def variants(self):
        return [{"lattice": lat, "kind": k} for lat in LATTICES
                for k in ("circumcentric", "barycentric")]

    def run_study(self, ctx, impl, params, progress=None):
        label = self.mesh_label(ctx.quick)
        try:
            rows, why = self._each(ctx, impl, params["kind"], [params["lattice"]])
        except Exception as exc:  # noqa: BLE001
            return [self.error(label, impl.name, params, exc)]
        if rows is None:
            return [self.skip(label, impl.name, params, why)]
        ratio, closed, coclosed, span = 0.0, [], [], []
        for lat, n, D, dim, H, D0, D1, s1 in rows:
            scale = np.abs(D).max()
            c1 = np.abs(D1 @ D).max() / scale
            c2 = np.abs(D0.T @ (s1[:, None] * D)).max() / (scale * 6 * np.abs(s1).max())
            if H.shape[1] != 2:
                return [self.make(label, impl.name, params, measured=float("inf"),
                                  expected=0.0, tolerance=1.0, comparison="le",
                                  message=f"n={n}: {H.shape[1]} harmonic columns, not 2")]
            a, *_ = np.linalg.lstsq(D, H, rcond=None)
            b, *_ = np.linalg.lstsq(H, D, rcond=None)
            r = max(np.abs(D @ a - H).max() / np.abs(H).max(),
                    np.abs(H @ b - D).max() / scale)
            closed.append(c1)
            coclosed.append(c2)
            span.append(r)
            ratio = max(ratio, c1 / (IDENTITY_TOL * eps()), c2 / (IDENTITY_TOL * eps()),
                        r / (eps() * n**3))
        return [self.make(label, impl.name, params, measured=ratio, expected=0.0,
                          tolerance=1.0, comparison="le",
                          details={"levels": list(self.levels(ctx.quick)),
                                   "closed_rel": closed, "coclosed_rel": coclosed,
                                   "span_residual_rel": span,
                                   "bounds": {"closed": IDENTITY_TOL * eps(),
                                              "coclosed": IDENTITY_TOL * eps(),
                                              "span": "eps n^3"}})]


CHECKS = [FlatTorusSpectrum(), FlatTorusAngleDefect(), FlatTorusHarmonicDimension(),
          FlatTorusHarmonicSpan()]

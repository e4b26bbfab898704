"""Edge-based (DEC) checks, notes Part II: exact identities, harmonic dimensions, parity of
the DEC operators, and the Hodge-Laplacian spectrum on the unit sphere.

Operators are reached through :mod:`verification.adapters.dec` (canonical DEC names). Every
check that needs an operator the implementation does not provide is *skipped* with a reason.
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from refimpl.topology import canonical_edges

from ..adapters.dec import evaluate_dec, supports_dec
from ..corpus import mean_edge_length
from .base import FAIL, Check, eps, facts, max_abs, max_row_nnz, parity_tol
from .parity import worst_entry
from .convergence import fit_rate

PARITY_TOL = 1e-12


class _Edge(Check):
    dec_ops: tuple[str, ...] = ()

    def required(self, params):
        return ()  # DEC operators are checked here (the runner only knows base operators)

    def _missing(self, impl):
        return [op for op in self.dec_ops if not supports_dec(impl, op)]

    def _ops(self, ctx, case, impl):
        # One entry, for the case and implementation being checked. The key holds the vertex
        # array itself and is compared by identity: an id() alone can be recycled once the
        # previous mesh is freed, which handed one mesh's operators to the next.
        entry = ctx.__dict__.get("_dec_cache")
        if entry is None or entry[0] is not case.V or entry[1] != impl.name:
            entry = (case.V, impl.name, {})
            ctx.__dict__["_dec_cache"] = entry
        got = entry[2]
        for op in self.dec_ops:
            if op not in got:
                got[op] = evaluate_dec(impl, op, case.V, case.F)
        return got

    def run(self, ctx, case, impl, params):
        missing = self._missing(impl)
        if missing:
            return self.skip(case.name, impl.name, params,
                             f"{impl.name} does not provide {', '.join(missing)}")
        try:
            return self._run(ctx, case, impl, params, self._ops(ctx, case, impl))
        except Exception as exc:  # noqa: BLE001  (a crash is a finding)
            return self.error(case.name, impl.name, params, exc)


class D1D0Zero(_Edge):
    """d1 d0 = 0 exactly: both are ±1 incidence matrices, every vertex of a face is entered
    once and left once, so each entry of the product is a sum of integers. Tolerance 0."""

    id = "edge.d1_d0_zero"
    title = "d1 ∘ d0 = 0"
    equation = "d1 d0 = 0 (notes Part II §3.1: the boundary of a boundary is empty)"
    dec_ops = ("dec_d0", "dec_d1")

    def _run(self, ctx, case, impl, params, ops):
        P = ops["dec_d1"] @ ops["dec_d0"]
        return self.make(case.name, impl.name, params, measured=max_abs(P), expected=0.0,
                         tolerance=0.0, comparison="le")


class CodifferentialLaplacian(_Edge):
    """⋆0 δ1 d0 = d0ᵀ ⋆1 d0 equals the cotan Laplacian L (δ1 ∘ d0 = ⋆0⁻¹ L). Relative
    max-norm; each entry sums at most k products, ``tol = 16 k ε``."""

    id = "edge.codifferential_laplacian"
    title = "δ1 ∘ d0 = ⋆0⁻¹ L"
    equation = "d0ᵀ ⋆1 d0 = L_cotan (notes Part II §3.1 with Part I Eq. 11)"
    dec_ops = ("dec_d0", "dec_star1[circumcentric]")

    def run(self, ctx, case, impl, params):
        if not impl.supports("cotan_laplacian"):
            return self.skip(case.name, impl.name, params,
                             impl.reason_unsupported("cotan_laplacian"))
        return super().run(ctx, case, impl, params)

    def _run(self, ctx, case, impl, params, ops):
        D0, S1 = ops["dec_d0"], ops["dec_star1[circumcentric]"]
        L = ctx.op(impl, "cotan_laplacian")
        A = (D0.T @ S1 @ D0).tocsr()
        return self.make(case.name, impl.name, params, measured=max_abs(A - L) / max_abs(L),
                         expected=0.0, tolerance=16 * max_row_nnz(L) * eps(), comparison="le")


class StokesLinear(_Edge):
    """Stokes for linear ambient fields, computed by the suite from V, F: for u = A x + b
    the edge integrals are exact with the midpoint rule, and ``d1 c = |t| n·curl u`` per face;
    ``d0 f`` for linear f equals the edge integrals of ∇f. Catches sign flips of d0/d1 and a
    wrong edge orientation. Tolerance ``64 ε R/h`` relative (cancellation in c)."""

    id = "edge.stokes_linear"
    title = "Stokes' theorem for linear fields"
    equation = "(d1 c)_t = ∫_t curl u·n dA, (d0 f)_e = ∫_e ∇f·dx (notes Part II §1–3)"
    dec_ops = ("dec_d0", "dec_d1")

    def _run(self, ctx, case, impl, params, ops):
        V, F = case.V - case.V.mean(axis=0), case.F
        E = canonical_edges(F)
        A = np.array([[0.3, -1.1, 0.4], [0.9, 0.2, -0.7], [-0.5, 0.8, 0.1]])
        g = np.array([0.7, -0.2, 0.5])
        mid, d = 0.5 * (V[E[:, 0]] + V[E[:, 1]]), V[E[:, 1]] - V[E[:, 0]]
        c = np.einsum("ei,ei->e", mid @ A.T, d)
        n2 = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])  # 2|t| n
        curl = np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])
        flux = 0.5 * n2 @ curl
        R = float(np.linalg.norm(V, axis=1).max())
        h = mean_edge_length(case.V, case.F)
        e1 = np.abs(ops["dec_d1"] @ c - flux).max() / (np.abs(A).max() * R * h)
        e0 = np.abs(ops["dec_d0"] @ (V @ g) - d @ g).max() / (np.abs(g).max() * h)
        return self.make(case.name, impl.name, params, measured=max(e1, e0), expected=0.0,
                         tolerance=64 * eps() * R / h, comparison="le",
                         details={"d1_error": e1, "d0_error": e0})


class HarmonicDimension(_Edge):
    """dim{h : d1 h = 0, d0ᵀ ⋆1 h = 0} = nE − rank d0 − rank d1 (when d1 d0 = 0), which
    must equal 2g on closed surfaces and 2g + b − 1 on a connected surface with boundary
    (notes Part II §3.3). The ranks are read off the operators: rank d0 = nV − #components
    of the graph |d0|ᵀ|d0| provided d0·1 = 0; rank d1 = nF − #closed dual components provided
    1ᵀ d1 vanishes on each of them (checked, exactly)."""

    id = "edge.harmonic_dimension"
    title = "Harmonic 1-forms: dimension 2g (+ b − 1)"
    equation = "dim H¹ = 2g (closed), 2g + b − 1 (with boundary) (notes Part II §3.3, Eq. 19)"
    dec_ops = ("dec_d0", "dec_d1")

    def applies(self, case, params):
        t = facts(case)
        if t is None:
            return "topology of this mesh is not known to the suite"
        if t.boundary_loops and t.components != 1:
            return "boundary dimensions are checked on connected meshes only"
        return None

    def _run(self, ctx, case, impl, params, ops):
        D0, D1 = ops["dec_d0"], ops["dec_d1"]
        nE, nV = D0.shape
        nF = D1.shape[0]
        if np.abs(D1 @ D0).max() != 0 or np.abs(D0 @ np.ones(nV)).max() != 0:
            return self.make(case.name, impl.name, params, measured=-1, expected=0,
                             tolerance=0, comparison="equal",
                             message="d1 d0 ≠ 0 or d0·1 ≠ 0: incidence signs are wrong")
        A0 = abs(D0)
        cv, _ = connected_components(A0.T @ A0, directed=False)
        A1 = abs(D1)
        cf, lab = connected_components(A1 @ A1.T, directed=False)
        open_edge = np.asarray(A1.sum(axis=0)).ravel() == 1
        open_face = (A1 @ open_edge.astype(float)) > 0
        is_open = np.zeros(cf, bool)
        is_open[lab[open_face]] = True
        closed = np.flatnonzero(~is_open)
        sums = sp.csr_matrix((np.ones(nF), (lab, np.arange(nF))), shape=(cf, nF)) @ D1
        if closed.size and np.abs(sums[closed]).max() != 0:
            return self.make(case.name, impl.name, params, measured=-1, expected=0,
                             tolerance=0, comparison="equal",
                             message="1ᵀ d1 ≠ 0 on a closed component: face orientations")
        dim = nE - (nV - cv) - (nF - len(closed))
        t = facts(case)
        expect = 2 * t.genus + max(t.boundary_loops - 1, 0)
        return self.make(case.name, impl.name, params, measured=int(dim), expected=int(expect),
                         tolerance=0, comparison="equal",
                         details={"genus": t.genus, "boundary_loops": t.boundary_loops})


def whitney_boundary_flux(V: np.ndarray, F: np.ndarray, E: np.ndarray) -> sp.csr_matrix:
    """(nV, nE): outward flux of the Whitney 1-form field through the half boundary edges at
    each vertex, computed by the suite from V, F alone (independently of any implementation):
    in face (i, j, k) with boundary edge (i, j), W_ab = λ_a ∇λ_b − λ_b ∇λ_a, ∇λ_a = n × (x_c −
    x_b)/(2|t|) for (a, b, c) cyclic; the field is linear along the edge, so the flux through
    the half edge at i is (|e|/2) u(¾ x_i + ¼ x_j)·n_out (and symmetrically at j).
    Vectorized over the boundary half-edges (face t, local edge k opposite corner k)."""
    V, F, E = (np.asarray(V, dtype=float), np.asarray(F, dtype=np.int64),
               np.asarray(E, dtype=np.int64))
    nV, nE = len(V), len(E)
    nxt, prv = np.array([1, 2, 0]), np.array([2, 0, 1])
    lo = np.minimum(F[:, nxt], F[:, prv]).ravel()
    hi = np.maximum(F[:, nxt], F[:, prv]).ravel()
    key = lo * nV + hi
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    t, k = np.divmod(np.flatnonzero(cnt[inv] == 1), 3)  # boundary half-edges
    m = len(t)
    X = V[F[t]]  # (m, 3, 3)
    nrm = np.cross(X[:, 1] - X[:, 0], X[:, 2] - X[:, 0])
    area2 = np.linalg.norm(nrm, axis=1)
    n = nrm / area2[:, None]
    grad = np.cross(n[:, None, :], X[:, prv] - X[:, nxt]) / area2[:, None, None]  # (m, 3, 3)
    ia, ib = nxt[k], prv[k]
    r = np.arange(m)
    a, b = F[t, ia], F[t, ib]
    ev = V[b] - V[a]
    le = np.linalg.norm(ev, axis=1)
    nout = np.cross(ev / le[:, None], n)
    inward = np.einsum("mi,mi->m", nout, X[r, k] - V[a]) > 0
    nout[inward] *= -1.0
    ekey = E[:, 0] * nV + E[:, 1]
    rows, cols, vals = [], [], []
    for vert, w in ((a, 0.75), (b, 0.25)):  # the two half edges (two passes, not per element)
        lam = np.zeros((m, 3))
        lam[r, ia], lam[r, ib] = w, 1.0 - w
        for p_, q_ in ((0, 1), (1, 2), (2, 0)):  # the face's three edges walked p -> q
            u, v = F[t, p_], F[t, q_]
            W = lam[:, p_, None] * grad[:, q_] - lam[:, q_, None] * grad[:, p_]
            e = np.searchsorted(ekey, np.minimum(u, v) * nV + np.maximum(u, v))
            sgn = np.where(u < v, 1.0, -1.0)
            rows.append(vert)
            cols.append(e)
            vals.append(sgn * 0.5 * le * np.einsum("mi,mi->m", W, nout))
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(nV, nE))


class FreeBoundaryClosure(_Edge):
    """Free boundary condition (refimpl's derivation, notes Part II §4.4, errata E30): on a
    *flat* mesh with boundary, the de Rham 1-form of a constant field has zero energy under
    the free condition, i.e. ``(d0ᵀ ⋆1 − Φ) c = 0`` at every vertex (the circumcentric dual
    cells, closed by the half boundary edges, have zero net flux) and ``d1 c = 0``. Φ, the
    Whitney boundary flux, is computed by the suite. Measures the impl's ⋆1 (and d0, d1);
    tolerance ``64 ε`` relative to max|⋆1| max|c|."""

    id = "edge.free_boundary_closure"
    title = "Free boundary: constant fields have zero energy on flat meshes"
    equation = "(d0ᵀ ⋆1 − Φ) c = 0, d1 c = 0 for c = de Rham(const) (notes Part II §4.4)"
    dec_ops = ("dec_d0", "dec_d1", "dec_star1[circumcentric]")

    def applies(self, case, params):
        t = facts(case)
        if t is None or not t.boundary_loops:
            return "needs a mesh with boundary"
        V = np.asarray(case.V, dtype=float)
        Vc = V - V.mean(axis=0)
        sv = np.linalg.svd(Vc, compute_uv=False)
        if sv[-1] > 1e-12 * sv[0]:
            return "not flat (constant fields are parallel only on flat meshes)"
        return None

    def _run(self, ctx, case, impl, params, ops):
        V, F = np.asarray(case.V, dtype=float), np.asarray(case.F)
        E = canonical_edges(F)
        Vc = V - V.mean(axis=0)
        _, _, Vt = np.linalg.svd(Vc, full_matrices=False)
        Phi = whitney_boundary_flux(V, F, E)
        D0, D1, S1 = ops["dec_d0"], ops["dec_d1"], ops["dec_star1[circumcentric]"]
        worst = 0.0
        for u in Vt[:2]:  # the two in-plane directions
            c = (V[E[:, 1]] - V[E[:, 0]]) @ u
            scale = max_abs(S1) * float(np.abs(c).max())
            div = np.abs(D0.T @ (S1 @ c) - Phi @ c).max() / scale
            curl = np.abs(D1 @ c).max() / float(np.abs(c).max())
            worst = max(worst, div, curl)
        tang = np.abs(D0.T @ (S1 @ ((V[E[:, 1]] - V[E[:, 0]]) @ Vt[0]))).max() / scale
        return self.make(case.name, impl.name, params, measured=worst, expected=0.0,
                         tolerance=64 * eps(), comparison="le",
                         details={"tangential_closure_residual": float(tang)})


class DecParity(_Edge):
    """Each DEC operator equals the reference's (refimpl): relative Frobenius / max ≤ 1e-12."""

    id = "parity.dec"
    title = "DEC operators equal the reference"
    units = "relative difference (max of Frobenius and entrywise, to the reference's norm)"
    equation = "d0, d1, ⋆0, ⋆1, ⋆2 of impl = of refimpl (canonical edges and signs)"
    tolerance_rule = "max(‖A − B‖_F / ‖B‖_F, max|A − B| / max|B|) ≤ τ"

    def variants(self):
        from ..adapters.dec import DEC_OPERATORS

        return [{"operator": op} for op in DEC_OPERATORS]

    def uses(self, params):
        return frozenset({params["operator"]})

    def run(self, ctx, case, impl, params):
        op = params["operator"]
        ref = ctx.reference
        if ref is None or ref.name == impl.name:
            return self.skip(case.name, impl.name, params, "the reference itself")
        for who in (impl, ref):
            if not supports_dec(who, op):
                return self.skip(case.name, impl.name, params, f"{who.name} does not provide {op}")
        try:
            A = evaluate_dec(impl, op, case.V, case.F)
            B = evaluate_dec(ref, op, case.V, case.F)
        except Exception as exc:  # noqa: BLE001
            return self.error(case.name, impl.name, params, exc)
        D = (A - B).tocsr()
        nb = float(np.sqrt((B.data ** 2).sum()))
        fro = float(np.sqrt((D.data ** 2).sum())) / nb if nb else math.inf
        mx = max_abs(D) / max_abs(B) if max_abs(B) else math.inf
        return self.make(case.name, impl.name, params, measured=max(fro, mx), expected=0.0,
                         tolerance=parity_tol(), comparison="le",
                         details={"rel_frobenius": fro, "rel_max": mx, "reference": ref.name,
                                  **worst_entry(op, A, B)})


class HodgeSpectrum(Check):
    """Hodge Laplacian on 1-forms, M c = λ ⋆1 c with M = d1ᵀ⋆2 d1 + ⋆1 d0 ⋆0⁻¹ d0ᵀ ⋆1
    (Eq. 17) from the implementation's d0, d1 and circumcentric stars, on icospheres: the
    l = 1 and l = 2 clusters (6 and 10 eigenvalues) converge to 2 and 6; fitted rate of the
    max relative error ≈ 2 (measured 2.0 for refimpl). No kernel (genus 0)."""

    id = "convergence.hodge_spectrum"
    title = "1-form Hodge Laplacian spectrum on the sphere, rate h²"
    equation = "λ → l(l+1), multiplicity 2(2l+1), l ≥ 1 (notes Part II Eq. 17; DESIGN.md)"
    scope = "study"
    OPS = ("dec_d0", "dec_d1", "dec_star0[circumcentric]", "dec_star1[circumcentric]",
           "dec_star2")

    def required(self, params):
        return ()

    def levels(self, quick: bool) -> tuple[int, ...]:
        return (1, 2, 3, 4) if quick else (2, 3, 4, 5)

    def mesh_label(self, quick):
        lv = self.levels(quick)
        return f"icosphere-{lv[0]}..{lv[-1]}"

    def run_study(self, ctx, impl, params, progress=None):
        from scipy.sparse.linalg import eigsh

        levels = self.levels(ctx.quick)
        label = self.mesh_label(ctx.quick)
        missing = [op for op in self.OPS if not supports_dec(impl, op)]
        if missing:
            return [self.skip(label, impl.name, params, f"{impl.name} lacks {missing}")]
        hs, errs, kern, secs = [], [], [], []
        for level in levels:
            V, F = ctx.sphere(level)
            t0 = time.perf_counter()
            try:
                o = {op: evaluate_dec(impl, op, V, F) for op in self.OPS}
                S1 = o["dec_star1[circumcentric]"]
                B = S1 @ o["dec_d0"]
                inv0 = sp.diags(1.0 / o["dec_star0[circumcentric]"].diagonal())
                M = (o["dec_d1"].T @ o["dec_star2"] @ o["dec_d1"] + B @ inv0 @ B.T).tocsr()
                # a buffer of 8 beyond the 16 wanted (ARPACK can miss members of a multiplet
                # at the edge of the requested set), fixed random start vector
                v0 = np.random.default_rng(0).normal(size=M.shape[0])
                w = np.sort(eigsh(M, k=24, M=S1, sigma=-0.5, which="LM", v0=v0,
                                  tol=1e-10)[0])[:16]
            except Exception as exc:  # noqa: BLE001
                r = self.error(label, impl.name, params, exc)
                r.message = f"level {level}: {r.message}"
                return [r]
            secs.append(time.perf_counter() - t0)
            exact = np.array([2.0] * 6 + [6.0] * 10)
            errs.append(np.abs(w - exact) / exact)
            kern.append(float(w[0]))
            hs.append(mean_edge_length(V, F))
            if progress is not None:
                progress()
        errs = np.array(errs)
        out = []
        for l, sl in ((1, slice(0, 6)), (2, slice(6, 16))):
            e = errs[:, sl].max(axis=1)
            rate, c = fit_rate(np.array(hs), e)
            r = self.make(label, impl.name, {**params, "l": l}, measured=rate, expected=2.0,
                          tolerance=0.3, comparison="abs",
                          details={"levels": list(levels), "h": hs, "max_rel_error": e,
                                   "smallest_eigenvalue": kern, "solve_seconds": secs})
            if min(kern) < 1.0:  # a kernel (harmonic forms) must not exist on the sphere
                r.status = FAIL
                r.message = f"eigenvalue {min(kern):.3g} < 1: spurious kernel"
            out.append(r)
        return out


PARITY_CHECKS = [DecParity()]
CHECKS = [D1D0Zero(), CodifferentialLaplacian(), StokesLinear(), HarmonicDimension(),
          FreeBoundaryClosure(), *PARITY_CHECKS, HodgeSpectrum()]

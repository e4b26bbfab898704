"""Closed-form checks: diagonal (lumped) masses and DEC Hodge stars against their definitions.

These operators are *defined* by per-triangle formulas in corner angles, edge lengths and
areas (``verification/adapters/base.py``, ``adapters/dec.py``; notes Part I §Laplacians, Part
II §DEC). The suite evaluates those formulas itself from ``V`` and ``F`` (vectorized, no
implementation involved, like ``corpus.area_and_first_moment``) and compares entrywise:

- ``mass_matrix[barycentric]``, ``dec_star0[barycentric]``: ``A_i = Σ_{t∋i} |t|/3``;
- ``mass_matrix[voronoi]``, ``dec_star0[circumcentric]``: signed circumcentric cells,
  ``A_i = Σ_{t∋i} (|e_ij|² cot θ_k + |e_ik|² cot θ_j)/8``;
- ``mass_matrix[mixed]``: Meyer et al. 2003: the circumcentric piece on a non-obtuse triangle,
  ``|t|/2`` at an obtuse corner and ``|t|/4`` at the two others;
- ``dec_star1[circumcentric]``: ``(cot α + cot β)/2`` (one term on a boundary edge);
- ``dec_star1[barycentric]``: ``2 a_e/|e|²``, ``a_e`` a third of the incident face areas;
- ``dec_star2``: ``1/|t|``.

These catch a dual-area mix-up (barycentric for circumcentric, Meyer's rule missing), which no
integral identity does: all three lumped masses have the same total area and are not exact
for the first moment. Off-diagonal entries must be zero (measured as part of the deviation).

Tolerance (per entry, then the maximum ratio is compared with 1): ``64 ε Σ s·κ_t`` summed over
the entry's contributions from triangles t, with ``κ_t = 1 + max_k |cot θ_k|`` the
conditioning of t and ``s`` the size of the contribution: ``|term|`` for area terms
(``|t|/3``, Meyer's ``|t|/2``, ``|t|/4``, ``1/|t|``, ``2a_e/|e|²``) and ``c (1 + |cot|)`` for a
cotangent term ``c·cot`` (``c = 1/2`` for ⋆1, ``|e|²/8`` for circumcentric areas). Why: the
area ``|u×v|/2`` has relative error ≈ ε/sin θ ≤ ε κ_t on a needle triangle (and a Heron-type
formula elsewhere is conditioned alike); a cotangent ``(u·v)/|u×v|`` has absolute error
≈ ε(1 + |cot|)·κ_t (dot-product cancellation near 90°, cross-product loss near 0° or 180°).
The bound is absolute, not relative to the entry, because ⋆1 = (cot α + cot β)/2 cancels on
nearly co-circular edge pairs (α + β ≈ π). 64 covers the few operations per term and the
summation order of an assembly. Measured: ≤ 0.35 of the bound for refimpl, libigl,
gpytoolbox and potpourri3d on camelhead.off (needles up to 177°), stanford-bunny.obj and
delaunay-sphere-2000; without κ_t, correct implementations differed by up to 20× the bound
there (3e-13 relative on needle triangles).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from refimpl.topology import canonical_edges

from ..adapters import registry
from ..adapters.dec import evaluate_dec, supports_dec
from .base import Check, eps

SAFETY = 64.0


def _geometry(V, F):
    """Per-triangle corner cotangents (nF, 3), squared opposite edge lengths (nF, 3), areas."""
    P = V[F]                                  # (nF, 3, 3): corner positions
    u = np.roll(P, -1, axis=1) - P            # corner k -> k+1
    w = np.roll(P, 1, axis=1) - P             # corner k -> k−1
    cross = np.linalg.norm(np.cross(u, w), axis=2)
    cot = np.einsum("fkd,fkd->fk", u, w) / cross
    opp2 = np.sum((np.roll(P, 1, axis=1) - np.roll(P, -1, axis=1)) ** 2, axis=2)
    area = 0.5 * cross[:, 0]
    return cot, opp2, area


def _kappa(cot: np.ndarray) -> np.ndarray:
    """(nF,) conditioning κ_t = 1 + max_k |cot θ_k| of each triangle."""
    return 1.0 + np.abs(cot).max(axis=1)


def lumped_mass(V, F, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(A, S): closed-form diagonal mass of ``kind`` (nV,) in area units and the per-vertex
    absolute error scale ``S`` (see module docstring)."""
    nV = len(V)
    cot, opp2, area = _geometry(V, F)
    kappa = _kappa(cot)[:, None]
    if kind == "barycentric":
        term = np.repeat(area[:, None] / 3, 3, axis=1)
        scale = np.abs(term) * kappa
    else:
        # corner k: edges (k, k+1) and (k, k−1); |e_{k,k+1}|² = opp2[k−1], cot at k−1 ...
        e_next2 = np.roll(opp2, 1, axis=1)    # |e_{k,k+1}|² is opposite corner k−1
        e_prev2 = np.roll(opp2, -1, axis=1)   # |e_{k,k−1}|² is opposite corner k+1
        cot_prev = np.roll(cot, 1, axis=1)    # angle at k−1 faces edge (k, k+1)
        cot_next = np.roll(cot, -1, axis=1)   # angle at k+1 faces edge (k, k−1)
        t1, t2 = e_next2 * cot_prev / 8, e_prev2 * cot_next / 8
        term = t1 + t2
        scale = kappa * (e_next2 * (1 + np.abs(cot_prev)) + e_prev2 * (1 + np.abs(cot_next))) / 8
        if kind == "mixed":
            obtuse_corner = cot < 0
            obtuse = obtuse_corner.any(axis=1)
            alt = np.where(obtuse_corner, area[:, None] / 2, area[:, None] / 4)
            term = np.where(obtuse[:, None], alt, term)
            scale = np.where(obtuse[:, None], alt * kappa, scale)
        elif kind != "voronoi":
            raise ValueError(f"no closed form for lumped mass kind {kind!r}")
    A = np.bincount(F.ravel(), term.ravel(), minlength=nV)
    S = np.bincount(F.ravel(), scale.ravel(), minlength=nV)
    return A, S


def star1(V, F, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """(⋆1 diagonal, error scale) on the canonical edges."""
    E = canonical_edges(F)
    n = np.int64(len(V))
    keys = E[:, 0] * n + E[:, 1]
    cot, opp2, area = _geometry(V, F)
    # edge opposite corner k is (k+1, k−1)
    a, b = np.roll(F, -1, axis=1), np.roll(F, 1, axis=1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    idx = np.searchsorted(keys, (lo * n + hi).ravel())
    nE = len(E)
    kappa = _kappa(cot)
    if kind == "circumcentric":
        term = (cot / 2).ravel()
        scale = ((1 + np.abs(cot)) / 2 * kappa[:, None]).ravel()
        return (np.bincount(idx, term, minlength=nE), np.bincount(idx, scale, minlength=nE))
    if kind == "barycentric":
        a_e = np.bincount(idx, np.repeat(area / 3, 3), minlength=nE)
        k_e = np.zeros(nE)
        np.maximum.at(k_e, idx, np.repeat(kappa, 3))
        l2 = np.sum((V[E[:, 1]] - V[E[:, 0]]) ** 2, axis=1)
        val = 2 * a_e / l2
        return val, np.abs(val) * k_e
    raise ValueError(f"no closed form for ⋆1 kind {kind!r}")


def _deviation(A: sp.csr_matrix, expected: np.ndarray, scale: np.ndarray):
    """(max ratio |Δ|/tol over all entries, index of the worst diagonal entry)."""
    A = sp.csr_matrix(A)
    d = A.diagonal()
    off = A - sp.diags(d)
    off.eliminate_zeros()
    tol = SAFETY * eps() * np.maximum(scale, np.finfo(float).tiny)
    ratio = np.abs(d - expected) / tol
    worst = int(np.argmax(ratio)) if len(ratio) else 0
    r = float(ratio.max()) if len(ratio) else 0.0
    if off.nnz:
        r = max(r, float(np.abs(off.data).max() / (SAFETY * eps() * np.abs(expected).max())))
    return r, worst


class _ClosedForm(Check):
    title = ""
    units = "× the rounding-error bound 64 ε Σ s κ_t (≤ 1 passes)"

    def _result(self, case, impl, params, A, expected, scale):
        r, worst = _deviation(A, expected, scale)
        d = sp.csr_matrix(A).diagonal()
        return self.make(case.name, impl.name, params, measured=r, expected=0.0, tolerance=1.0,
                         comparison="le",
                         message=f"worst entry {worst}: {d[worst]:.17g} vs closed form "
                                 f"{expected[worst]:.17g}" if r > 1 else "",
                         details={"worst_index": worst, "n_entries": len(expected),
                                  "worst": {"index": [worst, worst], "elements": [
                                      registry.element(params["star"] if "star" in params
                                                       else f"mass_matrix[{params['kind']}]",
                                                       0, worst)],
                                      "value": float(d[worst]),
                                      "reference": float(expected[worst])},
                                  "unit": "max |Δ| / (64 ε Σ s κ_t), see module docstring"})


class LumpedMassClosedForm(_ClosedForm):
    id = "identity.lumped_mass_closed_form"
    title = "Diagonal masses equal their closed forms (barycentric, circumcentric, Meyer)"
    equation = ("A_i = Σ|t|/3; Σ(|e_ij|² cot θ_k + |e_ik|² cot θ_j)/8; Meyer mixed rule "
                "(adapters/base.py)")

    def variants(self):
        return [{"kind": k} for k in ("barycentric", "voronoi", "mixed")]

    def required(self, params):
        return (f"mass_matrix[{params['kind']}]",)

    def run(self, ctx, case, impl, params):
        A = ctx.op(impl, self.required(params)[0])
        expected, scale = lumped_mass(case.V, case.F, params["kind"])
        return self._result(case, impl, params, A, expected, scale)


class StarClosedForm(_ClosedForm):
    id = "edge.star_closed_form"
    title = "DEC Hodge stars equal their closed forms"
    equation = ("⋆0 = dual areas; ⋆1 = (cot α + cot β)/2 or 2a_e/|e|²; ⋆2 = 1/|t| "
                "(notes Part II; adapters/dec.py)")

    def variants(self):
        return [{"star": s} for s in registry.names("dec") if s.startswith("dec_star")]

    def uses(self, params):
        return frozenset({params["star"]})

    def run(self, ctx, case, impl, params):
        op = params["star"]
        if not supports_dec(impl, op):
            return self.skip(case.name, impl.name, params, f"{impl.name} does not provide {op}")
        A = evaluate_dec(impl, op, case.V, case.F)
        V, F = case.V, case.F
        rec = registry.lookup(op)
        kind = rec.param_dict.get("kind")
        if rec.family == "dec_star0":
            expected, scale = lumped_mass(V, F, "voronoi" if kind == "circumcentric" else kind)
        elif rec.family == "dec_star1":
            expected, scale = star1(V, F, kind)
        else:
            cot, _, area = _geometry(V, F)
            expected = 1.0 / area
            scale = np.abs(expected) * _kappa(cot)
        return self._result(case, impl, params, A, expected, scale)


CHECKS = [LumpedMassClosedForm(), StarClosedForm()]

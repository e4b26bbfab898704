"""Parity: every implementation's operators equal the reference's (refimpl) to 1e-12.

Matrices are compared with ``max(‖A − B‖_F / ‖B‖_F, max|A − B| / max|B|)``; B is refimpl's.
Angle defects are compared relative to the full angle 2π rather than to their own size: a
defect is the cancellation 2π − Σθ, so on fine meshes it is ~1e-4 while its rounding error is
~ε·2π, and only the scale of Σθ makes a 1e-12 threshold meaningful.
"""

from __future__ import annotations

import math

import numpy as np

from ..adapters.base import MASS_KINDS, mass_key
from .base import Check, Context, Result, max_abs, parity_tol

PARITY_TOL = 1e-12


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


class _Parity(Check):
    units = "relative difference (max of Frobenius and entrywise, to the reference's norm)"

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


class LaplacianParity(_Parity):
    id = "parity.cotan_laplacian"
    title = "Cotan Laplacian equals the reference"
    equation = "L_impl = L_ref (notes Part I Eq. 11), relative Frobenius / max norm ≤ 1e-12"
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
    operators = ("angle_defect",)

    def run(self, ctx, case, impl, params):
        return self._compare(ctx, case, impl, params, "angle_defect")


CHECKS = [LaplacianParity(), MassParity(), AngleDefectParity()]

"""The face-based checks of the verification suite pass on refimpl and catch seeded defects."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from verification.adapters.refimpl_adapter import RefimplAdapter
from verification.checks import ALL_CHECKS, PARITY_IDS, PASS, FAIL, Context
from verification.checks import face as face_checks
from verification.corpus import file_case


def _checks(*ids):
    by_id = {c.id: c for c in ALL_CHECKS}
    return [by_id[i] for i in ids]


@pytest.fixture(scope="module")
def kitten_case(shared_meshes):
    case = file_case(shared_meshes / "kitten.obj")
    assert case.load()
    return case


class _HalfAveraging(RefimplAdapter):
    """CR basis scaled as if A had entries 1 (errata E1): ∇ψ doubled."""
    name = "defect-cr-scale"

    def cr_gradient(self, V, F):
        return 2.0 * super().cr_gradient(V, F)


class _FlippedCR(RefimplAdapter):
    """CR Laplacian with libigl's cotmatrix sign habit (negative semi-definite)."""
    name = "defect-cr-sign"

    def cr_laplacian(self, V, F):
        return -super().cr_laplacian(V, F)


class _BlockLayout(RefimplAdapter):
    """Gradient in libigl's coordinate-block layout, row c nF + f, passed on unmapped."""
    name = "defect-grad-layout"

    def face_gradient(self, V, F):
        G = super().face_gradient(V, F)
        nF = F.shape[0]
        rows = np.arange(3 * nF)
        perm = (rows % nF) * 3 + rows // nF
        return sp.csr_matrix(G[perm])


def _run(ctx, case, impl, check):
    ctx.begin_case(case)
    return [check.run(ctx, case, impl, p) for p in check.variants()]


def test_face_checks_registered():
    ids = {c.id for c in ALL_CHECKS}
    for c in face_checks.CHECKS:
        assert c.id in ids
    for c in face_checks.PARITY_CHECKS:
        assert c.id in PARITY_IDS


def test_refimpl_passes_face_mesh_checks(kitten_case):
    ref = RefimplAdapter()
    ctx = Context(reference=ref, quick=True)
    for check in _checks("face.cr_averaging", "face.mixed_curl_free", "face.cr_pairing_not_orthogonal",
                         "face.eq12_laplacian", "face.cr_laplacian_galerkin", "face.harmonic_dimension"):
        for r in _run(ctx, kitten_case, ref, check):
            assert r.status == PASS, (r.key, r.measured, r.message)
    r = _run(ctx, kitten_case, ref, _checks("face.harmonic_dimension")[0])[0]
    assert r.measured == 2  # kitten: genus 1


@pytest.mark.parametrize("defect,failing", [
    (_HalfAveraging, {"face.cr_averaging", "face.cr_laplacian_galerkin", "face.cr_pairing_not_orthogonal"}),
    (_FlippedCR, {"face.eq12_laplacian", "face.cr_laplacian_galerkin", "parity.cr_laplacian"}),
    (_BlockLayout, {"face.cr_averaging", "face.mixed_curl_free", "parity.face_gradient"}),
])
def test_seeded_defects_are_caught(kitten_case, defect, failing):
    ref = RefimplAdapter()
    bad = defect()
    ctx = Context(reference=ref, quick=True)
    statuses = {}
    for check in _checks("face.cr_averaging", "face.mixed_curl_free", "face.cr_pairing_not_orthogonal",
                         "face.eq12_laplacian", "face.cr_laplacian_galerkin",
                         "parity.face_gradient", "parity.cr_laplacian", "parity.cr_mass_matrix"):
        for r in _run(ctx, kitten_case, bad, check):
            statuses[r.check] = r.status
    assert {k for k, v in statuses.items() if v == FAIL} == failing

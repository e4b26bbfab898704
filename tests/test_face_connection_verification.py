"""The face-connection checks of the verification suite: refimpl passes, seeded defects are
caught, and the libigl cross-field finding (indices modulo 4 break Poincaré–Hopf)."""

from __future__ import annotations

import numpy as np
import pytest

from verification.adapters.refimpl_adapter import RefimplAdapter
from verification.checks import ALL_CHECKS, FAIL, PASS, Context
from verification.checks import face_connection as fc
from verification.corpus import file_case

IDS = ("face.holonomy_angle_defect", "face.holonomy_gauss_bonnet", "face.poincare_hopf_smoothest",
       "face.poincare_hopf_cross_field", "face.nfield_sphere_spectrum")


@pytest.fixture(scope="module")
def knight(shared_meshes):
    case = file_case(shared_meshes / "decimated-knight.off")
    assert case.load()
    return case


class _FlippedHolonomy(RefimplAdapter):
    """Transport with the frames' rotation sense reversed (ρ ↦ −ρ): holonomy −κ."""
    name = "defect-holonomy-sign"

    def face_connection_operator(self, V, F, name, n):
        out = super().face_connection_operator(V, F, name, n)
        return -out if name == "vertex_holonomy" else out


class _NoWrapIndex(RefimplAdapter):
    """Indices without the curvature term n κ_v (the deviation sum alone, rounded)."""
    name = "defect-index-no-curvature"

    def face_field_indices(self, V, F, field, n):
        import refimpl.face as rf
        m = self.mesh(V, F)
        d = rf.vertex_incidence(m) @ rf.deviation_angles(m, field, n)
        return np.rint(d / (2 * np.pi)).astype(np.int64)


def _run(case, impl, check, reference=None):
    ctx = Context(reference, quick=True)
    ctx.begin_case(case)
    return [check.run(ctx, case, impl, p) for p in check.variants()]


def _check(i):
    return {c.id: c for c in ALL_CHECKS}[i]


def test_registered():
    ids = {c.id for c in ALL_CHECKS}
    assert set(IDS) <= ids


@pytest.fixture(scope="module")
def spot(shared_meshes):
    case = file_case(shared_meshes / "spot.obj")
    assert case.load()
    return case


def test_refimpl_passes_and_defects_fail(knight, spot):
    ref = RefimplAdapter()
    for cid in IDS[:4]:
        for r in _run(knight, ref, _check(cid), ref):
            want = "skipped" if cid == "face.holonomy_gauss_bonnet" else PASS  # a defect ≥ π
            assert r.status == want, (cid, r.params, r.measured, r.expected, r.message)
    assert _run(spot, ref, _check("face.holonomy_gauss_bonnet"))[0].status == PASS
    bad = _FlippedHolonomy()
    assert _run(knight, bad, _check("face.holonomy_angle_defect"))[0].status == FAIL
    gb = _run(spot, bad, _check("face.holonomy_gauss_bonnet"))[0]
    assert gb.status == FAIL and gb.measured == pytest.approx(-2.0)
    r = _run(knight, _NoWrapIndex(), _check("face.poincare_hopf_cross_field"))[0]
    assert r.status == FAIL


def test_libigl_cross_field_indices_break_poincare_hopf(knight):
    """The finding: libigl's singularityIndex is the mismatch sum modulo 4 (values 0..3), so a
    −1/4 singularity reads 3 and Σ index ≠ χ; refimpl's indices of the same field satisfy it."""
    pytest.importorskip("igl")
    from verification.adapters.libigl_adapter import LibiglAdapter

    assert not LibiglAdapter().supports("face_field_indices[n=4]")  # default runs stay green
    lib, ref = LibiglAdapter(cross_field=True), RefimplAdapter()
    r = _run(knight, lib, _check("face.poincare_hopf_cross_field"), ref)[0]
    assert r.status == FAIL and set(r.details["index_values_times_n"]) <= {0, 1, 2, 3}
    assert _run(knight, ref, _check("face.poincare_hopf_cross_field"), ref)[0].status == PASS
    # on a smooth cross field (refimpl's smoothest) libigl finds the same singular vertices
    # and the same index modulo 1, but not the same index
    import refimpl.face as rf
    m = ref.mesh(knight.V, knight.F)
    u, _ = rf.smoothest_field(m, 4, weights="uniform")
    k_ref = ref.field_indices(knight.V, knight.F, u, 4)
    k_lib = lib.field_indices(knight.V, knight.F, u, 4)
    assert np.array_equal(k_ref != 0, k_lib != 0)
    assert np.all((k_ref - k_lib) % 4 == 0)
    assert k_ref.sum() == 4 * m.euler_characteristic != k_lib.sum()


def test_sphere_spectrum_study_quick():
    ref = RefimplAdapter()
    check = _check("face.nfield_sphere_spectrum")
    out = list(check.run_study(Context(None, quick=True), ref, {"n": 1}))
    assert [r.status for r in out] == [PASS, PASS]
    assert all(abs(r.measured - 2.0) < 0.15 for r in out)


def test_suite_cross_field_is_tangent_and_nonzero(knight):
    u = fc.suite_cross_field(knight.V, knight.F)
    n, _ = fc._normals_areas(knight.V, knight.F)
    assert np.abs(np.einsum("fi,fi->f", u, n)).max() < 1e-12
    assert np.linalg.norm(u, axis=1).min() > 0

"""The opt-in finding findings.nondelaunay_sphere_spectrum (issue 7): the perturbed icosphere
family is really non-Delaunay, refimpl still converges at rate 2, and the default selection
does not include findings.*."""

import numpy as np

from verification.adapters import create
from verification.checks import ALL_CHECKS, DEFAULT_CHECKS, Context, select
from verification.checks.base import PASS
from verification.checks.findings import (NonDelaunaySphereSpectrum, negative_weight_fraction,
                                          perturbed_sphere)


def test_nondelaunay_sphere_spectrum_refimpl():
    check = NonDelaunaySphereSpectrum(levels=(2, 3, 4, 5))
    rs = list(check.run_study(Context(None, quick=True), create("refimpl"),
                              {"kind": "barycentric"}))
    assert [r.params["l"] for r in rs] == [2, 3]
    for r in rs:
        fr = r.details["negative_weight_fraction"]
        assert len(fr) == 4 and all(f > 0 for f in fr), fr
        assert abs(r.measured - 2.0) <= 0.15, r.measured
        assert r.status == PASS, r.message
        assert np.all(np.diff(r.details["h"]) < 0)


def test_negative_weight_fraction_independent_of_mesh_order():
    from refimpl.families import icosphere

    m = icosphere(2)
    V, F = np.array(m.V), np.array(m.F)
    assert negative_weight_fraction(V, F) == 0.0  # the icosphere itself is Delaunay
    W = perturbed_sphere(V, F, 2)
    np.testing.assert_allclose(np.linalg.norm(W, axis=1), 1.0)
    assert np.array_equal(W, perturbed_sphere(V, F, 2))  # seeded: reproducible
    assert negative_weight_fraction(W, F) > 0


def test_findings_opt_in():
    ids = {c.id for c in select(None)}
    assert not any(i.startswith("findings.") for i in ids)
    assert all(not i.startswith("findings.") for i in (c.id for c in DEFAULT_CHECKS))
    assert "findings.nondelaunay_sphere_spectrum" in {c.id for c in ALL_CHECKS}
    assert [c.id for c in select(["findings.*"])] == ["findings.nondelaunay_sphere_spectrum"]
    assert not any(c.id.startswith("findings.") for c in select(["convergence.*"]))

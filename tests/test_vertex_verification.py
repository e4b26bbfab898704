"""The vertex checks of the verification suite pass on refimpl and catch seeded defects."""

import numpy as np
import pytest

from refimpl import families
from verification.adapters.refimpl_adapter import RefimplAdapter
from verification.checks import vertex as vchecks
from verification.checks.base import FAIL, PASS, Context


class _NoPhaseMass(RefimplAdapter):
    """Defect of DESIGN.md: a plain real Galerkin mass without the transport phase."""

    def vertex_operator(self, V, F, name, n):
        if name == "mass_matrix":
            import refimpl
            return refimpl.mass_matrix(self.mesh(V, F), "galerkin").astype(complex)
        return super().vertex_operator(V, F, name, n)


class _ConjugatedTransport(RefimplAdapter):
    """Defect: transport sign flipped in the Laplacian (ρ -> −ρ): A -> conj(A)."""

    def vertex_operator(self, V, F, name, n):
        out = super().vertex_operator(V, F, name, n)
        return out.conj().tocsr() if name == "connection_laplacian" else out


class _FlippedCross(RefimplAdapter):
    """Defect: the Laplacian of the wrong bundle (n -> n + 1)."""

    def vertex_operator(self, V, F, name, n):
        if name == "connection_laplacian":
            return self._refimpl.vertex.connection_laplacian(self.mesh(V, F), n + 1)
        return super().vertex_operator(V, F, name, n)


def _spectrum_status(impl, n=1, levels=None):
    chk = vchecks.VertexSphereSpectrum(levels)
    ctx = Context(reference=None, quick=True)
    res = list(chk.run_study(ctx, impl, {"n": n, "mass": "galerkin"}))
    return {r.status for r in res}, res


def test_spectrum_check_passes_on_refimpl():
    status, res = _spectrum_status(RefimplAdapter())
    assert status == {PASS}, [(r.key, r.measured) for r in res]


@pytest.mark.parametrize("adapter", [_NoPhaseMass, _ConjugatedTransport, _FlippedCross])
def test_spectrum_check_flags_seeded_defects(adapter):
    # coarse levels suffice: each defect changes the limit, not just the constant
    status, _ = _spectrum_status(adapter(), levels=(0, 1, 2, 3))
    assert FAIL in status


def test_per_mesh_checks_on_a_family_mesh():
    m = families.torus(1.0, 0.4, 24, 12)

    class Case:
        name = "torus"
        V, F = np.array(m.V), np.array(m.F)

        class expected:  # noqa: N801
            chi, boundary_loops = 0, 0

    ctx = Context(reference=None, quick=True)
    impl = RefimplAdapter()
    ctx.begin_case(Case)
    for chk in (vchecks.VertexGaussBonnet(), vchecks.VertexHermitian(), vchecks.VertexPSD(),
                vchecks.VertexPoincareHopf()):
        for params in chk.variants():
            r = chk.run(ctx, Case, impl, params)
            assert r.status == PASS, (r.key, r.measured, r.expected)

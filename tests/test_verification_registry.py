"""The operator registry (verification/adapters/registry.py): one declaration per operator,
used by every adapter, the file adapter and the checks."""

import numpy as np
import pytest
import scipy.sparse as sp

from verification.adapters import create, registry
from verification.checks import ALL_CHECKS
from verification.errors import AdapterOutputError


def _check_operators(check):
    ops = set(check.operators) | set(getattr(check, "dec_ops", ())) | set(
        o for o in getattr(check, "OPS", ()) if not o.startswith("intrinsic:"))
    for params in check.variants():
        ops |= set(check.required(params))
    return ops


def test_every_operator_a_check_uses_is_registered():
    unknown = {c.id: sorted(o for o in _check_operators(c) if o not in registry.REGISTRY)
               for c in ALL_CHECKS}
    assert not {k: v for k, v in unknown.items() if v}


@pytest.mark.parametrize("name", ["refimpl", "libigl", "gpytoolbox", "potpourri3d"])
def test_builtin_adapters_provide_only_registered_names(name):
    try:
        impl = create(name)
    except ImportError:
        pytest.skip(f"{name} not installed")
    assert impl.provides and impl.provides <= set(registry.REGISTRY)
    assert set(impl.capabilities) <= set(registry.CAPABILITIES)


def test_parameterised_names_are_declared_not_parsed():
    op = registry.lookup("vertex_mass_matrix[n=2]")
    assert (op.family, op.param_dict, op.method, op.args) == (
        "vertex_mass_matrix", {"n": 2}, "vertex_operator", ("mass_matrix", 2))
    assert registry.name("mass_matrix", kind="galerkin") == "mass_matrix[galerkin]"
    assert registry.name("face_nfield_energy", n=6) == "face_nfield_energy[n=6]"
    with pytest.raises(KeyError, match="vertex_mass_matrix"):
        registry.name("vertex_mass_matrix", n=3)
    with pytest.raises(ValueError, match="did you mean 'cotan_laplacian'"):
        registry.lookup("cotan_laplacain")


def test_refimpl_results_have_the_declared_shapes_and_aliases_agree():
    from verification.corpus import family_by_name, family_case

    case = family_case(family_by_name("icosphere-1"))
    assert case.load()
    V, F = case.V, case.F
    nE = 3 * len(F) // 2
    impl = create("refimpl")
    got = {}
    for name in sorted(impl.provides):
        op = registry.lookup(name)
        if not op.evaluable:
            continue
        A = impl.evaluate(name, V, F)
        got[name] = A
        want = op.size(len(V), len(F), nE)
        assert (np.shape(A) if op.kind != "int" else ()) == want, name
        if op.kind == "sparse":
            assert A.dtype == np.dtype(op.dtype), name
    for name, A in got.items():  # "one matrix under two names" is declared, and true
        for alias in registry.lookup(name).aliases:
            assert abs(A - got[alias]).max() <= 1e-15 * abs(A).max(), (name, alias)
    assert registry.lookup("mass_matrix[voronoi]").aliases == ("dec_star0[circumcentric]",)


class _Wrong:
    name = "wrong"
    provides = frozenset({"dec_d0", "vertex_smoothest_indices[n=1]", "cotan_laplacian"})

    def supports(self, op):
        return op in self.provides

    def dec_d0(self, V, F):  # (nV, nE) instead of (nE, nV)
        return sp.csr_matrix((len(V), 3 * len(F) // 2))

    def vertex_operator(self, V, F, name, n):
        return np.zeros(len(F))  # floats, not integers

    def cotan_laplacian(self, V, F):
        return sp.csr_matrix((len(V), len(V)), dtype=np.float32)


def test_registry_validation_names_operator_and_shape():
    from verification.corpus import family_by_name, family_case

    case = family_case(family_by_name("icosphere-1"))
    assert case.load()
    nV, nF = len(case.V), len(case.F)
    with pytest.raises(AdapterOutputError, match=rf"wrong.dec_d0 has shape \({nV}, {3 * nF // 2}\)"):
        registry.evaluate(_Wrong(), "dec_d0", case.V, case.F)
    with pytest.raises(AdapterOutputError, match=r"vertex_smoothest_indices\[n=1\] must be"):
        registry.evaluate(_Wrong(), "vertex_smoothest_indices[n=1]", case.V, case.F)
    with pytest.raises(AdapterOutputError, match="dtype float32, expected float64"):
        registry.evaluate(_Wrong(), "cotan_laplacian", case.V, case.F)


def test_file_adapter_takes_names_and_shapes_from_the_registry():
    from verification.adapters import file_adapter as fa

    assert set(fa.ALL_FILE_OPERATORS) == {n for n, o in registry.REGISTRY.items()
                                          if o.evaluable}
    assert fa.expected_shape("vertex_designed_indices[n=2]", 10, 16, 24) == (16,)
    assert fa.expected_shape("dec_d1", 10, 16, 24) == (16, 24)


def test_canonical_edges_equal_the_row_wise_unique():
    """The int64-key deduplication gives the edges and order of np.unique(..., axis=0)."""
    import numpy as np

    from refimpl.families import icosphere, torus
    from refimpl.topology import canonical_edges
    from verification.adapters.registry import n_edges
    from verification.corpus import mean_edge_length

    rng = np.random.default_rng(3)
    for F in (np.asarray(icosphere(3).F), np.asarray(torus(1.0, 0.4, 12, 6).F),
              rng.integers(0, 50, size=(200, 3)), np.array([[0, 1, 2]])):
        pairs = np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 2), axis=1)
        want = np.unique(pairs, axis=0)
        got = canonical_edges(F)
        assert got.dtype == np.int64 and np.array_equal(got, want) and n_edges(F) == len(want)
    m = icosphere(2)
    assert mean_edge_length(np.asarray(m.V), np.asarray(m.F)) == m.mean_edge_length

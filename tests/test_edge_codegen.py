"""The Whitney kernels emitted by chapters/02_edge_based.py equal the chapter's derived
expressions at random triangles and points, and the checked-in module is up to date."""

import runpy
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from refimpl._generated import whitney as W
from refimpl.codegen import emit

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def chapter02():
    mp = pytest.MonkeyPatch()
    mp.setenv(emit.CODEGEN_ONLY_ENV, "1")
    mp.delenv(emit.GENERATED_DIR_ENV, raising=False)
    try:
        yield runpy.run_path(str(ROOT / "chapters" / "02_edge_based.py"), run_name="chapter02")
    finally:
        mp.undo()


def test_checked_in_module_is_up_to_date(chapter02):
    assert chapter02["result"].written is False and chapter02["result"].up_to_date is True


@pytest.mark.parametrize("name", ["whitney_mass", "whitney_basis"])
def test_kernel_equals_derived_expression(chapter02, name):
    expr = chapter02["DERIVED"][name]
    P = chapter02["Psym"]
    B = chapter02["Bsym"]
    defs = dict(chapter02["edge_defs"])
    rng = np.random.default_rng(5)
    for _ in range(3):
        Pn = rng.normal(size=(3, 3))
        Bn = rng.dirichlet(np.ones(3))
        subs = {P[k, c]: Pn[k, c] for k in range(3) for c in range(3)}
        subs.update({B[k]: Bn[k] for k in range(3)})
        full = expr.subs(defs).subs(subs)
        want = np.array(sp.Matrix(full).evalf(30).tolist(), dtype=float)
        got = W.whitney_mass(Pn) if name == "whitney_mass" else W.whitney_basis(Bn, Pn)
        assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max()


def test_whitney_mass_kernel_is_spd_and_batched():
    rng = np.random.default_rng(6)
    P = rng.normal(size=(50, 3, 3))
    M = W.whitney_mass(P)
    assert M.shape == (50, 3, 3)
    assert np.abs(M - np.swapaxes(M, 1, 2)).max() <= 1e-14 * np.abs(M).max()
    assert np.linalg.eigvalsh(M).min() > 0
    assert W.whitney_basis(np.full((4, 3), 1 / 3), P[:4]).shape == (4, 3, 3)
    with pytest.raises(ValueError):
        W.whitney_mass(np.zeros((2, 3, 2)))

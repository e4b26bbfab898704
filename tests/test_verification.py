"""Tests of the verification suite: the CLI end to end, the adapter conventions on a triangle
whose operators are known in closed form, and a self-test that seeds known defects into an
implementation and requires the suite to flag each of them (and only the affected checks).
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from verification import SCHEMA, adapters, cli
from verification.adapters.base import Implementation
from verification.adapters.libigl_adapter import LibiglAdapter
from verification.checks.convergence import count_below, fit_rate, sphere_spectrum
from verification.corpus import SHARED_MESHES, shared_mesh_dir

REPO = Path(__file__).resolve().parent.parent
MESHES = shared_mesh_dir()
KNIGHT = str(MESHES / "decimated-knight.off")  # closed, genus 0, 502 vertices
ANNULUS = str(MESHES / "annulus.obj")  # flat, two boundary loops, chi = 0
RESULT_FIELDS = {"check", "key", "title", "mesh", "implementation", "status", "equation",
                 "measured", "expected", "tolerance", "comparison", "message", "seconds",
                 "params", "details"}

needs_meshes = pytest.mark.skipif(not Path(KNIGHT).is_file(), reason="shared meshes missing")


def _run(tmp_path: Path, *args: str) -> tuple[int, dict]:
    out = tmp_path / "r.json"
    code = cli.main([*args, "--json", str(out), "--no-progress"])
    return code, json.loads(out.read_text())


def _by_status(payload: dict, impl: str) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {"pass": set(), "fail": set(), "skipped": set()}
    for r in payload["results"]:
        if r["implementation"] == impl:
            out[r["status"]].add((r["key"], r["mesh"]))
    return out


def _failed_checks(payload: dict, impl: str) -> set[str]:
    return {k for k, _ in _by_status(payload, impl)["fail"]}


def _reference_provides(op: str) -> bool:
    return adapters.create("refimpl").supports(op)


# ------------------------------------------------------------------------------ end to end
@needs_meshes
def test_cli_quick_subprocess(tmp_path):
    """``python -m verification --quick`` on two shared meshes and one family passes, and
    writes JSON of the documented schema, the markdown report and the convergence plots."""
    js, rep = tmp_path / "out.json", tmp_path / "rep"
    proc = subprocess.run(
        [sys.executable, "-m", "verification", "--quick", "--mesh", KNIGHT, "--mesh", ANNULUS,
         "--family", "icosphere-2", "--json", str(js), "--report", str(rep)],
        cwd=REPO, capture_output=True, text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    d = json.loads(js.read_text())
    assert d["schema"] == SCHEMA
    assert {"refimpl_version", "created", "environment", "results", "summary"} <= d.keys()
    assert {"python", "numpy", "scipy", "libigl"} <= d["environment"].keys()
    assert d["environment"]["libigl"]
    assert d["passed"] is True
    assert set(d["summary"]) >= {"refimpl", "libigl"}
    for r in d["results"]:
        assert RESULT_FIELDS <= r.keys()
        assert r["status"] in ("pass", "fail", "skipped")
        assert r["status"] == "pass" or r["status"] == "skipped", r
        if r["status"] == "skipped":
            assert r["message"], r  # every skip says why
    meshes = {r["mesh"] for r in d["results"]}
    assert {"decimated-knight.off", "annulus.obj", "icosphere-2"} <= meshes
    keys = {r["key"] for r in d["results"] if r["status"] == "pass"}
    for k in ("topology.euler_characteristic", "topology.genus", "identity.gauss_bonnet",
              "identity.embedding_dirichlet_energy", "identity.mass_total_area[kind=galerkin]"):
        assert k in keys
    # Convergence: the rate is fitted over >= 4 levels and lands in 2 +- 0.15.
    conv = [r for r in d["results"] if r["check"] == "convergence.sphere_spectrum"
            and r["status"] == "pass"]
    assert {(r["implementation"], r["params"]["kind"]) for r in conv} >= {
        ("libigl", "galerkin"), ("libigl", "barycentric"), ("libigl", "mixed")}
    for r in conv:
        assert len(r["details"]["levels"]) >= 4
        assert abs(r["measured"] - 2.0) <= 0.15
        assert len(r["details"]["mean_rel_error"]) == len(r["details"]["h"])
    md = (rep / "report.md").read_text()
    assert "| implementation | pass | fail | skipped |" in md
    assert "convergence.sphere_spectrum" in md
    # one sphere-spectrum plot per mass kind, the implementations overlaid on it
    kinds = {r["params"]["kind"] for r in conv}
    assert {p.name for p in rep.glob("convergence_sphere_*.png")} == {
        f"convergence_sphere_{k}.png" for k in kinds}
    assert all(f"](convergence_sphere_{k}.png)" in md for k in kinds)


@needs_meshes
def test_invalid_mesh_is_a_failed_load_not_a_crash(tmp_path):
    code, d = _run(tmp_path, "--quick", "--mesh", str(MESHES / "moebius_tri.obj"),
                   "--mesh", KNIGHT, "--check", "topology.*")
    assert code == 1
    loads = {r["mesh"]: r for r in d["results"] if r["check"] == "load"}
    assert loads["moebius_tri.obj"]["status"] == "fail"
    assert "NonOrientableError" in loads["moebius_tri.obj"]["message"]
    assert loads["decimated-knight.off"]["status"] == "pass"
    assert not [r for r in d["results"] if r["mesh"] == "moebius_tri.obj" and r["check"] != "load"]


def test_list_and_usage_errors(capsys):
    assert cli.main(["--list"]) == 0
    out = capsys.readouterr().out
    for cid in ("identity.gauss_bonnet", "parity.cotan_laplacian", "convergence.sphere_spectrum"):
        assert cid in out
    assert cli.main(["--impl", "no-such-library", "--no-progress"]) == 2
    assert cli.main(["--check", "no.such.check", "--no-progress"]) == 2


# ------------------------------------------------------------ conventions on one triangle
# Right isosceles triangle, right angle at vertex 0, legs 1: angles (π/2, π/4, π/4), area ½.
TRI_V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
TRI_F = np.array([[0, 1, 2]], dtype=np.int64)
TRI_L = np.array([[1.0, -0.5, -0.5], [-0.5, 0.5, 0.0], [-0.5, 0.0, 0.5]])  # ½ cot, PSD
TRI_M = {
    "galerkin": (np.ones((3, 3)) + np.eye(3)) / 24.0,  # area/12 (1 + δ_ij)
    "barycentric": np.eye(3) / 6.0,
    # circumcentre = hypotenuse midpoint; non-obtuse, so mixed = circumcentric
    "voronoi": np.diag([0.25, 0.125, 0.125]),
    "mixed": np.diag([0.25, 0.125, 0.125]),
}
TRI_K = np.array([math.pi / 2, 3 * math.pi / 4, 3 * math.pi / 4])  # boundary: π − θ


@pytest.mark.parametrize("name", ["libigl", "refimpl"])
def test_adapter_conventions_on_a_triangle(name):
    impl = adapters.create(name)
    if not impl.supports("angle_defect"):
        pytest.skip(f"{name} has no angle_defect")
    np.testing.assert_allclose(impl.evaluate("angle_defect", TRI_V, TRI_F), TRI_K, atol=1e-14)
    assert impl.evaluate("euler_characteristic", TRI_V, TRI_F) == 1
    assert impl.evaluate("genus", TRI_V, TRI_F) == 0
    assert impl.evaluate("n_boundary_loops", TRI_V, TRI_F) == 1
    assert impl.evaluate("n_components", TRI_V, TRI_F) == 1
    checked = 0
    if impl.supports("cotan_laplacian"):
        L = impl.evaluate("cotan_laplacian", TRI_V, TRI_F)
        assert isinstance(L, sp.csr_matrix)
        np.testing.assert_allclose(L.toarray(), TRI_L, atol=1e-14)
        checked += 1
    for kind, M in TRI_M.items():
        if impl.supports(f"mass_matrix[{kind}]"):
            np.testing.assert_allclose(
                impl.evaluate(f"mass_matrix[{kind}]", TRI_V, TRI_F).toarray(), M, atol=1e-15)
            checked += 1
    if name == "libigl":
        assert checked == 4  # L, galerkin, barycentric, mixed
        assert not impl.supports("mass_matrix[voronoi]")


def test_fit_rate_recovers_a_power_law():
    h = 0.3 / 2.0 ** np.arange(5)
    err = 7.0 * h**2.0 * (1 + 0.01 * np.array([1, -1, 1, -1, 1]))
    p, c = fit_rate(h, err)
    assert abs(p - 2.0) < 0.01 and abs(c - math.log(7.0)) < 0.05


def test_inertia_count_and_spectrum_match_a_dense_solve():
    """The inertia count that guards eigsh against missed multiplet members, and the sparse
    spectrum itself, agree with a dense generalized eigensolve on icosphere(2)."""
    import scipy.linalg as la
    from refimpl import families

    m = families.icosphere(2)
    lib = LibiglAdapter()
    L = lib.evaluate("cotan_laplacian", m.V, m.F)
    M = lib.evaluate("mass_matrix[barycentric]", m.V, m.F)
    dense = la.eigh(L.toarray(), M.toarray(), eigvals_only=True)
    for tau in (0.5, 3.0, 7.5, 13.0, 21.0):
        assert count_below(L, M, tau) == int((dense < tau).sum())
    w, _ = sphere_spectrum(L, M, 4)
    np.testing.assert_allclose(w, dense[:25], rtol=1e-9, atol=1e-9)


def test_corpus_table_matches_manifest():
    """The literal expected-topology table agrees with MANIFEST.md's chi and loops columns."""
    manifest = MESHES / "MANIFEST.md"
    if not manifest.is_file():
        pytest.skip("MANIFEST.md missing")
    rows = {}
    for line in manifest.read_text().splitlines():
        m = re.match(r"\| `([^`]+)` \|", line)
        if m:
            cells = [c.strip() for c in line.split("|")[1:-1]]
            rows[m.group(1)] = (int(cells[8]), int(cells[6]))  # chi, boundary loops
    for name, entry in SHARED_MESHES.items():
        assert rows[name] == (entry.expected.chi, entry.expected.boundary_loops), name


# ----------------------------------------------------------------- seeded defects (self-test)
class _SignFlippedLaplacian(LibiglAdapter):
    name = "defect-sign"

    def cotan_laplacian(self, V, F):
        return -super().cotan_laplacian(V, F)  # libigl's NSD matrix, un-negated


class _DoubledMass(LibiglAdapter):
    name = "defect-mass2x"

    def mass_matrix(self, V, F, kind):
        return 2.0 * super().mass_matrix(V, F, kind)


class _NoBoundaryTerm(LibiglAdapter):
    name = "defect-boundary"

    def angle_defect(self, V, F):
        V, F = self._args(V, F)
        return np.asarray(self._igl.gaussian_curvature(V, F))  # 2π − Σθ at boundary vertices too


class _ShiftedLumpedMass(LibiglAdapter):
    name = "defect-massperm"

    def mass_matrix(self, V, F, kind):
        M = super().mass_matrix(V, F, kind)
        if kind == "galerkin":
            return M
        # right areas, attached to the wrong vertices: the total area cannot see this
        return sp.diags(np.roll(M.diagonal(), 1)).tocsr()


class _DoubledLaplacian(LibiglAdapter):
    name = "defect-laplacian2x"

    def cotan_laplacian(self, V, F):
        return 2.0 * super().cotan_laplacian(V, F)  # cot instead of ½ cot (a missing ½)


class _OnlyAngleDefect(Implementation):
    name = "partial-angles"
    provides = frozenset({"angle_defect"})
    unsupported_reasons = {"cotan_laplacian": "this stand-in has no Laplacian"}

    def angle_defect(self, V, F):
        return LibiglAdapter().angle_defect(V, F)


for _cls in (_SignFlippedLaplacian, _DoubledMass, _NoBoundaryTerm, _ShiftedLumpedMass,
             _DoubledLaplacian, _OnlyAngleDefect):
    if _cls.name not in adapters.names():
        adapters.register(_cls.name)(_cls)

# defect -> (checks that must fail, checks that must still pass). Parity checks are added
# when the reference (refimpl) provides the operator; until then they are skipped.
DEFECTS = {
    "defect-sign": (
        {"identity.embedding_dirichlet_energy"},
        {"identity.gauss_bonnet", "identity.mass_total_area[kind=galerkin]"},
        {"cotan_laplacian": "parity.cotan_laplacian"},
    ),
    # A scale error in L (or in M) moves every eigenvalue by the same factor, so the study
    # fails every cluster; asserted once here, since the refinement study is the slow part.
    "defect-laplacian2x": (
        {"identity.embedding_dirichlet_energy",
         "convergence.sphere_spectrum[kind=barycentric,l=3]",
         "convergence.sphere_spectrum[kind=galerkin,l=2]"},
        {"identity.laplacian_constant_kernel", "identity.laplacian_symmetry"},
        {"cotan_laplacian": "parity.cotan_laplacian"},
    ),
    "defect-mass2x": (
        {"identity.mass_total_area[kind=galerkin]", "identity.mass_total_area[kind=mixed]",
         "identity.mass_first_moment[kind=barycentric]"},
        {"identity.embedding_dirichlet_energy", "identity.mass_symmetry[kind=galerkin]"},
        {"mass_matrix[galerkin]": "parity.mass_matrix[kind=galerkin]"},
    ),
    # Rolling lumped areas by one index barely perturbs the nearly uniform areas of an
    # icosphere, so the spectrum still converges: only the first moment (and parity) see it.
    "defect-massperm": (
        {"identity.mass_first_moment[kind=barycentric]"},
        {"identity.mass_total_area[kind=barycentric]",
         "identity.mass_first_moment[kind=galerkin]"},
        {"mass_matrix[barycentric]": "parity.mass_matrix[kind=barycentric]"},
    ),
    "defect-boundary": (
        {"identity.gauss_bonnet"},
        {"topology.euler_characteristic", "identity.embedding_dirichlet_energy"},
        {"angle_defect": "parity.angle_defect"},
    ),
}


@needs_meshes
@pytest.mark.parametrize("defect", sorted(DEFECTS))
def test_seeded_defect_is_caught(tmp_path, defect):
    must_fail, must_pass, parity = DEFECTS[defect]
    must_fail = set(must_fail) | {c for op, c in parity.items() if _reference_provides(op)}
    # The refinement study costs most of the time; run it only where it is asserted.
    select = [] if any(k.startswith("convergence.") for k in must_fail) else [
        "--check", "topology.*", "--check", "identity.*", "--check", "parity.*"]
    code, d = _run(tmp_path, "--quick", "--mesh", KNIGHT, "--mesh", ANNULUS, "--impl", defect,
                   *select)
    assert code == 1
    st = _by_status(d, defect)
    failed = {k for k, _ in st["fail"]}
    passed = {k for k, _ in st["pass"]}
    assert must_fail <= failed, must_fail - failed
    assert must_pass <= passed - failed, must_pass - (passed - failed)
    if defect == "defect-boundary":
        # closed knight: no boundary vertex, so the defect is invisible there
        assert ("identity.gauss_bonnet", "decimated-knight.off") in st["pass"]
        assert ("identity.gauss_bonnet", "annulus.obj") in st["fail"]


@needs_meshes
def test_missing_operators_are_skipped_with_reason(tmp_path):
    code, d = _run(tmp_path, "--quick", "--mesh", ANNULUS, "--impl", "partial-angles",
                   "--check", "identity.*", "--check", "convergence.*")
    assert code == 0
    rs = [r for r in d["results"] if r["implementation"] == "partial-angles"]
    gb = [r for r in rs if r["check"] == "identity.gauss_bonnet"]
    assert [r["status"] for r in gb] == ["pass"]
    lap = [r for r in rs if r["check"] == "identity.laplacian_symmetry"]
    assert lap[0]["status"] == "skipped"
    assert lap[0]["message"] == "this stand-in has no Laplacian"
    conv = [r for r in rs if r["check"] == "convergence.sphere_spectrum"]
    assert conv and all(r["status"] == "skipped" for r in conv)


def test_sphere_spectrum_rejects_a_cut_inside_a_degenerate_multiplet(monkeypatch):
    """If Lanczos misses one member of the l = lmax cluster, the cut lands inside the exactly
    degenerate l = lmax + 1 multiplet, where an inertia count at the midpoint still comes out
    right; the gap guard must reject that attempt and retry."""
    import scipy.sparse as sps

    from verification.checks import convergence as conv

    lam = np.concatenate([[l * (l + 1)] * (2 * l + 1) for l in range(6)]).astype(float)
    L, M = sps.diags(lam).tocsr(), sps.identity(len(lam)).tocsr()
    lmax, k = 2, 16
    exact = np.sort(lam)[:k]
    faulty = np.sort(np.concatenate([np.delete(exact, 8), [12.0]]))  # one l=2 member missed
    calls = []

    def fake_eigsh(*args, **kwargs):
        calls.append(1)
        return faulty if len(calls) == 1 else exact

    monkeypatch.setattr(conv.sla, "eigsh", fake_eigsh)
    w, attempts = conv.sphere_spectrum(L, M, lmax)
    assert attempts == 2
    np.testing.assert_array_equal(w, exact[:9])
    monkeypatch.setattr(conv.sla, "eigsh", lambda *a, **kw: faulty)
    with pytest.raises(RuntimeError, match="no gap"):
        conv.sphere_spectrum(L, M, lmax)

"""The verification suite as a product: --impl specs, the file adapter and export-golden,
closed-form mass/star checks, --workers determinism, and the seeded-defect self-test.

Expected values are hand computations (triangle areas and cotangents) or come from the
manifest/file contents written in the test; nothing is copied from the code under test.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import scipy.io as sio
import scipy.sparse as sp

from verification import cli
from verification.adapters.file_adapter import FileAdapter, FileAdapterError
from verification.adapters.spec import create_from_spec, kind_of
from verification.checks import select
from verification.checks.base import FAIL, PASS, SKIPPED
from verification.checks.closed_form import lumped_mass, star1
from verification.corpus import family_by_name, family_case
from verification.errors import UnknownImplementation
from verification.golden import export
from verification.runner import run_suite

SMALL = ("flat-disk-4", "icosphere-2")


def _cases(names=SMALL):
    return [family_case(family_by_name(n)) for n in names]


@pytest.fixture(scope="module")
def golden(tmp_path_factory):
    d = tmp_path_factory.mktemp("golden")
    export(d, _cases())
    return d


# ------------------------------------------------------------------------- --impl specs
def test_impl_specs_resolve_and_bad_specs_are_usage_errors(tmp_path, capsys):
    assert kind_of("refimpl") == "builtin"
    impl = create_from_spec("verification.adapters.refimpl_adapter:RefimplAdapter")
    assert impl.name == "refimpl" and impl.supports("cotan_laplacian")
    with pytest.raises(UnknownImplementation, match="not a .*Implementation"):
        create_from_spec("os:getcwd")
    with pytest.raises(UnknownImplementation, match="without arguments"):
        create_from_spec("os.path:basename")
    with pytest.raises(UnknownImplementation, match="cannot import"):
        create_from_spec("no_such_module_xyz:factory")
    with pytest.raises(UnknownImplementation, match="no such directory"):
        kind_of(str(tmp_path / "missing") + "/")
    for spec in ("nonsense", str(tmp_path / "missing") + "/"):
        assert cli.main(["--impl", spec, "--family", "icosphere-1", "--no-progress"]) == 2
    (tmp_path / "manifest.json").write_text('{"format": "other"}')
    assert cli.main(["--impl", str(tmp_path), "--family", "icosphere-1"]) == 2
    assert "format" in capsys.readouterr().err


# ------------------------------------------------------------------------- golden / file adapter
def test_export_checksums_and_layout(golden):
    manifest = json.loads((golden / "manifest.json").read_text())
    assert manifest["format"] == "refimpl-operators/1"
    names = {m["name"] for m in manifest["meshes"]}
    assert names == set(SMALL)
    disk = next(m for m in manifest["meshes"] if m["name"] == "flat-disk-4")
    # one file per canonical operator name; integers are manifest values (flat disk: χ = 1)
    assert disk["operators"]["cotan_laplacian"]["file"] == "flat-disk-4/cotan_laplacian.mtx"
    assert disk["operators"]["mass_matrix[galerkin]"]["file"].endswith("mass_matrix-galerkin.mtx")
    assert disk["operators"]["euler_characteristic"] == {"value": 1}
    assert disk["operators"]["n_boundary_loops"] == {"value": 1}
    sums = (golden / "SHA256SUMS").read_text().split("\n")
    listed = [line.split("  ") for line in sums if line]
    assert len(listed) == sum(1 + 1 + sum("file" in e for e in m["operators"].values())
                              for m in manifest["meshes"])
    for digest, rel in listed:
        assert hashlib.sha256((golden / rel).read_bytes()).hexdigest() == digest
    # --studies adds the meshes the studies evaluate operators on: icosphere levels and the
    # torus(1, 0.4) sequence of face.torus_harmonic_rate (issue 14 §4)
    from verification.golden import study_cases

    studies = [c.name for c in study_cases(True)]
    assert {"icosphere-2", "icosphere-5", "torus-1-0.4-24x12", "torus-1-0.4-192x96"} <= set(
        studies)
    # V round-trips exactly (17 significant digits)
    case = family_case(family_by_name("flat-disk-4"))
    case.load()
    assert np.array_equal(sio.mmread(golden / "flat-disk-4/vertices.mtx"), case.V)


def test_unmodified_export_passes(golden):
    from verification.adapters import create

    impl = FileAdapter(golden)
    ref = create("refimpl")
    checks = select(["topology.*", "identity.*", "parity.*", "edge.d1_d0_zero",
                     "face.cr_averaging", "convergence.sphere_spectrum"])
    rs = run_suite(_cases(), [impl], checks, reference=ref, quick=True, progress=False)
    mine = [r for r in rs if r.implementation == impl.name]
    assert not [r for r in rs if r.status == FAIL], [r.key for r in rs if r.status == FAIL]
    parity = [r for r in mine if r.check.startswith("parity.") and r.status == PASS]
    assert len(parity) >= 2 * 5  # every exported parity operator on both meshes
    # the study's icospheres 3.. are not in the export: skipped as not provided, not passed
    study = [r for r in mine if r.check == "convergence.sphere_spectrum"]
    assert study and all(r.status == SKIPPED and "not provided" in r.message for r in study)


def _corrupt(golden, tmp_path, mutate, op="cotan_laplacian", keep_sha=False, **entry):
    import shutil

    d = tmp_path / "g"
    shutil.copytree(golden, d)
    man = json.loads((d / "manifest.json").read_text())
    m = next(m for m in man["meshes"] if m["name"] == "flat-disk-4")
    e = m["operators"][op]
    path = d / e["file"]
    new = mutate(sio.mmread(path), path)
    if new is not None:
        path.unlink()
        if str(new[0]).endswith(".npz"):
            e["file"] = e["file"][:-4] + ".npz"
            np.savez(d / e["file"], **new[1])
        else:
            sio.mmwrite(path, new[1])
    if not keep_sha:
        e.pop("sha256", None)
    e.update(entry)
    (d / "manifest.json").write_text(json.dumps(man))
    case = family_case(family_by_name("flat-disk-4"))
    case.load()
    return FileAdapter(d), case


def test_file_adapter_validation_errors_say_what_and_where(golden, tmp_path):
    def bump(A, path):
        A = sp.lil_matrix(A)
        A[0, A.shape[1] - 1] = 1.0  # vertex 0 (centre) and the last (rim) share no edge
        return ".mtx", sp.csr_matrix(A)

    impl, case = _corrupt(golden, tmp_path / "a", bump)
    with pytest.raises(FileAdapterError, match=r"outside the sparsity pattern.*first at \(0, "):
        impl.evaluate("cotan_laplacian", case.V, case.F)

    def nan(A, path):
        A = sp.csr_matrix(A)
        A.data[3] = np.nan
        return ".mtx", A

    impl, case = _corrupt(golden, tmp_path / "b", nan)
    with pytest.raises(FileAdapterError, match="non-finite"):
        impl.evaluate("cotan_laplacian", case.V, case.F)

    def shrink(A, path):
        return ".mtx", sp.csr_matrix(A)[:-1, :-1]

    impl, case = _corrupt(golden, tmp_path / "c", shrink)
    with pytest.raises(FileAdapterError, match="shape"):
        impl.evaluate("cotan_laplacian", case.V, case.F)

    def touch(A, path):  # same values, different bytes: checksum must fail
        path.write_text(path.read_text() + "\n")

    impl, case = _corrupt(golden, tmp_path / "d", touch, keep_sha=True)
    with pytest.raises(FileAdapterError, match="sha256"):
        impl.evaluate("cotan_laplacian", case.V, case.F)

    def pickled(A, path):
        return ".npz", {"array": np.array([{"evil": 1}], dtype=object)}

    impl, case = _corrupt(golden, tmp_path / "e", pickled, op="angle_defect")
    with pytest.raises(FileAdapterError, match="without pickle"):
        impl.evaluate("angle_defect", case.V, case.F)


def test_file_adapter_conventions_and_npz(golden, tmp_path):
    from verification.adapters import create

    ref = create("refimpl")

    def negate_npz(A, path):  # libigl sign convention, stored as a CSR .npz
        B = -sp.csr_matrix(A)
        return ".npz", {"data": B.data, "indices": B.indices, "indptr": B.indptr,
                        "shape": np.array(B.shape), "format": np.array(b"csr")}

    impl, case = _corrupt(golden, tmp_path / "a", negate_npz, sign="negative")
    L, Lref = impl.evaluate("cotan_laplacian", case.V, case.F), ref.evaluate(
        "cotan_laplacian", case.V, case.F)
    assert abs(L - Lref).max() == 0.0

    def blocks(A, path):  # igl.grad layout: row c nF + f
        A = sp.csr_matrix(A)
        nF = A.shape[0] // 3
        rows = np.arange(3 * nF)
        perm = (rows % nF) * 3 + rows // nF
        return ".mtx", A[perm]

    impl, case = _corrupt(golden, tmp_path / "b", blocks, op="face_gradient", layout="blocks")
    G = impl.evaluate("face_gradient", case.V, case.F)
    assert abs(G - ref.evaluate("face_gradient", case.V, case.F)).max() == 0.0


# ------------------------------------------------------------------------- closed forms
def test_closed_forms_on_hand_computed_triangles():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    F = np.array([[0, 1, 2]])
    np.testing.assert_allclose(lumped_mass(V, F, "barycentric")[0], [1 / 6] * 3, rtol=1e-15)
    # right angle at 0: (1·cot45 + 1·cot45)/8 = 1/4; 45° corners: 1·cot45/8 + 2·cot90/8 = 1/8
    np.testing.assert_allclose(lumped_mass(V, F, "voronoi")[0], [1 / 4, 1 / 8, 1 / 8],
                               atol=1e-16)
    np.testing.assert_allclose(lumped_mass(V, F, "mixed")[0], [1 / 4, 1 / 8, 1 / 8], atol=1e-16)
    # canonical edges (0,1), (0,2), (1,2): opposite angles 45°, 45°, 90° -> cot/2 = ½, ½, 0
    np.testing.assert_allclose(star1(V, F, "circumcentric")[0], [0.5, 0.5, 0.0], atol=1e-16)
    # barycentric ⋆1 = 2 (|t|/3)/|e|² = (1/3)/|e|²: 1/3, 1/3, 1/6
    np.testing.assert_allclose(star1(V, F, "barycentric")[0], [1 / 3, 1 / 3, 1 / 6], rtol=1e-15)
    Vo = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 0.1, 0]])  # obtuse at vertex 2, area 0.05
    np.testing.assert_allclose(lumped_mass(Vo, F, "mixed")[0], [0.0125, 0.0125, 0.025],
                               rtol=1e-14)
    # signed circumcentric: corner 0: (1·cot θ2 + |e02|² cot θ1)/8 with cot θ1 = 5,
    # cot θ2 = (0.25 − 0.01 ... ) computed by hand: u=(−.5,−.1), w=(.5,−.1) -> cot = −0.24/0.1
    c2 = (-0.25 + 0.01) / 0.1
    e02 = 0.25 + 0.01
    np.testing.assert_allclose(lumped_mass(Vo, F, "voronoi")[0][0], (c2 + e02 * 5) / 8,
                               rtol=1e-14)


# ------------------------------------------------------------------------- --workers
def test_workers_give_identical_ordered_results():
    from functools import partial

    from verification.adapters import create
    from verification.adapters.spec import create_from_spec

    checks = select(["topology.*", "identity.gauss_bonnet", "parity.cotan_laplacian",
                     "convergence.hodge_spectrum"])
    impls = [create("refimpl"), create("libigl")]
    facs = [partial(create_from_spec, "refimpl"), partial(create_from_spec, "libigl")]
    kw = dict(reference=impls[0], quick=True, progress=False)
    a = run_suite(_cases(), impls, checks, **kw)
    b = run_suite(_cases(), impls, checks, workers=2, factories=facs, **kw)
    sig = lambda rs: [(r.key, r.mesh, r.implementation, r.status, r.measured) for r in rs]  # noqa
    assert sig(a) == sig(b)
    assert any(r.check == "convergence.hodge_spectrum" for r in b)


# ------------------------------------------------------------------------- self-test
def test_selftest_flags_seeded_defects_with_the_right_checks():
    from verification.selftest import DEFECTS, DEFECTS_BY_NAME, run_selftest

    assert len(DEFECTS) >= 20
    expect = {  # defect -> a theory check that must flag it (why: see the check docstrings)
        "voronoi-mass-is-barycentric": "identity.lumped_mass_closed_form[kind=voronoi]",
        "mixed-mass-no-obtuse-rule": "identity.lumped_mass_closed_form[kind=mixed]",
        "star0-barycentric": "edge.star_closed_form[star=dec_star0[circumcentric]]",
        "d0-wrong-edge-orientation": "edge.d1_d0_zero",
        "d1-face-edge-off-by-one": "edge.d1_d0_zero",
        "boundary-vertex-as-interior": "identity.gauss_bonnet",
        "genus-ignores-boundary": "topology.genus",
        "laplacian-sign-flipped": "identity.embedding_dirichlet_energy",
        "gradient-frame-rotated-90": "face.mixed_curl_free",
        "cr-gradient-face-edge-off-by-one": "face.cr_laplacian_galerkin",
    }
    checks = select(["topology.*", "identity.*", "parity.cotan_laplacian", "edge.d1_d0_zero",
                     "edge.star_closed_form", "face.mixed_curl_free",
                     "face.cr_laplacian_galerkin"])
    # annulus-4: two boundary loops (χ = 0, so (2 − χ)/2 = 1 ≠ genus 0); the Delaunay sphere
    # has obtuse triangles (Meyer's rule matters there)
    cases = _cases(("annulus-4", "delaunay-sphere-200"))
    p = run_selftest(tuple(DEFECTS_BY_NAME[n] for n in expect), checks=checks, cases=cases)
    rows = {d["name"]: d for d in p["defects"]}
    for name, check in expect.items():
        assert rows[name]["flagged"], name
        assert check in rows[name]["flagged_by_theory"], (name, rows[name]["flagged_by"])
    assert "parity.cotan_laplacian" in rows["laplacian-sign-flipped"]["flagged_by_parity"]
    # a defect never flags a check whose operator it does not touch
    assert not any(k.startswith("topology.") for k in rows["star0-barycentric"]["flagged_by"])


def test_selftest_skips_only_checks_that_cannot_flag_a_defect():
    """The self-test runs a (check, variant) for a defect only if it uses one of the defect's
    operators: the verdicts are those of the run with every check."""
    from verification.selftest import (DEFECTS_BY_NAME, DefectAdapter, defect_filter,
                                       payload_from_results)

    defects = tuple(DEFECTS_BY_NAME[n] for n in ("genus-ignores-boundary", "star1-missing-half",
                                                  "boundary-vertex-as-interior"))
    checks = select(["topology.*", "identity.*", "edge.*", "parity.cotan_laplacian"])
    checks = [c for c in checks if c.scope == "mesh"]
    cases = _cases(("annulus-4", "icosphere-1"))
    ref = create_from_spec("refimpl")
    impls = [ref] + [DefectAdapter(d) for d in defects]
    keep = defect_filter(defects)
    full = run_suite(cases, impls, checks, reference=ref, quick=True, progress=False)
    cut = run_suite(cases, impls, checks, reference=ref, quick=True, progress=False,
                    mesh_filter=keep)
    kw = dict(quick=True, workers=1, seconds=0.0, meshes=[c.name for c in cases], n_checks=len(checks))
    pa, pb = payload_from_results(full, defects, **kw), payload_from_results(cut, defects, **kw)
    assert [d["flagged_by"] for d in pa["defects"]] == [d["flagged_by"] for d in pb["defects"]]
    assert all(d["flagged"] for d in pb["defects"])
    sig = lambda rs, impl: [(r.key, r.mesh, r.status) for r in rs if r.implementation == impl]  # noqa: E731
    assert sig(full, "refimpl") == sig(cut, "refimpl")          # clean refimpl runs everything
    for d in defects:                                           # a defect: a strict subset
        name = f"defect:{d.name}"
        assert set(sig(cut, name)) < set(sig(full, name)), name


def test_one_run_serves_the_report_and_the_selftest(tmp_path, capsys):
    """`--selftest`: the defects run beside the implementations under test; the self-test
    payload equals that of `selftest`, and the report's results hold no defect."""
    from verification.selftest import DEFECTS, run_selftest

    pats = ["topology.*", "identity.gauss_bonnet", "edge.d1_d0_zero"]
    argv = ["--family", "annulus-4", "--impl", "refimpl", "--impl", "libigl", "--no-progress",
            "--unit-timeout", "0", "--selftest", "--selftest-json", str(tmp_path / "st.json"),
            "--json", str(tmp_path / "v.json"), "--report", str(tmp_path)]
    argv += [a for p in pats for a in ("--check", p)]
    assert cli.main(argv) == 0
    st = json.loads((tmp_path / "st.json").read_text())
    ref = run_selftest(DEFECTS, checks=select(pats), cases=_cases(("annulus-4",)))
    assert [d["flagged_by"] for d in st["defects"]] == [d["flagged_by"] for d in ref["defects"]]
    assert any(d["flagged"] for d in st["defects"])
    v = json.loads((tmp_path / "v.json").read_text())
    assert {r["implementation"] for r in v["results"]} <= {"suite", "refimpl", "libigl"}
    report = (tmp_path / "report.md").read_text()
    assert "## Self-test: seeded defects" in report
    out = capsys.readouterr().out
    assert f"of {len(DEFECTS)} seeded defects flagged" in out
    # usage errors, before anything runs
    assert cli.main(["--family", "annulus-4", "--selftest-json", str(tmp_path / "x.json")]) == 2
    assert cli.main(["--family", "annulus-4", "--impl", "libigl", "--selftest"]) == 2
    assert "add --impl refimpl" in capsys.readouterr().err


def test_selftest_cli_lists_defects(capsys):
    assert cli.main(["selftest", "--list"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) >= 20
    assert cli.main(["selftest", "--defect", "no-such-defect"]) == 2


# ------------------------------------------------------------------------- report evidence
def test_report_fits_residuals_plots_and_side_by_side(tmp_path):
    from verification.report import (convergence_evidence, fit_with_residual, side_by_side,
                                      write_markdown, write_plots)

    h = np.array([0.4, 0.2, 0.1, 0.05])
    fit = fit_with_residual(h, 3.0 * h**2)
    assert abs(fit["rate"] - 2.0) < 1e-12 and fit["rms_log_residual"] < 1e-12
    noisy = 3.0 * h**2 * np.array([1.0, 1.1, 1.0, 1.1])
    # residuals of a 4-point fit of alternating ±log(1.1)/2 about the line: RMS > 0
    assert fit_with_residual(h, noisy)["rms_log_residual"] > 0.01

    def res(impl, status, check="convergence.x", mesh="icosphere-1..4", **details):
        return {"check": check, "key": check, "title": "", "mesh": mesh,
                "implementation": impl, "status": status, "equation": "e", "measured": 2.0,
                "expected": 2.0, "tolerance": 0.15, "comparison": "abs", "message": "",
                "seconds": 0.0, "params": {}, "details": details}

    payload = {"schema": "refimpl-verification/1", "refimpl_version": "0", "passed": False,
               "verification_version": "0", "created": "now", "command": ["x"],
               "environment": {"python": "3", "numpy": "", "scipy": "", "libigl": ""},
               "summary": {"a": {"pass": 2, "fail": 0, "skipped": 0},
                           "b": {"pass": 0, "fail": 1, "skipped": 1}},
               "results": [res("a", "pass", h=list(h), error=list(3 * h**2)),
                           res("a", "pass", check="identity.y", mesh="m"),
                           res("b", "fail", check="identity.y", mesh="m"),
                           res("b", "skipped", h=list(h), error=list(3 * h**2))]}
    table = "\n".join(side_by_side(payload))
    assert "| `identity.y` | 1/0/0 | **0/1/0** |" in table
    ev = "\n".join(convergence_evidence(payload))
    assert "| `convergence.x` | a | icosphere-1..4 | 4 | 2 |" in ev
    plots, note = write_plots(payload, tmp_path)
    # one plot per study, the implementations overlaid (issue 14 §5)
    assert note is None and {p.name for p in plots} == {"study_convergence.x.png"}
    assert all(p.stat().st_size > 1000 for p in plots)
    md = write_markdown(payload, tmp_path, plots).read_text()
    assert "## Side by side" in md and "![study_convergence.x]" in md


def test_toml_manifest_one_based_faces_and_integer_values(tmp_path):
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    K = np.array([np.pi / 2, 3 * np.pi / 4, 3 * np.pi / 4])  # π − θ at the three corners
    sio.mmwrite(tmp_path / "V.mtx", V)
    sio.mmwrite(tmp_path / "F.mtx", np.array([[1, 2, 3]]))  # 1-based (Julia/Fortran)
    sio.mmwrite(tmp_path / "K.mtx", K.reshape(3, 1))
    (tmp_path / "manifest.toml").write_text(
        'format = "refimpl-operators/1"\nimplementation = "hand"\n\n[[meshes]]\nname = "tri"\n'
        'vertices = "V.mtx"\nfaces = { file = "F.mtx", index_base = 1 }\n\n'
        '[meshes.operators]\nangle_defect = { file = "K.mtx" }\ngenus = { value = 0 }\n')
    impl = FileAdapter(tmp_path)
    assert impl.name == "file:hand"
    F0 = np.array([[0, 1, 2]])
    np.testing.assert_array_equal(impl.evaluate("angle_defect", V, F0), K)
    assert impl.evaluate("genus", V, F0) == 0
    assert not impl.supports("cotan_laplacian")
    from verification.errors import UnsupportedOperator

    with pytest.raises(UnsupportedOperator, match="no mesh"):
        impl.evaluate("genus", V, np.array([[0, 2, 1]]))
    (tmp_path / "manifest.toml").write_text(
        (tmp_path / "manifest.toml").read_text().replace("genus = { value = 0 }",
                                                         "genus = { value = 0.5 }"))
    with pytest.raises(FileAdapterError, match="integer 'value'"):
        FileAdapter(tmp_path)

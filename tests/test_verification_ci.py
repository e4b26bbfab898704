"""The suite as a CI gate for other libraries (issue 14): no vacuous pass, validated
``provides``, --require and the coverage floor."""

import json
import sys
import textwrap

import pytest

from verification import cli


@pytest.fixture()
def adapter_module(tmp_path, monkeypatch):
    """A third-party adapter module ``ciadapters`` importable as ``ciadapters:FACTORY``."""
    (tmp_path / "ciadapters.py").write_text(textwrap.dedent('''
        import numpy as np
        from verification.adapters.base import Implementation
        from verification.adapters.refimpl_adapter import RefimplAdapter
        from verification.errors import UnsupportedOperator


        class Nothing(Implementation):
            """Claims a Laplacian but has it for no mesh: every result is skipped."""
            name = "nothing"
            provides = frozenset({"cotan_laplacian"})

            def cotan_laplacian(self, V, F):
                raise UnsupportedOperator(self.name, "cotan_laplacian", "no such mesh here")


        class Typo(Implementation):
            name = "typo"
            provides = frozenset({"cotan_laplacain"})


        class Hang(Implementation):
            """A Laplacian that never returns (a pure numpy loop no thread can interrupt);
            correct angle defects."""
            name = "hang"
            provides = frozenset({"cotan_laplacian", "angle_defect"})

            def __init__(self):
                self._r = RefimplAdapter()

            def cotan_laplacian(self, V, F):
                x = np.ones(3)
                while True:
                    x = np.sqrt(x)

            def angle_defect(self, V, F):
                return self._r.angle_defect(V, F)


        class Float32(Implementation):
            """refimpl's scalar operators computed, then stored, in float32 (as a GPU or
            single-precision library would return them)."""
            name = "float32"
            provides = frozenset({"cotan_laplacian", "angle_defect", "mass_matrix[galerkin]",
                                  "mass_matrix[barycentric]", "mass_matrix[mixed]"})

            def __init__(self):
                self._r = RefimplAdapter()

            def cotan_laplacian(self, V, F):
                return self._r.cotan_laplacian(V, F).astype(np.float32)

            def mass_matrix(self, V, F, kind):
                return self._r.mass_matrix(V, F, kind).astype(np.float32)

            def angle_defect(self, V, F):
                return self._r.angle_defect(V, F).astype(np.float32)


        class HalfLaplacian(RefimplAdapter):
            """refimpl with the cotan Laplacian's factor 1/2 missing (a symmetric,
            constant-preserving defect: L·1 = 0 and L = Lᵀ still hold)."""
            name = "half-laplacian"
            version = "0.0.1-test"

            def __init__(self):
                super().__init__()
                self.provides = frozenset({"cotan_laplacian", "angle_defect"})

            def cotan_laplacian(self, V, F):
                return 2.0 * super().cotan_laplacian(V, F)


        class AnglesOnly(Implementation):
            """Correct angle defects (refimpl's), nothing else."""
            name = "angles-only"
            provides = frozenset({"angle_defect"})

            def __init__(self):
                self._r = RefimplAdapter()

            def angle_defect(self, V, F):
                return self._r.angle_defect(V, F)
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("ciadapters", None)
    return tmp_path


def _run(tmp_path, *args):
    out = tmp_path / "r.json"
    code = cli.main([*args, "--json", str(out), "--no-progress"])
    return code, json.loads(out.read_text())


def _coverage(payload, impl):
    return {r["params"]["what"]: r for r in payload["results"]
            if r["check"] == "coverage" and r["implementation"] == impl}


def test_an_implementation_with_nothing_verified_fails(adapter_module, tmp_path):
    code, d = _run(tmp_path, "--impl", "ciadapters:Nothing", "--family", "icosphere-1",
                   "--check", "identity.*", "--check", "parity.cotan_laplacian")
    rs = [r for r in d["results"] if r["implementation"] == "nothing"
          and r["check"] != "coverage"]
    assert rs and all(r["status"] == "skipped" for r in rs)
    assert code == 1
    cov = _coverage(d, "nothing")["any"]
    assert cov["status"] == "fail" and cov["measured"] == 0
    assert "nothing verified" in cov["message"]


def test_misspelled_provides_is_a_usage_error_naming_the_nearest(adapter_module, capsys):
    assert cli.main(["--impl", "ciadapters:Typo", "--family", "icosphere-1",
                     "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "'cotan_laplacain'" in err and "did you mean 'cotan_laplacian'" in err


def test_require_and_coverage_floor(adapter_module, tmp_path, capsys):
    args = ("--impl", "ciadapters:AnglesOnly", "--family", "icosphere-1",
            "--check", "identity.*")
    code, d = _run(tmp_path, *args, "--require", "angle_defect")
    assert code == 0 and _coverage(d, "angles-only")["angle_defect"]["status"] == "pass"
    code, d = _run(tmp_path, *args, "--require", "angle_defect", "cotan_laplacian")
    cov = _coverage(d, "angles-only")
    assert code == 1 and cov["cotan_laplacian"]["status"] == "fail"
    assert "angles-only does not provide cotan_laplacian" in cov["cotan_laplacian"]["message"]
    # the floor counts the provided operators with a passing check: 1/1 here
    code, d = _run(tmp_path, *args, "--min-coverage", "1")
    assert code == 0 and _coverage(d, "angles-only")["floor"]["measured"] == 1.0
    # refimpl provides ~50 operators; the identity checks exercise a few of them only
    code, d = _run(tmp_path, "--impl", "refimpl", "--family", "icosphere-1", "--check",
                   "identity.*", "--min-coverage", "0.9")
    floor = _coverage(d, "refimpl")["floor"]
    assert code == 1 and floor["status"] == "fail" and floor["measured"] < 0.5
    assert "unverified: " in floor["message"]
    capsys.readouterr()
    assert cli.main([*args, "--require", "angle_defekt", "--no-progress"]) == 2
    assert "did you mean 'angle_defect'" in capsys.readouterr().err


def test_a_hanging_operator_costs_its_time_limit_and_results_are_streamed(adapter_module,
                                                                         tmp_path):
    stream = tmp_path / "live.jsonl"
    code, d = _run(tmp_path, "--impl", "ciadapters:Hang", "--family", "icosphere-1",
                   "--check", "identity.*", "--unit-timeout", "3", "--stream", str(stream))
    assert code == 1
    rs = {r["key"]: r for r in d["results"] if r["implementation"] == "hang"}
    lap = [r for k, r in rs.items() if k.startswith("identity.laplacian")]
    assert lap and all(r["status"] == "fail" and r["message"] == "no result within 3 s"
                       for r in lap)
    # the run moved on: the checks after the hung one ran, in the same order as ever
    assert rs["identity.gauss_bonnet"]["status"] == "pass"
    lines = [json.loads(x) for x in stream.read_text().splitlines()]
    assert {(r["key"], r["status"]) for r in lines if r["implementation"] == "hang"} == {
        (k, r["status"]) for k, r in rs.items()}
    assert [r["key"] for r in d["results"] if r["implementation"] == "hang"] == [
        r["key"] for r in lines if r["implementation"] == "hang"]


def test_a_float32_implementation_passes_its_profile_and_fails_float64(adapter_module,
                                                                      tmp_path):
    args = ("--impl", "ciadapters:Float32", "--family", "icosphere-2", "--check",
            "identity.*", "--check", "parity.*", "--unit-timeout", "0")
    code, d = _run(tmp_path, *args, "--precision", "float32")
    rs = [r for r in d["results"] if r["implementation"] == "float32"]
    ran = [r for r in rs if r["status"] != "skipped"]
    assert code == 0 and len([r for r in ran if r["check"] != "coverage"]) >= 10
    assert all(r["status"] == "pass" for r in ran)
    par = [r for r in ran if r["check"].startswith("parity.")]
    # float32 rounding is seen (far above float64's 1e-12) and within the float32 profile
    assert par and max(r["measured"] for r in par) > 1e-9
    assert all(r["tolerance"] == pytest.approx(1e-12 * 2.0**29) for r in par)
    assert d["options"]["precision"] == "float32"
    code, d = _run(tmp_path, *args)
    failed = {r["check"] for r in d["results"]
              if r["implementation"] == "float32" and r["status"] == "fail"}
    assert code == 1 and {"parity.cotan_laplacian", "identity.laplacian_symmetry"} <= failed
    # an explicit parity tolerance
    code, d = _run(tmp_path, *args, "--precision", "float32", "--parity-tol", "1e-12")
    assert code == 1 and all(r["status"] == "fail" for r in d["results"]
                             if r["check"].startswith("parity.") and r["status"] != "skipped")


# Skips a file implementation cannot avoid: the intrinsic flat torus (no positions) and the
# indices of a field the suite makes up at run time (face_field_indices needs the field).
UNAVOIDABLE = ("takes vertex positions only", "face_field_indices")


def test_golden_export_round_trips_with_no_failure_and_no_unexpected_skip(tmp_path):
    from verification import golden

    out = tmp_path / "golden"
    assert golden.main([str(out), "--family", "icosphere-2", "--family", "annulus-4",
                        "--studies", "--quick"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    names = [m["name"] for m in manifest["meshes"]]
    assert "torus-1-0.4-24x12" in names and "icosphere-5" in names
    assert not any("errors" in m for m in manifest["meshes"]), [
        m["errors"] for m in manifest["meshes"] if "errors" in m]
    code, d = _run(tmp_path, "--impl", str(out), "--family", "icosphere-2", "--family",
                   "annulus-4", "--quick", "--unit-timeout", "0")
    rs = [r for r in d["results"] if r["implementation"] == "file:refimpl-golden"]
    failed = [(r["key"], r["mesh"], r["message"]) for r in rs if r["status"] == "fail"]
    assert code == 0 and not failed, failed
    unexpected = [(r["key"], r["mesh"], r["message"]) for r in rs if r["status"] == "skipped"
                  and r["details"]["skip_reason"] == "not_provided"
                  and not any(u in r["message"] for u in UNAVOIDABLE)]
    assert not unexpected, unexpected
    ran = {r["check"] for r in rs if r["status"] == "pass"}
    assert {"face.torus_harmonic_rate", "parity.dec", "vertex.poincare_hopf", "vertex.designed_singularities",
            "convergence.sphere_spectrum"} <= ran
    assert d["results"] and {r["details"].get("skip_reason") for r in d["results"]
                             if r["status"] == "skipped"} <= {
        "not_provided", "no_intrinsic_entry_point", "no_reference", "not_applicable"}


def test_geometry_only_export_is_small_checksummed_and_one_archive(tmp_path):
    import hashlib
    import tarfile

    from verification import golden

    out = tmp_path / "geo"
    assert golden.main([str(out), "--geometry-only", "--family", "icosphere-1",
                        "--family", "torus-24x8"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert [m["operators"] for m in manifest["meshes"]] == [{}, {}]
    for line in (out / "SHA256SUMS").read_text().splitlines():
        h, rel = line.split("  ")
        assert hashlib.sha256((out / rel).read_bytes()).hexdigest() == h
    with tarfile.open(out / "geometry.tar.gz") as tar:
        assert {"manifest.json", "SHA256SUMS", "icosphere-1/faces.mtx",
                "torus-24x8/vertices.mtx"} <= set(tar.getnames())
    # every sweep and study mesh, each once
    cases = golden.geometry_cases()
    want = {c.name for q in (True, False) for c in golden.study_cases(q)}
    assert want <= {c.name for c in cases} and len(cases) == len({c.name for c in cases})


def test_protocol_page_is_generated_from_the_registry():
    import subprocess
    from pathlib import Path

    from verification.adapters import registry

    root = Path(__file__).resolve().parent.parent
    proc = subprocess.run([sys.executable, str(root / "tools" / "protocol_page.py"), "--check"],
                          capture_output=True, text=True, cwd=root)
    assert proc.returncode == 0, proc.stderr
    page = (root / "docs" / "protocol.md").read_text(encoding="utf-8")
    for name in registry.REGISTRY:
        assert f"| `{name}` |" in page


def test_report_groups_failures_by_operator_and_junit_validates(adapter_module, tmp_path):
    import xml.etree.ElementTree as ET

    rep, junit = tmp_path / "rep", tmp_path / "junit.xml"
    code, d = _run(tmp_path, "--impl", "ciadapters:HalfLaplacian", "--family", "icosphere-2",
                   "--family", "annulus-4", "--check", "identity.*", "--check", "parity.*",
                   "--report", str(rep), "--junit", str(junit), "--unit-timeout", "0")
    assert code == 1
    assert d["implementations"]["half-laplacian"]["version"] == "0.0.1-test"
    md = (rep / "report.md").read_text()
    assert "## Failures by operator" in md and "### `cotan_laplacian` — half-laplacian" in md
    section = md.split("### `cotan_laplacian` — half-laplacian")[1].split("###")[0]
    # the parity failure names its worst entry as mesh elements and gives units
    assert "**fails** `parity.cotan_laplacian`" in section and "worst at vertex " in section
    assert "relative difference" in section
    # ... and the checks that still pass on the same operator narrow the bug down
    assert "passes on the same operator:" in section
    assert "`identity.laplacian_constant_kernel`" in section.split("passes on the same")[1]
    # the all-results table lives in a linked file; every file the report names is a
    # relative link that resolves (results.md, the JUnit XML, plots)
    assert "[results.md](results.md)" in md and "| status | check |" not in md
    assert "| status | check |" in (rep / "results.md").read_text()
    import re
    from urllib.parse import unquote

    targets = re.findall(r"\]\((?!https?:)([^)#]+)\)", md)
    assert "../junit.xml" in targets
    assert targets and all((rep / unquote(t)).is_file() for t in targets), targets
    root = ET.parse(junit).getroot()
    assert root.tag == "testsuites"
    n = 0
    for suite in root:
        assert suite.tag == "testsuite"
        assert {"name", "tests", "failures", "errors", "skipped", "time"} <= suite.attrib.keys()
        cases = suite.findall("testcase")
        assert int(suite.get("tests")) == len(cases)
        assert int(suite.get("failures")) == sum(c.find("failure") is not None for c in cases)
        assert int(suite.get("skipped")) == sum(c.find("skipped") is not None for c in cases)
        for c in cases:
            assert {"name", "classname", "time"} <= c.attrib.keys()
            float(c.get("time"))
            f = c.find("failure")
            assert f is None or f.get("message")
        n += len(cases)
    assert int(root.get("tests")) == n == len(d["results"])
    assert int(root.get("failures")) == sum(r["status"] == "fail" for r in d["results"])


def _mesh_verdicts(cases, table: bool):
    from verification import corpus
    from verification.adapters import create
    from verification.checks import DEFAULT_CHECKS
    from verification.runner import run_suite

    ref = create("refimpl")
    saved = corpus.USE_CORPUS_TABLE[0]
    corpus.USE_CORPUS_TABLE[0] = table
    try:
        rs = run_suite(cases, [ref], [c for c in DEFAULT_CHECKS if c.scope == "mesh"],
                       reference=ref, quick=True, progress=False)
    finally:
        corpus.USE_CORPUS_TABLE[0] = saved
    return {(r.key, r.mesh, r.implementation): r.status for r in rs}


def test_applicability_comes_from_the_mesh_not_the_corpus_table():
    from verification.corpus import default_cases

    cases = default_cases(True)
    assert any(c.expected is not None and c.source == "shared" for c in cases) or pytest.skip(
        "shared meshes missing")
    with_table = _mesh_verdicts(cases, True)
    without = _mesh_verdicts(default_cases(True), False)
    assert with_table == without
    assert sum(s == "pass" for s in without.values()) > 100


def test_a_users_open_mesh_gets_no_false_failure(tmp_path):
    from refimpl.families import annulus

    from verification.corpus import file_case

    m = annulus(0.5, 1.0, 6)
    path = tmp_path / "my_scan.obj"  # a name the corpus table does not know
    path.write_text("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in m.V)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in m.F))
    case = file_case(path)
    assert case.expected is None
    verdicts = _mesh_verdicts([case], True)
    assert not [k for k, s in verdicts.items() if s == "fail"]
    assert verdicts[("face.mixed_curl_free", "my_scan.obj", "refimpl")] == "skipped"
    assert verdicts[("topology.boundary_loops", "my_scan.obj", "refimpl")] == "pass"


def test_exact_arithmetic_check_counts_digits_lost_on_a_needle_triangle():
    import numpy as np

    from verification.adapters import create
    from verification.adapters.base import Implementation
    from verification.checks import DEFAULT_CHECKS
    from verification.checks.base import Context
    from verification.checks.exact import ExactCotanLaplacian
    from verification.corpus import MeshCase

    class Acos(Implementation):
        """Cotangents through arccos then 1/tan: fine on good triangles, not on needles."""
        name = "acos"
        provides = frozenset({"cotan_laplacian"})

        def cotan_laplacian(self, V, F):
            P, w = V[F], []
            for c in range(3):  # the three corners, vectorized over faces
                a, b = P[:, (c + 1) % 3] - P[:, c], P[:, (c + 2) % 3] - P[:, c]
                cs = np.einsum("fi,fi->f", a, b) / (np.linalg.norm(a, axis=1)
                                                    * np.linalg.norm(b, axis=1))
                w.append(0.5 / np.tan(np.arccos(cs)))
            return _laplacian_from_corner_weights(F, len(V), w)

    # a square fan whose centre sits 1e-6 above the bottom edge: a 179.9998° corner
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 1e-6, 0]], float)
    V[:, 2] = 0.1 * V[:, 0] * V[:, 1]
    F = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    case = MeshCase("needle", "family", None, "", lambda: (V, F))
    assert case.load()
    out = {}
    for impl in (create("refimpl"), Acos()):
        ctx = Context(None, False)
        ctx.begin_case(case)
        out[impl.name] = ExactCotanLaplacian().run(ctx, case, impl, {})
    assert out["refimpl"].status == "pass" and out["refimpl"].details["digits_lost"] < 2
    assert out["acos"].status == "fail" and out["acos"].details["digits_lost"] > 8
    # the worst entry is an edge of the needle face (0, 1, 4)
    assert set(out["acos"].details["worst"]["elements"]) <= {"vertex 0", "vertex 1", "vertex 4"}
    assert "exact.cotan_laplacian" not in {c.id for c in DEFAULT_CHECKS}  # opt-in


def _laplacian_from_corner_weights(F, n, w):
    """The PSD cotan Laplacian assembled from ``w[c]`` = ½ cot of corner c of each face (the
    weight of the edge opposite it): the triplet assembly of Eq. 11 that the third-party
    implementations below share; they differ only in how they compute the cotangents."""
    import numpy as np
    import scipy.sparse as sp

    I, J, W = [], [], []
    for c in range(3):  # the three corners, vectorized over faces
        i, j = F[:, (c + 1) % 3], F[:, (c + 2) % 3]
        I += [i, j, i, j]
        J += [j, i, i, j]
        W += [-w[c], -w[c], w[c], w[c]]
    return sp.csr_matrix((np.concatenate(W), (np.concatenate(I), np.concatenate(J))),
                         shape=(n, n))


def _needle(h):
    """A square fan whose centre sits ``h`` above the bottom edge (slightly curved): face 0 =
    (0, 1, 4) is a needle with a corner of 180° − 2 atan(2h); the other three are
    well-shaped. Returns a loaded MeshCase."""
    import numpy as np

    from verification.corpus import MeshCase

    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, h, 0]], float)
    V[:, 2] = 0.1 * V[:, 0] * V[:, 1]
    F = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    case = MeshCase("needle", "family", None, "", lambda: (V, F))
    assert case.load()
    return case


def _parity(check, case, impl):
    from verification.adapters import create
    from verification.checks.base import Context

    ctx = Context(create("refimpl"), False)
    ctx.begin_case(case)
    return check.run(ctx, case, impl, {})


def _seeded(inner, operator, entries, rel):
    """An implementation giving ``inner``'s ``operator`` with the chosen entries multiplied by
    ``1 + rel`` (symmetrically): a seeded defect."""
    from verification.adapters.base import Implementation

    def method(self, V, F):
        A = getattr(inner, operator)(V, F).tolil()
        for i, j in entries:
            A[i, j] *= 1 + rel
            if i != j:
                A[j, i] *= 1 + rel
        return A.tocsr()

    return type("Seeded", (Implementation,), {"name": "seeded",
                                              "provides": frozenset({operator}),
                                              operator: method})()


def test_parity_tolerance_follows_the_conditioning_of_the_elements():
    """§8 of issue 14: libigl's cotmatrix (lengths, then Heron) on a 179.7° needle differs
    from refimpl by ~7e-12 — rounding, within the needle's bound 16 u κ — and passes; a 1e-9
    defect on a well-shaped element of the same mesh, or a needle entry off by more than its
    bound, still fails; on a well-shaped mesh nothing is relaxed."""
    import numpy as np

    from verification.adapters import create
    from verification.checks.face import CRLaplacianParity
    from verification.checks.parity import LaplacianParity, rounding_bounds
    from verification.corpus import family_case, icosphere_family

    pytest.importorskip("igl")
    igl = create("libigl")
    case = _needle(0.5 * np.tan(np.radians(0.15)))  # corner 179.7°
    for check, op, well in ((LaplacianParity(), "cotan_laplacian", (2, 3)),
                            (CRLaplacianParity(), "cr_laplacian", None)):
        r = _parity(check, case, igl)
        raw = max(r.details["rel_max"], r.details["rel_frobenius"])
        assert raw > 1e-12 and r.details["n_within_rounding_bound"] > 0  # fixed τ: a failure
        assert r.status == "pass", (op, r.measured, r.details)
        assert r.details["rounding_tol_max"] < 1e-9  # a bound, not a blank cheque
        if well is None:  # the CR edge index of the well-shaped edge (2, 3)
            from refimpl.topology import canonical_edges

            e = int(np.flatnonzero((canonical_edges(case.F) == [2, 3]).all(axis=1))[0])
            well = (e, e)
        seeded = _seeded(igl, op, [well], 1e-9)
        r = _parity(check, case, seeded)
        assert r.status == "fail" and r.measured > 1e-10, (op, r.measured)
        # the report locates the defect, not the needle's (larger, legitimate) rounding
        assert sorted(r.details["worst"]["index"]) == sorted(well)
    # a needle entry beyond its rounding bound fails
    beta, _ = rounding_bounds("cotan_laplacian", case.V, case.F, 2.0 ** -53, len(case.V))
    L = igl.cotan_laplacian(case.V, case.F)
    rel = 4 * beta[0, 1] / abs(L[0, 1])
    r = _parity(LaplacianParity(), case, _seeded(igl, "cotan_laplacian", [(0, 1)], rel))
    assert r.status == "fail"
    # well-shaped mesh: no entry relaxed, the loosest rounding tolerance far below 1e-12, and
    # the fixed-τ verdicts: a uniform relative error 5e-13 passes, 2e-12 fails
    ico = family_case(icosphere_family(3))
    assert ico.load()
    ref = create("refimpl")
    A = ref.cotan_laplacian(ico.V, ico.F).tocoo()
    every = list(zip(A.row.tolist(), A.col.tolist()))
    for rel, status in ((5e-13, "pass"), (2e-12, "fail")):
        r = _parity(LaplacianParity(), ico, _seeded(ref, "cotan_laplacian",
                                                     [p for p in every if p[0] <= p[1]], rel))
        assert r.status == status and r.details["n_within_rounding_bound"] == 0
        assert r.details["rounding_tol_max"] < 1e-13


def test_conditioned_parity_bound_holds_against_exact_arithmetic():
    """The per-entry bound 16 u κ_ij bounds the actual error of each cotan-Laplacian entry
    against 50-digit arithmetic (``exact.exact_entries``) on needles of 179.7° .. 179.9998°,
    for refimpl, libigl and a cotangent through lengths and naive Heron, and is within two
    orders of magnitude of libigl's actual error (not vacuous)."""
    import numpy as np

    from verification.adapters import create
    from verification.adapters.base import Implementation
    from verification.checks.exact import exact_entries, worst_faces
    from verification.checks.parity import rounding_bounds

    class Heron(Implementation):
        """Cotangents from edge lengths and the textbook Heron formula."""
        name = "heron"
        provides = frozenset({"cotan_laplacian"})

        def cotan_laplacian(self, V, F):
            P = V[F]
            l = np.stack([np.linalg.norm(P[:, (k + 2) % 3] - P[:, (k + 1) % 3], axis=1)
                          for k in range(3)], axis=1)
            s = l.sum(axis=1) / 2
            area = np.sqrt(s * (s - l[:, 0]) * (s - l[:, 1]) * (s - l[:, 2]))
            w = [(l[:, (c + 1) % 3] ** 2 + l[:, (c + 2) % 3] ** 2 - l[:, c] ** 2) / (8 * area)
                 for c in range(3)]  # the three corners, vectorized over faces
            return _laplacian_from_corner_weights(F, len(V), w)

    impls = [create("refimpl"), Heron()]
    try:
        impls.append(create("libigl"))
    except ImportError:
        pass
    worst_libigl = []
    for h in (1.3e-3, 1e-4, 1e-6):
        case = _needle(h)
        V, F = case.V, case.F
        beta, _ = rounding_bounds("cotan_laplacian", V, F, 2.0 ** -53, len(V))
        exact = exact_entries(V, F, worst_faces(V, F))
        assert len(exact) >= 5
        for impl in impls:
            L = impl.cotan_laplacian(V, F).tocsr()
            ratio = max(abs(L[i, j] - float(val)) / beta[i, j]
                        for (i, j), (val, _) in exact.items())
            assert ratio <= 1.0, (impl.name, h, ratio)
            if impl.name == "libigl":
                worst_libigl.append(ratio)
    assert not worst_libigl or min(worst_libigl) > 0.01

"""The generated kernels: byte-for-byte in sync with the chapters, and numerically
equal to the integrals the chapter derives."""

import importlib.util
import os
import runpy
import subprocess
import sys
import zlib
from pathlib import Path

import mpmath
import numpy as np
import pytest
import sympy as sp

from refimpl._generated import p1
from refimpl.codegen import emit

ROOT = Path(__file__).resolve().parents[1]


def _load_regen():
    spec = importlib.util.spec_from_file_location("regen", ROOT / "tools" / "regen.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def chapter00(monkeypatch_module):
    """The namespace of chapters/00_conventions.py run in codegen-only mode,
    without an output folder (so it writes nothing)."""
    monkeypatch_module.setenv(emit.CODEGEN_ONLY_ENV, "1")
    monkeypatch_module.delenv(emit.GENERATED_DIR_ENV, raising=False)
    return runpy.run_path(str(ROOT / "chapters" / "00_conventions.py"), run_name="chapter00")


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


def test_regen_check_passes():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "regen.py"), "--check"],
        cwd=ROOT, capture_output=True, text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_chapter_reports_checked_in_module_up_to_date(chapter00):
    assert chapter00["result"].written is False
    assert chapter00["result"].up_to_date is True


def _random_triangles(n, seed):
    rng = np.random.default_rng(seed)
    P = rng.normal(size=(n, 3, 3))
    # keep away from degenerate triangles, where no kernel can be compared to 1e-13
    a, b = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    dbl = np.linalg.norm(np.cross(a, b), axis=1)
    scale = np.maximum(np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)) ** 2
    return P[dbl > 0.05 * scale]


@pytest.mark.parametrize("name", ["p1_stiffness", "p1_mass", "p1_lumped_mass", "p1_hat_gradients",
                                  "circumcentric_areas", "mixed_voronoi_areas"])
def test_kernel_equals_derived_integral(chapter00, name):
    """Evaluate the chapter's integrals (through the first fundamental form, not
    the emitted edge-vector form) in 40-digit arithmetic and compare."""
    derived = chapter00["DERIVED"][name]
    if isinstance(derived, sp.NDimArray):
        derived = sp.Matrix(derived.tolist())
    P_sym = chapter00["P"]
    args = [P_sym[k, c] for k in range(3) for c in range(3)]
    f = sp.lambdify(args, derived, modules="mpmath")
    P = _random_triangles(60, seed=zlib.crc32(name.encode()))
    got = getattr(p1, name)(P)
    with mpmath.workdps(40):
        for t in range(len(P)):
            ref = np.array(f(*[mpmath.mpf(float(v)) for v in P[t].ravel()]).tolist(), dtype=float)
            ref = ref.reshape(got.shape[1:])
            scale = np.abs(ref).max()
            assert np.abs(got[t] - ref).max() <= 1e-13 * scale, (name, t)


def test_intrinsic_stiffness_equals_derived_integral(chapter00):
    """The kernel fed with squared lengths and areas (computed from P in float64) against
    the chapter's coordinate integral in 40-digit arithmetic."""
    derived = chapter00["DERIVED"]["p1_stiffness_from_lengths"]
    P_sym = chapter00["P"]
    f = sp.lambdify([P_sym[k, c] for k in range(3) for c in range(3)], derived, modules="mpmath")
    P = _random_triangles(60, seed=11)
    e = P[:, [2, 0, 1]] - P[:, [1, 2, 0]]
    L2 = np.einsum("tki,tki->tk", e, e)
    area = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
    got = p1.p1_stiffness_from_lengths(L2, area)
    with mpmath.workdps(40):
        for t in range(len(P)):
            ref = np.array(f(*[mpmath.mpf(float(v)) for v in P[t].ravel()]).tolist(), dtype=float)
            assert np.abs(got[t] - ref).max() <= 1e-13 * np.abs(ref).max(), t


def test_kernels_broadcast_over_batch_axes():
    P = _random_triangles(24, seed=3)
    flat = p1.p1_stiffness(P)
    assert flat.shape == (len(P), 3, 3)
    grid = p1.p1_stiffness(P.reshape(2, -1, 3, 3))
    np.testing.assert_array_equal(grid.reshape(flat.shape), flat)
    assert p1.p1_mass(P[0]).shape == (3, 3)
    assert p1.circumcentric_areas(np.zeros((0, 3, 3))).shape == (0, 3)
    with pytest.raises(ValueError, match="shape"):
        p1.p1_mass(np.zeros((4, 3, 2)))


def test_kernels_cross_block_boundaries():
    # more elements than one block, so the blocked loop's bookkeeping is exercised
    n = p1._CHUNK * 2 + 17
    P = np.tile(_random_triangles(40, seed=5)[:1], (n, 1, 1))
    out = p1.p1_stiffness(P)
    np.testing.assert_array_equal(out, np.broadcast_to(out[0], out.shape))


def test_generation_independent_of_hash_seed(tmp_path):
    env = dict(os.environ, PYTHONHASHSEED="12345", REFIMPL_CODEGEN_ONLY="1",
               REFIMPL_GENERATED_DIR=str(tmp_path))
    subprocess.run([sys.executable, str(ROOT / "chapters" / "00_conventions.py")],
                   cwd=ROOT, env=env, check=True, capture_output=True)
    assert (tmp_path / "p1.py").read_bytes() == (ROOT / "refimpl" / "_generated" / "p1.py").read_bytes()


# ---- the emitter itself -------------------------------------------------------------------

def _module_from_text(text, tmp_path, name="gen_test"):
    path = tmp_path / f"{name}.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_emitter_header_signature_and_values(tmp_path):
    a = sp.Array([sp.Symbol("a0"), sp.Symbol("a1")])
    w = sp.Symbol("w")
    kernels = [
        emit.Kernel("zeta", sp.Matrix([[a[0] * w, sp.sqrt(a[1])], [0, a[0] ** -2]]),
                    (emit.ArrayInput("weight", w, "scalar"), emit.ArrayInput("A", a, "pairs")),
                    "test kernel"),
        emit.Kernel("alpha", (a[0] + a[1]) ** 2, (emit.ArrayInput("A", a, "pairs"),), "sum squared"),
    ]
    text = emit.render_module(kernels, chapter="chapters/99_x.py", cell="c1", doc="doc")
    assert text.splitlines()[0] == (
        f"# GENERATED by chapters/99_x.py (cell c1) with sympy {sp.__version__} -- do not edit")
    assert text == emit.render_module(kernels[::-1], chapter="chapters/99_x.py", cell="c1", doc="doc")
    assert "def zeta(A, weight):" in text  # arguments sorted by name
    assert text.index("def alpha") < text.index("def zeta")
    mod = _module_from_text(text, tmp_path)
    A = np.array([[1.0, 4.0], [2.0, 9.0], [3.0, 16.0]])
    wv = np.array([10.0, 20.0, 30.0])
    z = mod.zeta(A, wv)
    np.testing.assert_allclose(z[:, 0, 0], [10.0, 40.0, 90.0], rtol=0, atol=0)
    np.testing.assert_allclose(z[:, 0, 1], [2.0, 3.0, 4.0], rtol=0, atol=0)
    np.testing.assert_allclose(z[:, 1, 0], 0.0, rtol=0, atol=0)
    np.testing.assert_allclose(z[:, 1, 1], [1.0, 0.25, 1 / 9], rtol=1e-15)
    assert mod.zeta(A, 2.0).shape == (3, 2, 2)  # scalar input broadcasts
    np.testing.assert_allclose(mod.alpha(A), [25.0, 121.0, 361.0], rtol=0, atol=0)


def test_emitter_rejects_bad_kernels():
    x, y = sp.symbols("x y")
    p = sp.Symbol("p")
    inp = emit.ArrayInput("Q", p, "q")
    with pytest.raises(ValueError, match="not bound"):
        emit.render_module([emit.Kernel("k", p * y, (inp,), "d")], chapter="c", cell="c", doc="d")
    with pytest.raises(ValueError, match="collides"):  # cse names are reserved
        emit.render_module([emit.Kernel("k", p, (emit.ArrayInput("Q", sp.Symbol("x3"), "q"),), "d")],
                           chapter="c", cell="c", doc="d")
    with pytest.raises(ValueError, match="duplicate"):
        k = emit.Kernel("k", p, (inp,), "d")
        emit.render_module([k, k], chapter="c", cell="c", doc="d")
    with pytest.raises(ValueError, match="numpy only"):
        emit.render_module([emit.Kernel("k", sp.besselj(0, p), (inp,), "d")], chapter="c", cell="c", doc="d")


def test_publish_without_output_dir_writes_nothing(monkeypatch, tmp_path):
    monkeypatch.delenv(emit.GENERATED_DIR_ENV, raising=False)
    monkeypatch.setattr(emit, "CHECKED_IN_DIR", tmp_path)
    p = sp.Symbol("p")
    res = emit.publish("mod", [emit.Kernel("k", p, (emit.ArrayInput("Q", p, "q"),), "d")],
                       chapter="c", cell="c", doc="d")
    assert not res.written and res.up_to_date is False and list(tmp_path.iterdir()) == []
    assert isinstance(res, emit.PublishResult) and res.module == "mod" and "def k(" in res.text


# ---- regen's rules, on synthetic chapter outputs ------------------------------------------

def _fake_output(root, chapter_stem, files):
    d = root / chapter_stem
    d.mkdir()
    for name, chapter in files.items():
        (d / name).write_text(f"# GENERATED by {chapter} (cell x) with sympy 1.14.0 -- do not edit\n")
    return d


def test_regen_rejects_double_claims_and_bad_headers(tmp_path):
    regen = _load_regen()
    ch_a, ch_b = regen.CHAPTERS / "10_a.py", regen.CHAPTERS / "11_b.py"
    outputs = {
        ch_a: _fake_output(tmp_path, "10_a", {"k.py": "chapters/10_a.py", "m.py": "chapters/11_b.py"}),
        ch_b: _fake_output(tmp_path, "11_b", {"k.py": "chapters/11_b.py"}),
    }
    produced, problems = regen.collect(outputs)
    text = "\n".join(problems)
    assert "k.py is written by two chapters" in text
    assert "m.py: header names chapters/11_b.py but chapters/10_a.py wrote it" in text


def test_regen_compare_reports_stale_missing_and_orphans():
    regen = _load_regen()
    produced = {"same.py": b"a\n", "changed.py": b"new\n", "new.py": b"x\n"}
    current = {"same.py": b"a\n", "changed.py": b"old\n", "orphan.py": b"y\n"}
    problems = regen.compare(produced, current)
    text = "\n".join(problems)
    assert len(problems) == 3
    assert "changed.py: stale" in text and "-old" in text and "+new" in text
    assert "new.py: written by a chapter but not checked in" in text
    assert "orphan.py: orphaned" in text
    assert regen.compare(produced, dict(produced)) == []


def test_regen_only_runs_numbered_chapters():
    regen = _load_regen()
    names = [p.name for p in regen.chapter_files()]
    assert "00_conventions.py" in names and "00_primer.py" in names
    assert all(regen.CHAPTER_PATTERN.match(n) for n in names)

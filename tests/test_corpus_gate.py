"""Without the mesh corpus a test that needs it is skipped, naming the fetch command; under
``REFIMPL_CORPUS_REQUIRED=1`` (what ``.ci/run`` sets, since CI has the corpus beside the clone)
it fails instead, so that a lost corpus cannot turn CI green by skipping."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent

PROBE = '''
from _zoo import load_shared


def test_fixture(shared_meshes):
    pass


def test_loader():
    load_shared("decimated-knight.off")
'''


@pytest.fixture(scope="module")
def clone(tmp_path_factory):
    """A copy of the package with no ../shared beside it, and the tests' fixtures."""
    root = tmp_path_factory.mktemp("clone") / "refimpl-clone"
    ignore = shutil.ignore_patterns("__pycache__")
    for d in ("refimpl", "verification"):
        shutil.copytree(REPO / d, root / d, ignore=ignore)
    (root / "tests").mkdir()
    for f in ("conftest.py", "_zoo.py"):
        shutil.copy(TESTS / f, root / "tests" / f)
    (root / "tests" / "test_probe.py").write_text(PROBE)
    assert not (root.parent / "shared").exists()
    return root


@pytest.mark.parametrize("required", [False, True])
def test_missing_corpus_skips_or_fails(clone, tmp_path, required):
    env = {k: v for k, v in os.environ.items() if not k.startswith("REFIMPL_")}
    env.update(PYTHONPATH=str(clone), REFIMPL_MESH_CACHE=str(tmp_path / "empty-cache"))
    if required:
        env["REFIMPL_CORPUS_REQUIRED"] = "1"
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rsf",
                        "tests/test_probe.py"], cwd=clone, env=env, capture_output=True,
                       text=True)
    out = r.stdout + r.stderr
    if required:
        assert r.returncode == 1, out
        # the fixture fails in set-up (an error), the loader in the test body (a failure)
        assert "1 failed, 1 error" in out and out.count("REFIMPL_CORPUS_REQUIRED is set") >= 2, out
    else:
        assert r.returncode == 0, out
        assert "2 skipped" in out, out
        assert "corpus mesh decimated-knight.off not found" in out, out
        assert "no mesh corpus found" in out and "python -m refimpl.corpus fetch" in out, out

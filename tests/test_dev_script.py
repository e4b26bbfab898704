"""``./dev verify``, the README's main command, on a fresh clone: no ``report/`` exists yet
(the suite itself refuses to create a missing parent of ``--json``, so ``./dev`` must). The
venv set-up is skipped by giving ``./dev`` an installed venv: this interpreter, stamped."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_dev_verify_writes_its_report_on_a_fresh_clone(tmp_path):
    clone = tmp_path / "clone"
    clone.mkdir()
    ignore = shutil.ignore_patterns("__pycache__")
    for d in ("refimpl", "verification"):
        shutil.copytree(REPO / d, clone / d, ignore=ignore)
    for f in ("dev", "pyproject.toml"):
        shutil.copy2(REPO / f, clone / f)
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    py = venv / "bin" / "python"  # a wrapper, not a symlink: a venv's python finds its
    py.write_text(f'#!/bin/sh\nexec "{sys.executable}" "$@"\n')  # site-packages by its path
    py.chmod(0o755)
    (venv / ".refimpl-installed").touch()  # newer than pyproject.toml: no re-install
    env = dict(os.environ, REFIMPL_VENV=str(venv), PYTHONPATH=str(clone))
    r = subprocess.run(["bash", "./dev", "verify", "--quick", "--impl", "refimpl", "--check",
                        "topology.*"], cwd=clone, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (clone / "report" / "verification.json").stat().st_size > 0
    assert (clone / "report" / "report.md").stat().st_size > 0

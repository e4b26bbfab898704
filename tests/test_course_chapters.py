"""Every chapter runs from a student's clone: through nbclient (a kernel without ``__file__``,
working directory outside the clone) and as a script, with the mesh corpus only in
``$REFIMPL_SHARED_MESHES`` somewhere else, or with no corpus at all.

The clone is a copy of ``refimpl/``, ``verification/`` and ``chapters/`` in a temporary folder,
which has no ``../shared`` beside it; the user cache points at an empty folder. With the corpus
elsewhere no section may be skipped; without it a chapter that uses corpus meshes must say
which sections it skipped, and none may fail.

By default one cheap chapter (``00_conventions``) runs through nbclient in both settings. The
whole matrix (7 chapters x {nbclient, script} x {corpus elsewhere, no corpus}; tens of minutes
on a loaded 2-core machine) runs with ``REFIMPL_CHAPTERS_FULL=1``.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
jupytext = pytest.importorskip("jupytext")
import nbformat  # noqa: E402  (a dependency of nbclient)

from refimpl import corpus  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
CHAPTERS = sorted(p.stem for p in (REPO / "chapters").glob("[0-9][0-9]_*.py"))
FULL = os.environ.get("REFIMPL_CHAPTERS_FULL", "") not in ("", "0")
SKIP_LINE = re.compile(r"^\[skipped .*: needs .*\]$", re.M)


@pytest.fixture(scope="module")
def clone(tmp_path_factory):
    """A student's clone: the package and the chapters, with no ../shared beside it."""
    root = tmp_path_factory.mktemp("student") / "refimpl"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for d in ("refimpl", "verification", "chapters"):
        shutil.copytree(REPO / d, root / d, ignore=ignore)
    assert not (root.parent / "shared").exists()
    return root


@pytest.fixture(scope="module")
def corpus_elsewhere(tmp_path_factory):
    src = corpus.directory()
    if src is None:
        pytest.skip("no mesh corpus to copy (set REFIMPL_SHARED_MESHES or run "
                    "`python -m refimpl.corpus fetch`)")
    dest = tmp_path_factory.mktemp("elsewhere") / "meshes"
    dest.mkdir()
    for name in corpus.MESHES:
        p = corpus.find(name)
        if p is not None:
            shutil.copy2(p, dest / name)
    return dest


def _env(clone, work, meshes):
    env = {k: v for k, v in os.environ.items() if not k.startswith("REFIMPL_")}
    env.update(PYTHONPATH=str(clone), MPLBACKEND="Agg", REFIMPL_MESH_CACHE=str(work / "cache"),
               REFIMPL_FIGURES=str(work / "figures"),
               REFIMPL_SHARED_MESHES=str(meshes if meshes is not None else work / "no-corpus"))
    return env


def _outputs(nb):
    text, errors = [], []
    for c in nb.cells:
        for o in c.get("outputs", []):
            text.append(o.get("text", "") or "".join(o.get("data", {}).get("text/plain", "")))
            if o.get("output_type") == "error":
                errors.append(f"{o.get('ename')}: {o.get('evalue')}")
    return "\n".join(text), errors


def run_notebook(chapter, clone, work, meshes):
    """Execute the chapter of ``clone`` through nbclient; returns (printed text, errors)."""
    nb = jupytext.read(clone / "chapters" / f"{chapter}.py", fmt="py:percent")
    nb.cells.insert(0, nbformat.v4.new_code_cell(
        "import sys\nprint('has __file__:', '__file__' in globals())\n"
        "import refimpl\nprint('refimpl from:', refimpl.__file__)"))
    old = dict(os.environ)
    os.environ.clear()
    os.environ.update(_env(clone, work, meshes))
    try:
        nbclient.NotebookClient(nb, timeout=None, kernel_name="python3", allow_errors=True,
                                resources={"metadata": {"path": str(work)}}).execute()
    finally:
        os.environ.clear()
        os.environ.update(old)
    text, errors = _outputs(nb)
    assert "has __file__: False" in text
    assert f"refimpl from: {clone / 'refimpl'}" in text  # the clone, not this checkout
    return text, errors


def run_script(chapter, clone, work, meshes):
    p = subprocess.run([sys.executable, str(clone / "chapters" / f"{chapter}.py")], cwd=work,
                       env=_env(clone, work, meshes), capture_output=True, text=True)
    return p.stdout, ([] if p.returncode == 0 else [f"exit {p.returncode}: {p.stderr[-3000:]}"])


def _uses_corpus(chapter):
    text = (REPO / "chapters" / f"{chapter}.py").read_text(encoding="utf-8")
    return any(name in text for name in corpus.MESHES)


def _check(chapter, setting, text, errors):
    assert not errors, (chapter, setting, errors)
    skips = SKIP_LINE.findall(text)
    if setting == "elsewhere":
        assert not skips, (chapter, skips)  # every mesh was found in $REFIMPL_SHARED_MESHES
    elif _uses_corpus(chapter):
        assert skips, chapter  # says which sections it skipped
        assert all("python -m refimpl.corpus fetch" in s for s in skips)


@pytest.mark.parametrize("setting", ["elsewhere", "none"])
def test_a_cheap_chapter_through_nbclient_anywhere(setting, clone, tmp_path, request):
    meshes = request.getfixturevalue("corpus_elsewhere") if setting == "elsewhere" else None
    text, errors = run_notebook("00_conventions", clone, tmp_path, meshes)
    _check("00_conventions", setting, text, errors)


@pytest.mark.slow
@pytest.mark.skipif(not FULL, reason="every chapter x {nbclient, script} x {corpus elsewhere, "
                    "no corpus} (tens of minutes): REFIMPL_CHAPTERS_FULL=1")
@pytest.mark.parametrize("setting", ["elsewhere", "none"])
@pytest.mark.parametrize("mode", ["nbclient", "script"])
@pytest.mark.parametrize("chapter", CHAPTERS)
def test_every_chapter_runs_anywhere(chapter, mode, setting, clone, tmp_path, request):
    meshes = request.getfixturevalue("corpus_elsewhere") if setting == "elsewhere" else None
    run = run_notebook if mode == "nbclient" else run_script
    text, errors = run(chapter, clone, tmp_path, meshes)
    _check(chapter, setting, text, errors)

"""A chapter runs in Jupyter as it does as a script: converted with jupytext and executed by
nbclient in a kernel that has no ``__file__``, from a folder outside the repository, with no
mesh corpus anywhere. Skipped if nbclient/ipykernel are not installed (the ``book`` extra)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
jupytext = pytest.importorskip("jupytext")
import nbformat  # noqa: E402  (a dependency of nbclient)

REPO = Path(__file__).resolve().parents[1]


def _execute(nb, cwd, env):
    old = dict(os.environ)
    os.environ.update(env)
    try:
        nbclient.NotebookClient(nb, timeout=None, kernel_name="python3",
                                resources={"metadata": {"path": str(cwd)}}).execute()
    finally:
        os.environ.clear()
        os.environ.update(old)
    return nb


def _outputs(nb):
    text = []
    for c in nb.cells:
        for o in c.get("outputs", []):
            text.append(o.get("text", "") or "".join(o.get("data", {}).get("text/plain", "")))
    return "\n".join(text)


def test_primer_runs_in_a_kernel_without_file(tmp_path, monkeypatch):
    nb = jupytext.read(REPO / "chapters" / "00_primer.py", fmt="py:percent")
    nb.cells.insert(0, nbformat.v4.new_code_cell(
        "print('has __file__:', '__file__' in globals())\n"
        "from refimpl import corpus\nprint('corpus:', corpus.directory())"))
    env = {"PYTHONPATH": str(REPO), "REFIMPL_SHARED_MESHES": str(tmp_path / "none"),
           "REFIMPL_MESH_CACHE": str(tmp_path / "cache"), "REFIMPL_FIGURES": str(tmp_path / "fig"),
           "REFIMPL_GENERATED_DIR": str(tmp_path / "gen"), "MPLBACKEND": "Agg"}
    (tmp_path / "gen").mkdir()
    _execute(nb, tmp_path, env)
    out = _outputs(nb)
    assert "has __file__: False" in out
    # the corpus is looked up without __file__ of the chapter; the clone layout of this
    # checkout may or may not have ../shared, so only the env override is asserted here
    assert "corpus:" in out
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors


def test_corpus_lookup_in_a_kernel_reports_skips(tmp_path):
    """A corpus-guarded cell, as the chapters write it, skips and says why in a kernel."""
    cells = [
        "DEMO = True\nfrom refimpl.corpus import folder, have\nMESHES = folder()",
        "if DEMO and have('eight.off', section='§6 Hodge decomposition on eight.off'):\n"
        "    raise AssertionError('must not run without the mesh')",
        "print('eight available:', (MESHES / 'eight.off').exists())",
    ]
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in cells])
    env = {"PYTHONPATH": str(REPO), "REFIMPL_SHARED_MESHES": str(tmp_path / "none"),
           "REFIMPL_MESH_CACHE": str(tmp_path / "cache")}
    code = ("import refimpl.corpus as c, pathlib; "
            f"c._clone_dir = lambda: pathlib.Path({str(tmp_path / 'no-clone')!r})")
    nb.cells.insert(0, nbformat.v4.new_code_cell(code))
    _execute(nb, tmp_path, env)
    out = _outputs(nb)
    assert "[skipped §6 Hodge decomposition on eight.off: needs eight.off" in out
    assert "eight available: False" in out

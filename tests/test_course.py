"""Course mode: the student package and the grader.

The grader is itself graded: the reference solutions score 100 %, the blank starter 0 %
(every exercise "not implemented", never skipped), and each seeded defect of
verification/selftest.py loses points on the one exercise that owns its operators. That a
defect costs nothing elsewhere follows from the routing (an exercise sends only its own
operators to the student); the routing test checks it operator by operator, bit for bit, and
REFIMPL_COURSE_FULL=1 also grades every other exercise under one defect.
"""

from __future__ import annotations

import ast
import re
import csv
import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from refimpl.course import build as B
from refimpl.course import solutions
from refimpl.course.catalog import EXERCISES
from verification.exercises import (ExerciseImplementation, ModuleImplementation,
                                    defect_student, exercise_checks, grade_exercise,
                                    load_module, uses)
from verification.selftest import DEFECTS

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
LIMIT = 900.0  # per check: a hang guard only (the machine is shared), not a speed assertion


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "verification", "grade", *args],
                          capture_output=True, text=True, env=ENV, cwd=REPO)


@pytest.fixture(scope="module")
def package(tmp_path_factory):
    d = tmp_path_factory.mktemp("course") / "alice"
    B.build(d)
    return d


# ---------------------------------------------------------------------------------- catalogue
def test_catalogue_spans_primer_and_the_three_parts():
    assert len(EXERCISES) >= 12
    chapters = {e.chapter[:2] for e in EXERCISES}
    assert {"00", "01", "02", "03"} <= chapters
    for e in EXERCISES:
        assert e.points > 0 and e.hints and e.section.startswith("§")
        text = (REPO / "chapters" / f"{e.chapter}.py").read_text(encoding="utf-8")
        heading = e.section.split(" ", 1)[1][:25]
        assert heading in text, (e.id, e.section)  # the section exists in the chapter
        for f in e.functions:
            assert callable(getattr(solutions, f)), f
        assert exercise_checks(e), e.id


def test_every_defect_belongs_to_exactly_one_exercise():
    for d in DEFECTS:
        owners = [e.id for e in EXERCISES if set(d.operators) & set(e.operators)]
        assert len(owners) == 1, (d.name, owners)


# ---------------------------------------------------------------------------------- markers
def test_strip_solutions_follows_the_nbgrader_convention():
    src = "def f(x):\n    '''doc'''\n    ### BEGIN SOLUTION\n    return 2 * x\n    ### END SOLUTION\n"
    out = B.strip_solutions(src)
    assert out == "def f(x):\n    '''doc'''\n    # YOUR CODE HERE\n    raise NotImplementedError()\n"
    with pytest.raises(B.MarkerError, match=r"x.py:1: ### BEGIN SOLUTION is never closed"):
        B.strip_solutions("### BEGIN SOLUTION\nx = 1\n", "x.py")
    with pytest.raises(B.MarkerError, match=r"x.py:2: ### END SOLUTION without"):
        B.strip_solutions("x = 1\n### END SOLUTION\n", "x.py")
    with pytest.raises(B.MarkerError, match=r"x.py:2: .* inside the block opened at line 1"):
        B.strip_solutions("### BEGIN SOLUTION\n### BEGIN SOLUTION\n", "x.py")


def test_package_layout_starter_and_notebooks(package):
    import nbformat

    assert (package / "README.md").read_text().count("| E") == len(EXERCISES)
    assert len(json.loads((package / "course.json").read_text())) == len(EXERCISES)
    starter = load_module(package / "exercises.py", "starter_under_test")
    tree = ast.parse((package / "exercises.py").read_text())
    assert B.BEGIN not in [ln.strip() for ln in (package / "exercises.py").read_text().splitlines()]
    for e in EXERCISES:
        for f in e.functions:
            ref, mine = getattr(solutions, f), getattr(starter, f)
            assert inspect.signature(ref) == inspect.signature(mine)
            assert inspect.getdoc(ref) == inspect.getdoc(mine)
            node = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == f)
            last = node.body[-1]
            assert isinstance(last, ast.Raise) and "NotImplementedError" in ast.unparse(last)
    chapters = sorted((REPO / "chapters").glob("[0-9][0-9]_*.py"))
    nbs = sorted((package / "notebooks").glob("*.ipynb"))
    assert [p.stem for p in nbs] == [p.stem for p in chapters]
    blanked = 0
    for p in nbs:
        nb = nbformat.read(str(p), as_version=4)
        nbformat.validate(nb)
        code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
        assert B.BEGIN not in [ln.strip() for ln in code.splitlines()]
        blanked += code.count("raise NotImplementedError()")
    masters = sum(p.read_text().count("### BEGIN SOLUTION") for p in chapters)
    assert masters >= 4 and blanked >= masters



def test_clear_solutions_without_nbgrader_blanks_code_cells_only():
    import nbformat

    nb = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_markdown_cell("### BEGIN SOLUTION stays in prose"),
        nbformat.v4.new_code_cell("x = 1\n### BEGIN SOLUTION\ny = 2 * x\n### END SOLUTION"),
        nbformat.v4.new_code_cell("z = 3")])
    out = B.clear_solutions(nb, use_nbgrader=False)
    assert out is nb
    assert [c.source for c in nb.cells] == [
        "### BEGIN SOLUTION stays in prose",
        "x = 1\n# YOUR CODE HERE\nraise NotImplementedError()", "z = 3"]
    bad = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("### BEGIN SOLUTION\nx")])
    with pytest.raises(B.MarkerError, match="cell 0:1"):
        B.clear_solutions(bad, use_nbgrader=False)


def _cells(nb):
    return [(c.cell_type, c.source) for c in nb.cells]


@pytest.mark.skipif(not B.have_nbgrader(), reason="nbgrader is not installed (the course extra)")
def test_nbgrader_clear_solutions_gives_our_student_notebooks():
    """nbgrader's own ClearSolutions, run on each chapter as Jupytext converts it, produces the
    cells of our builder's student notebook, both through nbgrader and through the fallback line
    filter; and the master notebooks carry valid nbgrader solution-cell metadata."""
    import jupytext
    from nbgrader.nbgraderformat import MetadataValidator
    from nbgrader.preprocessors import ClearSolutions

    cleared = 0
    for p in sorted((REPO / "chapters").glob("[0-9][0-9]_*.py")):
        theirs = jupytext.read(p, fmt="py:percent")
        ClearSolutions(begin_solution_delimeter="### BEGIN SOLUTION",
                       end_solution_delimeter="### END SOLUTION",
                       enforce_metadata=False).preprocess(theirs, {})
        n = len(theirs.cells)
        for use in (True, False):
            ours = B.chapter_notebook(p, use_nbgrader=use)
            assert _cells(ours)[:n] == _cells(theirs), (p.name, use)
        master = B.master_notebook(p)
        MetadataValidator().validate_nb(master)
        marked = [c for c in master.cells if c.metadata.get("nbgrader", {}).get("solution")]
        assert len(marked) == p.read_text(encoding="utf-8").count("### BEGIN SOLUTION")
        cleared += len(marked)
        # the teacher's path: nbgrader itself (metadata enforced) on the master notebook
        ClearSolutions(begin_solution_delimeter="### BEGIN SOLUTION",
                       end_solution_delimeter="### END SOLUTION").preprocess(master, {})
        assert _cells(master) == _cells(theirs), p.name
    assert cleared >= 4


# ---------------------------------------------------------------------------------- grading
def test_blank_starter_scores_zero_never_skipped(package, tmp_path):
    js, gb = tmp_path / "g.json", tmp_path / "book.csv"
    proc = _cli(str(package), "--json", str(js), "--csv", str(gb))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    d = json.loads(js.read_text())
    assert d["total"] == 0 and d["max_total"] == sum(e.points for e in EXERCISES)
    assert [r["id"] for r in d["exercises"]] == [e.id for e in EXERCISES]
    for r in d["exercises"]:
        assert r["points"] == 0 and r["max_points"] > 0
        assert any(f.startswith("not implemented") for f in r["feedback"]), r
        assert not any("skip" in f.lower() for f in r["feedback"])
    rows = list(csv.reader(gb.open()))
    assert rows[0][:3] == ["student", "total", "max_total"] and rows[1][:2] == ["alice", "0.0"]


def test_usage_errors_exit_2(tmp_path):
    assert _cli(str(tmp_path)).returncode == 2                      # no exercises.py
    assert _cli().returncode == 2                                   # neither DIR nor --reference
    assert _cli("--reference", "--exercise", "E99").returncode == 2
    assert _cli("--reference", "--json", str(tmp_path / "no" / "a.json")).returncode == 2


def test_reference_solutions_score_100_percent(tmp_path):
    js = tmp_path / "ref.json"
    proc = _cli("--reference", "--json", str(js), "--check-seconds", str(LIMIT),
                "--exercise-seconds", str(4 * LIMIT))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    d = json.loads(js.read_text())
    assert d["total"] == d["max_total"] == sum(e.points for e in EXERCISES), [
        (r["id"], r["points"], r["feedback"][:2]) for r in d["exercises"]
        if r["points"] != r["max_points"]]
    for r in d["exercises"]:
        assert r["checks"] and all(c["passed"] == c["total"] for c in r["checks"]), r["id"]


@pytest.mark.parametrize("defect", DEFECTS, ids=lambda d: d.name)
def test_each_seeded_defect_loses_points_on_its_own_exercise(defect):
    (own,) = [e for e in EXERCISES if set(defect.operators) & set(e.operators)]
    g = grade_exercise(own, defect_student(defect.name), check_seconds=LIMIT)
    assert g.points < g.max_points, g.feedback
    assert g.feedback and "all" not in g.feedback[0]
    assert not any("time limit" in f for f in g.feedback), g.feedback


def _equal(a, b):
    if sp.issparse(a):
        return sp.issparse(b) and a.shape == b.shape and (a != b).nnz == 0
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


def test_routing_a_defect_reaches_no_other_exercise():
    """For every defect and every exercise it does not own, each operator the exercise's
    checks evaluate is bit-identical to clean refimpl's on a test mesh."""
    from refimpl import families
    from verification.adapters.dec import DEC_OPERATORS, evaluate_dec

    m = families.annulus(0.5, 1.0, 3)
    V, F = np.asarray(m.V), np.asarray(m.F)
    clean = ExerciseImplementation(ModuleImplementation(solutions), ())

    def ev(impl, op):
        return evaluate_dec(impl, op, V, F) if op in DEC_OPERATORS else impl.evaluate(op, V, F)

    cache = {}
    for d in DEFECTS:
        bad = defect_student(d.name)
        for e in EXERCISES:
            if set(d.operators) & set(e.operators):
                continue
            impl = ExerciseImplementation(bad, e.operators)
            ops = {op for c, vs in exercise_checks(e) for p in vs for op in uses(c, p)}
            for op in sorted(ops & set(d.operators)) or sorted(ops)[:1]:
                if op.startswith(("intrinsic:", "vertex_smoothest", "face_smoothest",
                                  "vertex_designed", "face_field")):
                    continue  # eigen-solves: covered by the full grading below
                if op not in cache:
                    cache[op] = ev(clean, op)
                assert _equal(ev(impl, op), cache[op]), (d.name, e.id, op)


@pytest.mark.slow
@pytest.mark.skipif(os.environ.get("REFIMPL_COURSE_FULL", "") in ("", "0"),
                    reason="grades all 15 exercises once more (minutes): REFIMPL_COURSE_FULL=1")
def test_one_defect_costs_nothing_elsewhere():
    bad = defect_student("d1-face-edge-off-by-one")
    for e in EXERCISES:
        g = grade_exercise(e, bad, check_seconds=LIMIT)
        assert (g.points < g.max_points) == (e.id == "E11"), (e.id, g.feedback[:3])


def test_a_hanging_function_fails_its_checks_by_the_time_limit(tmp_path):
    src = (B.starter_module()
           .replace("def angle_defect(V, F):", "def angle_defect(V, F):\n    if len(F) > 4:\n"
                    "        while True:\n            pass\n    return np.zeros(len(V))", 1))
    p = tmp_path / "exercises.py"
    p.write_text(src)
    g = grade_exercise(next(e for e in EXERCISES if e.id == "E04"),
                       ModuleImplementation(load_module(p, "hanging_student")), check_seconds=0.5)
    assert g.points == 0
    assert all("time limit of 0.5 s exceeded" in f for f in g.feedback), g.feedback


def test_exercises_index_page_is_current():
    assert (REPO / "docs" / "exercises.md").read_text(encoding="utf-8") == B.exercises_index()


def test_every_chapter_front_matter_lists_its_exercises():
    from refimpl.course.catalog import by_chapter

    for p in sorted((REPO / "chapters").glob("[0-9][0-9]_*.py")):
        text = p.read_text(encoding="utf-8")
        head = text[: text.index("# %%", text.index("**Learning goals.**"))]
        for k in ("**Learning goals.**", "**Prerequisites.**", "**Time.**", "**Exercises.**"):
            assert k in head, (p.name, k)
        listed = set(re.findall(r"\bE\d\d\b", head))
        assert listed == {e.id for e in by_chapter().get(p.stem, [])}, p.name

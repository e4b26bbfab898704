"""``python -m refimpl.course build DIR``: write the student package.

DIR receives

- ``exercises.py``: the starter module, made from the master copy
  ``refimpl/course/solutions.py`` by replacing every ``### BEGIN SOLUTION`` …
  ``### END SOLUTION`` block with ``# YOUR CODE HERE`` / ``raise NotImplementedError()``;
  signatures, docstrings and the given helpers stay;
- ``notebooks/<chapter>.ipynb``: the chapters (Jupytext py:percent sources) as notebooks,
  with the same replacement applied to their solution blocks, and a closing "Exercises" section
  listing the chapter's exercises (points, hints, the functions to write) with a cell that
  grades them;
- ``README.md`` for students, and ``course.json`` (the exercise catalogue as data).

The markers are nbgrader's (``### BEGIN SOLUTION`` / ``### END SOLUTION``, replaced by
``# YOUR CODE HERE`` / ``raise NotImplementedError()``), which otter-grader also accepts. The
notebook conversion is Jupytext's. When nbgrader is installed (the ``course`` extra), the
chapter notebooks are cleared by nbgrader's own ``ClearSolutions`` preprocessor, and every cell
that held a solution carries nbgrader's solution-cell metadata, so the master notebooks
(:func:`master_notebook`) also go through ``nbgrader generate_assignment`` unchanged. Without
nbgrader the same replacement is done by :func:`strip_solutions`, a line filter (a test checks
that both give the same notebooks). The starter module is a Python file, not a notebook, and is
always made by :func:`strip_solutions`; it also validates the markers of every source first, so
an unbalanced marker is reported with its file and line whichever tool clears it.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from . import solutions
from .catalog import EXERCISES, by_chapter

BEGIN = "### BEGIN SOLUTION"
END = "### END SOLUTION"
_REPO = Path(__file__).resolve().parents[2]
CHAPTERS = _REPO / "chapters"


class MarkerError(ValueError):
    """Unbalanced solution markers; the message names the file and line."""


def strip_solutions(text: str, where: str = "<text>") -> str:
    """Replace each solution block by ``# YOUR CODE HERE`` and ``raise NotImplementedError()``
    at the block's indentation (nbgrader's convention)."""
    out, inside, indent, start = [], False, "", 0
    for no, line in enumerate(text.splitlines(keepends=True), 1):
        s = line.strip()
        if s == BEGIN:
            if inside:
                raise MarkerError(f"{where}:{no}: {BEGIN} inside the block opened at line {start}")
            inside, start = True, no
            indent = line[: len(line) - len(line.lstrip())]
            out.append(f"{indent}# YOUR CODE HERE\n{indent}raise NotImplementedError()\n")
        elif s == END:
            if not inside:
                raise MarkerError(f"{where}:{no}: {END} without {BEGIN}")
            inside = False
        elif not inside:
            out.append(line)
    if inside:
        raise MarkerError(f"{where}:{start}: {BEGIN} is never closed")
    return "".join(out)


def starter_module() -> str:
    src = Path(solutions.__file__).read_text(encoding="utf-8")
    text = strip_solutions(src, "refimpl/course/solutions.py")
    return text.replace('"""Course exercises: the reference solutions (the teacher\'s master copy).',
                        '"""Course exercises: your solutions. Replace each '
                        '`raise NotImplementedError()`\n(the docstring says what to return).', 1)


def _exercise_cells(chapter: str):
    import nbformat

    exs = by_chapter().get(chapter, [])
    if not exs:
        return []
    md = ["## Exercises of this chapter", "",
          "Write the functions in `../exercises.py`; the cell below grades them with the "
          "verification suite's property checks (identities, dimensions, index sums, "
          "convergence rates).", ""]
    for e in exs:
        md.append(f"### {e.id} · {e.title} ({e.points} points)")
        md.append(f"Taught in {e.section}. Functions: "
                  + ", ".join(f"`{f}()`" for f in e.functions) + ".")
        md += [f"- Hint: {h}" for h in e.hints]
        md.append("")
    code = ("import subprocess, sys\n"
            f"subprocess.run([sys.executable, '-m', 'verification', 'grade', '..', "
            + ", ".join(f"'--exercise', '{e.id}'" for e in exs) + "])")
    return [nbformat.v4.new_markdown_cell("\n".join(md)), nbformat.v4.new_code_cell(code)]


def have_nbgrader() -> bool:
    try:
        from nbgrader.preprocessors import ClearSolutions  # noqa: F401
    except ImportError:
        return False
    return True


def master_notebook(path: Path):
    """The teacher's notebook of one chapter: the Jupytext conversion of its source, with
    nbgrader solution-cell metadata (``grade_id`` ``<chapter>-solution-<k>``) on every code
    cell that holds a ``### BEGIN SOLUTION`` block."""
    import jupytext

    text = path.read_text(encoding="utf-8")
    strip_solutions(text, str(path.name))  # validates the markers, naming file and line
    nb = jupytext.reads(text, fmt="py:percent")
    k = 0
    for cell in nb.cells:
        if cell.cell_type == "code" and BEGIN in [ln.strip() for ln in cell.source.splitlines()]:
            k += 1
            cell.metadata["nbgrader"] = {"grade": False, "grade_id": f"{path.stem}-solution-{k}",
                                         "locked": False, "schema_version": 3,
                                         "solution": True, "task": False}
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    return nb


def clear_solutions(nb, use_nbgrader: bool | None = None):
    """Replace the solution blocks of ``nb`` (in place; returned) by the nbgrader stub: with
    nbgrader's ``ClearSolutions`` if ``use_nbgrader`` (default: if nbgrader is installed),
    else cell by cell with :func:`strip_solutions`."""
    if use_nbgrader is None:
        use_nbgrader = have_nbgrader()
    if use_nbgrader:
        from nbgrader.preprocessors import ClearSolutions

        ClearSolutions(begin_solution_delimeter=BEGIN, end_solution_delimeter=END
                       ).preprocess(nb, {})
        return nb
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            cell.source = strip_solutions(cell.source + "\n", f"cell {i}")[:-1]
    return nb


def chapter_notebook(path: Path, use_nbgrader: bool | None = None):
    """The student notebook of one chapter (a ``nbformat`` notebook): :func:`master_notebook`
    with its solutions cleared (:func:`clear_solutions`) and the chapter's exercises appended."""
    nb = clear_solutions(master_notebook(path), use_nbgrader)
    nb.cells.extend(_exercise_cells(path.stem))
    nb.metadata.pop("jupytext", None)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    return nb


def readme() -> str:
    rows = "\n".join(f"| {e.id} | {e.title} | `{e.chapter}` {e.section} | {e.points} | "
                     + ", ".join(f"`{f}`" for f in e.functions) + " |" for e in EXERCISES)
    total = sum(e.points for e in EXERCISES)
    return f"""# Vector field processing on triangle meshes: exercises

This folder is your copy of the course: the chapters as notebooks (`notebooks/`), with the code
of the exercises removed, and `exercises.py`, where you write it. Each function of
`exercises.py` has the signature and docstring of the reference solution and raises
`NotImplementedError` until you replace that line.

## Working

    pip install refimpl[book]         # or: pip install -e <clone>[book]
    jupyter lab notebooks/            # read a chapter, then write its functions

Meshes: the notebooks run on generated surfaces without anything else; for the real meshes run
`python -m refimpl.corpus fetch` once (it downloads the public meshes into your user cache,
checking each file's SHA-256) and the notebooks find them.

## Grading

    python -m verification grade .                       # all exercises
    python -m verification grade . --exercise E02        # one
    python -m verification grade . --json me.json --csv gradebook.csv

The grader treats your module as one more implementation of the verification suite: it checks
the properties your operators must have (symmetry, `L 1 = 0`, `d1 d0 = 0`, Gauss–Bonnet and
Poincaré–Hopf sums, harmonic dimensions, closed forms computed from the mesh, convergence rates
under refinement) on generated meshes; it never compares with stored answers. Every other
operator comes from the reference, so a mistake costs points only in its own exercise. A
function that raises `NotImplementedError` scores 0. Each check has a time limit.

## Exercises ({total} points)

| id | exercise | taught in | points | functions |
|---|---|---|---:|---|
{rows}
"""


def build(dest: str | Path) -> list[Path]:
    """Write the student package into ``dest``; returns the files written."""
    import nbformat

    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise NotADirectoryError(f"{dest} exists and is not a directory")
    (dest / "notebooks").mkdir(parents=True, exist_ok=True)
    written = []
    p = dest / "exercises.py"
    p.write_text(starter_module(), encoding="utf-8")
    written.append(p)
    for src in sorted(CHAPTERS.glob("[0-9][0-9]_*.py")):
        nb = chapter_notebook(src)
        p = dest / "notebooks" / (src.stem + ".ipynb")
        nbformat.write(nb, str(p))
        written.append(p)
    p = dest / "README.md"
    p.write_text(readme(), encoding="utf-8")
    written.append(p)
    p = dest / "course.json"
    p.write_text(json.dumps([{"id": e.id, "title": e.title, "chapter": e.chapter,
                              "section": e.section, "points": e.points,
                              "functions": list(e.functions), "operators": list(e.operators),
                              "hints": list(e.hints)} for e in EXERCISES], indent=1) + "\n",
                 encoding="utf-8")
    written.append(p)
    return written


def main(argv: list[str]) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m refimpl.course",
                                 description="Course mode: build the student package.")
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="write the student package into DIR")
    b.add_argument("dir", metavar="DIR")
    sub.add_parser("list", help="list the exercises")
    args = ap.parse_args(argv)
    if args.cmd == "list":
        for e in EXERCISES:
            print(f"{e.id} {e.points:2d} pts  {e.chapter:20s} {e.title}")
        return 0
    try:
        files = build(args.dir)
    except (NotADirectoryError, MarkerError) as exc:
        print(f"refimpl.course: error: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:
        print(f"refimpl.course: error: {exc} (pip install 'refimpl[codegen]' for jupytext)",
              file=sys.stderr)
        return 2
    print(f"wrote {len(files)} files into {args.dir}")
    return 0


def exercises_index() -> str:
    """The exercises index page (``docs/exercises.md``): each exercise, where it is taught, its
    points, the functions to write and the suite checks that grade it."""
    from verification.exercises import exercise_checks

    lines = ["# Exercises", "",
             "Generated by `refimpl.course.build.exercises_index()` (a test keeps this page "
             "current). Build the student package with `python -m refimpl.course build DIR`, "
             "grade it with `python -m verification grade DIR`; see `docs/course.md`.", "",
             f"{len(EXERCISES)} exercises, {sum(e.points for e in EXERCISES)} points.", ""]
    for ch, exs in by_chapter().items():
        lines += [f"## Chapter `{ch}`", ""]
        for e in exs:
            checks = ", ".join(f"`{c.id}`" + (f" ×{len(vs)}" if len(vs) > 1 else "")
                               for c, vs in exercise_checks(e))
            lines += [f"### {e.id} · {e.title} ({e.points} points)", "",
                      f"- taught in: {e.section}",
                      "- write: " + ", ".join(f"`{f}()`" for f in e.functions),
                      f"- graded by (on the quick generated families and refinement studies): "
                      f"{checks}"]
            lines += [f"- hint: {h}" for h in e.hints]
            lines.append("")
    return "\n".join(lines)

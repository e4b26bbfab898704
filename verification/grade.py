"""``python -m verification grade DIR``: grade a student package by the suite's checks.

``DIR`` is a package written by ``python -m refimpl.course build DIR``; its ``exercises.py``
is the student's module. ``--reference`` grades the reference solutions
(``refimpl/course/solutions.py``) the same way. Each exercise runs in its own subprocess with
a time limit (``--exercise-seconds``), and each check inside it under an alarm
(``--check-seconds``): student code may hang. See :mod:`verification.exercises` for how the
points are computed.

Output: per-exercise points and feedback on stdout; ``--json FILE`` writes
``{"total", "max_total", "student", "exercises": [{"id", "title", "points", "max_points",
"feedback": [...], "checks": [...], "seconds"}, ...]}``; ``--csv FILE`` appends one gradebook
row (student, total, max_total, then one column per exercise), writing the header if the file
is new. Exit status 0 whatever the score; 2 on a usage error (no such package, bad option).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

STARTER = "exercises.py"


def _solutions_path() -> Path:
    from refimpl.course import solutions

    return Path(solutions.__file__)


def _one(module_path: str, ex_id: str, check_seconds: float, defect: str | None) -> dict:
    from refimpl.course.catalog import BY_ID

    from .exercises import ModuleImplementation, defect_student, grade_exercise, load_module

    ex = BY_ID[ex_id]
    if defect:
        student = defect_student(defect)
    else:
        try:
            student = ModuleImplementation(load_module(module_path))
        except Exception as exc:  # noqa: BLE001  (a module that does not import scores 0)
            return {"id": ex.id, "title": ex.title, "points": 0.0, "max_points": ex.points,
                    "feedback": [f"{Path(module_path).name} does not import: "
                                 f"{type(exc).__name__}: {exc}"], "checks": [], "seconds": 0.0}
    return grade_exercise(ex, student, check_seconds=check_seconds).to_json()


def grade(module_path: str | Path, *, only=None, check_seconds: float = 60.0,
          exercise_seconds: float = 240.0, defect: str | None = None, progress=None) -> dict:
    """Grade every exercise (or those in ``only``) of the module at ``module_path``, each in a
    subprocess; returns the JSON payload. ``defect`` grades a seeded defect of
    :mod:`verification.selftest` instead of a module (used by the grader's own tests)."""
    from refimpl.course.catalog import EXERCISES

    exs = [e for e in EXERCISES if not only or e.id in only]
    out = []
    repo = str(Path(__file__).resolve().parent.parent)
    env = {**os.environ, "PYTHONPATH": repo + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t_all = time.perf_counter()
    for ex in exs:
        cmd = [sys.executable, "-m", "verification.grade", "--one", ex.id, str(module_path),
               "--check-seconds", str(check_seconds)]
        if defect:
            cmd += ["--defect", defect]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=exercise_seconds,
                                  env=env, cwd=str(Path(module_path).resolve().parent))
            lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
            if proc.returncode == 0 and lines:
                row = json.loads(lines[-1])
            else:
                tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
                row = {"id": ex.id, "title": ex.title, "points": 0.0, "max_points": ex.points,
                       "feedback": ["grading crashed: " + " | ".join(tail)], "checks": []}
        except subprocess.TimeoutExpired:
            row = {"id": ex.id, "title": ex.title, "points": 0.0, "max_points": ex.points,
                   "feedback": [f"time limit of {exercise_seconds:g} s for the exercise exceeded "
                                "(does a function loop forever?)"], "checks": []}
        row["seconds"] = round(time.perf_counter() - t0, 2)
        out.append(row)
        if progress:
            progress(row)
    return {"student": Path(module_path).resolve().parent.name if not defect else defect,
            "module": str(module_path), "total": round(sum(r["points"] for r in out), 2),
            "max_total": sum(r["max_points"] for r in out), "exercises": out,
            "seconds": round(time.perf_counter() - t_all, 2)}


def _print_row(r: dict) -> None:
    print(f"{r['id']}  {r['points']:6.2f} / {r['max_points']:<3d} {r['title']}  "
          f"({r.get('seconds', 0):.1f} s)", flush=True)
    for f in r["feedback"][:8]:
        print(f"       - {f}", flush=True)
    if len(r["feedback"]) > 8:
        print(f"       - ... and {len(r['feedback']) - 8} more", flush=True)


def write_csv(payload: dict, path: str | Path) -> None:
    path = Path(path)
    header = ["student", "total", "max_total"] + [r["id"] for r in payload["exercises"]]
    row = [payload["student"], payload["total"], payload["max_total"]] + [
        r["points"] for r in payload["exercises"]]
    new = not path.exists() or path.stat().st_size == 0
    with open(path, "a", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        if new:
            w.writerow(header)
        w.writerow(row)


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="python -m verification grade",
                                description="Grade a student package (python -m refimpl.course "
                                            "build DIR) by the suite's property checks.")
    p.add_argument("dir", nargs="?", metavar="DIR", help="the student package")
    p.add_argument("--reference", action="store_true", help="grade the reference solutions")
    p.add_argument("--json", metavar="FILE")
    p.add_argument("--csv", metavar="FILE", help="append a gradebook row")
    p.add_argument("--exercise", action="append", default=[], metavar="ID",
                   help="only these exercises (repeatable), e.g. E01")
    p.add_argument("--check-seconds", type=float, default=60.0, metavar="S",
                   help="time limit per check (default 60)")
    p.add_argument("--exercise-seconds", type=float, default=240.0, metavar="S",
                   help="time limit per exercise (default 240)")
    p.add_argument("--one", metavar="ID", help=argparse.SUPPRESS)
    p.add_argument("--defect", metavar="NAME", help=argparse.SUPPRESS)
    args = p.parse_args(argv)

    from refimpl.course.catalog import BY_ID

    if args.one:
        print(json.dumps(_one(args.dir, args.one, args.check_seconds, args.defect)))
        return 0
    bad = [e for e in args.exercise if e not in BY_ID]
    if bad:
        p.error(f"unknown exercise(s) {', '.join(bad)}; known: {', '.join(BY_ID)}")
    if args.check_seconds <= 0 or args.exercise_seconds <= 0:
        p.error("time limits must be positive")
    if args.reference == bool(args.dir):
        p.error("give either DIR or --reference")
    if args.reference:
        module = _solutions_path()
    else:
        module = Path(args.dir) / STARTER
        if not module.is_file():
            p.error(f"{module} not found: DIR must be a package written by "
                    "`python -m refimpl.course build DIR`")
    for out in (args.json, args.csv):
        if out and not Path(out).resolve().parent.is_dir():
            p.error(f"cannot write {out}: its folder does not exist")
    payload = grade(module, only=args.exercise or None, check_seconds=args.check_seconds,
                    exercise_seconds=args.exercise_seconds, progress=_print_row)
    if args.reference:
        payload["student"] = "reference"
    pct = 100 * payload["total"] / payload["max_total"] if payload["max_total"] else 0.0
    print(f"total {payload['total']:.2f} / {payload['max_total']} ({pct:.1f} %) "
          f"in {payload['seconds']:.1f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(payload, indent=1) + "\n", encoding="utf-8")
    if args.csv:
        write_csv(payload, args.csv)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

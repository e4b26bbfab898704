"""Grading time of the course exercises (``python -m verification grade``).

Run as ``python benchmarks/bench_grading.py [--exercise E01 ...] [--json FILE]``. It grades the
reference solutions (``refimpl/course/solutions.py``), which run every check of every exercise
(a blank starter stops at the "not implemented" probe and is much faster), and reports per
exercise the wall-clock seconds of its grading subprocess (interpreter start, mesh generation,
every check and study) and the CPU seconds of that subprocess, then the whole package. The
wall-clock numbers depend on how loaded the machine is; the CPU seconds are the work itself.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--exercise", action="append", default=[], metavar="ID")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

    from refimpl.course import solutions
    from verification.grade import grade

    rows = []

    def cpu_children():
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    last = [cpu_children()]

    def progress(row):
        now = cpu_children()
        row["cpu_seconds"] = round(now - last[0], 2)
        last[0] = now
        rows.append(row)
        print(f"{row['id']}  {row['points']:6.2f} / {row['max_points']:<3d} wall {row['seconds']:7.2f} s"
              f"  cpu {row['cpu_seconds']:7.2f} s  {row['title']}", flush=True)

    t0 = time.perf_counter()
    payload = grade(Path(solutions.__file__), only=args.exercise or None, check_seconds=600,
                    exercise_seconds=2400, progress=progress)
    wall = time.perf_counter() - t0
    cpu = sum(r["cpu_seconds"] for r in rows)
    load = os.getloadavg()
    print(f"whole package: {payload['total']:.2f} / {payload['max_total']} points, wall {wall:.1f} s,"
          f" cpu {cpu:.1f} s; slowest exercise wall {max(r['seconds'] for r in rows):.1f} s,"
          f" cpu {max(r['cpu_seconds'] for r in rows):.1f} s; load average {load[0]:.1f}"
          f" on {os.cpu_count()} cores")
    if args.json:
        Path(args.json).write_text(json.dumps({"wall_seconds": wall, "cpu_seconds": cpu,
                                               "load_average": load, "exercises": [
                                                   {k: r[k] for k in ("id", "points", "max_points",
                                                                      "seconds", "cpu_seconds")}
                                                   for r in rows]}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Intrinsic Delaunay flips (refimpl.intrinsic_delaunay, Bobenko–Springborn 2007) at scale:
flip counts, rounds and wall time on tangentially jittered icospheres (the non-Delaunay family
of ``findings.nondelaunay_sphere_spectrum``: every vertex moved by 0.3 × its mean incident edge
length) and on the shared meshes, beside robust-laplacian's intrinsic Delaunay Laplacian
(``mesh_laplacian(V, F, mollify_factor=0)``, C++ geometry-central) when it is installed.

    python benchmarks/bench_intrinsic.py [--levels 6 8] [--mesh PATH ...] [--repeat 1]
                                         [--json out.json]

Level 6 of the icosphere has 81,920 faces, level 8 1,310,720. Timed: the flips alone
(``intrinsic_delaunay`` on a built TriMesh: the input lengths, the rounds, the output
IntrinsicTriMesh and its validation) and the cotan Laplacian of the result, vs
robust-laplacian's call (which includes its own mesh build, flips and assembly). Before
timing, the two Laplacians are compared (relative max difference) and the result is checked
Delaunay (``refimpl.intrinsic.is_delaunay``) with no refused flip.

Measured 2026-12-21 18:36 UTC on the 2-core machine under load 12-21 (8 engineers), best of 1:
jittered icosphere 6 (81,920 faces, 7,667 non-Delaunay edges): 7,702 flips in 3 rounds,
0.76 s (0.89 s with the cotan Laplacian), robust-laplacian 2.05 s; icosphere 8 (1,310,720
faces, 123,748 non-Delaunay): 124,403 flips in 3 rounds, 15.1 s (14.0 s with the Laplacian in
a second run), robust-laplacian 35.6 s; fertility (9,000 faces, 1,434): 1,691 flips in 4
rounds, 0.075 s; 3holes (7,200, 245): 245 flips in 1 round, 0.052 s. Parity with
robust-laplacian ≤ 2.1e-15 relative everywhere; 0 refused flips. A profile at 327,680 faces
puts ~40 % of the time in the validation of the output IntrinsicTriMesh.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

import refimpl
from refimpl import TriMesh, cotan_laplacian, families
from refimpl.intrinsic import intrinsic_delaunay, is_delaunay

from _timing import best_of  # noqa: E402  (benchmarks/ is on sys.path)


def jittered_sphere(level: int) -> TriMesh:
    from verification.checks.findings import perturbed_sphere

    m0 = families.icosphere(level)
    return TriMesh(perturbed_sphere(np.asarray(m0.V), np.asarray(m0.F), level), m0.F)


def run(name: str, m: TriMesh, repeat: int) -> dict:
    nonD = int((~is_delaunay(m)).sum())
    idt, rec = intrinsic_delaunay(m)
    out = {"mesh": name, "faces": m.n_faces, "edges": m.n_edges,
           "non_delaunay_edges": nonD, "flips": rec.n_flips, "rounds": rec.n_rounds,
           "refused": int(len(rec.refused)), "delaunay": bool(is_delaunay(idt).all())}
    out["flip_seconds"] = best_of(lambda: intrinsic_delaunay(m), repeat)
    out["flips_and_laplacian_seconds"] = best_of(
        lambda: cotan_laplacian(intrinsic_delaunay(m)[0]), repeat)
    try:
        import robust_laplacian as rl
    except ImportError:
        out["robust_laplacian"] = "not installed"
        return out
    V, F = np.asarray(m.V), np.asarray(m.F)
    L, _ = rl.mesh_laplacian(V, F, mollify_factor=0)
    A = cotan_laplacian(idt)
    out["parity_rel_max"] = float(abs(A - L).max() / abs(A).max())
    out["robust_laplacian_seconds"] = best_of(lambda: rl.mesh_laplacian(V, F, mollify_factor=0),
                                              repeat)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", type=int, nargs="*", default=[6, 8])
    ap.add_argument("--mesh", nargs="*", default=[])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    rows = []
    for level in a.levels:
        t = time.perf_counter()
        m = jittered_sphere(level)
        print(f"jittered icosphere {level}: {m.n_faces} faces (built in "
              f"{time.perf_counter() - t:.1f} s)", flush=True)
        rows.append(run(f"jittered-icosphere-{level}", m, a.repeat))
        print(json.dumps(rows[-1]), flush=True)
    for path in a.mesh:
        m = TriMesh.from_file(path)
        rows.append(run(path, m, a.repeat))
        print(json.dumps(rows[-1]), flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"refimpl": refimpl.__version__, "python": platform.python_version(),
                       "rows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

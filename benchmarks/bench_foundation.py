"""Cold assembly benchmark: validated topology + cotan Laplacian + mass matrix, refimpl vs
libigl, side by side in one process on the same arrays.

    python benchmarks/bench_foundation.py [--level 8] [--repeat 3] [--json out.json]

Level 8 of the icosphere has 1,310,720 faces. "Cold" means refimpl starts from raw (V, F)
arrays: validation, edge numbering, orientation and manifold checks are all inside the timing,
as are the two matrices. libigl gets the same raw arrays. Best of ``repeat`` runs each.
"""

from __future__ import annotations

import argparse
import json
import platform

import igl
import numpy as np

import refimpl
from refimpl import families

from _timing import best_of  # noqa: E402  (benchmarks/ is on sys.path)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)

    m = families.icosphere(args.level)
    V, F = np.array(m.V), np.array(m.F)
    del m

    def ours():
        mesh = refimpl.TriMesh(V, F)
        return refimpl.cotan_laplacian(mesh), refimpl.mass_matrix(mesh, "mixed")

    def theirs():
        return igl.cotmatrix(V, F), igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI)

    # Same answers first (a benchmark of wrong code is worthless).
    (L, M), (Li, Mi) = ours(), theirs()
    rel_L = abs(L + Li).max() / abs(Li).max()
    rel_M = abs(M - Mi).max() / abs(Mi).max()

    t_topo = best_of(lambda: refimpl.TriMesh(V, F), args.repeat)
    t_ours = best_of(ours, args.repeat)
    t_theirs = best_of(theirs, args.repeat)
    result = {
        "benchmark": "cold topology + cotan Laplacian + mass (mixed Voronoi)",
        "n_faces": int(len(F)),
        "n_vertices": int(len(V)),
        "refimpl_seconds": t_ours,
        "refimpl_validation_and_topology_seconds": t_topo,
        "libigl_seconds": t_theirs,
        "ratio_refimpl_over_libigl": t_ours / t_theirs,
        "parity_L_rel_max": float(rel_L),
        "parity_M_rel_max": float(rel_M),
        "machine": platform.platform(),
        "numpy": np.__version__,
    }
    print(json.dumps(result, indent=2))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    return result


if __name__ == "__main__":
    main()

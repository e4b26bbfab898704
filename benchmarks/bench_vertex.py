"""Vertex-based (Part III) benchmark: assembly of the mass matrix and the Bochner Laplacian,
and the smoothest-field eigen-solve, side by side with potpourri3d's connection Laplacian.

    python benchmarks/bench_vertex.py [--level 8] [--repeat 3] [--n 1] [--eigs] [--json out.json]

Level 8 of the icosphere has 1,310,720 faces. "Cold" means refimpl starts from raw (V, F):
TriMesh validation, one-rings, corner angles, the rescaled vertex frames, transports, face
curvatures and both matrices are inside the timing. potpourri3d (geometry-central) gets the
same arrays; its time covers building ``MeshVectorHeatSolver`` (with
``use_intrinsic_delaunay=False``, i.e. on the same triangulation) and
``get_connection_laplacian()`` (its connection Laplacian; its mass is a separate lumped
``vertex_areas``, timed too). Best of ``repeat`` runs each.

``--eigs`` also times ``refimpl.vertex.smoothest_field`` (one sparse LU of A − σM reused by
every Lanczos iteration) — memory hungry at level 8.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

import refimpl
from refimpl import families, vertex

from _timing import best_of  # noqa: E402  (benchmarks/ is on sys.path)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--n", type=int, default=1)
    ap.add_argument("--eigs", action="store_true")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)

    m = families.icosphere(args.level)
    V, F = np.array(m.V), np.array(m.F)
    del m

    def ours():
        mesh = refimpl.TriMesh(V, F)
        return vertex.connection_laplacian(mesh, args.n), vertex.mass_matrix(mesh, args.n)

    def ours_laplacian_only():
        return vertex.connection_laplacian(refimpl.TriMesh(V, F), args.n)

    result = {
        "benchmark": "vertex", "level": args.level, "n_faces": int(len(F)),
        "n_vertices": int(len(V)), "n": args.n, "repeat": args.repeat,
        "machine": platform.platform(), "python": platform.python_version(),
    }
    A, M = ours()
    result["hermitian_residual"] = float(abs(A - A.conj().T).max() / abs(A).max())
    result["refimpl_laplacian_and_mass_s"] = best_of(ours, args.repeat)
    result["refimpl_laplacian_s"] = best_of(ours_laplacian_only, args.repeat)
    try:
        import potpourri3d as pp3d

        def theirs():
            s = pp3d.MeshVectorHeatSolver(V, F, use_intrinsic_delaunay=False)
            return s.get_connection_laplacian(), pp3d.vertex_areas(V, F)

        Lp, _ = theirs()
        result["potpourri3d_nnz"] = int(Lp.nnz)
        result["refimpl_nnz"] = int(A.nnz)
        result["potpourri3d_laplacian_and_areas_s"] = best_of(theirs, args.repeat)
        result["ratio_refimpl_over_potpourri3d"] = (
            result["refimpl_laplacian_and_mass_s"] / result["potpourri3d_laplacian_and_areas_s"])
    except ImportError:
        result["potpourri3d"] = "not installed"
    if args.eigs:
        mesh = refimpl.TriMesh(V, F)
        t = time.perf_counter()
        _, lam = vertex.smoothest_field(mesh, args.n)
        result["smoothest_field_s"] = time.perf_counter() - t
        result["smoothest_eigenvalue"] = lam
    for k, v in result.items():
        print(f"{k:36s} {v}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    return result


if __name__ == "__main__":
    main()

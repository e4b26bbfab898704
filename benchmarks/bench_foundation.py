"""Cold assembly benchmark: validated topology + cotan Laplacian + mass matrix, refimpl vs
libigl, side by side in one process on the same arrays.

    python benchmarks/bench_foundation.py [--level 8] [--repeat 5] [--json out.json]

Level 8 of the icosphere has 1,310,720 faces. "Cold" means refimpl starts from raw (V, F)
arrays: validation (every check of :func:`refimpl.validation.validate`: finite coordinates,
index range, repeated vertices, unreferenced vertices, zero-area faces, duplicate faces,
non-manifold edges, orientation, pinched vertices), edge numbering and the CCW corner map are
all inside the timing, as are the CSR structure and the two matrices. libigl gets the same raw
arrays (it validates nothing and builds no topology).

The two sides run alternately, ``repeat`` rounds of (refimpl, libigl), and each reports its
fastest round: the machine is shared, and alternating keeps a change of load from favouring
one side. The ratio compares the end-to-end times ``TriMesh(V, F)`` + ``cotan_laplacian`` +
``mass_matrix(mixed)`` against ``igl.cotmatrix`` + ``igl.massmatrix(VORONOI)``. A second set
of alternating rounds times the stages on their own (fastest of each): refimpl
``TriMesh(V, F)`` (validation + topology + face metric), ``cotan_laplacian`` on that fresh
mesh (so including the one-off CSR structure), ``mass_matrix(mixed)``; libigl ``cotmatrix``
and ``massmatrix``. The load average at start and end is recorded: compare ratios only between
runs on a similarly loaded machine.

Memory note: numpy asks for transparent huge pages on large arrays (``madvise``), and the first
touch of freshly allocated memory can make single rounds slow on a virtual machine; the JSON
records the THP settings (``NUMPY_MADVISE_HUGEPAGE``, the kernel's THP mode) and the
``/proc/vmstat`` counters at start and end, so that bimodal rounds can be told apart. libigl is
unaffected (plain malloc).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import igl
import numpy as np

import refimpl
from refimpl import families


def _thp_settings() -> dict:
    """Transparent-huge-page state that affects numpy's large allocations (see docstring)."""
    out = {}
    for name in ("enabled", "defrag"):
        try:
            with open(f"/sys/kernel/mm/transparent_hugepage/{name}") as fh:
                out[f"thp_{name}"] = fh.read().strip()
        except OSError:
            out[f"thp_{name}"] = None
    try:
        from numpy._core.multiarray import _get_madvise_hugepage
        out["numpy_madvise_hugepage"] = bool(_get_madvise_hugepage())
    except ImportError:
        out["numpy_madvise_hugepage"] = None
    return out


def _vmstat() -> dict:
    """Memory-management counters that distinguish the slow rounds (see docstring)."""
    keep = ("compact_stall", "thp_fault_alloc", "thp_fault_fallback", "pgfault")
    try:
        with open("/proc/vmstat") as fh:
            pairs = (line.split() for line in fh)
            return {k: int(v) for k, v in pairs if k in keep}
    except OSError:
        return {}


def _timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    load_start = os.getloadavg()
    vmstat_start = _vmstat()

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
    del L, M, Li, Mi

    t_ours, t_theirs = [], []
    for _ in range(args.repeat):
        t_ours.append(_timed(ours)[0])
        t_theirs.append(_timed(theirs)[0])

    stages = {k: [] for k in ("trimesh", "laplacian", "mass", "igl_cotmatrix", "igl_massmatrix")}
    for _ in range(args.repeat):
        t, mesh = _timed(lambda: refimpl.TriMesh(V, F))
        stages["trimesh"].append(t)
        stages["laplacian"].append(_timed(lambda: refimpl.cotan_laplacian(mesh))[0])
        stages["mass"].append(_timed(lambda: refimpl.mass_matrix(mesh, "mixed"))[0])
        del mesh
        stages["igl_cotmatrix"].append(_timed(lambda: igl.cotmatrix(V, F))[0])
        stages["igl_massmatrix"].append(
            _timed(lambda: igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI))[0])
    best = {k: min(v) for k, v in stages.items()}

    result = {
        "benchmark": "cold topology + cotan Laplacian + mass (mixed Voronoi)",
        "n_faces": int(len(F)),
        "n_vertices": int(len(V)),
        "repeat": args.repeat,
        "refimpl_seconds": min(t_ours),
        "libigl_seconds": min(t_theirs),
        "ratio_refimpl_over_libigl": min(t_ours) / min(t_theirs),
        "refimpl_validation_and_topology_seconds": best["trimesh"],
        "refimpl_laplacian_seconds": best["laplacian"],
        "refimpl_mass_seconds": best["mass"],
        "libigl_cotmatrix_seconds": best["igl_cotmatrix"],
        "libigl_massmatrix_seconds": best["igl_massmatrix"],
        "refimpl_rounds_seconds": t_ours,
        "libigl_rounds_seconds": t_theirs,
        "parity_L_rel_max": float(rel_L),
        "parity_M_rel_max": float(rel_M),
        "load_average_start": load_start,
        "load_average_end": os.getloadavg(),
        "vmstat_start": vmstat_start,
        "vmstat_end": _vmstat(),
        **_thp_settings(),
        "machine": platform.platform(),
        "numpy": np.__version__,
    }
    print(json.dumps(result, indent=2))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    assert rel_L < 1e-12 and rel_M < 1e-12, "refimpl and libigl disagree"
    return result


if __name__ == "__main__":
    main()

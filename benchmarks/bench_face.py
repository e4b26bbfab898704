"""Face-based operators (notes Part I) at scale: gradient assembly vs ``igl.grad``, CR gradient,
div/curl, CR Laplacian vs ``igl.crouzeix_raviart_cotmatrix``, and the Hodge decomposition.

    python benchmarks/bench_face.py [--level 8] [--decomp-level 7] [--repeat 3] [--json out.json]

Level 8 of the icosphere has 1,310,720 faces. Operators are timed on a validated TriMesh whose
cached geometry is cleared before each run (a fresh ``TriMesh`` from the same arrays); the P1
gradient needs only ``V`` and ``F``, as ``igl.grad`` does, so the gradient ratio is like for
like. The decomposition is timed separately (``--decomp-level``, default 7 = 327,680 faces:
at level 8 SuperLU's fill for the 2M-unknown CR system is the limit); its cost is the two sparse
factorizations (``splu``, nV and nE unknowns), reported on their own with ``--breakdown``. Best
of ``repeat`` runs; answers are compared with libigl before anything is timed.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import igl
import numpy as np
import scipy.sparse as sps

import refimpl
from refimpl import face, families

from _timing import best_of  # noqa: E402  (benchmarks/ is on sys.path)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", type=int, default=8)
    ap.add_argument("--decomp-level", type=int, default=7)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None)
    ap.add_argument("--breakdown", action="store_true",
                    help="factor the two systems again on their own (doubles the decomposition time)")
    args = ap.parse_args(argv)

    m0 = families.icosphere(args.level)
    V, F = np.array(m0.V), np.array(m0.F)
    del m0
    nF = F.shape[0]

    def fresh():
        return refimpl.TriMesh(V, F)

    # correctness first
    m = fresh()
    G = face.gradient_operator(m)
    Gi = igl.grad(V, F)
    rows = (np.arange(3 * nF) % 3) * nF + np.arange(3 * nF) // 3
    rel_G = abs(G - Gi.tocsr()[rows]).max() / abs(G).max()

    out = {"faces": nF, "vertices": int(V.shape[0]), "edges": int(m.n_edges),
           "machine": platform.processor() or platform.machine(), "rel_diff_grad": float(rel_G)}

    meshes = [fresh() for _ in range(args.repeat)]
    it = iter(meshes)
    out["grad_refimpl_s"] = best_of(lambda: face.gradient_operator(next(it)), args.repeat)
    out["grad_igl_s"] = best_of(lambda: igl.grad(V, F), args.repeat)
    out["grad_ratio"] = out["grad_refimpl_s"] / out["grad_igl_s"]
    print({k: out[k] for k in ("grad_refimpl_s", "grad_igl_s", "grad_ratio")}, flush=True)

    m = fresh()
    m.face_edges, m.edge_faces, m.face_normals  # topology + normals once (shared by all below)
    out["cr_grad_s"] = best_of(lambda: face.cr_gradient_operator(m), args.repeat)
    out["div_curl_edge_vertex_s"] = best_of(
        lambda: (face.divergence_edge(m), face.curl_edge(m), face.divergence_vertex(m),
                 face.curl_vertex(m)), args.repeat)
    u = face.tangent_projection(m, np.random.default_rng(0).standard_normal((nF, 3)))
    De = face.divergence_edge(m)
    out["apply_div_edge_s"] = best_of(lambda: De @ u.ravel(), args.repeat)

    Le = face.cr_laplacian(m)
    _, uE, EMAP = igl.unique_edge_map(F)[:3]
    out["cr_laplacian_s"] = best_of(lambda: face.cr_laplacian(m), args.repeat)
    out["cr_laplacian_igl_s"] = best_of(lambda: igl.crouzeix_raviart_cotmatrix(V, F, uE, EMAP), args.repeat)
    s = np.sort(uE, axis=1)
    perm = np.searchsorted(m.edges[:, 0] * len(V) + m.edges[:, 1], s[:, 0] * len(V) + s[:, 1])
    P = sps.csr_matrix((np.ones(len(perm)), (perm, np.arange(len(perm)))), shape=(m.n_edges,) * 2)
    out["rel_diff_cr_laplacian"] = float(abs(Le - P @ igl.crouzeix_raviart_cotmatrix(V, F, uE, EMAP) @ P.T).max()
                                         / abs(Le).max())

    md = m if args.decomp_level == args.level else families.icosphere(args.decomp_level)
    ud = face.tangent_projection(md, np.random.default_rng(1).standard_normal((md.n_faces, 3)))
    t = time.perf_counter()
    dec = face.HodgeDecomposer(md)
    t_setup = time.perf_counter() - t
    t = time.perf_counter()
    res = dec.decompose(ud)
    t_solve = time.perf_counter() - t
    uu = face.inner_product(md, ud, ud)
    out.update({"decomp_faces": md.n_faces, "decomp_setup_s": t_setup, "decomp_solve_s": t_solve,
                "orthogonality": abs(face.inner_product(md, res.gradient, res.rotated_gradient)) / uu})
    print({k: out[k] for k in ("decomp_faces", "decomp_setup_s", "decomp_solve_s")}, flush=True)
    if not args.breakdown:
        return _finish(out, args)
    # the factorizations alone, for the breakdown
    from scipy.sparse.linalg import splu
    Lv = refimpl.cotan_laplacian(md).tocsr()[1:, 1:].tocsc()
    Lc = face.cr_laplacian(md).tocsr()[1:, 1:].tocsc()
    t = time.perf_counter()
    splu(Lv, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    t_fv = time.perf_counter() - t
    t = time.perf_counter()
    splu(Lc, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    t_fe = time.perf_counter() - t
    out.update({"factor_vertex_s": t_fv, "factor_edge_s": t_fe,
                "factor_share": (t_fv + t_fe) / (t_setup + t_solve)})
    return _finish(out, args)


def _finish(out, args):
    for k, v in out.items():
        print(f"{k:24s} {v:.4g}" if isinstance(v, float) else f"{k:24s} {v}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()

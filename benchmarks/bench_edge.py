"""Edge-based (DEC) operators of notes Part II at scale, beside gpytoolbox's ``dec_*``:
d0, d1, the stars, the 1-form Hodge Laplacian M (Eq. 17), the Hodge decomposition (Eq. 19),
and the Fisher et al. design re-solve after one constraint change vs a refactorization.

    python benchmarks/bench_edge.py [--level 8] [--decomp-level 8] [--design-level 7]
                                    [--repeat 3] [--json out.json]

Level 8 of the icosphere has 1,310,720 faces. Each operator is timed on a fresh
``TriMesh`` built from the same arrays (so cached geometry is recomputed), excluding the
validation in the constructor ("op") and including it ("op+mesh"); gpytoolbox receives the
arrays and builds its own half-edge map each call, as its API does. Answers are compared
(sign/order-mapped through the verification adapter) before anything is timed. The design
problem runs on ``icosphere(--design-level)`` (6 -> 81,920 faces, 7 -> 327,680).

M (Eq. 17) has no gpytoolbox counterpart; its peer is the same matrix assembled from
gpytoolbox's ``dec_d0, dec_d1, dec_h0, dec_h1, dec_h2`` by SciPy products (timed including
those calls). ``hodge_laplacian_1[direct]`` is the direct stencil assembly that
``tests/_edge_stencil.py`` keeps as an independent check (slower than the products in
NumPy). The decomposition reports its
split (setup / Cholesky factorizations / solves) from ``HodgeDecomposition.seconds``; the
factorizations go through :func:`refimpl.linalg.spd_factor` (CHOLMOD when installed).

Measured 2026-12-13 16:20 UTC on the 2-core machine (load 1.4-1.7), level 8, best of 3:
TriMesh construction 0.47 s; op-only ratios to gpytoolbox d0 0.0007, d1 0.0069,
⋆0 (barycentric) 0.076, ⋆1 0.0055, ⋆2 0.011, M 0.031 (op + mesh: 0.039, 0.044, 1.54, 0.041,
1.85, 0.042: ⋆0 and ⋆2 miss 0.5 only because gpytoolbox needs no mesh structure for them —
its ⋆2 is 0.26 s of face areas, less than the 0.47 s of validation and topology). The cold DEC
set (one TriMesh + d0, d1, ⋆0, ⋆1, ⋆2; gpytoolbox's five calls) is 0.61 s vs 45.4 s: 0.013.
Earlier run (load 3-7): decomposition at 1.31M
faces with CHOLMOD: 35.0 s (setup 1.6, factor vertex 15.1, solve 0.26, factor face 17.4,
solve 0.23; the SuperLU version had not finished in 25 min). Design at level 7 (327,680
faces, 491,520 edges): re-solve 0.365 s vs refactor 18.9 s (52x).
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

import refimpl
from refimpl import edge as E
from refimpl import families

from _timing import best_of  # noqa: E402  (benchmarks/ is on sys.path)


def _direct_stencil():
    """The tests' independent stencil assembly of Eq. 18 (tests/_edge_stencil.py)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from _edge_stencil import hodge_laplacian_1_direct

    return hodge_laplacian_1_direct


def _gp_hodge_laplacian(gp, V, F):
    """Eq. 17 from gpytoolbox's DEC matrices: d1ᵀ h2 d1 + h1 d0 h0⁻¹ d0ᵀ h1 (its h0 is the
    barycentric star, so the vertex weights differ from refimpl's circumcentric default;
    the sparsity and the work are the same)."""
    import scipy.sparse as sps

    d0, d1 = gp.dec_d0(F), gp.dec_d1(F)
    h0, h1, h2 = gp.dec_h0(V, F), gp.dec_h1(V, F), gp.dec_h2(V, F)
    B = h1 @ d0
    return (d1.T @ h2 @ d1 + B @ sps.diags(1.0 / h0.diagonal()) @ B.T).tocsr()


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", type=int, default=8)
    ap.add_argument("--decomp-level", type=int, default=8)
    ap.add_argument("--design-level", type=int, default=7)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None)
    ap.add_argument("--no-gpytoolbox", action="store_true")
    ap.add_argument("--parts", default="operators,decomposition,design",
                    help="comma-separated subset of operators, decomposition, design")
    args = ap.parse_args(argv)
    parts = set(args.parts.split(","))
    out = {"machine": platform.platform(), "python": platform.python_version()}
    if "operators" in parts:
        _operators(args, out)
    if "decomposition" in parts:
        _decomposition(args, out)
    if "design" in parts:
        _design(args, out)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return out


def _operators(args, out):
    m0 = families.icosphere(args.level)
    V, F = np.array(m0.V), np.array(m0.F)
    del m0
    out["n_faces"] = int(F.shape[0])
    fresh = lambda: refimpl.TriMesh(V, F)  # noqa: E731
    t_mesh = best_of(fresh, args.repeat)
    out["trimesh_seconds"] = t_mesh

    gp = None
    if not args.no_gpytoolbox:
        try:
            import gpytoolbox as gp

            from verification.adapters.gpytoolbox_adapter import GpytoolboxAdapter
        except ImportError:
            gp = None
    ops = {
        "d0": (E.d0, lambda: gp.dec_d0(F)),
        "d1": (E.d1, lambda: gp.dec_d1(F)),
        "star0[barycentric]": (lambda m: E.star0(m, "barycentric"), lambda: gp.dec_h0(V, F)),
        "star1": (E.star1, lambda: gp.dec_h1(V, F)),
        "star2": (E.star2, lambda: gp.dec_h2(V, F)),
        "star0[circumcentric]": (E.star0, None),
        "hodge_laplacian_1": (E.hodge_laplacian_1, lambda: _gp_hodge_laplacian(gp, V, F)),
        "hodge_laplacian_1[direct]": (lambda m: _direct_stencil()(m),
                                      lambda: _gp_hodge_laplacian(gp, V, F)),
    }
    if gp is not None:  # correctness first, through the adapter's sign/order maps
        ad = GpytoolboxAdapter()
        m = fresh()
        check = {"d0": ad.dec_d0(V, F) - E.d0(m), "d1": ad.dec_d1(V, F) - E.d1(m),
                 "star0[barycentric]": ad.dec_star0(V, F, "barycentric") - E.star0(m, "barycentric"),
                 "star1": ad.dec_star1(V, F, "circumcentric") - E.star1(m),
                 "star2": ad.dec_star2(V, F) - E.star2(m)}
        out["parity_max_rel"] = {k: float(abs(D).max()) / max(float(abs(ref).max()), 1e-300)
                                 for (k, D), ref in zip(check.items(),
                                                        (E.d0(m), E.d1(m), E.star0(m, "barycentric"),
                                                         E.star1(m), E.star2(m)))}
        del m, check
    rows = {}
    for name, (ours, theirs) in ops.items():
        def op_only():
            m = fresh()
            t = time.perf_counter()
            ours(m)
            return time.perf_counter() - t

        t_op = min(op_only() for _ in range(args.repeat))
        row = {"refimpl_op": t_op, "refimpl_op_plus_mesh": t_op + t_mesh}
        if gp is not None and theirs is not None:
            row["gpytoolbox"] = best_of(theirs, args.repeat)
            row["ratio_op"] = t_op / row["gpytoolbox"]
            row["ratio_op_plus_mesh"] = (t_op + t_mesh) / row["gpytoolbox"]
        rows[name] = row
        print(name, {k: round(v, 4) for k, v in row.items()})
    out["operators"] = rows
    if gp is not None:
        # The way refimpl is used: one validated mesh, then every DEC operator of it (its
        # construction paid once); gpytoolbox's peer is its five calls on the arrays.
        def ours_set():
            m = fresh()
            E.d0(m), E.d1(m), E.star0(m, "barycentric"), E.star1(m), E.star2(m)

        def theirs_set():
            gp.dec_d0(F), gp.dec_d1(F), gp.dec_h0(V, F), gp.dec_h1(V, F), gp.dec_h2(V, F)

        row = {"refimpl_mesh_plus_all": best_of(ours_set, args.repeat),
               "gpytoolbox_all": best_of(theirs_set, args.repeat)}
        row["ratio"] = row["refimpl_mesh_plus_all"] / row["gpytoolbox_all"]
        out["dec_set_cold"] = row
        print("dec set (d0, d1, star0, star1, star2) cold", {k: round(v, 4) for k, v in row.items()})


def _decomposition(args, out):
    md = families.icosphere(args.decomp_level)
    rng = np.random.default_rng(0)
    c = rng.normal(size=md.n_edges)
    t = time.perf_counter()
    dec = E.hodge_decomposition(md, c)
    t_dec = time.perf_counter() - t
    # checks that can fail (the sum exact + coexact + harmonic = c holds by construction, h
    # being the remainder): on the genus-0 sphere h must vanish, and the two parts must be
    # ⋆1-orthogonal
    s1 = E.star1(md).diagonal()
    nrm = lambda x: float(np.sqrt(x @ (s1 * x)))  # noqa: E731
    ortho = float(dec.exact @ (s1 * dec.coexact)) / (nrm(dec.exact) * nrm(dec.coexact))
    import refimpl.linalg as rl

    out["decomposition"] = {"n_faces": md.n_faces, "seconds": t_dec,
                            "split": dict(dec.seconds), "backend": rl.default_backend(),
                            "harmonic_over_c": float(np.abs(dec.harmonic).max() / np.abs(c).max()),
                            "exact_coexact_cosine": ortho}
    print("decomposition", out["decomposition"])
    del md, dec


def _design(args, out):
    """One constraint change: Woodbury re-solve vs refactorization."""
    ms = families.icosphere(args.design_level)
    s = np.zeros(ms.n_vertices)
    s[0] = -1.0
    base = E.vector_constraints(ms, [10], [[1.0, 0.0, 0.0]])
    t = time.perf_counter()
    D = E.design(ms, s=s, constraints=base)
    t_first = time.perf_counter() - t
    change = E.vector_constraints(ms, [ms.n_faces // 2], [[0.0, 1.0, 0.0]])
    t_resolve = best_of(lambda: D.resolve(add=change), args.repeat)
    t = time.perf_counter()
    full = E.design(ms, s=s, constraints=base + change)
    t_refactor = time.perf_counter() - t
    diff = float(np.abs(D.resolve(add=change) - full.c).max() / np.abs(full.c).max())
    out["design"] = {"n_faces": ms.n_faces, "n_edges": ms.n_edges, "first_solve": t_first,
                     "factor_seconds": D.factor_seconds, "resolve_seconds": t_resolve,
                     "refactor_seconds": t_refactor, "speedup": t_refactor / t_resolve,
                     "rel_difference": diff, "changed_rows": len(change)}
    print("design", out["design"])


if __name__ == "__main__":
    main()

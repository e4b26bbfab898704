"""``python -m verification selftest``: the suite must catch seeded bugs.

Each :class:`Defect` wraps the refimpl adapter and corrupts one or a few operators the way real
libraries have been wrong (a flipped sign, barycentric instead of circumcentric dual areas, a
transposed incidence, a missing factor ½ or 2, a wrong edge orientation, a frame rotated by 90°
in some faces, a vertex mass without the transport phase, a boundary vertex treated as
interior, an off-by-one in face-edge numbering, ...). The suite then runs on clean refimpl and
on every defect; a check result **flags** a defect when the same check key on the same mesh
passes for clean refimpl and fails for the defect (a check that already fails for refimpl, or
is skipped, flags nothing). Parity checks compare with clean refimpl and trivially see any
changed operator, so flags are reported separately as *theory* (identities, topology,
convergence: no reference needed) and *parity*.

Checks, per-mesh and studies (refinement sequences) alike, are run for a defect only if they
use one of its corrupted operators (declared by the check's ``required``/``operators``/``OPS``;
a check declaring none is always run): the others evaluate exactly the clean refimpl code and
cannot flag it.

``python -m verification --quick --selftest --report DIR`` runs the defects in the same run
as the implementations under test, so clean refimpl is computed once for both (the book's
build does this); ``DIR/selftest.md`` and ``--selftest-json FILE`` are then written too.

Exit status 0 iff every defect is flagged by at least one check; ``--json FILE`` writes
``{"schema": "refimpl-selftest/1", "defects": [{"name", "description", "operators",
"flagged", "flagged_by", "flagged_by_theory", "flagged_by_parity"}, ...], ...}``;
``--report DIR`` writes ``DIR/selftest.md``.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import scipy.sparse as sp

from refimpl.topology import canonical_edges

from .adapters.base import VERTEX_SYMMETRIES, Implementation

SELFTEST_SCHEMA = "refimpl-selftest/1"


# --------------------------------------------------------------------------- mesh helpers
def _face_normals_areas(V, F):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    n = np.cross(b - a, c - a)
    area2 = np.linalg.norm(n, axis=1)
    return n / area2[:, None], area2 / 2


def _boundary_vertices(F) -> np.ndarray:
    he = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    e, cnt = np.unique(he, axis=0, return_counts=True)
    return np.unique(e[cnt == 1])


def _face_edge_index(F) -> np.ndarray:
    """(nF, 3): canonical edge index of local edge k = (F[f,k], F[f,k+1])."""
    E = canonical_edges(F)
    n = np.int64(F.max() + 1)
    keys = E[:, 0] * n + E[:, 1]
    he = np.sort(np.stack([F, np.roll(F, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    return np.searchsorted(keys, he[:, 0] * n + he[:, 1]).reshape(-1, 3)


def _roll_face_columns(G: sp.csr_matrix, F) -> sp.csr_matrix:
    """Rows 3f+c of G use the edges of face f; relabel local edge k as local edge k+1."""
    fe = _face_edge_index(F)
    nF = len(F)
    G = sp.coo_matrix(G)
    f = G.row // 3
    local = np.argmax(fe[f] == G.col[:, None], axis=1)
    col = fe[f, (local + 1) % 3]
    return sp.csr_matrix((G.data, (G.row, col)), shape=G.shape)


def _rotate_some_faces(G: sp.csr_matrix, V, F, every: int = 3) -> sp.csr_matrix:
    """Rotate the face vectors of every ``every``-th face by +90° (n × ·) in interleaved rows."""
    n, _ = _face_normals_areas(V, F)
    nF = len(F)
    rows, cols, vals = [], [], []
    base = np.arange(nF) * 3
    rot = (np.arange(nF) % every) == 0
    for i in range(3):
        for j in range(3):
            # (n×)_{ij} = −ε_{ijk} n_k ; identity elsewhere
            if i == j:
                v = np.where(rot, 0.0, 1.0)
            else:
                k = 3 - i - j
                sign = 1.0 if (i, j) in ((0, 1), (1, 2), (2, 0)) else -1.0
                v = np.where(rot, -sign * n[:, k], 0.0)
            rows.append(base + i)
            cols.append(base + j)
            vals.append(v)
    B = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(3 * nF, 3 * nF))
    return (B @ G).tocsr()


# --------------------------------------------------------------------------- defects
@dataclass(frozen=True)
class Defect:
    """``transform(op, V, F, value, inner)`` returns the corrupted value of ``op``."""

    name: str
    description: str
    operators: tuple[str, ...]
    transform: Callable


def _bary_mass(inner, V, F):
    return inner.mass_matrix(V, F, "barycentric")


def _t_angle_boundary(op, V, F, K, inner):
    K = np.array(K, dtype=float)
    K[_boundary_vertices(F)] += np.pi  # 2π − Σθ at boundary vertices
    return K


def _t_genus(op, V, F, g, inner):
    chi = inner.euler_characteristic(V, F)
    c = inner.n_components(V, F)
    return (2 * c - chi) // 2  # boundary loops ignored


def _t_loops(op, V, F, b, inner):
    return 1 if len(_boundary_vertices(F)) else 0


def _t_chi(op, V, F, chi, inner):
    return len(V) - (3 * len(F)) // 2 + len(F)  # E taken as 3F/2 (closed-mesh formula)


def _t_d0_orient(op, V, F, D, inner):
    E = canonical_edges(F)
    s = np.where((E[:, 0] + E[:, 1]) % 2 == 1, -1.0, 1.0)
    return (sp.diags(s) @ D).tocsr()


def _t_d1_offbyone(op, V, F, D, inner):
    fe = _face_edge_index(F)
    sign = np.where(F < np.roll(F, -1, axis=1), 1.0, -1.0)  # local edge k walked F_k -> F_k+1
    sign = np.roll(sign, 1, axis=1)  # local edge k gets the sign of local edge k−1
    nF = len(F)
    return sp.csr_matrix((sign.ravel(), (np.repeat(np.arange(nF), 3), fe.ravel())),
                         shape=D.shape)


def _t_block_layout(op, V, F, G, inner):
    nF = len(F)
    perm = (np.arange(3 * nF) % nF) * 3 + np.arange(3 * nF) // nF  # row c nF + f <- 3f + c
    return G[perm].tocsr()


def _t_vertex_no_phase(op, V, F, M, inner):
    M = sp.csr_matrix(M, copy=True)
    M.data = np.abs(M.data).astype(np.complex128)
    return M


DEFECTS: tuple[Defect, ...] = (
    Defect("laplacian-sign-flipped", "cotan Laplacian returned negative semi-definite "
           "(libigl's cotmatrix convention leaking through)", ("cotan_laplacian",),
           lambda op, V, F, A, i: -A),
    Defect("laplacian-missing-half", "cotan weights cot α + cot β without the factor ½",
           ("cotan_laplacian",), lambda op, V, F, A, i: 2 * A),
    Defect("galerkin-mass-factor-2", "consistent mass with area/3, area/6 (factor 2 too big)",
           ("mass_matrix[galerkin]",), lambda op, V, F, A, i: 2 * A),
    Defect("voronoi-mass-is-barycentric", "barycentric instead of circumcentric dual areas",
           ("mass_matrix[voronoi]",), lambda op, V, F, A, i: _bary_mass(i, V, F)),
    Defect("mixed-mass-no-obtuse-rule", "mixed Voronoi areas without Meyer's obtuse-corner "
           "rule (plain signed circumcentric cells)", ("mass_matrix[mixed]",),
           lambda op, V, F, A, i: i.mass_matrix(V, F, "voronoi")),
    Defect("angle-defect-sign-flipped", "angle defect Σθ − 2π instead of 2π − Σθ",
           ("angle_defect",), lambda op, V, F, K, i: -K),
    Defect("boundary-vertex-as-interior", "angle defect 2π − Σθ also at boundary vertices "
           "(boundary vertex treated as interior)", ("angle_defect",), _t_angle_boundary),
    Defect("genus-ignores-boundary", "genus (2 − χ)/2 per component, boundary loops ignored",
           ("genus",), _t_genus),
    Defect("boundary-loops-assumed-one", "number of boundary loops = 1 whenever a boundary "
           "exists", ("n_boundary_loops",), _t_loops),
    Defect("euler-closed-edge-count", "χ with E = 3F/2 (closed-mesh edge count)",
           ("euler_characteristic",), _t_chi),
    Defect("d0-transposed", "d0 returned as the transposed incidence ∂1 (nV × nE)",
           ("dec_d0",), lambda op, V, F, D, i: D.T.tocsr()),
    Defect("d0-wrong-edge-orientation", "d0 rows negated on edges with i + j odd (d0 and d1 "
           "disagree on the edge orientation)", ("dec_d0",), _t_d0_orient),
    Defect("d1-face-edge-off-by-one", "d1 signs assigned to the next edge of the face "
           "(off-by-one in face-edge numbering)", ("dec_d1",), _t_d1_offbyone),
    Defect("star0-barycentric", "⋆0 with barycentric instead of circumcentric dual areas",
           ("dec_star0[circumcentric]",),
           lambda op, V, F, A, i: i.dec_star0(V, F, "barycentric")),
    Defect("star1-barycentric", "⋆1 with the barycentric dual (2a_e/|e|²) instead of "
           "the circumcentric one", ("dec_star1[circumcentric]",),
           lambda op, V, F, A, i: i.dec_star1(V, F, "barycentric")),
    Defect("star1-missing-half", "⋆1 = cot α + cot β without the factor ½",
           ("dec_star1[circumcentric]",), lambda op, V, F, A, i: 2 * A),
    Defect("star2-not-inverted", "⋆2 = |t| instead of 1/|t|", ("dec_star2",),
           lambda op, V, F, A, i: sp.diags(1.0 / A.diagonal(), format="csr")),
    Defect("gradient-frame-rotated-90", "face gradient rotated by 90° (n × ∇) in every third "
           "face (frame rotated by 90° in some faces)", ("face_gradient",),
           lambda op, V, F, G, i: _rotate_some_faces(G, V, F)),
    Defect("gradient-block-layout", "face gradient in coordinate-block rows (c nF + f, "
           "igl.grad layout) instead of interleaved", ("face_gradient",), _t_block_layout),
    Defect("cr-gradient-face-edge-off-by-one", "CR gradient columns shifted to the next edge "
           "of each face (off-by-one in face-edge numbering)", ("cr_gradient",),
           lambda op, V, F, G, i: _roll_face_columns(G, F)),
    Defect("cr-gradient-missing-factor-2", "CR gradient ∇ψ = −∇φ_i (factor 2 missing)",
           ("cr_gradient",), lambda op, V, F, G, i: 0.5 * G),
    Defect("cr-mass-half", "CR mass area/6 instead of area/3 per incident face (factor ½)",
           ("cr_mass_matrix",), lambda op, V, F, M, i: 0.5 * M),
    Defect("vertex-mass-no-transport-phase", "vertex-based Galerkin mass without the "
           "transport phase (|M_ij| instead of M_ij)",
           tuple(f"vertex_mass_matrix[n={n}]" for n in VERTEX_SYMMETRIES), _t_vertex_no_phase),
    Defect("vertex-transport-reversed", "connection Laplacian with the transport conjugated "
           "(ρ_ji instead of ρ_ij)",
           tuple(f"vertex_connection_laplacian[n={n}]" for n in VERTEX_SYMMETRIES),
           lambda op, V, F, A, i: A.conj().tocsr()),
    Defect("vertex-curvature-sign-flipped", "vertex-connection face curvature with the wrong "
           "sign (holonomy measured clockwise)", ("vertex_face_curvature",),
           lambda op, V, F, K, i: -np.asarray(K)),
    Defect("vertex-index-lost-singularity", "smoothest-field indices with the first singular "
           "face's index dropped",
           tuple(f"vertex_smoothest_indices[n={n}]" for n in VERTEX_SYMMETRIES),
           lambda op, V, F, k, i: _drop_first_nonzero(k)),
)


def _drop_first_nonzero(k):
    k = np.array(k, dtype=np.int64)
    nz = np.flatnonzero(k)
    if nz.size:
        k[nz[0]] = 0
    return k


DEFECTS_BY_NAME = {d.name: d for d in DEFECTS}


class DefectAdapter(Implementation):
    """refimpl with one seeded defect; every other operator is refimpl's, unchanged."""

    def __init__(self, defect: Defect):
        from .adapters.refimpl_adapter import RefimplAdapter

        self.defect = defect
        self.name = f"defect:{defect.name}"
        self.description = defect.description
        self._inner = RefimplAdapter()
        self._dec = self._inner  # refimpl's adapter gives the DEC operators too
        self.provides = frozenset(self._inner.provides)
        self.unsupported_reasons = dict(self._inner.unsupported_reasons)

    @property
    def version(self) -> str:
        return self._inner.version

    def _t(self, op, V, F, value):
        if op in self.defect.operators:
            return self.defect.transform(op, V, F, value, self)
        return value

    # clean operators (used by transforms) ------------------------------------------------
    def clean(self, method, *args):
        src = self._dec if method.startswith("dec_") else self._inner
        return getattr(src, method)(*args)

    # protocol ------------------------------------------------------------------------------
    def cotan_laplacian(self, V, F):
        return self._t("cotan_laplacian", V, F, self._inner.cotan_laplacian(V, F))

    def mass_matrix(self, V, F, kind):
        return self._t(f"mass_matrix[{kind}]", V, F, self._inner.mass_matrix(V, F, kind))

    def angle_defect(self, V, F):
        return self._t("angle_defect", V, F, self._inner.angle_defect(V, F))

    def euler_characteristic(self, V, F):
        return self._t("euler_characteristic", V, F, self._inner.euler_characteristic(V, F))

    def genus(self, V, F):
        return self._t("genus", V, F, self._inner.genus(V, F))

    def n_boundary_loops(self, V, F):
        return self._t("n_boundary_loops", V, F, self._inner.n_boundary_loops(V, F))

    def n_components(self, V, F):
        return self._t("n_components", V, F, self._inner.n_components(V, F))

    def face_gradient(self, V, F):
        return self._t("face_gradient", V, F, self._inner.face_gradient(V, F))

    def cr_gradient(self, V, F):
        return self._t("cr_gradient", V, F, self._inner.cr_gradient(V, F))

    def cr_laplacian(self, V, F):
        return self._t("cr_laplacian", V, F, self._inner.cr_laplacian(V, F))

    def cr_mass_matrix(self, V, F):
        return self._t("cr_mass_matrix", V, F, self._inner.cr_mass_matrix(V, F))

    def vertex_operator(self, V, F, name, n):
        op = name if n is None else f"vertex_{name}[n={n}]"
        return self._t(op, V, F, self._inner.vertex_operator(V, F, name, n))

    def dec_d0(self, V, F):
        return self._t("dec_d0", V, F, self._dec.dec_d0(V, F))

    def dec_d1(self, V, F):
        return self._t("dec_d1", V, F, self._dec.dec_d1(V, F))

    def dec_star0(self, V, F, kind):
        return self._t(f"dec_star0[{kind}]", V, F, self._dec.dec_star0(V, F, kind))

    def dec_star1(self, V, F, kind):
        return self._t(f"dec_star1[{kind}]", V, F, self._dec.dec_star1(V, F, kind))

    def dec_star2(self, V, F):
        return self._t("dec_star2", V, F, self._dec.dec_star2(V, F))


def make_defect(name: str) -> DefectAdapter:
    """Picklable factory (``functools.partial(make_defect, name)``) for worker processes."""
    return DefectAdapter(DEFECTS_BY_NAME[name])


# --------------------------------------------------------------------------- running
def _uses(check, params) -> set[str]:
    ops = set(check.required(params)) | set(getattr(check, "operators", ()))
    ops |= set(getattr(check, "OPS", ()))
    return ops


def is_parity(check_id: str) -> bool:
    from .checks import PARITY_IDS

    return check_id in PARITY_IDS or check_id.startswith("parity.")


def defect_filter(defects, first: int = 1) -> Callable:
    """``filter(check, impl_index, params)`` for :func:`verification.runner.run_suite`: the
    implementations from index ``first`` on are ``defects`` (in order); a check × variant is
    run for a defect only if it uses one of the defect's operators (or declares none), since
    otherwise it evaluates exactly the clean refimpl code and cannot flag the defect. The
    implementations before ``first`` run everything."""
    def keep(check, k, params):
        if k < first:
            return True
        uses = _uses(check, params)
        return not uses or bool(uses & set(defects[k - first].operators))
    return keep


def payload_from_results(results, defects, *, quick: bool, workers: int, seconds: float,
                         meshes: list[str], n_checks: int) -> dict:
    """The selftest payload (see module doc) from one run's results: clean refimpl's (the
    implementation named ``refimpl``) and each defect's (``defect:<name>``); results of other
    implementations in the same run are ignored."""
    from .checks.base import FAIL, PASS

    clean = {(r.key, r.mesh): r.status for r in results if r.implementation == "refimpl"}

    def flags(r) -> bool:
        # Parity checks do not run for the reference itself; a failed parity of a defect
        # against clean refimpl flags it.
        if r.status != FAIL:
            return False
        c = clean.get((r.key, r.mesh))
        return c == PASS or (c is None and is_parity(r.check))

    rows = []
    for d in defects:
        name = f"defect:{d.name}"
        mine = [r for r in results if r.implementation == name and flags(r)]
        by = sorted({r.key for r in mine})
        detail = [{"key": r.key, "mesh": r.mesh, "measured": r.measured,
                   "expected": r.expected, "tolerance": r.tolerance, "message": r.message}
                  for r in mine]
        theory = [k for k in by if not is_parity(k.split("[")[0])]
        rows.append({"name": d.name, "description": d.description,
                     "operators": list(d.operators), "flagged": bool(by), "flagged_by": by,
                     "flagged_by_theory": theory,
                     "flagged_by_parity": [k for k in by if k not in theory],
                     "failures": detail})
    clean_fail = sorted({f"{r.key} on {r.mesh}" for r in results
                         if r.implementation == "refimpl" and r.status == FAIL})
    return {"schema": SELFTEST_SCHEMA, "quick": quick, "workers": workers,
            "seconds": seconds, "meshes": list(meshes),
            "n_checks": n_checks, "clean_refimpl_failures": clean_fail,
            "all_flagged": all(r["flagged"] for r in rows), "defects": rows}


def write_outputs(payload: dict, *, json_path: str | None = None, report_dir: str | None = None) -> str:
    """Write ``--json FILE`` and ``--report DIR`` (``DIR/selftest.md``); return the markdown."""
    if json_path:
        Path(json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(json_path).write_text(json.dumps(_jsonable(payload), indent=1) + "\n")
    md = markdown(payload)
    if report_dir:
        Path(report_dir).mkdir(parents=True, exist_ok=True)
        (Path(report_dir) / "selftest.md").write_text(md, encoding="utf-8")
    return md


def run_selftest(defects=DEFECTS, *, quick: bool = True, workers: int = 1, cases=None,
                 checks=None, progress: bool = False) -> dict:
    """Run clean refimpl and every defect; return the selftest payload (see module doc)."""
    from .adapters import create
    from .adapters.spec import factory_for
    from .checks import DEFAULT_CHECKS
    from .corpus import default_cases
    from .runner import run_suite

    checks = list(checks or DEFAULT_CHECKS)
    cases = list(cases if cases is not None else default_cases(quick))
    reference = create("refimpl")
    impls = [reference] + [DefectAdapter(d) for d in defects]
    factories = [factory_for("refimpl")] + [functools.partial(make_defect, d.name)
                                             for d in defects]
    keep = defect_filter(defects)
    t0 = time.perf_counter()
    results = run_suite(cases, impls, checks, reference=reference, quick=quick,
                        progress=progress, workers=workers, factories=factories,
                        reference_factory=factories[0], study_filter=keep, mesh_filter=keep)
    return payload_from_results(results, defects, quick=quick, workers=workers,
                                seconds=time.perf_counter() - t0,
                                meshes=[c.name for c in cases], n_checks=len(checks))


def _compact(keys: list[str]) -> str:
    """Check ids with the number of flagged variants, e.g. ``convergence.sphere_spectrum (×12)``."""
    ids: dict[str, int] = {}
    for k in keys:
        cid = k.split("[")[0]
        ids[cid] = ids.get(cid, 0) + 1
    return ", ".join(f"{c} (×{n})" if n > 1 else (next(k for k in keys if k.split('[')[0] == c))
                     for c, n in ids.items()) or "—"


def markdown(payload: dict) -> str:
    lines = ["# Self-test: seeded defects", "",
             f"Clean refimpl vs {len(payload['defects'])} seeded defects on "
             f"{', '.join(payload['meshes'])} ({'quick' if payload['quick'] else 'full'} "
             f"levels; {payload['seconds']:.0f} s with {payload['workers']} worker(s)). A check "
             "flags a defect when it passes for refimpl and fails for the defect on the same "
             "mesh. *theory* = identities/topology/closed forms/convergence (no reference); "
             "*parity* = equality with refimpl; (×n) = n flagged variants of that check.", "",
             "| defect | operators | flagged | theory checks | parity checks |",
             "|---|---|---|---|---|"]
    for d in payload["defects"]:
        lines.append(f"| `{d['name']}`: {d['description']} | {', '.join(d['operators'])} | "
                     f"{'yes' if d['flagged'] else '**NO**'} | "
                     f"{_compact(d['flagged_by_theory'])} | "
                     f"{_compact(d['flagged_by_parity'])} |")
    if payload["clean_refimpl_failures"]:
        lines += ["", "Checks failing already for clean refimpl (cannot flag anything there): "
                  + "; ".join(payload["clean_refimpl_failures"])]
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="refimpl-verify selftest",
                                description="Run the suite on refimpl with seeded defects and "
                                            "report which checks flag each one.")
    p.add_argument("--json", metavar="FILE")
    p.add_argument("--report", metavar="DIR", help="write DIR/selftest.md")
    p.add_argument("--full", action="store_true", help="full corpus and levels (slow)")
    p.add_argument("--workers", type=int, default=1, metavar="N")
    p.add_argument("--defect", action="append", default=[], metavar="NAME",
                   help="only these defects (repeatable); see --list")
    p.add_argument("--list", action="store_true", help="list the defects and exit")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    if args.list:
        for d in DEFECTS:
            print(f"{d.name:36s} {', '.join(d.operators)}: {d.description}")
        return 0
    unknown = [n for n in args.defect if n not in DEFECTS_BY_NAME]
    if unknown or args.workers < 1:
        print(f"refimpl-verify selftest: error: unknown defect(s) {unknown} or bad --workers",
              file=sys.stderr)
        return 2
    defects = tuple(DEFECTS_BY_NAME[n] for n in args.defect) or DEFECTS
    payload = run_selftest(defects, quick=not args.full, workers=args.workers,
                           progress=not args.no_progress and sys.stderr.isatty())
    md = write_outputs(payload, json_path=args.json, report_dir=args.report)
    print(md)
    return 0 if payload["all_flagged"] else 1


def _jsonable(x):
    from .checks.base import _jsonable as j

    return j(x)

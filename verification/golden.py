"""``python -m verification export-golden DIR``: refimpl's operators as golden data.

Writes, for every mesh of the chosen corpus (default: the full default sweep — the valid shared
meshes and the generated families; ``--quick``: the quick sweep; ``--studies`` adds the
icosphere levels the refinement studies use), one directory ``DIR/<mesh>/`` with

- ``vertices.mtx`` (nV × 3 real array) and ``faces.mtx`` (nF × 3 integer array, 0-based),
- one Matrix Market file per canonical operator refimpl provides, named by the operator
  (:func:`verification.adapters.file_adapter.file_name`: ``cotan_laplacian.mtx``,
  ``dec_d0.mtx``, ``dec_star1-circumcentric.mtx``, ``mass_matrix-galerkin.mtx``,
  ``vertex_connection_laplacian-n2.mtx``, ...); vectors are n × 1 arrays, integers
  (genus, χ, ...) are values in the manifest,

and ``DIR/manifest.json`` (format ``refimpl-operators/1``, read by the file adapter) with a
sha256 for every file, plus ``DIR/SHA256SUMS`` (``sha256sum -c SHA256SUMS`` verifies the tree
without Python). Values are written with 17 significant digits, so they round-trip exactly.
An operator that raises on a mesh is left out of that mesh and listed under ``"errors"``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import scipy.io as sio
import scipy.sparse as sp

from . import __version__
from .adapters.file_adapter import ALL_FILE_OPERATORS, FORMAT, file_name, sha256_file
from .corpus import default_cases, family_by_name, family_case, file_case

CONVENTION_NOTE = ("canonical conventions of verification/adapters/base.py and "
                   "verification/adapters/dec.py: PSD Laplacians, masses in area units, "
                   "face fields interleaved (row 3f+c), edges = sorted (i<j) pairs in "
                   "lexicographic order, faces 0-based CCW; vertex-bundle operators in "
                   "refimpl's vertex frames")


def _write(path: Path, A) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if sp.issparse(A):
        A = sp.coo_matrix(A)
        sio.mmwrite(path, A, symmetry="general")
    else:
        A = np.asarray(A)
        sio.mmwrite(path, A.reshape(len(A), -1))


def _entry(root: Path, rel: str, A, sums: list[str]) -> dict:
    _write(root / rel, A)
    h = sha256_file(root / rel)
    sums.append(f"{h}  {rel}")
    return {"file": rel, "sha256": h}


def export(directory: Path, cases, *, impl=None, log=None, operators=None,
           geometry_only: bool = False) -> dict:
    """Write the golden tree for ``cases`` (MeshCase list) and return the manifest.

    ``operators`` maps a case name to the operators to write for it (default: every operator
    the implementation provides); ``geometry_only`` writes the meshes and no operator."""
    from .adapters import create
    from .adapters.base import INTEGER_OPERATORS
    from .adapters.dec import DEC_OPERATORS, evaluate_dec, supports_dec

    impl = impl or create("refimpl")
    root = Path(directory)
    root.mkdir(parents=True, exist_ok=True)
    sums: list[str] = []
    meshes = []
    for case in cases:
        t0 = time.perf_counter()
        if not case.load():
            raise RuntimeError(f"cannot load {case.name}: {case.load_error}")
        V, F = case.V, case.F
        d = case.name
        entry = {"name": case.name, "source": case.source,
                 "vertices": _entry(root, f"{d}/vertices.mtx", V, sums),
                 "faces": {**_entry(root, f"{d}/faces.mtx", F, sums), "index_base": 0},
                 "operators": {}, "errors": {}}
        wanted = () if geometry_only else ALL_FILE_OPERATORS
        if operators is not None and case.name in operators:
            wanted = [op for op in wanted if op in operators[case.name]]
        for op in wanted:
            is_dec = op in DEC_OPERATORS
            if not (supports_dec(impl, op) if is_dec else impl.supports(op)):
                continue
            try:
                A = evaluate_dec(impl, op, V, F) if is_dec else impl.evaluate(op, V, F)
            except Exception as exc:  # noqa: BLE001  (recorded, not exported)
                entry["errors"][op] = f"{type(exc).__name__}: {exc}"
                continue
            if op in INTEGER_OPERATORS:
                entry["operators"][op] = {"value": int(A)}
            else:
                entry["operators"][op] = _entry(root, f"{d}/{file_name(op)}.mtx", A, sums)
        if not entry["errors"]:
            del entry["errors"]
        meshes.append(entry)
        case.unload()
        if log:
            print(f"{case.name}: {len(entry['operators'])} operators "
                  f"({time.perf_counter() - t0:.1f} s)", file=log)
    manifest = {"format": FORMAT, "implementation": "refimpl-golden", "version": impl.version,
                "written_by": f"verification {__version__} export-golden",
                "conventions": CONVENTION_NOTE, "meshes": meshes}
    (root / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    (root / "SHA256SUMS").write_text("\n".join(sums) + "\n", encoding="utf-8")
    return manifest


def study_cases(quick: bool, with_operators: bool = False):
    """The (V, F) meshes the registered refinement studies evaluate operators on
    (:meth:`Check.study_families`: icosphere levels, the torus(1, 0.4) sequence), each once;
    with ``with_operators`` also {case name: operators the studies use on it}."""
    from .checks import DEFAULT_CHECKS

    fams: dict[str, object] = {}
    ops: dict[str, set[str]] = {}
    for c in DEFAULT_CHECKS:
        if c.scope != "study":
            continue
        used = set().union(*(c.uses(p) for p in c.variants()))
        for fam in c.study_families(quick):
            fams.setdefault(fam.name, fam)
            ops.setdefault(fam.name, set()).update(used)
    order = sorted(fams, key=lambda n: (not n.startswith("icosphere-"), len(n), n))
    cases = [family_case(fams[n]) for n in order]
    return (cases, ops) if with_operators else cases


def geometry_cases():
    """Every mesh of the quick and the full sweep and of their studies, each once."""
    cases, seen = [], set()
    for quick in (True, False):
        for c in default_cases(quick) + study_cases(quick):
            if c.name not in seen:
                seen.add(c.name)
                cases.append(c)
    return cases


def write_archive(directory: Path, manifest: dict) -> Path:
    """``DIR/geometry.tar.gz``: the manifest, SHA256SUMS and every file of the manifest."""
    import tarfile

    root = Path(directory)
    out = root / "geometry.tar.gz"
    files = ["manifest.json", "SHA256SUMS"] + [
        m[k]["file"] for m in manifest["meshes"] for k in ("vertices", "faces")]
    with tarfile.open(out, "w:gz") as tar:
        for rel in files:
            tar.add(root / rel, arcname=rel)
    return out


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="refimpl-verify export-golden",
                                description="Write refimpl's operators for the bundled meshes "
                                            "as Matrix Market files with a manifest and sha256s.")
    p.add_argument("directory")
    p.add_argument("--quick", action="store_true", help="the quick sweep's meshes only")
    p.add_argument("--mesh", action="append", default=[], metavar="PATH")
    p.add_argument("--family", action="append", default=[], metavar="NAME")
    p.add_argument("--studies", action="store_true",
                   help="also the meshes of the refinement studies (icosphere levels, the "
                        "torus(1, 0.4) sequence), with the operators the studies use")
    p.add_argument("--geometry-only", action="store_true",
                   help="only the meshes (vertices.mtx, faces.mtx), no operators: every mesh "
                        "of the quick and full sweeps and of their studies (unless --mesh/"
                        "--family), checksummed, also packed as DIR/geometry.tar.gz — the "
                        "input a non-Python library computes its operators on")
    args = p.parse_args(argv)
    try:
        ops = None
        if args.mesh or args.family:
            cases = [file_case(m) for m in args.mesh]
            cases += [family_case(family_by_name(n)) for n in args.family]
        elif args.geometry_only:
            cases = geometry_cases()
        else:
            cases = default_cases(args.quick)
        if args.studies:
            names = {c.name for c in cases}
            more, ops = study_cases(args.quick, with_operators=True)
            cases += [c for c in more if c.name not in names]
            ops = {k: v for k, v in ops.items() if k not in names}
        manifest = export(Path(args.directory), cases, log=sys.stderr, operators=ops,
                          geometry_only=args.geometry_only)
        if args.geometry_only:
            print(f"archive: {write_archive(Path(args.directory), manifest)}")
    except Exception as exc:  # noqa: BLE001
        print(f"refimpl-verify export-golden: error: {exc}", file=sys.stderr)
        return 2
    n = sum(len(m["operators"]) for m in manifest["meshes"])
    print(f"wrote {len(manifest['meshes'])} meshes, {n} operators to {args.directory}")
    return 0

"""Command line: ``python -m verification`` / ``refimpl-verify`` (entry point
``verification.cli:main``).

Exit status: 0 if no result failed (skipped results do not fail a run), 1 if any failed —
including the run's own ``coverage`` verdicts: an implementation with nothing verified (every
result skipped) fails, as does one on which an operator named by ``--require`` was not
verified or whose verified share of its operators is below ``--min-coverage``; 2 on a usage
error (unknown implementation, family, check pattern or operator name, or an adapter whose
``provides`` names an unregistered operator: the message names the nearest registered name;
a ``--mesh`` that is missing, a directory or of an unknown format; a family beyond
:data:`MAX_ICOSPHERE_LEVEL`; ``--json``/``--report`` paths that cannot be written; a malformed
file-adapter directory). Arguments are validated, the ``--mesh`` files loaded and
file-adapter directories read in full before any check runs, so these errors come first.
"""

from __future__ import annotations

import os

# One BLAS thread per process, set before numpy is first imported (so only when run as a
# program; an importing application keeps its own setting, as does a user who exports the
# variable). The eigen-solves are dominated by single-threaded SuperLU, and a threaded
# OpenBLAS on a busy machine oversubscribes the cores: eigsh on icosphere(5) took 13 s
# instead of 1.3 s in our measurements. Parallelism belongs across processes. (The imports
# below therefore follow this statement on purpose.)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import sys

from . import SCHEMA, __version__
from . import adapters
from .checks import ALL_CHECKS, select
from .checks.base import FAIL, Result
from .corpus import (
    FULL_FAMILIES,
    INVALID_SHARED_MESHES,
    QUICK_FAMILIES,
    SHARED_MESHES,
    available_families,
    default_cases,
    family_by_name,
    family_case,
    file_case,
    shared_mesh_dir,
    unavailable_shared,
)
from .adapters.file_adapter import FileAdapter, FileAdapterError
from .adapters.spec import factory_for
from .adapters import registry
from .errors import UnknownImplementation, UnknownOperatorName, UsageError, VerificationError
from .profile import DEFAULT_PARITY_TOL, EPS, PRECISIONS
from .report import build_payload, write_json, write_junit, write_markdown, write_plots
from .runner import SchedulerUnavailable, coverage, run_suite, summarize

DEFAULT_IMPLS = ("refimpl", "libigl")
DEFAULT_UNIT_TIMEOUT = 300.0
#: Mesh formats ``--mesh`` accepts (those :func:`refimpl.io.read_mesh` reads).
MESH_EXTENSIONS = (".obj", ".off", ".ply", ".stl")
#: Finest ``--family icosphere-<level>`` (20·4^8 = 1,310,720 faces; building level 8 alone
#: takes about 0.5 GB, and each level quadruples it).
MAX_ICOSPHERE_LEVEL = 8


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="refimpl-verify",
        description="Verify mesh-operator implementations: identities, topology, parity "
                    "with refimpl and convergence rates.")
    p.add_argument("--mesh", action="append", metavar="PATH", default=[],
                   help="mesh file to check (repeatable). Default: the valid shared meshes "
                        "and the generated families")
    p.add_argument("--family", action="append", metavar="NAME", default=[],
                   help="generated family to check (repeatable; see --list), e.g. icosphere-3 "
                        f"(levels up to {MAX_ICOSPHERE_LEVEL})")
    p.add_argument("--impl", action="append", metavar="SPEC", default=[],
                   help="implementation (repeatable): a built-in adapter name, "
                        "'module.path:factory' (a third-party Python adapter) or a directory "
                        "for the file adapter (manifest + .mtx/.npz operators, see "
                        f"export-golden); default: {', '.join(DEFAULT_IMPLS)}")
    p.add_argument("--check", action="append", metavar="PATTERN", default=[],
                   help="only checks whose id matches this shell pattern (repeatable), "
                        "e.g. 'parity.*'")
    p.add_argument("--json", metavar="FILE", help=f"write results as JSON ({SCHEMA}); its "
                   "directory must exist")
    p.add_argument("--junit", metavar="FILE",
                   help="write results as JUnit XML (one testsuite per implementation, one "
                        "testcase per result) for CI systems")
    p.add_argument("--report", metavar="DIR",
                   help="write DIR/report.md and PNG convergence plots (if matplotlib); DIR "
                        "is created if its parent exists")
    p.add_argument("--quick", action="store_true",
                   help="small meshes and families, fewer refinement levels (tests, CI)")
    p.add_argument("--workers", type=int, default=1, metavar="N",
                   help="run (mesh, implementation) units and refinement studies on N local "
                        "processes (same results and order as N=1)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the same units on a Dask distributed cluster, e.g. "
                        "tcp://host:8786 (needs dask[distributed]: pip install "
                        "'refimpl[dask]'; same results and order; overrides --workers)")
    p.add_argument("--unit-timeout", type=float, default=DEFAULT_UNIT_TIMEOUT, metavar="S",
                   help="time limit per check (one check on one mesh, or one refinement "
                        "study), in seconds: each runs in a forked process that is killed "
                        "after S seconds without a result, recorded as 'fail: no result "
                        f"within S s'; 0 disables (default {DEFAULT_UNIT_TIMEOUT:g})")
    p.add_argument("--stream", metavar="FILE",
                   help="append every result as one JSON line to FILE as soon as it is "
                        "known (default with --json FILE: FILE + 'l', e.g. r.jsonl), so an "
                        "interrupted run keeps what it got")
    p.add_argument("--precision", choices=tuple(PRECISIONS), default="float64",
                   help="the implementation's floating-point precision: every ε-scaled "
                        "tolerance uses its machine epsilon and the fixed float64 ones "
                        "(parity 1e-12, ...) are scaled by ε/ε_float64; float32 also "
                        "accepts float32/complex64 results (default float64)")
    p.add_argument("--parity-tol", type=float, metavar="TOL",
                   help="relative tolerance of the parity checks (default 1e-12 scaled to "
                        "--precision); given explicitly it applies to every entry, without the "
                        "per-entry rounding bounds of ill-conditioned elements")
    p.add_argument("--no-corpus-table", action="store_true",
                   help="decide applicability and expected topology from each mesh itself "
                        "(computed by the suite from its faces) even for meshes the corpus "
                        "table knows, as for any user mesh")
    p.add_argument("--require", nargs="+", action="extend", metavar="OPERATOR", default=[],
                   help="operators that must be verified: the run fails for an "
                        "implementation on which no passing check exercises one of them "
                        "(canonical names, see docs/protocol.md)")
    p.add_argument("--min-coverage", type=float, default=0.0, metavar="FRACTION",
                   help="fail an implementation unless this fraction (0..1) of the operators "
                        "it provides is exercised by at least one passing check")
    p.add_argument("--selftest", action="store_true",
                   help="also run the self-test's seeded defects of refimpl (see `selftest "
                        "--list`) in this run, so that clean refimpl is computed once for the "
                        "report and the self-test: needs refimpl among the implementations; "
                        "writes DIR/selftest.md with --report (the report includes its table) "
                        "and FILE with --selftest-json FILE. The exit status stays that of the "
                        "implementations under test")
    p.add_argument("--selftest-json", metavar="FILE",
                   help="with --selftest: write the self-test payload (refimpl-selftest/1) here")
    p.add_argument("--list", action="store_true", help="list checks, adapters, meshes; exit")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    return p


class _JsonLines:
    """Callable appending results to a JSON-lines file, flushed per call."""

    def __init__(self, path: str, mode: str = "w"):
        self._fh = open(path, mode, encoding="utf-8")

    def __call__(self, results) -> None:
        import json

        for r in results:
            self._fh.write(json.dumps(r.to_json()) + "\n")
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def print_list(out=None) -> None:
    out = out or sys.stdout
    print("checks:", file=out)
    for c in ALL_CHECKS:
        variants = [",".join(f"{k}={v}" for k, v in p.items()) for p in c.variants() if p]
        var = f" [{'; '.join(variants)}]" if variants else ""
        print(f"  {c.id:40s} {c.scope:5s} {c.equation}{var}", file=out)
    print("implementations:", ", ".join(adapters.names()), file=out)
    print(f"shared meshes ({shared_mesh_dir()}):", file=out)
    for name, m in SHARED_MESHES.items():
        e = m.expected
        opts = f" load {m.load_options}" if m.load_options else ""
        print(f"  {name:22s} chi={e.chi:3d} genus={e.genus} loops={e.boundary_loops} "
              f"components={e.components}{opts}", file=out)
    print("  not in the default set (invalid): " + ", ".join(INVALID_SHARED_MESHES), file=out)
    print("families (full):", ", ".join(f.name for f in FULL_FAMILIES), file=out)
    print("families (quick):", ", ".join(f.name for f in QUICK_FAMILIES), file=out)


def _mesh_argument(spec: str) -> str:
    """``--mesh`` value checked: an existing, readable regular file of a known format."""
    path = os.path.abspath(spec)
    if not os.path.exists(path):
        raise UsageError(f"--mesh {spec}: no such file")
    if os.path.isdir(path):
        raise UsageError(f"--mesh {spec}: is a directory, not a mesh file")
    if not os.path.isfile(path):
        raise UsageError(f"--mesh {spec}: not a regular file")
    ext = os.path.splitext(path)[1].lower()
    if ext not in MESH_EXTENSIONS:
        raise UsageError(f"--mesh {spec}: unknown mesh format {ext or '(no extension)'!r}; "
                         f"readable formats: {', '.join(MESH_EXTENSIONS)}")
    try:
        with open(path, "rb"):
            pass
    except OSError as exc:
        raise UsageError(f"--mesh {spec}: cannot be read ({exc.strerror})") from None
    return spec


def _family_argument(name: str):
    fam = family_by_name(name)
    level = fam.kwargs.get("level") if fam.function == "icosphere" else None
    if level is not None and level > MAX_ICOSPHERE_LEVEL:
        raise UsageError(f"--family {name}: icosphere levels go up to {MAX_ICOSPHERE_LEVEL} "
                         f"(level {level} would have 20·4^{level} faces)")
    return fam


def _output_argument(option: str, spec: str, *, directory: bool) -> None:
    """``--json FILE`` / ``--report DIR``: refuse, before the run, what cannot be written.
    A missing parent directory is not created (a typo would otherwise scatter directories)."""
    path = os.path.abspath(spec)
    if os.path.isdir(path) and not directory:
        raise UsageError(f"{option} {spec}: is a directory; give a file name")
    if os.path.exists(path) and directory and not os.path.isdir(path):
        raise UsageError(f"{option} {spec}: exists and is not a directory")
    target = path if directory and os.path.isdir(path) else os.path.dirname(path)
    if not os.path.isdir(target):
        raise UsageError(f"{option} {spec}: directory {os.path.dirname(path)} does not exist "
                         "(create it first)")
    if not os.access(target, os.W_OK | os.X_OK) or (
            not directory and os.path.exists(path) and not os.access(path, os.W_OK)):
        raise UsageError(f"{option} {spec}: not writable")


def _preload(cases) -> None:
    """Load each ``--mesh`` case once before any check runs. A file that cannot be read is a
    usage error; a file that reads but is not a valid mesh (MeshError) stays a failed "load"
    result of the run, and is announced now rather than after the studies."""
    for case in cases:
        if case.source == "family":
            continue
        try:
            case.loader()
        except OSError as exc:
            raise UsageError(f"--mesh {case.spec[1]}: cannot be read ({exc})") from None
        except Exception as exc:  # noqa: BLE001  (reported as the case's "load" result)
            print(f"refimpl-verify: warning: --mesh {case.spec[1]} does not load "
                  f"({type(exc).__name__}: {exc}); it will be a failed 'load' result",
                  file=sys.stderr)


SUBCOMMANDS = {
    "export-golden": "write refimpl's operators for the bundled meshes (see verification.golden)",
    "selftest": "run the suite on refimpl with seeded defects (see verification.selftest)",
    "grade": "grade a student package of the course (see verification.grade)",
}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "export-golden":
        from .golden import main as golden_main

        return golden_main(argv[1:])
    if argv and argv[0] == "grade":
        from .grade import main as grade_main

        return grade_main(argv[1:])
    if argv and argv[0] == "selftest":
        from .selftest import main as selftest_main

        return selftest_main(argv[1:])
    args = build_parser().parse_args(argv)
    if args.unit_timeout < 0:
        print("refimpl-verify: error: --unit-timeout must be >= 0 (0 disables)",
              file=sys.stderr)
        return 2
    if args.workers < 1:
        print("refimpl-verify: error: --workers must be >= 1", file=sys.stderr)
        return 2
    if args.list:
        print_list()
        return 0
    if args.scheduler is not None:
        import importlib.util

        try:
            found = importlib.util.find_spec("dask.distributed") is not None
        except ImportError:  # no "dask" package at all
            found = False
        if not found:
            print("refimpl-verify: error: --scheduler needs dask.distributed, which is not "
                  "installed (pip install 'refimpl[dask]' or 'dask[distributed]')",
                  file=sys.stderr)
            return 2
    try:
        checks = select(args.check)
        if args.json:
            _output_argument("--json", args.json, directory=False)
        if args.report:
            _output_argument("--report", args.report, directory=True)
        if args.mesh or args.family:
            cases = [file_case(_mesh_argument(p)) for p in args.mesh]
            cases += [family_case(_family_argument(n)) for n in args.family]
        else:
            cases = default_cases(args.quick)
        if args.parity_tol is not None and not args.parity_tol > 0:
            raise ValueError(f"--parity-tol {args.parity_tol}: must be > 0")
        for op in args.require:
            registry.lookup(op)  # ValueError naming the nearest registered name
        if not 0.0 <= args.min_coverage <= 1.0:
            raise ValueError(f"--min-coverage {args.min_coverage}: expected a fraction in 0..1")
        impl_names = list(dict.fromkeys(args.impl or DEFAULT_IMPLS))
        factories = [factory_for(n) for n in impl_names]  # validates every spec
        if args.selftest_json and not args.selftest:
            raise UsageError("--selftest-json needs --selftest")
        if args.selftest and adapters.REFERENCE not in impl_names:
            raise UsageError(f"--selftest compares each defect with clean {adapters.REFERENCE}: "
                             f"add --impl {adapters.REFERENCE}")
        if args.selftest_json:
            _output_argument("--selftest-json", args.selftest_json, directory=False)
        if args.mesh:
            _preload(cases)
    except (VerificationError, ValueError) as exc:
        print(f"refimpl-verify: error: {exc}", file=sys.stderr)
        return 2

    impls, impl_factories, setup_failures = [], [], []
    for n, factory in zip(impl_names, factories):
        try:
            impl = factory()
            registry.check_provides(impl.provides, f"--impl {n} ({impl.name})")
            if isinstance(impl, FileAdapter):
                impl.validate_all()  # every file read and checked before any check runs
            impls.append(impl)
            impl_factories.append(factory)
        except (FileAdapterError, UnknownImplementation, UnknownOperatorName) as exc:
            print(f"refimpl-verify: error: {exc}", file=sys.stderr)
            return 2
        except ImportError as exc:  # optional library not installed: reported, not a crash
            setup_failures.append(Result("adapter", "Create implementation adapter", "-", n,
                                         FAIL, "adapter protocol",
                                         message=f"not installed: {exc}"))
        except Exception as exc:  # noqa: BLE001  (a library that cannot load is a finding)
            setup_failures.append(Result("adapter", "Create implementation adapter", "-", n,
                                         FAIL, "adapter protocol",
                                         message=f"{type(exc).__name__}: {exc}"))
    reference = next((i for i in impls if i.name == adapters.REFERENCE), None)
    if reference is None:
        try:
            reference = adapters.create(adapters.REFERENCE)
        except Exception as exc:  # noqa: BLE001
            print(f"refimpl-verify: warning: no parity reference ({exc})", file=sys.stderr)

    progress = not args.no_progress and sys.stderr.isatty()
    from . import corpus

    run_impls, run_factories, keep, defects = impls, impl_factories, None, ()
    if args.selftest:
        import functools

        from .selftest import DEFECTS, DefectAdapter, defect_filter, make_defect

        defects = DEFECTS
        run_impls = impls + [DefectAdapter(d) for d in defects]
        run_factories = impl_factories + [functools.partial(make_defect, d.name) for d in defects]
        keep = defect_filter(defects, first=len(impls))

    saved_table = corpus.USE_CORPUS_TABLE[0]
    if args.no_corpus_table:
        corpus.USE_CORPUS_TABLE[0] = False
    stream_path = args.stream or (args.json + "l" if args.json else None)
    try:
        stream = _JsonLines(stream_path) if stream_path else None
    except OSError as exc:
        print(f"refimpl-verify: error: cannot write {stream_path}: {exc}", file=sys.stderr)
        return 2
    if stream is not None:
        stream(setup_failures)
    on_results = stream
    if stream is not None and defects:
        def on_results(rs):  # the defects' results belong to the self-test, not to this run
            stream([r for r in rs if not r.implementation.startswith("defect:")])
    import time

    t_run = time.perf_counter()
    try:
        results = setup_failures + run_suite(
            cases, run_impls, checks, reference=reference, quick=args.quick, progress=progress,
            workers=args.workers, factories=run_factories, study_filter=keep, mesh_filter=keep,
            reference_factory=factory_for(adapters.REFERENCE) if reference is not None else None,
            scheduler=args.scheduler, unit_timeout=args.unit_timeout or None,
            precision=args.precision, parity_tol=args.parity_tol,
            on_results=on_results)
    except SchedulerUnavailable as exc:
        print(f"refimpl-verify: error: {exc}", file=sys.stderr)
        return 2
    finally:
        corpus.USE_CORPUS_TABLE[0] = saved_table
        if stream is not None:
            stream.close()

    if defects:
        from .selftest import payload_from_results, write_outputs

        st_payload = payload_from_results(
            results, defects, quick=args.quick, workers=args.workers,
            seconds=time.perf_counter() - t_run, meshes=[c.name for c in cases],
            n_checks=len(checks))
        write_outputs(st_payload, json_path=args.selftest_json, report_dir=args.report)
        n_flagged = sum(d["flagged"] for d in st_payload["defects"])
        print(f"selftest: {n_flagged} of {len(defects)} seeded defects flagged")
        results = [r for r in results if not r.implementation.startswith("defect:")]
    cov = coverage(results, impls, checks, require=args.require,
                   min_coverage=args.min_coverage)
    results += cov
    if stream_path:
        with _JsonLines(stream_path, mode="a") as more:
            more(cov)
    options = {"quick": args.quick, "meshes": [c.name for c in cases],
               "implementations": impl_names, "checks": args.check or ["*"],
               "workers": args.workers, "unit_timeout": args.unit_timeout,
               "precision": args.precision, "corpus_table": not args.no_corpus_table,
               "parity_tol": args.parity_tol or (DEFAULT_PARITY_TOL * PRECISIONS[args.precision]
                                                 / EPS),
               "require": args.require,
               "min_coverage": args.min_coverage}
    if args.scheduler is not None:
        options["scheduler"] = args.scheduler
    if not (args.mesh or args.family):
        options["unavailable_families"] = [f.name for f in available_families(args.quick)[1]]
        options["unavailable_meshes"] = unavailable_shared(args.quick)
        if options["unavailable_meshes"]:
            print("refimpl-verify: shared meshes unavailable (not checked): "
                  + ", ".join(options["unavailable_meshes"])
                  + "; get them with `python -m refimpl.corpus fetch`", file=sys.stderr)
    payload = build_payload(results, refimpl_version=reference.version if reference else
                            "unavailable", options=options,
                            argv=["refimpl-verify", *(sys.argv[1:] if argv is None else argv)],
                            impls=impls)
    if args.json:
        write_json(payload, args.json)
    if args.junit:
        write_junit(payload, args.junit)
    if args.report:
        plots, note = write_plots(payload, args.report)
        md = write_markdown(payload, args.report, plots, note,
                            files={"JSON": args.json, "JUnit XML": args.junit})
        if note:
            print(f"refimpl-verify: {note}", file=sys.stderr)
        print(f"report: {md}")

    for impl, s in summarize(results).items():
        print(f"{impl:10s} pass {s['pass']:4d}  fail {s['fail']:4d}  skipped {s['skipped']:4d}")
    failed = [r for r in results if r.status == FAIL]
    for r in failed[:50]:
        print(f"FAIL {r.key} mesh={r.mesh} impl={r.implementation} measured={r.measured} "
              f"expected={r.expected} tol={r.tolerance} {r.message}")
    if len(failed) > 50:
        print(f"... and {len(failed) - 50} more failures")
    return 1 if failed else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

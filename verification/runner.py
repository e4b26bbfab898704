"""Runs checks over meshes × implementations and collects :class:`Result` records.

Work is cut into *units*: one per (mesh, implementation) — load the mesh, run every per-mesh
check and variant on it — and one per (study, implementation, variant). With ``workers > 1``
the units run on a :class:`concurrent.futures.ProcessPoolExecutor`; each worker process builds
its adapters once from picklable factories. With ``scheduler=ADDRESS`` the same unit function
runs on a Dask distributed cluster (``dask.distributed.Client(ADDRESS)``, imported lazily). Results are concatenated in unit order, so the
output is the same, in the same order, for any number of workers (timings aside).

An operator that an implementation does not provide — declared missing, or raising
:class:`~verification.errors.UnsupportedOperator` for this mesh (e.g. the file adapter on a mesh
its directory lacks) — yields a *skipped* result with the reason ("not provided"), never a pass.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Callable, Iterable

from .adapters.base import Implementation
from .checks import PARITY_IDS, Check, Context, Result
from .checks.base import FAIL, PASS, SKIPPED
from .corpus import MeshCase, case_from_spec
from .errors import UnsupportedOperator

LOAD_EQUATION = "TriMesh validation: oriented 2-manifold, no degenerate or duplicate faces"


def _progress_bar(total: int, enabled: bool):
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm is a soft dependency: no bar, same results
        return None
    return tqdm(total=total, file=sys.stderr, unit="unit", dynamic_ncols=True,
                disable=not enabled, leave=False)


def _run_mesh_check(ctx: Context, check: Check, case: MeshCase, impl: Implementation,
                    params: dict) -> Result | None:
    if check.id in PARITY_IDS:
        if ctx.reference is None:
            return check.skip(case.name, impl.name, params,
                              "no reference implementation available in this run")
        if impl is ctx.reference:
            return None  # parity of the reference with itself says nothing
    reason = check.applies(case, params)
    if reason is not None:
        return check.skip(case.name, impl.name, params, reason)
    for op in check.required(params):
        if not impl.supports(op):
            return check.skip(case.name, impl.name, params, impl.reason_unsupported(op))
    t0 = time.perf_counter()
    try:
        r = check.run(ctx, case, impl, params)
    except UnsupportedOperator as exc:  # not provided (for this mesh): skipped, not a pass
        r = check.skip(case.name, impl.name, params, f"not provided: {exc}")
    except Exception as exc:  # noqa: BLE001  (an implementation that raises fails the check)
        r = check.error(case.name, impl.name, params, exc)
    _not_provided([r])
    r.seconds = time.perf_counter() - t0
    ops = {op: ctx.op_seconds.get((impl.name, op)) for op in check.required(params)}
    r.details.setdefault("operator_seconds", {k: v for k, v in ops.items() if v is not None})
    return r


def _mesh_unit(ctx: Context, case: MeshCase, impl: Implementation, checks: list[Check],
               with_load: bool, *, start: int = 0, on_check=None,
               skip: frozenset = frozenset()) -> list[Result]:
    """Load ``case`` and run every per-mesh check × variant on ``impl`` (but the pairs in
    ``skip``, given as (check id, sorted params items)).

    ``start`` skips the first ``start`` (check, variant) pairs (a supervised unit resumed
    after a timeout, without its load result); ``on_check(k, check, params, out)`` is called
    before pair ``k`` runs, with the results so far (the supervisor streams them)."""
    ok = case.load()
    out: list[Result] = []
    if with_load and start == 0:
        load = Result("load", "Load and validate mesh", case.name, "suite",
                      PASS if ok else FAIL, LOAD_EQUATION, seconds=case.load_seconds,
                      details={"source": case.source, "load_options": case.load_options})
        if ok:
            load.measured = {"n_vertices": len(case.V), "n_faces": len(case.F)}
            load.message = f"nV={len(case.V)}, nF={len(case.F)}"
        else:
            load.message = case.load_error
        out.append(load)
    if not ok:
        return out
    ctx.begin_case(case)
    try:
        for k, (check, params) in enumerate(_pairs(checks, skip)):
            if k < start:
                continue
            if on_check is not None:
                on_check(k, check, params, out)
            r = _run_mesh_check(ctx, check, case, impl, params)
            if r is not None:
                out.extend(_classify([r]))
    finally:
        ctx.begin_case(None)
        case.unload()
    return _classify(out)


#: Machine-readable skip reasons (``details["skip_reason"]`` of every skipped result).
SKIP_REASONS = {
    "not_provided": "the implementation does not provide an operator the check needs (for "
                    "this mesh)",
    "no_intrinsic_entry_point": "the study needs an intrinsic (edge-length) entry point "
                                "(capability 'intrinsic')",
    "no_reference": "a parity check without a reference implementation (or with the reference "
                    "itself)",
    "not_applicable": "the check does not apply to this mesh (topology, geometry, size)",
}


def skip_reason(message: str) -> str:
    """The :data:`SKIP_REASONS` code of a skip message."""
    m = (message or "").lower()
    if "takes vertex positions only" in m:
        return "no_intrinsic_entry_point"
    if ("not provided" in m or "does not provide" in m or "gives no" in m or " lacks " in m
            or "has no mesh" in m or "not installed" in m or "not importable" in m):
        return "not_provided"
    if "reference" in m:
        return "no_reference"
    return "not_applicable"


def _classify(rs: list[Result]) -> list[Result]:
    for r in rs:
        if r.status == SKIPPED:
            r.details.setdefault("skip_reason", skip_reason(r.message))
    return rs


def _pairs(checks: list[Check], skip: frozenset = frozenset()) -> list[tuple[Check, dict]]:
    return [(c, p) for c in checks for p in c.variants()
            if not skip or (c.id, tuple(sorted(p.items()))) not in skip]


def _not_provided(rs: list[Result]) -> list[Result]:
    """Checks that catch exceptions themselves report UnsupportedOperator as a failure with
    message ``"...UnsupportedOperator: ..."``; the operator was not provided (for that mesh),
    so the honest verdict is *skipped* with that reason."""
    for r in rs:
        if r.status == FAIL and "UnsupportedOperator: " in (r.message or ""):
            r.status = SKIPPED
            r.message = "not provided: " + r.message.split("UnsupportedOperator: ", 1)[1]
    return rs


def _study_unit(ctx: Context, check: Check, impl: Implementation, params: dict) -> list[Result]:
    label = check.mesh_label(ctx.quick)
    missing = [op for op in check.required(params) if not impl.supports(op)]
    if missing:
        return _classify([check.skip(label, impl.name, params,
                                     impl.reason_unsupported(missing[0]))])
    t0 = time.perf_counter()
    try:
        rs = list(check.run_study(ctx, impl, params, progress=None))
    except UnsupportedOperator as exc:
        rs = [check.skip(label, impl.name, params, f"not provided: {exc}")]
    except Exception as exc:  # noqa: BLE001
        rs = [check.error(label, impl.name, params, exc)]
    dt = time.perf_counter() - t0
    for r in rs:
        r.seconds = dt
    return _classify(_not_provided(rs))


@dataclass(frozen=True)
class _Unit:
    kind: str            # "mesh" or "study"
    impl: int            # index into the implementation list
    case: tuple = ()     # mesh: the case spec
    case_index: int = -1  # mesh: index into the case list (serial runs use the objects)
    with_load: bool = False
    check: str = ""      # study: check id
    params: tuple = ()   # study: sorted params items
    skip: frozenset = frozenset()  # mesh: (check id, sorted params items) pairs not to run


# -- worker-process state (built once per process by _init_worker) ---------------------------
_W: dict = {}


def _init_worker(factories, ref_index, ref_factory, check_ids, quick) -> None:
    from .checks import ALL_CHECKS

    impls = [f() if f is not None else None for f in factories]
    if ref_index is not None:
        reference = impls[ref_index]
    else:
        try:
            reference = ref_factory() if ref_factory is not None else None
        except Exception:  # noqa: BLE001  (parity then skips, as in the serial run)
            reference = None
    by_id = {c.id: c for c in ALL_CHECKS}
    _W.update(impls=impls, ctx=Context(reference, quick),
              checks=[by_id[i] for i in check_ids])


def _execute(unit: _Unit, impls, ctx, checks) -> list[Result]:
    if unit.kind == "mesh" and unit.impl < 0:  # no implementation: only the load result
        return _mesh_unit(ctx, case_from_spec(unit.case), None, [], True)
    impl = impls[unit.impl]
    if unit.kind == "mesh":
        return _mesh_unit(ctx, case_from_spec(unit.case), impl,
                          [c for c in checks if c.scope == "mesh"], unit.with_load, skip=unit.skip)
    check = next(c for c in checks if c.id == unit.check and c.scope == "study")
    return _study_unit(ctx, check, impl, dict(unit.params))


def _worker(unit: _Unit) -> list[Result]:
    return _execute(unit, _W["impls"], _W["ctx"], _W["checks"])


_BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _dask_worker(unit: _Unit, token: str, initargs: tuple) -> list[Result]:
    """The unit function on a Dask worker: the same :func:`_execute` as the process pool.

    Dask has no per-process initializer for a single run, so the worker state is built on the
    first unit of run ``token`` that reaches this process and reused by the following ones
    (Dask workers are long-lived and may serve several runs). One BLAS thread, as in the local
    pool: the variables only take effect if numpy is not imported yet in the worker — Dask's
    nanny already sets them to 1 before spawning a worker (``distributed.nanny.pre-spawn-environ``).
    """
    import os

    for var in _BLAS_VARS:
        os.environ.setdefault(var, "1")
    if _W.get("token") != token:
        _W.clear()
        _init_worker(*initargs)
        _W["token"] = token
    return _worker(unit)


class SchedulerUnavailable(RuntimeError):
    """``scheduler=`` given but dask.distributed is not installed or the scheduler cannot be
    reached (the CLI reports it as a usage error, exit 2)."""


def _run_on_dask(address: str, units: list[_Unit], order: list[int], initargs: tuple,
                 results: list, bar) -> None:
    try:  # imported lazily: dask is an optional extra (refimpl[dask])
        from dask.distributed import Client, as_completed
    except ImportError as exc:
        raise SchedulerUnavailable(
            f"--scheduler needs dask.distributed (pip install 'refimpl[dask]'): {exc}") from exc
    import uuid

    token = uuid.uuid4().hex
    try:
        client = Client(address)
    except (OSError, TimeoutError, ValueError) as exc:  # unreachable or malformed address
        raise SchedulerUnavailable(
            f"cannot connect to the Dask scheduler at {address!r}: {exc}") from exc
    with client:
        [init] = client.scatter([initargs], broadcast=True)
        futures = []
        for rank, i in enumerate(order):
            # pure=False: every unit is its own task; higher priority runs first (studies).
            fut = client.submit(_dask_worker, units[i], token, init, pure=False,
                                priority=len(order) - rank, key=f"refimpl-unit-{token}-{i}")
            futures.append((fut, i))
        index = {fut.key: i for fut, i in futures}
        for fut in as_completed([f for f, _ in futures]):
            results[index[fut.key]] = fut.result()
            if bar is not None:
                bar.update(1)


def fork_available() -> bool:
    import multiprocessing

    return "fork" in multiprocessing.get_all_start_methods()


def _child(conn, run_unit, i: int, start: int) -> None:
    """Body of a supervised unit process (forked: inherits the adapters and cases)."""
    import os

    sent = [0]

    def on_check(k, check, params, out):
        conn.send(("start", k, check.id, dict(params), out[sent[0]:]))
        sent[0] = len(out)

    try:
        out = run_unit(i, start, on_check)
        conn.send(("done", out[sent[0]:]))
    except BaseException as exc:  # noqa: BLE001  (reported by the parent as a failure)
        try:
            conn.send(("crash", f"{type(exc).__name__}: {exc}"))
        except Exception:  # noqa: BLE001
            pass
    finally:
        conn.close()
        # No interpreter shutdown in the fork: atexit handlers and buffers belong to the
        # parent (and some native libraries crash at exit).
        os._exit(0)


def _supervise(units: list[_Unit], order: list[int], run_unit, failure, *, workers: int,
               timeout: float, on_results, on_unit_done) -> list[list[Result]]:
    """Run ``units`` in forked processes, at most ``workers`` at a time, each check given at
    most ``timeout`` seconds: a child that sends nothing for that long (a hang, a slow loop
    that no thread could interrupt) is killed, ``failure(i, current, message)`` records the
    verdict of the check it was running, and the unit resumes at the next check in a new
    child. A child that dies is handled the same way. ``on_results(rs)`` receives results as
    they arrive (streaming)."""
    import multiprocessing
    from multiprocessing.connection import wait

    mp = multiprocessing.get_context("fork")
    acc: list[list[Result]] = [[] for _ in units]
    pending = list(order)
    running: dict = {}  # conn -> state

    def launch(i: int, start: int) -> None:
        recv, send = mp.Pipe(duplex=False)
        proc = mp.Process(target=_child, args=(send, run_unit, i, start), daemon=True)
        proc.start()
        send.close()
        running[recv] = {"i": i, "proc": proc, "deadline": time.monotonic() + timeout,
                         "current": None}

    def add(i: int, rs: list[Result]) -> None:
        if rs:
            acc[i].extend(rs)
            on_results(rs)

    def finish(conn, st, message: str | None) -> None:
        del running[conn]
        conn.close()
        proc = st["proc"]
        if message is not None and proc.is_alive():
            proc.kill()
        proc.join()
        if message is None:
            on_unit_done()
            return
        i, cur = st["i"], st["current"]
        add(i, [failure(i, cur, message)])
        if cur is not None and units[i].kind == "mesh":
            launch(i, cur[0] + 1)  # move on: the rest of this mesh's checks
        else:
            on_unit_done()

    while pending or running:
        while pending and len(running) < workers:
            launch(pending.pop(0), 0)
        now = time.monotonic()
        wait_for = max(0.0, min(st["deadline"] for st in running.values()) - now)
        for conn in wait(list(running), timeout=wait_for):
            st = running[conn]
            try:
                msg = conn.recv()
            except (EOFError, OSError):
                st["proc"].join(timeout=5)
                finish(conn, st, f"the unit's process died (exit code {st['proc'].exitcode})")
                continue
            if msg[0] == "start":
                _, k, cid, params, rs = msg
                add(st["i"], rs)
                st["current"] = (k, cid, params)
                st["deadline"] = time.monotonic() + timeout
            elif msg[0] == "done":
                add(st["i"], msg[1])
                finish(conn, st, None)
            else:  # "crash": an exception outside any check
                finish(conn, st, msg[1])
        now = time.monotonic()
        for conn, st in list(running.items()):
            if now >= st["deadline"]:
                finish(conn, st, f"no result within {timeout:g} s")
    return acc


def run_suite(cases: Iterable[MeshCase], impls: list[Implementation], checks: list[Check], *,
              reference: Implementation | None, quick: bool,
              progress: bool = True, workers: int = 1,
              factories: list[Callable[[], Implementation]] | None = None,
              reference_factory: Callable[[], Implementation] | None = None,
              study_filter: Callable[[Check, int, dict], bool] | None = None,
              mesh_filter: Callable[[Check, int, dict], bool] | None = None,
              scheduler: str | None = None, unit_timeout: float | None = None,
              on_results: Callable[[list[Result]], None] | None = None,
              precision: str = "float64", parity_tol: float | None = None) -> list[Result]:
    """Run ``checks`` and return their results (same order for any ``workers``).

    Per-mesh checks run for each case × implementation × variant (a case is loaded in its
    unit and dropped after use; its "load" result is emitted once); studies run per
    implementation × variant. A case that fails to load yields one failed ``load`` result.
    ``workers > 1`` needs ``factories`` (picklable zero-argument callables rebuilding
    ``impls`` in the worker processes, same order) and, if ``reference`` is not among
    ``impls``, ``reference_factory``. ``study_filter(check, impl_index, params)`` may drop
    study units (the self-test skips studies that use none of a defect's operators);
    ``mesh_filter`` likewise drops (per-mesh check, variant) pairs of an implementation.
    ``scheduler`` (a Dask scheduler address) runs the same units with the same unit function
    on a ``dask.distributed`` cluster instead of local processes (``workers`` is then
    ignored; same factory requirements); raises :class:`SchedulerUnavailable` without dask.
    ``unit_timeout`` (seconds, local runs on a platform with ``fork``) runs every unit in a
    forked process under :func:`_supervise`: a check with no result within the limit fails
    with "no result within N s" and the run moves on. ``on_results(rs)`` is called with
    results as they are produced (per check when supervised, per unit otherwise), e.g. to
    stream JSON lines. ``precision``/``parity_tol`` select the tolerance profile
    (:mod:`verification.profile`) for the duration of the run (local processes inherit it;
    a Dask cluster keeps float64).
    """
    from . import profile

    saved = dict(profile._PROFILE)
    profile.set_profile(precision, parity_tol)
    try:
        return _run_suite(cases, impls, checks, reference=reference, quick=quick,
                          progress=progress, workers=workers, factories=factories,
                          reference_factory=reference_factory, study_filter=study_filter,
                          mesh_filter=mesh_filter, scheduler=scheduler, unit_timeout=unit_timeout,
                          on_results=on_results)
    finally:
        profile._PROFILE.update(saved)


def _run_suite(cases, impls, checks, *, reference, quick, progress, workers, factories,
               reference_factory, study_filter, mesh_filter, scheduler, unit_timeout, on_results):
    mesh_checks = [c for c in checks if c.scope == "mesh"]
    studies = [c for c in checks if c.scope == "study"]
    cases = list(cases) if mesh_checks else []
    skips = [frozenset() if mesh_filter is None else frozenset(
        (c.id, tuple(sorted(p.items()))) for c, p in _pairs(mesh_checks) if not mesh_filter(c, k, p))
        for k in range(len(impls))]
    units: list[_Unit] = []
    for ci, case in enumerate(cases):
        spec = case.spec if case.spec is not None else ("object", ci)
        for k in range(len(impls)):
            units.append(_Unit("mesh", k, case=spec, case_index=ci, with_load=(k == 0),
                               skip=skips[k]))
        if not impls:
            units.append(_Unit("mesh", -1, case=spec, case_index=ci, with_load=True))
    for check in studies:
        for k in range(len(impls)):
            for params in check.variants():
                if study_filter is not None and not study_filter(check, k, params):
                    continue
                units.append(_Unit("study", k, check=check.id,
                                   params=tuple(sorted(params.items()))))
    bar = _progress_bar(len(units), progress)
    results: list[list[Result]] = [[] for _ in units]

    emit = on_results or (lambda rs: None)
    if scheduler is None and unit_timeout and fork_available():
        ctx = Context(reference, quick)
        by_id = {c.id: c for c in checks}
        # Build the studies' icospheres once, before forking, so that the unit processes
        # share them instead of each rebuilding its levels.
        for c in studies:
            for fam in c.study_families(quick):
                if fam.function == "icosphere":
                    try:
                        ctx.sphere(int(fam.kwargs["level"]))
                    except Exception:  # noqa: BLE001  (the study reports it in its unit)
                        pass

        def run_unit(i, start, on_check):
            u = units[i]
            if u.kind == "mesh":
                case = cases[u.case_index]
                if u.impl < 0:
                    return _mesh_unit(ctx, case, None, [], True)
                return _mesh_unit(ctx, case, impls[u.impl], mesh_checks, u.with_load,
                                  start=start, on_check=on_check, skip=u.skip)
            check = next(c for c in studies if c.id == u.check)
            on_check(0, check, dict(u.params), [])
            return _study_unit(ctx, check, impls[u.impl], dict(u.params))

        def failure(i, current, message):
            u = units[i]
            impl = impls[u.impl].name if u.impl >= 0 else "suite"
            if current is None:  # before the first check: loading the mesh
                if u.kind == "mesh":
                    return Result("load", "Load and validate mesh", cases[u.case_index].name,
                                  "suite", FAIL, LOAD_EQUATION, message=message)
                current = (0, u.check, dict(u.params))
            check = by_id[current[1]]
            mesh = (cases[u.case_index].name if u.kind == "mesh"
                    else check.mesh_label(quick))
            return Result(check.id, check.title, mesh, impl, FAIL, check.equation,
                          message=message, params=dict(current[2]),
                          details={"unit_timeout_seconds": unit_timeout})

        def unit_done():
            if bar is not None:
                bar.update(1)

        order = sorted(range(len(units)), key=lambda i: units[i].kind != "study")
        results = _supervise(units, order if workers > 1 else list(range(len(units))),
                             run_unit, failure, workers=max(1, workers),
                             timeout=float(unit_timeout), on_results=emit,
                             on_unit_done=unit_done)
    elif scheduler is None and (workers <= 1 or len(units) <= 1):
        ctx = Context(reference, quick)
        for i, u in enumerate(units):
            if u.kind == "mesh":
                case = cases[u.case_index]
                if bar is not None:
                    bar.set_postfix_str(case.name)
                if u.impl < 0:  # no implementation: only the load result
                    results[i] = _mesh_unit(ctx, case, None, [], True)
                else:
                    results[i] = _mesh_unit(ctx, case, impls[u.impl], mesh_checks, u.with_load,
                                            skip=u.skip)
            else:
                if bar is not None:
                    bar.set_postfix_str(f"{u.check} {impls[u.impl].name} {dict(u.params)}")
                check = next(c for c in studies if c.id == u.check)
                results[i] = _study_unit(ctx, check, impls[u.impl], dict(u.params))
            emit(results[i])
            if bar is not None:
                bar.update(1)
    else:
        if factories is None or len(factories) != len(impls):
            raise ValueError("workers > 1 or scheduler needs one picklable factory per "
                             "implementation")
        if any(c.spec is None for c in cases):
            raise ValueError("workers > 1 or scheduler needs mesh cases built by "
                             "corpus.file_case/family_case")
        ref_index = next((k for k, im in enumerate(impls) if im is reference), None)
        initargs = (list(factories), ref_index, reference_factory, [c.id for c in checks], quick)
        # Big studies first (they dominate the wall time), results still stored in order.
        order = sorted(range(len(units)), key=lambda i: units[i].kind != "study")
        if scheduler is not None:
            _run_on_dask(scheduler, units, order, initargs, results, bar)
        else:
            with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker,
                                     initargs=initargs) as pool:
                futures = {pool.submit(_worker, units[i]): i for i in order}
                from concurrent.futures import as_completed

                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    emit(results[futures[fut]])
                    if bar is not None:
                        bar.update(1)
    if bar is not None:
        bar.close()
    return [r for rs in results for r in rs]


def summarize(results: list[Result]) -> dict[str, dict[str, int]]:
    """{implementation: {"pass": n, "fail": n, "skipped": n}} in order of appearance."""
    out: dict[str, dict[str, int]] = {}
    for r in results:
        s = out.setdefault(r.implementation, {PASS: 0, FAIL: 0, SKIPPED: 0})
        s[r.status] += 1
    return out


COVERAGE_EQUATION = "a run passes only if it verified something (and what --require names)"


def coverage(results: list[Result], impls: list[Implementation], checks: list[Check], *,
             require: Iterable[str] = (), min_coverage: float = 0.0) -> list[Result]:
    """Verdicts about the run itself, one set per implementation (check id ``coverage``):

    - ``coverage[what=any]``: fails if no result of the implementation passed (everything
      skipped is not a pass: e.g. a file adapter whose meshes match none of the run's);
    - ``coverage[what=OPERATOR]`` for each ``require``\\ d operator: fails unless at least one
      check that exercises it (:meth:`Check.uses`) passed;
    - ``coverage[what=floor]`` if ``min_coverage > 0``: the fraction of the operators the
      implementation provides that at least one passing check exercised, against the floor.

    The reference is included (a reference that verified nothing is as vacuous)."""
    by_id = {c.id: c for c in checks}
    passed: dict[str, set[str]] = {}
    any_pass: dict[str, int] = {}
    skipped: dict[str, int] = {}
    for r in results:
        if r.status == PASS:
            any_pass[r.implementation] = any_pass.get(r.implementation, 0) + 1
            c = by_id.get(r.check)
            if c is not None:
                passed.setdefault(r.implementation, set()).update(c.uses(r.params))
        elif r.status == SKIPPED:
            skipped[r.implementation] = skipped.get(r.implementation, 0) + 1
    out = []
    for impl in impls:
        n = impl.name
        ok_ops = passed.get(n, set())
        npass = any_pass.get(n, 0)
        out.append(Result(
            "coverage", "The run verified the implementation", "-", n,
            PASS if npass else FAIL, COVERAGE_EQUATION, measured=npass, expected=1,
            tolerance=1, comparison="ge", params={"what": "any"},
            message="" if npass else (f"nothing verified: 0 passes, {skipped.get(n, 0)} "
                                      "skipped (see the skip reasons)")))
        for op in require:
            ok = op in ok_ops
            why = ("" if ok else f"no passing check exercises {op}" + (
                f" ({impl.reason_unsupported(op)})" if not impl.supports(op) else ""))
            out.append(Result("coverage", "Required operator verified", "-", n,
                              PASS if ok else FAIL, COVERAGE_EQUATION, measured=int(ok),
                              expected=1, tolerance=1, comparison="ge",
                              params={"what": op}, message=why))
        if min_coverage > 0:
            from .adapters.registry import REGISTRY

            provided = sorted(o for o in impl.provides if o in REGISTRY and REGISTRY[o].evaluable)
            frac = (len([o for o in provided if o in ok_ops]) / len(provided)) if provided else 0.0
            missing = [o for o in provided if o not in ok_ops]
            out.append(Result(
                "coverage", "Coverage floor", "-", n,
                PASS if frac >= min_coverage else FAIL, COVERAGE_EQUATION,
                measured=round(frac, 4), expected=min_coverage, tolerance=min_coverage,
                comparison="ge", params={"what": "floor"},
                message=f"{len(provided) - len(missing)}/{len(provided)} provided operators "
                        "verified" + (f"; unverified: {', '.join(missing)}" if missing else ""),
                details={"unverified": missing}))
    return out

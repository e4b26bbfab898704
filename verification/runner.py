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
               with_load: bool) -> list[Result]:
    """Load ``case`` and run every per-mesh check × variant on ``impl``."""
    ok = case.load()
    out: list[Result] = []
    if with_load:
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
        for check in checks:
            for params in check.variants():
                r = _run_mesh_check(ctx, check, case, impl, params)
                if r is not None:
                    out.append(r)
    finally:
        ctx.begin_case(None)
        case.unload()
    return out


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
        return [check.skip(label, impl.name, params, impl.reason_unsupported(missing[0]))]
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
    return _not_provided(rs)


@dataclass(frozen=True)
class _Unit:
    kind: str            # "mesh" or "study"
    impl: int            # index into the implementation list
    case: tuple = ()     # mesh: the case spec
    case_index: int = -1  # mesh: index into the case list (serial runs use the objects)
    with_load: bool = False
    check: str = ""      # study: check id
    params: tuple = ()   # study: sorted params items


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
                          [c for c in checks if c.scope == "mesh"], unit.with_load)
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


def run_suite(cases: Iterable[MeshCase], impls: list[Implementation], checks: list[Check], *,
              reference: Implementation | None, quick: bool,
              progress: bool = True, workers: int = 1,
              factories: list[Callable[[], Implementation]] | None = None,
              reference_factory: Callable[[], Implementation] | None = None,
              study_filter: Callable[[Check, int, dict], bool] | None = None,
              scheduler: str | None = None) -> list[Result]:
    """Run ``checks`` and return their results (same order for any ``workers``).

    Per-mesh checks run for each case × implementation × variant (a case is loaded in its
    unit and dropped after use; its "load" result is emitted once); studies run per
    implementation × variant. A case that fails to load yields one failed ``load`` result.
    ``workers > 1`` needs ``factories`` (picklable zero-argument callables rebuilding
    ``impls`` in the worker processes, same order) and, if ``reference`` is not among
    ``impls``, ``reference_factory``. ``study_filter(check, impl_index, params)`` may drop
    study units (the self-test skips studies that use none of a defect's operators).
    ``scheduler`` (a Dask scheduler address) runs the same units with the same unit function
    on a ``dask.distributed`` cluster instead of local processes (``workers`` is then
    ignored; same factory requirements); raises :class:`SchedulerUnavailable` without dask.
    """
    mesh_checks = [c for c in checks if c.scope == "mesh"]
    studies = [c for c in checks if c.scope == "study"]
    cases = list(cases) if mesh_checks else []
    units: list[_Unit] = []
    for ci, case in enumerate(cases):
        spec = case.spec if case.spec is not None else ("object", ci)
        for k in range(len(impls)):
            units.append(_Unit("mesh", k, case=spec, case_index=ci, with_load=(k == 0)))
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

    if scheduler is None and (workers <= 1 or len(units) <= 1):
        ctx = Context(reference, quick)
        for i, u in enumerate(units):
            if u.kind == "mesh":
                case = cases[u.case_index]
                if bar is not None:
                    bar.set_postfix_str(case.name)
                if u.impl < 0:  # no implementation: only the load result
                    results[i] = _mesh_unit(ctx, case, None, [], True)
                else:
                    results[i] = _mesh_unit(ctx, case, impls[u.impl], mesh_checks, u.with_load)
            else:
                if bar is not None:
                    bar.set_postfix_str(f"{u.check} {impls[u.impl].name} {dict(u.params)}")
                check = next(c for c in studies if c.id == u.check)
                results[i] = _study_unit(ctx, check, impls[u.impl], dict(u.params))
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

"""Runs checks over meshes × implementations and collects :class:`Result` records."""

from __future__ import annotations

import sys
import time
from typing import Iterable

from .adapters.base import Implementation
from .checks import PARITY_IDS, Check, Context, Result
from .checks.base import FAIL, PASS, SKIPPED
from .corpus import MeshCase

LOAD_EQUATION = "TriMesh validation: oriented 2-manifold, no degenerate or duplicate faces"


def _progress_bar(total: int, enabled: bool):
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm is a soft dependency: no bar, same results
        return None
    return tqdm(total=total, file=sys.stderr, unit="check", dynamic_ncols=True,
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
    except Exception as exc:  # noqa: BLE001  (an implementation that raises fails the check)
        r = check.error(case.name, impl.name, params, exc)
    r.seconds = time.perf_counter() - t0
    ops = {op: ctx.op_seconds.get((impl.name, op)) for op in check.required(params)}
    r.details.setdefault("operator_seconds", {k: v for k, v in ops.items() if v is not None})
    return r


def run_suite(cases: Iterable[MeshCase], impls: list[Implementation], checks: list[Check], *,
              reference: Implementation | None, quick: bool,
              progress: bool = True) -> list[Result]:
    """Run ``checks`` and return their results.

    Per-mesh checks run for each case (loaded one at a time and dropped after use) × each
    implementation × each variant; studies run per implementation × variant. A case that fails
    to load yields one failed ``load`` result and nothing else.
    """
    mesh_checks = [c for c in checks if c.scope == "mesh"]
    studies = [c for c in checks if c.scope == "study"]
    # Loading a mesh is itself a check (the "load" result), but only worth its time when
    # per-mesh checks will use it.
    cases = list(cases) if mesh_checks else []
    per_case = 1 + len(impls) * sum(len(c.variants()) for c in mesh_checks)
    study_units = len(impls) * sum(len(c.variants()) * len(c.levels(quick)) for c in studies)
    bar = _progress_bar(len(cases) * per_case + study_units, progress)

    def tick(n=1):
        if bar is not None:
            bar.update(n)

    ctx = Context(reference, quick)
    results: list[Result] = []
    for case in cases:
        if bar is not None:
            bar.set_postfix_str(case.name)
        ok = case.load()
        load = Result("load", "Load and validate mesh", case.name, "suite",
                      PASS if ok else FAIL, LOAD_EQUATION, seconds=case.load_seconds,
                      details={"source": case.source, "load_options": case.load_options})
        if ok:
            load.measured = {"n_vertices": len(case.V), "n_faces": len(case.F)}
            load.message = f"nV={len(case.V)}, nF={len(case.F)}"
        else:
            load.message = case.load_error
        results.append(load)
        tick()
        if not ok:
            tick(per_case - 1)
            continue
        ctx.begin_case(case)
        for impl in impls:
            for check in mesh_checks:
                for params in check.variants():
                    r = _run_mesh_check(ctx, check, case, impl, params)
                    if r is not None:
                        results.append(r)
                    tick()
        ctx.begin_case(None)
        case.unload()

    for check in studies:
        for impl in impls:
            for params in check.variants():
                if bar is not None:
                    bar.set_postfix_str(f"{check.id} {impl.name} {params}")
                n_levels = len(check.levels(quick))
                missing = [op for op in check.required(params) if not impl.supports(op)]
                label = check.mesh_label(quick)
                if missing:
                    results.append(check.skip(label, impl.name, params,
                                              impl.reason_unsupported(missing[0])))
                    tick(n_levels)
                    continue
                t0 = time.perf_counter()
                done = [0]

                def step():
                    done[0] += 1
                    tick()

                try:
                    rs = list(check.run_study(ctx, impl, params, progress=step))
                except Exception as exc:  # noqa: BLE001
                    rs = [check.error(label, impl.name, params, exc)]
                dt = time.perf_counter() - t0
                for r in rs:
                    r.seconds = dt
                results.extend(rs)
                tick(n_levels - done[0])
    if bar is not None:
        bar.close()
    return results


def summarize(results: list[Result]) -> dict[str, dict[str, int]]:
    """{implementation: {"pass": n, "fail": n, "skipped": n}} in order of appearance."""
    out: dict[str, dict[str, int]] = {}
    for r in results:
        s = out.setdefault(r.implementation, {PASS: 0, FAIL: 0, SKIPPED: 0})
        s[r.status] += 1
    return out

"""Outputs: versioned JSON, a markdown report and PNG convergence plots.

JSON schema ``refimpl-verification/1``::

    {"schema": "refimpl-verification/1", "refimpl_version": str, "verification_version": str,
     "created": ISO-8601 UTC, "environment": {"python", "platform", "numpy", "scipy",
     "libigl", "tqdm", "matplotlib"}, "command": [argv...], "options": {...},
     "summary": {impl: {"pass", "fail", "skipped"}}, "passed": bool,
     "results": [{"check", "key", "title", "mesh", "implementation", "status", "equation",
                  "measured", "expected", "tolerance", "comparison", "message", "seconds",
                  "params", "details"}, ...],
     "implementations": {name: {"version", "description", "provides", "capabilities"}}}

``details`` may hold ``units`` (what ``measured`` is in), ``worst`` (``{"index", "elements",
"value", "reference"}``: the entry that decides the verdict and its mesh elements) and, for a
skipped result, ``skip_reason`` (see :data:`verification.runner.SKIP_REASONS`).
"""

from __future__ import annotations

import datetime as _dt
import json
import platform
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from . import SCHEMA, __version__
from .checks.base import FAIL, PASS, SKIPPED, Result
from .runner import summarize


def _pkg_version(name: str) -> str | None:
    try:
        return version(name)
    except PackageNotFoundError:
        return None


def environment() -> dict:
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "numpy": _pkg_version("numpy"),
        "scipy": _pkg_version("scipy"),
        "libigl": _pkg_version("libigl"),
        "tqdm": _pkg_version("tqdm"),
        "matplotlib": _pkg_version("matplotlib"),
    }


def implementations(impls) -> dict:
    """``{name: {"version", "description", "provides", "capabilities"}}`` of the adapters."""
    out = {}
    for im in impls:
        try:
            v = str(im.version)
        except Exception as exc:  # noqa: BLE001  (a version probe must not fail the run)
            v = f"unknown ({type(exc).__name__})"
        out[im.name] = {"version": v, "description": getattr(im, "description", ""),
                        "provides": sorted(getattr(im, "provides", ())),
                        "capabilities": sorted(getattr(im, "capabilities", ()))}
    return out


def build_payload(results: list[Result], *, refimpl_version: str, options: dict,
                  argv: list[str] | None = None, impls=()) -> dict:
    summary = summarize(results)
    return {
        "schema": SCHEMA,
        "refimpl_version": refimpl_version,
        "verification_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "environment": environment(),
        "command": list(sys.argv if argv is None else argv),
        "options": options,
        "summary": summary,
        "passed": all(r.status != FAIL for r in results),
        "results": [r.to_json() for r in results],
        "implementations": implementations(impls),
    }


def write_json(payload: dict, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return path


def _fmt(x) -> str:
    if x is None:
        return ""
    if isinstance(x, float):
        return f"{x:.3g}" if x == 0 or 1e-3 <= abs(x) < 1e4 else f"{x:.2e}"
    if isinstance(x, dict):
        return ", ".join(f"{k}={_fmt(v)}" for k, v in x.items())
    return str(x)


def _cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def _convergence_groups(payload: dict):
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in payload["results"]:
        if r["check"] == "convergence.sphere_spectrum" and "h" in r["details"]:
            groups.setdefault((r["implementation"], r["params"]["kind"]), []).append(r)
    return groups


ERROR_KEYS = ("mean_rel_error", "max_rel_error", "error", "rel_error")


def study_series(r: dict):
    """(h, err) arrays of a refinement-study result, or None. Accepts the detail layouts of
    the registered studies: ``h`` plus one of :data:`ERROR_KEYS` (a list per level)."""
    import numpy as np

    d = r.get("details") or {}
    if "h" not in d:
        return None
    for k in ERROR_KEYS:
        if k in d:
            try:
                h = np.asarray(d["h"], dtype=float)
                e = np.asarray(d[k], dtype=float)
            except (TypeError, ValueError):
                return None
            if e.ndim == 1 and len(e) == len(h) and len(h) >= 2:
                return h, e
    return None


def fit_with_residual(h, err) -> dict:
    """Least-squares slope p, intercept c of log err = p log h + c, the RMS residual of the
    fit in log space (0 for an exact power law) and the number of levels."""
    import numpy as np

    ok = (h > 0) & (err > 0) & np.isfinite(err)
    h, err = h[ok], err[ok]
    if len(h) < 2:
        return {"rate": None, "intercept": None, "rms_log_residual": None, "levels": len(h)}
    A = np.column_stack([np.log(h), np.ones(len(h))])
    (p, c), *_ = np.linalg.lstsq(A, np.log(err), rcond=None)
    res = np.log(err) - A @ np.array([p, c])
    return {"rate": float(p), "intercept": float(c),
            "rms_log_residual": float(np.sqrt(np.mean(res ** 2))), "levels": int(len(h))}


def _study_groups(payload: dict):
    groups: dict[tuple, list[dict]] = {}
    for r in payload["results"]:
        # the sphere spectrum has its own per-kind plots (convergence_sphere_*)
        if study_series(r) is None or r["check"] == "convergence.sphere_spectrum":
            continue
        params = {k: v for k, v in r["params"].items() if k not in ("l", "cluster")}
        key = (r["check"], r["implementation"], tuple(sorted(params.items())))
        groups.setdefault(key, []).append(r)
    return groups


def _reference_slope(r: dict):
    """The rate the check expects (its ``expected`` for "abs"/"ge" comparisons, else None)."""
    e = r.get("expected")
    if isinstance(e, (int, float)) and r.get("comparison") in ("abs", "ge") and e:
        return float(e)
    return None


def _safe(s: str) -> str:
    import re

    return re.sub(r"[^A-Za-z0-9_.=-]+", "_", s)


def write_plots(payload: dict, outdir: str | Path) -> tuple[list[Path], str | None]:
    """Sphere-spectrum plots (below) plus one log-log PNG per refinement study × variant, every
    implementation overlaid: error against h per series, the least-squares fit, and a
    reference line of the theoretical slope through the finest level."""
    files, note = _write_sphere_plots(payload, outdir)
    if note:
        return files, note
    groups = _study_groups(payload)
    if not groups:
        return files, None
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return files, "matplotlib is not installed: convergence plots skipped"
    import numpy as np

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    overlay: dict = {}
    for (check, impl, params), rs in sorted(groups.items()):
        overlay.setdefault((check, params), []).append((impl, rs))
    markers = "os^vD<>"
    for (check, params), per_impl in sorted(overlay.items()):
        fig, ax = plt.subplots(figsize=(6.0, 4.4))
        ref_drawn = False
        hs_all = []
        for k, (impl, rs) in enumerate(per_impl):
            for r in rs:
                h, e = study_series(r)
                hs_all.extend(h.tolist())
                fit = fit_with_residual(h, e)
                lab = ",".join(f"{a}={v}" for a, v in r["params"].items()
                               if a not in dict(params))
                name = f"{impl}{' ' + lab if lab else ''}"
                (line,) = ax.loglog(h, e, markers[k % len(markers)], fillstyle="none"
                                    if k else "full", label=None)
                if fit["rate"] is not None:
                    ax.loglog(h, np.exp(fit["intercept"]) * h ** fit["rate"], "--",
                              color=line.get_color(),
                              label=f"{name}: slope {fit['rate']:.2f}, "
                                    f"res {fit['rms_log_residual']:.1e} ({r['status']})")
                slope = _reference_slope(r)
                if slope is not None and not ref_drawn:
                    i = int(np.argmin(h))
                    ax.loglog(h, e[i] * (h / h[i]) ** slope, ":", color="k",
                              label=f"reference slope {slope:g}")
                    ref_drawn = True
        _h_ticks(ax, hs_all)
        ax.set_xlabel("mean edge length h")
        ax.set_ylabel("error")
        ps = ",".join(f"{k}={v}" for k, v in params)
        ax.set_title(f"{check} {ps}\n{', '.join(i for i, _ in per_impl)}", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
        fig.subplots_adjust(left=0.13, right=0.97, bottom=0.15, top=0.88)
        path = outdir / f"study_{_safe(check)}{'_' + _safe(ps) if ps else ''}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files.append(path)
    return files, None


def _h_ticks(ax, hs) -> None:
    """x tick labels at the levels' h only (log-axis minor labels overlap on a narrow range)."""
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

    ticks = sorted(set(float(f"{x:.2g}") for x in hs if x > 0))
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks(ticks, [f"{x:.2g}" for x in ticks], rotation=30, fontsize=7)


def _write_sphere_plots(payload: dict, outdir: str | Path) -> tuple[list[Path], str | None]:
    """One log-log PNG per mass kind, every implementation overlaid (one marker per
    implementation, one colour per cluster l): cluster-mean error vs h with the least-squares
    fit. Returns (files, note); note explains skipped plots."""
    groups = _convergence_groups(payload)
    if not groups:
        return [], None
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return [], "matplotlib is not installed: convergence plots skipped"
    import numpy as np

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    by_kind: dict[str, list] = {}
    for (impl, kind), rs in sorted(groups.items()):
        by_kind.setdefault(kind, []).append((impl, rs))
    markers = "os^vD<>"
    files = []
    for kind, per_impl in sorted(by_kind.items()):
        fig, ax = plt.subplots(figsize=(6.0, 4.4))
        colours: dict = {}
        hs_all: list[float] = []
        for k, (impl, rs) in enumerate(per_impl):
            for r in rs:
                d = r["details"]
                h = np.asarray(d["h"], dtype=float)
                err = np.asarray(d["mean_rel_error"], dtype=float)
                hs_all.extend(h.tolist())
                l = r["params"]["l"]
                colour = colours.setdefault(l, f"C{len(colours)}")
                ax.loglog(h, err, markers[k % len(markers)], color=colour,
                          fillstyle="full" if k == 0 else "none", label=None)
                rate = r["measured"]
                if isinstance(rate, float):
                    fit = np.exp(d["intercept"]) * h**rate
                    ax.loglog(h, fit, "--" if k == 0 else ":", color=colour,
                              label=f"{impl} l={l}: slope {rate:.3f} ({r['status']})")
        _h_ticks(ax, hs_all)
        ax.set_xlabel("mean edge length h")
        ax.set_ylabel("relative error of cluster mean")
        ax.set_title(f"unit-sphere spectrum, mass={kind}\n"
                     f"{', '.join(i for i, _ in per_impl)}", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
        fig.subplots_adjust(left=0.13, right=0.97, bottom=0.15, top=0.88)
        path = outdir / f"convergence_sphere_{_safe(kind)}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files.append(path)
    return files, None


def side_by_side(payload: dict) -> list[str]:
    """Markdown: one row per check key, one column per implementation; a cell counts
    pass/fail/skipped over the meshes ("3/0/1"), or says "—" if the check produced nothing."""
    impls = [i for i in payload["summary"] if i != "suite"]
    if not impls:
        return []
    cells: dict[str, dict[str, list[int]]] = {}
    for r in payload["results"]:
        if r["implementation"] not in impls:
            continue
        c = cells.setdefault(r["key"], {}).setdefault(r["implementation"], [0, 0, 0])
        c[{PASS: 0, FAIL: 1, SKIPPED: 2}[r["status"]]] += 1
    out = ["", "## Side by side (pass/fail/skipped over meshes)", "",
           "| check | " + " | ".join(impls) + " |", "|---|" + "---|" * len(impls)]
    for key in sorted(cells):
        row = []
        for i in impls:
            c = cells[key].get(i)
            if c is None:
                row.append("—")
            else:
                txt = f"{c[0]}/{c[1]}/{c[2]}"
                row.append(f"**{txt}**" if c[1] else txt)
        out.append(f"| `{_cell(key)}` | " + " | ".join(row) + " |")
    return out


def convergence_evidence(payload: dict) -> list[str]:
    """Markdown table of every refinement study: levels, fitted rate with its RMS residual
    (recomputed here from the reported h/error series), the check's verdict and tolerance."""
    rows = []
    for r in payload["results"]:
        series = study_series(r)
        if series is None:
            continue
        fit = fit_with_residual(*series)
        rows.append(f"| `{_cell(r['key'])}` | {r['implementation']} | {r['mesh']} | "
                    f"{fit['levels']} | {_fmt(fit['rate'])} | "
                    f"{_fmt(fit['rms_log_residual'])} | {_fmt(r['expected'])} "
                    f"{ {'abs': '±', 'ge': '≥', 'le': '≤'}.get(r['comparison'], '') } "
                    f"{_fmt(r['tolerance'])} | {r['status']} |")
    if not rows:
        return []
    return ["", "## Convergence evidence", "",
            "Least-squares fit of log error against log h over the levels; the residual is "
            "the RMS of the log-space residuals (0 = exact power law).", "",
            "| study | implementation | meshes | levels | fitted rate | RMS residual | "
            "expected ± tol | status |", "|---|---|---|---:|---:|---:|---|---|", *rows]


def _operators_of(r: dict) -> list[str]:
    """Registered operators the result's check exercises (empty for suite-level results)."""
    from .checks import ALL_CHECKS

    by_id = {c.id: c for c in ALL_CHECKS}
    c = by_id.get(r["check"])
    if c is None:
        return [r["params"]["what"]] if r["check"] == "coverage" and r["params"].get(
            "what") not in (None, "any", "floor") else []
    try:
        return sorted(c.uses(r["params"]))
    except (KeyError, TypeError, ValueError):
        return []


def _measured_text(r: dict) -> str:
    """"measured X, required ≤ T (units)" and the like, from the comparison."""
    unit = (r.get("details") or {}).get("units", "")
    m, e, t, c = _fmt(r["measured"]), _fmt(r["expected"]), _fmt(r["tolerance"]), r["comparison"]
    req = {"le": f"required ≤ {t}", "ge": f"required ≥ {t}", "abs": f"expected {e} ± {t}",
           "equal": f"expected {e}"}.get(c, f"expected {e}")
    return f"measured {m}, {req}" + (f" ({unit})" if unit else "")


def _worst_text(r: dict) -> str:
    w = (r.get("details") or {}).get("worst")
    if not w:
        return ""
    return (f"worst at {' × '.join(w['elements'])}: {w['value']:.17g} vs expected "
            f"{w['reference']:.17g}")


def failures_by_operator(payload: dict) -> list[str]:
    """Markdown: failures grouped by operator and implementation, each with its worst element
    and measured vs required value (with units), then the checks that *passed* on the same
    operator and implementation (which narrows the bug down)."""
    fails = [r for r in payload["results"] if r["status"] == FAIL]
    if not fails:
        return []
    passed: dict[tuple[str, str], set[str]] = {}
    for r in payload["results"]:
        if r["status"] == PASS:
            for op in _operators_of(r):
                passed.setdefault((r["implementation"], op), set()).add(r["key"])
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in fails:
        for op in _operators_of(r) or ["(suite: loading, adapters, coverage)"]:
            groups.setdefault((r["implementation"], op), []).append(r)
    out = ["", "## Failures by operator", ""]
    for (impl, op), rs in sorted(groups.items()):
        by_key: dict[str, list[dict]] = {}
        for r in rs:
            by_key.setdefault(r["key"], []).append(r)
        out += [f"### `{op}` — {impl}", ""]
        for key, krs in by_key.items():
            worst = max(krs, key=lambda r: (isinstance(r["measured"], (int, float)),
                                            r["measured"] if isinstance(
                                                r["measured"], (int, float)) else 0))
            meshes = sorted({r["mesh"] for r in krs})
            where = ", ".join(meshes[:4]) + (f" and {len(meshes) - 4} more" if len(meshes) > 4
                                             else "")
            line = f"- **fails** `{key}` on {len(meshes)} mesh(es) ({where}); worst on " \
                   f"{worst['mesh']}: {_measured_text(worst)}"
            wt = _worst_text(worst)
            if wt:
                line += f"; {wt}"
            if worst["message"]:
                line += f". {_cell(worst['message'])[:300]}"
            out.append(line)
        ok = sorted(passed.get((impl, op), set()) - set(by_key))
        if ok:
            out.append(f"- passes on the same operator: {', '.join(f'`{k}`' for k in ok)}")
        out.append("")
    return out


def write_results_table(payload: dict, outdir: str | Path) -> Path:
    """``results.md``: every result in one table (linked from report.md)."""
    lines = [
        "# All results", "",
        "| status | check | mesh | implementation | measured | expected | tolerance | "
        "equation | time (s) | note |",
        "|---|---|---|---|---:|---:|---:|---|---:|---|",
    ]
    for r in payload["results"]:
        cmp = {"le": "≤ ", "abs": "± ", "equal": "= "}.get(r["comparison"], "")
        measured = _fmt(r["measured"])
        if r["comparison"] == "abs" and isinstance(r["measured"], float):
            # 3 digits cannot show a 1e-12 deviation from 2πχ; print the deviation itself
            measured += f" (Δ {abs(r['measured'] - r['expected']):.2e})"
        lines.append(
            f"| {r['status']} | `{r['key']}` | {r['mesh']} | {r['implementation']} | "
            f"{_cell(measured)} | {_cell(_fmt(r['expected']))} | "
            f"{cmp}{_fmt(r['tolerance'])} | {_cell(r['equation'])} | {r['seconds']:.3f} | "
            f"{_cell(r['message'])} |")
    path = Path(outdir) / "results.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def write_junit(payload: dict, path: str | Path) -> Path:
    """JUnit XML for CI systems: one ``<testsuite>`` per implementation, one ``<testcase>``
    per result (classname = check id, name = key @ mesh), ``<failure>`` / ``<skipped>`` with
    the measured value and the message."""
    import xml.etree.ElementTree as ET

    root = ET.Element("testsuites", name="refimpl-verification")
    totals = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0, "time": 0.0}
    by_impl: dict[str, list[dict]] = {}
    for r in payload["results"]:
        by_impl.setdefault(r["implementation"], []).append(r)
    versions = payload.get("implementations", {})
    for impl, rs in by_impl.items():
        n_f = sum(r["status"] == FAIL for r in rs)
        n_s = sum(r["status"] == SKIPPED for r in rs)
        t = sum(float(r["seconds"] or 0.0) for r in rs)
        suite = ET.SubElement(root, "testsuite", name=impl, tests=str(len(rs)),
                              failures=str(n_f), errors="0", skipped=str(n_s),
                              time=f"{t:.3f}", timestamp=str(payload.get("created", "")))
        props = ET.SubElement(suite, "properties")
        ET.SubElement(props, "property", name="version",
                      value=str(versions.get(impl, {}).get("version", "")))
        for r in rs:
            tc = ET.SubElement(suite, "testcase", classname=r["check"],
                               name=f"{r['key']} @ {r['mesh']}",
                               time=f"{float(r['seconds'] or 0.0):.3f}")
            if r["status"] == FAIL:
                f = ET.SubElement(tc, "failure", message=(r["message"] or _measured_text(r))[:500],
                                  type=r["check"])
                f.text = f"{_measured_text(r)}\n{_worst_text(r)}\n{r['equation']}"
            elif r["status"] == SKIPPED:
                ET.SubElement(tc, "skipped", message=(r["message"] or "")[:500])
        totals["tests"] += len(rs)
        totals["failures"] += n_f
        totals["skipped"] += n_s
        totals["time"] += t
    for k, v in totals.items():
        root.set(k, f"{v:.3f}" if k == "time" else str(v))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
    return path


def _link(path: str | Path, outdir: Path) -> str:
    """A markdown link target for ``path`` relative to the report's folder (posix, with
    spaces and parentheses escaped)."""
    import os
    from urllib.parse import quote

    rel = os.path.relpath(Path(path).resolve(), outdir.resolve())
    return quote(Path(rel).as_posix(), safe="/._-~=,+")


def write_markdown(payload: dict, outdir: str | Path, plots: list[Path] = (),
                   plot_note: str | None = None,
                   files: dict[str, str | Path] | None = None) -> Path:
    """``outdir/report.md`` (and ``results.md``). Every file it names is a relative link:
    the plots, ``results.md`` and ``files`` ({label: path}, e.g. the ``--json`` and
    ``--junit`` outputs of the same run)."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    env = payload["environment"]
    lines = [
        "# refimpl verification report",
        "",
        f"- verdict: **{'PASS' if payload['passed'] else 'FAIL'}**",
        f"- created {payload['created']}, schema `{payload['schema']}`, refimpl "
        f"{payload['refimpl_version']}, verification {payload['verification_version']}",
        f"- python {env['python']}, numpy {env['numpy']}, scipy {env['scipy']}, "
        f"libigl {env['libigl']}",
        f"- command: `{' '.join(payload['command'])}`",
        "",
        "## Summary",
        "",
        "| implementation | pass | fail | skipped |",
        "|---|---:|---:|---:|",
    ]
    versions = payload.get("implementations", {})
    for impl, s in payload["summary"].items():
        v = versions.get(impl, {}).get("version")
        lines.append(f"| {impl}{f' ({v})' if v else ''} | {s[PASS]} | {s[FAIL]} | "
                     f"{s[SKIPPED]} |")
    lines += side_by_side(payload)
    lines += convergence_evidence(payload)
    lines += failures_by_operator(payload)
    table = write_results_table(payload, outdir)
    others = "".join(f"; {label}: [{Path(p).name}]({_link(p, outdir)})"
                     for label, p in (files or {}).items() if p)
    lines += ["", "## Results", "",
              f"Every result (status, measured, expected, tolerance, equation, time) is in "
              f"[{table.name}]({_link(table, outdir)}), next to this file"
              + (others or "; machine-readable: the JSON (`--json`)") + "."]
    groups = _convergence_groups(payload)
    if groups:
        lines += ["", "## Convergence: unit-sphere spectrum", "",
                  "Relative error of the mean of cluster l (multiplicity 2l+1) against "
                  "l(l+1), per refinement level; the rate is the least-squares slope of "
                  "log error against log h. l = 1 is shown for information (superconvergent "
                  "with lumped masses) and not asserted.", ""]
        for (impl, kind), rs in sorted(groups.items()):
            d0 = rs[0]["details"]
            head = "| level | nV | h | " + " | ".join(
                [f"l={r['params']['l']}" for r in rs]) + " | l=1 (info) | solve (s) |"
            lines += [f"### {impl}, mass = {kind}", "", head,
                      "|" + "---:|" * (5 + len(rs))]
            for i, lev in enumerate(d0["levels"]):
                errs = " | ".join(f"{r['details']['mean_rel_error'][i]:.3e}" for r in rs)
                lines.append(f"| {lev} | {d0['n_vertices'][i]} | {d0['h'][i]:.4g} | {errs} | "
                             f"{d0['l1_mean_rel_error'][i]:.2e} | "
                             f"{d0['solve_seconds'][i]:.2f} |")
            rates = " | ".join(
                f"{_fmt(r['measured'])} ({r['status']})" for r in rs)
            lines.append(f"| **rate** | | | {rates} | | |")
            lines.append("")
        for p in plots:
            if p.name.startswith("convergence_sphere_"):
                lines.append(f"![{p.stem}]({_link(p, outdir)})")
        if plot_note:
            lines.append(f"_Note: {plot_note}_")
    study_plots = [p for p in plots if p.name.startswith("study_")]
    if study_plots:
        lines += ["", "## Refinement-study plots", "",
                  "Dots: measured error per level; dashed: least-squares fit; dotted: the "
                  "theoretical slope through the finest level.", ""]
        lines += [f"![{p.stem}]({_link(p, outdir)})" for p in study_plots]
    selftest = outdir / "selftest.md"
    if selftest.is_file():  # written by `selftest --report DIR` into the same directory
        lines += ["", selftest.read_text(encoding="utf-8").replace("# Self-test", "## Self-test", 1)]
    path = outdir / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path

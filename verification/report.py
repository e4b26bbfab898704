"""Outputs: versioned JSON, a markdown report and PNG convergence plots.

JSON schema ``refimpl-verification/1``::

    {"schema": "refimpl-verification/1", "refimpl_version": str, "verification_version": str,
     "created": ISO-8601 UTC, "environment": {"python", "platform", "numpy", "scipy",
     "libigl", "tqdm", "matplotlib"}, "command": [argv...], "options": {...},
     "summary": {impl: {"pass", "fail", "skipped"}}, "passed": bool,
     "results": [{"check", "key", "title", "mesh", "implementation", "status", "equation",
                  "measured", "expected", "tolerance", "comparison", "message", "seconds",
                  "params", "details"}, ...]}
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


def build_payload(results: list[Result], *, refimpl_version: str, options: dict,
                  argv: list[str] | None = None) -> dict:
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
        if study_series(r) is None:
            continue
        params = {k: v for k, v in r["params"].items() if k != "l"}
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
    """Sphere-spectrum plots (below) plus one log-log PNG per refinement study × implementation
    × variant: error against h per series, the least-squares fit, and a reference line of the
    theoretical slope through the finest level."""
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
    for (check, impl, params), rs in sorted(groups.items()):
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        ref_drawn = False
        for r in rs:
            h, e = study_series(r)
            fit = fit_with_residual(h, e)
            lab = ",".join(f"{k}={v}" for k, v in r["params"].items() if k not in dict(params))
            (line,) = ax.loglog(h, e, "o")
            if fit["rate"] is not None:
                ax.loglog(h, np.exp(fit["intercept"]) * h ** fit["rate"], "--",
                          color=line.get_color(),
                          label=f"{lab or 'fit'}: slope {fit['rate']:.2f}, "
                                f"res {fit['rms_log_residual']:.1e} ({r['status']})")
            slope = _reference_slope(r)
            if slope is not None and not ref_drawn:
                i = int(np.argmin(h))
                ax.loglog(h, e[i] * (h / h[i]) ** slope, ":", color="k",
                          label=f"reference slope {slope:g}")
                ref_drawn = True
        ax.set_xlabel("mean edge length h")
        ax.set_ylabel("error")
        ps = ",".join(f"{k}={v}" for k, v in params)
        ax.set_title(f"{check} {ps}\n{impl}", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = outdir / f"study_{_safe(check)}_{_safe(impl)}{'_' + _safe(ps) if ps else ''}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files.append(path)
    return files, None


def _write_sphere_plots(payload: dict, outdir: str | Path) -> tuple[list[Path], str | None]:
    """One log-log PNG per (implementation, mass kind): cluster-mean error vs h for each l,
    with the least-squares fit. Returns (files, note); note explains skipped plots."""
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
    files = []
    for (impl, kind), rs in sorted(groups.items()):
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        for r in rs:
            d = r["details"]
            h = np.asarray(d["h"], dtype=float)
            err = np.asarray(d["mean_rel_error"], dtype=float)
            (line,) = ax.loglog(h, err, "o", label=None)
            rate = r["measured"]
            if isinstance(rate, float):
                fit = np.exp(d["intercept"]) * h**rate
                ax.loglog(h, fit, "--", color=line.get_color(),
                          label=f"l={r['params']['l']}: slope {rate:.3f} ({r['status']})")
        ax.set_xlabel("mean edge length h")
        ax.set_ylabel("relative error of cluster mean")
        ax.set_title(f"unit-sphere spectrum, {impl}, mass={kind}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = outdir / f"convergence_sphere_{impl}_{kind}.png"
        fig.savefig(path, dpi=110)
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


def write_markdown(payload: dict, outdir: str | Path, plots: list[Path] = (),
                   plot_note: str | None = None) -> Path:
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
    for impl, s in payload["summary"].items():
        lines.append(f"| {impl} | {s[PASS]} | {s[FAIL]} | {s[SKIPPED]} |")
    lines += side_by_side(payload)
    lines += convergence_evidence(payload)
    failures = [r for r in payload["results"] if r["status"] == FAIL]
    if failures:
        lines += ["", "## Failures", ""]
        for r in failures:
            lines.append(f"- `{r['key']}` on {r['mesh']} ({r['implementation']}): measured "
                         f"{_fmt(r['measured'])}, expected {_fmt(r['expected'])} "
                         f"± {_fmt(r['tolerance'])}. {_cell(r['message'])}")
    lines += [
        "",
        "## Results",
        "",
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
                lines.append(f"![{p.stem}]({p.name})")
        if plot_note:
            lines.append(f"_Note: {plot_note}_")
    study_plots = [p for p in plots if p.name.startswith("study_")]
    if study_plots:
        lines += ["", "## Refinement-study plots", "",
                  "Dots: measured error per level; dashed: least-squares fit; dotted: the "
                  "theoretical slope through the finest level.", ""]
        lines += [f"![{p.stem}]({p.name})" for p in study_plots]
    selftest = outdir / "selftest.md"
    if selftest.is_file():  # written by `selftest --report DIR` into the same directory
        lines += ["", selftest.read_text(encoding="utf-8").replace("# Self-test", "## Self-test", 1)]
    path = outdir / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path

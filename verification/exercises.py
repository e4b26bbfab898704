"""Grading one course exercise: a student's module as one more implementation.

:class:`ModuleImplementation` wraps a student module (the starter ``exercises.py`` of
``python -m refimpl.course build``) in the adapter protocol of :mod:`.adapters.base`: each
canonical operator is one of the module's functions. :class:`ExerciseImplementation` routes the
operators of the exercise being graded to the student and every other operator to refimpl, so
that a mistake in one exercise cannot cost points in another.

An exercise is graded by every property check of the suite (not the parity checks, not the
intrinsic flat-torus studies) that uses one of its operators, run on the quick generated
families (no mesh corpus needed) and the quick refinement studies. Each check id weighs the
same; its share of the points is the fraction of its results (meshes × variants) that pass.
A check that cannot apply to a mesh (e.g. needs a closed surface) does not count; a function
that raises ``NotImplementedError`` scores 0 on every check, never "skipped".
"""

from __future__ import annotations

import importlib.util
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .adapters.base import (FACE_CONNECTION_OPERATORS, OPERATORS, VERTEX_OPERATORS,
                            Implementation)
from .adapters.registry import REGISTRY
from .adapters.dec import DEC_OPERATORS
from .checks.base import FAIL, PASS, SKIPPED, Context, Result

ALL_OPERATORS = frozenset(OPERATORS) | frozenset(DEC_OPERATORS)
STUDENT = "student"


class CheckTimeout(BaseException):
    """Raised by the alarm when one check exceeds its time limit (a BaseException so that
    the checks' own ``except Exception`` cannot swallow it)."""


def load_module(path: str | Path, name: str = "student_exercises"):
    """Import the student's module from a file (its errors propagate to the caller)."""
    path = Path(path)
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {path}")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


class ModuleImplementation(Implementation):
    """A module of plain functions (``galerkin_mass(V, F)``, ``d0(V, F)``, ...: the names of
    :data:`refimpl.course.catalog.EXERCISES`) in the adapter protocol. A missing function
    raises ``NotImplementedError`` like an unimplemented one: it is graded 0, not skipped."""

    name = STUDENT
    description = "a student's exercises module"

    def __init__(self, module):
        self.module = module
        self.provides = ALL_OPERATORS

    def _f(self, fname):
        f = getattr(self.module, fname, None)
        if f is None:
            raise NotImplementedError(f"the module defines no function {fname}()")
        return f

    def mass_matrix(self, V, F, kind):
        if kind == "galerkin":
            return self._f("galerkin_mass")(V, F)
        return self._f("lumped_mass")(V, F, kind)

    def vertex_operator(self, V, F, name, n):
        if name == "vertex_face_curvature":
            return self._f("vertex_face_curvature")(V, F)
        return self._f(f"vertex_{name}")(V, F, n)

    def face_connection_operator(self, V, F, name, n):
        if name == "vertex_holonomy":
            return self._f("face_vertex_holonomy")(V, F)
        return self._f(f"face_{name}")(V, F, n)


def _module_call(method: str, function: str):
    def call(self, V, F, *args):
        return self._f(function)(V, F, *args)

    call.__name__ = method
    return call


#: Adapter method -> the student module's function, where the call is passed on unchanged.
MODULE_FUNCTIONS = {
    **{m: m for m in ("cotan_laplacian", "angle_defect", "euler_characteristic", "genus",
                      "n_boundary_loops", "n_components", "face_gradient", "cr_gradient",
                      "cr_laplacian", "cr_mass_matrix")},
    "dec_d0": "d0", "dec_d1": "d1", "dec_star0": "star0", "dec_star1": "star1",
    "dec_star2": "star2",
}
for _method, _function in MODULE_FUNCTIONS.items():
    setattr(ModuleImplementation, _method, _module_call(_method, _function))


class ExerciseImplementation(Implementation):
    """``student`` for the operators in ``operators``, refimpl for every other one."""

    name = STUDENT

    def __init__(self, student: Implementation, operators):
        from .adapters.refimpl_adapter import RefimplAdapter

        self.student = student
        self.operators = frozenset(operators)
        self.ref = RefimplAdapter()
        self.provides = frozenset(self.ref.provides) | frozenset(DEC_OPERATORS)
        self.description = f"student for {', '.join(sorted(self.operators))}, refimpl otherwise"

    def _to(self, op):
        return self.student if op in self.operators else self.ref

    def face_field_indices(self, V, F, field, n):
        return self._to(_OPERATOR_OF.get(("face_field_indices", (n,)))).face_field_indices(
            V, F, field, n)


#: (adapter method, its arguments after V, F) -> the canonical operator name (the registry's
#: ``method``/``args``), so that a call is routed by the operator it evaluates.
_OPERATOR_OF = {(op.method, op.args): name for name, op in REGISTRY.items()}


def _routed_call(method: str):
    def call(self, V, F, *args):
        return getattr(self._to(_OPERATOR_OF.get((method, args))), method)(V, F, *args)

    call.__name__ = method
    return call


for _method in sorted({op.method for op in REGISTRY.values() if op.evaluable}):
    setattr(ExerciseImplementation, _method, _routed_call(_method))


# --------------------------------------------------------------------------- selection
def uses(check, params) -> set[str]:
    """Every canonical operator a check variant evaluates (as declared by the check)."""
    ops = set(check.required(params)) | set(getattr(check, "operators", ()))
    ops |= set(getattr(check, "OPS", ())) | set(getattr(check, "dec_ops", ()))
    if "star" in params:
        ops.add(params["star"])
    return ops


def exercise_checks(ex) -> list[tuple[object, list[dict]]]:
    """(check, variants) of the suite's property checks that use one of ``ex.operators``."""
    from .checks import DEFAULT_CHECKS, PARITY_IDS

    out = []
    for c in DEFAULT_CHECKS:
        if c.id in PARITY_IDS or c.id.startswith(("parity.", "flat_torus.")):
            continue
        vs = [p for p in c.variants() if uses(c, p) & set(ex.operators)]
        if vs:
            out.append((c, vs))
    return out


def grading_cases():
    """The quick generated families (embedded ones): graded meshes need no corpus."""
    from .corpus import available_families, family_case

    return [family_case(f) for f in available_families(quick=True)[0]]


# --------------------------------------------------------------------------- grading
@dataclass
class Graded:
    id: str
    title: str
    points: float
    max_points: int
    feedback: list[str] = field(default_factory=list)
    checks: list[dict] = field(default_factory=list)
    seconds: float = 0.0

    def to_json(self) -> dict:
        return {"id": self.id, "title": self.title, "points": self.points,
                "max_points": self.max_points, "feedback": self.feedback,
                "checks": self.checks, "seconds": round(self.seconds, 3)}


def _tetra():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], dtype=np.int64)
    return V, F


def unimplemented(student: Implementation, ex) -> list[str]:
    """Functions of ``ex`` that raise NotImplementedError (probed on a tetrahedron; any other
    error is left to the checks, which report it)."""
    V, F = _tetra()
    out = []
    for op in ex.operators:
        try:
            student.evaluate(op, V, F) if not op.startswith("dec_") else _dec_eval(student, op, V, F)
        except NotImplementedError as exc:
            out.append(str(exc) or op)
        except Exception:  # noqa: BLE001  (a wrong answer or crash is for the checks to grade)
            pass
    return sorted(set(out))


def _dec_eval(impl, op, V, F):
    from .adapters.dec import evaluate_dec

    return evaluate_dec(impl, op, V, F)


def _describe(r: Result) -> str:
    where = f"on {r.mesh}"
    if r.message and r.measured is None:
        return f"{r.title} {where}: {r.message}"
    tol = r.tolerance
    rel = {"le": "≤", "ge": "≥", "abs": "±", "equal": "="}.get(r.comparison, "vs")
    want = (f"expected {r.expected} ± {tol}" if r.comparison == "abs" else
            f"expected {rel} {tol}" if r.comparison in ("le", "ge") else f"expected {r.expected}")
    extra = f" ({r.message})" if r.message else ""
    return f"{r.title} fails {where}: measured {_short(r.measured)}, {want}{extra}"


def _short(x):
    if isinstance(x, float):
        return f"{x:.3g}"
    if isinstance(x, dict):
        return "{" + ", ".join(f"{k}: {_short(v)}" for k, v in list(x.items())[:4]) + "}"
    return repr(x)[:80]


def _with_alarm(seconds, fn):
    def handler(signum, frame):
        raise CheckTimeout(f"time limit of {seconds:g} s exceeded")

    old = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        return fn()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def grade_exercise(ex, student: Implementation, *, check_seconds: float = 20.0) -> Graded:
    """Run every check of ``ex`` on ``student`` (refimpl for the other operators)."""
    t0 = time.perf_counter()
    g = Graded(ex.id, ex.title, 0.0, ex.points)
    missing = unimplemented(student, ex)
    if missing:
        g.feedback = [f"not implemented: {m}" for m in missing]
        g.feedback.append(f"0 / {ex.points}: every function of {ex.id} "
                          f"({', '.join(f + '()' for f in ex.functions)}) must be implemented")
        g.seconds = time.perf_counter() - t0
        return g
    impl = ExerciseImplementation(student, ex.operators)
    ctx = Context(reference=None, quick=True)
    cases = grading_cases()
    for c in cases:
        c.load()
    per_check: list[tuple[str, int, int]] = []
    for check, variants in exercise_checks(ex):
        results: list[Result] = []
        for params in variants:
            if check.scope == "study":
                results += _run_study(ctx, check, impl, params, check_seconds)
                continue
            for case in cases:
                if check.applies(case, params) is not None:
                    continue
                ctx.begin_case(case)
                results.append(_run_mesh(ctx, check, case, impl, params, check_seconds))
                ctx.begin_case(None)
        counted = [r for r in results if r.status != SKIPPED or _student_skip(r)]
        if not counted:
            continue
        passed = sum(r.status == PASS for r in counted)
        per_check.append((check.id, passed, len(counted)))
        g.checks.append({"check": check.id, "title": check.title, "equation": check.equation,
                         "passed": passed, "total": len(counted)})
        for r in counted:
            if r.status != PASS:
                g.feedback.append(_describe(r))
    if per_check:
        share = ex.points / len(per_check)
        g.points = round(sum(share * p / n for _, p, n in per_check), 2)
    if not g.feedback:
        g.feedback.append(f"all {sum(n for *_, n in per_check)} checks pass")
    g.seconds = time.perf_counter() - t0
    return g


def _student_skip(r: Result) -> bool:
    # The exercise adapter provides every operator, so a "not provided" skip can only come from
    # the student (an UnsupportedOperator raised by their code): graded as a failure.
    if r.status == SKIPPED and "not provided" in (r.message or ""):
        r.status = FAIL
        return True
    return False


def _run_mesh(ctx, check, case, impl, params, limit) -> Result:
    from .errors import UnsupportedOperator

    try:
        return _with_alarm(limit, lambda: check.run(ctx, case, impl, params))
    except CheckTimeout as exc:
        return check.error(case.name, impl.name, params, exc)
    except UnsupportedOperator as exc:
        return check.error(case.name, impl.name, params, exc)
    except Exception as exc:  # noqa: BLE001  (student code that raises fails the check)
        return check.error(case.name, impl.name, params, exc)


def _run_study(ctx, check, impl, params, limit) -> list[Result]:
    label = check.mesh_label(True)
    try:
        return _with_alarm(limit, lambda: list(check.run_study(ctx, impl, params, progress=None)))
    except CheckTimeout as exc:
        return [check.error(label, impl.name, params, exc)]
    except Exception as exc:  # noqa: BLE001
        return [check.error(label, impl.name, params, exc)]


def defect_student(name: str) -> Implementation:
    """A "student" whose every answer is refimpl's except the operators corrupted by the seeded
    defect ``name`` of :mod:`verification.selftest` (the grader's own tests grade these)."""
    from .selftest import DEFECTS_BY_NAME, make_defect

    return ExerciseImplementation(make_defect(name), DEFECTS_BY_NAME[name].operators)

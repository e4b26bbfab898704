"""Result records, the Check base class and the run context shared by all checks."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar, Iterable

import numpy as np

from ..adapters.base import Implementation
from ..corpus import MeshCase

PASS, FAIL, SKIPPED = "pass", "fail", "skipped"
EPS = float(np.finfo(np.float64).eps)

from ..profile import (DEFAULT_PARITY_TOL, PRECISIONS, eps, parity_tol,  # noqa: E402,F401
                       precision, scaled, set_profile)


@dataclass
class Result:
    """One verdict: a check applied to one mesh (or study) and one implementation.

    ``measured``/``expected``/``tolerance`` are JSON scalars; ``comparison`` says how they were
    compared: ``"equal"`` (integers, exact), ``"abs"`` (|measured − expected| ≤ tolerance),
    ``"le"`` (measured ≤ tolerance; measured is already a relative error) or ``"ge"``.
    """

    check: str
    title: str
    mesh: str
    implementation: str
    status: str
    equation: str
    measured: Any = None
    expected: Any = None
    tolerance: Any = None
    comparison: str = ""
    message: str = ""
    seconds: float = 0.0
    params: dict = field(default_factory=dict)
    details: dict = field(default_factory=dict)

    @property
    def key(self) -> str:
        """Check id with its parameters, e.g. ``parity.mass_matrix[kind=galerkin]``."""
        if not self.params:
            return self.check
        return self.check + "[" + ",".join(f"{k}={v}" for k, v in self.params.items()) + "]"

    def to_json(self) -> dict:
        d = asdict(self)
        d["key"] = self.key
        return _jsonable(d)


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else repr(x)  # JSON has no inf/nan
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def compare(measured, expected, tolerance, comparison: str) -> bool:
    if comparison == "equal":
        return measured == expected
    m = float(measured)
    if not math.isfinite(m):
        return False
    if comparison == "abs":
        return abs(m - float(expected)) <= float(tolerance)
    if comparison == "le":
        return m <= float(tolerance)
    if comparison == "ge":
        return m >= float(tolerance)
    raise ValueError(f"unknown comparison {comparison!r}")


class Context:
    """What a check may use besides the mesh and the implementation under test.

    ``reference`` is the parity reference adapter (refimpl) or ``None``. Operator values are
    cached per (implementation, operator) for the current mesh, so the several checks that use
    one Laplacian evaluate it once; ``op_seconds`` records how long each evaluation took.
    """

    def __init__(self, reference: Implementation | None, quick: bool):
        self.reference = reference
        self.quick = quick
        self._case: MeshCase | None = None
        self._cache: dict[tuple[str, str], Any] = {}
        self.op_seconds: dict[tuple[str, str], float] = {}
        self._spheres: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def sphere(self, level: int) -> tuple[np.ndarray, np.ndarray]:
        """(V, F) of ``refimpl.families.icosphere(level)``, built once per run."""
        if level not in self._spheres:
            from ..corpus import family_case, icosphere_family

            case = family_case(icosphere_family(level))
            if not case.load():
                raise RuntimeError(f"cannot build icosphere({level}): {case.load_error}")
            self._spheres[level] = (case.V, case.F)
        return self._spheres[level]

    def begin_case(self, case: MeshCase | None) -> None:
        self._case = case
        self._cache.clear()
        self.op_seconds.clear()

    def op(self, impl: Implementation, operator: str):
        """``impl.evaluate(operator, V, F)`` on the current mesh, cached; exceptions propagate
        (and are cached too, so a crashing operator is not re-run by every check)."""
        key = (impl.name, operator)
        if key not in self._cache:
            case = self._case
            t0 = time.perf_counter()
            try:
                self._cache[key] = (True, impl.evaluate(operator, case.V, case.F))
            except Exception as exc:  # noqa: BLE001
                self._cache[key] = (False, exc)
            self.op_seconds[key] = time.perf_counter() - t0
        ok, value = self._cache[key]
        if not ok:
            raise value
        return value


class Check:
    """Base class. ``scope`` is ``"mesh"`` (run per mesh × implementation through
    :meth:`run`) or ``"study"`` (run once per implementation through :meth:`run_study`,
    generating its own meshes, e.g. a refinement sequence)."""

    id: ClassVar[str]
    title: ClassVar[str]
    equation: ClassVar[str]
    scope: ClassVar[str] = "mesh"
    # Canonical operators the check needs; used by --list and for skip decisions.
    operators: ClassVar[tuple[str, ...]] = ()
    # What ``measured`` is measured in (shown in the report next to the value).
    units: ClassVar[str] = ""

    def variants(self) -> list[dict]:
        """Parameter sets the check runs with (e.g. one per mass kind); one result each."""
        return [{}]

    def applies(self, case: MeshCase, params: dict) -> str | None:
        """``None`` if the check applies to ``case``, else the reason it is skipped."""
        return None

    def required(self, params: dict) -> tuple[str, ...]:
        return self.operators

    def uses(self, params: dict) -> frozenset[str]:
        """Registered operators this check exercises with ``params`` (for ``--require`` and
        the coverage floor): :meth:`required` plus the DEC operators the check resolves
        itself (``dec_ops``/``OPS``)."""
        from ..adapters.registry import REGISTRY

        ops = set(self.required(params)) | set(getattr(self, "dec_ops", ())) | set(
            getattr(self, "OPS", ()))
        return frozenset(o for o in ops if o in REGISTRY)

    def study_families(self, quick: bool) -> list:
        """The (V, F) meshes a study evaluates operators on, as corpus ``Family`` records
        (default: the icosphere levels of a study labelled ``icosphere-…``); the golden
        export writes them so that a file implementation can be run on the studies."""
        if self.scope != "study" or not hasattr(self, "levels"):
            return []
        if not self.mesh_label(quick).startswith("icosphere-"):
            return []
        from ..corpus import icosphere_family

        return [icosphere_family(lv) for lv in self.levels(quick) if isinstance(lv, int)]

    def run(self, ctx: Context, case: MeshCase, impl: Implementation, params: dict) -> Result:
        raise NotImplementedError(f"{type(self).__name__} is a study; use run_study")

    def run_study(self, ctx: Context, impl: Implementation, params: dict,
                  progress=None) -> Iterable[Result]:
        raise NotImplementedError(f"{type(self).__name__} is a per-mesh check; use run")

    # -- helpers -------------------------------------------------------------------------
    def make(self, mesh: str, impl: str, params: dict, *, measured, expected, tolerance,
             comparison: str, message: str = "", details: dict | None = None) -> Result:
        status = PASS if compare(measured, expected, tolerance, comparison) else FAIL
        details = dict(details or {})
        if self.units:
            details.setdefault("units", self.units)
        return Result(self.id, self.title, mesh, impl, status, self.equation, measured,
                      expected, tolerance, comparison, message, 0.0, dict(params), details)

    def skip(self, mesh: str, impl: str, params: dict, reason: str) -> Result:
        return Result(self.id, self.title, mesh, impl, SKIPPED, self.equation,
                      message=reason, params=dict(params))

    def error(self, mesh: str, impl: str, params: dict, exc: BaseException) -> Result:
        return Result(self.id, self.title, mesh, impl, FAIL, self.equation,
                      message=f"{type(exc).__name__}: {exc}", params=dict(params))


def facts(case):
    """The topology a check decides applicability on: ``case.facts`` (corpus table or computed
    from the mesh, :class:`~verification.corpus.MeshCase`), or ``case.expected`` for a
    minimal case object that only carries that."""
    return case.facts if hasattr(case, "facts") else getattr(case, "expected", None)


def max_row_nnz(A) -> int:
    return int(np.diff(A.indptr).max()) if A.shape[0] else 0


def max_abs(A) -> float:
    return float(abs(A).max()) if A.nnz else 0.0

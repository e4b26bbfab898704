"""Tolerance profiles: the precision an implementation declares (``--precision``) and the
tolerances derived from it (``--parity-tol``). Process-global: set once per run by the CLI
(forked unit processes inherit it)."""

from __future__ import annotations

import numpy as np

EPS = float(np.finfo(np.float64).eps)

#: Machine epsilon (2 × unit roundoff) of each precision an implementation may declare.
PRECISIONS: dict[str, float] = {"float64": EPS, "float32": float(np.finfo(np.float32).eps)}
DEFAULT_PARITY_TOL = 1e-12  # float64 profile
_PROFILE: dict = {"precision": "float64", "parity_tol": None}


def set_profile(precision: str = "float64", parity_tol: float | None = None) -> None:
    """Select the tolerance profile of a run (``--precision``, ``--parity-tol``).

    Every ε-scaled bound of the checks (identities, closed forms, DEC identities, Gauss–Bonnet,
    flat-torus identities) uses :func:`eps`, the machine epsilon of the declared precision;
    the fixed float64 tolerances (parity 1e-12, face-operator identities 1e-12 / 1e-10,
    holonomy 1e-12) are scaled by ``eps() / ε_float64`` (:func:`scaled`); ``parity_tol``
    overrides the parity tolerance. Convergence-rate tolerances do not depend on it.
    Under ``float32`` adapters may return float32 / complex64 matrices (upcast after
    validation); under ``float64`` such a result is an error."""
    if precision not in PRECISIONS:
        raise ValueError(f"unknown precision {precision!r}; expected one of "
                         f"{', '.join(PRECISIONS)}")
    if parity_tol is not None and not parity_tol > 0:
        raise ValueError(f"parity tolerance must be > 0, got {parity_tol}")
    _PROFILE.update(precision=precision, parity_tol=parity_tol)


def precision() -> str:
    return _PROFILE["precision"]


def eps() -> float:
    """Machine epsilon of the declared precision (float64: 2.2e-16, float32: 1.2e-7)."""
    return PRECISIONS[_PROFILE["precision"]]


def scaled(tol: float) -> float:
    """A tolerance stated for float64, scaled to the declared precision."""
    return tol * eps() / EPS


def parity_tol() -> float:
    """Parity tolerance: ``--parity-tol`` if given, else 1e-12 scaled to the precision."""
    t = _PROFILE["parity_tol"]
    return float(t) if t is not None else scaled(DEFAULT_PARITY_TOL)


def parity_tol_explicit() -> bool:
    """True if ``--parity-tol`` was given: that tolerance then applies to every entry, with no
    relaxation by the conditioning of the elements (:mod:`verification.checks.parity`)."""
    return _PROFILE["parity_tol"] is not None




def accepts(dtype, canonical: str) -> bool:
    """True if a result of ``dtype`` may stand for the ``canonical`` dtype under the profile
    (float32 / complex64 are accepted only under ``float32``)."""
    dtype = np.dtype(dtype)
    if dtype == np.dtype(canonical):
        return True
    if _PROFILE["precision"] == "float32":
        return (canonical, dtype.name) in {("float64", "float32"), ("complex128", "complex64")}
    return False

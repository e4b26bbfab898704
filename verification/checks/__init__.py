"""Registry of checks. A new check module defines ``CHECKS = [...]`` and is listed here.

Per-mesh checks (``scope == "mesh"``) run for every mesh × implementation × variant; studies
(``scope == "study"``) build their own meshes (e.g. refinement sequences) and run per
implementation × variant. Parity checks compare against the reference implementation.
Checks with ``opt_in = True`` (the ``findings.*`` studies) are not part of the default selection
(no ``--check``, ``--quick``, ``selftest``); they run only when a ``--check`` pattern matches
their id, e.g. ``--check 'findings.*'``.
"""

from __future__ import annotations

import fnmatch

from . import closed_form, convergence, edge, face, identities, parity, topology, vertex
from . import exact, face_connection, findings, flat_torus, intrinsic
from .base import FAIL, PASS, SKIPPED, Check, Context, Result

ALL_CHECKS: list[Check] = [
    *topology.CHECKS,
    *identities.CHECKS,
    *parity.CHECKS,
    *convergence.CHECKS,
    *face.CHECKS,
    *face_connection.CHECKS,
    *edge.CHECKS,
    *vertex.CHECKS,
    *closed_form.CHECKS,
    *flat_torus.CHECKS,
    *intrinsic.CHECKS,
    *findings.CHECKS,
    *exact.CHECKS,
]

# The default selection: every check that is not opt-in.
DEFAULT_CHECKS: list[Check] = [c for c in ALL_CHECKS if not getattr(c, "opt_in", False)]

PARITY_IDS = frozenset(c.id for c in [*parity.CHECKS, *face.PARITY_CHECKS, *edge.PARITY_CHECKS])


def select(patterns: list[str] | None) -> list[Check]:
    """Checks whose id matches any of the shell-style ``patterns`` (if none given: every
    check except the opt-in ones, :data:`DEFAULT_CHECKS`)."""
    if not patterns:
        return list(DEFAULT_CHECKS)
    chosen = [c for c in ALL_CHECKS if any(fnmatch.fnmatchcase(c.id, p) for p in patterns)]
    if not chosen:
        raise ValueError(f"no check matches {patterns}; see --list")
    return chosen


__all__ = ["ALL_CHECKS", "DEFAULT_CHECKS", "FAIL", "PARITY_IDS", "PASS", "SKIPPED", "Check", "Context",
           "Result", "select"]

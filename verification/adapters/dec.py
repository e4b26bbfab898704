"""DEC operators (notes Part II) in the adapter protocol.

The operators — ``dec_d0``, ``dec_d1``, ``dec_star0[circumcentric|barycentric]``,
``dec_star1[circumcentric|barycentric]``, ``dec_star2`` — are declared with their shapes,
signs and units in :mod:`verification.adapters.registry` (part ``"dec"``), like every other
operator. An adapter provides them as methods ``dec_d0(V, F)``, ``dec_d1(V, F)``,
``dec_star0(V, F, kind)``, ``dec_star1(V, F, kind)``, ``dec_star2(V, F)`` and lists the names
in its ``provides``. The two helpers below work on any object with ``name``, ``provides`` and
those methods (an :class:`~verification.adapters.base.Implementation` or a duck-typed test
double).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from . import registry
from .registry import STAR_KINDS  # noqa: F401  (re-exported)

DEC_OPERATORS: tuple[str, ...] = registry.names("dec")


def canonical_edges(F: np.ndarray) -> np.ndarray:
    """(nE, 2) canonical edges of ``F``: sorted pairs ``i < j``, lexicographic order."""
    return registry.canonical_edges(F)


def supports_dec(impl, operator: str) -> bool:
    """True if ``impl`` lists the DEC ``operator`` in its ``provides``."""
    return operator in getattr(impl, "provides", ())


def evaluate_dec(impl, operator: str, V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    """Evaluate a canonical DEC operator of ``impl`` and validate it (registry)."""
    if operator not in DEC_OPERATORS:
        raise ValueError(f"unknown DEC operator {operator!r}; expected one of {DEC_OPERATORS}")
    return registry.evaluate(impl, operator, V, F,
                             supported=lambda op: supports_dec(impl, op))

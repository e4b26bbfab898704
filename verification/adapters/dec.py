"""DEC operators (notes Part II) in the adapter protocol: names, conventions, validation.

Canonical DEC operators (name -> value); edges are the canonical edges of ``F`` (sorted pairs
``i < j`` in lexicographic order, :func:`canonical_edges`),
faces CCW seen from outside:

``dec_d0``      (nE, nV) CSR, ``(d0 f)_e = f_j − f_i`` for e = (i, j), entries ±1.
``dec_d1``      (nF, nE) CSR, ``(d1 c)_t`` = circulation of c around t counter-clockwise:
                +1 where t walks e from i to j, −1 where it walks j -> i.
``dec_star0[circumcentric]``  (nV, nV) diagonal, signed Voronoi dual areas (area units).
``dec_star0[barycentric]``    (nV, nV) diagonal, a third of the one-ring area.
``dec_star1[circumcentric]``  (nE, nE) diagonal, ``|e*|/|e| = (cot α + cot β)/2``.
``dec_star1[barycentric]``    (nE, nE) diagonal, ``2 a_e/|e|²`` (a_e a third of the areas
                of the faces at e).
``dec_star2``   (nF, nF) diagonal, ``1/|t|``.

An adapter provides them either as methods named like the operator with the bracket replaced
(``dec_star0(V, F, kind)``, ``dec_star1(V, F, kind)``) and listed in its ``provides``, or, for
refimpl, through the bridge below (kept here so that the refimpl adapter file stays as the
verification author wrote it). :func:`evaluate_dec` validates shape, type and dtype.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..errors import AdapterOutputError, UnsupportedOperator

STAR_KINDS = ("circumcentric", "barycentric")


def canonical_edges(F: np.ndarray) -> np.ndarray:
    """(nE, 2) canonical edges of ``F``: sorted pairs ``i < j``, lexicographic order."""
    F = np.asarray(F, dtype=np.int64)
    pairs = np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 2), axis=1)
    return np.unique(pairs, axis=0)
DEC_OPERATORS: tuple[str, ...] = (
    "dec_d0", "dec_d1",
    *(f"dec_star0[{k}]" for k in STAR_KINDS),
    *(f"dec_star1[{k}]" for k in STAR_KINDS),
    "dec_star2",
)


class _RefimplDEC:
    """refimpl's DEC operators (refimpl.edge), reached through the refimpl adapter's mesh."""

    def __init__(self, adapter):
        import refimpl.edge as edge

        self._adapter = adapter
        self._edge = edge
        self.provides = frozenset(DEC_OPERATORS)

    def dec_d0(self, V, F):
        return self._edge.d0(self._adapter.mesh(V, F))

    def dec_d1(self, V, F):
        return self._edge.d1(self._adapter.mesh(V, F))

    def dec_star0(self, V, F, kind):
        return self._edge.star0(self._adapter.mesh(V, F), kind)

    def dec_star1(self, V, F, kind):
        return self._edge.star1(self._adapter.mesh(V, F), kind)

    def dec_star2(self, V, F):
        return self._edge.star2(self._adapter.mesh(V, F))


def dec_provider(impl):
    """The object whose methods give ``impl``'s DEC operators, or None."""
    if any(op in getattr(impl, "provides", ()) for op in DEC_OPERATORS) and hasattr(impl, "dec_d0"):
        return impl
    if getattr(impl, "name", None) == "refimpl":
        try:
            return _RefimplDEC(impl)
        except ImportError:
            return None
    return None


def supports_dec(impl, operator: str) -> bool:
    p = dec_provider(impl)
    return p is not None and operator in p.provides


def evaluate_dec(impl, operator: str, V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
    """Evaluate a canonical DEC operator of ``impl`` and validate it."""
    if operator not in DEC_OPERATORS:
        raise ValueError(f"unknown DEC operator {operator!r}; expected one of {DEC_OPERATORS}")
    p = dec_provider(impl)
    if p is None or operator not in p.provides:
        raise UnsupportedOperator(impl.name, operator, f"{impl.name} does not provide {operator}")
    nV, nF, nE = V.shape[0], F.shape[0], len(canonical_edges(F))
    if "[" in operator:
        base, kind = operator[:-1].split("[")
        A = getattr(p, base)(V, F, kind)
    else:
        base = operator
        A = getattr(p, operator)(V, F)
    shape = {"dec_d0": (nE, nV), "dec_d1": (nF, nE), "dec_star0": (nV, nV),
             "dec_star1": (nE, nE), "dec_star2": (nF, nF)}[base]
    if not sp.issparse(A):
        raise AdapterOutputError(f"{impl.name}.{operator} returned {type(A).__name__}, "
                                 "not scipy.sparse")
    if A.shape != shape:
        raise AdapterOutputError(f"{impl.name}.{operator} has shape {A.shape}, expected {shape}")
    if A.dtype != np.float64:
        raise AdapterOutputError(f"{impl.name}.{operator} has dtype {A.dtype}, expected float64")
    return sp.csr_matrix(A)

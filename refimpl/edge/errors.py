"""Typed errors of the edge-based (DEC) operators."""

from __future__ import annotations

import numpy as np

__all__ = ["EdgeFormError", "FormShapeError", "IndefiniteHodgeStarError", "SingularDesignError",
           "FreeNullSpaceError"]


class EdgeFormError(ValueError):
    """Base class of the errors raised by :mod:`refimpl.edge`."""


class FormShapeError(EdgeFormError):
    """A discrete form (or a field sample) has the wrong shape, dtype or non-finite entries."""


class IndefiniteHodgeStarError(EdgeFormError):
    """A diagonal Hodge star is not what the operation needs: an inverse (entries zero to
    rounding) or an inner product (entries <= 0, or a harmonic Gram matrix Hᵀ⋆1H that is not
    positive definite). For the circumcentric stars this happens on non-Delaunay meshes (an
    interior edge with cot α + cot β <= 0, a boundary edge with an angle >= 90° opposite it);
    ``indices`` lists the offending elements. Remedies: the intrinsic Delaunay triangulation of
    the same surface (:func:`refimpl.intrinsic_delaunay`), on which the circumcentric stars of
    interior edges are positive, or ``kind="barycentric"`` (always positive)."""

    def __init__(self, message: str, indices=()):
        self.indices = np.asarray(indices, dtype=np.int64)
        super().__init__(message)


class SingularDesignError(EdgeFormError):
    """The design system M + Zᵀ W Z is singular: the constraints do not see every harmonic
    field of the chosen boundary condition (its null space), so the optimum is not unique."""


class FreeNullSpaceError(SingularDesignError):
    """A ``boundary="free"`` design (:func:`refimpl.edge.design`) is not unique: the energy
    of Eq. 17 with refimpl's free condition has exact null directions that the constraints
    (rows with weight > 0) leave undetermined.

    Theory (measured in ``tests/test_edge_free_boundary.py``): on a component with boundary,
    genus g and b boundary loops, the stacked operator ``[d1; D]`` has nF + nV = nE + χ
    rows for nE unknowns, so its null space has dimension at least −χ = 2g + b − 2; these
    null fields are closed (``d1 c = 0``) and represent independent cohomology classes
    (discrete harmonic fields with a free boundary). Flat components with the circumcentric
    stars add the 2 parallel fields; symmetric meshes may add symmetry-forced null vectors.

    Attributes: ``null_vectors`` (nE, k) float, ⋆1-agnostic Euclidean-orthonormal basis of
    the undetermined directions (edge values, canonical orientation); ``components`` (k,)
    int, the connected component holding most of each vector; ``eigenvalues`` (k,) their
    Rayleigh quotients ``vᵀ K v`` relative to ‖K‖∞; ``largest_edges`` (k,) int, the edge
    where each vector is largest (an edge constraint there determines it)."""

    def __init__(self, message: str, null_vectors=None, components=(), eigenvalues=(),
                 largest_edges=()):
        self.null_vectors = (np.zeros((0, 0)) if null_vectors is None
                             else np.asarray(null_vectors, dtype=np.float64))
        self.components = np.asarray(components, dtype=np.int64)
        self.eigenvalues = np.asarray(eigenvalues, dtype=np.float64)
        self.largest_edges = np.asarray(largest_edges, dtype=np.int64)
        super().__init__(message)

"""Typed errors of the edge-based (DEC) operators."""

from __future__ import annotations

__all__ = ["EdgeFormError", "FormShapeError", "IndefiniteHodgeStarError", "SingularDesignError"]


class EdgeFormError(ValueError):
    """Base class of the errors raised by :mod:`refimpl.edge`."""


class FormShapeError(EdgeFormError):
    """A discrete form (or a field sample) has the wrong shape, dtype or non-finite entries."""


class IndefiniteHodgeStarError(EdgeFormError):
    """A diagonal Hodge star has entries <= 0, so it is not an inner product and cannot be
    inverted. For the circumcentric ⋆1 this happens on non-Delaunay meshes (an interior edge
    with cot α + cot β <= 0, a boundary edge with an angle >= 90° opposite it); ``indices``
    lists the offending elements. Use ``kind="barycentric"`` (always positive) or a Delaunay
    remesh."""

    def __init__(self, message: str, indices=()):
        import numpy as np

        self.indices = np.asarray(indices, dtype=np.int64)
        super().__init__(message)


class SingularDesignError(EdgeFormError):
    """The design system M + Zᵀ W Z is singular: the constraints do not see every harmonic
    field of the chosen boundary condition (its null space), so the optimum is not unique."""

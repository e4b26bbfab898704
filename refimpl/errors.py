"""Typed errors raised when a mesh is not a valid input surface.

Every error is a :class:`MeshError` (itself a :class:`ValueError`). Each carries

* ``element``: which kind of element is at fault (``"vertex"``, ``"edge"``, ``"face"``, or
  ``None`` when the whole array is malformed), and
* ``indices``: an int64 array with the offending element indices (for edges: pairs of vertex
  indices, shape (k, 2), since an invalid mesh has no canonical edge numbering yet).

The message names the first few offenders so that a user can find them in a viewer.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "MeshError",
    "EmptyMeshError",
    "ArrayShapeError",
    "NonFiniteVertexError",
    "FaceIndexError",
    "RepeatedVertexFaceError",
    "ZeroAreaFaceError",
    "DuplicateFaceError",
    "NonManifoldEdgeError",
    "NonManifoldVertexError",
    "UnreferencedVertexError",
    "NonOrientableError",
    "InconsistentOrientationError",
    "EdgeLengthError",
    "TriangleInequalityError",
    "IntrinsicMeshError",
    "MeshParseError",
    "MeshScaleError",
]

_SHOW = 8  # how many offenders a message lists before eliding


class MeshError(ValueError):
    """Base class: the input is not a valid oriented manifold triangle mesh."""

    element: str | None = None

    def __init__(self, message: str, indices=(), element: str | None = None):
        self.indices = np.asarray(indices, dtype=np.int64)
        if element is not None:
            self.element = element
        super().__init__(message)

    @classmethod
    def listing(cls, what: str, indices, element: str | None = None, detail: str = ""):
        """Build an error whose message lists the offending ``indices`` (elided after a few)."""
        idx = np.asarray(indices, dtype=np.int64)
        n = len(idx)
        if idx.ndim == 2:
            shown = ", ".join(f"({a}, {b})" for a, b in idx[:_SHOW].tolist())
        else:
            shown = ", ".join(str(i) for i in idx[:_SHOW].tolist())
        more = f", ... ({n - _SHOW} more)" if n > _SHOW else ""
        kind = element if element is not None else cls.element
        noun = {"vertex": "vertices", "edge": "edges", "face": "faces"}.get(kind, "elements")
        msg = f"{n} {what}: {noun} {shown}{more}"
        if detail:
            msg += f". {detail}"
        return cls(msg, idx, element)


class EmptyMeshError(MeshError):
    """The mesh has no vertices or no faces."""


class ArrayShapeError(MeshError):
    """``V`` is not (nV, 3) real, or ``F`` is not (nF, 3) integer."""


class NonFiniteVertexError(MeshError):
    """A vertex coordinate is NaN or infinite."""

    element = "vertex"


class FaceIndexError(MeshError):
    """A face refers to a vertex index that is negative or >= nV."""

    element = "face"


class RepeatedVertexFaceError(MeshError):
    """A face uses the same vertex twice (a topologically degenerate triangle)."""

    element = "face"


class ZeroAreaFaceError(MeshError):
    """A face has zero area (collinear or coincident corners) up to rounding."""

    element = "face"


class DuplicateFaceError(MeshError):
    """Two faces use the same three vertices (in any order)."""

    element = "face"


class NonManifoldEdgeError(MeshError):
    """An edge is shared by more than two faces. ``indices`` holds vertex pairs (k, 2)."""

    element = "edge"


class NonManifoldVertexError(MeshError):
    """A vertex whose incident faces form more than one fan (a pinch point)."""

    element = "vertex"


class UnreferencedVertexError(MeshError):
    """A vertex used by no face. Pass ``remove_unreferenced=True`` to drop such vertices."""

    element = "vertex"


class NonOrientableError(MeshError):
    """A connected component admits no consistent orientation (e.g. a Moebius strip).

    ``indices`` holds the faces of the non-orientable components.
    """

    element = "face"


class InconsistentOrientationError(MeshError):
    """Orientable, but some adjacent faces disagree on orientation.

    ``indices`` holds the interior edges (vertex pairs, shape (k, 2)) that both neighbouring
    faces traverse in the same direction; ``faces_to_flip`` holds the smallest set of faces
    whose reversal fixes the orientation (what ``repair_orientation=True`` would flip).
    """

    element = "edge"

    faces_to_flip: np.ndarray = np.empty(0, dtype=np.int64)


class EdgeLengthError(MeshError):
    """Edge lengths of an intrinsic mesh (:meth:`refimpl.TriMesh.from_lengths`) that are not
    finite and positive, or that do not match the mesh's edges. ``indices`` holds the
    offending edges as vertex pairs (k, 2)."""

    element = "edge"


class TriangleInequalityError(MeshError):
    """Faces of an intrinsic mesh whose three edge lengths violate (or attain, giving a
    degenerate triangle) the triangle inequality, so no Euclidean triangle has them."""

    element = "face"


class IntrinsicMeshError(MeshError):
    """A quantity that needs an embedding in R^3 (vertex positions, normals, tangent frames in
    world coordinates, world-vector conversions) was asked of an intrinsic mesh, which is
    defined by its edge lengths only (:meth:`refimpl.TriMesh.from_lengths`). Raised instead
    of returning anything, since no correct value exists. ``what`` names the quantity."""

    what: str = ""

    def __init__(self, what: str):
        self.what = what
        super().__init__(
            f"{what} needs vertex positions, but this mesh is intrinsic (defined by edge "
            "lengths only, TriMesh.from_lengths): only metric quantities (lengths, areas, "
            "angles, cotangents, dual areas, angle defects) and operators built from them exist")


def _show(found) -> str:
    """A short printable rendering of the offending bytes (never more than a token's worth)."""
    if isinstance(found, (bytes, bytearray, memoryview)):
        raw = bytes(found)
        text = repr(raw[:32])[1:] + ("..." if len(raw) > 32 else "")
        return text
    return str(found)


class MeshParseError(MeshError):
    """A mesh file does not follow its format (see :func:`refimpl.io.read_mesh`).

    ``file`` names the file, ``line`` (1-based, text formats) or ``offset`` (0-based byte,
    binary formats and headers) where reading stopped, ``expected`` what the format requires
    there and ``found`` what is there instead (a token at most, never more of the file).
    """

    def __init__(self, file, expected: str, found=None, *, line: int | None = None,
                 offset: int | None = None):
        self.file = str(file)
        self.expected = expected
        self.found = None if found is None else _show(found)
        self.line = None if line is None else int(line)
        self.offset = None if offset is None else int(offset)
        where = (f"line {self.line}" if self.line is not None else
                 f"byte {self.offset}" if self.offset is not None else "")
        msg = f"{self.file}{': ' + where if where else ''}: expected {expected}"
        if self.found is not None:
            msg += f", found {self.found}"
        super().__init__(msg)


class MeshScaleError(MeshError):
    """Faces whose squared edge lengths or area are outside the range in which the operators
    can be evaluated in float64 (edge lengths beyond about 5.8e76 or below about 2.4e-77, see
    :func:`refimpl.validation.out_of_range_faces`): the input is valid, but its metric
    would over- or underflow. Rescaling the input fixes it, since every operator is
    homogeneous in the unit of length. Degenerate faces are reported as such (:class:`ZeroAreaFaceError`,
    :class:`TriangleInequalityError`) at every scale, before this check."""

    element = "face"

"""refimpl: literate reference implementation of tangent vector field operators on triangle
meshes, after the SIGGRAPH Asia 2015 course notes *Vector Field Processing on Triangle Meshes*.

The top level holds the mesh, its typed errors and the scalar operators; the three
representations are the subpackages :mod:`refimpl.face` (notes Part I, chapter 01),
:mod:`refimpl.edge` (Part II, chapter 02) and :mod:`refimpl.vertex` (Part III, chapter 03);
:mod:`refimpl.intrinsic` flips any mesh to its intrinsic Delaunay triangulation, where the
circumcentric operators exist.
"""

from . import edge, face, intrinsic, vertex
from .errors import (ArrayShapeError, DuplicateFaceError, EdgeLengthError, EmptyMeshError,
                     FaceIndexError, InconsistentOrientationError, IntrinsicMeshError, MeshError,
                     MeshParseError, MeshScaleError, NonFiniteVertexError, NonManifoldEdgeError,
                     NonManifoldVertexError, NonOrientableError, RepeatedVertexFaceError,
                     TriangleInequalityError, UnreferencedVertexError, ZeroAreaFaceError)
from .intrinsic import intrinsic_delaunay
from .mesh import TriMesh
from .scalar import cotan_laplacian, mass_matrix

__version__ = "0.1.0"

__all__ = [
    "TriMesh", "cotan_laplacian", "mass_matrix", "intrinsic_delaunay", "__version__",
    "face", "edge", "vertex", "intrinsic",
    "MeshError", "EmptyMeshError", "ArrayShapeError", "NonFiniteVertexError", "FaceIndexError",
    "RepeatedVertexFaceError", "ZeroAreaFaceError", "DuplicateFaceError", "NonManifoldEdgeError",
    "NonManifoldVertexError", "UnreferencedVertexError", "NonOrientableError",
    "InconsistentOrientationError", "EdgeLengthError", "TriangleInequalityError",
    "IntrinsicMeshError", "MeshParseError", "MeshScaleError",
]

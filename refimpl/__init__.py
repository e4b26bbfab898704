"""refimpl: literate reference implementation of tangent vector field operators on triangle
meshes, after the SIGGRAPH Asia 2015 course notes *Vector Field Processing on Triangle Meshes*.
"""

from .errors import *  # noqa: F401,F403  (the typed MeshError hierarchy is public API)
from .errors import MeshError
from .mesh import TriMesh

from .scalar import cotan_laplacian, mass_matrix

__version__ = "0.1.0"

__all__ = ["TriMesh", "MeshError", "cotan_laplacian", "mass_matrix", "__version__"]

from . import face  # noqa: E402,F401  (face-based fields, notes Part I; chapter 01)
from . import vertex  # noqa: E402,F401  (vertex-based fields, notes Part III; chapter 03)
from . import edge  # noqa: E402,F401  (edge-based fields / DEC, notes Part II; chapter 02)
from . import intrinsic  # noqa: E402,F401  (intrinsic Delaunay flips: circumcentric operators on any mesh)
from .intrinsic import intrinsic_delaunay  # noqa: E402,F401

__all__ += ["intrinsic_delaunay"]

"""Vertex-based tangent fields (notes Part III): geodesic-polar vertex frames, the discrete
connection, the continuous basis Ψ_i, the mass matrix and Bochner Laplacian of n-direction
fields (and its ∂ / ∂̄ parts), the smoothest field, singularity indices, and design: exact
prescribed singularities with per-singularity orientation on any genus by a trivial connection
(Crane, Desbrun, Schröder 2010) in :mod:`.design`, and the notes' soft eigen-design (§4.3) in
:mod:`.eigen_design`.

See ``chapters/03_vertex_based.py`` for the derivation and conventions.
"""

from .connection import (corner_edge_angles, edge_transport, face_curvature,
                         half_edge_transport, rescale_factors, wrap_angle)
from .design import (DesignError, HomologyGenerators, IndexSumError,
                     SingularitySpecError, TrivialConnection, UnrepresentableSingularityError,
                     connection_adjustment, design, homology_generators, parallel_field,
                     singularity_orientation, stroke_alignment_error, trivial_connection,
                     vertex_path)
from .eigen_design import eigen_design
from .frames import vertex_to_world, world_to_vertex
from .index import index_numerators, singularity_index
from .operators import (connection_laplacian, element_integrals, mass_matrix,
                        operators, smoothest_field)

__all__ = [
    "rescale_factors", "corner_edge_angles", "half_edge_transport", "edge_transport",
    "face_curvature", "wrap_angle", "mass_matrix", "connection_laplacian", "smoothest_field",
    "element_integrals", "operators", "vertex_to_world", "world_to_vertex", "singularity_index",
    "index_numerators", "design", "connection_adjustment", "stroke_alignment_error",
    "trivial_connection", "TrivialConnection", "homology_generators", "HomologyGenerators",
    "parallel_field", "singularity_orientation", "vertex_path", "DesignError", "SingularitySpecError",
    "IndexSumError", "UnrepresentableSingularityError", "eigen_design",
]

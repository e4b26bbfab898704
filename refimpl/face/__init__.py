"""Face-based (piecewise-constant) tangent vector fields: notes Part I.

§1–§4 — :mod:`.frames` (encoding, Eq. 7), :mod:`.gradients` (hat / Crouzeix–Raviart
gradients, J, A), :mod:`.operators` (Eq. 8–12), :mod:`.hodge` (Eq. 13–14, harmonic fields,
boundary conditions, unified bases), :mod:`.laplacian` (Eq. 15); derivations and pictures in
``chapters/01_face_based.py``.

§5–§6 — :mod:`.connection` (discrete Levi-Civita connection on dual edges, transport,
holonomy, tree–cotree generators), :mod:`.rosy` (n-RoSy and polyvector fields, matching,
singularity indices, smoothest n-direction fields), :mod:`.trivial` (trivial connections,
Crane et al. 2010); explained in ``chapters/01_face_connections.py``.
"""

from .frames import (FaceFieldError, FieldShapeError, NonFiniteFieldError, NonTangentFieldError,
                     BoundaryConditionError, check_face_field, tangent_projection, to_frame,
                     from_frame, to_complex, from_complex, rotate, frame_basis, face_mass,
                     frame_mass, inner_product, norm)
from .gradients import (hat_gradients, cr_gradients, gradient_operator, cr_gradient_operator,
                        rotation_operator, rotated_gradient_operator, cr_rotated_gradient_operator,
                        averaging_operator, gradient, cr_gradient)
from .hodge import (BOUNDARY_CONDITIONS, HodgeDecomposition, HodgeDecomposer, hodge_decomposition,
                    harmonic_basis, harmonic_dimension, measured_harmonic_dimension,
                    unified_bases_leftover_dimension, edge_components)
from .laplacian import de_rham_laplacian, de_rham_energy
from .operators import (divergence_edge, curl_edge, divergence_vertex, curl_vertex, cr_laplacian,
                        cr_mass_matrix, edge_areas, vertex_areas)

from .connection import (FaceConnectionError, interior_edges, dual_incidence, vertex_incidence,
                         levi_civita_connection, transport, transport_path, vertex_holonomy,
                         holonomy_residual, DualGenerators, dual_generators, cycle_holonomy,
                         wrap_angle)
from .rosy import (SingularFieldError, check_symmetry, to_power, from_power, rosy_vectors,
                   polyvector_from_roots, polyvector_roots, rosy_to_polyvector,
                   polyvector_transport, polyvector_smoothness, rosy_matching, polyvector_matching,
                   deviation_angles, index_numerators, singularity_index, boundary_winding,
                   dual_edge_weights, nfield_energy, smoothest_field, nfield_spectrum)
from .trivial import (SingularityError, IndexSumError, UnrepresentableSingularityError,
                      TrivialConnection, trivial_connection, trivial_connection_solve)

__all__ = [
    "FaceFieldError", "FieldShapeError", "NonFiniteFieldError", "NonTangentFieldError",
    "BoundaryConditionError", "check_face_field", "tangent_projection", "to_frame", "from_frame",
    "to_complex", "from_complex", "rotate", "frame_basis", "face_mass", "frame_mass",
    "inner_product", "norm", "hat_gradients", "cr_gradients", "gradient_operator",
    "cr_gradient_operator", "rotation_operator", "rotated_gradient_operator",
    "cr_rotated_gradient_operator", "averaging_operator", "gradient", "cr_gradient",
    "divergence_edge", "curl_edge", "divergence_vertex", "curl_vertex", "cr_laplacian",
    "cr_mass_matrix", "edge_areas", "vertex_areas", "BOUNDARY_CONDITIONS", "HodgeDecomposition",
    "HodgeDecomposer", "hodge_decomposition", "harmonic_basis", "harmonic_dimension",
    "measured_harmonic_dimension", "unified_bases_leftover_dimension", "edge_components",
    "de_rham_laplacian", "de_rham_energy", "FaceConnectionError", "interior_edges",
    "dual_incidence", "vertex_incidence", "levi_civita_connection", "transport", "transport_path",
    "vertex_holonomy", "holonomy_residual", "DualGenerators", "dual_generators", "cycle_holonomy",
    "wrap_angle", "SingularFieldError", "check_symmetry", "to_power", "from_power", "rosy_vectors",
    "polyvector_from_roots", "polyvector_roots", "rosy_to_polyvector", "polyvector_transport",
    "polyvector_smoothness", "rosy_matching", "polyvector_matching", "deviation_angles",
    "index_numerators", "singularity_index", "boundary_winding", "dual_edge_weights",
    "nfield_energy", "smoothest_field", "nfield_spectrum", "SingularityError", "IndexSumError",
    "UnrepresentableSingularityError", "TrivialConnection", "trivial_connection",
    "trivial_connection_solve",
]

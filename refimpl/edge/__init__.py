"""Edge-based vector fields: discrete 1-forms and discrete exterior calculus (notes Part II).

``d0, d1, star0, star1, star2, delta1, delta2`` (:mod:`.dec`); the 1-form Hodge Laplacian
(:mod:`.laplacian`, Eq. 17–18); the de Rham map (:mod:`.derham`); Whitney interpolation
(:mod:`.whitney`, Eq. 16); the Hodge decomposition and harmonic bases (:mod:`.hodge`,
Eq. 19); the design method of Fisher et al. 2007 (:mod:`.design`, §4).
"""

from .dec import STAR_KINDS, d0, d1, delta1, delta2, star0, star1, star2
from .derham import de_rham
from .design import (Constraints, Design, boundary_edge_frames, boundary_edges, design,
                     edge_constraints, face_path, parallel_kernel, stroke_constraints,
                     vector_constraints)
from .errors import (EdgeFormError, FormShapeError, FreeNullSpaceError, IndefiniteHodgeStarError,
                     SingularDesignError)
from .hodge import (HodgeDecomposition, cohomology_generators, harmonic_basis,
                    harmonic_dimension, hodge_decomposition)
from .laplacian import (BOUNDARY_CONDITIONS, boundary_flux, hodge_laplacian_1,
                        integrated_codifferential)
from .whitney import whitney, whitney_basis, whitney_mass_matrix, whitney_texture

__all__ = [
    "STAR_KINDS", "BOUNDARY_CONDITIONS",
    "d0", "d1", "star0", "star1", "star2", "delta1", "delta2",
    "hodge_laplacian_1", "boundary_flux", "integrated_codifferential", "de_rham", "whitney",
    "whitney_basis", "whitney_mass_matrix", "whitney_texture", "HodgeDecomposition",
    "hodge_decomposition", "harmonic_basis", "harmonic_dimension", "cohomology_generators",
    "EdgeFormError", "FormShapeError", "IndefiniteHodgeStarError", "SingularDesignError",
    "FreeNullSpaceError",
    "Constraints", "Design", "design", "edge_constraints", "vector_constraints",
    "stroke_constraints", "face_path", "boundary_edges", "boundary_edge_frames",
    "parallel_kernel",
]

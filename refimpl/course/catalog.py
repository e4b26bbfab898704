"""The course's exercises: what each asks, where it is taught, its points and hints.

Each exercise names the functions of the starter module (``refimpl/course/solutions.py`` is
the master copy) that a student writes, and the canonical operators of the verification
suite those functions provide (``verification/adapters/base.py``). ``python -m verification
grade`` grades an exercise with every property check of the suite that uses one of its
operators (identities, dimensions, index sums, closed forms computed from the mesh, refinement
convergence rates; never parity with stored or reference outputs), on the generated families;
every other operator comes from refimpl, so a mistake costs points only where it is made.
"""

from __future__ import annotations

from dataclasses import dataclass

from verification.adapters.base import FACE_CONNECTION_SYMMETRIES, VERTEX_SYMMETRIES


@dataclass(frozen=True)
class Exercise:
    id: str
    title: str
    chapter: str      # chapter file stem, e.g. "00_conventions"
    section: str      # the section that teaches it
    points: int
    functions: tuple[str, ...]
    operators: tuple[str, ...]
    hints: tuple[str, ...]


def _n(fmt, ns):
    return tuple(fmt.format(n=n) for n in ns)


EXERCISES: tuple[Exercise, ...] = (
    Exercise("E01", "The consistent P1 mass matrix", "00_conventions", "§5 The P1 element, derived",
             6, ("galerkin_mass",), ("mass_matrix[galerkin]",),
             ("∫ φ_i φ_j over one triangle is |t|/6 for i = j and |t|/12 otherwise.",
              "Assemble all 9 entries per face at once with np.repeat/np.tile and one "
              "csr_matrix((w, (I, J))) call: duplicates are summed.")),
    Exercise("E02", "The cotan Laplacian (positive semi-definite)", "00_conventions",
             "§3 The sign of the Laplacian", 8, ("cotan_laplacian",), ("cotan_laplacian",),
             ("The weight of edge ij is ½(cot α + cot β), the angles opposite it.",
              "L = D − W with D the row sums of W: then L @ 1 = 0 by construction.",
              "cot θ = (u·w)/|u × w| for the two edge vectors leaving the corner.")),
    Exercise("E03", "Lumped masses: barycentric, Voronoi and mixed dual areas", "00_conventions",
             "§8 The kernels at work", 8, ("lumped_mass",),
             ("mass_matrix[barycentric]", "mass_matrix[voronoi]", "mass_matrix[mixed]"),
             ("Voronoi: corner i of a triangle gets (|e_ij|² cot θ_k + |e_ik|² cot θ_j)/8.",
              "Mixed (Meyer et al. 2003): on an obtuse triangle use |t|/2 at the obtuse corner "
              "and |t|/4 at the other two; keep the Voronoi cell elsewhere.")),
    Exercise("E04", "The angle defect and discrete Gauss–Bonnet", "01_face_connections",
             "§2 Holonomy around a vertex is its angle defect", 6, ("angle_defect",),
             ("angle_defect",),
             ("Corner angles: atan2(|u × w|, u·w) is accurate at every angle.",
              "Boundary vertices get π − Σθ: the boundary turning is part of Gauss–Bonnet.")),
    Exercise("E05", "Topology: χ, components, boundary loops, genus", "00_conventions",
             "§2 Edges, local numbering and incidence signs", 8,
             ("euler_characteristic", "n_components", "n_boundary_loops", "genus"),
             ("euler_characteristic", "n_components", "n_boundary_loops", "genus"),
             ("Count edges with edges(F) (given); a boundary edge has one face.",
              "scipy.sparse.csgraph.connected_components on the edge graph gives components; "
              "on the boundary-edge graph it gives loops.",
              "g_c = (2 − χ_c − b_c)/2 per component: the boundary counts.")),
    Exercise("E06", "The P1 gradient, constant per face", "01_face_based",
             "§2 Two scalar spaces and their gradients", 8, ("face_gradient",),
             ("face_gradient",),
             ("∇φ_i = n × e_jk / (2|t|), e_jk the edge opposite corner i walked CCW.",
              "Rows are interleaved: row 3f + c is component c of face f.")),
    Exercise("E07", "The Crouzeix–Raviart gradient and the Hodge–Helmholtz decomposition",
             "01_face_based", "§4 Hodge–Helmholtz decomposition with mixed elements (Eq. 13, 14)",
             8, ("cr_gradient",), ("cr_gradient",),
             ("∇ψ_jk = −2 ∇φ_i in each face: the midpoint basis is 1 − 2φ_i there.",
              "Column = the canonical index of the edge opposite the corner "
              "(face_edge_index, given).")),
    Exercise("E08", "Crouzeix–Raviart stiffness and mass (Eq. 10)", "01_face_based",
             "§3 Divergence, curl and the Laplacians (Eq. 8–12)", 6,
             ("cr_laplacian", "cr_mass_matrix"), ("cr_laplacian", "cr_mass_matrix"),
             ("Stiffness = Gᵀ diag(|t| per row) G with G your CR gradient.",
              "The CR mass is diagonal: each edge midpoint gets |t|/3 from each face.")),
    Exercise("E09", "Holonomy of the discrete Levi-Civita connection", "01_face_connections",
             "§1 Dual edges and the hinge map", 6, ("face_vertex_holonomy",),
             ("face_vertex_holonomy",),
             ("ρ_e = arg_R(t) − arg_L(t): the edge direction t measured in both face frames.",
              "Sum ±ρ_e around each vertex with np.bincount; wrap nothing but ρ_e.")),
    Exercise("E10", "The smoothest face n-direction field", "01_face_connections",
             "§6 The smoothest n-direction field", 8,
             ("face_nfield_energy", "face_smoothest_indices"),
             _n("face_nfield_energy[n={n}]", (1, 2, 4))
             + _n("face_smoothest_indices[n={n}]", FACE_CONNECTION_SYMMETRIES),
             ("Transport of an n-field multiplies by exp(i n ρ_e).",
              "The smoothest field is the lowest generalized eigenvector of (energy, area mass).",
              "Indices: sum the wrapped rotation of u^n around each vertex, minus n × holonomy.")),
    Exercise("E11", "The exterior derivatives d0 and d1", "02_edge_based",
             "§5 d, ⋆, δ and the Hodge Laplacian (Eq. 17, 18)", 6, ("d0", "d1"),
             ("dec_d0", "dec_d1"),
             ("d0 has −1 at i and +1 at j on row e = (i, j).",
              "In d1 the sign is +1 where the face walks the canonical edge from low to high.")),
    Exercise("E12", "The Hodge stars ⋆0, ⋆1, ⋆2", "02_edge_based",
             "§5 d, ⋆, δ and the Hodge Laplacian (Eq. 17, 18)", 8, ("star0", "star1", "star2"),
             ("dec_star0[circumcentric]", "dec_star0[barycentric]", "dec_star1[circumcentric]",
              "dec_star1[barycentric]", "dec_star2"),
             ("⋆1 = |e*|/|e| = (cot α + cot β)/2: the same weights as the cotan Laplacian.",
              "⋆2 maps the integral over a face to its density: 1/|t|.")),
    Exercise("E13", "The simplicial connection: curvature and connection Laplacian",
             "03_vertex_based", "§2 Transport along edges and curvature per face (§2.2, Eq. 25)",
             8, ("vertex_face_curvature", "vertex_connection_laplacian"),
             ("vertex_face_curvature",) + _n("vertex_connection_laplacian[n={n}]",
                                             VERTEX_SYMMETRIES),
             ("Work in refimpl.vertex's frames so your matrix pairs with the reference mass.",
              "The transport from i to j enters as exp(i n ρ_ij) in the off-diagonal entry.")),
    Exercise("E14", "A Bochner element integral: the vertex Galerkin mass", "03_vertex_based",
             "§3 The basis Ψ_i and its covariant derivative (§2.3, §3.1)", 6,
             ("vertex_mass_matrix", "vertex_lumped_mass"),
             _n("vertex_mass_matrix[n={n}]", VERTEX_SYMMETRIES)
             + _n("vertex_lumped_mass[n={n}]", VERTEX_SYMMETRIES),
             ("∫ Ψ_i^H Ψ_j carries the transport phase exp(−i n ρ_ij); its magnitude alone is "
              "the scalar P1 mass.",)),
    Exercise("E15", "The smoothest vertex n-direction field and its singularities",
             "03_vertex_based", "§7 Singularities, strokes and the eigen-design of §4", 6,
             ("vertex_smoothest_indices",), _n("vertex_smoothest_indices[n={n}]",
                                               VERTEX_SYMMETRIES),
             ("Lowest generalized eigenvector of (connection Laplacian, mass).",
              "n × index per face is an integer; the indices sum to n χ.")),
)

BY_ID = {e.id: e for e in EXERCISES}


def by_chapter() -> dict[str, list[Exercise]]:
    out: dict[str, list[Exercise]] = {}
    for e in EXERCISES:
        out.setdefault(e.chapter, []).append(e)
    return out

"""Trivial connections (Crane et al. 2010) on the dual graph: face fields with prescribed
singularities.

Notes Part I §6 ("Optimizing smooth vector field with singularities"); DESIGN.md "Trivial
connections". Conventions of :mod:`.connection` (dual edges ``L → R`` on interior edges in
canonical order, ``d0ᵀ`` incidence ``C`` with ``+1`` at ``j``, ``−1`` at ``i``).

Problem. Find the adjustment ``φ`` (one angle per dual edge, radians) of the Levi-Civita
connection ``ρ`` such that the connection ``ρ + φ`` is flat except for the prescribed
singularities:

* every interior vertex ``v``: ``(C φ)_v = 2π k_v − κ_v`` (the adjusted holonomy around the
  face loop is ``2π k_v`` with ``k_v ∈ (1/n)ℤ`` the prescribed index, 0 where none is given;
  ``κ_v`` the angle defect);
* every dual homology generator ``γ``: ``Zᵀ_γ (ρ + φ) = h_γ + 2π j_γ / n``, with the prescribed
  generator holonomy ``h_γ`` (default 0) and the integers ``j_γ`` chosen jointly so that the
  resulting ``‖φ‖`` below is smallest (a closest-lattice-point problem in the Schur complement
  of the generator rows, :func:`refimpl.cycles.least_norm_adjustment`; rounding each
  ``Zᵀ_γ φ`` to its nearest target separately would depend on the tree–cotree basis, hence on
  the vertex numbering);

with the smallest ``‖φ‖`` — by default the plain ℓ2 norm ``Σ_e φ_e²`` of Crane et al. 2010,
optionally the DEC norm ``Σ_e φ_e² / w_e`` (``norm="circumcentric"``; ``w_e = |e|/|e*|``,
:func:`.rosy.dual_edge_weights`), i.e. ``∫|φ/|e*||² dA``-like. The minimizer is ``φ = W⁻¹ Aᵀ (A W⁻¹ Aᵀ)⁻¹ b`` for the stacked
constraint matrix ``A = [C_int; Zᵀ]``, computed as the least-norm solution of the vertex rows
plus its Schur-complement correction for the generator rows (one sparse Cholesky
factorization of the SPD ``C_int W⁻¹ C_intᵀ``, :func:`refimpl.linalg.spd_factor`).

Solvability: on a closed mesh (per closed connected component) the vertex rows sum to zero,
so ``Σ_v (2πk_v − κ_v) = 0``, i.e. ``Σ_v k_v = χ`` (Poincaré–Hopf; :class:`IndexSumError`
otherwise); one (redundant) vertex row per closed component is dropped. With boundary the fans
of boundary vertices are open and unconstrained (the boundary absorbs the turning, free
boundary in the sense of Crane et al. 2010 §6): the interior indices may then be anything and
indices may not be prescribed at boundary vertices.

The field is obtained by transporting a unit vector from a root face along a spanning tree of
the dual graph with ``ρ + φ`` (angles from one sparse triangular solve ``D_T a = (ρ+φ)_T``).
Its singularity index (measured with the Levi-Civita connection, :func:`.rosy.singularity_index`)
equals ``k_v`` exactly whenever ``max_e |n φ_e| < π`` (then the deviation angle is ``nφ_e``);
otherwise :class:`UnrepresentableSingularityError` is raised (unless ``check=False``); the
returned :class:`TrivialConnection` records ``max |nφ|``.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from ..cycles import (IndexSumError, SingularityError, TrivialConnection,
                      UnrepresentableSingularityError, check_singularities_first,
                      least_norm_adjustment, parse_singularities, tree_transport)
from .connection import dual_generators, dual_incidence, levi_civita_connection, vertex_incidence
from .frames import from_complex
from .rosy import check_symmetry, dual_edge_weights

__all__ = ["SingularityError", "IndexSumError", "UnrepresentableSingularityError",
           "TrivialConnection", "trivial_connection", "trivial_connection_solve"]


def _parse(mesh, singularities, n):
    """Validate ``{vertex: index}`` (:func:`refimpl.cycles.parse_singularities`) and return
    ``(nV,)`` int64 ``n · index`` per vertex (the indices are multiples of ``1/n``, so exact
    integers); checks Poincaré–Hopf on every closed component."""
    verts, indices, _ = parse_singularities(singularities, n, mesh.n_vertices, "vertex",
                                            boundary=np.asarray(mesh.is_boundary_vertex))
    kn = np.zeros(mesh.n_vertices, dtype=np.int64)
    kn[verts] = np.asarray([int(q * n) for q in indices], dtype=np.int64)
    # Poincaré–Hopf on every closed component (components with boundary are free)
    comp = np.asarray(mesh.vertex_components)
    closed = np.asarray(mesh.component_boundary_loops) == 0
    chi = np.asarray(mesh.component_euler_characteristic)
    sums = np.bincount(comp, weights=kn, minlength=len(closed)).round().astype(np.int64)
    bad = np.flatnonzero(closed & (sums != n * chi))
    if len(bad):
        c = int(bad[0])
        total = Fraction(int(sums[c]), n)
        where = "a closed mesh" if len(closed) == 1 else f"closed component {c} (of {len(closed)})"
        raise IndexSumError(f"the indices sum to {total}, but {where} needs Σ index = χ = "
                            f"{int(chi[c])} (Poincaré–Hopf)", total, int(chi[c]),
                            component=None if len(closed) == 1 else c)
    return kn


def trivial_connection_solve(mesh, singularities: dict, n: int = 1, *, generator_holonomy=None,
                             norm: str = "l2", check: bool = True) -> TrivialConnection:
    """Solve the trivial-connection problem of the module docstring and transport the field.

    Parameters
    ----------
    singularities : dict {vertex: index}; index an int, Fraction or float multiple of 1/n.
    n : symmetry order (1 = vector field, 4 = cross field).
    generator_holonomy : (k,) radians for the generators of :func:`.connection.dual_generators`
        (default zeros); matched modulo 2π/n.
    norm : ``"l2"`` (Crane et al. 2010) or ``"circumcentric"`` (``Σ φ²/w_e`` with the DEC
        weights ``w_e = |e|/|e*|``).
    check : raise :class:`UnrepresentableSingularityError` if ``max |nφ| ≥ π`` (then the
        field's measured indices would differ from the prescribed ones).

    Raises
    ------
    SingularityError, IndexSumError (closed mesh or component and Σ index ≠ χ),
    UnrepresentableSingularityError, ValueError (bad n / norm).
    """
    check_singularities_first("trivial_connection_solve(mesh, singularities, n=1, *, "
                              "generator_holonomy=None, norm='l2', check=True)", singularities, n)
    n = check_symmetry(n)
    if norm not in ("l2", "circumcentric"):
        raise ValueError(f"norm must be 'l2' or 'circumcentric', got {norm!r}")
    kn = _parse(mesh, singularities, n)  # n · index, exact integers
    rho = levi_civita_connection(mesh)
    kappa = np.asarray(mesh.angle_defects)
    C = vertex_incidence(mesh)
    interior = np.flatnonzero(~np.asarray(mesh.is_boundary_vertex))
    # on each closed component the vertex rows sum to 0: drop one (its lowest vertex) so that
    # the rows stay independent and A W⁻¹ Aᵀ positive definite
    comp = np.asarray(mesh.vertex_components)
    _, first = np.unique(comp, return_index=True)
    closed = np.asarray(mesh.component_boundary_loops) == 0
    rows = np.setdiff1d(interior, first[closed[comp[first]]])
    b_v = 2 * np.pi * kn[rows] / n - kappa[rows]
    gens = dual_generators(mesh)
    Z = gens.cycles
    ng = Z.shape[1]
    h = np.zeros(ng) if generator_holonomy is None else np.asarray(generator_holonomy, float)
    if h.shape != (ng,):
        raise ValueError(f"generator_holonomy must have shape ({ng},), got {h.shape}")
    winv = dual_edge_weights(mesh) if norm == "circumcentric" else None
    base = h - Z.T @ rho if ng else np.zeros(0)  # required Zᵀφ up to multiples of 2π/n
    phi, phi0, j = least_norm_adjustment(C[rows], b_v, Z.toarray() if ng else None, base,
                                         2 * np.pi / n, winv)
    # transport along the dual spanning tree: D_T a = (ρ + φ)_T with a_root = 0
    ang = tree_transport(dual_incidence(mesh), np.flatnonzero(gens.dual_tree), gens.roots,
                         rho + phi)
    field = from_complex(mesh, np.exp(1j * ang))
    max_abs = float(np.abs(n * phi).max(initial=0.0))
    bad = np.flatnonzero(np.abs(n * phi) >= np.pi * (1 - 1e-9))
    if len(bad) and check:
        raise UnrepresentableSingularityError(
            f"the minimal adjustment turns the {n}-field by |nφ| ≥ π on {len(bad)} dual edges "
            f"(max {max_abs:.3f} rad, e.g. dual edge {bad[0]}): the prescribed "
            "indices are not representable on this mesh (refine it, or spread the index over "
            "several vertices); pass check=False to get the connection anyway", bad)
    w = np.ones(len(phi)) if winv is None else 1.0 / winv
    gh = Z.T @ (rho + phi) if ng else np.zeros(0)
    return TrivialConnection(
        adjustment=phi, generators=gens, winding=j.astype(np.int64),
        holonomy=gh - (2 * np.pi / n) * j, norm_sq=float(phi @ (w * phi)),
        free_norm_sq=float(phi0 @ (w * phi0)), max_abs=max_abs, angles=ang, field=field,
        norm=norm, generator_holonomy=gh)


def trivial_connection(mesh, singularities: dict, n: int = 1, **kw):
    """Face field with exactly the prescribed singularities, by a trivial connection
    (Crane et al. 2010; notes Part I §6). See the module docstring.

    Parameters
    ----------
    mesh : TriMesh
    singularities : dict {vertex: index}, indices multiples of ``1/n`` summing to ``χ`` on a
        closed mesh (:class:`IndexSumError` otherwise); interior vertices only.
    n : int ≥ 1; keywords ``generator_holonomy`` and ``norm`` as in
        :func:`trivial_connection_solve`.

    Returns
    -------
    (field, adjustment): ``field`` (nF, 3) unit world vectors, the representative vector of the
    n-direction field, parallel for ``ρ + φ``; ``adjustment`` (nEi,) float64 radians, the angle
    ``φ_e`` added to the Levi-Civita connection on each dual edge (one per **interior** edge, in
    canonical edge order, i.e. ``mesh.edges[refimpl.face.interior_edges(mesh)]``; oriented from
    ``edge_faces[e, 0]`` to ``edge_faces[e, 1]``), minimal in the ℓ2 norm by default.
    """
    check_singularities_first("trivial_connection(mesh, singularities, n=1, **kw)",
                              singularities, n)
    r = trivial_connection_solve(mesh, singularities, n, **kw)
    return r.field, r.adjustment

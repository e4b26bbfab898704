"""Adapter for refimpl itself. The suite reaches refimpl's operators only through this class.

refimpl already uses the canonical conventions (PSD cotan Laplacian, boundary angle defect
π − Σθ), so the adapter only builds a :class:`refimpl.TriMesh` and forwards; the one
translation is the protocol's mass-kind names (:data:`REFIMPL_MASS_KIND`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from refimpl.topology import canonical_edges

from .base import (DEC_OPERATORS, FACE_CONNECTION_OPERATORS, INTEGER_OPERATORS, MASS_KINDS,
                   VERTEX_OPERATORS, Implementation, mass_key)


#: The protocol's mass kinds (``mass_matrix[<kind>]``) in refimpl's dual-area vocabulary
#: (:mod:`refimpl.geometry`): the protocol's signed circumcentric ``voronoi`` is refimpl's
#: ``"circumcentric"``.
REFIMPL_MASS_KIND = {"galerkin": "galerkin", "barycentric": "barycentric",
                     "voronoi": "circumcentric", "mixed": "mixed"}


class RefimplAdapter(Implementation):
    name = "refimpl"
    description = "refimpl (this repository): the reference implementation"
    capabilities = frozenset({"intrinsic"})

    def __init__(self) -> None:
        import refimpl
        import refimpl.edge
        from refimpl.mesh import TriMesh

        self._refimpl = refimpl
        self._TriMesh = TriMesh
        self._cache: tuple[np.ndarray, np.ndarray, object] | None = None
        self.unsupported_reasons = {}
        self.provides = frozenset({
            "angle_defect", "cotan_laplacian", *INTEGER_OPERATORS,
            *(mass_key(kind) for kind in MASS_KINDS),
            "face_gradient", "cr_gradient", "cr_laplacian", "cr_mass_matrix",
            *VERTEX_OPERATORS, *FACE_CONNECTION_OPERATORS, *DEC_OPERATORS})

    @property
    def version(self) -> str:
        return str(getattr(self._refimpl, "__version__", "unknown"))

    def mesh(self, V: np.ndarray, F: np.ndarray):
        """The validated TriMesh for (V, F), reused while the caller passes the same arrays."""
        c = self._cache
        if c is not None and c[0] is V and c[1] is F:
            return c[2]
        m = self._TriMesh(V, F)
        # The arrays are kept alive by the cache, so the identity test above cannot be fooled
        # by a recycled id().
        self._cache = (V, F, m)
        return m

    def cotan_laplacian(self, V, F) -> sp.csr_matrix:
        return self._refimpl.cotan_laplacian(self.mesh(V, F))

    def mass_matrix(self, V, F, kind: str) -> sp.csr_matrix:
        return self._refimpl.mass_matrix(self.mesh(V, F), REFIMPL_MASS_KIND[kind])

    def angle_defect(self, V, F) -> np.ndarray:
        return np.asarray(self.mesh(V, F).angle_defects)

    def euler_characteristic(self, V, F) -> int:
        return self.mesh(V, F).euler_characteristic

    def genus(self, V, F) -> int:
        return self.mesh(V, F).genus

    def n_boundary_loops(self, V, F) -> int:
        return self.mesh(V, F).n_boundary_loops

    def n_components(self, V, F) -> int:
        return self.mesh(V, F).n_components

    # -- face-based operators (refimpl.face, notes Part I) ------------------------------------
    def face_gradient(self, V, F) -> sp.csr_matrix:
        return self._refimpl.face.gradient_operator(self.mesh(V, F))

    def cr_gradient(self, V, F) -> sp.csr_matrix:
        return self._refimpl.face.cr_gradient_operator(self.mesh(V, F))

    def cr_laplacian(self, V, F) -> sp.csr_matrix:
        return self._refimpl.face.cr_laplacian(self.mesh(V, F))

    def cr_mass_matrix(self, V, F) -> sp.csr_matrix:
        return self._refimpl.face.cr_mass_matrix(self.mesh(V, F))

    # -- vertex-based operators (refimpl.vertex, notes Part III) ------------------------------
    def vertex_operator(self, V, F, name: str, n):
        vx = self._refimpl.vertex
        m = self.mesh(V, F)
        if name == "vertex_face_curvature":
            return vx.face_curvature(m)
        if name == "connection_laplacian":
            return vx.connection_laplacian(m, n)
        if name == "mass_matrix":
            return vx.mass_matrix(m, n)
        if name == "lumped_mass":
            return vx.mass_matrix(m, n, lumped=True)
        if name == "smoothest_indices":
            return vx.index_numerators(m, vx.smoothest_field(m, n)[0], n)
        if name == "designed_indices":
            from refimpl.vertex.design import UnrepresentableSingularityError

            from ..errors import UnsupportedOperator
            from .base import design_singularities

            try:
                u = vx.design(m, n, singularities=design_singularities(V, F, n))
            except UnrepresentableSingularityError as exc:  # documented refusal, not a wrong answer
                raise UnsupportedOperator(self.name, f"vertex_designed_indices[n={n}]",
                                          f"declined for this mesh: {exc}") from exc
            return vx.index_numerators(m, u, n)
        return super().vertex_operator(V, F, name, n)

    # -- face-based connection (refimpl.face, notes Part I §5–§6) ------------------------------
    def face_connection_operator(self, V, F, name: str, n):
        fc = self._refimpl.face
        m = self.mesh(V, F)
        if name == "vertex_holonomy":
            return fc.vertex_holonomy(m)
        if name == "nfield_energy":
            return fc.nfield_energy(m, n, weights=self._face_weights(m))
        if name == "smoothest_indices":
            u, _ = fc.smoothest_field(m, n, weights=self._face_weights(m))
            return fc.index_numerators(m, u, n)
        return super().face_connection_operator(V, F, name, n)

    def _face_weights(self, m):
        # DEC weights |e|/|e*| need locally Delaunay edges; elsewhere the uniform weights
        # (still a valid connection energy, so indices and Poincaré–Hopf are unaffected)
        try:
            self._refimpl.face.dual_edge_weights(m)
            return "circumcentric"
        except self._refimpl.face.FaceConnectionError:
            return "uniform"

    def intrinsic_delaunay(self, V, F):
        """(F_idt, lengths per canonical edge of F_idt): refimpl.intrinsic_delaunay of (V, F),
        for the intrinsic.* checks."""
        idt, _ = self._refimpl.intrinsic_delaunay(self.mesh(V, F))
        return np.asarray(idt.F), np.asarray(idt.edge_lengths)

    def face_field_indices(self, V, F, field, n: int):
        return self._refimpl.face.index_numerators(self.mesh(V, F), field, n)

    # -- DEC (refimpl.edge, notes Part II) -----------------------------------------------------
    def dec_d0(self, V, F):
        return self._refimpl.edge.d0(self.mesh(V, F))

    def dec_d1(self, V, F):
        return self._refimpl.edge.d1(self.mesh(V, F))

    def dec_star0(self, V, F, kind):
        return self._refimpl.edge.star0(self.mesh(V, F), kind)

    def dec_star1(self, V, F, kind):
        return self._refimpl.edge.star1(self.mesh(V, F), kind)

    def dec_star2(self, V, F):
        return self._refimpl.edge.star2(self.mesh(V, F))

    # -- intrinsic meshes (TriMesh.from_lengths) -----------------------------------------------
    def intrinsic(self):
        return RefimplIntrinsic()


class RefimplIntrinsic:
    """refimpl's operators on an intrinsic mesh (:meth:`refimpl.TriMesh.from_lengths`), in the
    form :meth:`Implementation.intrinsic` documents; ``harmonic`` also gives the harmonic
    1-form basis (refimpl.edge)."""

    provides = frozenset({"cotan_laplacian", "angle_defect", "harmonic",
                          *(mass_key(k) for k in MASS_KINDS)})
    reasons: dict = {}

    def __init__(self):
        import refimpl
        import refimpl.edge

        self._r = refimpl
        self._key = None

    def mesh(self, F, l2):
        if self._key is not None and self._key[0] is F and self._key[1] is l2:
            return self._key[2]
        E = canonical_edges(F)
        nV = int(F.max()) + 1
        code = E[:, 0] * nV + E[:, 1]
        lo, hi = np.minimum(F[:, [1, 2, 0]], F[:, [2, 0, 1]]), np.maximum(
            F[:, [1, 2, 0]], F[:, [2, 0, 1]])
        idx = np.searchsorted(code, (lo * nV + hi).ravel())
        lengths = np.empty(len(E))
        lengths[idx] = np.sqrt(l2.ravel())
        m = self._r.TriMesh.from_lengths(F, lengths)
        self._key = (F, l2, m)
        return m

    def cotan_laplacian(self, F, l2):
        return self._r.cotan_laplacian(self.mesh(F, l2))

    def mass_matrix(self, F, l2, kind):
        return self._r.mass_matrix(self.mesh(F, l2), REFIMPL_MASS_KIND[kind])

    def angle_defect(self, F, l2):
        return np.asarray(self.mesh(F, l2).angle_defects)

    def harmonic(self, F, l2, kind):
        m = self.mesh(F, l2)
        e = self._r.edge
        return (e.harmonic_dimension(m), e.harmonic_basis(m, kind=kind, orthonormal=False),
                e.d0(m), e.d1(m), e.star1(m, kind).diagonal())

"""Adapter for potpourri3d (Python bindings of geometry-central), scalar operators only.

Mappings (potpourri3d 1.4, measured on a two-triangle mesh and the shared corpus):

- ``potpourri3d.cotan_laplacian(V, F, denom_eps=0.0)`` is the extrinsic cotan Laplacian of the
  given triangulation, already **positive** semi-definite with the ½(cot α + cot β) weights
  (notes Part I Eq. 11): forwarded unchanged. (geometry-central's intrinsic-Delaunay Laplacian
  is not exposed by these bindings; ``denom_eps`` regularizes near-degenerate triangles and is
  kept at 0 so the operator is the plain cotan matrix.)
- ``potpourri3d.vertex_areas(V, F)`` is a third of the incident face areas: the barycentric
  lumped mass, returned as a diagonal ``mass_matrix[barycentric]``.

The vector-heat and connection Laplacians live inside solver objects without accessor for the
matrices, so no vector-field operator is offered.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .base import MASS_KINDS, Implementation, mass_key


class Potpourri3dAdapter(Implementation):
    name = "potpourri3d"
    description = "potpourri3d (geometry-central): cotan Laplacian, barycentric vertex areas"

    def __init__(self) -> None:
        import potpourri3d

        self._pp = potpourri3d
        self.provides = frozenset({"cotan_laplacian", "mass_matrix[barycentric]"})
        self.unsupported_reasons = {
            mass_key(k): f"potpourri3d exposes only barycentric vertex areas, not {k}"
            for k in MASS_KINDS if k != "barycentric"}

    @property
    def version(self) -> str:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("potpourri3d")
        except PackageNotFoundError:
            return "unknown"

    def cotan_laplacian(self, V, F) -> sp.csr_matrix:
        L = self._pp.cotan_laplacian(np.asarray(V, dtype=np.float64),
                                     np.asarray(F, dtype=np.int64), denom_eps=0.0)
        return sp.csr_matrix(L)

    def mass_matrix(self, V, F, kind: str) -> sp.csr_matrix:
        a = np.asarray(self._pp.vertex_areas(np.asarray(V, dtype=np.float64),
                                             np.asarray(F, dtype=np.int64)), dtype=np.float64)
        return sp.diags(a, format="csr")

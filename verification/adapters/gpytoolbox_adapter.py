"""Adapter for gpytoolbox's DEC operators (``dec_d0``, ``dec_d1``, ``dec_h0``, ``dec_h1``,
``dec_h2``), mapped to the canonical conventions of :mod:`verification.adapters.dec`.

Mappings (gpytoolbox 0.3.x, measured on the shared corpus):

- Edges come from ``halfedge_edge_map`` in gpytoolbox's own order and orientation (E, 2). Rows
  are permuted to the canonical edges; ``dec_d0`` has +1 at ``E[:, 0]`` and −1 at ``E[:, 1]``
  (the edge runs E1 -> E0), so a row is negated where that orientation is high -> low.
- ``dec_d1`` is the exterior derivative for the opposite face orientation relative to those
  edge signs: after the same column map it equals **minus** the canonical d1, so it is
  negated (both satisfy d1 d0 = 0).
- ``dec_h0`` is the **barycentric** ⋆0 (a third of the one-ring area), not the circumcentric
  one; it is offered as ``dec_star0[barycentric]``.
- ``dec_h1`` is the circumcentric diagonal ⋆1 = (cot α + cot β)/2 (edge order mapped).
- ``dec_h2`` is ``|t|``, the **inverse** of the canonical ⋆2 = 1/|t|; it is inverted.

Scalar operators (added by the verification-product part):

- ``cotangent_laplacian(V, F)`` is already the canonical **positive** semi-definite cotan
  Laplacian; forwarded unchanged.
- ``massmatrix(V, F, type="voronoi")`` is Meyer et al.'s **mixed** Voronoi area (area/2 at an
  obtuse corner, area/4 at the others; measured on an obtuse triangle), offered as
  ``mass_matrix[mixed]``; ``type="barycentric"`` is ``mass_matrix[barycentric]``. gpytoolbox
  has no signed circumcentric (``voronoi``) or consistent (``galerkin``) mass.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from refimpl.topology import canonical_edges

from .base import Implementation


class GpytoolboxAdapter(Implementation):
    name = "gpytoolbox"
    capabilities = frozenset({"intrinsic"})
    description = "gpytoolbox (DEC operators dec_d0, dec_d1, dec_h0, dec_h1, dec_h2)"

    def __init__(self) -> None:
        import gpytoolbox

        self._gp = gpytoolbox
        self.provides = frozenset({"dec_d0", "dec_d1", "dec_star0[barycentric]",
                                   "dec_star1[circumcentric]", "dec_star2",
                                   "cotan_laplacian", "mass_matrix[mixed]",
                                   "mass_matrix[barycentric]"})
        self.unsupported_reasons = {
            "mass_matrix[voronoi]": "gpytoolbox's 'voronoi' massmatrix is the mixed area",
            "mass_matrix[galerkin]": "gpytoolbox has no consistent P1 mass matrix",
            "dec_star0[circumcentric]": "gpytoolbox's dec_h0 is barycentric",
            "dec_star1[barycentric]": "gpytoolbox has no barycentric ⋆1",
        }
        self._cache = None

    @property
    def version(self) -> str:
        return str(getattr(self._gp, "__version__", "unknown"))

    def _map(self, F):
        c = self._cache
        if c is not None and c[0] is F:
            return c[1]
        F = np.asarray(F, dtype=np.int64)
        _, E, _, _ = self._gp.halfedge_edge_map(F, assume_manifold=True)
        ours = canonical_edges(F)
        n = int(F.max()) + 1
        lo, hi = np.minimum(E[:, 0], E[:, 1]), np.maximum(E[:, 0], E[:, 1])
        key, ok = lo * n + hi, ours[:, 0] * n + ours[:, 1]
        perm = np.searchsorted(ok, key)
        if len(ok) != len(key) or not np.array_equal(ok[np.minimum(perm, len(ok) - 1)], key):
            raise ValueError("gpytoolbox's edges differ from the canonical edges of F")
        sgn = np.where(E[:, 0] > E[:, 1], 1.0, -1.0)
        P = sp.csr_matrix((sgn, (perm, np.arange(len(perm)))), shape=(len(ok),) * 2)
        self._cache = (F, P)
        return P

    def cotan_laplacian(self, V, F):
        return sp.csr_matrix(self._gp.cotangent_laplacian(np.asarray(V), np.asarray(F)))

    def mass_matrix(self, V, F, kind):
        gp_type = {"mixed": "voronoi", "barycentric": "barycentric"}[kind]
        return sp.csr_matrix(self._gp.massmatrix(np.asarray(V), np.asarray(F), type=gp_type))

    def dec_d0(self, V, F):
        return (self._map(F) @ self._gp.dec_d0(np.asarray(F), n=V.shape[0])).tocsr()

    def dec_d1(self, V, F):
        return (-(self._gp.dec_d1(np.asarray(F)) @ self._map(F).T)).tocsr()

    def dec_star0(self, V, F, kind):
        return sp.csr_matrix(self._gp.dec_h0(np.asarray(V), np.asarray(F)))

    def dec_star1(self, V, F, kind):
        P = self._map(F)
        return (P @ self._gp.dec_h1(np.asarray(V), np.asarray(F)) @ P.T).tocsr()

    def dec_star2(self, V, F):
        h2 = sp.csr_matrix(self._gp.dec_h2(np.asarray(V), np.asarray(F))).diagonal()
        n = len(h2)
        return sp.csr_matrix((1.0 / h2, (np.arange(n), np.arange(n))), shape=(n, n))

    def intrinsic(self):
        return GpytoolboxIntrinsic()


class GpytoolboxIntrinsic:
    """gpytoolbox on intrinsic meshes: ``cotangent_laplacian_intrinsic`` (already positive
    semi-definite), ``massmatrix_intrinsic`` ('full', 'barycentric', 'voronoi' = mixed) and
    ``angle_defect_intrinsic``."""

    provides = frozenset({"cotan_laplacian", "angle_defect", "mass_matrix[galerkin]",
                          "mass_matrix[barycentric]", "mass_matrix[mixed]"})
    reasons = {"mass_matrix[voronoi]": "gpytoolbox has no signed circumcentric mass",
               "harmonic": "gpytoolbox has no harmonic 1-form basis"}

    def __init__(self):
        import gpytoolbox

        self._gp = gpytoolbox
        self._types = {"galerkin": "full", "barycentric": "barycentric", "mixed": "voronoi"}

    def cotan_laplacian(self, F, l2):
        return sp.csr_matrix(self._gp.cotangent_laplacian_intrinsic(l2, F, n=int(F.max()) + 1))

    def mass_matrix(self, F, l2, kind):
        return sp.csr_matrix(self._gp.massmatrix_intrinsic(l2, F, n=int(F.max()) + 1,
                                                           type=self._types[kind]))

    def angle_defect(self, F, l2):
        return np.asarray(self._gp.angle_defect_intrinsic(l2, F, n=int(F.max()) + 1))

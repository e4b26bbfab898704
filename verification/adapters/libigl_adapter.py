"""Adapter for libigl's Python bindings (package ``libigl``, module ``igl``; tested with 2.6.3).

Mappings to the canonical conventions (see :mod:`verification.adapters.base`):

- ``igl.cotmatrix`` is negative semi-definite (``L_ii = −½ Σ cot``): negated.
- ``igl.massmatrix`` types: FULL -> ``galerkin``, BARYCENTRIC -> ``barycentric``, VORONOI ->
  ``mixed`` (libigl's "voronoi" is Meyer's mixed/hybrid area, clamped on obtuse triangles,
  not the signed circumcentric one). The signed circumcentric ``voronoi`` kind has no libigl
  counterpart and is declared unsupported rather than emulated, because an emulation would
  test our code, not libigl's.
- ``igl.gaussian_curvature`` is ``2π − Σθ`` at *every* vertex, boundary ones included; π is
  subtracted at the vertices ``igl.is_border_vertex`` flags, giving ``π − Σθ`` there.
- ``igl.euler_characteristic(F)`` takes ``|V| = max(F) + 1``, so it counts unreferenced
  vertices (stanford-bunny as stored gives 1110, not −3). The suite always passes meshes with
  every vertex referenced, so the value is used as is and the caveat is only documented.
- ``igl.grad`` (3nF × nV) stacks coordinate blocks (row ``c·nF + f``); rows are permuted to the
  canonical ``3f + c``.
- ``igl.crouzeix_raviart_cotmatrix`` / ``crouzeix_raviart_massmatrix`` take libigl's own unique
  edges (``igl.unique_edge_map``); rows/columns are permuted to the canonical edge order. Unlike
  ``igl.cotmatrix``, libigl's CR cotmatrix is already **positive** semi-definite (2.6.3), so it
  is *not* negated. libigl has no CR gradient (``cr_gradient`` unsupported).
- genus is not a libigl function; it is assembled from libigl's own pieces
  (``euler_characteristic``, ``boundary_loop_all``, ``vertex_components``) as
  ``(2c − χ − b)/2``, which equals the sum of per-component genera because χ, b and c add
  over components.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from refimpl.topology import canonical_edges

from ..errors import UnsupportedOperator
from .base import Implementation, mass_key


class LibiglAdapter(Implementation):
    name = "libigl"
    capabilities = frozenset({"intrinsic"})
    description = "libigl Python bindings (igl.cotmatrix, igl.massmatrix, igl.gaussian_curvature)"

    def __init__(self, cross_field: bool = False) -> None:
        """``cross_field=True`` also exposes ``face_field_indices[n=4]`` (libigl's cross-field
        singularities as libigl reports them: modulo 4, see :meth:`face_field_indices`). Off by
        default because no convention mapping exists, so it fails Poincaré–Hopf by design; the
        factory :func:`cross_field_subject` runs it as a subject (``--impl
        verification.adapters.libigl_adapter:cross_field_subject``)."""
        import igl

        self._igl = igl
        self._mass_types = {
            "galerkin": igl.MASSMATRIX_TYPE_FULL,
            "barycentric": igl.MASSMATRIX_TYPE_BARYCENTRIC,
            "mixed": igl.MASSMATRIX_TYPE_VORONOI,
        }
        self.provides = frozenset(
            {
                "cotan_laplacian",
                "angle_defect",
                "euler_characteristic",
                "genus",
                "n_boundary_loops",
                "n_components",
                *(mass_key(k) for k in self._mass_types),
                "face_gradient",
                "cr_laplacian",
                "cr_mass_matrix",
                *(("face_field_indices[n=4]",) if cross_field else ()),
            }
        )
        self.unsupported_reasons = {
            "cr_gradient": "libigl has no Crouzeix-Raviart gradient operator",
            **{f"face_field_indices[n={k}]": "libigl's cross-field tools (comb_cross_field, "
               "cross_field_mismatch, find_cross_field_singularities) handle n = 4 only"
               for k in (1, 2, 6)},
            "face_field_indices[n=4]": (
                "libigl's find_cross_field_singularities reports the mismatch sum modulo 4 "
                "(0..3): the signed index cannot be mapped; run the subject "
                "verification.adapters.libigl_adapter:cross_field_subject for the finding"),
            mass_key("voronoi"): (
                "libigl has no signed circumcentric mass; its MASSMATRIX_TYPE_VORONOI is "
                "Meyer's mixed area and is checked as kind 'mixed'"
            )
        }

    @property
    def version(self) -> str:
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("libigl")
        except PackageNotFoundError:
            return str(getattr(self._igl, "__version__", "unknown"))

    @staticmethod
    def _args(V, F):
        # The nanobind signatures want C-contiguous float64 / int64 arrays.
        return (
            np.ascontiguousarray(V, dtype=np.float64),
            np.ascontiguousarray(F, dtype=np.int64),
        )

    def cotan_laplacian(self, V, F) -> sp.csr_matrix:
        V, F = self._args(V, F)
        return sp.csr_matrix(-self._igl.cotmatrix(V, F))

    def mass_matrix(self, V, F, kind: str) -> sp.csr_matrix:
        V, F = self._args(V, F)
        return sp.csr_matrix(self._igl.massmatrix(V, F, self._mass_types[kind]))

    def angle_defect(self, V, F) -> np.ndarray:
        V, F = self._args(V, F)
        K = np.asarray(self._igl.gaussian_curvature(V, F), dtype=np.float64).copy()
        border = np.asarray(self._igl.is_border_vertex(F), dtype=bool)
        K[border] -= math.pi
        return K

    def euler_characteristic(self, V, F) -> int:
        return int(self._igl.euler_characteristic(self._args(V, F)[1]))

    def n_boundary_loops(self, V, F) -> int:
        return len(self._igl.boundary_loop_all(self._args(V, F)[1]))

    def n_components(self, V, F) -> int:
        C = np.asarray(self._igl.vertex_components(self._args(V, F)[1]))
        return int(C.max()) + 1 if C.size else 0

    def genus(self, V, F) -> int:
        chi = self.euler_characteristic(V, F)
        b = self.n_boundary_loops(V, F)
        c = self.n_components(V, F)
        twice = 2 * c - chi - b
        if twice % 2:
            # Only a non-orientable or non-manifold input gives an odd value; the check
            # records this as a failure with the message.
            raise ValueError(f"2c - chi - b = {twice} is odd: not an orientable manifold")
        return twice // 2

    # -- face-based operators -----------------------------------------------------------------
    def face_gradient(self, V, F) -> sp.csr_matrix:
        V, F = self._args(V, F)
        nF = F.shape[0]
        G = sp.csr_matrix(self._igl.grad(V, F))
        rows = (np.arange(3 * nF) % 3) * nF + np.arange(3 * nF) // 3
        return G[rows]

    def _cr(self, V, F, fn) -> sp.csr_matrix:
        V, F = self._args(V, F)
        _, uE, EMAP = self._igl.unique_edge_map(F)[:3]
        M = sp.csr_matrix(fn(V, F, uE, EMAP))
        ours = canonical_edges(F)
        n = int(V.shape[0])
        s = np.sort(np.asarray(uE), axis=1)
        key, ok = s[:, 0] * n + s[:, 1], ours[:, 0] * n + ours[:, 1]
        perm = np.searchsorted(ok, key)
        if len(ok) != len(key) or not np.array_equal(ok[np.minimum(perm, len(ok) - 1)], key):
            raise ValueError("libigl's unique edges differ from the canonical edges of F")
        P = sp.csr_matrix((np.ones(len(perm)), (perm, np.arange(len(perm)))), shape=(len(ok),) * 2)
        return (P @ M @ P.T).tocsr()

    def cr_laplacian(self, V, F) -> sp.csr_matrix:
        return self._cr(V, F, self._igl.crouzeix_raviart_cotmatrix)

    def cr_mass_matrix(self, V, F) -> sp.csr_matrix:
        return self._cr(V, F, self._igl.crouzeix_raviart_massmatrix)

    def face_field_indices(self, V, F, field, n: int):
        """libigl's cross-field singularities (n = 4 only): comb the cross (PD1 = field,
        PD2 = n × field), integer mismatch per face edge, then ``singularityIndex`` per vertex,
        returned as libigl reports it (no convention can be mapped: libigl keeps the mismatch sum
        modulo 4, so the sign and the lift of the index are lost)."""
        if n != 4:
            raise UnsupportedOperator(self.name, f"face_field_indices[n={n}]")
        V, F = self._args(V, F)
        pd1 = np.ascontiguousarray(field, dtype=np.float64)
        nrm = self._igl.per_face_normals(V, F)
        pd2 = np.ascontiguousarray(np.cross(nrm, pd1))
        c1, c2 = self._igl.comb_cross_field(V, F, pd1, pd2)
        mismatch = self._igl.cross_field_mismatch(V, F, c1, c2, True)
        _, index = self._igl.find_cross_field_singularities(V, F, mismatch)
        return np.asarray(index, dtype=np.int64)


    def intrinsic(self):
        return LibiglIntrinsic()


class LibiglIntrinsic:
    """libigl on intrinsic meshes: ``igl.cotmatrix_intrinsic`` (negated: libigl's is negative
    semi-definite) and ``igl.massmatrix_intrinsic`` (FULL, BARYCENTRIC, VORONOI = mixed)."""

    provides = frozenset({"cotan_laplacian", "mass_matrix[galerkin]",
                          "mass_matrix[barycentric]", "mass_matrix[mixed]"})
    reasons = {"mass_matrix[voronoi]": "libigl has no signed circumcentric mass",
               "angle_defect": "libigl's Python bindings have no intrinsic angle defect",
               "harmonic": "libigl has no harmonic 1-form basis"}

    def __init__(self):
        import igl

        self._igl = igl
        self._types = {"galerkin": igl.MASSMATRIX_TYPE_FULL,
                       "barycentric": igl.MASSMATRIX_TYPE_BARYCENTRIC,
                       "mixed": igl.MASSMATRIX_TYPE_VORONOI}

    def cotan_laplacian(self, F, l2):
        return -sp.csr_matrix(self._igl.cotmatrix_intrinsic(np.sqrt(l2), F))

    def mass_matrix(self, F, l2, kind):
        return sp.csr_matrix(self._igl.massmatrix_intrinsic(np.sqrt(l2), F, self._types[kind]))


def cross_field_subject() -> LibiglAdapter:
    """libigl with its cross-field singularity tools exposed (``face_field_indices[n=4]``), for
    ``--impl verification.adapters.libigl_adapter:cross_field_subject``."""
    a = LibiglAdapter(cross_field=True)
    a.name = "libigl-crossfield"
    return a

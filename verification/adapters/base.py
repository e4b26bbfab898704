"""The adapter protocol: canonical operator names and conventions.

The authority on every operator (name, parameters, shape, dtype, sign, units, the method an
adapter implements) is :mod:`verification.adapters.registry`; ``docs/protocol.md`` is generated
from it. The summary below explains the conventions in prose.

Every implementation under test (refimpl included) is reached only through a subclass of
:class:`Implementation`. An adapter maps the library's own signs, layouts and conventions to the
canonical ones below; checks never see library-specific conventions.

Inputs (all operators)
    ``V``: (nV, 3) float64 vertex positions; ``F``: (nF, 3) int64 faces, CCW seen from outside,
    every vertex referenced (the suite loads meshes with ``remove_unreferenced`` where needed).

Canonical operators (name -> return value)
    ``cotan_laplacian``
        (nV, nV) ``scipy.sparse.csr_matrix``, **positive** semi-definite:
        ``(L f)_i = 1/2 Σ_{j~i} (cot α_ij + cot β_ij)(f_i − f_j)`` (notes Part I Eq. 11).
        Units: dimensionless (cotangents). ``L @ 1 = 0``, ``L = Lᵀ``.
    ``mass_matrix[KIND]``
        (nV, nV) ``csr_matrix``, units of area, ``1ᵀ M 1 = total area``. Kinds:

        - ``galerkin``: consistent P1 mass, ``M_ij = ∫ φ_i φ_j dA`` (area/6 diagonal and area/12
          off-diagonal per triangle).
        - ``barycentric``: diagonal, one third of the incident triangle areas.
        - ``voronoi``: diagonal, signed circumcentric dual areas, ``Σ |e|² cot θ / 8`` (negative
          contributions on obtuse triangles are kept).
        - ``mixed``: diagonal, Meyer et al. 2003 "mixed Voronoi" areas (= libigl VORONOI): the
          circumcentric cell on non-obtuse triangles, area/2 at an obtuse corner and area/4 at
          the other two.
    ``angle_defect``
        (nV,) float64, radians: ``2π − Σθ`` at interior vertices and ``π − Σθ`` at boundary
        vertices (θ the incident corner angles), so that ``Σ_v K_v = 2πχ`` (discrete
        Gauss–Bonnet, boundary turning included).
    ``euler_characteristic``, ``genus``, ``n_boundary_loops``, ``n_components``
        Python ints from the combinatorics of ``F``: ``χ = V − E + F`` over referenced vertices,
        total genus ``Σ_c (2 − χ_c − b_c)/2`` over connected components, number of boundary
        loops (cycles of edges with one incident face), number of vertex-connected components.

Face-based operators (notes Part I; edge functions are indexed by the *canonical edges*: the
sorted pairs ``(i, j)``, ``i < j``, of the face edges, in lexicographic order; face fields use
the flattened layout in which row ``3 f + c`` is component ``c`` of face ``f``)
    ``face_gradient``
        (3nF, nV) ``csr_matrix``: gradient of the hat (P1) interpolant, constant per face,
        ``∇φ_i = n × e_jk / 2|t|``. Units 1/length. (``igl.grad`` stacks coordinate blocks,
        row ``c nF + f``; its adapter permutes.)
    ``cr_gradient``
        (3nF, nE) ``csr_matrix``: gradient of the Crouzeix–Raviart (edge-midpoint) basis,
        ``∇ψ_jk = −2 ∇φ_i``. Units 1/length.
    ``cr_laplacian``
        (nE, nE) ``csr_matrix``, **positive** semi-definite Crouzeix–Raviart stiffness
        ``∫ ∇ψ_a · ∇ψ_b`` (notes Part I Eq. 10; off-diagonal −2 cot θ). Dimensionless.
    ``cr_mass_matrix``
        (nE, nE) ``csr_matrix``, Crouzeix–Raviart mass ``∫ ψ_a ψ_b``: diagonal, one third of the
        incident face areas. Units of area.

An adapter declares what it provides in ``provides`` (a set of canonical names, mass kinds
spelled ``mass_matrix[KIND]``; an unregistered name is a usage error) and what else it can do
in ``capabilities`` (e.g. ``"intrinsic"``, see :meth:`Implementation.intrinsic`). Checks ask
``supports(name)`` first and emit a *skipped* result with the adapter's reason when the
operator is missing. The DEC (notes Part II), vertex-based (Part III) and face-connection
operators are listed in the registry and on the protocol page.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import scipy.sparse as sp

from ..errors import UnsupportedOperator
from . import registry
from .registry import (FACE_CONNECTION_SYMMETRIES, MASS_KINDS, REGISTRY,  # noqa: F401
                       VERTEX_SYMMETRIES)

# Name groups, all read from the registry (built once there).
MATRIX_OPERATORS: tuple[str, ...] = ("cotan_laplacian",) + registry.names("scalar")[1:-1]
VECTOR_OPERATORS: tuple[str, ...] = ("angle_defect",)
INTEGER_OPERATORS: tuple[str, ...] = registry.names("topology")
FACE_OPERATORS: tuple[str, ...] = registry.names("face")
VERTEX_OPERATORS: tuple[str, ...] = registry.names("vertex")
FACE_CONNECTION_OPERATORS: tuple[str, ...] = registry.names("face_connection")
DEC_OPERATORS: tuple[str, ...] = registry.names("dec")
#: Every operator of the (V, F) protocol except DEC (kept for compatibility; see registry).
OPERATORS: tuple[str, ...] = tuple(n for n in REGISTRY if REGISTRY[n].part != "dec")


def design_singularities(V: np.ndarray, F: np.ndarray, n: int) -> dict:
    """The suite's singularity set for ``vertex_designed_indices[n=N]`` on a closed connected
    mesh: ``{face: Fraction(±1, n)}`` with ``n χ + 1`` faces of index +1/n and one of −1/n when
    ``n χ ≥ 0`` (else one +1/n and ``1 − n χ`` of −1/n), so the indices sum to χ (Poincaré–Hopf)
    and there is always at least one singularity of each sign. Faces are picked among
    well-shaped ones (shape quality 4√3 |t| / Σ|e|² > 0.8, 1 for equilateral; or the best
    tenth if fewer) by farthest-point sampling of centroids, starting from the best-shaped
    face: deterministic, spread out, and independent of any implementation. χ is computed
    from (V, F) (nV − nE + nF)."""
    from fractions import Fraction

    V, F = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    chi = V.shape[0] - len(canonical_edges(F)) + F.shape[0]
    kp, km = (n * chi + 1, 1) if n * chi >= 0 else (1, 1 - n * chi)
    P = V[F]
    E2 = ((P[:, [1, 2, 0]] - P[:, [2, 0, 1]]) ** 2).sum(axis=2)
    area = 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)
    quality = 4 * np.sqrt(3) * area / E2.sum(axis=1)  # 1 for equilateral, 0 for degenerate
    good = np.flatnonzero(quality > 0.8)
    if len(good) < kp + km:
        good = np.argsort(-quality)[: max(kp + km, len(F) // 10)]
    C = P.mean(axis=1)[good]
    first = int(np.argmax(quality[good]))
    chosen = [first]
    dist = np.linalg.norm(C - C[first], axis=1)
    for _ in range(kp + km - 1):  # over the k singularities (a handful), not over elements
        j = int(np.argmax(dist))
        chosen.append(j)
        dist = np.minimum(dist, np.linalg.norm(C - C[j], axis=1))
    return {int(good[j]): Fraction(1 if i < kp else -1, n) for i, j in enumerate(chosen)}


def mass_key(kind: str) -> str:
    """Canonical operator name of the mass matrix of ``kind`` (e.g. ``mass_matrix[galerkin]``)."""
    if kind not in MASS_KINDS:
        raise ValueError(f"unknown mass kind {kind!r}; expected one of {MASS_KINDS}")
    return registry.name("mass_matrix", kind=kind)


class Implementation:
    """Base class of adapters. Subclasses set ``name``, ``provides`` and override the methods
    of the operators they provide; the defaults raise :class:`UnsupportedOperator`.

    ``unsupported_reasons`` maps an operator name to a human-readable reason that is copied
    into the *skipped* result (e.g. "libigl has no signed circumcentric mass").
    """

    name: ClassVar[str] = "abstract"
    description: ClassVar[str] = ""
    provides: frozenset[str] = frozenset()
    #: Capabilities beyond the (V, F) operators, names from ``registry.CAPABILITIES``.
    capabilities: frozenset[str] = frozenset()
    unsupported_reasons: dict[str, str] = {}

    # -- metadata ---------------------------------------------------------------------------
    @property
    def version(self) -> str:
        """Version string of the wrapped library ("unknown" if it cannot be determined)."""
        return "unknown"

    def supports(self, operator: str) -> bool:
        """True if ``operator`` (a canonical name from :data:`OPERATORS`) is provided."""
        return operator in self.provides

    def reason_unsupported(self, operator: str) -> str:
        return self.unsupported_reasons.get(
            operator, f"{self.name} does not provide {operator}"
        )

    # -- operators (canonical conventions, see module docstring) ----------------------------
    def cotan_laplacian(self, V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
        raise UnsupportedOperator(self.name, "cotan_laplacian")

    def mass_matrix(self, V: np.ndarray, F: np.ndarray, kind: str) -> sp.csr_matrix:
        raise UnsupportedOperator(self.name, mass_key(kind))

    def angle_defect(self, V: np.ndarray, F: np.ndarray) -> np.ndarray:
        raise UnsupportedOperator(self.name, "angle_defect")

    def euler_characteristic(self, V: np.ndarray, F: np.ndarray) -> int:
        raise UnsupportedOperator(self.name, "euler_characteristic")

    def genus(self, V: np.ndarray, F: np.ndarray) -> int:
        raise UnsupportedOperator(self.name, "genus")

    def n_boundary_loops(self, V: np.ndarray, F: np.ndarray) -> int:
        raise UnsupportedOperator(self.name, "n_boundary_loops")

    def n_components(self, V: np.ndarray, F: np.ndarray) -> int:
        raise UnsupportedOperator(self.name, "n_components")

    def face_gradient(self, V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
        raise UnsupportedOperator(self.name, "face_gradient")

    def cr_gradient(self, V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
        raise UnsupportedOperator(self.name, "cr_gradient")

    def cr_laplacian(self, V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
        raise UnsupportedOperator(self.name, "cr_laplacian")

    def cr_mass_matrix(self, V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
        raise UnsupportedOperator(self.name, "cr_mass_matrix")

    def vertex_operator(self, V: np.ndarray, F: np.ndarray, name: str, n: int | None):
        raise UnsupportedOperator(self.name, name if n is None else f"vertex_{name}[n={n}]")

    def face_connection_operator(self, V: np.ndarray, F: np.ndarray, name: str, n: int | None):
        raise UnsupportedOperator(self.name, name if n is None else f"face_{name}[n={n}]")

    def face_field_indices(self, V: np.ndarray, F: np.ndarray, field: np.ndarray, n: int):
        raise UnsupportedOperator(self.name, f"face_field_indices[n={n}]")

    def field_indices(self, V: np.ndarray, F: np.ndarray, field: np.ndarray, n: int) -> np.ndarray:
        """Validated :meth:`face_field_indices`: (nV,) int64, n × index per vertex."""
        op = f"face_field_indices[n={n}]"
        if not self.supports(op):
            raise UnsupportedOperator(self.name, op, self.reason_unsupported(op))
        return registry.validate(registry.lookup(op), self.face_field_indices(V, F, field, n),
                                 self.name, V.shape[0], F.shape[0], None, F)

    def dec_d0(self, V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
        raise UnsupportedOperator(self.name, "dec_d0")

    def dec_d1(self, V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
        raise UnsupportedOperator(self.name, "dec_d1")

    def dec_star0(self, V: np.ndarray, F: np.ndarray, kind: str) -> sp.csr_matrix:
        raise UnsupportedOperator(self.name, f"dec_star0[{kind}]")

    def dec_star1(self, V: np.ndarray, F: np.ndarray, kind: str) -> sp.csr_matrix:
        raise UnsupportedOperator(self.name, f"dec_star1[{kind}]")

    def dec_star2(self, V: np.ndarray, F: np.ndarray) -> sp.csr_matrix:
        raise UnsupportedOperator(self.name, "dec_star2")

    # -- capabilities beyond (V, F) operators --------------------------------------------------
    def intrinsic(self):
        """An object giving this implementation's operators on an *intrinsic* mesh (faces and
        squared edge lengths, no positions), or None (the default: positions only).

        The object has ``provides`` (a subset of ``cotan_laplacian``, ``mass_matrix[KIND]``,
        ``angle_defect``, and ``harmonic`` for a harmonic 1-form basis), optionally
        ``reasons`` ({name: why missing}), and methods ``cotan_laplacian(F, l2)``,
        ``mass_matrix(F, l2, kind)``, ``angle_defect(F, l2)`` with the canonical conventions
        (``F`` (nF, 3) int64, ``l2`` (nF, 3) squared lengths of the edge opposite each
        corner). Declaring ``"intrinsic"`` in :attr:`capabilities` and returning such an
        object is the hook for edge-length libraries; the flat-torus studies use it."""
        return None

    # -- uniform, validated access used by the checks ----------------------------------------
    def evaluate(self, operator: str, V: np.ndarray, F: np.ndarray):
        """Evaluate a canonical operator and validate its type and shape (as declared in
        :mod:`verification.adapters.registry`).

        Raises :class:`UnsupportedOperator` if not provided and :class:`AdapterOutputError` if
        the result has the wrong shape/type (a finding about the implementation).
        """
        return registry.evaluate(self, operator, V, F)


def canonical_edges(F: np.ndarray) -> np.ndarray:
    """(nE, 2) canonical edges of ``F``: sorted pairs ``i < j``, lexicographic order."""
    return registry.canonical_edges(F)

"""Discrete connections on the dual graph, parallel transport, holonomy and homology generators.

Notes Part I §6 ("Discrete connection", Fig. 4; "Discrete holonomy") and the Introduction §3.4
(parallel transport, Eq. 3; curvature of a connection as holonomy).

Conventions (frozen by ``tests/test_face_connection.py``; chapter ``01_face_connections.py``)
------------------------------------------------------------------------------------------------
* **Dual edges.** Every *interior* primal edge ``e = (i, j)`` (canonical, ``i < j``) carries one
  dual edge, oriented from its left face ``L = edge_faces[e, 0]`` (the face traversing
  ``i → j``) to its right face ``R = edge_faces[e, 1]``. Dual-edge arrays have length
  ``nEi = #interior edges`` and follow the canonical edge order restricted to interior edges
  (:func:`interior_edges` gives the primal edge index of each dual edge). Boundary edges have no
  dual edge.
* **Complex encoding.** A face vector is ``z_f = ⟨u, e1_f⟩ + i⟨u, e2_f⟩`` in the face frame of
  ``mesh.face_frames`` (:func:`refimpl.face.to_complex`).
* **Levi-Civita transport (hinge map).** Rotating ``R`` about the shared edge into the plane of
  ``L`` is an isometry fixing the edge direction ``t = (p_j − p_i)/|p_j − p_i|``, so a vector
  keeps its angle to ``t``. With ``θ_f = arg`` of ``t`` in the frame of ``f``, transport from
  ``L`` to ``R`` is the multiplication ``z_R = exp(i ρ_e) z_L``, ``ρ_e = θ_R − θ_L`` wrapped to
  ``(−π, π]`` (radians). The reverse transport uses ``−ρ_e``.
* **Other connections** are Levi-Civita plus one angle ``φ_e`` per dual edge (the extra rotation
  in the target face, Fig. 4 centre-right): ``z_R = exp(i(ρ_e + φ_e)) z_L``. For the n-th power
  (n-RoSy in the power representation ``w = z^n``) the transport angle is ``n(ρ_e + φ_e)``.
* **Holonomy.** The counter-clockwise (seen from outside) loop of faces around vertex ``v``
  crosses the dual edge of ``e = (i, j)`` from ``R`` to ``L`` when ``v = i`` and from ``L`` to
  ``R`` when ``v = j``: the accumulated rotation is ``(d0ᵀ ρ)_v`` with the DEC incidence
  ``d0[e, j] = +1, d0[e, i] = −1`` restricted to interior edges. For an interior vertex it equals
  the angle defect ``κ_v = 2π − Σθ`` modulo 2π (a CCW turn by ``κ_v``). Boundary vertices have an
  open fan: no holonomy is defined there (:func:`vertex_holonomy` returns NaN).
* **Homology generators** of the dual graph (tree–cotree, Eppstein 2003; Crane et al. 2010 §5):
  a spanning tree ``T*`` of the dual graph, then a spanning tree ``T`` of the primal graph on the
  edges not in ``T*`` in which all boundary vertices are merged into one node; each interior edge
  in neither tree closes one dual cycle. Closed meshes have ``2g`` generators, meshes with
  boundary ``2g + b − 1`` (the loops around all but one boundary component included).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps

from ..cycles import bfs_spanning_forest, tree_cycles
from ..geometry import wrap_angle
from .frames import FaceFieldError, FieldShapeError, _require_mesh, check_face_field, to_complex

__all__ = [
    "FaceConnectionError",
    "interior_edges",
    "dual_incidence",
    "vertex_incidence",
    "levi_civita_connection",
    "transport",
    "transport_path",
    "vertex_holonomy",
    "holonomy_residual",
    "DualGenerators",
    "dual_generators",
    "cycle_holonomy",
    "wrap_angle",
]


class FaceConnectionError(FaceFieldError):
    """Bad input to a face (dual-graph) connection routine: connection angles of the wrong
    length or non-finite, a face path whose consecutive faces are not adjacent, or a dual edge
    whose circumcentric weight does not exist (:func:`refimpl.face.dual_edge_weights`)."""


def interior_edges(mesh) -> np.ndarray:
    """(nEi,) int64: the canonical (primal) index of each dual edge, ascending."""
    _require_mesh(mesh)
    return np.flatnonzero(~np.asarray(mesh.is_boundary_edge)).astype(np.int64)


def dual_incidence(mesh) -> sps.csr_matrix:
    """``(nEi, nF)`` CSR: the dual ``d0`` (coboundary of face values along oriented dual edges):
    row ``e`` has ``−1`` at its left face and ``+1`` at its right face, so ``(D a)_e = a_R − a_L``.
    Dimensionless."""
    ie = interior_edges(mesh)
    ef = np.asarray(mesh.edge_faces)[ie]
    nEi = len(ie)
    cols = ef.reshape(-1)
    data = np.tile([-1.0, 1.0], nEi)
    indptr = np.arange(0, 2 * nEi + 1, 2)
    return sps.csr_matrix((data, cols, indptr), shape=(nEi, mesh.n_faces))


def vertex_incidence(mesh) -> sps.csr_matrix:
    """``(nV, nEi)`` CSR: ``d0ᵀ`` restricted to interior edges, ``+1`` at ``(j, e)``, ``−1`` at
    ``(i, e)`` for ``e = (i, j)``; ``(C α)_v`` is the rotation accumulated by a dual 1-form ``α``
    around the counter-clockwise face loop of ``v`` (module docstring)."""
    ie = interior_edges(mesh)
    E = np.asarray(mesh.edges)[ie]
    nEi = len(ie)
    rows = E.reshape(-1)
    cols = np.repeat(np.arange(nEi), 2)
    data = np.tile([-1.0, 1.0], nEi)
    return sps.csr_matrix((data, (rows, cols)), shape=(mesh.n_vertices, nEi))


def levi_civita_connection(mesh) -> np.ndarray:
    """(nEi,) float64 radians in ``(−π, π]``: the discrete Levi-Civita connection ``ρ_e`` of
    the hinge map (notes Part I §6, Fig. 4), per dual edge ``L → R`` (module docstring):
    ``ρ_e = arg_R(t) − arg_L(t)`` for the unit edge direction ``t``; ``z_R = exp(iρ_e) z_L``."""
    ie = interior_edges(mesh)
    ef = np.asarray(mesh.edge_faces)[ie]
    if getattr(mesh, "is_intrinsic", False):
        return _intrinsic_connection(mesh, ie, ef)
    t = np.asarray(mesh.edge_vectors)[ie]
    t = t / np.asarray(mesh.edge_lengths)[ie, None]
    fr = np.asarray(mesh.face_frames)  # (nF, 2, 3)
    theta = []
    for side in (0, 1):  # the two faces of the hinge, not a loop over elements
        frs = fr[ef[:, side]]
        theta.append(np.arctan2(np.einsum("ec,ec->e", frs[:, 1], t),
                                np.einsum("ec,ec->e", frs[:, 0], t)))
    return wrap_angle(theta[1] - theta[0])


def _intrinsic_connection(mesh, ie, ef):
    """ρ_e of an intrinsic mesh (edge lengths only): the same formula with each face's frame
    taken in its own isometric layout (``mesh.face_layouts``: corner 0 at the origin, corner 1
    on +x, i.e. ``e1`` along corner 0 → corner 1 as the embedded face frames), and ``t`` the
    canonical direction i → j of the edge in that layout."""
    P = np.asarray(mesh.face_layouts)[:, :, :2]
    loc = np.asarray(mesh.edge_local_index)[ie]
    sg = np.asarray(mesh.face_edge_signs)
    theta = []
    for side in (0, 1):  # the two faces of the hinge, not a loop over elements
        f, k = ef[:, side], loc[:, side]
        a, b = P[f, (k + 1) % 3], P[f, (k + 2) % 3]  # local edge k runs corner k+1 -> k+2
        t = (b - a) * sg[f, k][:, None]
        theta.append(np.arctan2(t[:, 1], t[:, 0]))
    return wrap_angle(theta[1] - theta[0])


def _check_dual(mesh, alpha, name):
    a = np.asarray(alpha, dtype=np.float64)
    nEi = len(interior_edges(mesh))
    if a.shape != (nEi,):
        raise FaceConnectionError(f"{name} must be one angle per dual (interior) edge, shape "
                               f"({nEi},), got {a.shape}")
    if not np.isfinite(a).all():
        raise FaceConnectionError(f"{name} has non-finite entries")
    return a


def _connection(mesh, adjustment):
    rho = levi_civita_connection(mesh)
    if adjustment is not None:
        rho = rho + _check_dual(mesh, adjustment, "adjustment")
    return rho


def transport(mesh, u, *, adjustment=None, n: int = 1, reverse: bool = False) -> np.ndarray:
    """Parallel transport of face vectors across every dual edge (Fig. 4).

    Parameters
    ----------
    u : (nF, 3) world vectors (tangent) or (nF,) complex face-frame encoding.
    adjustment : (nEi,) radians or None — the connection is ``ρ + adjustment``.
    n : symmetry order; with ``n > 1`` ``u`` must be complex and is read in the power
        representation (rotated by ``n(ρ + φ)``).
    reverse : transport ``R → L`` instead of ``L → R``.

    Returns
    -------
    (nEi,) complex128: the value of ``u`` from the source face of each dual edge, expressed in the
    frame of its target face (``L → R``: ``exp(i n(ρ+φ)) z_L``).
    """
    ie = interior_edges(mesh)
    ef = np.asarray(mesh.edge_faces)[ie]
    z = _as_complex(mesh, u, n)
    ang = n * _connection(mesh, adjustment)
    if reverse:
        return np.exp(-1j * ang) * z[ef[:, 1]]
    return np.exp(1j * ang) * z[ef[:, 0]]


def _as_complex(mesh, u, n=1):
    arr = np.asarray(u)
    if arr.shape == (mesh.n_faces,) and np.iscomplexobj(arr):
        return arr.astype(np.complex128)
    if n != 1:
        raise FieldShapeError("for n > 1 pass the power representation, (nF,) complex")
    return to_complex(mesh, check_face_field(mesh, arr))


def transport_path(mesh, faces, z0: complex, *, adjustment=None) -> np.ndarray:
    """Transport one vector along a path of faces (consecutive faces share an interior edge).

    ``faces``: (k,) int face indices; ``z0``: the complex vector in the frame of ``faces[0]``.
    Returns (k,) complex128, the transported vector in the frame of each face of the path
    (Eq. 3 discretized: a product of the dual-edge rotations). Raises
    :class:`FaceConnectionError` if two consecutive faces are not adjacent.
    """
    faces = np.asarray(faces, dtype=np.int64)
    if faces.ndim != 1 or len(faces) == 0:
        raise FaceConnectionError("faces must be a non-empty 1-d array")
    if faces.min() < 0 or faces.max() >= mesh.n_faces:
        raise FaceConnectionError("face index out of range")
    rho = _connection(mesh, adjustment)
    ie = interior_edges(mesh)
    ef = np.asarray(mesh.edge_faces)[ie]
    a, b = faces[:-1], faces[1:]
    key = ef[:, 0] * mesh.n_faces + ef[:, 1]
    order = np.argsort(key)
    kfw = a * mesh.n_faces + b
    kbw = b * mesh.n_faces + a
    pf = np.clip(np.searchsorted(key[order], kfw), 0, len(key) - 1)
    pb = np.clip(np.searchsorted(key[order], kbw), 0, len(key) - 1)
    fw = key[order][pf] == kfw
    bw = key[order][pb] == kbw
    if not np.all(fw | bw):
        bad = np.flatnonzero(~(fw | bw))
        raise FaceConnectionError(f"faces {faces[bad[0]]} and {faces[bad[0] + 1]} do not share an "
                               "interior edge")
    step = np.where(fw, rho[order][pf], -rho[order][pb])
    return complex(z0) * np.exp(1j * np.concatenate([[0.0], np.cumsum(step)]))


def vertex_holonomy(mesh, adjustment=None) -> np.ndarray:
    """(nV,) float64 radians: rotation accumulated by parallel transport once around the
    counter-clockwise face loop of each interior vertex, ``(d0ᵀ(ρ + φ))_v`` (module docstring),
    **not** wrapped (the raw sum of wrapped dual-edge angles). Modulo 2π it equals the angle
    defect ``κ_v`` for the Levi-Civita connection (notes Part I §6, "Discrete holonomy").
    NaN at boundary vertices (open fans)."""
    h = vertex_incidence(mesh) @ _connection(mesh, adjustment)
    h[np.asarray(mesh.is_boundary_vertex)] = np.nan
    return h


def holonomy_residual(mesh) -> np.ndarray:
    """(nV,) radians: ``wrap(holonomy_v − κ_v)`` at interior vertices (0 up to round-off), NaN on
    the boundary."""
    return wrap_angle(vertex_holonomy(mesh) - np.asarray(mesh.angle_defects))


@dataclass(frozen=True)
class DualGenerators:
    """Tree–cotree homology generators of the dual graph.

    Attributes
    ----------
    cycles : (nEi, k) CSR, entries ``±1``: signed dual-edge chain of each generator (``+1`` if
        the cycle runs ``L → R``); ``cycles.T @ α`` is the rotation of a dual 1-form ``α`` around
        each generator.
    edges : (k,) primal edge index of the interior edge that closes each generator.
    dual_tree : (nEi,) bool, dual edges in the spanning tree ``T*``.
    primal_tree : (nE,) bool, primal edges in ``T`` (boundary edges excluded).
    root : the root face of ``T*`` (per component: ``roots``).
    """

    cycles: sps.csr_matrix
    edges: np.ndarray
    dual_tree: np.ndarray
    primal_tree: np.ndarray
    roots: np.ndarray


def dual_generators(mesh) -> DualGenerators:
    """Tree–cotree generators of the dual graph's first homology (module docstring).

    Returns a :class:`DualGenerators` with ``k = 2g`` cycles on a closed surface and
    ``2g + b − 1`` with ``b`` boundary loops (summed over components). The tree paths are found
    by one sparse triangular solve with the dual tree incidence (``Dᵀ_T c = δ_f − δ_root``).
    """
    _require_mesh(mesh)
    ie = interior_edges(mesh)
    nEi = len(ie)
    ef = np.asarray(mesh.edge_faces)[ie]
    nF = mesh.n_faces
    tree_ids, roots, flab = bfs_spanning_forest(nF, ef[:, 0], ef[:, 1], np.arange(nEi))
    dual_tree = np.zeros(nEi, dtype=bool)
    dual_tree[tree_ids] = True
    # primal spanning forest on edges not crossed by T*, boundary vertices merged into node nV
    E = np.asarray(mesh.edges)
    bv = np.asarray(mesh.is_boundary_vertex)
    node = np.where(bv, mesh.n_vertices, np.arange(mesh.n_vertices))
    rest = ie[~dual_tree]
    u, v = node[E[rest, 0]], node[E[rest, 1]]
    loop = u == v  # both endpoints on the boundary: a self-loop of the merged node
    pt_ids, _, _ = bfs_spanning_forest(mesh.n_vertices + 1, u[~loop], v[~loop],
                                        np.flatnonzero(~loop))
    primal_tree = np.zeros(mesh.n_edges, dtype=bool)
    primal_tree[rest[pt_ids]] = True
    gen_local = np.flatnonzero(~dual_tree & ~primal_tree[ie])  # dual-edge indices
    k = len(gen_local)
    if k == 0:
        return DualGenerators(sps.csr_matrix((nEi, 0)), np.zeros(0, np.int64), dual_tree,
                              primal_tree, roots)
    Z = tree_cycles(dual_incidence(mesh), np.flatnonzero(dual_tree), roots, gen_local,
                    ef[gen_local, 0], ef[gen_local, 1])
    return DualGenerators(sps.csr_matrix(Z), ie[gen_local], dual_tree, primal_tree, roots)


def cycle_holonomy(mesh, generators: DualGenerators | None = None, adjustment=None) -> np.ndarray:
    """(k,) radians, unwrapped: rotation of the transport ``ρ + φ`` around each generator
    (``cycles.T @ (ρ + φ)``). Compare modulo 2π (or 2π/n for n-RoSy fields)."""
    g = dual_generators(mesh) if generators is None else generators
    return g.cycles.T @ _connection(mesh, adjustment)

"""Validated, immutable triangle meshes with cached topology and geometry.

:class:`MetricMesh` is the intrinsic part that every mesh has: faces, their topology
(:mod:`refimpl.topology`) and a discrete metric (squared edge lengths and face areas, hence
angles, cotangents, dual areas and angle defects, :mod:`refimpl.geometry`). Two classes
complete it: :class:`TriMesh` adds vertex positions (and what needs them: normals, world
frames), :class:`IntrinsicTriMesh` is given by its edge lengths. Each derived quantity is a
cached property calling a pure function, so the functions can be used and tested on their
own. Every array handed out is :func:`frozen`: it cannot be made writeable, so a changed mesh
is a new mesh (see :meth:`MetricMesh.with_vertices`), and no cache ever needs invalidating.
"""

from __future__ import annotations

import dataclasses
from abc import ABCMeta
from functools import cached_property
from os import PathLike

import numpy as np
import scipy.sparse as sps

from . import geometry as G
from . import topology as T
from .errors import IntrinsicMeshError
from .io import read_mesh
from .validation import validate, validate_lengths

__all__ = ["MetricMesh", "TriMesh", "IntrinsicTriMesh", "frozen"]


def frozen(a) -> np.ndarray:
    """A read-only copy of the array ``a`` that no caller can make writeable again.

    ``a.flags.writeable = False`` alone is a request that ``a.flags.writeable = True`` undoes.
    The copy returned here is a view of an immutable ``bytes`` object, so numpy refuses to
    make it (or any view of it) writeable: setting the flag raises ``ValueError``, as does
    every in-place write. An array that is already backed that way is returned as is.
    Costs one copy of the data (the original is released when the caller drops it)."""
    a = np.asarray(a)
    if _is_frozen(a):
        return a
    if a.dtype.hasobject:
        raise TypeError(f"cannot freeze an array of Python objects (dtype {a.dtype})")
    return np.frombuffer(a.tobytes(), dtype=a.dtype).reshape(a.shape)


def _is_frozen(a: np.ndarray) -> bool:
    base = a
    while isinstance(base, np.ndarray):
        base = base.base
    return isinstance(base, bytes) and not a.flags.writeable


class _FrozenIncidence(T.EdgeIncidence):
    """:class:`refimpl.topology.EdgeIncidence` whose arrays, including the lazily computed
    ``face_edge_signs``, are :func:`frozen`."""

    @cached_property
    def face_edge_signs(self) -> np.ndarray:
        return frozen(T.EdgeIncidence.face_edge_signs.func(self))


def _freeze(value, memo: dict | None = None):
    """``value`` with every array inside it :func:`frozen`: arrays, tuples of values, an
    :class:`~refimpl.topology.EdgeIncidence` (as a :class:`_FrozenIncidence`), CSR/CSC
    matrices (data, indices, indptr); Python scalars and ``None`` pass through. ``memo``
    (id -> frozen copy) keeps arrays shared by several values shared after freezing."""
    memo = {} if memo is None else memo
    if isinstance(value, np.ndarray):
        key = id(value)
        if key not in memo:
            memo[key] = (value, frozen(value))  # keep value alive: ids stay unique
        return memo[key][1]
    if isinstance(value, tuple):
        return tuple(_freeze(v, memo) for v in value)
    if isinstance(value, T.EdgeIncidence):
        out = _FrozenIncidence(**{f.name: _freeze(getattr(value, f.name), memo)
                                  for f in dataclasses.fields(value)})
        if "face_edge_signs" in value.__dict__:
            out.__dict__["face_edge_signs"] = _freeze(value.__dict__["face_edge_signs"], memo)
        return out
    if sps.issparse(value) and value.format in ("csr", "csc"):
        out = type(value)((_freeze(value.data, memo), _freeze(value.indices, memo),
                           _freeze(value.indptr, memo)), shape=value.shape, copy=False)
        out.has_sorted_indices = value.has_sorted_indices
        return out
    if value is None or isinstance(value, (bool, int, float, np.generic)):
        return value
    raise TypeError(f"a mesh cannot cache a {type(value).__name__}: no frozen form")


def _store(mesh, **values) -> None:
    """Set the fields of a new mesh, frozen together (arrays shared between the values stay
    shared): the only place besides :class:`_cached` that writes a mesh's ``__dict__``."""
    memo: dict = {}
    for name, value in values.items():
        mesh.__dict__[name] = _freeze(value, memo)


class _cached:
    """Like :func:`functools.cached_property`, for immutable meshes: the value is computed on
    first access, passed through :func:`_freeze` and stored in the instance ``__dict__``
    (which then shadows this descriptor, so later reads cost a dict lookup)."""

    def __init__(self, func):
        self.func = func
        self.__doc__ = func.__doc__
        self.__wrapped__ = func

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, instance, owner=None):
        if instance is None:
            return self
        value = _freeze(self.func(instance))
        instance.__dict__[self.name] = value
        return value


class MetricMesh(metaclass=ABCMeta):
    """The intrinsic part of every mesh: an oriented 2-manifold triangle mesh (possibly with
    boundary and several components) and a discrete metric, without vertex positions.

    Not built directly: :class:`TriMesh` (positions) and :class:`IntrinsicTriMesh` (edge
    lengths) are its two forms; every operator of the notes that depends on the metric only
    accepts either.

    Attributes set by the constructors (validated, frozen)
    -----------------------------------------------------
    F : (nF, 3) int64
        Faces, counter-clockwise seen from outside (after any orientation repair).
    vertex_map : (n_input_vertices,) int64
        New index of every input vertex, -1 for vertices dropped by ``remove_unreferenced``.
    flipped_faces : (k,) int64
        Faces reversed by ``repair_orientation`` (empty otherwise).
    next_corner_ccw : (3 nF,) int64
        :func:`refimpl.topology.corner_next_ccw`, computed by the manifold checks.
    local_edge_lengths_squared : (nF, 3) float64
        Squared length of the edge opposite corner k (length^2).
    face_areas : (nF,) float64
        |t| (length^2).

    Everything else is a cached property (:class:`_cached`). Conventions are those of
    :mod:`refimpl.topology` (edges, local numbering, signs) and of :mod:`refimpl.geometry`;
    chapter ``00_conventions`` explains them with pictures.
    """

    #: False for a mesh with vertex positions; True for :class:`IntrinsicTriMesh`.
    is_intrinsic: bool

    def __init__(self, *args, **kwargs):
        raise TypeError("MetricMesh is the common base: build a TriMesh(V, F) or an "
                        "IntrinsicTriMesh (TriMesh.from_lengths(F, lengths))")

    @classmethod
    def from_lengths(cls, F, lengths, *, n_vertices: int | None = None,
                     repair_orientation: bool = False) -> "IntrinsicTriMesh":
        """A validated intrinsic mesh: faces ``F`` and one length per canonical edge.

        See :class:`IntrinsicTriMesh` (the class returned) for the parameters, the checks and
        which quantities exist without vertex positions."""
        return IntrinsicTriMesh(F, lengths, n_vertices=n_vertices,
                                repair_orientation=repair_orientation)

    def with_vertices(self, V) -> "TriMesh":
        """A new mesh with the same faces and new positions (validated again)."""
        return TriMesh(V, self.F)

    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is immutable; cannot set {name!r}")

    def __delattr__(self, name):
        raise AttributeError(f"{type(self).__name__} is immutable; cannot delete {name!r}")

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        return self

    def __setstate__(self, state):
        # unpickling: the arrays arrive as fresh writeable copies; freeze them again
        _store(self, **state)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(nV={self.n_vertices}, nE={self.n_edges}, "
                f"nF={self.n_faces}, chi={self.euler_characteristic}, genus={self.genus}, "
                f"boundary_loops={self.n_boundary_loops}, components={self.n_components})")

    def _store_faces(self, faces, **values) -> None:
        """Store a :class:`refimpl.validation.ValidatedFaces` and further fields."""
        _store(self, F=faces.F, _n_vertices=faces.n_vertices, _incidence=faces.incidence,
               vertex_map=faces.vertex_map, flipped_faces=faces.flipped_faces,
               next_corner_ccw=faces.next_corner, **values)

    # ---------------------------------------------------------------- sizes
    @property
    def n_vertices(self) -> int:
        return self._n_vertices

    @property
    def n_faces(self) -> int:
        return len(self.F)

    @property
    def n_edges(self) -> int:
        return len(self._incidence.edges)

    # ---------------------------------------------------------------- topology
    @property
    def edges(self) -> np.ndarray:
        """(nE, 2) int64: canonical edges (i, j), i < j, sorted lexicographically."""
        return self._incidence.edges

    @property
    def face_edges(self) -> np.ndarray:
        """(nF, 3) int64: global index of local edge k (the edge opposite corner k)."""
        return self._incidence.face_edges

    @property
    def face_edge_signs(self) -> np.ndarray:
        """(nF, 3) float64: +1 if face f traverses local edge k from low to high vertex index."""
        return self._incidence.face_edge_signs

    @property
    def edge_faces(self) -> np.ndarray:
        """(nE, 2) int64: (face traversing the edge low->high, face traversing it high->low);
        -1 where the edge is on the boundary. Column 0 is the face to the left of the edge
        oriented low->high, seen from outside."""
        return self._edge_faces_local[0]

    @property
    def edge_local_index(self) -> np.ndarray:
        """(nE, 2) int64: local index k of the edge within each face of ``edge_faces``."""
        return self._edge_faces_local[1]

    @_cached
    def _slot_table(self) -> np.ndarray:
        return T.edge_slot_table(self._incidence)[0]

    @_cached
    def _edge_faces_local(self):
        return T.edge_faces_table(self._slot_table)

    @_cached
    def _vertex_pattern(self):
        """CSR structure shared by the vertex operators (:func:`T.vertex_csr_pattern`)."""
        return T.vertex_csr_pattern(self.edges, self.n_vertices)

    @_cached
    def is_boundary_edge(self) -> np.ndarray:
        """(nE,) bool: edges with exactly one incident face."""
        return self._incidence.edge_face_count == 1

    @_cached
    def is_boundary_vertex(self) -> np.ndarray:
        """(nV,) bool: vertices on a boundary edge."""
        mask = np.zeros(self.n_vertices, dtype=bool)
        mask[self.edges[self.is_boundary_edge].ravel()] = True
        return mask

    @_cached
    def boundary_loops(self) -> tuple:
        """Ordered boundary loops: a tuple of int64 vertex arrays, each running the way its
        faces traverse it (the surface lies to the left), starting at its smallest vertex."""
        he = T.boundary_halfedges(self.F, self._incidence.edge_face_count, self.face_edges)
        return tuple(T.boundary_loops(he, self.n_vertices))

    @property
    def n_boundary_loops(self) -> int:
        return len(self.boundary_loops)

    @_cached
    def _components(self):
        return T.face_adjacency_components(self._incidence)

    @property
    def n_components(self) -> int:
        """Number of connected components (edge-connected = vertex-connected on a manifold)."""
        return self._components[0]

    @property
    def face_components(self) -> np.ndarray:
        """(nF,) int64: component label of every face, 0..n_components-1."""
        return self._components[1]

    @_cached
    def vertex_components(self) -> np.ndarray:
        """(nV,) int64: component label of every vertex."""
        label = np.empty(self.n_vertices, dtype=np.int64)
        label[self.F.ravel()] = np.repeat(self.face_components, 3)
        return label

    @_cached
    def euler_characteristic(self) -> int:
        """chi = nV - nE + nF."""
        return int(self.n_vertices - self.n_edges + self.n_faces)

    @_cached
    def component_euler_characteristic(self) -> np.ndarray:
        """(n_components,) int64: chi of every component."""
        n = self.n_components
        v = np.bincount(self.vertex_components, minlength=n)
        e = np.bincount(self.vertex_components[self.edges[:, 0]], minlength=n)
        f = np.bincount(self.face_components, minlength=n)
        return (v - e + f).astype(np.int64)

    @_cached
    def component_boundary_loops(self) -> np.ndarray:
        """(n_components,) int64: number of boundary loops of every component."""
        firsts = np.array([loop[0] for loop in self.boundary_loops], dtype=np.int64)
        return np.bincount(self.vertex_components[firsts],
                           minlength=self.n_components).astype(np.int64)

    @_cached
    def component_genus(self) -> np.ndarray:
        """(n_components,) int64: g_c = (2 - chi_c - b_c) / 2 for each component."""
        twice = 2 - self.component_euler_characteristic - self.component_boundary_loops
        return twice // 2

    @property
    def genus(self) -> int:
        """Total genus: the sum of the components' genera."""
        return int(self.component_genus.sum())

    @_cached
    def _one_rings(self):
        return tuple(T.one_rings(self.F, self.next_corner_ccw, self.n_vertices))

    @property
    def one_ring_offsets(self) -> np.ndarray:
        """(nV + 1,) int64: ring of v is ``one_ring_vertices[offsets[v]:offsets[v+1]]``."""
        return self._one_rings[0]

    @property
    def one_ring_vertices(self) -> np.ndarray:
        """Neighbours of every vertex, CCW seen from outside (boundary rings start at the
        neighbour across the outgoing boundary edge and end at the incoming one)."""
        return self._one_rings[1]

    @property
    def one_ring_faces(self) -> np.ndarray:
        """Aligned with ``one_ring_vertices``: the face between neighbour i and i+1; -1 in the
        last slot of a boundary ring."""
        return self._one_rings[2]

    def one_ring(self, v: int) -> np.ndarray:
        """CCW neighbours of vertex ``v`` (convenience accessor for one vertex)."""
        o = self.one_ring_offsets
        return self.one_ring_vertices[o[v]:o[v + 1]]

    # ---------------------------------------------------------------- metric
    @_cached
    def mean_edge_length(self) -> float:
        """Mean edge length, the mesh size h reported by refinement families."""
        return float(self.edge_lengths.mean())

    @_cached
    def corner_angles(self) -> np.ndarray:
        """(nF, 3): angle at each corner (radians)."""
        return G.corner_angles_from(self.local_edge_lengths_squared, self.face_areas)

    @_cached
    def cotangents(self) -> np.ndarray:
        """(nF, 3): cot of each corner angle; weighs the opposite local edge."""
        return G.cotangents_from(self.local_edge_lengths_squared, self.face_areas)

    @_cached
    def barycentric_areas(self) -> np.ndarray:
        """(nV,): one third of the one-ring area (the notes' a_i)."""
        return G.barycentric_areas(self.F, self.face_areas, self.n_vertices)

    @_cached
    def circumcentric_areas(self) -> np.ndarray:
        """(nV,): signed circumcentric dual areas (DEC star0); negative possible if obtuse."""
        return G.circumcentric_areas(self.F, self.local_edge_lengths_squared, self.cotangents,
                                     self.n_vertices)

    @_cached
    def angle_defects(self) -> np.ndarray:
        """(nV,): 2 pi - sum(theta) inside, pi - sum(theta) on the boundary; sums to 2 pi chi."""
        return G.angle_defects(self.F, self.corner_angles, self.is_boundary_vertex)

    @_cached
    def face_layouts(self) -> np.ndarray:
        """(nF, 3, 3): every face laid out on its own, isometrically, in the z = 0 plane
        (:func:`refimpl.geometry.face_layouts_from_lengths`): the input of per-face kernels
        that depend on corner positions only up to rigid motions."""
        l2 = self.local_edge_lengths_squared
        e = np.frexp(np.sqrt(l2.max(axis=1)))[1]  # laid out at unit scale: no overflow
        return np.ldexp(G.face_layouts_from_lengths(np.ldexp(l2, -2 * e[:, None])),
                        e[:, None, None])


class TriMesh(MetricMesh):
    """A triangle mesh with vertex positions: a :class:`MetricMesh` whose metric is induced
    by the positions, plus the quantities that need them (edge vectors, normals, world
    tangent frames).

    Parameters
    ----------
    V : (nV, 3) array_like of float
        Vertex positions (copied to float64).
    F : (nF, 3) array_like of int
        Faces as vertex indices, counter-clockwise seen from outside (copied to int64).
    repair_orientation : bool
        If the mesh is orientable but some faces disagree with their neighbours, reverse the
        smallest set of faces that makes it consistent (per component, the larger class keeps
        its orientation) instead of raising. ``flipped_faces`` lists them.
    remove_unreferenced : bool
        Drop vertices used by no face instead of raising; ``vertex_map`` maps input vertex
        indices to new ones (-1 for dropped vertices).

    Raises
    ------
    refimpl.MeshError
        A subclass naming the defect and the offending elements (see :mod:`refimpl.errors`
        and :func:`refimpl.validation.validate` for the order of the checks).

    Notes
    -----
    Besides the attributes of :class:`MetricMesh`, the constructor sets ``V`` (nV, 3) and
    ``face_area_vectors`` (nF, 3) = (p1-p0) x (p2-p0) = 2 |t| n, both from validation
    (:func:`refimpl.geometry.face_metric`). :class:`IntrinsicTriMesh` is registered as a
    virtual subclass, so ``isinstance(m, TriMesh)`` holds for every mesh refimpl builds, as
    it did when the intrinsic class inherited from this one; it inherits nothing from it.
    """

    is_intrinsic = False

    def __init__(self, V, F, *, repair_orientation: bool = False,
                 remove_unreferenced: bool = False):
        checked = validate(V, F, repair_orientation=repair_orientation,
                           remove_unreferenced=remove_unreferenced)
        self._store_faces(checked.faces, V=checked.V,
                          face_area_vectors=checked.face_area_vectors,
                          local_edge_lengths_squared=checked.local_edge_lengths_squared,
                          face_areas=checked.face_areas)

    @classmethod
    def from_file(cls, path: str | PathLike, **kwargs) -> "TriMesh":
        """Read OBJ, OFF, PLY or STL (see :func:`refimpl.io.read_mesh`) and validate."""
        V, F = read_mesh(path)
        return cls(V, F, **kwargs)

    # ---------------------------------------------------------------- embedding
    @_cached
    def edge_vectors(self) -> np.ndarray:
        """(nE, 3): p_j - p_i for edge (i, j)."""
        return self.V[self.edges[:, 1]] - self.V[self.edges[:, 0]]

    @_cached
    def edge_lengths(self) -> np.ndarray:
        """(nE,): |e|."""
        return np.linalg.norm(self.edge_vectors, axis=1)

    @_cached
    def face_normals(self) -> np.ndarray:
        """(nF, 3): unit normals (outward for CCW faces)."""
        return self.face_area_vectors / (2.0 * self.face_areas[:, None])

    @_cached
    def vertex_normals(self) -> np.ndarray:
        """(nV, 3): unit, angle-weighted vertex normals."""
        return G.vertex_normals(self.V, self.F, self.corner_angles, self.face_normals)

    @_cached
    def face_frames(self) -> np.ndarray:
        """(nF, 2, 3): (e1, e2) per face, e1 along p[F[f,1]] - p[F[f,0]], e2 = n x e1."""
        return G.face_frames(self.V, self.F, self.face_normals)

    @_cached
    def vertex_frames(self) -> np.ndarray:
        """(nV, 2, 3): (e1, e2) per vertex, e1 along the first one-ring edge projected onto
        the tangent plane of ``vertex_normals``, e2 = n x e1."""
        return G.vertex_frames(self.V, self.vertex_normals, self.one_ring_offsets,
                               self.one_ring_vertices)



class _NeedsEmbedding:
    """Class attribute of :class:`IntrinsicTriMesh` for a quantity that needs vertex
    positions: reading it raises :class:`refimpl.errors.IntrinsicMeshError` naming it. (A
    plain missing attribute would give an AttributeError that says nothing about why.)"""

    def __init__(self, what: str):
        self.what = what

    def __get__(self, instance, owner=None):
        if instance is None:
            return self
        raise IntrinsicMeshError(self.what)


class IntrinsicTriMesh(MetricMesh):
    """A triangle mesh given by its connectivity and edge lengths only (a discrete metric, no
    embedding): built by :meth:`TriMesh.from_lengths`.

    A flat torus, for instance, has no simple isometric polyhedral embedding in R^3, but its
    metric is a list of edge lengths (:func:`refimpl.families.flat_torus`). Every quantity of
    the notes that depends on the metric alone is available (:class:`MetricMesh`) and computed
    from the lengths by the ``*_from_lengths`` functions of :mod:`refimpl.geometry`: edge
    lengths (as given), face areas (Heron), corner angles, cotangents, barycentric and
    circumcentric dual areas, angle defects, hence the cotan Laplacian (notes Part I
    Eq. 11), the mass matrices and the DEC operators (Part II Sec. 3).

    Quantities that need positions in R^3 -- ``V``, ``edge_vectors``, ``face_area_vectors``,
    ``face_normals``, ``vertex_normals``, ``face_frames``, ``vertex_frames`` and everything
    built on them (world-vector conversions, ambient de Rham maps, ...) -- raise
    :class:`refimpl.errors.IntrinsicMeshError`; no placeholder value is ever returned.

    Parameters
    ----------
    F : (nF, 3) array_like of int
        Faces, counter-clockwise (this fixes the orientation of the abstract surface).
    lengths : (nE,) array_like of float
        Length of every canonical edge (the sorted pairs (i, j), i < j, of ``F`` in
        lexicographic order, i.e. the order of ``mesh.edges``), in any length unit; finite
        and positive.
    n_vertices : int, optional
        Number of vertices (default ``F.max() + 1``); every vertex must be used by a face.
    repair_orientation : bool
        As for :class:`TriMesh` (the edge set, hence the order of ``lengths``, is unchanged).

    Raises
    ------
    refimpl.MeshError
        The checks of :func:`refimpl.validation.validate_lengths`: the combinatorial ones
        of :class:`TriMesh` (indices, repeated vertices, unreferenced vertices, duplicates,
        non-manifold edges and vertices, orientation), then
        :class:`~refimpl.errors.ArrayShapeError` or :class:`~refimpl.errors.EdgeLengthError`
        for lengths of the wrong shape, non-finite or <= 0,
        :class:`~refimpl.errors.TriangleInequalityError` naming the faces whose lengths
        violate the triangle inequality or attain it up to rounding (the threshold of the
        zero-area check of embedded meshes), :class:`~refimpl.errors.MeshScaleError` for
        lengths beyond the float64 range of the operators.
    """

    is_intrinsic = True

    def __init__(self, F, lengths, *, n_vertices: int | None = None,
                 repair_orientation: bool = False):
        checked = validate_lengths(F, lengths, n_vertices=n_vertices,
                                   repair_orientation=repair_orientation)
        self._store_faces(checked.faces, edge_lengths=checked.edge_lengths,
                          local_edge_lengths_squared=checked.local_edge_lengths_squared,
                          face_areas=checked.face_areas)

    V = _NeedsEmbedding("V (vertex positions)")
    edge_vectors = _NeedsEmbedding("edge_vectors")
    face_area_vectors = _NeedsEmbedding("face_area_vectors")
    face_normals = _NeedsEmbedding("face_normals")
    vertex_normals = _NeedsEmbedding("vertex_normals")
    face_frames = _NeedsEmbedding("face_frames (world-space tangent frames)")
    vertex_frames = _NeedsEmbedding("vertex_frames (world-space tangent frames)")


TriMesh.register(IntrinsicTriMesh)

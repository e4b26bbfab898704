"""Reading meshes from files: strict, bounded, vectorized readers for OBJ, OFF, PLY and STL
(:mod:`refimpl._readers`). Polygons are fan-triangulated (with a warning), and STL's per-facet
vertex soup is welded on exact coordinate equality, since STL stores no connectivity at all.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ._readers._text import fan_triangles
from ._readers.obj import read_obj
from ._readers.off import read_off
from ._readers.ply import read_ply
from ._readers.stl import read_stl
from .errors import MeshParseError

__all__ = ["read_mesh", "fan_triangulate", "PolygonMeshWarning"]


class PolygonMeshWarning(UserWarning):
    """A file held non-triangular faces, which were fan-triangulated on load."""


def fan_triangulate(polygons: np.ndarray, source: str = "input") -> np.ndarray:
    """Split (nP, k) polygons (k >= 3; rows padded with -1 for shorter polygons) into
    triangles (v0, v_i, v_{i+1}). Keeps each polygon's orientation. Warns if k > 3."""
    P = np.asarray(polygons, dtype=np.int64)
    if P.shape[1] == 3:
        return P
    tris = []
    for i in range(1, P.shape[1] - 1):  # loop over polygon corners (k - 2), not elements
        t = P[:, [0, i, i + 1]]
        tris.append(np.where((t >= 0).all(axis=1)[:, None], t, -1))
    T = np.stack(tris, axis=1).reshape(-1, 3)
    T = T[(T >= 0).all(axis=1)]
    warnings.warn(
        f"{source}: {len(P)} polygons with up to {P.shape[1]} corners were fan-triangulated "
        f"into {len(T)} triangles", PolygonMeshWarning, stacklevel=3,
    )
    return T


def _weld_exact(V: np.ndarray, F: np.ndarray):
    uniq, inverse = np.unique(V, axis=0, return_inverse=True)
    return uniq, inverse.ravel()[F]


def _fan(idx: np.ndarray, offsets: np.ndarray, source: str) -> np.ndarray:
    """Faces given as runs ``idx[offsets[p]:offsets[p+1]]`` (each of >= 3 corners) as
    triangles, fanned from each polygon's first corner; warns if any polygon is not a
    triangle. Same triangles, in the same order, as :func:`fan_triangulate`."""
    k = np.diff(offsets)
    if (k == 3).all():
        return idx.reshape(-1, 3)
    T = fan_triangles(idx, offsets)
    warnings.warn(
        f"{source}: {int((k > 3).sum())} polygons with up to {int(k.max())} corners were "
        f"fan-triangulated into {len(T)} triangles (the file has {len(k)} faces)",
        PolygonMeshWarning, stacklevel=3,
    )
    return T


def read_mesh(path) -> tuple[np.ndarray, np.ndarray]:
    """Read ``path`` (.obj, .off, .ply, .stl) and return raw ``(V, F)``, unvalidated as a
    surface: V (nV, 3) float64, F (nF, 3) int64 indices into V. Vertices are never merged
    except for STL, which has no connectivity; polygons are fan-triangulated with a
    :class:`PolygonMeshWarning`.

    Formats: OBJ (``v``, ``f`` with ``i``, ``i/t``, ``i//n``, ``i/t/n`` references, negative
    ones relative), OFF (ASCII, with the C/N/ST header prefixes), PLY (ASCII, binary little
    and big endian; faces ``vertex_indices`` or ``vertex_index``; every value is rounded to
    its declared type, so an ASCII ``float`` coordinate is the float32 nearest to its text),
    STL (ASCII and binary). Not supported: OBJ free-form geometry (its statements are skipped);
    OBJ line continuations, binary OFF and ASCII STL holding several solids (refused).

    Reading is strict: every number must match the decimal grammar
    ``[+-]?(d+[.d*]|.d+)([eE][+-]?d+)?`` (no hex, inf, nan) and be finite, every index must
    be an integer naming an existing vertex, every face must have >= 3 corners, and declared
    counts must match the data exactly. Counts are checked against the file size before
    anything of their size is allocated, and work and memory grow linearly with the bytes.
    A file that breaks any rule raises :class:`refimpl.errors.MeshParseError` (a
    ``MeshError``) with the file, the line (text) or byte offset (binary) and what was
    expected there; a missing or unreadable file raises an ``OSError``. No other exception
    comes from a file's content.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no mesh file at {path}")
    ext = path.suffix.lower()
    readers = {".obj": read_obj, ".off": read_off, ".ply": read_ply}
    if ext not in readers and ext != ".stl":
        raise MeshParseError(path.name, "a mesh file name ending in .obj, .off, .ply or .stl",
                             ext or "no extension")
    data = path.read_bytes()
    if ext == ".stl":
        soup = read_stl(data, path.name)
        V, F = _weld_exact(soup.reshape(-1, 3),
                           np.arange(3 * len(soup), dtype=np.int64).reshape(-1, 3))
        return V, F
    V, idx, offsets = readers[ext](data, path.name)
    return np.ascontiguousarray(V, dtype=np.float64), _fan(np.asarray(idx, np.int64),
                                                           offsets, path.name)

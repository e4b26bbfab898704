"""Reading meshes from files. Readers are libraries' (libigl for OBJ/OFF, meshio for PLY/STL);
this module only normalises what they return: polygons are fan-triangulated (with a warning),
and STL's per-facet vertex soup is welded on exact coordinate equality, since STL stores no
connectivity at all.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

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


def read_mesh(path) -> tuple[np.ndarray, np.ndarray]:
    """Read ``path`` (.obj, .off, .ply, .stl) and return raw ``(V, F)``, unvalidated:
    V (nV, 3) float64, F (nF, 3) int64. Vertices are never merged except for STL."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no mesh file at {path}")
    ext = path.suffix.lower()
    if ext in (".obj", ".off"):
        import igl

        if ext == ".obj":
            V, _, _, F, _, _ = igl.readOBJ(str(path))
        else:
            V, F, _ = igl.readOFF(str(path))
        F = fan_triangulate(F, path.name)
        return np.asarray(V, dtype=np.float64), F
    if ext in (".ply", ".stl"):
        import meshio

        m = meshio.read(str(path))
        blocks = [c.data for c in m.cells if c.type in ("triangle", "quad", "polygon")]
        if not blocks:
            raise ValueError(f"{path.name}: no surface cells (found {[c.type for c in m.cells]})")
        F = np.concatenate([fan_triangulate(b, path.name) for b in blocks])
        V = np.asarray(m.points, dtype=np.float64)[:, :3]
        if ext == ".stl":
            V, F = _weld_exact(V, F)
        return V, F
    raise ValueError(f"unsupported mesh format {ext!r} for {path.name}: use .obj, .off, .ply or .stl")

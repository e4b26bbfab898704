"""Face fields: frames, the complex encoding, the quarter turn and the L2 inner product.

Notes Part I §1 ("Encoding", "Vectors as complex numbers", "Discrete inner product", Eq. 7).

A face field is an ``(nF, 3)`` float64 array of **world** vectors, row ``f`` lying in the plane
of face ``f``. Sparse operators act on the flattened ``(3 nF,)`` layout in which row
``3 f + c`` holds component ``c`` (x, y, z) of face ``f`` -- i.e. ``u.reshape(-1)`` of an
``(nF, 3)`` C-ordered array. Frame coordinates use the ``(2 nF,)`` layout ``2 f + a``
(``a = 0`` along ``e1``, ``a = 1`` along ``e2``) with the face frames of chapter 00:
``e1 = unit(p[F[f,1]] − p[F[f,0]])``, ``e2 = n × e1`` (right-handed about the outward normal).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from ..linalg import diag_csr

__all__ = [
    "FaceFieldError",
    "FieldShapeError",
    "NonFiniteFieldError",
    "NonTangentFieldError",
    "BoundaryConditionError",
    "check_face_field",
    "tangent_projection",
    "to_frame",
    "from_frame",
    "to_complex",
    "from_complex",
    "rotate",
    "frame_basis",
    "face_mass",
    "frame_mass",
    "inner_product",
    "norm",
]


class FaceFieldError(ValueError):
    """Base class: an argument is not a valid face field (or scalar) for this mesh."""


class FieldShapeError(FaceFieldError):
    """The array does not have the shape the operator expects (e.g. not ``(nF, 3)``)."""


class NonFiniteFieldError(FaceFieldError):
    """The field contains NaN or infinite entries."""


class NonTangentFieldError(FaceFieldError):
    """A face vector has a component along its face normal larger than the tolerance.

    ``faces`` holds the offending face indices. Use :func:`tangent_projection` first if the
    field was sampled from a smooth surface field.
    """

    def __init__(self, message: str, faces):
        self.faces = np.asarray(faces, dtype=np.int64)
        super().__init__(message)


class BoundaryConditionError(ValueError):
    """An unknown boundary-condition name was requested."""


def _require_mesh(mesh) -> None:
    # Look the names up on the class (or instance dict) so that probing does not evaluate a
    # TriMesh's cached properties (topology, frames) that the caller may never need.
    for name in ("V", "F", "edges", "face_edges", "face_areas", "face_normals", "face_frames"):
        if not (hasattr(type(mesh), name) or name in getattr(mesh, "__dict__", {})):
            raise TypeError(f"expected a refimpl.TriMesh, got {type(mesh).__name__} (no .{name})")


def check_face_field(mesh, u, *, name: str = "u", tangent_tol: float | None = 1e-9) -> np.ndarray:
    """Validate a face field and return it as a C-contiguous ``(nF, 3)`` float64 array.

    Parameters
    ----------
    mesh : TriMesh
    u : array_like, shape (nF, 3)
        World vectors, one per face.
    tangent_tol : float or None
        Maximal allowed ``|⟨u_f, n_f⟩|`` relative to ``max_f |u_f|`` (dimensionless). ``None``
        skips the tangency test.

    Raises
    ------
    FieldShapeError, NonFiniteFieldError, NonTangentFieldError
    """
    _require_mesh(mesh)
    arr = np.asarray(u)
    nF = int(mesh.F.shape[0])
    if arr.shape != (nF, 3):
        raise FieldShapeError(f"{name} must have shape (nF, 3) = ({nF}, 3), got {arr.shape}")
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise FieldShapeError(f"{name} must be real, got dtype {arr.dtype}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.isfinite(arr).all():
        bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
        raise NonFiniteFieldError(f"{name} has non-finite vectors on {len(bad)} faces, e.g. {bad[:8].tolist()}")
    if tangent_tol is not None:
        scale = np.sqrt((arr * arr).sum(axis=1).max()) if nF else 0.0
        normal = np.abs(np.einsum("fi,fi->f", arr, mesh.face_normals))
        bad = np.flatnonzero(normal > tangent_tol * max(scale, np.finfo(float).tiny))
        if len(bad):
            raise NonTangentFieldError(
                f"{name} is not tangent to the faces: {len(bad)} faces have a normal component "
                f"above {tangent_tol:g} x max|u| (e.g. {bad[:8].tolist()}); "
                "project it with refimpl.face.tangent_projection(mesh, u)", bad)
    return arr


def tangent_projection(mesh, u) -> np.ndarray:
    """Orthogonal projection of per-face world vectors onto the face planes.

    ``u_f − ⟨u_f, n_f⟩ n_f``; shape ``(nF, 3)`` in and out, same units as ``u``.
    """
    arr = check_face_field(mesh, u, tangent_tol=None)
    n = mesh.face_normals
    return arr - np.einsum("fi,fi->f", arr, n)[:, None] * n


def to_frame(mesh, u) -> np.ndarray:
    """Frame coordinates ``(nF, 2)``: ``[⟨u, e1⟩, ⟨u, e2⟩]`` per face (Part I §1, "Encoding")."""
    arr = check_face_field(mesh, u)
    return np.einsum("fac,fc->fa", mesh.face_frames, arr)


def from_frame(mesh, c) -> np.ndarray:
    """World vectors ``(nF, 3)`` from frame coordinates ``(nF, 2)``: ``c0 e1 + c1 e2``."""
    _require_mesh(mesh)
    c = np.asarray(c, dtype=np.float64)
    if c.shape != (mesh.F.shape[0], 2):
        raise FieldShapeError(f"frame coordinates must have shape (nF, 2), got {c.shape}")
    return np.einsum("fa,fac->fc", c, mesh.face_frames)


def to_complex(mesh, u) -> np.ndarray:
    """Complex encoding ``z_f = ⟨u_f, e1⟩ + i⟨u_f, e2⟩``, shape ``(nF,)`` complex128.

    Multiplication by ``exp(iθ)`` rotates by ``θ`` counter-clockwise seen from outside (Part I
    §1, display after "Vectors as complex numbers"); ``i z`` encodes ``J u``.
    """
    c = to_frame(mesh, u)
    return c[:, 0] + 1j * c[:, 1]


def from_complex(mesh, z) -> np.ndarray:
    """World vectors ``(nF, 3)`` from the complex encoding ``z`` of shape ``(nF,)``."""
    z = np.asarray(z)
    if z.shape != (mesh.F.shape[0],):
        raise FieldShapeError(f"z must have shape (nF,), got {z.shape}")
    return from_frame(mesh, np.stack([z.real, z.imag], axis=1).astype(np.float64))


def rotate(mesh, u) -> np.ndarray:
    """The quarter turn ``J u = n × u`` face by face (Part I §2, "Rotated gradient fields").

    Counter-clockwise seen from outside; ``(nF, 3)`` in and out; ``J J u = −u`` for tangent u.
    """
    arr = check_face_field(mesh, u, tangent_tol=None)
    return np.cross(mesh.face_normals, arr)


def _block_rows(n: int, per_row: int) -> np.ndarray:
    return np.arange(0, n * per_row + 1, per_row, dtype=np.int64)


def frame_basis(mesh) -> sps.csr_matrix:
    """Sparse ``(3 nF, 2 nF)`` matrix ``B`` with ``B @ c = (world vectors).ravel()`` for frame
    coordinates ``c`` in the ``2 f + a`` layout. ``Bᵀ B = I``; ``B Bᵀ`` projects onto the face
    planes. Dimensionless."""
    _require_mesh(mesh)
    nF = int(mesh.F.shape[0])
    fr = mesh.face_frames  # (nF, 2, 3): fr[f, a, c]
    data = np.transpose(fr, (0, 2, 1)).reshape(-1)  # row 3f+c: (e1_c, e2_c)
    cols = (2 * np.arange(nF)[:, None, None] + np.arange(2)[None, None, :]).repeat(3, axis=1).reshape(-1)
    return sps.csr_matrix((data, cols, _block_rows(3 * nF, 2)), shape=(3 * nF, 2 * nF))


def face_mass(mesh) -> sps.csr_matrix:
    """The inner product of Eq. 7 as a matrix on the ``(3 nF,)`` layout:
    ``diag(|t_0|, |t_0|, |t_0|, |t_1|, …)``, area units."""
    _require_mesh(mesh)
    return diag_csr(np.repeat(np.asarray(mesh.face_areas, dtype=np.float64), 3))


def frame_mass(mesh) -> sps.csr_matrix:
    """Eq. 7 on frame coordinates (``(2 nF,)`` layout): ``diag(|t|, |t|)`` per face, area units."""
    _require_mesh(mesh)
    return diag_csr(np.repeat(np.asarray(mesh.face_areas, dtype=np.float64), 2))


def inner_product(mesh, u, v) -> float:
    """``⟨⟨u, v⟩⟩ = Σ_t |t| ⟨u_t, v_t⟩`` (Eq. 7). ``u``, ``v``: ``(nF, 3)``; units area × |u||v|."""
    a = check_face_field(mesh, u, name="u", tangent_tol=None)
    b = check_face_field(mesh, v, name="v", tangent_tol=None)
    return float(np.einsum("f,fi,fi->", mesh.face_areas, a, b))


def norm(mesh, u) -> float:
    """``sqrt(⟨⟨u, u⟩⟩)`` (Eq. 7)."""
    return float(np.sqrt(inner_product(mesh, u, u)))

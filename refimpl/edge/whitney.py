"""Whitney interpolation of discrete forms (notes Part II §2, Eq. 16) and the Whitney
Galerkin mass of 1-forms, from the kernels emitted by ``chapters/02_edge_based.py``."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps

from .._generated import whitney as _w
from ..geometry import corner_positions
from .errors import FormShapeError

__all__ = ["whitney", "whitney_texture", "whitney_mass_matrix", "whitney_basis"]


def _form(mesh, c, degree: int) -> np.ndarray:
    n = (mesh.n_vertices, mesh.n_edges, mesh.n_faces)[degree]
    c = np.asarray(c)
    if c.shape != (n,) or not np.issubdtype(c.dtype, np.number) or np.iscomplexobj(c):
        raise FormShapeError(f"a discrete {degree}-form on this mesh is a real ({n},) array, "
                             f"got shape {c.shape} dtype {c.dtype}")
    c = c.astype(np.float64)
    if not np.isfinite(c).all():
        raise FormShapeError(f"the {degree}-form has non-finite entries")
    return c


def _points(mesh, face, barycentric):
    face = np.asarray(face)
    if not np.issubdtype(face.dtype, np.integer):
        raise FormShapeError(f"face indices must be integers, got dtype {face.dtype}")
    B = np.asarray(barycentric, dtype=np.float64)
    if B.shape != face.shape + (3,):
        raise FormShapeError(f"barycentric must have shape {face.shape + (3,)} to match face "
                             f"{face.shape}, got {B.shape}")
    if face.size and (face.min() < 0 or face.max() >= mesh.n_faces):
        raise FormShapeError(f"face index out of range [0, {mesh.n_faces})")
    return face, B


def whitney_basis(mesh, face, barycentric) -> np.ndarray:
    """Whitney 1-form basis fields of the three edges of ``face`` at ``barycentric``.

    Returns (..., 3, 3): ``[..., k, :]`` is the world vector of the basis function of the
    **global** edge ``mesh.face_edges[face, k]`` (canonical orientation, i.e. the local field
    times ``face_edge_signs``), units 1/length. Its line integral is 1 along that edge (from
    ``edges[e, 0]`` to ``edges[e, 1]``) and 0 along every other edge.
    """
    face, B = _points(mesh, face, barycentric)
    W = _w.whitney_basis(B, corner_positions(mesh)[face])
    return W * np.asarray(mesh.face_edge_signs)[face][..., None]


def whitney(mesh, c, face, barycentric, degree: int = 1) -> np.ndarray:
    """Whitney interpolation of a discrete form at points given by (face, barycentric).

    Parameters
    ----------
    c : (nV,), (nE,) or (nF,) float array
        The discrete ``degree``-form: vertex values, edge line integrals (canonical
        orientation, length × field units) or face integrals.
    face : int array, shape (...,)
    barycentric : float array, shape (..., 3)
        Barycentric coordinates, column k for corner ``F[face, k]``.
    degree : {0, 1, 2}

    Returns
    -------
    degree 0: (...,) the P1 interpolant Σ_i c_i α_i;
    degree 1: (..., 3) world vectors in the plane of the face, Eq. 16
        ``u = Σ_edges c_ij (α_i ∇α_j − α_j ∇α_i)`` (∇α_i = p_jk^⊥ / 2|t|); units of c per
        length. Tangential components are continuous across edges, normal ones are not;
    degree 2: (...,) the constant density c_t / |t|.
    """
    if degree not in (0, 1, 2):
        raise ValueError(f"degree must be 0, 1 or 2, got {degree!r}")
    c = _form(mesh, c, degree)
    face, B = _points(mesh, face, barycentric)
    if degree == 0:
        return np.einsum("...k,...k->...", B, c[np.asarray(mesh.F)[face]])
    if degree == 2:
        return c[face] / np.asarray(mesh.face_areas)[face]
    W = whitney_basis(mesh, face, B)
    return np.einsum("...k,...kc->...c", c[np.asarray(mesh.face_edges)[face]], W)


def whitney_texture(mesh, c, face, barycentric, uv) -> np.ndarray:
    """Eq. 16 in the texture domain: the same formula with the corner positions replaced by
    their texture coordinates ``uv`` (nV, 2) (notes Part II §2, the tilde variant). Returns
    (..., 2) texture-space vectors whose line integrals along the texture edges are the
    edge values c (faces may be flipped in texture space).

    Caution (erratum E11): this is the 1-form carried to the texture domain, i.e. ``J⁻ᵀ u``
    for the surface-to-texture Jacobian J, **not** the push-forward ``J u`` of the tangent
    vector. The two agree only where J is a rotation (isometric texture maps); for a
    conformal map with scale s they differ by s², in general also in direction.
    """
    c = _form(mesh, c, 1)
    face, B = _points(mesh, face, barycentric)
    uv = np.asarray(uv, dtype=np.float64)
    if uv.shape != (mesh.n_vertices, 2):
        raise FormShapeError(f"uv must have shape ({mesh.n_vertices}, 2), got {uv.shape}")
    P = np.concatenate([uv, np.zeros((len(uv), 1))], axis=1)[np.asarray(mesh.F)[face]]
    W = _w.whitney_basis(B, P) * np.asarray(mesh.face_edge_signs)[face][..., None]
    return np.einsum("...k,...kc->...c", c[np.asarray(mesh.face_edges)[face]], W)[..., :2]


def whitney_mass_matrix(mesh) -> sps.csr_matrix:
    """Galerkin mass of the Whitney 1-forms, ``(⋆1^W)_ab = ∫_M W_a · W_b dA``, (nE, nE) CSR,
    dimensionless, symmetric positive definite (kernel ``whitney_mass``, signs applied so
    that rows and columns refer to canonically oriented edges). ``cᵀ ⋆1^W c`` is the exact
    L2 norm² of the Whitney interpolant of c. On an intrinsic mesh (no V) the per-face
    isometric layouts stand in for the corners: the element mass is invariant under rigid
    motions of each face."""
    P = corner_positions(mesh, layouts=True)
    local = _w.whitney_mass(np.asarray(P))
    s = np.asarray(mesh.face_edge_signs)
    local = local * s[:, :, None] * s[:, None, :]
    fe = np.asarray(mesh.face_edges)
    rows = np.repeat(fe, 3, axis=1).ravel()
    cols = np.tile(fe, (1, 3)).ravel()
    nE = mesh.n_edges
    A = sps.coo_matrix((local.ravel(), (rows, cols)), shape=(nE, nE)).tocsr()
    A.sum_duplicates()
    A.sort_indices()
    return A

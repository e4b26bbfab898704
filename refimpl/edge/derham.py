"""The de Rham map: sample ambient functions, vector fields and densities as discrete
0-, 1- and 2-forms by evaluation / integration (notes Part II §1.2 and §2)."""

from __future__ import annotations

import numpy as np

from .errors import FormShapeError

__all__ = ["de_rham", "TRIANGLE_RULES"]

# Symmetric triangle rules: (barycentric points (q, 3), weights summing to 1), by degree.
_A, _B = 0.445948490915965, 0.091576213509771
TRIANGLE_RULES = {
    1: (np.array([[1 / 3, 1 / 3, 1 / 3]]), np.array([1.0])),
    2: (np.array([[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]]),
        np.full(3, 1 / 3)),
    # Dunavant (1985) degree-4, 6 points
    4: (np.array([[1 - 2 * _A, _A, _A], [_A, 1 - 2 * _A, _A], [_A, _A, 1 - 2 * _A],
                  [1 - 2 * _B, _B, _B], [_B, 1 - 2 * _B, _B], [_B, _B, 1 - 2 * _B]]),
        np.array([0.223381589678011] * 3 + [0.109951743655322] * 3)),
}


def _call(field, X: np.ndarray, shape: tuple, what: str) -> np.ndarray:
    if not callable(field):
        raise TypeError(f"field must be a callable of (n, 3) points, got {type(field).__name__}")
    out = np.asarray(field(X), dtype=np.float64)
    if out.shape != (len(X),) + shape:
        raise FormShapeError(f"{what}: field returned shape {out.shape} for {len(X)} points, "
                             f"expected {(len(X),) + shape}")
    if not np.isfinite(out).all():
        raise FormShapeError(f"{what}: field returned non-finite values")
    return out


def de_rham(mesh, field, degree: int = 1, points: int = 1) -> np.ndarray:
    """Discretize an ambient quantity as a discrete ``degree``-form (the de Rham map).

    Parameters
    ----------
    field : callable
        ``field(X)`` for X (n, 3) world points returns (n,) scalars (degree 0 and 2: a function
        and a density) or (n, 3) ambient vectors (degree 1; only the component along each
        edge matters, so normal components are ignored).
    degree : {0, 1, 2}
    points : int
        Quadrature. Degree 1: number of Gauss–Legendre points per edge (1 = the midpoint rule
        of the notes; n points integrate polynomial fields of degree 2n − 1 exactly).
        Degree 2: polynomial degree of the triangle rule, one of 1 (centroid), 2 (3 points),
        4 (6 points, Dunavant). Ignored for degree 0 (point values).

    Returns
    -------
    degree 0: (nV,) ``f(p_i)``;
    degree 1: (nE,) ``c_e = ∫_e u · dx`` along the straight edge from ``edges[e, 0]`` to
        ``edges[e, 1]`` (units: field × length);
    degree 2: (nF,) ``∫_t ρ dA`` over the flat face (units: density × area).
    """
    V = np.asarray(mesh.V)
    if degree == 0:
        return _call(field, V, (), "de_rham degree 0")
    if degree == 1:
        if not (isinstance(points, (int, np.integer)) and points >= 1):
            raise ValueError(f"points must be a positive int, got {points!r}")
        x, w = np.polynomial.legendre.leggauss(int(points))
        x, w = 0.5 * (x + 1.0), 0.5 * w  # on [0, 1]
        E = np.asarray(mesh.edges)
        p, d = V[E[:, 0]], V[E[:, 1]] - V[E[:, 0]]
        X = (p[None] + x[:, None, None] * d[None]).reshape(-1, 3)
        U = _call(field, X, (3,), "de_rham degree 1").reshape(len(x), len(E), 3)
        return np.einsum("q,qei,ei->e", w, U, d)
    if degree == 2:
        if points not in TRIANGLE_RULES:
            raise ValueError(f"triangle rule degree must be one of {sorted(TRIANGLE_RULES)}, "
                             f"got {points!r}")
        B, w = TRIANGLE_RULES[points]
        P = V[np.asarray(mesh.F)]
        X = np.einsum("qk,fkc->qfc", B, P).reshape(-1, 3)
        rho = _call(field, X, (), "de_rham degree 2").reshape(len(w), len(P))
        return np.asarray(mesh.face_areas) * (w @ rho)
    raise ValueError(f"degree must be 0, 1 or 2, got {degree!r}")

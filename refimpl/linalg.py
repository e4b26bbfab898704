"""Sparse symmetric (Hermitian) positive definite factorizations: the one home for them.

Every decomposition and design in refimpl ends in solves with a sparse SPD matrix (a cotan or
Crouzeix–Raviart Laplacian, the 1-form Hodge Laplacian of Eq. 17, a shifted Bochner Laplacian
of Eq. 26). This module factors such a matrix once and hands back a reusable solver.

Backends
--------
``"cholmod"``
    Supernodal sparse Cholesky ``P A Pᵀ = L Lᴴ`` from SuiteSparse CHOLMOD (Chen, Davis, Hager,
    Rajamanickam 2008, ACM TOMS 35(3)), through scikit-sparse, with CHOLMOD's own fill-reducing
    ordering (AMD/METIS, whichever gives less fill). Real symmetric and complex Hermitian
    matrices. Factors are freed by reference count only (see :class:`_CholmodSolve`: the
    binding corrupts memory when the garbage collector frees one). It is optional: installing it
    needs the Debian package ``libsuitesparse-dev`` and
    ``pip install 'scikit-sparse>=0.4.16,<0.5'`` (the ``fast`` extra; ``./dev`` does both).
``"splu"``
    SuperLU from SciPy (always available), used as an SPD solver: minimum-degree ordering on
    ``Aᵀ + A`` in symmetric mode with diagonal pivots, so the fill-reducing order survives
    (partial pivoting destroys it: 300× slower on a 30k-edge Hodge Laplacian). About 5–20×
    slower than CHOLMOD on surface Laplacians with 10⁵–10⁶ unknowns and it needs more memory,
    since it stores both triangular factors.
``"auto"`` (default)
    CHOLMOD when it imports, else SuperLU. ``REFIMPL_SOLVER=splu`` (or ``cholmod``) in the
    environment overrides ``"auto"``, so a whole run can be pinned to one backend.

Both backends solve to backward-stable accuracy; the tests check that they agree to 1e-10
relative on the same systems.
"""

from __future__ import annotations

import functools
import itertools
import os
import weakref
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as sla

__all__ = ["SPDFactor", "spd_factor", "spd_solve", "has_cholmod", "default_backend",
           "shift_invert_operator", "NotPositiveDefiniteError", "NotHermitianError"]

BACKENDS = ("auto", "cholmod", "splu")


class NotPositiveDefiniteError(np.linalg.LinAlgError):
    """The matrix handed to :func:`spd_factor` is not (numerically) positive definite.

    ``column`` is the index (in the caller's numbering) where the factorization broke down,
    when the backend reports it; ``None`` otherwise."""

    def __init__(self, message: str, column: int | None = None):
        super().__init__(message)
        self.column = column


class NotHermitianError(ValueError):
    """The matrix handed to :func:`spd_factor` is not symmetric (Hermitian) to rounding.

    ``entry`` is the (row, column) of the largest ``|A − Aᴴ|`` and ``asymmetry`` that value
    relative to ``max |A|``. Refused because CHOLMOD reads one triangle and SuperLU the whole
    matrix: a non-symmetric input would give backend-dependent answers."""

    def __init__(self, message: str, entry: tuple[int, int], asymmetry: float):
        super().__init__(message)
        self.entry = entry
        self.asymmetry = asymmetry


#: Relative asymmetry ``max|A − Aᴴ| / max|A|`` above which :func:`spd_factor` refuses a matrix.
#: Assembled operators (``Dᵀ S D`` products, ``A − σM``) are symmetric to a few ulps.
HERMITIAN_RTOL = 1e-10


def _check_hermitian(A: sps.csc_matrix) -> None:
    D = (A - A.conj().T).tocoo()
    if D.nnz == 0:
        return
    k = int(np.argmax(np.abs(D.data)))
    scale = float(np.abs(A.data).max()) if A.nnz else 0.0
    rel = float(np.abs(D.data[k])) / scale if scale > 0 else np.inf
    if rel > HERMITIAN_RTOL:
        i, j = int(D.row[k]), int(D.col[k])
        raise NotHermitianError(
            f"matrix is not symmetric/Hermitian: |A[{i},{j}] - conj(A[{j},{i}])| = "
            f"{rel:.3g} x max|A| (allowed {HERMITIAN_RTOL:g})", (i, j), rel)


@functools.lru_cache(maxsize=1)
def has_cholmod() -> bool:
    """True when scikit-sparse's CHOLMOD binding imports (tried once per process: a failed
    import is not cached by Python and would search the path again on every factorization)."""
    try:
        import sksparse.cholmod  # noqa: F401
    except Exception:  # ImportError, or a broken shared library (OSError)
        return False
    return True


def default_backend() -> str:
    """The backend ``"auto"`` resolves to now: ``REFIMPL_SOLVER`` if set, else CHOLMOD when it
    imports, else SuperLU."""
    env = os.environ.get("REFIMPL_SOLVER", "").strip().lower()
    if env:
        if env not in ("cholmod", "splu"):
            raise ValueError(f"REFIMPL_SOLVER={env!r}: expected 'cholmod' or 'splu'")
        return env
    return "cholmod" if has_cholmod() else "splu"


@dataclass
class SPDFactor:
    """A factored SPD / HPD matrix ``A`` (n × n). Call it (or :meth:`solve`) on ``b`` of shape
    (n,) or (n, k) to get ``A⁻¹ b`` with the same shape; ``dtype`` is complex when ``A`` or
    ``b`` is. ``backend`` names what factored it; ``seconds`` is the wall time it took."""

    n: int
    dtype: np.dtype
    backend: str
    seconds: float
    _solve: Callable[[np.ndarray], np.ndarray] = field(repr=False)

    def solve(self, b: np.ndarray) -> np.ndarray:
        b = np.asarray(b)
        if b.shape[0] != self.n:
            raise ValueError(f"right-hand side has {b.shape[0]} rows, the matrix has {self.n}")
        if np.iscomplexobj(b) and not np.issubdtype(self.dtype, np.complexfloating):
            return self._solve(np.ascontiguousarray(b.real)) + 1j * self._solve(
                np.ascontiguousarray(b.imag))
        return self._solve(np.ascontiguousarray(b, dtype=np.result_type(b, self.dtype)))

    __call__ = solve


#: Every live scikit-sparse ``Factor``, by key; see :class:`_CholmodSolve` for why.
_CHOLMOD_FACTORS: dict[int, object] = {}
_cholmod_keys = itertools.count()


class _CholmodSolve:
    """``b ↦ A⁻¹ b`` with a CHOLMOD factor that is only ever freed by reference count.

    scikit-sparse's ``Factor.__dealloc__`` passes ``self._common`` to ``cholmod_free_factor``.
    When the cyclic garbage collector frees a Factor (a Factor reachable only from a reference
    cycle, e.g. an ARPACK run's operator closure), it first calls the type's ``tp_clear``,
    which sets ``_common`` to ``None``; ``__dealloc__`` then hands CHOLMOD a pointer into the
    interpreter's static ``None`` object, and CHOLMOD writes into static interpreter memory.
    Found under gdb on Debian 12's python3 (3.11.2), scikit-sparse 0.4.16 (issue 13): a hardware
    watchpoint caught ``cholmod_free_factor``, called from ``Factor.__dealloc__`` inside
    ``PyGC_Collect``, writing the ``wstr`` field of the static string ``'sys_version'``, which
    ``Py_FinalizeEx`` later passed to ``free`` (exit 139).

    So the Factor lives in the module-level registry ``_CHOLMOD_FACTORS``, never in an object
    that may become cyclic garbage: this handle holds only its key, and a ``weakref.finalize``
    on the handle drops the registry entry, so the Factor's reference count reaches zero while
    its ``_common`` is intact. The registry dict is reachable from this module for as long as
    a handle can be, so the collector never sees a Factor as garbage."""

    __slots__ = ("_key", "__weakref__")

    def __init__(self, factor):
        self._key = next(_cholmod_keys)
        _CHOLMOD_FACTORS[self._key] = factor
        weakref.finalize(self, _CHOLMOD_FACTORS.pop, self._key, None)

    def __call__(self, b: np.ndarray) -> np.ndarray:
        return _CHOLMOD_FACTORS[self._key](b)


def _cholmod(A: sps.csc_matrix) -> _CholmodSolve:
    from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky

    try:
        f = cholesky(A, mode="supernodal")  # LLᴴ: a non-positive pivot raises
    except CholmodNotPositiveDefiniteError as e:
        raise NotPositiveDefiniteError(f"CHOLMOD: matrix is not positive definite ({e})") from e
    return _CholmodSolve(f)


def spd_factor(A: sps.spmatrix, *, backend: str = "auto") -> SPDFactor:
    """Factor a sparse symmetric (real) or Hermitian (complex) positive definite matrix.

    Parameters
    ----------
    A : (n, n) sparse, real symmetric or complex Hermitian, positive definite. Pass the full
        matrix. Symmetry is checked (relative asymmetry ≤ ``HERMITIAN_RTOL``): CHOLMOD reads
        the lower triangle only and SuperLU the whole matrix, so a non-symmetric ``A`` would
        give backend-dependent answers (measured on a 3 × 3 upper-bidiagonal example: CHOLMOD
        solved ``tril(A) + tril(A, -1)ᵀ``).
    backend : ``"auto"`` | ``"cholmod"`` | ``"splu"`` (see the module docstring).

    Returns
    -------
    :class:`SPDFactor`, a reusable solver.

    Raises
    ------
    ValueError for a non-square matrix or unknown backend; :class:`NotHermitianError` (a
    ValueError) for a non-symmetric one; ImportError when ``"cholmod"`` is asked for and
    scikit-sparse is missing; :class:`NotPositiveDefiniteError` when CHOLMOD finds a
    non-positive pivot, or when SuperLU meets an exactly zero pivot (SuperLU, an LU, does not
    detect indefiniteness otherwise).
    """
    import time

    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; expected one of {BACKENDS}")
    if A.shape[0] != A.shape[1]:
        raise ValueError(f"matrix must be square, got shape {A.shape}")
    chosen = default_backend() if backend == "auto" else backend
    A = sps.csc_matrix(A)
    A.sum_duplicates()
    dtype = np.complex128 if np.iscomplexobj(A.data) else np.float64
    A = A.astype(dtype)
    _check_hermitian(A)
    n = A.shape[0]
    t0 = time.perf_counter()
    if n == 0:
        return SPDFactor(0, np.dtype(dtype), chosen, 0.0, lambda b: np.zeros_like(b))
    if chosen == "cholmod":
        if not has_cholmod():
            raise ImportError("backend='cholmod' needs scikit-sparse (pip install "
                              "'scikit-sparse>=0.4.16,<0.5'; Debian: libsuitesparse-dev)")
        solve = _cholmod(A)  # solves A x = b, vectors or matrices
    else:
        try:
            lu = sla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                          options={"SymmetricMode": True})
        except RuntimeError as e:  # SuperLU: "Factor is exactly singular"
            raise NotPositiveDefiniteError(f"SuperLU: matrix is singular ({e})") from e
        solve = lu.solve
    return SPDFactor(n, np.dtype(dtype), chosen, time.perf_counter() - t0, solve)


def spd_solve(A: sps.spmatrix, b: np.ndarray, *, backend: str = "auto") -> np.ndarray:
    """``A⁻¹ b`` for a sparse SPD/HPD ``A`` in one call (factor, solve, drop the factor)."""
    return spd_factor(A, backend=backend).solve(b)


def shift_invert_operator(A: sps.spmatrix, M: sps.spmatrix, sigma: float, *,
                          backend: str = "auto") -> tuple[sla.LinearOperator, SPDFactor]:
    """``(A − σ M)⁻¹`` as a LinearOperator for ``eigsh(A, M=M, sigma=σ, OPinv=...)``.

    For PSD ``A`` and SPD ``M``, any ``σ < 0`` makes ``A − σ M`` positive definite, so one
    Cholesky factorization serves the whole Lanczos run (shift-invert mode). Returns the
    operator and the factor (whose ``seconds`` report the factorization time)."""
    if sigma >= 0:
        raise ValueError(f"sigma must be negative so that A - sigma*M is definite, got {sigma}")
    f = spd_factor(sps.csc_matrix(A) - sigma * sps.csc_matrix(M), backend=backend)
    op = sla.LinearOperator(A.shape, matvec=f.solve, matmat=f.solve, dtype=f.dtype)
    return op, f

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
    (partial pivoting would destroy it). Slower than CHOLMOD on large surface Laplacians
    (``benchmarks/`` measures by how much), and it needs more memory, since it stores both
    triangular factors.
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
           "shift_invert_operator", "smallest_eigenpairs", "pinned_factor", "pinned_solve",
           "PinnedFactor", "principal_submatrix", "diag_csr", "sparse_lu", "count_eigenvalues_below",
           "NotPositiveDefiniteError", "NotHermitianError"]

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


def diag_csr(values, dtype=None) -> sps.csr_matrix:
    """(n, n) CSR matrix with diagonal ``values`` (their dtype, or ``dtype``): one entry per
    row, sorted indices, int32 indices while they fit."""
    values = np.asarray(values, dtype=dtype)
    n = len(values)
    it = np.int32 if n < 2**31 - 1 else np.int64
    return sps.csr_matrix((values, np.arange(n, dtype=it), np.arange(n + 1, dtype=it)),
                          shape=(n, n))


def smallest_eigenpairs(A: sps.spmatrix, M: sps.spmatrix, sigma: float, n_ritz: int, *,
                        v0=None, tol: float = 0.0, ncv: int | None = None,
                        vectors: bool = True, opinv="spd", info: dict | None = None):
    """The ``n_ritz`` eigenpairs of the pencil ``A x = λ M x`` nearest ``σ``, ascending, by
    shift-invert Lanczos (ARPACK ``eigsh`` in mode ``which="LM"`` about ``σ``).

    Parameters
    ----------
    A, M : (n, n) sparse Hermitian; for the default ``opinv="spd"``, ``A`` positive
        semi-definite, ``M`` positive definite and ``σ < 0``, so that ``A − σM`` is factored
        once by :func:`shift_invert_operator` (sparse Cholesky) and every Lanczos step is a pair
        of triangular solves. ``M`` None (with a caller's ``opinv``): the standard problem.
    sigma : the shift (units of λ).
    n_ritz : how many Ritz pairs ARPACK computes (callers keep spares above the ones they need,
        so that a cluster is not cut).
    v0 : start vector (n,) or None (ARPACK's random one); ``tol``, ``ncv`` as in ``eigsh``.
    vectors : False returns the eigenvalues only.
    opinv : ``"spd"`` (above), a LinearOperator for ``(A − σM)⁻¹`` built by the caller (reused
        over several runs), or None: SciPy factors ``A − σM`` itself by a general sparse LU
        (for pencils that need not be definite, e.g. a check that ``A`` is PSD at all).
    info : dict or None; with ``opinv="spd"`` it receives ``factor_s``, ``lanczos_s``,
        ``solves`` (triangular-solve pairs) and ``backend``.

    Returns
    -------
    ``(λ (n_ritz,), X (n, n_ritz))`` sorted by ascending ``λ`` (X M-orthogonal, not
    normalized), or ``λ`` alone with ``vectors=False``.
    """
    import time

    fac = None
    if isinstance(opinv, str):
        if opinv != "spd":
            raise ValueError(f"opinv must be 'spd', a LinearOperator or None, got {opinv!r}")
        op, fac = shift_invert_operator(A, M, sigma)
        count = [0]

        def solve(b):
            count[0] += 1 if b.ndim == 1 else b.shape[1]
            return fac.solve(b)

        opinv = sla.LinearOperator(A.shape, matvec=solve, matmat=solve, dtype=op.dtype)
    kw = {} if ncv is None else {"ncv": ncv}
    t0 = time.perf_counter()
    out = sla.eigsh(A.tocsc(), k=n_ritz, M=None if M is None else M.tocsc(), sigma=sigma,
                    which="LM", v0=v0, tol=tol, OPinv=opinv, return_eigenvectors=vectors, **kw)
    if info is not None and fac is not None:
        info.update(factor_s=fac.seconds, lanczos_s=time.perf_counter() - t0, solves=count[0],
                    backend=fac.backend)
    if not vectors:
        return np.sort(out)
    w, X = out
    order = np.argsort(w, kind="stable")  # ARPACK's order is ascending already: keep ties
    return w[order], X[:, order]


def principal_submatrix(A: sps.spmatrix, keep: np.ndarray) -> sps.csc_matrix:
    """``A[keep][:, keep]`` for a **symmetric** ``A``, as CSC, by one vectorized mask over the
    stored entries.

    ``A`` (n × n) sparse symmetric; ``keep`` (k,) sorted distinct indices into ``range(n)``.
    The result is the principal k × k submatrix, rows and columns in the order of ``keep``
    (same values, no arithmetic). The kept entries of the CSR arrays stay in row order and,
    since the renumbering is monotone, in column order within each row, so the reduced CSR
    arrays are built directly (no sort); read as CSC they are the transpose, which equals the
    submatrix by symmetry. O(nnz), with no intermediate (k × n) matrix as SciPy's two
    successive fancy indexings build."""
    A = sps.csr_matrix(A)
    if not A.has_sorted_indices:
        A = A.sorted_indices()
    n, k = A.shape[0], len(keep)
    itype = np.int32 if A.nnz < 2**31 - 1 else np.int64
    new = np.full(n, -1, dtype=itype)
    new[keep] = np.arange(k, dtype=itype)
    rows = np.repeat(new, np.diff(A.indptr))
    cols = new[A.indices]
    ok = (rows >= 0) & (cols >= 0)
    indptr = np.zeros(k + 1, dtype=itype)
    np.cumsum(np.bincount(rows[ok], minlength=k), out=indptr[1:])
    return sps.csc_matrix((A.data[ok], cols[ok], indptr), shape=(k, k))


@dataclass
class PinnedFactor:
    """A factored principal submatrix ``A[free][:, free]`` of a symmetric PSD ``A`` (n × n)
    whose remaining unknowns are fixed to 0. :meth:`solve` maps ``b`` (n,) or (n, k) to ``x``
    of the same shape with ``A[free] x = b[free]`` and ``x = 0`` off ``free``. ``factor`` is
    the :class:`SPDFactor` (None when nothing is free); ``extract_seconds`` and
    ``factor_seconds`` are the wall times of the submatrix extraction and the factorization."""

    n: int
    free: np.ndarray
    factor: SPDFactor | None
    extract_seconds: float
    factor_seconds: float

    def solve(self, b: np.ndarray) -> np.ndarray:
        x = np.zeros(np.shape(b))
        if self.factor is not None:
            x[self.free] = self.factor.solve(b[self.free])
        return x

    __call__ = solve


def pinned_factor(A: sps.spmatrix, fixed: np.ndarray) -> PinnedFactor:
    """Factor a symmetric positive semi-definite ``A`` with the unknowns flagged in ``fixed``
    ((n,) bool) set to 0, so that the rest is definite: one unknown per kernel direction
    (e.g. per connected component for a Laplacian) is enough. Raises
    :class:`NotPositiveDefiniteError` when the reduced matrix is still singular."""
    import time

    free = np.flatnonzero(~np.asarray(fixed, dtype=bool))
    t0 = time.perf_counter()
    sub = principal_submatrix(A, free)
    t1 = time.perf_counter()
    fac = spd_factor(sub) if len(free) else None
    return PinnedFactor(A.shape[0], free, fac, t1 - t0, time.perf_counter() - t1)


def pinned_solve(A: sps.spmatrix, b: np.ndarray, pins: np.ndarray, *,
                 timings: dict | None = None, key: str = "") -> np.ndarray:
    """Solve the symmetric positive semi-definite ``A x = b`` whose kernel is removed by fixing
    the unknowns ``pins`` to 0 (:func:`pinned_factor`). ``b`` (n,) or (n, k) must be
    compatible (orthogonal to the kernel); it is not re-checked. Returns ``x`` with ``b``'s
    shape, 0 at the pins. With a dict ``timings``, the factorization and solve wall seconds go
    to ``"factor_<key>"`` and ``"solve_<key>"``."""
    import time

    fixed = np.zeros(A.shape[0], bool)
    fixed[np.asarray(pins, dtype=np.int64)] = True
    pf = pinned_factor(A, fixed)
    t1 = time.perf_counter()
    x = pf.solve(b)
    if timings is not None and pf.factor is not None:
        timings["factor_" + key] = pf.factor_seconds
        timings["solve_" + key] = time.perf_counter() - t1
    return x


def sparse_lu(A: sps.spmatrix):
    """Sparse LU (SuperLU, COLAMD with partial pivoting) of a nonsingular, not necessarily
    symmetric matrix: tree incidences (permuted triangular, so an LU costs no fill) and
    saddle-point systems with a zero block. SPD systems go through :func:`spd_factor`.
    Returns SciPy's ``SuperLU`` object (``.solve(b)``)."""
    return sla.splu(sps.csc_matrix(A), permc_spec="COLAMD")


def count_eigenvalues_below(A: sps.spmatrix, M: sps.spmatrix, tau: float) -> int:
    """How many eigenvalues of the Hermitian pencil ``A x = λ M x`` (``M`` HPD) lie below
    ``tau``, by Sylvester's law of inertia: the negative pivots of an ``LDLᵀ`` of the real
    symmetric form ``[[Re, −Im], [Im, Re]]`` of ``A − τM`` (every eigenvalue of the complex
    pencil appears twice there). ``A − τM`` is indefinite, so this is SuperLU in symmetric
    mode with diagonal pivots (read as ``LDLᵀ``), not a Cholesky factorization. Raises
    ``RuntimeError`` if SuperLU had to pivot off the diagonal (then no inertia is available)."""
    S = (A - tau * M).tocsr()
    R = sps.bmat([[S.real, -S.imag], [S.imag, S.real]], format="csc")
    lu = sla.splu(R, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                  options={"SymmetricMode": True})
    if not np.array_equal(lu.perm_r, lu.perm_c):
        raise RuntimeError("SuperLU pivoted off the diagonal: no inertia available")
    neg = int((lu.U.diagonal() < 0).sum())
    return neg // 2

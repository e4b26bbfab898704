"""refimpl.linalg: both SPD backends solve the same systems; indefiniteness is reported."""

import numpy as np
import pytest
import scipy.sparse as sps

import refimpl
from refimpl import families
from refimpl.linalg import (NotPositiveDefiniteError, default_backend, has_cholmod,
                            shift_invert_operator, spd_factor, spd_solve)

BACKENDS = ["splu"] + (["cholmod"] if has_cholmod() else [])


def _laplacian_system():
    m = families.icosphere(3)
    L = refimpl.cotan_laplacian(m)
    M = refimpl.mass_matrix(m, "galerkin")
    return (L + M).tocsr(), M


@pytest.mark.parametrize("backend", BACKENDS)
def test_real_spd_residual(backend):
    A, _ = _laplacian_system()
    rng = np.random.default_rng(0)
    b = rng.standard_normal((A.shape[0], 3))
    f = spd_factor(A, backend=backend)
    assert f.backend == backend
    x = f(b)
    assert x.shape == b.shape
    # backward error relative to ||A|| ||x||
    res = np.abs(A @ x - b).max() / (abs(A).max() * np.abs(x).max())
    assert res < 1e-13
    # a complex right-hand side with a real matrix: solved part by part
    z = f(b[:, 0] + 1j * b[:, 1])
    assert np.allclose(z, x[:, 0] + 1j * x[:, 1], rtol=0, atol=1e-12 * np.abs(x).max())


@pytest.mark.parametrize("backend", BACKENDS)
def test_complex_hermitian(backend):
    rng = np.random.default_rng(1)
    n = 300
    B = sps.random(n, n, density=0.01, random_state=2) + 1j * sps.random(
        n, n, density=0.01, random_state=3)
    A = (B @ B.conj().T + sps.identity(n)).tocsr()
    b = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    x = spd_solve(A, b, backend=backend)
    assert np.iscomplexobj(x)
    assert np.abs(A @ x - b).max() < 1e-12 * np.abs(b).max() * 10


@pytest.mark.skipif(len(BACKENDS) < 2, reason="CHOLMOD (scikit-sparse) not installed")
def test_backends_agree():
    A, _ = _laplacian_system()
    b = np.random.default_rng(4).standard_normal(A.shape[0])
    x1, x2 = spd_solve(A, b, backend="splu"), spd_solve(A, b, backend="cholmod")
    assert np.abs(x1 - x2).max() <= 1e-10 * np.abs(x1).max()


@pytest.mark.skipif(not has_cholmod(), reason="CHOLMOD (scikit-sparse) not installed")
def test_indefinite_is_reported():
    A = sps.diags([1.0, 2.0, -1.0, 3.0]).tocsc()
    with pytest.raises(NotPositiveDefiniteError):
        spd_factor(A, backend="cholmod")


def test_bad_arguments():
    with pytest.raises(ValueError, match="square"):
        spd_factor(sps.csr_matrix(np.ones((2, 3))))
    with pytest.raises(ValueError, match="backend"):
        spd_factor(sps.identity(3), backend="umfpack")
    f = spd_factor(sps.identity(3).tocsr())
    with pytest.raises(ValueError, match="rows"):
        f(np.ones(4))
    with pytest.raises(ValueError, match="negative"):
        shift_invert_operator(sps.identity(3), sps.identity(3), 0.5)


def test_env_override(monkeypatch):
    monkeypatch.setenv("REFIMPL_SOLVER", "splu")
    assert default_backend() == "splu"
    assert spd_factor(sps.identity(3).tocsr()).backend == "splu"
    monkeypatch.setenv("REFIMPL_SOLVER", "pardiso")
    with pytest.raises(ValueError, match="REFIMPL_SOLVER"):
        default_backend()


def test_shift_invert_sphere_spectrum():
    """Shift-invert Lanczos with one factorization: the first nonzero cotan eigenvalues of
    the level-3 icosphere are within 2% of l(l+1) = 2 (multiplicity 3) and 6 (multiplicity 5)."""
    import scipy.sparse.linalg as sla

    m = families.icosphere(3)
    L = refimpl.cotan_laplacian(m)
    M = refimpl.mass_matrix(m, "galerkin")
    op, f = shift_invert_operator(L, M, -0.5)
    v0 = np.random.default_rng(5).standard_normal(L.shape[0])  # not an eigenvector
    w = np.sort(sla.eigsh(L, k=9, M=M, sigma=-0.5, OPinv=op, v0=v0, which="LM")[0])
    assert abs(w[0]) < 1e-8
    assert np.allclose(w[1:4], 2.0, rtol=0.02) and np.allclose(w[4:9], 6.0, rtol=0.02)


@pytest.mark.parametrize("backend", BACKENDS)
def test_non_hermitian_is_refused_with_location(backend):
    from refimpl.linalg import NotHermitianError

    A = sps.csr_matrix(np.array([[4.0, 1.0, 0.0], [0.0, 4.0, 1.0], [0.0, 0.0, 4.0]]))
    with pytest.raises(NotHermitianError) as info:
        spd_factor(A, backend=backend)
    assert set(info.value.entry) in ({0, 1}, {1, 2}) and info.value.asymmetry == 0.25
    # complex: symmetric but not Hermitian is refused too
    B = sps.csr_matrix(np.array([[2.0, 1j], [1j, 2.0]]))
    with pytest.raises(NotHermitianError):
        spd_factor(B, backend=backend)
    # rounding-level asymmetry (assembled products) is accepted
    C = sps.csr_matrix(np.array([[2.0, 1.0 + 1e-15], [1.0, 2.0]]))
    assert np.allclose(C @ spd_solve(C, np.ones(2), backend=backend), 1.0)


def test_exactly_singular_superlu_is_not_positive_definite():
    A = sps.csr_matrix(np.array([[1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(NotPositiveDefiniteError):
        spd_factor(A, backend="splu")


@pytest.mark.skipif(not has_cholmod(), reason="CHOLMOD (scikit-sparse) not installed")
def test_cholmod_factor_never_becomes_cyclic_garbage():
    """A CHOLMOD factor held (through its SPDFactor) only by a reference cycle is freed by
    reference count when the cycle is collected, never by the collector itself: the collector's
    tp_clear of a scikit-sparse Factor made its __dealloc__ write through None (issue 13)."""
    import gc

    import refimpl.linalg as L

    A, _ = _laplacian_system()
    before = len(L._CHOLMOD_FACTORS)
    f = spd_factor(A, backend="cholmod")
    assert len(L._CHOLMOD_FACTORS) == before + 1
    # the handle the solver holds references no Factor: only the module registry does
    from sksparse.cholmod import Factor
    assert not any(isinstance(r, Factor) for r in gc.get_referents(f._solve))
    cycle = [f]
    cycle.append(cycle)
    del f, cycle
    gc.collect()
    assert len(L._CHOLMOD_FACTORS) == before


@pytest.mark.skipif(not has_cholmod(), reason="CHOLMOD (scikit-sparse) not installed")
def test_complex_eigensolve_child_exits_cleanly():
    """The minimal case of issue 13: a complex shift-invert Lanczos run on CHOLMOD, in a child
    of this interpreter, exits 0 (on Debian 12's python3 it died with SIGSEGV at shutdown)."""
    import subprocess
    import sys

    code = ("from refimpl import face, families\n"
            "r = face.smoothest_field(families.icosphere(3), 1, weights='uniform')\n"
            "from refimpl.linalg import default_backend\n"
            "assert default_backend() == 'cholmod'\n")
    for _ in range(3):  # the corruption surfaced in most, not all, runs
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])

"""Parity with potpourri3d (geometry-central's vertex connection Laplacian, a different
discretization with lumped areas): both converge to the sphere spectrum l(l+1) − 1 (n = 1).
Needs the optional package potpourri3d (test extra)."""

import numpy as np
import pytest
import scipy.sparse as sps
import scipy.sparse.linalg as sla

from refimpl import families, vertex

pp3d = pytest.importorskip("potpourri3d")


def _spectrum(L, M, k):
    v0 = np.ones(L.shape[0], complex)
    return np.sort(sla.eigsh(sps.csc_matrix(L), k=k, M=sps.csc_matrix(M), sigma=-1.0, v0=v0,
                             return_eigenvectors=False).real)


def test_both_discretizations_converge_to_the_same_spectrum():
    h, ours, theirs = [], [], []
    for L in (1, 2, 3, 4):
        m = families.icosphere(L)
        V, F = np.array(m.V), np.array(m.F)
        Lp = pp3d.MeshVectorHeatSolver(V, F, use_intrinsic_delaunay=False).get_connection_laplacian()
        Mp = sps.diags(pp3d.vertex_areas(V, F)).astype(complex)
        wp = _spectrum(Lp, Mp, 12)[3:8]  # the l = 2 cluster (exact 5)
        wo = _spectrum(vertex.connection_laplacian(m, 1), vertex.mass_matrix(m, 1), 12)[3:8]
        h.append(m.mean_edge_length)
        ours.append(abs(wo.mean() - 5) / 5)
        theirs.append(abs(wp.mean() - 5) / 5)
    rate = lambda e: np.polyfit(np.log(h), np.log(e), 1)[0]  # noqa: E731
    assert abs(rate(ours) - 2) < 0.15 and abs(rate(theirs) - 2) < 0.15, (ours, theirs)
    assert max(ours[-1], theirs[-1]) < 5e-3


def test_potpourri_laplacian_is_hermitian_like_ours():
    m = families.delaunay_sphere(300, seed=1)
    Lp = pp3d.MeshVectorHeatSolver(np.array(m.V), np.array(m.F),
                                   use_intrinsic_delaunay=False).get_connection_laplacian()
    assert abs(Lp - Lp.conj().T).max() < 1e-14 * abs(Lp).max()
    A = vertex.connection_laplacian(m, 1)
    # same sparsity (the one-ring stencil); the entries differ (frames and discretization)
    assert (abs(Lp) > 0).nnz == (abs(A) > 0).nnz

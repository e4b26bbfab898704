"""Singularity indices of vertex-based n-direction fields and Poincaré–Hopf."""

from fractions import Fraction

import numpy as np
import pytest

from refimpl import TriMesh, families, vertex

from _zoo import CLOSED_SHARED  # tests/ is on sys.path


def _planar_power_field(m, w, n):
    """Vertex-frame power values of the planar n-field whose power in the global (x, y) frame
    is the complex function w(x + iy)."""
    ex = vertex.world_to_vertex(m, np.tile([1.0, 0.0, 0.0], (m.n_vertices, 1)))  # = e^{-iφ_v}
    return w(m.V[:, 0] + 1j * m.V[:, 1]) * ex ** n


@pytest.fixture(scope="module")
def disk():
    return families.flat_disk(8)


@pytest.mark.parametrize("n,power,expected", [(1, 1, Fraction(1)), (1, -1, Fraction(-1)),
                                              (2, 1, Fraction(1, 2)), (2, -1, Fraction(-1, 2)),
                                              (4, 1, Fraction(1, 4)), (4, -1, Fraction(-1, 4))])
def test_index_of_planar_singularities(disk, n, power, expected):
    """z ↦ (z − c)^power (conjugate for negative power) as an n-field has index power/n at the
    face that contains c and 0 elsewhere (hand computation)."""
    f0 = 37
    c = disk.V[disk.F[f0]].mean(axis=0)
    c = c[0] + 1j * c[1]
    if power > 0:
        w = lambda z: (z - c) ** power  # noqa: E731
    else:
        w = lambda z: np.conj(z - c) ** (-power)  # noqa: E731
    idx = vertex.singularity_index(disk, _planar_power_field(disk, w, n), n)
    assert idx.dtype == object and isinstance(idx[f0], Fraction)
    assert idx[f0] == expected
    assert all(x == 0 for i, x in enumerate(idx) if i != f0)


def test_index_is_frame_independent(disk):
    """Rotating all vertex frames (u_v -> e^{i n β_v} u_v together with ρ) leaves indices
    unchanged: here checked by rotating the field by a constant — indices must not move."""
    c = 0.05 + 0.02j
    u = _planar_power_field(disk, lambda z: z - c, 1)
    a = vertex.index_numerators(disk, u, 1)
    b = vertex.index_numerators(disk, u * np.exp(0.7j), 1)
    assert (a == b).all() and a.sum() == 1


def test_poincare_hopf_for_smoothest_fields_on_a_shared_mesh(shared_meshes):
    m = TriMesh.from_file(shared_meshes / "decimated-knight.off")
    for n in (1, 2, 4, 6):
        u, _ = vertex.smoothest_field(m, n)
        idx = vertex.singularity_index(m, u, n)
        assert sum(idx, Fraction(0)) == m.euler_characteristic == 2
        assert all(n % x.denominator == 0 for x in idx)


@pytest.mark.parametrize("name,chi", [(name, t.chi) for name, t in CLOSED_SHARED.items()])
def test_poincare_hopf_for_any_nonvanishing_field_on_shared_meshes(shared_meshes, name, chi):
    """Σ index = χ is topological: it holds for every field that vanishes at no vertex, here
    random ones (many singularities of both signs), for n = 1, 2, 4, 6."""
    m = TriMesh.from_file(shared_meshes / name)
    assert m.euler_characteristic == chi
    rng = np.random.default_rng(len(name))
    for n in (1, 2, 4, 6):
        u = rng.normal(size=m.n_vertices) + 1j * rng.normal(size=m.n_vertices)
        k = vertex.index_numerators(m, u, n)
        assert (k != 0).sum() > 10 and k.sum() == n * chi


def test_smoothest_fields_on_sphere_have_2n_simple_singularities():
    m = families.icosphere(3)
    for n in (1, 2, 4):
        u, _ = vertex.smoothest_field(m, n)
        idx = vertex.singularity_index(m, u, n)
        nz = [x for x in idx if x != 0]
        assert sorted(nz) == [Fraction(1, n)] * (2 * n)


def test_bad_input():
    m = families.icosphere(1)
    with pytest.raises(ValueError):
        vertex.singularity_index(m, np.ones(m.n_vertices + 1, complex), 1)
    with pytest.raises(ValueError):
        vertex.singularity_index(m, np.ones(m.n_vertices, complex), 0)
    u = np.ones(m.n_vertices, complex)
    u[3] = 0
    with pytest.raises(ValueError, match="vanishes"):
        vertex.singularity_index(m, u, 1)


def test_poincare_hopf_survives_raw_angles_at_odd_multiples_of_pi():
    # Regression: the smoothest 6-field on genus2(0.2) has an interior edge whose raw turning
    # angle is exactly -pi in one face and -11 pi in the other. Wrapping the two half-edges
    # separately sent both to +pi, so the indices summed to -11/6 instead of chi = -2.
    from refimpl import families, vertex

    m = families.genus2(0.2)
    for n in (1, 2, 4, 6):
        field, _ = vertex.smoothest_field(m, n)
        assert sum(vertex.singularity_index(m, field, n)) == m.euler_characteristic

"""Face frames, the complex encoding, J and the inner product of Eq. 7 (notes Part I §1-§2)."""

import numpy as np
import pytest

from refimpl import TriMesh, families
from refimpl import face

V_TRI = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
F_TRI = np.array([[0, 1, 2]])


@pytest.fixture(scope="module")
def sphere():
    return families.icosphere(2)


def test_single_triangle_frame_and_complex_literal():
    m = TriMesh(V_TRI, F_TRI)
    # e1 along corner 0 -> 1 = +x, n = +z, e2 = n x e1 = +y
    u = np.array([[2.0, 3.0, 0.0]])
    np.testing.assert_array_equal(face.to_frame(m, u), [[2.0, 3.0]])
    assert face.to_complex(m, u)[0] == 2 + 3j
    np.testing.assert_allclose(face.rotate(m, u), [[-3.0, 2.0, 0.0]], atol=0)
    np.testing.assert_allclose(face.from_complex(m, np.array([1j * (2 + 3j)])), [[-3.0, 2.0, 0.0]])
    # Eq. 7 on one face of area 1/2: <<u, u>> = 13/2
    assert face.inner_product(m, u, u) == pytest.approx(6.5, rel=1e-15)


def test_rotation_by_complex_multiplication(sphere):
    rng = np.random.default_rng(3)
    u = face.tangent_projection(sphere, rng.normal(size=(sphere.n_faces, 3)))
    theta = 0.7
    z = face.to_complex(sphere, u)
    rot = face.from_complex(sphere, z * np.exp(1j * theta))
    expect = np.cos(theta) * u + np.sin(theta) * np.cross(sphere.face_normals, u)
    np.testing.assert_allclose(rot, expect, atol=1e-14 * np.abs(u).max())
    # i z encodes J u, and J is an isometry of Eq. 7 with J J = -1
    np.testing.assert_allclose(face.from_complex(sphere, 1j * z), face.rotate(sphere, u), atol=1e-14)
    Ju = face.rotate(sphere, u)
    assert face.inner_product(sphere, Ju, Ju) == pytest.approx(face.inner_product(sphere, u, u), rel=1e-13)
    assert abs(face.inner_product(sphere, u, Ju)) <= 1e-13 * face.inner_product(sphere, u, u)
    np.testing.assert_allclose(face.rotate(sphere, Ju), -u, atol=1e-14)


def test_sparse_layouts_agree_with_arrays(sphere):
    rng = np.random.default_rng(4)
    u = face.tangent_projection(sphere, rng.normal(size=(sphere.n_faces, 3)))
    v = face.tangent_projection(sphere, rng.normal(size=(sphere.n_faces, 3)))
    J = face.rotation_operator(sphere)
    np.testing.assert_allclose((J @ u.ravel()).reshape(-1, 3), np.cross(sphere.face_normals, u), atol=1e-15)
    B = face.frame_basis(sphere)
    c = face.to_frame(sphere, u)
    np.testing.assert_allclose(B @ c.ravel(), u.ravel(), atol=1e-15)
    assert abs((B.T @ B) - np.eye(2 * sphere.n_faces)).max() <= 1e-15
    ip = u.ravel() @ (face.face_mass(sphere) @ v.ravel())
    assert ip == pytest.approx(np.sum(sphere.face_areas * np.sum(u * v, axis=1)), rel=1e-13)
    assert c.ravel() @ (face.frame_mass(sphere) @ face.to_frame(sphere, v).ravel()) == pytest.approx(ip, rel=1e-12)


def test_bad_fields_raise_typed_errors(sphere):
    nF = sphere.n_faces
    with pytest.raises(face.FieldShapeError):
        face.to_complex(sphere, np.zeros((nF, 2)))
    with pytest.raises(face.FieldShapeError):
        face.hodge_decomposition(sphere, np.zeros((nF + 1, 3)))
    with pytest.raises(face.FieldShapeError):
        face.hodge_decomposition(sphere, np.zeros((nF, 3), dtype=complex))
    bad = np.zeros((nF, 3))
    bad[5, 0] = np.nan
    with pytest.raises(face.NonFiniteFieldError):
        face.hodge_decomposition(sphere, bad)
    normal = sphere.face_normals.copy()
    with pytest.raises(face.NonTangentFieldError) as info:
        face.hodge_decomposition(sphere, normal)
    assert len(info.value.faces) == nF
    with pytest.raises(face.BoundaryConditionError):
        face.hodge_decomposition(sphere, np.zeros((nF, 3)), boundary="dirichlet")
    with pytest.raises(TypeError):
        face.gradient_operator(np.zeros((3, 3)))
    with pytest.raises(face.FieldShapeError):
        face.gradient(sphere, np.zeros(sphere.n_vertices + 1))
    # every typed error is a ValueError
    assert issubclass(face.NonTangentFieldError, ValueError)

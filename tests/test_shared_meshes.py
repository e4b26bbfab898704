"""Every mesh of ../shared/meshes loads or fails exactly as its MANIFEST.md row says.

The expected values below are transcribed from MANIFEST.md (computed there by an independent
script and cross-checked with libigl), not from refimpl.
"""

import warnings

import numpy as np
import pytest

import refimpl
from refimpl import TriMesh
from refimpl.io import PolygonMeshWarning

# file: (load options, chi, per-component genus (largest first), boundary loops, components)
VALID = {
    "spot.obj": ({}, 2, [0], 0, 1),
    "decimated-knight.off": ({}, 2, [0], 0, 1),
    "kitten.obj": ({}, 0, [1], 0, 1),
    "eight.off": ({}, -2, [2], 0, 1),
    "3holes.off": ({}, -4, [3], 0, 1),
    "fertility.off": ({}, -6, [4], 0, 1),
    "camelhead.off": ({}, 1, [0], 1, 1),
    "circle.obj": ({}, 1, [0], 1, 1),
    "annulus.obj": ({}, 0, [0], 2, 1),
    "human_neutral.obj": ({}, 5, [0, 0, 0], 1, 3),
    # Defective as stored, valid after the documented opt-in repair:
    "lionstatue.obj": ({"repair_orientation": True}, -5, [3], 1, 1),
    "stanford-bunny.obj": ({"remove_unreferenced": True}, -3, [0], 5, 1),
}

# file: (error raised as stored, number of offending elements named by the manifest)
INVALID = {
    "lionstatue.obj": (refimpl.InconsistentOrientationError, 4),  # 4 interior edges
    "stanford-bunny.obj": (refimpl.UnreferencedVertexError, 1113),
    "moebius.obj": (refimpl.NonOrientableError, 448),  # every face of the strip
    "moebius_tri.obj": (refimpl.NonOrientableError, 448),
    "beetle.obj": (refimpl.NonManifoldEdgeError, 47),
    "teapot.obj": (refimpl.NonManifoldVertexError, 38),
    "capsule.obj": (refimpl.ZeroAreaFaceError, 200),
}


def test_corpus_is_fully_covered(shared_meshes):
    files = {p.name for p in shared_meshes.iterdir() if p.suffix in (".obj", ".off")}
    assert files == set(VALID) | set(INVALID)


@pytest.mark.parametrize("name", sorted(VALID))
def test_valid_mesh_topology(shared_meshes, name):
    options, chi, genus, loops, comps = VALID[name]
    m = TriMesh.from_file(shared_meshes / name, **options)
    assert m.euler_characteristic == chi
    assert m.n_boundary_loops == loops
    assert m.n_components == comps
    assert sorted(m.component_genus.tolist(), reverse=True) == genus
    assert m.genus == sum(genus)
    # Gauss-Bonnet with the boundary convention, to rounding level of the angle sums.
    assert abs(m.angle_defects.sum() - 2 * np.pi * chi) < 1e-12 * 2 * np.pi * m.n_vertices


@pytest.mark.parametrize("name", sorted(INVALID))
def test_invalid_mesh_fails_as_manifest_says(shared_meshes, name):
    error, count = INVALID[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PolygonMeshWarning)
        with pytest.raises(error) as info:
            TriMesh.from_file(shared_meshes / name)
    assert len(info.value.indices) == count
    assert str(count) in str(info.value)  # the message says how many


def test_lionstatue_repair_flips_exactly_the_two_stray_faces(shared_meshes):
    with pytest.raises(refimpl.InconsistentOrientationError) as info:
        TriMesh.from_file(shared_meshes / "lionstatue.obj")
    m = TriMesh.from_file(shared_meshes / "lionstatue.obj", repair_orientation=True)
    assert len(m.flipped_faces) == 2
    np.testing.assert_array_equal(np.sort(info.value.faces_to_flip), m.flipped_faces)


def test_bunny_vertex_map(shared_meshes):
    V, F = refimpl.io.read_mesh(shared_meshes / "stanford-bunny.obj")
    m = TriMesh(V, F, remove_unreferenced=True)
    kept = m.vertex_map >= 0
    assert kept.sum() == m.n_vertices == len(V) - 1113
    np.testing.assert_array_equal(m.V, V[kept])
    np.testing.assert_array_equal(m.F, m.vertex_map[F])


def test_moebius_quads_are_fan_triangulated_with_warning(shared_meshes):
    with pytest.warns(PolygonMeshWarning, match="224 polygons"):
        V, F = refimpl.io.read_mesh(shared_meshes / "moebius.obj")
    assert F.shape == (448, 3)
    _, F_tri = refimpl.io.read_mesh(shared_meshes / "moebius_tri.obj")
    np.testing.assert_array_equal(F, F_tri)  # the manifest's derivation: (v0,v1,v2),(v0,v2,v3)


def test_the_suites_manifest_table_agrees_with_this_one():
    """Two transcriptions of MANIFEST.md exist: ``VALID`` here and the verification suite's
    ``SHARED_MESHES`` (which ``tests/_zoo.py`` groups into ``CLOSED_SHARED``); they must say the
    same, mesh by mesh, so that a typo in either is caught without loading anything."""
    from verification.corpus import INVALID_SHARED_MESHES, SHARED_MESHES

    assert set(SHARED_MESHES) == set(VALID)
    assert set(INVALID_SHARED_MESHES) == set(INVALID) - {n for n, v in VALID.items() if v[0]}
    for name, (options, chi, genus, loops, comps) in VALID.items():
        t = SHARED_MESHES[name].expected
        assert (t.chi, t.genus, t.boundary_loops, t.components) == (chi, sum(genus), loops, comps), name
        assert SHARED_MESHES[name].load_options == options, name

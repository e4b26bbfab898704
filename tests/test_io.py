"""refimpl.io.read_mesh: the shared meshes load exactly as libigl (the previous reader) loads
them; literal tiny files load to hand-written arrays; every defect of issue 13 section 2 is a
MeshParseError naming the file, the line or byte and what was expected."""

from __future__ import annotations

import struct
import tracemalloc
import warnings

import numpy as np
import pytest

from refimpl import MeshError, TriMesh
from refimpl.errors import MeshParseError
from refimpl.io import PolygonMeshWarning, fan_triangulate, read_mesh


def write(tmp_path, name, data):
    p = tmp_path / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return p


def parse_error(tmp_path, name, data, *, line=None, offset=None, expected=""):
    with pytest.raises(MeshParseError) as info:
        read_mesh(write(tmp_path, name, data))
    e = info.value
    assert isinstance(e, MeshError) and e.file == name
    assert expected in e.expected, e.expected
    if line is not None:
        assert e.line == line, str(e)
    if offset is not None:
        assert e.offset == offset, str(e)
    assert name in str(e) and "expected" in str(e)
    return e


# ------------------------------------------------------------------ the shared meshes
def _shared(shared_meshes):
    return sorted(p for p in shared_meshes.iterdir() if p.suffix in (".obj", ".off"))


def test_shared_meshes_load_exactly_as_libigl_loaded_them(shared_meshes):
    """The previous reader (libigl's readOBJ/readOFF + fan_triangulate) is the reference for
    these valid files: identical V and F, bit for bit."""
    igl = pytest.importorskip("igl")
    files = _shared(shared_meshes)
    assert len(files) == 17
    for p in files:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PolygonMeshWarning)
            V, F = read_mesh(p)
            if p.suffix == ".obj":
                V0, _, _, F0, _, _ = igl.readOBJ(str(p))
            else:
                V0, F0, _ = igl.readOFF(str(p))
            F0 = fan_triangulate(F0)
        assert V.dtype == np.float64 and F.dtype == np.int64, p.name
        np.testing.assert_array_equal(V, V0, err_msg=p.name)
        np.testing.assert_array_equal(F, F0, err_msg=p.name)


def _ply(V, F, form, vtype="double", name="vertex_indices"):
    e = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(form)
    head = (f"ply\nformat {form} 1.0\nelement vertex {len(V)}\nproperty {vtype} x\n"
            f"property {vtype} y\nproperty {vtype} z\nelement face {len(F)}\n"
            f"property list uchar int {name}\nend_header\n").encode()
    if e is None:
        return head + "".join(" ".join(repr(float(x)) for x in v) + "\n" for v in V).encode() + \
            "".join("3 %d %d %d\n" % tuple(f) for f in F).encode()
    vt = {"double": "f8", "float": "f4"}[vtype]
    rec = np.zeros(len(F), dtype=[("n", "u1"), ("i", e + "i4", 3)])
    rec["n"], rec["i"] = 3, F
    return head + np.asarray(V, dtype=e + vt).tobytes() + rec.tobytes()


def _stl(V, F, binary):
    if binary:
        rec = np.zeros(len(F), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
        rec["v"] = V[F]
        return b"exported".ljust(80) + struct.pack("<I", len(F)) + rec.tobytes()
    out = ["solid x"]
    for f in F:
        out += ["facet normal 0 0 0", "outer loop"]
        out += ["vertex " + " ".join(repr(float(c)) for c in V[i]) for i in f]
        out += ["endloop", "endfacet"]
    return ("\n".join(out + ["endsolid x"]) + "\n").encode()


@pytest.mark.parametrize("name", ["decimated-knight.off", "kitten.obj", "eight.off"])
def test_ply_and_stl_copies_of_shared_meshes_load_exactly(tmp_path, shared_meshes, name):
    """Written from libigl's arrays, read back: exactly those arrays (float32 where the file
    stores float32; STL welded on exact coordinates, which recovers these welded meshes)."""
    igl = pytest.importorskip("igl")
    p = shared_meshes / name
    V, F = (igl.readOFF(str(p))[:2] if p.suffix == ".off" else igl.readOBJ(str(p))[::3][:2])
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    for form in ("ascii", "binary_little_endian", "binary_big_endian"):
        for vtype in ("double", "float"):
            V2, F2 = read_mesh(write(tmp_path, f"{form}{vtype}.ply", _ply(V, F, form, vtype)))
            np.testing.assert_array_equal(V2, V.astype(vtype[0] + "4" if vtype == "float"
                                                       else "f8").astype(np.float64))
            np.testing.assert_array_equal(F2, F)
    used = np.unique(F)
    assert len(used) == len(V)  # every vertex is referenced, so the STL weld is a relabelling
    for binary in (False, True):
        Vs, Fs = read_mesh(write(tmp_path, f"{binary}.stl", _stl(V, F, binary)))
        W = V.astype(np.float32).astype(np.float64) if binary else V
        np.testing.assert_array_equal(Vs[Fs], W[F])  # same triangles, corner for corner
        assert len(Vs) == len(np.unique(W, axis=0))


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # inside meshio
def test_ply_and_stl_match_meshio_the_previous_reader(tmp_path, shared_meshes):
    """On valid PLY/STL files that meshio (the previous reader) reads, the same arrays."""
    meshio = pytest.importorskip("meshio")
    igl = pytest.importorskip("igl")
    V, F = igl.readOFF(str(shared_meshes / "decimated-knight.off"))[:2]
    V, F = np.asarray(V, np.float64), np.asarray(F, np.int64)
    for name, data in [("a.ply", _ply(V, F, "ascii")),
                       ("b.ply", _ply(V, F, "binary_little_endian")),
                       ("c.ply", _ply(V, F, "binary_big_endian", "float")),
                       ("a.stl", _stl(V, F, False)), ("b.stl", _stl(V, F, True))]:
        p = write(tmp_path, name, data)
        m = meshio.read(str(p))
        V0 = np.asarray(m.points, dtype=np.float64)
        F0 = np.asarray(m.cells[0].data, dtype=np.int64)
        if name.endswith(".stl"):
            u, inv = np.unique(V0, axis=0, return_inverse=True)
            V0, F0 = u, inv.ravel()[F0]
        V1, F1 = read_mesh(p)
        np.testing.assert_array_equal(V1, V0, err_msg=name)
        np.testing.assert_array_equal(F1, F0, err_msg=name)


# ------------------------------------------------------------------ literal tiny files
TET_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.5]])
TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
TET_OBJ = ("# tet\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1.5\n"
           "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
TET_OFF = "OFF\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1.5\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"
TET_PLY = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
           "property float z\nelement face 4\nproperty list uchar int vertex_indices\n"
           "end_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1.5\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n")


def test_literal_tetrahedron_in_every_text_format(tmp_path):
    for name, text in [("t.obj", TET_OBJ), ("t.off", TET_OFF), ("t.ply", TET_PLY),
                       ("crlf.obj", TET_OBJ.replace("\n", "\r\n")),
                       ("crlf.ply", TET_PLY.replace("\n", "\r\n")),
                       ("refs.obj", TET_OBJ.replace("f 1 3 2", "f 1/1/1 3//2 -3/5")),
                       ("tabs.off", TET_OFF.replace(" ", "\t") + "# done\n\n")]:
        V, F = read_mesh(write(tmp_path, name, text))
        np.testing.assert_array_equal(V, TET_V, err_msg=name)
        np.testing.assert_array_equal(F, TET_F, err_msg=name)


def test_vertex_index_and_non_utf8_comment(tmp_path):
    text = TET_PLY.replace("vertex_indices", "vertex_index").encode().replace(
        b"format ascii 1.0\n", b"format ascii 1.0\ncomment caf\xe9 \xff\xfe\n")
    V, F = read_mesh(write(tmp_path, "vi.ply", text))
    np.testing.assert_array_equal(V, TET_V)
    np.testing.assert_array_equal(F, TET_F)


def test_binary_ply_both_endians_and_mixed_polygons(tmp_path):
    for e, form in (("<", "binary_little_endian"), (">", "binary_big_endian")):
        head = (f"ply\nformat {form} 1.0\nelement vertex 5\nproperty double x\n"
                "property double y\nproperty double z\nelement face 2\n"
                "property list uchar uint vertex_indices\nend_header\n").encode()
        V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 2, 2.0]])
        body = V.astype(e + "f8").tobytes() + struct.pack(e + "B4I", 4, 0, 1, 2, 3) + \
            struct.pack(e + "B3I", 3, 1, 4, 2)
        with pytest.warns(PolygonMeshWarning, match="1 polygons with up to 4 corners"):
            V2, F = read_mesh(write(tmp_path, f"{e}.ply", head + body))
        np.testing.assert_array_equal(V2, V)
        np.testing.assert_array_equal(F, [[0, 1, 2], [0, 2, 3], [1, 4, 2]])


def test_mixed_triangles_and_quads_are_fan_triangulated_with_warning(tmp_path):
    """The README's promise, for OBJ and OFF, which libigl refused ('Failed to read mesh')."""
    obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 2 2\nf 1 2 3 4\nf 2 5 3\n"
    off = "OFF\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 2\n4 0 1 2 3\n3 1 4 2\n"
    for name, text in (("m.obj", obj), ("m.off", off)):
        with pytest.warns(PolygonMeshWarning, match="1 polygons with up to 4 corners"):
            V, F = read_mesh(write(tmp_path, name, text))
        np.testing.assert_array_equal(F, [[0, 1, 2], [0, 2, 3], [1, 4, 2]])
        assert V.shape == (5, 3)


def test_stl_binary_and_ascii_weld_the_soup(tmp_path):
    tris = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0], [0, 1, 0]]],
                    dtype=np.float32)
    rec = np.zeros(2, dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = tris
    # A binary header that begins with "solid" (some exporters write that) is still binary.
    data = b"solid but binary".ljust(80) + struct.pack("<I", 2) + rec.tobytes()
    V, F = read_mesh(write(tmp_path, "b.stl", data))
    np.testing.assert_array_equal(V, [[0, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0]])
    np.testing.assert_array_equal(F, [[0, 2, 1], [2, 3, 1]])
    text = "solid s\n" + "".join(
        "FACET NORMAL 0 0 1\n OUTER LOOP\n" + "".join(f"  VERTEX {x} {y} {z}\n" for x, y, z in t)
        + " ENDLOOP\nENDFACET\n" for t in tris.tolist()) + "endsolid s\n"
    V2, F2 = read_mesh(write(tmp_path, "a.stl", text))
    np.testing.assert_array_equal(V2, V)
    np.testing.assert_array_equal(F2, F)


# ------------------------------------------------------------------ every defect, typed
@pytest.mark.parametrize("token", ["3.9", "3junk", "4294967299", "0", "3/", "1e2", "0x3", "-5"])
def test_bad_face_tokens(tmp_path, token):
    e = parse_error(tmp_path, "f.obj", TET_OBJ.replace("f 2 3 4", f"f 1 4 {token}"), line=9,
                    expected="vertex")
    assert token in str(e)


@pytest.mark.parametrize("token", ["0x1p3", "1e", "1.0.0", "0junk", "nan", "inf", "-inf",
                                   "1e999", "1_0", "1,5", "."])
def test_bad_coordinates(tmp_path, token):
    parse_error(tmp_path, "c.obj", TET_OBJ.replace("v 0 0 1.5", f"v 0 {token} 1.5"), line=5,
                expected="number")
    parse_error(tmp_path, "c.off", TET_OFF.replace("0 0 1.5", f"0 {token} 1.5"), line=6,
                expected="number")
    parse_error(tmp_path, "c.ply", TET_PLY.replace("\n0 0 1.5", f"\n0 {token} 1.5"), line=13,
                expected="number")


def test_off_counts(tmp_path):
    parse_error(tmp_path, "w.off", TET_OFF.replace("4 4 6", "4 4294967300 6"), line=10,
                expected="face lines")  # does not wrap to 4
    parse_error(tmp_path, "low.off", TET_OFF.replace("4 4 6", "4 3 6"), line=10,
                expected="end of the file")  # one too low: the last face is not dropped
    parse_error(tmp_path, "big.off", TET_OFF.replace("4 4 6", "4 99999999999999999999 6"),
                line=2, expected="18 digits")
    parse_error(tmp_path, "tiny.off", TET_OFF.replace("3 1 2 3", "2 1 2"), line=10,
                expected=">= 3")


def test_ply_tiny_faces_and_truncation(tmp_path):
    for k, row in ((1, "1 0"), (2, "2 0 1")):
        parse_error(tmp_path, f"k{k}.ply", TET_PLY.replace("3 1 2 3", row), line=17,
                    expected="at least 3")
    for e, form in (("<", "binary_little_endian"), (">", "binary_big_endian")):
        head = TET_PLY.split("end_header\n")[0].replace("ascii", form) + "end_header\n"
        body = TET_V.astype(e + "f4").tobytes() + b"".join(
            struct.pack(e + "B3i", 3, *f) for f in TET_F[:3].tolist()) + struct.pack(e + "B2i",
                                                                                     2, 1, 2)
        parse_error(tmp_path, f"k{e}.ply", head.encode() + body, expected="at least 3")
        full = TET_V.astype(e + "f4").tobytes() + b"".join(
            struct.pack(e + "B3i", 3, *f) for f in TET_F.tolist())
        e_ = parse_error(tmp_path, f"t{e}.ply", head.encode() + full[:-3], expected="item 3")
        assert e_.found == "end of file"
        parse_error(tmp_path, f"x{e}.ply", head.encode() + full + b"\0", expected="end of the "
                    "file", offset=len(head) + len(full))


def test_ply_header_without_end_fails_fast(tmp_path):
    """`printf 'ply\\nformat ascii 1.0'` used to spin forever in meshio."""
    parse_error(tmp_path, "h.ply", b"ply\nformat ascii 1.0", line=2, expected="end_header")
    parse_error(tmp_path, "h2.ply", b"ply\nformat ascii 1.0\n", line=3, expected="end_header")


def test_stl_truncated_and_fake(tmp_path):
    text = "solid s\n" + ("facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                          "vertex 0 1 0\nendloop\nendfacet\n") * 2 + "endsolid s\n"
    assert read_mesh(write(tmp_path, "ok.stl", text))[1].shape == (2, 3)
    cut = text[:text.rindex("endfacet")]
    parse_error(tmp_path, "cut.stl", cut, expected="endsolid")
    parse_error(tmp_path, "cut2.stl", cut + "endsolid\n", line=15, expected="endfacet")
    fake = "solid s\n" + "word 1 2 3\n" * 8 + "endsolid\n"
    parse_error(tmp_path, "fake.stl", fake, line=2, expected="facet")
    parse_error(tmp_path, "fake2.stl", "word 1 2 3\n" * 8, offset=80, expected="binary STL")
    parse_error(tmp_path, "short.stl", b"\0" * 80 + struct.pack("<I", 3) + b"\0" * 100,
                offset=80, expected="84 + 50 * 3")


def test_empty_and_faceless_files(tmp_path):
    parse_error(tmp_path, "e.obj", "", expected="'v'")
    parse_error(tmp_path, "e2.obj", "v 0 0 0\n", expected="'f'")
    parse_error(tmp_path, "e.off", "", expected="OFF")
    parse_error(tmp_path, "e.ply", "", expected="ply")
    parse_error(tmp_path, "e.stl", "", expected="STL")
    parse_error(tmp_path, "n.ply", TET_PLY.replace("element face 4", "element face 0").split(
        "3 0 2 1")[0], expected="at least one")


def test_unknown_extension_and_missing_file(tmp_path):
    parse_error(tmp_path, "a.xyz", "1 2 3", expected=".obj, .off, .ply or .stl")
    with pytest.raises(FileNotFoundError):
        read_mesh(tmp_path / "nothing.obj")


def test_huge_claims_cost_memory_of_the_file_not_the_claim(tmp_path):
    """`OFF 4 100000000 0` + a tetrahedron allocated 2.3 GB; a binary PLY claiming 1e8 faces
    looped over them in Python."""
    off = TET_OFF.replace("4 4 6", "4 100000000 0")
    head = TET_PLY.split("end_header\n")[0].replace("ascii", "binary_little_endian").replace(
        "element face 4", "element face 100000000") + "end_header\n"
    ply = head.encode() + TET_V.astype("<f4").tobytes() + b"".join(
        struct.pack("<B3i", 3, *f) for f in TET_F.tolist())
    for name, data in (("i.off", off), ("i.ply", ply)):
        tracemalloc.start()
        try:
            parse_error(tmp_path, name, data)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert peak < 2**20, (name, peak)


def test_parse_errors_reach_trimesh_from_file(tmp_path):
    with pytest.raises(MeshParseError, match="line 9"):
        TriMesh.from_file(write(tmp_path, "t.obj", TET_OBJ.replace("f 2 3 4", "f 2 3 4.0")))
    m = TriMesh.from_file(write(tmp_path, "t.ply", TET_PLY))
    assert m.n_faces == 4

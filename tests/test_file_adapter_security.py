"""The file adapter on hostile directories (issue 13 §3).

A corpus of malformed or malicious implementation directories, each derived from a small
golden export (flat-disk-4): path escapes (``..``, absolute paths, symbolic links out, the
manifest itself a link), ``/etc/passwd`` as a mesh file, checksum and existence oracles,
size bombs (a 60-byte Matrix Market header claiming 1e8 x 1e8, 1e9 rows, a zip bomb, a coo
shape of 3e8 x 42), complex vertices, duplicate entries, deep nesting and sloppy numbers.
Every one must be a :class:`FileAdapterError` (exit status 2 from the CLI, before any check
runs) whose message quotes neither the content nor the checksum of any file; the escapes must
not touch anything outside the directory; the bombs must stay within a small memory bound
(tracemalloc). Valid variants (uppercase checksums, links inside the directory, symmetric
storage, .npz layouts) must keep working.

Expected values are the files' own contents written here or hand-made matrices; the secrets
that must not leak are computed here from the files themselves.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.io as sio
import scipy.sparse as sp

from verification import cli
from verification.adapters.file_adapter import (
    MAX_COMPRESSION_RATIO,
    FileAdapter,
    FileAdapterError,
)
from verification.corpus import family_by_name, family_case
from verification.golden import export

MESH = "flat-disk-4"
MARKER = "OUTSIDE-SECRET-7f3a9c"  # planted in every file outside the directory
PASSWD = Path("/etc/passwd")
#: Peak Python-traced memory allowed while refusing a bomb (a valid flat-disk-4 directory
#: needs about 1.2 MiB; the bombs would need 128 MiB to 3.7 GiB).
BOMB_PEAK_BYTES = 8 << 20


# ------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def golden(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("golden")
    export(d, [family_case(family_by_name(MESH))])
    d2 = tmp_path_factory.mktemp("warm")
    for name in ("npz_bomb_csr_data", "coo_huge_shape", "deep_toml"):
        try:  # import every module the readers use, so the memory peaks measure only data
            FileAdapter(build(d, d2 / name, name)).validate_all()
        except FileAdapterError:
            pass
    return d


def _man(d: Path) -> dict:
    return json.loads((d / "manifest.json").read_text())


def _save(d: Path, man: dict) -> None:
    (d / "manifest.json").write_text(json.dumps(man))


def _entry(man: dict, key: str) -> dict:
    m = man["meshes"][0]
    return m[key] if key in ("vertices", "faces") else m["operators"][key]


def _set(d: Path, key: str, **fields) -> None:
    man = _man(d)
    e = _entry(man, key)
    e.update(fields)
    for k, v in list(e.items()):
        if v is None:
            del e[k]
    _save(d, man)


def _outside(root: Path) -> Path:
    """A directory beside the implementation directory, holding a valid copy of the
    Laplacian with a marker comment (loading it would pass every check)."""
    out = root.parent / "outside"
    out.mkdir(exist_ok=True)
    src = (root / MESH / "cotan_laplacian.mtx").read_text().splitlines(keepends=True)
    (out / "secret.mtx").write_text(src[0] + f"% {MARKER}\n" + "".join(src[1:]))
    shutil.copytree(root / MESH, out / MESH, dirs_exist_ok=True)
    return out


def _npz_member_stream(zf: zipfile.ZipFile, name: str, shape, dtype, chunks):
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": np.dtype(dtype).str, "fortran_order": False, "shape": shape})
    with zf.open(name, "w", force_zip64=True) as fp:
        fp.write(header.getvalue())  # magic string, header length and header
        for c in chunks:
            fp.write(c)


def _zeros_npz(path: Path, members: dict[str, tuple]) -> None:
    """An .npz whose members are zeros of the given (shape, dtype), written in 1 MiB chunks
    (so the test never holds the inflated array)."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, (shape, dtype) in members.items():
            n = int(np.prod(shape)) * np.dtype(dtype).itemsize
            chunk = bytes(1 << 20)
            pieces = [chunk] * (n // len(chunk)) + [bytes(n % len(chunk))]
            _npz_member_stream(zf, f"{name}.npy", shape, dtype, pieces)


def _replace(d: Path, key: str, name: str, content: bytes | str | None = None) -> Path:
    """Point ``key`` at ``MESH/name`` (removing its old file) and write ``content``."""
    man = _man(d)
    e = _entry(man, key)
    (d / e["file"]).unlink()
    e["file"] = f"{MESH}/{name}"
    e.pop("sha256", None)
    _save(d, man)
    p = d / e["file"]
    if content is not None:
        p.write_bytes(content.encode() if isinstance(content, str) else content)
    return p


def _mtx_text(A) -> str:
    b = io.BytesIO()
    sio.mmwrite(b, A)
    return b.getvalue().decode()


# ------------------------------------------------------------------------------ the corpus
def _dotdot(d, out):
    _set(d, "cotan_laplacian", file="../outside/secret.mtx", sha256=None)


def _dotdot_inner(d, out):
    _set(d, "cotan_laplacian", file=f"{MESH}/../../outside/secret.mtx", sha256=None)


def _absolute(d, out):
    _set(d, "cotan_laplacian", file=str(out / "secret.mtx"), sha256=None)


def _symlink_file_abs(d, out):
    p = d / MESH / "cotan_laplacian.mtx"
    p.unlink()
    p.symlink_to(out / "secret.mtx")
    _set(d, "cotan_laplacian", sha256=None)


def _symlink_file_rel(d, out):
    p = d / MESH / "cotan_laplacian.mtx"
    p.unlink()
    p.symlink_to("../../outside/secret.mtx")
    _set(d, "cotan_laplacian", sha256=None)


def _symlink_chain(d, out):
    p = d / MESH / "cotan_laplacian.mtx"
    p.unlink()
    (d / "hop2").symlink_to("../outside/secret.mtx")
    (d / "hop1").symlink_to("hop2")
    p.symlink_to("../hop1")
    _set(d, "cotan_laplacian", sha256=None)


def _symlink_dir(d, out):
    shutil.rmtree(d / MESH)
    (d / MESH).symlink_to(out / MESH)


def _symlink_dangling_out(d, out):
    p = d / MESH / "cotan_laplacian.mtx"
    p.unlink()
    p.symlink_to("/nonexistent-refimpl/x.mtx")
    _set(d, "cotan_laplacian", sha256=None)


def _manifest_symlink(d, out):
    (out / "manifest.json").write_text((d / "manifest.json").read_text())
    (d / "manifest.json").unlink()
    (d / "manifest.json").symlink_to(out / "manifest.json")


def _vertices_etc_passwd(d, out):
    _set(d, "vertices", file=str(PASSWD), sha256=None)


def _vertices_passwd_stl_link(d, out):
    (d / "v.stl").symlink_to(PASSWD)
    _set(d, "vertices", file="v.stl", sha256=None)


def _vertices_passwd_stl_copy(d, out):
    shutil.copy(PASSWD, d / "v.stl")
    _set(d, "vertices", file="v.stl", sha256=None)


def _vertices_passwd_as_mtx(d, out):
    shutil.copy(PASSWD, d / MESH / "vertices.mtx")
    _set(d, "vertices", sha256=None)


def _vertices_passwd_banner(d, out):  # a valid banner, then passwd lines as "entries"
    text = "%%MatrixMarket matrix array real general\n3 3\n" + PASSWD.read_text()
    (d / MESH / "vertices.mtx").write_text(text)
    _set(d, "vertices", sha256=None)


def _faces_passwd_as_npz(d, out):
    _replace(d, "faces", "faces.npz", PASSWD.read_bytes())


def _sha_oracle_shadow(d, out):
    _set(d, "vertices", file="/etc/shadow", sha256="0")


def _sha_oracle_passwd_link(d, out):
    (d / "v.mtx").symlink_to(PASSWD)
    _set(d, "vertices", file="v.mtx", sha256="0" * 64)


def _sha_mismatch_inside(d, out):
    _set(d, "cotan_laplacian", sha256="0" * 64)


def _sha_malformed(d, out):
    _set(d, "cotan_laplacian", sha256="not-a-hash")


def _fifo(d, out):
    p = d / MESH / "cotan_laplacian.mtx"
    p.unlink()
    os.mkfifo(p)
    _set(d, "cotan_laplacian", sha256=None)


def _nul_byte(d, out):
    _set(d, "cotan_laplacian", file="flat\u0000.mtx", sha256=None)


def _directory_as_file(d, out):
    (d / "dir.mtx").mkdir()
    _set(d, "cotan_laplacian", file="dir.mtx", sha256=None)


def _mtx_1e8(d, out):
    hdr = "%%MatrixMarket matrix coordinate real general\n100000000 100000000 1\n1 1 1\n"
    _replace(d, "cotan_laplacian", "cotan_laplacian.mtx", hdr)


def _mtx_1e9_rows(d, out):
    _replace(d, "vertices", "vertices.mtx",
             "%%MatrixMarket matrix array real general\n1000000000 3\n0\n0\n0\n")


def _mtx_1e9_rows_coordinate(d, out):
    _replace(d, "vertices", "vertices.mtx",
             "%%MatrixMarket matrix coordinate real general\n1000000000 3 1\n1 1 1\n")


def _mtx_short_vertices(d, out):  # 300 values declared, 3 given
    _replace(d, "vertices", "vertices.mtx",
             "%%MatrixMarket matrix array real general\n100 3\n0\n0\n0\n")


def _mtx_nnz_lie(d, out):  # right shape, 1e9 entries claimed in a short file
    p = d / MESH / "cotan_laplacian.mtx"
    lines = p.read_text().splitlines(keepends=True)
    k = next(i for i, s in enumerate(lines) if not s.startswith("%"))
    r, c, _ = lines[k].split()
    lines[k] = f"{r} {c} 1000000000\n"
    p.write_text("".join(lines))
    _set(d, "cotan_laplacian", sha256=None)


def _npz_bomb_operator(d, out):  # 128 MiB of zeros (≈130 kB deflated) for a 73-vector
    p = _replace(d, "angle_defect", "angle_defect.npz")
    _zeros_npz(p, {"array": ((1 << 24,), "<f8")})


def _npz_bomb_vertices(d, out):  # (5.6e6, 3) zeros: no expected size, ratio ≈ 1000:1
    p = _replace(d, "vertices", "vertices.npz")
    _zeros_npz(p, {"array": (((128 << 20) // 24, 3), "<f8")})


def _npz_bomb_csr_data(d, out):  # csr with the right shape, 8e6 zero entries
    n = 73
    p = _replace(d, "cotan_laplacian", "cotan_laplacian.npz")
    with zipfile.ZipFile(p, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, arr in (("shape", np.array([n, n])), ("indptr", np.zeros(n + 1, np.int64)),
                          ("format", np.array(b"csr"))):
            b = io.BytesIO()
            np.lib.format.write_array(b, arr)
            zf.writestr(f"{name}.npy", b.getvalue())
    with zipfile.ZipFile(p, "a", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, dt in (("data", "<f8"), ("indices", "<i8")):
            _npz_member_stream(zf, f"{name}.npy", (8 << 20,), dt, [bytes(1 << 20)] * 64)


def _npz_lying_directory(d, out):  # npy header (73,) but the member holds 1 MiB more
    p = _replace(d, "angle_defect", "angle_defect.npz")
    with zipfile.ZipFile(p, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        _npz_member_stream(zf, "array.npy", (73,), "<f8", [bytes(73 * 8), bytes(1 << 20)])


def _coo_huge_shape(d, out):
    p = _replace(d, "cotan_laplacian", "cotan_laplacian.npz")
    np.savez(p, row=np.array([0]), col=np.array([0]), data=np.array([1.0]),
             shape=np.array([300_000_000, 42]))


def _csr_bad_indptr(d, out):
    A = sp.csr_matrix(sio.mmread(d / MESH / "cotan_laplacian.mtx"))
    indptr = A.indptr.copy()
    indptr[5] = indptr[7]  # rows 4..6 no longer consistent: indptr decreases after 5
    indptr[6] = 0
    p = _replace(d, "cotan_laplacian", "cotan_laplacian.npz")
    np.savez(p, data=A.data, indices=A.indices, indptr=indptr, shape=np.array(A.shape))


def _csr_index_out_of_range(d, out):
    A = sp.csr_matrix(sio.mmread(d / MESH / "cotan_laplacian.mtx"))
    indices = A.indices.copy()
    indices[3] = 10**6
    p = _replace(d, "cotan_laplacian", "cotan_laplacian.npz")
    np.savez(p, data=A.data, indices=indices, indptr=A.indptr, shape=np.array(A.shape))


def _npz_pickle(d, out):
    p = _replace(d, "angle_defect", "angle_defect.npz")
    np.savez(p, array=np.array([{"evil": 1}], dtype=object), allow_pickle=True)


def _complex_vertices(d, out):
    V = sio.mmread(d / MESH / "vertices.mtx")
    _replace(d, "vertices", "vertices.mtx", _mtx_text(V + 1e-3j))


def _complex_vertices_npz(d, out):
    V = sio.mmread(d / MESH / "vertices.mtx")
    p = _replace(d, "vertices", "vertices.npz")
    np.savez(p, array=V + 1e-3j)


def _complex_laplacian(d, out):
    L = sp.coo_matrix(sio.mmread(d / MESH / "cotan_laplacian.mtx"))
    _replace(d, "cotan_laplacian", "cotan_laplacian.mtx", _mtx_text(L * (1 + 0j)))


def _duplicate_mtx(d, out):  # the diagonal split in two halves: summed, it would pass
    L = sp.coo_matrix(sio.mmread(d / MESH / "cotan_laplacian.mtx"))
    k = int(np.flatnonzero(L.row == L.col)[0])
    r = np.append(L.row, L.row[k])
    c = np.append(L.col, L.col[k])
    v = np.append(L.data, L.data[k] / 2)
    v[k] /= 2
    lines = [f"{i + 1} {j + 1} {float(x)!r}" for i, j, x in zip(r, c, v)]
    _replace(d, "cotan_laplacian", "cotan_laplacian.mtx",
             f"%%MatrixMarket matrix coordinate real general\n{L.shape[0]} {L.shape[1]} "
             f"{len(lines)}\n" + "\n".join(lines) + "\n")


def _duplicate_symmetric(d, out):  # a symmetric file that also gives the upper triangle
    L = sp.coo_matrix(sio.mmread(d / MESH / "cotan_laplacian.mtx"))
    lines = [f"{i + 1} {j + 1} {float(x)!r}" for i, j, x in zip(L.row, L.col, L.data)
             if i >= j]
    i, j = next((i, j) for i, j in zip(L.row, L.col) if i > j)
    lines.append(f"{j + 1} {i + 1} 0.5")
    text = (f"%%MatrixMarket matrix coordinate real symmetric\n{L.shape[0]} {L.shape[1]} "
            f"{len(lines)}\n" + "\n".join(lines) + "\n")
    _replace(d, "cotan_laplacian", "cotan_laplacian.mtx", text)


def _duplicate_npz_coo(d, out):
    L = sp.coo_matrix(sio.mmread(d / MESH / "cotan_laplacian.mtx"))
    p = _replace(d, "cotan_laplacian", "cotan_laplacian.npz")
    np.savez(p, row=np.append(L.row, L.row[0]), col=np.append(L.col, L.col[0]),
             data=np.append(L.data, 0.0), shape=np.array(L.shape))


def _deep_json(d, out):
    text = (d / "manifest.json").read_text()
    (d / "manifest.json").write_text(text[:-1] + ', "note": ' + "[" * 100_000
                                     + "]" * 100_000 + "}")


def _deep_toml(d, out):
    (d / "manifest.json").unlink()
    (d / "manifest.toml").write_text('format = "refimpl-operators/1"\nnote = '
                                     + "[" * 5000 + "]" * 5000 + "\n")


def _huge_manifest(d, out):
    text = (d / "manifest.json").read_text()
    (d / "manifest.json").write_text(text[:-1] + ', "note": "' + "x" * (17 << 20) + '"}')


def _sloppy(token: str):
    def build(d, out):
        V = sio.mmread(d / MESH / "vertices.mtx")
        lines = _mtx_text(V).splitlines(keepends=True)
        k = next(i for i, s in enumerate(lines) if not s.startswith("%")) + 2
        lines[k] = token + "\n"
        (d / MESH / "vertices.mtx").write_text("".join(lines))
        _set(d, "vertices", sha256=None)
    return build


def _faces_fraction(d, out):
    F = sio.mmread(d / MESH / "faces.mtx")
    lines = _mtx_text(F).splitlines(keepends=True)
    k = next(i for i, s in enumerate(lines) if not s.startswith("%")) + 1
    lines[k] = lines[k].strip() + ".5\n"
    (d / MESH / "faces.mtx").write_text("".join(lines))
    _set(d, "faces", sha256=None)


def _faces_out_of_range(d, out):
    F = sio.mmread(d / MESH / "faces.mtx")
    F[7, 1] = 10**6
    _replace(d, "faces", "faces.mtx", _mtx_text(F))


def _extra_token(d, out):
    p = d / MESH / "cotan_laplacian.mtx"
    lines = p.read_text().splitlines(keepends=True)
    k = next(i for i, s in enumerate(lines) if not s.startswith("%")) + 1
    lines[k] = lines[k].rstrip("\n") + " 7\n"
    p.write_text("".join(lines))
    _set(d, "cotan_laplacian", sha256=None)


def _truncated(d, out):
    p = d / MESH / "cotan_laplacian.mtx"
    p.write_text("".join(p.read_text().splitlines(keepends=True)[:-1]))
    _set(d, "cotan_laplacian", sha256=None)


def _pattern_field(d, out):
    _replace(d, "cotan_laplacian", "cotan_laplacian.mtx",
             "%%MatrixMarket matrix coordinate pattern general\n73 73 1\n1 1\n")


def _field_indices_file(d, out):
    man = _man(d)
    man["meshes"][0]["operators"]["face_field_indices[n=1]"] = {"file": "x.mtx"}
    _save(d, man)


def _index_base_true(d, out):
    _set(d, "faces", index_base=True)


def _control_chars_name(d, out):
    man = _man(d)
    man["implementation"] = "evil\x1b[2J"
    _save(d, man)


def _not_utf8(d, out):
    (d / "manifest.json").write_bytes(b'{"format": "\xff\xfe"}')


HOSTILE = {
    # escapes and oracles
    "dotdot": _dotdot, "dotdot_inner": _dotdot_inner, "absolute": _absolute,
    "symlink_file_abs": _symlink_file_abs, "symlink_file_rel": _symlink_file_rel,
    "symlink_chain": _symlink_chain, "symlink_dir": _symlink_dir,
    "symlink_dangling_out": _symlink_dangling_out, "manifest_symlink": _manifest_symlink,
    "vertices_etc_passwd": _vertices_etc_passwd,
    "vertices_passwd_stl_link": _vertices_passwd_stl_link,
    "vertices_passwd_stl_copy": _vertices_passwd_stl_copy,
    "vertices_passwd_as_mtx": _vertices_passwd_as_mtx,
    "vertices_passwd_banner": _vertices_passwd_banner,
    "faces_passwd_as_npz": _faces_passwd_as_npz,
    "sha_oracle_shadow": _sha_oracle_shadow, "sha_oracle_passwd_link": _sha_oracle_passwd_link,
    "sha_mismatch_inside": _sha_mismatch_inside, "sha_malformed": _sha_malformed,
    "fifo": _fifo, "nul_byte": _nul_byte, "directory_as_file": _directory_as_file,
    # bombs
    "mtx_1e8": _mtx_1e8, "mtx_1e9_rows": _mtx_1e9_rows,
    "mtx_1e9_rows_coordinate": _mtx_1e9_rows_coordinate, "mtx_nnz_lie": _mtx_nnz_lie,
    "mtx_short_vertices": _mtx_short_vertices,
    "npz_bomb_operator": _npz_bomb_operator, "npz_bomb_vertices": _npz_bomb_vertices,
    "npz_bomb_csr_data": _npz_bomb_csr_data, "npz_lying_directory": _npz_lying_directory,
    "coo_huge_shape": _coo_huge_shape, "deep_json": _deep_json, "deep_toml": _deep_toml,
    "huge_manifest": _huge_manifest,
    # content
    "csr_bad_indptr": _csr_bad_indptr, "csr_index_out_of_range": _csr_index_out_of_range,
    "npz_pickle": _npz_pickle, "complex_vertices": _complex_vertices,
    "complex_vertices_npz": _complex_vertices_npz, "complex_laplacian": _complex_laplacian,
    "duplicate_mtx": _duplicate_mtx, "duplicate_symmetric": _duplicate_symmetric,
    "duplicate_npz_coo": _duplicate_npz_coo,
    "sloppy_hex": _sloppy("0x1p3"), "sloppy_exponent": _sloppy("1e"),
    "sloppy_two_dots": _sloppy("1.0.0"), "sloppy_junk": _sloppy("0junk"),
    "sloppy_separator": _sloppy("1_0"), "faces_fraction": _faces_fraction,
    "faces_out_of_range": _faces_out_of_range, "extra_token": _extra_token,
    "truncated": _truncated, "pattern_field": _pattern_field,
    "field_indices_file": _field_indices_file, "index_base_true": _index_base_true,
    "control_chars_name": _control_chars_name, "not_utf8": _not_utf8,
}
BOMBS = {"mtx_1e8", "mtx_1e9_rows", "mtx_1e9_rows_coordinate", "mtx_nnz_lie",
         "mtx_short_vertices",
         "npz_bomb_operator", "npz_bomb_vertices", "npz_bomb_csr_data", "npz_lying_directory",
         "coo_huge_shape", "deep_json", "deep_toml", "huge_manifest"}
ESCAPES = {"dotdot", "dotdot_inner", "absolute", "symlink_file_abs", "symlink_file_rel",
           "symlink_chain", "symlink_dir", "symlink_dangling_out", "manifest_symlink",
           "vertices_etc_passwd", "vertices_passwd_stl_link", "sha_oracle_shadow",
           "sha_oracle_passwd_link"}


def build(golden: Path, tmp: Path, name: str) -> Path:
    """The hostile directory ``name`` under ``tmp`` (also used to measure the old code)."""
    d = tmp / "impl"
    shutil.copytree(golden, d, symlinks=True)
    HOSTILE[name](d, _outside(d))
    return d


def _secrets(d: Path) -> list[str]:
    """Strings that must never appear in any output: outside content and checksums."""
    out = [MARKER, PASSWD.read_text().splitlines()[0],
           hashlib.sha256(PASSWD.read_bytes()).hexdigest()]
    shadow = Path("/etc/shadow")
    if os.access(shadow, os.R_OK):
        out.append(hashlib.sha256(shadow.read_bytes()).hexdigest())
    for p in (d.parent / "outside").rglob("*"):
        if p.is_file():
            out.append(hashlib.sha256(p.read_bytes()).hexdigest())
    for p in d.rglob("*"):  # the true checksums of the directory's own files too
        if p.is_file() and not p.is_symlink():
            out.append(hashlib.sha256(p.read_bytes()).hexdigest())
    return out


def _adapter_error(d: Path) -> tuple[str, int]:
    """The FileAdapterError of reading ``d`` completely, and the traced peak memory."""
    tracemalloc.start()
    try:
        with pytest.raises(FileAdapterError) as info:
            FileAdapter(d).validate_all()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return str(info.value), peak


# ------------------------------------------------------------------------------ tests
@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_directory_is_refused_without_echo(golden, tmp_path, name, capsys):
    d = build(golden, tmp_path, name)
    secrets = _secrets(d)
    msg, peak = _adapter_error(d)
    for s in secrets:
        assert s not in msg, (name, msg)
    if name in BOMBS:
        assert peak < BOMB_PEAK_BYTES, (name, peak)
    js = tmp_path / "r.json"
    code = cli.main(["--impl", str(d), "--family", MESH, "--check", "parity.cotan_laplacian",
                     "--check", "identity.gauss_bonnet", "--no-progress", "--json", str(js)])
    out = capsys.readouterr()
    assert code == 2, (name, out.out, out.err)
    assert "refimpl-verify: error:" in out.err and "Traceback" not in out.err + out.out
    assert not js.exists()  # refused before any check ran
    for s in secrets:
        assert s not in out.out + out.err, (name, s)


def test_escapes_never_touch_anything_outside(golden, tmp_path, monkeypatch):
    """Each escape is refused without stat'ing, opening or reading a path outside the
    directory (so the outcome cannot depend on what exists there)."""
    for name in sorted(ESCAPES):
        d = build(golden, tmp_path / name, name)
        root = os.path.realpath(d)
        seen: list[str] = []

        def spy(fn):
            def wrapped(path, *a, **k):
                seen.append(os.fsdecode(path) if isinstance(path, (str, bytes, os.PathLike))
                            else "")
                return fn(path, *a, **k)
            return wrapped

        with monkeypatch.context() as mp:
            for fn in ("lstat", "stat", "open", "readlink"):
                mp.setattr(os, fn, spy(getattr(os, fn)))
            with pytest.raises(FileAdapterError, match="refused|neither .mtx nor .npz"):
                FileAdapter(d)
        ancestors = set()
        for p in (root, str(d)):
            while os.path.dirname(p) != p:
                p = os.path.dirname(p)
                ancestors.add(p)
        outside = [p for p in seen if p and not (os.path.abspath(p) == root or os.path
                   .abspath(p).startswith(root + os.sep) or os.path.abspath(p) in ancestors)]
        assert any(p.startswith(root + os.sep) for p in seen), name  # the spy saw the walk
        assert not outside, (name, outside)


def test_no_existence_oracle(golden, tmp_path):
    """An escaping path gives the same message whether its target exists or not."""
    real = str(tmp_path / "outside" / "secret.mtx")  # created by _outside below
    pairs = [("../outside/secret.mtx", "../outside/missing.mtx"),
             (real, real.replace("secret", "missing")), ("/etc/passwd", "/etc/no-such-file")]
    for k, (exists, missing) in enumerate(pairs):
        msgs = []
        for j, target in enumerate((exists, missing)):
            d = tmp_path / f"{k}{j}"
            shutil.copytree(golden, d)
            _outside(d)
            _set(d, "vertices", file=target, sha256="0" * 64)
            msgs.append(_adapter_error(d)[0].replace(str(d), "D").replace(target, "T"))
        assert msgs[0] == msgs[1]
    msgs = []  # the same through a symbolic link
    for j, target in enumerate((real, real.replace("secret", "missing"))):
        d = tmp_path / f"link{j}"
        shutil.copytree(golden, d)
        _outside(d)
        (d / "v.mtx").symlink_to(target)
        _set(d, "vertices", file="v.mtx", sha256=None)
        msgs.append(_adapter_error(d)[0].replace(str(d), "D"))
    assert msgs[0] == msgs[1] and "outside the implementation directory" in msgs[0]


def test_sha256_mismatch_names_the_entry_not_the_hash(golden, tmp_path):
    d = build(golden, tmp_path, "sha_mismatch_inside")
    real = hashlib.sha256((d / MESH / "cotan_laplacian.mtx").read_bytes()).hexdigest()
    msg, _ = _adapter_error(d)
    assert "sha256 mismatch for" in msg and "operators['cotan_laplacian']" in msg
    assert real not in msg and "0" * 64 not in msg


def test_bomb_messages_say_what_was_expected(golden, tmp_path):
    expect = {"mtx_1e8": r"shape \(100000000, 100000000\), expected \(73, 73\)",
              "mtx_1e9_rows": "1000000000 rows of vertices declared; at most",
              "mtx_nnz_lie": "line 3: 1000000000 entries declared for a 73 x 73 matrix",
              "mtx_short_vertices": "declares 300 entries but the file has only 6 bytes",
              "npz_bomb_operator": r"shape \(16777216, 1\), expected \(73, 1\)",
              "npz_bomb_vertices": f"more than {MAX_COMPRESSION_RATIO}:1",
              "npz_bomb_csr_data": "8388608 entries for cotan_laplacian",
              "npz_lying_directory": "truncated or padded",
              "coo_huge_shape": r"shape \(300000000, 42\), expected \(73, 73\)",
              "deep_json": r"nested 10000\d deep", "deep_toml": "nested 5000 deep",
              "duplicate_mtx": r"is given twice \(lines \d+ and \d+\)",
              "duplicate_symmetric": "once in each triangle",
              "duplicate_npz_coo": "stored twice",
              "complex_vertices": "complex values; vertices must be real",
              "complex_vertices_npz": "complex values; vertices must be real",
              "complex_laplacian": "complex values for a real operator",
              "sloppy_hex": "line 5: malformed entry", "extra_token": "line 4: malformed",
              "faces_fraction": "line 4: malformed entry",
              "faces_out_of_range": "face 7 .*has indices outside"}
    import re

    for name, pattern in expect.items():
        msg, _ = _adapter_error(build(golden, tmp_path / name, name))
        assert re.search(pattern, msg), (name, msg)


# ------------------------------------------------------------------------------ still valid
def _parity_ok(d: Path, capsys) -> None:
    code = cli.main(["--impl", str(d), "--family", MESH, "--check", "parity.cotan_laplacian",
                     "--check", "parity.angle_defect", "--check", "topology.*",
                     "--no-progress"])
    out = capsys.readouterr()
    assert code == 0, out.out + out.err
    assert "file:refimpl-golden pass" in out.out and " fail    0" in out.out


def test_uppercase_sha256_and_links_inside_are_accepted(golden, tmp_path, capsys):
    d = tmp_path / "impl"
    shutil.copytree(golden, d)
    man = _man(d)
    for m in man["meshes"]:
        for e in [m["vertices"], m["faces"], *m["operators"].values()]:
            if "sha256" in e:
                e["sha256"] = e["sha256"].upper()
    lap = _entry(man, "cotan_laplacian")
    (d / "links").mkdir()
    (d / "links" / "L.mtx").symlink_to(f"../{lap['file']}")  # relative, inside
    (d / "links" / "abs.mtx").symlink_to(d.resolve() / "links" / "L.mtx")  # absolute, inside
    lap["file"] = "./links/abs.mtx"
    _save(d, man)
    impl = FileAdapter(d)
    assert impl.validate_all() > 30
    _parity_ok(d, capsys)


def test_valid_storage_variants_load_identically(golden, tmp_path, capsys):
    """Symmetric coordinate storage (scipy's default for a symmetric matrix), a dense array
    file of a small vector, csr/csc/coo .npz and a compressed vertex array give the same
    operators as the golden files."""
    case = family_case(family_by_name(MESH))
    case.load()
    ref = FileAdapter(golden)
    L0 = ref.evaluate("cotan_laplacian", case.V, case.F)
    K0 = ref.evaluate("angle_defect", case.V, case.F)
    variants = {
        "symmetric.mtx": lambda p: sio.mmwrite(p, sp.coo_matrix(L0)),
        "csr.npz": lambda p: sp.save_npz(p, sp.csr_matrix(L0)),
        "csc.npz": lambda p: sp.save_npz(p, sp.csc_matrix(L0)),
        "coo.npz": lambda p: sp.save_npz(p, sp.coo_matrix(L0), compressed=False),
    }
    for name, write in variants.items():
        d = tmp_path / name
        shutil.copytree(golden, d)
        p = _replace(d, "cotan_laplacian", name)
        write(p)
        if name == "symmetric.mtx":
            assert "symmetric" in p.read_text().splitlines()[0]
        L = FileAdapter(d).evaluate("cotan_laplacian", case.V, case.F)
        assert abs(L - L0).max() == 0.0, name
    d = tmp_path / "npz-mesh"
    shutil.copytree(golden, d)
    np.savez_compressed(_replace(d, "vertices", "V.npz"), array=case.V)
    np.savez(_replace(d, "faces", "F.npz"), array=case.F.astype(np.int32))
    np.savez(_replace(d, "angle_defect", "K.npz"), array=K0)
    impl = FileAdapter(d)
    np.testing.assert_array_equal(impl.evaluate("angle_defect", case.V, case.F), K0)
    _parity_ok(d, capsys)


def test_matrix_market_numbers_round_trip_exactly(tmp_path):
    """Every double written with 17 significant digits (and NaN, ±Infinity, subnormals)
    reads back bit for bit through the strict reader; -0 reads as 0 (SciPy's parser)."""
    from verification.adapters.file_adapter import load_array

    rng = np.random.default_rng(7)
    x = rng.standard_normal(2000) * 10.0 ** rng.integers(-300, 300, 2000)
    x[:6] = [0.0, -0.0, 5e-324, -2.2250738585072014e-308, 1.7976931348623157e308, 1.0]
    lines = [repr(float(v)) for v in x] + ["nan", "-Infinity", "inf", ".5", "5.", "1E+3"]
    (tmp_path / "x.mtx").write_text("%%MatrixMarket matrix array real general\n% c\n"
                                    f"{len(lines)} 1\n" + "\n".join(lines) + "\n\n")
    got = load_array(tmp_path / "x.mtx")[:, 0]
    assert got[1] == 0.0
    got[1] = x[1]
    assert np.array_equal(got[:2000].view(np.int64), x.view(np.int64))
    assert np.isnan(got[2000]) and got[2001] == -np.inf and got[2002] == np.inf
    assert list(got[2003:]) == [0.5, 5.0, 1000.0]


def test_golden_export_passes_the_vertex_and_face_connection_checks(tmp_path):
    """An unmodified export now serves the (nF,) designed indices and the face-connection
    operators it contains (they were refused or ignored before)."""
    d = tmp_path / "g"
    export(d, [family_case(family_by_name("icosphere-2"))])
    js = tmp_path / "r.json"
    code = cli.main(["--impl", str(d), "--family", "icosphere-2", "--check",
                     "vertex.designed_singularities", "--check", "face.poincare_hopf_smoothest",
                     "--check", "face.holonomy_*", "--no-progress", "--json", str(js)])
    res = [r for r in json.loads(js.read_text())["results"]
           if r["implementation"] == "file:refimpl-golden"]
    assert code == 0
    assert {r["check"] for r in res if r["status"] == "pass"} >= {
        "vertex.designed_singularities", "face.poincare_hopf_smoothest",
        "face.holonomy_angle_defect", "face.holonomy_gauss_bonnet"}

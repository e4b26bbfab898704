"""The file adapter: an implementation in any language, given as matrices on disk.

A directory holds meshes and operators as Matrix Market (``.mtx``) or ``.npz`` files and a
manifest ``manifest.json`` (or ``manifest.toml``, same structure) naming each operator and its
conventions. ``python -m verification export-golden DIR`` writes refimpl's operators in this
format (:mod:`verification.golden`); ``--impl DIR`` runs the suite on such a directory.

Manifest (format ``refimpl-operators/1``)::

    {"format": "refimpl-operators/1",
     "implementation": "mylib", "version": "1.2",        # the adapter is named "file:mylib"
     "meshes": [
       {"name": "spot.obj",
        "vertices": {"file": "spot.obj/vertices.mtx", "sha256": "..."},   # (nV, 3) real array
        "faces":    {"file": "spot.obj/faces.mtx", "sha256": "...",       # (nF, 3) integer array
                     "index_base": 0},                                     # or 1 (Fortran/Julia)
        "operators": {
          "cotan_laplacian": {"file": "spot.obj/cotan_laplacian.mtx", "sha256": "...",
                              "sign": "positive"},        # or "negative" (libigl's cotmatrix)
          "face_gradient":   {"file": "...", "layout": "interleaved"},  # or "blocks" (igl.grad)
          "angle_defect":    {"file": "..."},             # (nV, 1) array
          "genus":           {"value": 0}, ...}}]}

Operator names, shapes, signs and units are the canonical ones of
:mod:`verification.adapters.base` and :mod:`verification.adapters.dec`; the only conventions a
manifest may change are those listed in :data:`CONVENTIONS` (everything else must already be
canonical, e.g. edge functions in canonical edge order). ``sha256`` is optional (64 hex
digits, either case); when present it is verified. ``face_field_indices[n=N]`` depends on a
field the suite chooses and cannot be a file.

The directory is untrusted input:

- **Paths.** Every ``file`` (vertices, faces, operators; the manifest itself) must be a
  relative path without ``..`` that resolves, symbolic links included, inside the directory;
  an absolute path, a ``..`` or a link leading out is refused before anything outside is
  looked at, with the same message whether its target exists or not
  (:mod:`verification.adapters._confine`). Only regular files are opened (a FIFO cannot block
  the run), and only ``.mtx`` and ``.npz``.
- **Sizes before data.** A Matrix Market header (banner and size line,
  :mod:`verification.adapters._mtx`) or an ``.npz``'s zip directory and ``.npy`` headers
  (:mod:`verification.adapters._npz`) give shape and entry count, which are checked against
  the mesh (an operator's canonical shape; at most :data:`MAX_MESH_ELEMENTS` vertices or
  faces) before anything is allocated or inflated. An operator file may store at most
  :data:`MAX_INFLATION` × its expected entries + :data:`SLACK_ENTRIES`; a vertex or face
  array in an ``.npz`` may inflate at most :data:`MAX_COMPRESSION_RATIO`:1. Memory is then a
  small multiple of the expected operator or of the file, whatever the headers claim.
- **Strict content.** Numbers must be plain decimals (no hex, ``1e``, ``1.0.0``, trailing
  text); an entry given twice (also once per triangle of a symmetric file) is an error, not a
  sum; complex values where real ones are expected (vertices, real operators) are an error,
  not truncated; csr/csc/coo index arrays are range-checked; ``.npz`` is read without pickle
  (object arrays are refused); a manifest nested deeper than :data:`MAX_MANIFEST_DEPTH` or
  larger than :data:`MAX_MANIFEST_BYTES` is refused.
- **Nothing echoed.** Messages name the manifest entry, the file, the line or entry and what
  was expected; they never quote a file's content or any checksum (a mismatch says
  "sha256 mismatch for <entry>").

Construction reads the manifest, resolves every path and loads the meshes; every operator is
validated when first used, or all at once by :meth:`FileAdapter.validate_all` (the CLI calls
it before any check runs): file present, checksum, shape (from the mesh sizes), dtype (real
operators float64 or exact integers; vertex-bundle operators real or complex), all entries
finite (NaN allowed only where the protocol uses it: ``face_vertex_holonomy`` at boundary
vertices), and the sparsity pattern (e.g. a Laplacian may only couple vertices that share an
edge, a diagonal mass must be diagonal). A violation raises :class:`FileAdapterError` naming
the file, the operator and the first offending entry; the CLI stops with exit status 2, and a
check that meets one during a run (a file changed meanwhile) fails with that message.

Operators are looked up by mesh: a queried ``(V, F)`` must equal a manifest mesh (``F``
exactly, ``V`` to 4 ulp of max|V|). A mesh not in the directory, or an operator the directory
does not give for that mesh, raises :class:`UnsupportedOperator` (reported as *skipped*: "not
provided", never a pass).
"""

from __future__ import annotations

import hashlib
import json
import os
import unicodedata
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from refimpl.topology import canonical_edges

from ..errors import AdapterOutputError, FileAdapterError, UnsupportedOperator
from . import _mtx, _npz
from ._confine import check_lexically, open_inside, resolve_inside, show
from .base import (
    INTEGER_OPERATORS,
    VERTEX_OPERATORS,
    Implementation,
    mass_key,
)

FORMAT = "refimpl-operators/1"
MANIFEST_NAMES = ("manifest.json", "manifest.toml")

#: Largest manifest read (bytes).
MAX_MANIFEST_BYTES = 16 << 20
#: Deepest nesting of lists/tables in a manifest (a valid one needs 5).
MAX_MANIFEST_DEPTH = 32
#: Most vertices, and most faces, of one mesh.
MAX_MESH_ELEMENTS = 1 << 24
#: A file may store at most ``MAX_INFLATION × expected + SLACK_ENTRIES`` entries, where
#: *expected* is the operator's entry count on its mesh (its sparsity pattern, or its dense
#: size when it has none). This is also the cap on what is decompressed or allocated for it.
MAX_INFLATION = 4
SLACK_ENTRIES = 4096
#: Vertex/face arrays have no size known in advance: in an ``.npz`` each member may inflate
#: to at most ``MAX_COMPRESSION_RATIO`` times its compressed size (above
#: ``COMPRESSION_FLOOR`` bytes); stored sparsely, rows × 3 may exceed the stored entries by
#: at most ``MAX_INFLATION`` (+ ``SLACK_ENTRIES``).
MAX_COMPRESSION_RATIO = 64
COMPRESSION_FLOOR = 1 << 20
#: Longest implementation, version or mesh name (characters).
MAX_NAME_CHARS = 200

from . import registry
from .dec import DEC_OPERATORS

# Every registered operator a file can hold (a given field's indices need the field).
ALL_FILE_OPERATORS: tuple[str, ...] = tuple(n for n, o in registry.REGISTRY.items()
                                            if o.evaluable)

# convention key -> (operators it applies to, allowed values, canonical value)
CONVENTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...], str]] = {
    "sign": (("cotan_laplacian", "cr_laplacian"), ("positive", "negative"), "positive"),
    "layout": (("face_gradient", "cr_gradient"), ("interleaved", "blocks"), "interleaved"),
}

_DIAGONAL = {mass_key(k) for k in ("barycentric", "voronoi", "mixed")} | {
    "cr_mass_matrix", "dec_star2", *(o for o in DEC_OPERATORS if o.startswith("dec_star")),
    *(o for o in VERTEX_OPERATORS if o.startswith("vertex_lumped_mass"))}
_VERTEX_ADJ = {"cotan_laplacian", mass_key("galerkin"), *(
    o for o in VERTEX_OPERATORS
    if o.startswith(("vertex_connection_laplacian", "vertex_mass_matrix")))}
# integer vectors: n × the index per face (vertex part) or per vertex (face part)
_INDICES = {o for o in ALL_FILE_OPERATORS if "_indices[" in o}
_COMPLEX = {o for o in VERTEX_OPERATORS if o not in _INDICES and o != "vertex_face_curvature"} \
    | {o for o in ALL_FILE_OPERATORS if o.startswith("face_nfield_energy")}
# NaN marks "undefined" (boundary vertices) in these vectors; infinities are still refused
_NAN_ALLOWED = {"face_vertex_holonomy"}
# functions of a field the suite supplies: they cannot be precomputed into a file
_NOT_FILES = {o for o in ALL_FILE_OPERATORS if o.startswith("face_field_indices")}


def file_name(operator: str) -> str:
    """File stem for a canonical operator name: ``mass_matrix[galerkin]`` ->
    ``mass_matrix-galerkin``, ``vertex_mass_matrix[n=2]`` -> ``vertex_mass_matrix-n2``
    (brackets would be glob patterns in a shell)."""
    return operator.replace("[", "-").replace("]", "").replace("=", "")


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _sha256_stream(fh) -> str:
    fh.seek(0)
    h = hashlib.sha256()
    for chunk in iter(lambda: fh.read(1 << 20), b""):
        h.update(chunk)
    return h.hexdigest()


# ---------------------------------------------------------------------------- the manifest
def _nesting_depth(raw: bytes) -> int:
    """Upper bound of the list/table nesting of a JSON or TOML text (brackets inside strings
    are counted too, which can only overestimate)."""
    b = np.frombuffer(raw, dtype=np.uint8)
    step = (np.isin(b, (0x5B, 0x7B)).astype(np.int8) - np.isin(b, (0x5D, 0x7D)).astype(np.int8))
    return int(np.cumsum(step, dtype=np.int32).max(initial=0))


def _check_name(value, where: str, *, numbers: bool = False) -> str:
    ok = (str,) + ((int, float) if numbers else ())
    if isinstance(value, bool) or not isinstance(value, ok):
        raise FileAdapterError(f"{where}: must be a string")
    text = str(value)
    if not text or len(text) > MAX_NAME_CHARS or any(
            unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") for ch in text):
        raise FileAdapterError(f"{where}: must be 1 to {MAX_NAME_CHARS} printable characters")
    return text


def _check_sha(entry: dict, where: str) -> None:
    if "sha256" not in entry:
        return
    h = entry["sha256"]
    if not isinstance(h, str) or len(h) != 64 or any(c not in "0123456789abcdefABCDEF"
                                                      for c in h):
        raise FileAdapterError(f"{where}: 'sha256' must be 64 hexadecimal digits")


def _parse_manifest(raw: bytes, name: str, where: str):
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FileAdapterError(f"{where}: not UTF-8 (byte {exc.start})") from None
    depth = _nesting_depth(raw)
    if depth > MAX_MANIFEST_DEPTH:
        raise FileAdapterError(f"{where}: lists/tables nested {depth} deep (at most "
                               f"{MAX_MANIFEST_DEPTH})")
    def unique_keys(pairs):
        keys = [k for k, _ in pairs]
        if len(set(keys)) != len(keys):
            dup = next(k for k in keys if keys.count(k) > 1)
            raise FileAdapterError(f"{where}: key {show(dup, 60)} given twice in one table")
        return dict(pairs)

    try:
        if name.endswith(".json"):
            return json.loads(text, object_pairs_hook=unique_keys)
        import tomllib

        return tomllib.loads(text)
    except RecursionError:
        raise FileAdapterError(f"{where}: nested too deeply to parse") from None
    except ValueError as exc:  # JSONDecodeError, TOMLDecodeError: positions, not content
        msg = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
        raise FileAdapterError(f"{where}: cannot parse: {msg}") from None


def _entry_file(e, where: str, allowed: set[str]) -> dict:
    """A vertices/faces entry as a dict (a bare string is ``{"file": ...}``), checked."""
    if isinstance(e, str):
        e = {"file": e}
    if not isinstance(e, dict) or not isinstance(e.get("file"), str):
        raise FileAdapterError(f"{where}: needs a 'file' (.mtx or .npz)")
    unknown = set(e) - allowed
    if unknown:
        raise FileAdapterError(f"{where}: unknown keys {sorted(map(show, unknown))}")
    check_lexically(e["file"], where)
    if not e["file"].endswith((".mtx", ".npz")):
        raise FileAdapterError(f"{where}: file {show(e['file'])} is neither .mtx nor .npz")
    _check_sha(e, where)
    return e


def _root(directory) -> str:
    try:
        root = os.path.realpath(os.fspath(directory))
    except (TypeError, ValueError, OSError) as exc:
        raise FileAdapterError(f"{directory}: not a usable directory name ({exc})") from None
    if not os.path.isdir(root):
        raise FileAdapterError(f"{directory}: not a directory")
    return root


def read_manifest(directory: Path) -> tuple[dict, Path]:
    """Parsed manifest and its path; FileAdapterError if missing, unsafe or malformed."""
    directory = Path(directory)
    root = _root(directory)
    for name in MANIFEST_NAMES:
        p = directory / name
        if not os.path.lexists(os.path.join(root, name)):  # a direct child: inside
            continue
        fh, size = open_inside(root, name, str(directory))
        with fh:
            if size > MAX_MANIFEST_BYTES:
                raise FileAdapterError(f"{p}: {size} bytes (a manifest may have at most "
                                       f"{MAX_MANIFEST_BYTES})")
            raw = fh.read(size + 1)
        data = _parse_manifest(raw, name, str(p))
        break
    else:
        raise FileAdapterError(f"{directory}: no {' or '.join(MANIFEST_NAMES)}")
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise FileAdapterError(f"{p}: 'format' must be {FORMAT!r}, got "
                               f"{show(got) if isinstance(got, str) else got!r:.80}")
    for key in ("implementation", "version"):
        if data.get(key) is not None:
            _check_name(data[key], f"{p}: {key!r}", numbers=key == "version")
    meshes = data.get("meshes")
    if not isinstance(meshes, list) or not meshes:
        raise FileAdapterError(f"{p}: 'meshes' must be a non-empty list")
    for i, m in enumerate(meshes):
        where = f"{p}: meshes[{i}]"
        if not isinstance(m, dict):
            raise FileAdapterError(f"{where}: not a table")
        for key in ("name", "vertices", "faces", "operators"):
            if key not in m:
                raise FileAdapterError(f"{where}: missing {key!r}")
        _check_name(m["name"], f"{where}.name", numbers=True)
        _entry_file(m["vertices"], f"{where}.vertices", {"file", "sha256", "note"})
        faces = _entry_file(m["faces"], f"{where}.faces", {"file", "sha256", "note",
                                                           "index_base"})
        base = faces.get("index_base", 0)
        if isinstance(base, bool) or base not in (0, 1):
            raise FileAdapterError(f"{where}.faces: index_base must be 0 or 1, got "
                                   f"{base!r:.40}")
        if not isinstance(m["operators"], dict):
            raise FileAdapterError(f"{where}.operators: not a table")
        for op, entry in m["operators"].items():
            _validate_entry(f"{where}.operators[{show(op)}]", op, entry)
    return data, p


def _validate_entry(where: str, op: str, entry) -> None:
    if op in _NOT_FILES:
        raise FileAdapterError(f"{where}: {op} is a function of a field the suite supplies; "
                               "it cannot be given as a file (leave it out)")
    if op not in ALL_FILE_OPERATORS:
        raise FileAdapterError(f"{where}: unknown operator name{registry.suggest(op)} "
                               "(canonical names: docs/protocol.md)")
    if not isinstance(entry, dict):
        raise FileAdapterError(f"{where}: must be a table with 'file' or 'value'")
    if op in INTEGER_OPERATORS:
        v = entry.get("value")
        if isinstance(v, bool) or not isinstance(v, int):
            shown = v if isinstance(v, (int, float)) else type(v).__name__
            raise FileAdapterError(f"{where}: integer operator needs an integer 'value', got "
                                   f"{shown!r:.40}")
        return
    if not isinstance(entry.get("file"), str):
        raise FileAdapterError(f"{where}: needs a 'file' (.mtx or .npz)")
    check_lexically(entry["file"], where)
    if not entry["file"].endswith((".mtx", ".npz")):
        raise FileAdapterError(f"{where}: file {show(entry['file'])} is neither .mtx nor .npz")
    _check_sha(entry, where)
    for key, (ops, allowed, _) in CONVENTIONS.items():
        if key in entry:
            if op not in ops:
                raise FileAdapterError(f"{where}: convention {key!r} applies only to {ops}")
            if entry[key] not in allowed:
                raise FileAdapterError(f"{where}: {key}={show(str(entry[key]))}; allowed: "
                                       f"{allowed}")
    unknown = set(entry) - {"file", "sha256", "note", *CONVENTIONS}
    if unknown:
        raise FileAdapterError(f"{where}: unknown keys {sorted(map(show, unknown))}")


# ---------------------------------------------------------------------------- reading files
@dataclass(frozen=True)
class _Want:
    """What a file must hold, known before it is read.

    ``shape``: the exact (rows, cols) of an operator (a vector of n as (n, 1); an ``.npz``
    may also give it as (n,)); or None for vertex/face arrays, which need ``cols`` columns
    and at most :data:`MAX_MESH_ELEMENTS` rows. ``nnz``: the entries expected (bounds what
    is stored, see :data:`MAX_INFLATION`); ``complex_ok``: complex values are allowed.
    """

    what: str
    shape: tuple[int, int] | None = None
    cols: int | None = None
    nnz: int | None = None
    complex_ok: bool = False
    densify: bool = False  # sparse storage is expanded to a dense array (vertices, faces)

    def check(self, shape: tuple[int, int], stored: int, dense: bool, where: str) -> None:
        if self.shape is not None:
            if tuple(shape) != self.shape:
                exp = (f"{self.shape} (or ({self.shape[0]},))" if self.shape[1] == 1
                       else f"{self.shape}")
                raise FileAdapterError(f"{where}: shape {tuple(shape)}, expected {exp} for "
                                       f"{self.what} (checked before reading the data)")
        else:
            rows, cols = shape
            if self.cols is not None and cols != self.cols:
                raise FileAdapterError(f"{where}: {self.what} must have {self.cols} columns, "
                                       f"the file declares {cols}")
            if rows > MAX_MESH_ELEMENTS:
                raise FileAdapterError(f"{where}: {rows} rows of {self.what} declared; at most "
                                       f"{MAX_MESH_ELEMENTS} (MAX_MESH_ELEMENTS)")
            if not dense and stored > rows * cols:
                raise FileAdapterError(f"{where}: {stored} entries for a {rows} x {cols} "
                                       "array (some are duplicates)")
            if self.densify and not dense and \
                    rows * cols > MAX_INFLATION * stored + SLACK_ENTRIES:
                raise FileAdapterError(
                    f"{where}: a {rows} x {cols} array stored as {stored} sparse entries: "
                    f"store {self.what} as a dense array")
        if self.nnz is not None:
            cap = MAX_INFLATION * self.nnz + SLACK_ENTRIES
            if stored > cap:
                how = "dense (array) storage of" if dense else "entries for"
                raise FileAdapterError(
                    f"{where}: {stored} {how} {self.what}, whose {self.shape[0]} x "
                    f"{self.shape[1]} canonical form has about {self.nnz} entries; at most "
                    f"{cap} are read ({MAX_INFLATION} x + {SLACK_ENTRIES})"
                    + ("; write it in coordinate (sparse) format" if dense else ""))

    def dtype_ok(self, kind: str, where: str) -> None:
        if kind == "c" and not self.complex_ok:
            raise FileAdapterError(f"{where}: complex values for a real operator"
                                   if self.shape is not None else
                                   f"{where}: complex values; {self.what} must be real")
        if kind not in "biufc":
            raise FileAdapterError(f"{where}: dtype kind {kind!r}; numbers expected")


def _verify_sha(fh, sha: str | None, where: str) -> None:
    """Compare with the manifest's checksum (never printing either)."""
    if sha is not None and _sha256_stream(fh) != sha.lower():
        raise FileAdapterError(f"sha256 mismatch for {where}")


def _load(root: str, entry: dict, key: str, want: _Want):
    """Read the file of manifest ``entry`` (named ``key`` in messages) as ``want`` says:
    a csr_matrix for sparse storage, else an ndarray."""
    rel = entry["file"]
    where = f"{key} ({show(rel)})"
    fh, size = open_inside(root, rel, key)
    with fh:
        if rel.endswith(".mtx"):
            h = _mtx.read_header(fh, where)
            want.check(h.shape, h.entries, h.dense, where)
            want.dtype_ok({"real": "f", "integer": "i", "complex": "c"}[h.field], where)
            _mtx.check_size(h, size, where)
            _verify_sha(fh, entry.get("sha256"), where)
            fh.seek(h.header_bytes)
            A = _mtx.read_body(fh, h, where)
            return A if h.dense else sp.csr_matrix(A)
        return _load_npz(fh, entry, key, where, want)


def _npz_shape(ar: _npz.Archive, where: str) -> tuple[int, int]:
    m = ar.member("shape")
    if m.dtype.kind not in "iu" or m.shape != (2,):
        raise FileAdapterError(f"{where}: 'shape' must be 2 integers")
    r, c = (int(x) for x in ar.read("shape"))
    if r < 0 or c < 0:
        raise FileAdapterError(f"{where}: negative 'shape'")
    return r, c


def _vector_1d(ar: _npz.Archive, key: str, n: int | None, where: str, *, integer: bool):
    m = ar.member(key)
    if len(m.shape) != 1 or (n is not None and m.shape[0] != n):
        raise FileAdapterError(f"{where}: member {key!r} has shape {m.shape}, expected "
                               f"({'nnz' if n is None else n},)")
    if integer and m.dtype.kind not in "iu":
        raise FileAdapterError(f"{where}: member {key!r} must hold integers")
    return m


def _inflation_ok(m: _npz.Member, want: _Want, where: str) -> None:
    """Refuse a member whose size is not bounded by an expectation and that inflates more
    than :data:`MAX_COMPRESSION_RATIO`."""
    if want.nnz is None and m.size > max(MAX_COMPRESSION_RATIO * m.compressed,
                                         COMPRESSION_FLOOR):
        raise FileAdapterError(
            f"{where}: member {m.key!r}: {m.compressed} compressed bytes inflate to {m.size} "
            f"(more than {MAX_COMPRESSION_RATIO}:1); refused as a possible zip bomb: store "
            f"{want.what} uncompressed (numpy.savez) or as .mtx")


def _load_npz(fh, entry: dict, key: str, where: str, want: _Want):
    ar = _npz.Archive(fh, where)
    keys = ar.keys()
    if "array" in keys:
        m = ar.member("array")
        shape = m.shape
        if len(shape) == 1 and want.shape is not None and want.shape[1] == 1:
            shape = (shape[0], 1)
        if len(shape) != 2:
            raise FileAdapterError(f"{where}: 'array' has shape {m.shape}; a matrix or "
                                   "vector expected")
        want.check(shape, shape[0] * shape[1], True, where)
        want.dtype_ok(m.dtype.kind, where)
        _inflation_ok(m, want, where)
        _verify_sha(fh, entry.get("sha256"), where)
        return np.asarray(ar.read("array")).reshape(shape)
    if {"data", "indices", "indptr", "shape"} <= keys:
        fmt = "csr"
        if "format" in keys:
            fm = ar.member("format")
            if fm.dtype.kind not in "SU" or fm.shape != () or fm.nbytes > 64:
                raise FileAdapterError(f"{where}: 'format' must be a short string")
            raw = ar.read("format").item()
            fmt = raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)
            if fmt not in ("csr", "csc"):
                raise FileAdapterError(f"{where}: sparse format {show(fmt, 20)}; expected csr "
                                       "or csc")
        shape = _npz_shape(ar, where)
        data = _vector_1d(ar, "data", None, where, integer=False)
        nnz = data.shape[0]
        want.check(shape, nnz, False, where)
        want.dtype_ok(data.dtype.kind, where)
        major = shape[0] if fmt == "csr" else shape[1]
        for m in (data, _vector_1d(ar, "indices", nnz, where, integer=True),
                  _vector_1d(ar, "indptr", major + 1, where, integer=True)):
            _inflation_ok(m, want, where)
        _verify_sha(fh, entry.get("sha256"), where)
        indptr = ar.read("indptr").astype(np.int64)
        indices = ar.read("indices").astype(np.int64)
        if indptr[0] != 0 or indptr[-1] != nnz or np.any(np.diff(indptr) < 0):
            raise FileAdapterError(f"{where}: 'indptr' must start at 0, never decrease and "
                                   f"end at nnz = {nnz}")
        majors = np.repeat(np.arange(major, dtype=np.int64), np.diff(indptr))
        r, c = (majors, indices) if fmt == "csr" else (indices, majors)
        return _coo_checked(r, c, ar.read("data"), shape, where)
    if {"row", "col", "data", "shape"} <= keys:
        shape = _npz_shape(ar, where)
        data = _vector_1d(ar, "data", None, where, integer=False)
        nnz = data.shape[0]
        want.check(shape, nnz, False, where)
        want.dtype_ok(data.dtype.kind, where)
        for m in (data, _vector_1d(ar, "row", nnz, where, integer=True),
                  _vector_1d(ar, "col", nnz, where, integer=True)):
            _inflation_ok(m, want, where)
        _verify_sha(fh, entry.get("sha256"), where)
        return _coo_checked(ar.read("row").astype(np.int64), ar.read("col").astype(np.int64),
                            ar.read("data"), shape, where)
    raise FileAdapterError(f"{where}: .npz needs 'array', or csr/csc ('data', 'indices', "
                           f"'indptr', 'shape') or coo ('row', 'col', 'data', 'shape'); "
                           f"has {sorted(map(show, keys))[:10]}")


def _coo_checked(r, c, v, shape, where: str) -> sp.csr_matrix:
    """csr_matrix of the triplets after checking indices are in range and unique."""
    rows, cols = shape
    for idx, n, what in ((r, rows, "row"), (c, cols, "column")):
        bad = np.flatnonzero((idx < 0) | (idx >= n))
        if bad.size:
            raise FileAdapterError(f"{where}: entry {bad[0]} has {what} index {idx[bad[0]]} "
                                   f"outside 0..{n - 1}")
    key = r * np.int64(max(cols, 1)) + c
    order = np.argsort(key, kind="stable")
    same = np.flatnonzero(key[order][1:] == key[order][:-1])
    if same.size:
        a = order[same[0]]
        raise FileAdapterError(f"{where}: entry ({r[a]}, {c[a]}) (0-based) is stored twice; "
                               "duplicates would be summed, store each entry once")
    return sp.csr_matrix((np.asarray(v), (r, c)), shape=shape)


def load_array(path: Path, sha256: str | None = None):
    """Read ``path`` (.mtx or .npz, no pickle): a csr_matrix for sparse data, else an ndarray.

    The file is read with the same strict readers, its path confined to its own directory;
    with no expected shape, rows are bounded by :data:`MAX_MESH_ELEMENTS` and compressed
    members by :data:`MAX_COMPRESSION_RATIO`."""
    path = Path(path)
    if not path.name.endswith((".mtx", ".npz")):
        raise FileAdapterError(f"{path}: neither .mtx nor .npz")
    entry = {"file": path.name, **({"sha256": sha256} if sha256 is not None else {})}
    _check_sha(entry, str(path))
    want = _Want(path.name, complex_ok=True)
    return _load(_root(path.parent), entry, str(path), want)


def expected_shape(op: str, nV: int, nF: int, nE: int) -> tuple[int, ...]:
    """Canonical shape of ``op`` (vectors as (n,)), from the operator registry."""
    return registry.shape(op, nV, nF, nE)


class _MeshTopo:
    """Index structures of one mesh used for pattern validation (built on first need)."""

    def __init__(self, F: np.ndarray, nV: int):
        self.F, self.nV, self.nF = F, nV, len(F)
        self.E = canonical_edges(F)
        self.nE = len(self.E)
        n = np.int64(max(nV, 1))
        keys = self.E[:, 0] * n + self.E[:, 1]
        he = np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 2), axis=1)
        self.face_edges = np.searchsorted(keys, he[:, 0] * n + he[:, 1]).reshape(-1, 3)

    def expected_nnz(self, op: str) -> int:
        """Entries of ``op`` in canonical form: its sparsity pattern's size (an upper bound),
        or its dense size when it has no pattern."""
        nV, nF, nE = self.nV, self.nF, self.nE
        shape = expected_shape(op, nV, nF, nE)
        if len(shape) == 1 or op in _DIAGONAL:
            return shape[0]
        if op in _VERTEX_ADJ:
            return nV + 2 * nE
        if op in ("face_gradient", "cr_gradient", "cr_laplacian"):
            return 9 * nF
        if op == "dec_d0":
            return 2 * nE
        if op == "dec_d1":
            return 3 * nF
        return shape[0] * shape[1]

    def allowed(self, op: str) -> sp.csr_matrix | None:
        nV, nF, nE, F, E = self.nV, self.nF, self.nE, self.F, self.E
        ones = lambda k: np.ones(k, dtype=np.int8)  # noqa: E731
        if op in _DIAGONAL:
            n = expected_shape(op, nV, nF, nE)[0]
            return sp.identity(n, dtype=np.int8, format="csr")
        if op in _VERTEX_ADJ:
            r = np.concatenate([E[:, 0], E[:, 1], np.arange(nV)])
            c = np.concatenate([E[:, 1], E[:, 0], np.arange(nV)])
            return sp.csr_matrix((ones(len(r)), (r, c)), shape=(nV, nV))
        if op == "face_gradient":
            rows = np.repeat(np.arange(3 * nF), 3)
            cols = np.repeat(F, 3, axis=0).ravel()
            return sp.csr_matrix((ones(len(rows)), (rows, cols)), shape=(3 * nF, nV))
        if op == "cr_gradient":
            rows = np.repeat(np.arange(3 * nF), 3)
            cols = np.repeat(self.face_edges, 3, axis=0).ravel()
            return sp.csr_matrix((ones(len(rows)), (rows, cols)), shape=(3 * nF, nE))
        if op == "cr_laplacian":
            fe = self.face_edges
            r, c = np.repeat(fe, 3, axis=1).ravel(), np.tile(fe, (1, 3)).ravel()
            return sp.csr_matrix((ones(len(r)), (r, c)), shape=(nE, nE))
        if op == "dec_d0":
            rows = np.repeat(np.arange(nE), 2)
            return sp.csr_matrix((ones(2 * nE), (rows, E.ravel())), shape=(nE, nV))
        if op == "dec_d1":
            rows = np.repeat(np.arange(nF), 3)
            return sp.csr_matrix((ones(3 * nF), (rows, self.face_edges.ravel())),
                                 shape=(nF, nE))
        return None


def validate_operator(op: str, A, path: Path, topo: _MeshTopo):
    """Check shape, dtype, finiteness and sparsity pattern of ``A`` (as loaded from ``path``);
    return it in canonical type (csr float64/complex128 matrix, float64/int64 vector)."""
    shape = expected_shape(op, topo.nV, topo.nF, topo.nE)
    where = f"{path} ({op})"
    if len(shape) == 1:
        if sp.issparse(A):
            A = A.toarray()
        A = np.asarray(A)
        if A.ndim == 2 and A.shape[1] == 1:
            A = A[:, 0]
        if A.shape != shape:
            raise FileAdapterError(f"{where}: shape {A.shape}, expected {shape} (or {shape[0]}x1)")
        if registry.lookup(op).dtype == "int64":
            if np.iscomplexobj(A) or not np.issubdtype(A.dtype, np.number):
                raise FileAdapterError(f"{where}: dtype {A.dtype}, expected integers")
            if not np.issubdtype(A.dtype, np.integer):
                ok = np.isfinite(A) & (A == np.round(A)) & (np.abs(A) < 2.0 ** 62)
                if not ok.all():
                    k = int(np.flatnonzero(~ok)[0])
                    raise FileAdapterError(f"{where}: dtype {A.dtype}, expected integers "
                                           f"(index {k} is not one)")
            elif A.dtype == np.uint64 and A.size and A.max() > np.iinfo(np.int64).max:
                raise FileAdapterError(f"{where}: integers beyond int64")
            return A.astype(np.int64)
        if np.iscomplexobj(A):
            raise FileAdapterError(f"{where}: complex values for a real operator")
        A = A.astype(np.float64)
        bad = np.flatnonzero(~np.isfinite(A) & ~(np.isnan(A) & registry.lookup(op).allow_nan))
        if bad.size:
            raise FileAdapterError(f"{where}: non-finite value {A[bad[0]]} at index {bad[0]}")
        return A
    if not sp.issparse(A):
        A = sp.csr_matrix(np.asarray(A))
    A = sp.csr_matrix(A)
    if A.shape != shape:
        raise FileAdapterError(f"{where}: shape {A.shape}, expected {shape} "
                               f"(nV={topo.nV}, nF={topo.nF}, nE={topo.nE})")
    if registry.lookup(op).dtype == "complex128":
        if not (np.issubdtype(A.dtype, np.complexfloating) or np.issubdtype(A.dtype, np.floating)):
            raise FileAdapterError(f"{where}: dtype {A.dtype}, expected complex")
        A = A.astype(np.complex128)
    else:
        if np.issubdtype(A.dtype, np.complexfloating):
            raise FileAdapterError(f"{where}: complex values for a real operator")
        if not (np.issubdtype(A.dtype, np.floating) or np.issubdtype(A.dtype, np.integer)):
            raise FileAdapterError(f"{where}: dtype {A.dtype}, expected float64")
        if A.dtype != np.float64 and np.issubdtype(A.dtype, np.floating):
            raise FileAdapterError(f"{where}: dtype {A.dtype}; float64 required (parity is "
                                   "tested to ~1e-12)")
        A = A.astype(np.float64)
    finite = np.isfinite(A.data)
    if not finite.all():
        k = int(np.flatnonzero(~finite)[0])
        row = int(np.searchsorted(A.indptr, k, side="right") - 1)
        raise FileAdapterError(f"{where}: non-finite value {A.data[k]} at "
                               f"({row}, {A.indices[k]}) (0-based)")
    P = topo.allowed(op)
    if P is not None:
        P = sp.csr_matrix(P)
        P.sum_duplicates()
        P.data[:] = 1  # a 0/1 mask (duplicates were summed)
        S = A.copy()
        S.eliminate_zeros()
        S.data = np.ones_like(S.data, dtype=np.int8)
        outside = S - S.multiply(P)
        outside.eliminate_zeros()
        if outside.nnz:
            r, c = outside.nonzero()
            raise FileAdapterError(
                f"{where}: {outside.nnz} entries outside the sparsity pattern of {op} "
                f"(first at ({r[0]}, {c[0]}), 0-based); {_pattern_rule(op)}")
    return A


def _pattern_rule(op: str) -> str:
    if op in _DIAGONAL:
        return "the operator is diagonal"
    if op in _VERTEX_ADJ:
        return "entries only on the diagonal and between vertices sharing an edge"
    return {"face_gradient": "row 3f+c may only use the vertices of face f (layout "
                             "'interleaved'; declare layout='blocks' for c*nF+f rows)",
            "cr_gradient": "row 3f+c may only use the canonical edges of face f",
            "cr_laplacian": "entries only between edges of a common face",
            "dec_d0": "row e = (i, j) may only use vertices i and j",
            "dec_d1": "row f may only use the canonical edges of face f"}.get(op, "")


class _Mesh:
    def __init__(self, entry: dict, root: str, where: str):
        self.name = str(entry["name"])
        self.root, self.where, self.entry = root, where, entry
        ve = _entry_file(entry["vertices"], where + ".vertices", {"file", "sha256", "note"})
        fe = _entry_file(entry["faces"], where + ".faces",
                         {"file", "sha256", "note", "index_base"})
        self.ops: dict = entry["operators"]
        for op, e in self.ops.items():  # every path resolved now: an escape fails up front
            if op not in INTEGER_OPERATORS:
                resolve_inside(root, e["file"], f"{where}.operators[{show(op)}]")
        V = _load(root, ve, where + ".vertices", _Want("vertices", cols=3, densify=True))
        F = _load(root, fe, where + ".faces", _Want("faces", cols=3, densify=True))
        V = V.toarray() if sp.issparse(V) else np.asarray(V)
        F = F.toarray() if sp.issparse(F) else np.asarray(F)
        if np.iscomplexobj(V):
            raise FileAdapterError(f"{where}.vertices: complex coordinates; vertices must "
                                   "be real")
        if V.ndim != 2 or V.shape[1] != 3 or V.dtype.kind not in "iuf":
            raise FileAdapterError(f"{where}.vertices: shape {V.shape} dtype {V.dtype}; "
                                   "expected (nV, 3) real")
        V = V.astype(np.float64)
        bad = np.flatnonzero(~np.isfinite(V).all(axis=1))
        if bad.size:
            raise FileAdapterError(f"{where}.vertices: non-finite coordinates (first at "
                                   f"vertex {bad[0]}, 0-based)")
        if F.ndim != 2 or F.shape[1] != 3 or F.dtype.kind not in "iu":
            raise FileAdapterError(f"{where}.faces: shape {F.shape} dtype {F.dtype}; "
                                   "expected (nF, 3) integers")
        if F.dtype == np.uint64 and F.size and F.max() > np.iinfo(np.int64).max:
            raise FileAdapterError(f"{where}.faces: indices beyond int64")
        base = fe.get("index_base", 0)
        F = F.astype(np.int64) - base
        out = np.flatnonzero(((F < 0) | (F >= len(V))).any(axis=1))
        if out.size:
            raise FileAdapterError(f"{where}.faces: face {out[0]} (0-based) has indices "
                                   f"outside {base}..{len(V) - 1 + base} (index_base {base}, "
                                   f"{len(V)} vertices)")
        self.V, self.F = V, F
        self.topo = _MeshTopo(F, len(V))
        self.cache: dict[str, object] = {}

    def key(self):
        return _key(self.V, self.F)

    def want(self, op: str) -> _Want:
        t = self.topo
        shape = expected_shape(op, t.nV, t.nF, t.nE)
        return _Want(op, shape if len(shape) == 2 else (shape[0], 1), nnz=t.expected_nnz(op),
                     complex_ok=op in _COMPLEX)

    def get(self, op: str):
        if op in self.cache:
            return self.cache[op]
        e = self.ops[op]
        if op in INTEGER_OPERATORS:
            return int(e["value"])
        key = f"{self.where}.operators[{show(op)}]"
        A = _load(self.root, e, key, self.want(op))
        nF = self.topo.nF
        if e.get("layout", "interleaved") == "blocks" and A.shape[0] == 3 * nF:
            # file row c nF + f is canonical row 3f + c (before the pattern is validated)
            perm = (np.arange(3 * nF).reshape(nF, 3) % 3) * nF + np.arange(nF)[:, None]
            A = sp.csr_matrix(A)[perm.ravel()]
        A = validate_operator(op, A, f"{key} ({show(e['file'])})", self.topo)
        if e.get("sign", "positive") == "negative":
            A = -A
        self.cache = {op: A}  # hold one operator at a time per mesh (large exports)
        return A


def _key(V: np.ndarray, F: np.ndarray):
    F = np.ascontiguousarray(F, dtype=np.int64)
    return (len(V), len(F), hashlib.sha256(F.tobytes()).hexdigest())


def _as_input_error(exc: BaseException, where: str) -> FileAdapterError:
    """A last line of defence: an exhausted resource while reading the directory is still a
    malformed-input error, not a crash (the limits above are meant to make it unreachable)."""
    return FileAdapterError(f"{where}: reading the directory exhausted "
                            f"{'memory' if isinstance(exc, MemoryError) else 'the stack'}")


class FileAdapter(Implementation):
    """Operators read from a directory (see module docstring). ``name`` is ``file:<impl>``.

    Construction reads the manifest, resolves every path (all must stay inside the
    directory) and loads the meshes; operators are loaded when first used, or all at once
    by :meth:`validate_all` (which the CLI calls before any check runs)."""

    def __init__(self, directory: Path):
        self.directory = Path(directory)
        try:
            self._read(_root(self.directory))
        except (MemoryError, RecursionError) as exc:
            raise _as_input_error(exc, str(self.directory)) from None

    def _read(self, root: str) -> None:
        data, self.manifest_path = read_manifest(self.directory)
        impl = str(data.get("implementation") or self.directory.name)
        self.name = f"file:{impl}"  # never equal to a built-in name (parity caches by name)
        self.description = f"operators read from {self.directory}"
        self._version = str(data.get("version", "unknown"))
        self.meshes: list[_Mesh] = []
        self._by_key: dict = {}
        for i, m in enumerate(data["meshes"]):
            where = f"{self.manifest_path}: meshes[{i}] ({show(str(m['name']), 60)})"
            mesh = _Mesh(m, root, where)
            if mesh.key() in self._by_key:
                raise FileAdapterError(f"{where}: the same faces as mesh "
                                       f"{show(self._by_key[mesh.key()].name, 60)}")
            self.meshes.append(mesh)
            self._by_key[mesh.key()] = mesh
        provides = set().union(*(set(m.ops) for m in self.meshes))
        self.provides = frozenset(provides)
        self.unsupported_reasons = {op: f"{self.directory} gives no {op} file"
                                    for op in ALL_FILE_OPERATORS if op not in provides}

    def validate_all(self) -> int:
        """Load and validate every operator file of every mesh, one at a time; return how
        many were checked. Raises one FileAdapterError listing every invalid file."""
        problems, n = [], 0
        try:
            for m in self.meshes:
                for op in m.ops:
                    if op in INTEGER_OPERATORS:
                        continue
                    try:
                        m.get(op)
                        n += 1
                    except FileAdapterError as exc:
                        problems.append(str(exc))
                m.cache = {}
        except (MemoryError, RecursionError) as exc:
            raise _as_input_error(exc, str(self.directory)) from None
        if problems:
            shown = "\n  ".join(problems[:20])
            more = f"\n  ... and {len(problems) - 20} more" if len(problems) > 20 else ""
            raise FileAdapterError(f"{self.directory}: {len(problems)} invalid operator "
                                   f"file{'s' if len(problems) > 1 else ''}:\n  {shown}{more}")
        return n

    @property
    def version(self) -> str:
        return self._version

    def _mesh(self, V, F, op: str) -> _Mesh:
        m = self._by_key.get(_key(V, F))
        if m is None:
            raise UnsupportedOperator(self.name, op, f"{self.directory} has no mesh with "
                                      f"nV={len(V)}, nF={len(F)} and these faces")
        if m.V.shape != V.shape or np.abs(m.V - V).max() > 4 * np.finfo(float).eps * max(
                1.0, float(np.abs(V).max())):
            raise AdapterOutputError(f"{self.manifest_path}: mesh {m.name!r} has the faces of "
                                     "the queried mesh but different vertex positions")
        if op not in m.ops:
            raise UnsupportedOperator(self.name, op, f"{self.directory} gives no {op} for "
                                      f"mesh {m.name!r}")
        return m

    def _get(self, op, V, F):
        return self._mesh(V, F, op).get(op)

    # canonical operators -------------------------------------------------------------------
    def cotan_laplacian(self, V, F):
        return self._get("cotan_laplacian", V, F)

    def mass_matrix(self, V, F, kind):
        return self._get(mass_key(kind), V, F)

    def angle_defect(self, V, F):
        return self._get("angle_defect", V, F)

    def euler_characteristic(self, V, F):
        return self._get("euler_characteristic", V, F)

    def genus(self, V, F):
        return self._get("genus", V, F)

    def n_boundary_loops(self, V, F):
        return self._get("n_boundary_loops", V, F)

    def n_components(self, V, F):
        return self._get("n_components", V, F)

    def face_gradient(self, V, F):
        return self._get("face_gradient", V, F)

    def cr_gradient(self, V, F):
        return self._get("cr_gradient", V, F)

    def cr_laplacian(self, V, F):
        return self._get("cr_laplacian", V, F)

    def cr_mass_matrix(self, V, F):
        return self._get("cr_mass_matrix", V, F)

    def vertex_operator(self, V, F, name, n):
        op = name if n is None else f"vertex_{name}[n={n}]"
        return self._get(op, V, F)

    def face_connection_operator(self, V, F, name, n):
        op = registry.name(f"face_{name}", **({} if n is None else {"n": n}))
        return self._get(op, V, F)

    # DEC operators (verification.adapters.dec) ----------------------------------------------
    def dec_d0(self, V, F):
        return self._get("dec_d0", V, F)

    def dec_d1(self, V, F):
        return self._get("dec_d1", V, F)

    def dec_star0(self, V, F, kind):
        return self._get(f"dec_star0[{kind}]", V, F)

    def dec_star1(self, V, F, kind):
        return self._get(f"dec_star1[{kind}]", V, F)

    def dec_star2(self, V, F):
        return self._get("dec_star2", V, F)


__all__ = ["ALL_FILE_OPERATORS", "CONVENTIONS", "FORMAT", "MAX_COMPRESSION_RATIO",
           "MAX_INFLATION", "MAX_MANIFEST_BYTES", "MAX_MANIFEST_DEPTH", "MAX_MESH_ELEMENTS",
           "FileAdapter", "FileAdapterError", "expected_shape", "file_name", "load_array",
           "read_manifest", "sha256_file", "validate_operator"]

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
canonical, e.g. edge functions in canonical edge order). ``sha256`` is optional; when present
it is verified.

Loading never unpickles (``np.load(..., allow_pickle=False)``). Every operator is validated
when first used: file present, checksum, shape (from the mesh sizes), dtype (real operators
float64 or exact integers; vertex-bundle operators real or complex), all entries finite, and
the sparsity pattern (e.g. a Laplacian may only couple vertices that share an edge, a diagonal
mass must be diagonal). A violation raises :class:`FileAdapterError` naming the file, the
operator and the first offending entry; the check that asked fails with that message.

Operators are looked up by mesh: a queried ``(V, F)`` must equal a manifest mesh (``F``
exactly, ``V`` to 4 ulp of max|V|). A mesh not in the directory, or an operator the directory
does not give for that mesh, raises :class:`UnsupportedOperator` (reported as *skipped*: "not
provided", never a pass).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import scipy.io as sio
import scipy.sparse as sp

from ..errors import AdapterOutputError, UnsupportedOperator, VerificationError
from .base import (
    INTEGER_OPERATORS,
    VERTEX_OPERATORS,
    Implementation,
    canonical_edges,
    mass_key,
)

FORMAT = "refimpl-operators/1"
MANIFEST_NAMES = ("manifest.json", "manifest.toml")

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
_COMPLEX = {o for o in VERTEX_OPERATORS if not o.startswith("vertex_smoothest")
            and o != "vertex_face_curvature"}


class FileAdapterError(VerificationError):
    """The directory, its manifest or one of its files is malformed (says which and where)."""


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


def read_manifest(directory: Path) -> tuple[dict, Path]:
    """Parsed manifest and its path; FileAdapterError if missing or malformed."""
    directory = Path(directory)
    if not directory.is_dir():
        raise FileAdapterError(f"{directory}: not a directory")
    for name in MANIFEST_NAMES:
        p = directory / name
        if p.is_file():
            try:
                if name.endswith(".json"):
                    data = json.loads(p.read_text(encoding="utf-8"))
                else:
                    import tomllib

                    data = tomllib.loads(p.read_text(encoding="utf-8"))
            except (ValueError, UnicodeDecodeError) as exc:
                raise FileAdapterError(f"{p}: cannot parse: {exc}") from exc
            break
    else:
        raise FileAdapterError(f"{directory}: no {' or '.join(MANIFEST_NAMES)}")
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise FileAdapterError(f"{p}: 'format' must be {FORMAT!r}, got "
                               f"{data.get('format') if isinstance(data, dict) else data!r}")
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
        if not isinstance(m["operators"], dict):
            raise FileAdapterError(f"{where}.operators: not a table")
        for op, entry in m["operators"].items():
            _validate_entry(f"{where}.operators[{op!r}]", op, entry)
    return data, p


def _validate_entry(where: str, op: str, entry) -> None:
    if op not in ALL_FILE_OPERATORS:
        raise FileAdapterError(f"{where}: unknown operator name{registry.suggest(op)} "
                               "(canonical names: docs/protocol.md)")
    if not isinstance(entry, dict):
        raise FileAdapterError(f"{where}: must be a table with 'file' or 'value'")
    if op in INTEGER_OPERATORS:
        v = entry.get("value")
        if isinstance(v, bool) or not isinstance(v, int):
            raise FileAdapterError(f"{where}: integer operator needs an integer 'value', got {v!r}")
        return
    if not isinstance(entry.get("file"), str):
        raise FileAdapterError(f"{where}: needs a 'file' (.mtx or .npz)")
    if not entry["file"].endswith((".mtx", ".npz")):
        raise FileAdapterError(f"{where}: file {entry['file']!r} is neither .mtx nor .npz")
    for key, (ops, allowed, _) in CONVENTIONS.items():
        if key in entry:
            if op not in ops:
                raise FileAdapterError(f"{where}: convention {key!r} applies only to {ops}")
            if entry[key] not in allowed:
                raise FileAdapterError(f"{where}: {key}={entry[key]!r}; allowed: {allowed}")
    unknown = set(entry) - {"file", "sha256", "note", *CONVENTIONS}
    if unknown:
        raise FileAdapterError(f"{where}: unknown keys {sorted(unknown)}")


def load_array(path: Path, sha256: str | None = None):
    """Read ``path`` (.mtx or .npz, no pickle): a csr_matrix for sparse data, else an ndarray."""
    if not path.is_file():
        raise FileAdapterError(f"{path}: file not found")
    if sha256 is not None:
        got = sha256_file(path)
        if got != sha256:
            raise FileAdapterError(f"{path}: sha256 {got} does not match the manifest's {sha256}")
    if path.suffix == ".mtx":
        try:
            A = sio.mmread(path)
        except Exception as exc:  # noqa: BLE001  (any parse error is a malformed file)
            raise FileAdapterError(f"{path}: not a valid Matrix Market file: {exc}") from exc
        return sp.csr_matrix(A) if sp.issparse(A) else np.asarray(A)
    try:
        with np.load(path, allow_pickle=False) as z:
            keys = set(z.files)
            if "array" in keys:
                return np.asarray(z["array"])
            if {"data", "indices", "indptr", "shape"} <= keys:
                fmt = z["format"].item() if "format" in keys else b"csr"
                fmt = fmt.decode() if isinstance(fmt, bytes) else str(fmt)
                cls = {"csr": sp.csr_matrix, "csc": sp.csc_matrix}.get(fmt)
                if cls is None:
                    raise FileAdapterError(f"{path}: sparse format {fmt!r}; expected csr or csc")
                return sp.csr_matrix(cls((z["data"], z["indices"], z["indptr"]),
                                         shape=tuple(int(s) for s in z["shape"])))
            if {"row", "col", "data", "shape"} <= keys:
                return sp.csr_matrix((z["data"], (z["row"], z["col"])),
                                     shape=tuple(int(s) for s in z["shape"]))
    except FileAdapterError:
        raise
    except Exception as exc:  # noqa: BLE001  (pickled objects are refused here too)
        raise FileAdapterError(f"{path}: cannot read .npz without pickle: {exc}") from exc
    raise FileAdapterError(f"{path}: .npz needs 'array', or csr/csc ('data', 'indices', "
                           f"'indptr', 'shape') or coo ('row', 'col', 'data', 'shape'); "
                           f"has {sorted(keys)}")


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
            if not np.issubdtype(A.dtype, np.integer):
                if not (np.issubdtype(A.dtype, np.floating) and np.all(A == np.round(A))):
                    raise FileAdapterError(f"{where}: dtype {A.dtype}, expected integers")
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
    def __init__(self, entry: dict, root: Path, where: str):
        self.name = str(entry["name"])
        self.root, self.where, self.entry = root, where, entry
        V = load_array(root / _file(entry["vertices"], where + ".vertices"),
                       _sha(entry["vertices"]))
        F = load_array(root / _file(entry["faces"], where + ".faces"), _sha(entry["faces"]))
        V = V.toarray() if sp.issparse(V) else np.asarray(V)
        F = F.toarray() if sp.issparse(F) else np.asarray(F)
        if V.ndim != 2 or V.shape[1] != 3 or not np.issubdtype(V.dtype, np.number):
            raise FileAdapterError(f"{where}.vertices: shape {V.shape} dtype {V.dtype}; "
                                   "expected (nV, 3) real")
        if not np.isfinite(V).all():
            raise FileAdapterError(f"{where}.vertices: non-finite coordinates")
        if F.ndim != 2 or F.shape[1] != 3 or not np.issubdtype(F.dtype, np.integer):
            raise FileAdapterError(f"{where}.faces: shape {F.shape} dtype {F.dtype}; "
                                   "expected (nF, 3) integers")
        base = entry["faces"].get("index_base", 0) if isinstance(entry["faces"], dict) else 0
        if base not in (0, 1):
            raise FileAdapterError(f"{where}.faces: index_base must be 0 or 1, got {base!r}")
        F = F.astype(np.int64) - base
        if F.size and (F.min() < 0 or F.max() >= len(V)):
            raise FileAdapterError(f"{where}.faces: indices outside 0..{len(V) - 1} "
                                   f"after index_base {base}")
        self.V, self.F = V.astype(np.float64), F
        self.topo = _MeshTopo(F, len(V))
        self.ops: dict = entry["operators"]
        self.cache: dict[str, object] = {}

    def key(self):
        return _key(self.V, self.F)

    def get(self, op: str):
        if op in self.cache:
            return self.cache[op]
        e = self.ops[op]
        if op in INTEGER_OPERATORS:
            return int(e["value"])
        path = self.root / e["file"]
        A = load_array(path, e.get("sha256"))
        nF = self.topo.nF
        if e.get("layout", "interleaved") == "blocks" and A.shape[0] == 3 * nF:
            # file row c nF + f is canonical row 3f + c (before the pattern is validated)
            perm = (np.arange(3 * nF).reshape(nF, 3) % 3) * nF + np.arange(nF)[:, None]
            A = sp.csr_matrix(A)[perm.ravel()]
        A = validate_operator(op, A, path, self.topo)
        if e.get("sign", "positive") == "negative":
            A = -A
        self.cache = {op: A}  # hold one operator at a time per mesh (large exports)
        return A


def _file(e, where: str) -> str:
    if isinstance(e, str):
        return e
    if isinstance(e, dict) and isinstance(e.get("file"), str):
        return e["file"]
    raise FileAdapterError(f"{where}: needs a 'file'")


def _sha(e):
    return e.get("sha256") if isinstance(e, dict) else None


def _key(V: np.ndarray, F: np.ndarray):
    F = np.ascontiguousarray(F, dtype=np.int64)
    return (len(V), len(F), hashlib.sha256(F.tobytes()).hexdigest())


class FileAdapter(Implementation):
    """Operators read from a directory (see module docstring). ``name`` is ``file:<impl>``."""

    def __init__(self, directory: Path):
        self.directory = Path(directory)
        data, self.manifest_path = read_manifest(self.directory)
        impl = str(data.get("implementation") or self.directory.name)
        self.name = f"file:{impl}"  # never equal to a built-in name (parity caches by name)
        self.description = f"operators read from {self.directory}"
        self._version = str(data.get("version", "unknown"))
        self.meshes: list[_Mesh] = []
        self._by_key: dict = {}
        for i, m in enumerate(data["meshes"]):
            mesh = _Mesh(m, self.directory, f"{self.manifest_path}: meshes[{i}] ({m['name']})")
            self.meshes.append(mesh)
            self._by_key[mesh.key()] = mesh
        provides = set().union(*(set(m.ops) for m in self.meshes))
        self.provides = frozenset(provides)
        self.unsupported_reasons = {op: f"{self.directory} gives no {op} file"
                                    for op in ALL_FILE_OPERATORS if op not in provides}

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


__all__ = ["ALL_FILE_OPERATORS", "CONVENTIONS", "FORMAT", "FileAdapter", "FileAdapterError",
           "file_name", "load_array", "read_manifest", "sha256_file", "validate_operator"]

"""Meshes the suite runs on, with their expected topology written down as literal data.

Expected values for the shared meshes are copied from ``shared/meshes/MANIFEST.md`` (they were
computed there by an independent numpy/scipy script and cross-checked with libigl); for the
generated families they are the analytic values of the surface the family samples. The suite
never derives an expected value from an implementation under test.

Loading goes through ``refimpl.TriMesh`` (validation and ``MeshError`` are the product's
contract for inputs); operators are then evaluated only through the adapters.
"""

from __future__ import annotations

import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from .errors import UnknownMesh


@dataclass(frozen=True)
class Topology:
    """Expected topology of a surface. ``genus`` is the total over components."""

    chi: int
    genus: int
    boundary_loops: int
    components: int

    def __post_init__(self):
        # χ = Σ_c (2 − 2g_c − b_c): catch typos in the literal tables below at import time.
        if self.chi != 2 * self.components - 2 * self.genus - self.boundary_loops:
            raise ValueError(f"inconsistent expected topology {self}")


@dataclass(frozen=True)
class SharedMesh:
    file: str
    expected: Topology
    load_options: dict = field(default_factory=dict)
    note: str = ""


# MANIFEST.md, "Set 1: shared/": valid oriented manifolds (after the stated load options).
SHARED_MESHES: dict[str, SharedMesh] = {
    m.file: m
    for m in [
        SharedMesh("spot.obj", Topology(2, 0, 0, 1)),
        SharedMesh("decimated-knight.off", Topology(2, 0, 0, 1)),
        SharedMesh("kitten.obj", Topology(0, 1, 0, 1)),
        SharedMesh("eight.off", Topology(-2, 2, 0, 1)),
        SharedMesh("3holes.off", Topology(-4, 3, 0, 1)),
        SharedMesh("fertility.off", Topology(-6, 4, 0, 1)),
        SharedMesh("camelhead.off", Topology(1, 0, 1, 1), note="needle triangles, max 177.3°"),
        SharedMesh("circle.obj", Topology(1, 0, 1, 1), note="flat disk"),
        SharedMesh("annulus.obj", Topology(0, 0, 2, 1), note="flat annulus"),
        SharedMesh(
            "lionstatue.obj",
            Topology(-5, 3, 1, 1),
            {"repair_orientation": True},
            "2 faces stored with flipped orientation",
        ),
        SharedMesh(
            "stanford-bunny.obj",
            Topology(-3, 0, 5, 1),
            {"remove_unreferenced": True},
            "1113 isolated vertices in the file",
        ),
        SharedMesh("human_neutral.obj", Topology(5, 0, 1, 3), note="body (disk) + 2 eyeballs"),
    ]
}

# MANIFEST.md lists these as defective inputs; they are not in the default set, and loading
# one with --mesh is expected to produce a failed "load" result carrying the MeshError.
INVALID_SHARED_MESHES: dict[str, str] = {
    "beetle.obj": "47 non-manifold edges",
    "teapot.obj": "38 non-manifold vertices, 403 duplicate vertices",
    "capsule.obj": "200 zero-area faces, duplicate vertices",
    "moebius.obj": "non-orientable (quads)",
    "moebius_tri.obj": "non-orientable",
}


def shared_mesh_dir() -> Path:
    """The folder of the shared meshes, located by :mod:`refimpl.corpus` (the first of
    ``$REFIMPL_SHARED_MESHES``, ``<repo>/../shared/meshes`` and the user cache that holds a
    corpus mesh; the first of them if none does)."""
    from refimpl import corpus

    return corpus.directory() or corpus.search_path()[0]


def _default_shared_names(quick: bool) -> list[str]:
    if quick:
        return ["decimated-knight.off", "spot.obj", "annulus.obj"]
    return list(SHARED_MESHES)


def unavailable_shared(quick: bool) -> list[str]:
    """Shared meshes of the default sweep that are in none of the corpus locations (they are
    reported as unavailable, not run and not failed; ``python -m refimpl.corpus fetch`` gets
    them)."""
    from refimpl import corpus

    return [n for n in _default_shared_names(quick) if corpus.find(n) is None]


@dataclass(frozen=True)
class Family:
    """A generated mesh: ``refimpl.families.<function>(**kwargs)`` and its analytic topology."""

    name: str
    function: str
    kwargs: dict
    expected: Topology
    note: str = ""
    # An intrinsic family (refimpl.TriMesh.from_lengths: edge lengths, no vertex positions)
    # cannot enter the per-mesh checks, whose adapters take (V, F); it is left out of the
    # default sweep and covered by the studies of checks/flat_torus.py instead.
    intrinsic: bool = False


_SPHERE = Topology(2, 0, 0, 1)
_TORUS = Topology(0, 1, 0, 1)
_DISK = Topology(1, 0, 1, 1)
_ANNULUS = Topology(0, 0, 2, 1)
_GENUS2 = Topology(-2, 2, 0, 1)

FULL_FAMILIES: tuple[Family, ...] = (
    Family("icosphere-4", "icosphere", {"level": 4}, _SPHERE),
    Family("delaunay-sphere-2000", "delaunay_sphere", {"n_points": 2000, "seed": 0}, _SPHERE),
    Family("torus-64x24", "torus", {"R": 1.0, "r": 0.4, "n_major": 64, "n_minor": 24}, _TORUS),
    Family("flat-torus-32", "flat_torus", {"n": 32}, _TORUS, intrinsic=True),
    Family("flat-disk-16", "flat_disk", {"n_rings": 16}, _DISK),
    Family("annulus-16", "annulus", {"r_in": 0.5, "r_out": 1.0, "n_rings": 16}, _ANNULUS),
    Family("genus2-0.1", "genus2", {"h": 0.1}, _GENUS2),
)
QUICK_FAMILIES: tuple[Family, ...] = (
    Family("icosphere-2", "icosphere", {"level": 2}, _SPHERE),
    Family("delaunay-sphere-200", "delaunay_sphere", {"n_points": 200, "seed": 0}, _SPHERE),
    Family("torus-24x8", "torus", {"R": 1.0, "r": 0.4, "n_major": 24, "n_minor": 8}, _TORUS),
    Family("flat-torus-8", "flat_torus", {"n": 8}, _TORUS, intrinsic=True),
    Family("flat-disk-4", "flat_disk", {"n_rings": 4}, _DISK),
    Family("annulus-4", "annulus", {"r_in": 0.5, "r_out": 1.0, "n_rings": 4}, _ANNULUS),
    Family("genus2-0.2", "genus2", {"h": 0.2}, _GENUS2),
)


def icosphere_family(level: int) -> Family:
    return Family(f"icosphere-{level}", "icosphere", {"level": level}, _SPHERE, "unit sphere")


def torus_family(R: float, r: float, n_major: int, n_minor: int) -> Family:
    """The torus of revolution ``refimpl.families.torus(R, r, n_major, n_minor)``."""
    return Family(f"torus-{R:g}-{r:g}-{n_major}x{n_minor}", "torus",
                  {"R": R, "r": r, "n_major": n_major, "n_minor": n_minor}, _TORUS)


def family_by_name(name: str) -> Family:
    """Resolve a family spec: a catalog name (see ``--list``) or ``icosphere-<level>``."""
    for fam in FULL_FAMILIES + QUICK_FAMILIES:
        if fam.name == name:
            return fam
    m = re.fullmatch(r"icosphere-(\d+)", name)
    if m:
        return icosphere_family(int(m.group(1)))
    known = sorted({f.name for f in FULL_FAMILIES + QUICK_FAMILIES})
    raise UnknownMesh(f"unknown family {name!r}; known: {', '.join(known)}, icosphere-<level>")


@dataclass
class MeshCase:
    """One mesh the per-mesh checks run on.

    After :meth:`load`, either ``V`` (nV, 3) float64 and ``F`` (nF, 3) int64 are set (read-only
    arrays of the validated mesh) or ``load_error`` holds ``"<ErrorType>: message"``.
    ``expected`` is ``None`` for a file the corpus does not know.
    """

    name: str
    source: str  # "shared", "file" or "family"
    expected: Topology | None
    expected_source: str
    loader: Callable[[], tuple[np.ndarray, np.ndarray]]
    load_options: dict = field(default_factory=dict)
    V: np.ndarray | None = None
    F: np.ndarray | None = None
    load_error: str | None = None
    load_seconds: float = 0.0
    # Picklable recipe for rebuilding the case in a worker process (see :func:`case_from_spec`):
    # ("file", path) or ("family", Family).
    spec: tuple | None = None

    def load(self) -> bool:
        t0 = time.perf_counter()
        try:
            self.V, self.F = self.loader()
        except Exception as exc:  # noqa: BLE001  (any failure is a reported "load" result)
            self.load_error = f"{type(exc).__name__}: {exc}"
        self.load_seconds = time.perf_counter() - t0
        return self.load_error is None

    def unload(self) -> None:
        """Drop the arrays (a sweep over large meshes holds one mesh at a time)."""
        self.V = self.F = None
        self._topology = None

    @property
    def topology(self) -> Topology | None:
        """The topology of the loaded mesh, computed by the suite from ``F`` alone
        (:func:`topology_of`); None if not loaded."""
        if self.F is None:
            return None
        if getattr(self, "_topology", None) is None:
            self._topology = topology_of(self.F, len(self.V))
        return self._topology

    @property
    def facts(self) -> Topology | None:
        """The topology checks decide applicability on (and expect): the corpus table's
        literal value when the table is in use and knows the mesh, else :attr:`topology`."""
        if self.expected is not None and USE_CORPUS_TABLE[0]:
            return self.expected
        return self.topology

    @property
    def facts_source(self) -> str:
        if self.expected is not None and USE_CORPUS_TABLE[0]:
            return self.expected_source
        return "computed by the suite from the faces"


#: ``[True]``: checks take a known mesh's topology from the literal table; ``[False]``
#: (``--no-corpus-table``): from the mesh itself, as for a mesh the table does not know.
USE_CORPUS_TABLE = [os.environ.get("REFIMPL_VERIFY_CORPUS_TABLE", "1") != "0"]


def topology_of(F: np.ndarray, n_vertices: int) -> Topology:
    """χ, genus, boundary loops and components of an oriented manifold mesh from its faces:
    χ = nV − nE + nF; components of the vertex graph; boundary loops = components of the
    graph of boundary edges (edges with one incident face); genus = (2c − χ − b)/2."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    F = np.asarray(F, dtype=np.int64)
    nV = int(n_vertices)
    he = np.sort(F[:, [1, 2, 2, 0, 0, 1]].reshape(-1, 2), axis=1)
    edges, counts = np.unique(he, axis=0, return_counts=True)
    chi = nV - len(edges) + len(F)
    A = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(nV, nV))
    c = int(connected_components(A, directed=False)[0])
    bd = edges[counts == 1]
    if len(bd):
        used, inv = np.unique(bd.ravel(), return_inverse=True)
        inv = inv.reshape(-1, 2)
        B = sp.coo_matrix((np.ones(len(bd)), (inv[:, 0], inv[:, 1])), shape=(len(used),) * 2)
        b = int(connected_components(B, directed=False)[0])
    else:
        b = 0
    twice = 2 * c - chi - b
    if twice % 2 == 0:
        return Topology(chi, twice // 2, b, c)
    return _topology_unchecked(chi, twice, b, c)


def _topology_unchecked(chi: int, twice: int, b: int, c: int) -> Topology:
    t = object.__new__(Topology)  # an odd 2g means a non-orientable input; keep the counts
    for k, v in (("chi", chi), ("genus", twice // 2), ("boundary_loops", b), ("components", c)):
        object.__setattr__(t, k, v)
    return t


def _trimesh_arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    return mesh.V, mesh.F


def file_case(path: str | os.PathLike) -> MeshCase:
    """A case for a mesh file. A known shared mesh, recognised by its content (the SHA-256
    pinned in :mod:`refimpl.corpus`, not its file name), gets the manifest's expected topology
    and load options; any other file gets none of them and is loaded as is."""
    from refimpl import corpus

    path = Path(path)
    info = corpus.identify(path)
    known = SHARED_MESHES.get(info.name) if info is not None else None
    opts = dict(known.load_options) if known else {}

    def loader():
        from refimpl import TriMesh

        return _trimesh_arrays(TriMesh.from_file(path, **opts))

    return MeshCase(
        name=path.name,
        source="shared" if known else "file",
        expected=known.expected if known else None,
        expected_source="shared/meshes/MANIFEST.md" if known else "none (unknown file)",
        loader=loader,
        load_options=opts,
        spec=("file", str(path)),
    )


def family_case(fam: Family) -> MeshCase:
    def loader():
        from refimpl import families

        try:
            fn = getattr(families, fam.function)
        except AttributeError:
            raise UnknownMesh(f"refimpl.families has no function {fam.function!r}") from None
        if fam.intrinsic:
            raise UnknownMesh(
                f"{fam.name} is an intrinsic mesh (edge lengths only, no vertex positions): the "
                "per-mesh checks take (V, F); it is checked by the flat_torus.* studies")
        return _trimesh_arrays(fn(**fam.kwargs))

    return MeshCase(
        name=fam.name,
        source="family",
        expected=fam.expected,
        expected_source="analytic (family)",
        loader=loader,
        load_options=dict(fam.kwargs),
        spec=("family", fam),
    )


def case_from_spec(spec: tuple) -> MeshCase:
    """Rebuild a :class:`MeshCase` from its ``spec`` (worker processes get specs, not cases,
    because a case's loader is a closure)."""
    kind, arg = spec
    if kind == "file":
        return file_case(arg)
    if kind == "family":
        return family_case(arg)
    raise ValueError(f"unknown mesh case spec {spec!r}")


def available_families(quick: bool) -> tuple[list[Family], list[Family]]:
    """(families the installed ``refimpl.families`` provides, those it does not).

    The catalog names every family of the contract; one that refimpl has not implemented yet
    is left out of the default sweep (and listed as unavailable in the JSON options) rather
    than failing every run. Asking for it with ``--family`` still fails its load.
    """
    from refimpl import families

    fams = [f for f in (QUICK_FAMILIES if quick else FULL_FAMILIES) if not f.intrinsic]
    have = [f for f in fams if callable(getattr(families, f.function, None))]
    return have, [f for f in fams if f not in have]


def default_cases(quick: bool) -> list[MeshCase]:
    """The default sweep: every valid shared mesh that is available (quick: three small ones;
    see :func:`unavailable_shared` for the others) plus the families."""
    from refimpl import corpus

    cases = [file_case(corpus.find(n)) for n in _default_shared_names(quick)
             if corpus.find(n) is not None]
    cases += [family_case(f) for f in available_families(quick)[0]]
    return cases


def area_and_first_moment(V: np.ndarray, F: np.ndarray) -> tuple[float, np.ndarray]:
    """Total area ``|S| = ½ Σ_T |(b − a) × (c − a)|`` and first moment ``∫ x dA = Σ_T |T| c_T``
    (c_T the centroid), computed by the suite itself as ground truth for mass checks."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    areas = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    return float(areas.sum()), (areas[:, None] * (a + b + c) / 3.0).sum(axis=0)


def mean_edge_length(V: np.ndarray, F: np.ndarray) -> float:
    """Mesh size h: mean length of the unique edges of F (same definition as refimpl's
    ``TriMesh.mean_edge_length``, recomputed here so convergence fits do not trust the code
    under test for their abscissa)."""
    e = np.sort(np.asarray(F, dtype=np.int64)[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    n = int(e.max()) + 1
    key = np.unique(e[:, 0] * n + e[:, 1])  # one int64 key per edge: fast, same edges
    i, j = key // n, key % n
    return float(np.linalg.norm(V[j] - V[i], axis=1).mean())

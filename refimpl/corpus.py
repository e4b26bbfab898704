"""The public mesh corpus: every mesh by name, with its provenance, licence and checksum.

The files themselves are never part of this repository. :func:`find` looks for a mesh, file by
file, in

1. ``$REFIMPL_SHARED_MESHES`` (a directory), if set;
2. ``<clone>/../shared/meshes`` (the layout of the development machines);
3. the user cache, :func:`cache_dir` (``$REFIMPL_MESH_CACHE`` or the platform's cache folder,
   e.g. ``~/.cache/refimpl/meshes`` on Linux), where ``python -m refimpl.corpus fetch`` puts
   them.

Nothing is ever downloaded unless asked: ``python -m refimpl.corpus fetch [NAMES]`` (or
:func:`fetch`) downloads each file from the public repository and commit recorded below, with
pooch, and refuses it unless its SHA-256 equals the one pinned here. ``python -m refimpl.corpus
list`` shows where each mesh was found.

The metadata below is literal data copied from the corpus manifest (``MANIFEST.md`` of the
shared mesh folder): source repository, full commit, path in the repository, licence as stated
there, and the SHA-256 of the file (every file is byte-identical to its source, except
``moebius_tri.obj``, which is derived and therefore has no URL).

Load options (``repair_orientation``, ``remove_unreferenced``) belong to a file's *content*, not
to its name: :func:`load_options_for` returns them only for a file whose SHA-256 matches the
manifest entry, so another file that happens to be called ``lionstatue.obj`` is loaded as is.
"""

from __future__ import annotations

import hashlib
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .mesh import TriMesh

__all__ = ["MESHES", "MeshInfo", "MeshUnavailable", "cache_dir", "directory", "fetch", "find",
           "load", "load_options_for", "require", "search_path", "sha256_of", "url"]


class MeshUnavailable(FileNotFoundError):
    """A corpus mesh is in none of the search locations; the message says how to get it."""


@dataclass(frozen=True)
class MeshInfo:
    name: str
    repo: str          # "owner/name" on GitHub
    commit: str        # full 40-hex commit of the snapshot
    path: str          # path inside the repository ("" for a derived file)
    licence: str
    sha256: str
    valid: bool = True  # False: a defective input, kept to test the error messages
    load_options: dict = field(default_factory=dict)
    note: str = ""

    @property
    def url(self) -> str | None:
        """Raw download URL at the pinned commit (``None`` for a derived file)."""
        if not self.path:
            return None
        return f"https://raw.githubusercontent.com/{self.repo}/{self.commit}/{self.path}"


_C3D = ("alecjacobson/common-3d-test-models", "8a4f8642acaf43f9cd7b67858a1502e1055ef202")
_TUT = ("libigl/libigl-tutorial-data", "c1f9ede366d02e3531ecbaec5e3769312f31cccd")
_TST = ("libigl/libigl-tests-data", "19cedf96d70702d8b3a83eb27934780c542356fe")
_ODS = ("odedstein/meshes", "835213277571d625722d25880c9c3010c6f45a5a")
_DIR = ("avaxman/Directional", "25738730958f0bfa68289ae628a5cd3c4b719d61")
_GC = ("nmwsharp/geometry-central", "56152a8afc42405ad071aaaf5a2876429ed1f7bd")
_MC = ("pielet/MovingCones", "81a0eda37653f3fc226c139364af9adc6ca6138b")
_TRI = ("mikedh/trimesh", "a513c0e2cfa6dfbd3121a6dfd8ceb002b9ef55d8")
_NOLIC = "no licence file in the repository; research/testing data, give attribution"


def _m(name, src, path, licence, sha, **kw) -> MeshInfo:
    return MeshInfo(name, src[0], src[1], path, licence, sha, **kw)


MESHES: dict[str, MeshInfo] = {m.name: m for m in [
    _m("spot.obj", _C3D, "data/spot.obj", "public domain (Keenan Crane)",
       "0738b5e8608fed74e5e8c7aa8dd0af97b4b74f9f6cbf7aac84cd7e40b2e44a75"),
    _m("decimated-knight.off", _TUT, "decimated-knight.off",
       _NOLIC + " (README credits Cosmic Blobs, I. Baran)",
       "40aa1c53a81d6ad3b0f42023b1d78144488ff0a42afe3821e034d890ad9cffe2"),
    _m("kitten.obj", _MC, "data/kitten.obj", _NOLIC + " (usually credited to AIM@SHAPE)",
       "9b65121e79319a9490cd2099f9a9d974a2345dc87f23258df3b13e0bae33d4c1"),
    _m("eight.off", _DIR, "tutorial/data/eight.off", "MPL-2.0 (Directional repository)",
       "f5f474d3cbcac1ed2c58c121ab6d8bb05df5bea8201ff831d297c1278a18fa6f"),
    _m("3holes.off", _TUT, "3holes.off", _NOLIC,
       "e8b1038cc70d11f393d8894ac08a5106293c50e95a5a60f0d5a8c8a7e884d106"),
    _m("fertility.off", _TUT, "fertility.off", _NOLIC + " (README credits AIM@SHAPE)",
       "145fdfb007c8d5d09ba60943f14f4ddc9edd4327c7956fe379c624adeb59dc5b"),
    _m("camelhead.off", _TUT, "camelhead.off",
       _NOLIC + " (README credits Sorkine & Cohen-Or 2004)",
       "bdafbd6330d698483b7b12945bbeee689a1bf998882e7baa61e00de963afd301",
       note="needle triangles, max 177.3°"),
    _m("circle.obj", _TUT, "circle.obj", _NOLIC,
       "22d4aab4a8db99fb15eaaa98eb4384549c9c13a3fa5a22af13944912f912b97c", note="flat disk"),
    _m("annulus.obj", _TST, "annulus.obj", _NOLIC,
       "d65af03eeb32eee16de21183aed4b2ca7d127a6440141ba113164ef71afee8cb", note="flat annulus"),
    _m("lionstatue.obj", _ODS, "objects/lionstatue/lionstatue.obj",
       "CC BY-SA 3.0 (after tomburtonwood, Thingiverse thing:25832)",
       "bbdb501f0cbfadf7f422119fc3cf8c61f73d4393104d528a3b9f06e976337ae7",
       load_options={"repair_orientation": True}, note="2 faces stored with flipped orientation"),
    _m("stanford-bunny.obj", _C3D, "data/stanford-bunny.obj",
       "Stanford 3D Scanning Repository terms: research use, credit Stanford, no commercial use",
       "1eb35d1e21ce99e5ce911353b6be278990713448dd9e8f5c9387f9de39b32205",
       load_options={"remove_unreferenced": True}, note="1113 isolated vertices in the file"),
    _m("human_neutral.obj", _ODS, "objects/human/human_neutral.obj",
       "CC BY 4.0 (via SMPL-X, whose body licence also applies)",
       "b5384567a5dc3cbf75b4a2cd6c4f67227a29a35f2b3b006dc104f63a2d4c1e0a",
       note="body (disk) + 2 eyeballs"),
    _m("moebius.obj", _GC, "test/assets/moebius.obj", "MIT (geometry-central)",
       "4c8f4c1537d922ffa3146463d0bcb5030cce723ea49abcff22491d9de5dcedc6", valid=False,
       note="non-orientable (quads)"),
    _m("moebius_tri.obj", _GC, "", "MIT (derived from geometry-central's moebius.obj)",
       "3054a9e48acb0c42b6439f2dac17b6ba465e4e025f4c46bfd2fc65ed53a62b04", valid=False,
       note="non-orientable; derived (fan triangulation of moebius.obj), not downloadable"),
    _m("beetle.obj", _C3D, "data/beetle.obj", _NOLIC + " (Sutherland's 1972 VW Beetle)",
       "46ee9dcbec84b8d1b8f0d743ab1c91b1ed81378672fc0516e7afff5172d7c9b7", valid=False,
       note="47 non-manifold edges"),
    _m("teapot.obj", _C3D, "data/teapot.obj", _NOLIC + " (Martin Newell)",
       "1b5396fedd74b577e32cef41146582c2f2e1a050d5b4915193c0ac1ad4187ed4", valid=False,
       note="38 non-manifold vertices, 403 duplicate vertices"),
    _m("capsule.obj", _TRI, "models/capsule.obj", "MIT (trimesh)",
       "7e4e244a290331c5f4f3590b0114b30e70cd78dd8211780ba818b573ad45999f", valid=False,
       note="200 zero-area faces, duplicate vertices"),
]}
_BY_SHA = {m.sha256: m for m in MESHES.values()}


def _info(name: str) -> MeshInfo:
    try:
        return MESHES[name]
    except KeyError:
        raise KeyError(f"{name!r} is not a corpus mesh; known: {', '.join(MESHES)}") from None


def url(name: str) -> str | None:
    return _info(name).url


def cache_dir() -> Path:
    """``$REFIMPL_MESH_CACHE`` or the user cache folder ``<user cache>/refimpl/meshes``."""
    env = os.environ.get("REFIMPL_MESH_CACHE")
    if env:
        return Path(env)
    try:
        import platformdirs

        return Path(platformdirs.user_cache_dir("refimpl")) / "meshes"
    except ImportError:
        base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
        return Path(base) / "refimpl" / "meshes"


def _clone_dir() -> Path:
    # <clone>/refimpl/corpus.py -> <clone>/../shared/meshes
    return Path(__file__).resolve().parent.parent.parent / "shared" / "meshes"


def search_path() -> list[Path]:
    """The directories :func:`find` looks in, in order (existing or not)."""
    dirs = []
    env = os.environ.get("REFIMPL_SHARED_MESHES")
    if env:
        dirs.append(Path(env))
    dirs += [_clone_dir(), cache_dir()]
    return dirs


def find(name: str) -> Path | None:
    """Path of corpus mesh ``name`` in the first search location that has it, else ``None``."""
    _info(name)
    for d in search_path():
        p = d / name
        if p.is_file():
            return p
    return None


def require(name: str) -> Path:
    """Like :func:`find`, but raises :class:`MeshUnavailable` naming the remedy."""
    p = find(name)
    if p is None:
        where = ", ".join(str(d) for d in search_path())
        how = (f"python -m refimpl.corpus fetch {name}" if _info(name).url else
               "copy it from a corpus checkout (it is derived, not downloadable)")
        raise MeshUnavailable(f"corpus mesh {name!r} not found in {where}; get it with `{how}` "
                              "or point REFIMPL_SHARED_MESHES at a folder holding it")
    return p


def directory() -> Path | None:
    """The first search location that holds at least one corpus mesh (``None`` if none does);
    for code that wants one folder, like the tests' ``shared_meshes`` fixture."""
    for d in search_path():
        if d.is_dir() and any((d / n).is_file() for n in MESHES):
            return d
    return None


class _Folder:
    """``folder() / name``: the path of corpus mesh ``name`` wherever :func:`find` finds it
    (a path that does not exist, in the first search location, if it is unavailable), so that
    ``(folder() / name).exists()`` and ``TriMesh.from_file(folder() / name)`` work as they do
    on one directory."""

    def __truediv__(self, name: str) -> Path:
        p = find(name) if name in MESHES else None
        return p if p is not None else search_path()[0] / name

    def __repr__(self) -> str:
        return f"corpus.folder({', '.join(str(d) for d in search_path())})"


def folder() -> _Folder:
    return _Folder()


SKIPPED: list[tuple[str, tuple[str, ...]]] = []


def have(*names: str, section: str) -> bool:
    """True if every named mesh is available; otherwise record and print that ``section``
    (of a chapter) is skipped and how to get the meshes. Chapters guard their corpus cells
    with ``if DEMO and corpus.have("eight.off", section="§3 ..."):``."""
    missing = tuple(n for n in names if find(n) is None)
    if missing:
        SKIPPED.append((section, missing))
        print(f"[skipped {section}: needs {', '.join(missing)}, not found in the mesh corpus; "
              "`python -m refimpl.corpus fetch` gets it]")
    return not missing


def sha256_of(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def identify(path: str | os.PathLike) -> MeshInfo | None:
    """The corpus entry whose content (SHA-256) the file has, or ``None``."""
    try:
        return _BY_SHA.get(sha256_of(path))
    except OSError:
        return None


def load_options_for(path: str | os.PathLike) -> dict:
    """Load options for a file: those of the corpus entry with the same SHA-256, else none."""
    info = identify(path)
    return dict(info.load_options) if info else {}


def load(name: str, **options):
    """``TriMesh.from_file`` of corpus mesh ``name`` with its manifest load options (raises
    :class:`MeshUnavailable` if it is not present; see :func:`require`)."""
    opts = dict(_info(name).load_options)
    opts.update(options)
    return TriMesh.from_file(require(name), **opts)


def fetch(names=None, *, dest: str | os.PathLike | None = None, progress: bool = False,
          downloader=None) -> dict[str, Path]:
    """Download the named corpus meshes (default: every downloadable one) into ``dest``
    (default :func:`cache_dir`), each checked against its pinned SHA-256 by pooch. Files
    already present with the right hash are not downloaded again. Returns ``{name: path}``.
    A derived file (``moebius_tri.obj``) has no URL and raises ``ValueError``."""
    import pooch

    names = list(names) if names else [n for n, m in MESHES.items() if m.url]
    infos = [_info(n) for n in names]
    for m in infos:
        if m.url is None:
            raise ValueError(f"{m.name} is derived ({m.note}); it cannot be downloaded")
    dest = Path(dest) if dest is not None else cache_dir()
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    for m in infos:
        out[m.name] = Path(pooch.retrieve(m.url, known_hash=f"sha256:{m.sha256}", fname=m.name,
                                          path=dest, progressbar=progress,
                                          downloader=downloader))
    return out


def _main(argv: list[str]) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m refimpl.corpus",
                                description="The public mesh corpus: list where each mesh is, "
                                            "or fetch meshes into the user cache.")
    sub = p.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="each mesh, its source, licence and where it was found")
    f = sub.add_parser("fetch", help="download meshes (default: all) from their source "
                                     "repositories, SHA-256 checked")
    f.add_argument("names", nargs="*", metavar="NAME")
    f.add_argument("--dest", metavar="DIR", help=f"target folder (default {cache_dir()})")
    args = p.parse_args(argv)
    if args.cmd == "list":
        print("search path: " + ", ".join(str(d) for d in search_path()))
        for m in MESHES.values():
            where = find(m.name)
            print(f"{m.name:20s} {'valid' if m.valid else 'defect':6s} "
                  f"{str(where) if where else 'unavailable':50s} {m.repo}: {m.licence}")
        return 0
    unknown = [n for n in args.names if n not in MESHES]
    if unknown:
        p.error(f"unknown mesh(es) {', '.join(unknown)}; known: {', '.join(MESHES)}")
    try:
        got = fetch(args.names or None, dest=args.dest, progress=sys.stderr.isatty())
    except ValueError as exc:
        p.error(str(exc))
    except Exception as exc:  # noqa: BLE001  (network, hash mismatch: reported, exit 1)
        print(f"refimpl.corpus fetch: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    for n, path in got.items():
        print(f"{n}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))

"""The tests' mesh zoo: symmetry-breaking jitter, the named small meshes the invariance tests
share, and the shared-corpus meshes grouped by topology.

Not a test module: pytest puts ``tests/`` on ``sys.path``, so ``from _zoo import ...``.

The corpus groups are derived from the literal MANIFEST.md topology that the verification
suite already holds (:data:`verification.corpus.SHARED_MESHES`: χ, genus, boundary loops and
components of every valid shared mesh, transcribed from the manifest, never computed by
refimpl), so a test that wants "every closed shared mesh" cannot silently forget one.
"""

from __future__ import annotations

import os
from functools import lru_cache

import numpy as np
import pytest

from refimpl import TriMesh, corpus, families
from verification.corpus import SHARED_MESHES, Topology

# ---------------------------------------------------------------------------------------------
# the shared corpus by topology (expected values from MANIFEST.md)
# ---------------------------------------------------------------------------------------------

#: Closed connected shared meshes, name -> expected topology (χ, genus, ...), in manifest order.
CLOSED_SHARED: dict[str, Topology] = {
    name: m.expected for name, m in SHARED_MESHES.items()
    if m.expected.boundary_loops == 0 and m.expected.components == 1 and not m.load_options}

# Where the corpus must be present (CI, which has ../shared beside the clone), a missing mesh
# fails the test; elsewhere (a user's clone, a library author's CI) it skips, naming the remedy.
CORPUS_REQUIRED = os.environ.get("REFIMPL_CORPUS_REQUIRED", "") not in ("", "0")


def corpus_unavailable(what: str):
    """Skip the calling test (fail it under ``REFIMPL_CORPUS_REQUIRED=1``): ``what`` says which
    corpus mesh is missing."""
    where = ", ".join(map(str, corpus.search_path()))
    msg = (f"{what} (searched {where}); "
           "`python -m refimpl.corpus fetch` gets the public meshes, or set "
           "REFIMPL_SHARED_MESHES")
    if CORPUS_REQUIRED:
        pytest.fail(msg + " [REFIMPL_CORPUS_REQUIRED is set]", pytrace=False)
    pytest.skip(msg)


def load_shared(name: str) -> TriMesh:
    """A shared corpus mesh, loaded with the load options the manifest gives it."""
    if corpus.find(name) is None:
        corpus_unavailable(f"corpus mesh {name} not found")
    return TriMesh.from_file(corpus.folder() / name, **SHARED_MESHES[name].load_options)


# ---------------------------------------------------------------------------------------------
# jitter
# ---------------------------------------------------------------------------------------------

def jitter(mesh: TriMesh, amount: float, seed: int = 0, *, planar: bool = False,
           law: str = "normal", fixed_boundary: bool = False) -> TriMesh:
    """Move vertices by ``amount`` × h (h = the mesh's mean edge length), seeded, so that no
    symmetry of a generated mesh survives.

    ``law="normal"``: a standard-normal offset in x, y, z (in x, y only if ``planar``);
    ``law="uniform"``: an offset uniform in the cube [-1, 1]³, its z component dropped if
    ``planar``. ``fixed_boundary`` leaves the boundary vertices where they are (a planar domain
    keeps its outline). The draws for a given (mesh, seed, options) are fixed: each test keeps
    exactly the mesh it was written against.
    """
    rng = np.random.default_rng(seed)
    V = np.array(mesh.V)
    move = (~np.asarray(mesh.is_boundary_vertex) if fixed_boundary
            else np.ones(len(V), dtype=bool))
    k = int(move.sum())
    if law == "normal":
        d = np.zeros((k, 3))
        d[:, : 2 if planar else 3] = rng.standard_normal((k, 2 if planar else 3))
    elif law == "uniform":
        d = rng.uniform(-1.0, 1.0, size=(k, 3))
        if planar:
            d[:, 2] = 0.0
    else:
        raise ValueError(f"law must be 'normal' or 'uniform', not {law!r}")
    V[move] += amount * mesh.mean_edge_length * d
    return TriMesh(V, np.asarray(mesh.F))


# ---------------------------------------------------------------------------------------------
# the named small meshes of the invariance tests (relabelling, units and rigid motions)
# ---------------------------------------------------------------------------------------------

#: Every named mesh; ``SMALL`` the quick ones; ``CLOSED`` / ``WITH_BOUNDARY`` by topology.
NAMED = ("sphere", "disk", "torus", "genus2", "annulus", "knight")
NAMED_CLOSED = ("sphere", "torus", "genus2", "knight")
NAMED_WITH_BOUNDARY = ("disk", "annulus")


@lru_cache(maxsize=None)
def named(name: str) -> TriMesh:
    """Generic (jittered) small meshes of every topology the tests need: a sphere, a disk, a
    torus, a genus-2 surface, an annulus, and the shared decimated-knight (closed, genus 0,
    irregular)."""
    if name == "sphere":
        return jitter(families.icosphere(2), 0.08, 3)
    if name == "disk":
        return jitter(families.flat_disk(4), 0.1, 4, planar=True)
    if name == "torus":
        return jitter(families.torus(1.0, 0.4, 12, 8), 0.05, 5)
    if name == "genus2":
        return jitter(families.genus2(0.4), 0.03, 6)
    if name == "annulus":
        return jitter(families.annulus(0.5, 1.0, 4), 0.1, 7, planar=True)
    if name == "knight":
        return load_shared("decimated-knight.off")
    raise KeyError(f"no named mesh {name!r}; known: {', '.join(NAMED)}")

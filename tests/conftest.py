"""Shared fixtures: the public mesh corpus lives in ../shared/meshes beside the clone
(override with REFIMPL_SHARED_MESHES)."""

import os
from pathlib import Path

# Threaded OpenBLAS makes the small sparse eigen-solves of the tests an order of magnitude
# slower on a 2-core machine; one thread unless the caller chose otherwise. (Set before numpy
# is imported by any test module.)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest

SHARED_MESHES = Path(
    os.environ.get("REFIMPL_SHARED_MESHES",
                   Path(__file__).resolve().parents[1].parent / "shared" / "meshes")
)


@pytest.fixture(scope="session")
def shared_meshes() -> Path:
    assert SHARED_MESHES.is_dir(), (
        f"mesh corpus not found at {SHARED_MESHES}; set REFIMPL_SHARED_MESHES")
    return SHARED_MESHES

"""Shared fixtures: the public mesh corpus lives in ../shared/meshes beside the clone
(override with REFIMPL_SHARED_MESHES)."""

import os
from pathlib import Path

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

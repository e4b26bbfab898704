"""Shared fixtures: the public mesh corpus, located by refimpl.corpus ($REFIMPL_SHARED_MESHES,
../shared/meshes beside the clone, or the user cache that `python -m refimpl.corpus fetch`
fills)."""

import os
from pathlib import Path

# Threaded OpenBLAS makes the small sparse eigen-solves of the tests an order of magnitude
# slower on a 2-core machine; one thread unless the caller chose otherwise. (Set before numpy
# is imported by any test module.)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest

from refimpl import corpus  # noqa: E402
from _zoo import corpus_unavailable  # noqa: E402

SHARED_MESHES = corpus.directory() or corpus.search_path()[0]


@pytest.fixture(scope="session")
def shared_meshes() -> Path:
    """The corpus folder; without a corpus the test is skipped (failed under
    ``REFIMPL_CORPUS_REQUIRED=1``, as in ``.ci/run``)."""
    if corpus.directory() is None:
        corpus_unavailable("no mesh corpus found")
    return SHARED_MESHES

"""``--scheduler ADDRESS``: the verification units on a Dask distributed cluster give the same
results, in the same order, as the local path (a LocalCluster on loopback, started and closed
here), and without dask the option is a usage error (exit 2)."""

from __future__ import annotations

import json
import sys
import time

import pytest

from verification import cli

ARGS = ["--quick", "--family", "icosphere-2", "--impl", "refimpl", "--impl", "libigl",
        "--check", "topology.*", "--check", "identity.gauss_bonnet",
        "--check", "parity.cotan_laplacian", "--check", "convergence.hodge_spectrum",
        "--no-progress"]


def _signature(path) -> list[tuple]:
    d = json.loads(path.read_text())
    return [(r["key"], r["mesh"], r["implementation"], r["status"], r["measured"])
            for r in d["results"]]


def _worker_ran_units() -> bool:
    import os

    from verification import runner

    assert os.environ.get("OPENBLAS_NUM_THREADS") == "1"
    return bool(runner._W.get("token"))


def test_scheduler_matches_local_path(tmp_path):
    distributed = pytest.importorskip("dask.distributed")

    t0 = time.perf_counter()
    local = tmp_path / "local.json"
    assert cli.main([*ARGS, "--json", str(local)]) == 0
    t_local = time.perf_counter() - t0

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        t1 = time.perf_counter()
        remote = tmp_path / "dask.json"
        assert cli.main([*ARGS, "--scheduler", cluster.scheduler_address,
                         "--json", str(remote)]) == 0
        t_dask = time.perf_counter() - t1
        with distributed.Client(cluster.scheduler_address) as client:  # ran on the workers
            ran = client.run(_worker_ran_units)
        assert len(ran) == 2 and any(ran.values())
    a, b = _signature(local), _signature(remote)
    assert a and a == b
    assert {r[2] for r in a} == {"suite", "refimpl", "libigl"}
    assert json.loads(remote.read_text())["options"]["scheduler"].startswith("tcp://127.0.0.1")
    print(f"local {t_local:.2f} s, dask {t_dask:.2f} s")


def test_scheduler_without_dask_is_a_usage_error(monkeypatch, capsys):
    # None in sys.modules makes "import dask" raise ImportError, as if not installed.
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    assert cli.main([*ARGS, "--scheduler", "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err
    assert "--scheduler needs dask.distributed" in err and "not installed" in err

"""refimpl.corpus: lookup order, pinned download URLs and hashes (offline), content-keyed load
options, and the suite's handling of unavailable meshes."""

import hashlib
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from refimpl import corpus

REPO = Path(__file__).resolve().parents[1]
TETRA = "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n"


def _isolate(monkeypatch, tmp_path, env_dir=None):
    """No clone layout, an empty cache, and REFIMPL_SHARED_MESHES as given."""
    monkeypatch.setattr(corpus, "_clone_dir", lambda: tmp_path / "no-clone")
    monkeypatch.setenv("REFIMPL_MESH_CACHE", str(tmp_path / "cache"))
    if env_dir is None:
        monkeypatch.delenv("REFIMPL_SHARED_MESHES", raising=False)
    else:
        monkeypatch.setenv("REFIMPL_SHARED_MESHES", str(env_dir))


def test_metadata_is_complete_and_pinned():
    assert len(corpus.MESHES) == 17
    for m in corpus.MESHES.values():
        assert re.fullmatch(r"[0-9a-f]{64}", m.sha256), m.name
        assert re.fullmatch(r"[0-9a-f]{40}", m.commit), m.name
        assert m.licence
    assert corpus.url("annulus.obj") == ("https://raw.githubusercontent.com/libigl/"
                                         "libigl-tests-data/19cedf96d70702d8b3a83eb27934780c542356fe/annulus.obj")
    assert corpus.url("moebius_tri.obj") is None  # derived, not downloadable
    assert len({m.sha256 for m in corpus.MESHES.values()}) == 17


def test_pinned_hashes_match_the_local_corpus():
    d = corpus.directory()
    if d is None:
        pytest.skip("no mesh corpus here (python -m refimpl.corpus fetch)")
    for name, m in corpus.MESHES.items():
        if (d / name).is_file():
            assert corpus.sha256_of(d / name) == m.sha256, name


def test_lookup_order_env_then_clone_then_cache(monkeypatch, tmp_path):
    env, clone, cache = tmp_path / "env", tmp_path / "no-clone", tmp_path / "cache"
    for d in (env, clone, cache):
        d.mkdir()
    _isolate(monkeypatch, tmp_path, env)
    assert corpus.find("spot.obj") is None
    assert corpus.directory() is None
    with pytest.raises(corpus.MeshUnavailable, match="refimpl.corpus fetch spot.obj"):
        corpus.require("spot.obj")
    (cache / "spot.obj").write_text("c")
    assert corpus.find("spot.obj") == cache / "spot.obj"
    (clone / "spot.obj").write_text("b")
    assert corpus.find("spot.obj") == clone / "spot.obj"
    (env / "spot.obj").write_text("a")
    assert corpus.find("spot.obj") == env / "spot.obj"
    assert (corpus.folder() / "spot.obj") == env / "spot.obj"
    assert not (corpus.folder() / "eight.off").exists()
    with pytest.raises(KeyError, match="not a corpus mesh"):
        corpus.find("nosuch.obj")


def test_fetch_checks_the_pinned_hash_offline(monkeypatch, tmp_path):
    """pooch with a local downloader: the right bytes are accepted, wrong ones refused."""
    pytest.importorskip("pooch")
    _isolate(monkeypatch, tmp_path)
    payload = {"good": TETRA.encode()}
    seen = []

    def downloader(url, output_file, pooch_obj):
        seen.append(url)
        Path(output_file).write_bytes(payload["good"])

    fake = corpus.MeshInfo("decimated-knight.off", "libigl/libigl-tutorial-data",
                           "c" * 40, "decimated-knight.off", "test",
                           hashlib.sha256(TETRA.encode()).hexdigest())
    monkeypatch.setitem(corpus.MESHES, fake.name, fake)
    got = corpus.fetch([fake.name], downloader=downloader)
    assert got[fake.name] == tmp_path / "cache" / fake.name
    assert seen == [fake.url]
    assert corpus.find(fake.name) == got[fake.name]
    bad = corpus.MeshInfo("spot.obj", "o/r", "d" * 40, "spot.obj", "test", "0" * 64)
    monkeypatch.setitem(corpus.MESHES, "spot.obj", bad)
    with pytest.raises(ValueError, match="(?i)sha256|hash"):
        corpus.fetch(["spot.obj"], downloader=downloader)
    assert corpus.find("spot.obj") is None  # a file failing its hash is not kept
    with pytest.raises(ValueError, match="derived"):
        corpus.fetch(["moebius_tri.obj"])


def test_load_options_are_keyed_by_content_not_name(tmp_path):
    d = corpus.directory()
    if d is None or not (d / "lionstatue.obj").is_file():
        pytest.skip("lionstatue.obj not available")
    assert corpus.load_options_for(d / "lionstatue.obj") == {"repair_orientation": True}
    impostor = tmp_path / "lionstatue.obj"
    impostor.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert corpus.load_options_for(impostor) == {}
    from verification.corpus import file_case

    assert file_case(impostor).load_options == {}
    assert file_case(impostor).expected is None
    renamed = tmp_path / "statue.obj"
    shutil.copyfile(d / "lionstatue.obj", renamed)
    assert file_case(renamed).load_options == {"repair_orientation": True}


def test_verification_reports_unavailable_meshes_without_failing(tmp_path):
    """With no corpus anywhere, the default sweep runs the families and exits 0."""
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(REPO), "REFIMPL_SOLVER": "splu",
           "OPENBLAS_NUM_THREADS": "1", "REFIMPL_SHARED_MESHES": str(tmp_path / "none"),
           "REFIMPL_MESH_CACHE": str(tmp_path / "cache"), "HOME": str(tmp_path)}
    code = ("import sys; from refimpl import corpus; corpus._clone_dir = lambda: "
            f"__import__('pathlib').Path({str(tmp_path / 'x')!r}); "
            "from verification.cli import main; "
            "sys.exit(main(['--quick', '--impl', 'refimpl', '--check', 'topology.*', "
            "'--check', 'identity.gauss_bonnet', '--no-progress']))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "unavailable (not checked): decimated-knight.off, spot.obj, annulus.obj" in proc.stderr
    assert "FAIL" not in proc.stdout
    assert re.search(r"refimpl\s+pass\s+[1-9]", proc.stdout)

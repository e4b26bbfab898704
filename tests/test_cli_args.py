"""Command-line arguments are validated, and ``--mesh`` files loaded, before any check runs
(issue 13 §5): a bad argument is exit status 2 with a message naming it, decided without
running a single study (``run_suite`` is replaced by a tripwire in the refusal tests) and
without building a mesh that would not fit in memory."""

from __future__ import annotations

import os

import pytest

from verification import cli


@pytest.fixture
def no_run(monkeypatch):
    """Fail the test if the CLI gets as far as running checks."""
    def tripwire(*args, **kwargs):
        raise AssertionError("run_suite was called: the argument was not refused up front")

    monkeypatch.setattr(cli, "run_suite", tripwire)


def _refused(capsys, args, *needles):
    code = cli.main([*args, "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("refimpl-verify: error:") and "Traceback" not in err
    for n in needles:
        assert n in err, err
    return err


def _write_obj(path, faces="f 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n"):
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n" + faces)
    return path


def test_mesh_missing_file(capsys, tmp_path, no_run):
    _refused(capsys, ["--mesh", str(tmp_path / "nope.obj")], "nope.obj", "no such file")


def test_mesh_directory(capsys, tmp_path, no_run):
    (tmp_path / "d.obj").mkdir()
    _refused(capsys, ["--mesh", str(tmp_path / "d.obj")], "is a directory")


@pytest.mark.parametrize("name", ["mesh.txt", "mesh", "mesh.obj.gz"])
def test_mesh_unknown_extension(capsys, tmp_path, name, no_run):
    _write_obj(tmp_path / name)
    _refused(capsys, ["--mesh", str(tmp_path / name)], "unknown mesh format", ".obj, .off")


def test_mesh_not_a_regular_file(capsys, tmp_path, no_run):
    os.mkfifo(tmp_path / "pipe.obj")
    _refused(capsys, ["--mesh", str(tmp_path / "pipe.obj")], "not a regular file")


def test_one_bad_mesh_among_good_ones(capsys, tmp_path, no_run):
    good = _write_obj(tmp_path / "tet.obj")
    _refused(capsys, ["--mesh", str(good), "--mesh", str(tmp_path / "gone.off")], "gone.off")


@pytest.mark.parametrize("spec,needle", [("nosuchmod:factory", "cannot import 'nosuchmod'"),
                                         ("os:getcwd", "not a verification"),
                                         ("os.path:basename", "without arguments")])
def test_impl_python_spec_that_cannot_be_used(capsys, spec, needle, no_run):
    _refused(capsys, ["--impl", spec, "--family", "icosphere-1"], needle)


@pytest.mark.parametrize("family", [f"icosphere-{cli.MAX_ICOSPHERE_LEVEL + 1}",
                                    "icosphere-99", "icosphere-100000"])
def test_family_beyond_the_cap(capsys, monkeypatch, family, no_run):
    from refimpl import families

    def never(*a, **k):
        raise AssertionError("the mesh was built")

    monkeypatch.setattr(families, "icosphere", never)
    _refused(capsys, ["--family", family], f"levels go up to {cli.MAX_ICOSPHERE_LEVEL}")


def test_family_unknown(capsys, no_run):
    _refused(capsys, ["--family", "dodecahedron-3"], "unknown family")


def test_report_onto_an_existing_file(capsys, tmp_path, no_run):
    (tmp_path / "report").write_text("keep me\n")
    _refused(capsys, ["--family", "icosphere-1", "--report", str(tmp_path / "report")],
             "exists and is not a directory")
    assert (tmp_path / "report").read_text() == "keep me\n"


def test_report_with_a_missing_parent(capsys, tmp_path, no_run):
    _refused(capsys, ["--family", "icosphere-1", "--report", str(tmp_path / "a" / "b")],
             "does not exist")
    assert not (tmp_path / "a").exists()


def test_json_into_a_missing_directory_is_refused_not_created(capsys, tmp_path, no_run):
    target = tmp_path / "nonexistent" / "dir" / "a.json"
    _refused(capsys, ["--family", "icosphere-1", "--json", str(target)],
             "does not exist", "create it first")
    assert not (tmp_path / "nonexistent").exists()


def test_json_onto_a_directory(capsys, tmp_path, no_run):
    _refused(capsys, ["--family", "icosphere-1", "--json", str(tmp_path)], "is a directory")


def test_valid_outputs_and_mesh_still_run(capsys, tmp_path):
    """The same options with usable values run and write their outputs (a new --report
    directory is created when its parent exists)."""
    js, rep = tmp_path / "r.json", tmp_path / "rep"
    code = cli.main(["--mesh", str(_write_obj(tmp_path / "tet.obj")), "--impl", "refimpl",
                     "--check", "topology.*", "--json", str(js), "--report", str(rep),
                     "--no-progress"])
    out = capsys.readouterr()
    assert code == 0, out.out + out.err
    assert js.is_file() and (rep / "report.md").is_file()


def test_invalid_mesh_is_announced_before_the_run_and_fails_its_load(capsys, tmp_path):
    """A file that reads but is not a valid mesh stays a failed 'load' result (exit 1), and
    is reported on stderr before any check runs."""
    bad = tmp_path / "flat.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")  # a zero-area triangle
    order = []
    real = cli.run_suite

    def spy(*a, **k):
        order.append(("run", capsys.readouterr().err))
        return real(*a, **k)

    import unittest.mock as mock

    with mock.patch.object(cli, "run_suite", spy):
        code = cli.main(["--mesh", str(bad), "--impl", "refimpl", "--check", "topology.*",
                         "--no-progress"])
    assert code == 1
    assert order and "flat.obj does not load" in order[0][1]
    assert "FAIL load mesh=flat.obj" in capsys.readouterr().out

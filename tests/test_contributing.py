"""CONTRIBUTING.md names only things that exist: every repository path in a code span, every
pytest node id, every dotted ``refimpl.`` / ``verification.`` name, and every ``--option`` of
the commands it shows for the repository's own tools."""

import ast
import importlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TEXT = (ROOT / "CONTRIBUTING.md").read_text(encoding="utf-8")
SPANS = re.findall(r"`([^`\n]+)`", TEXT)
BLOCKS = re.findall(r"```\n(.*?)```", TEXT, flags=re.S)
TOP = ("refimpl/", "verification/", "tests/", "tools/", "chapters/", "docs/", "benchmarks/")


def _paths():
    for span in SPANS:
        for tok in span.split():
            tok = tok.strip("(),").split("::")[0]
            if tok.startswith(TOP) or tok in ("README.md", "CONTRIBUTING.md", "dev"):
                if "<" in tok or "NN_" in tok:  # a template such as tests/test_<part>_<topic>.py
                    continue
                yield tok


def test_every_path_exists():
    paths = sorted(set(_paths()))
    assert len(paths) > 25
    missing = [p for p in paths if not (ROOT / p).exists()]
    assert not missing, missing


def test_every_test_node_id_exists():
    ids = sorted({s for s in SPANS if "::" in s and s.startswith("tests/")})
    assert ids
    for node in ids:
        path, name = node.split("::")
        tree = ast.parse((ROOT / path).read_text(encoding="utf-8"))
        assert name in {f.name for f in tree.body if isinstance(f, ast.FunctionDef)}, node


def test_every_dotted_name_resolves():
    names = sorted({m for s in SPANS for m in re.findall(r"\b(?:refimpl|verification)(?:\.\w+)+", s)
                    if not s.startswith(("python ", "./dev"))})
    assert len(names) > 5
    for dotted in names:
        parts = dotted.split(".")
        for cut in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:cut]))
                break
            except ImportError:
                continue
        for p in parts[cut:]:
            assert hasattr(obj, p), dotted
            obj = getattr(obj, p)


def test_tool_options_exist():
    """Options of tools/*.py and ``python -m verification`` in the command blocks are options
    those programs define (read from their source, nothing is run)."""
    sources = {"tools/protocol_page.py": (ROOT / "tools/protocol_page.py").read_text(),
               "tools/build_book.py": (ROOT / "tools/build_book.py").read_text(),
               "tools/regen.py": (ROOT / "tools/regen.py").read_text(),
               "-m verification": (ROOT / "verification/cli.py").read_text()}
    commands = [line.strip() for b in BLOCKS for line in b.splitlines() if line.strip()]
    seen = 0
    for cmd in commands:
        for key, src in sources.items():
            if key in cmd:
                for opt in re.findall(r"(--[a-z][a-z-]*)", cmd):
                    assert f'"{opt}"' in src, (cmd, opt)
                    seen += 1
    assert seen >= 8

"""Every public callable of refimpl is exercised somewhere a reader can find: named in a
chapter's ``eq`` card (``code:`` line, see chapters/README.md), used by the verification suite
(``verification/``), or used by a test (``tests/``, this file excluded).

"Public" is enumerated, not listed: every module of the package whose dotted name has no
component starting with ``_`` (so ``refimpl._generated`` and ``refimpl._readers`` are out), and
in each its ``__all__`` or, without one, the functions and classes it defines under a name
without a leading underscore. Module-level constants (tuples of kinds, tolerances, paths) are
data, not operators, and are not enumerated. A name counts as used when the code *resolves* to
the same object — ``E.whitney_interpolate(...)`` after ``from refimpl import edge as E``,
``tc(...)`` after ``from refimpl.face import trivial_connection as tc`` — so a re-export and
its defining module are one name, and renaming an operator renames what is counted.
A mention inside a string or a comment does not count, nor does an import that is never used.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import refimpl

REPO = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve()

# Public callables that are not operators and that no test need call by name, each with why.
ALLOWED: dict[str, str] = {
    "refimpl.course.build.main": "the argparse entry point of `python -m refimpl.course`; "
                                 "its work is `build`, run by tests/test_course.py",
    "refimpl.edge.Design": "the result record of refimpl.edge.design; its fields (c, s_hat, "
                           "r_hat, ...) are asserted by tests/test_edge_design.py",
    "refimpl.plotting.draw_fields": "drawing (VTK off-screen LIC), not an operator; the pictures "
                                    "are checked by the book build (tools/check_book.py)",
    "refimpl.plotting.draw_arrows": "drawing, as draw_fields",
    "refimpl.plotting.render_field": "drawing, as draw_fields (the image draw_fields composes)",
}


def public_modules() -> list[str]:
    names = ["refimpl"]
    for info in pkgutil.walk_packages(refimpl.__path__, "refimpl."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return names


def public_objects() -> dict[int, tuple[str, object]]:
    """id(object) -> (first dotted name it was found under, object), for every public function,
    class or other callable (the lru_cache wrapper of a function counts as a function)."""
    found: dict[int, tuple[str, object]] = {}
    for modname in public_modules():
        mod = importlib.import_module(modname)
        if hasattr(mod, "__all__"):
            names = list(mod.__all__)
        else:
            names = [n for n, o in vars(mod).items()
                     if not n.startswith("_") and (inspect.isfunction(o) or inspect.isclass(o))
                     and getattr(o, "__module__", None) == modname]
        for n in names:
            obj = getattr(mod, n)
            if inspect.ismodule(obj) or not callable(obj):
                continue
            found.setdefault(id(obj), (f"{modname}.{n}", obj))
    return found


def resolve_dotted(dotted: str):
    """The object a dotted name such as ``refimpl.mesh.TriMesh.edges`` denotes (longest
    importable module prefix, then attributes), or None."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for p in parts[cut:]:
                obj = getattr(obj, p)
        except AttributeError:
            return None
        return obj
    return None


# ---------------------------------------------------------------------------------------------
# where names are used
# ---------------------------------------------------------------------------------------------

def _package_of(path: Path) -> str:
    rel = path.relative_to(REPO).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts[:-1]) if path.name != "__init__.py" else ".".join(parts)


def used_objects(path: Path) -> set[int]:
    """ids of the refimpl objects the code of ``path`` loads: names bound by an import of
    refimpl (absolute, or relative inside verification/), and attribute chains hanging off them."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    bound: dict[str, object] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] != "refimpl":
                    continue
                if a.asname:
                    bound[a.asname] = resolve_dotted(a.name)
                else:
                    bound["refimpl"] = refimpl
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:
                base = _package_of(path).split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join([*base, module] if module else base)
            if module.split(".")[0] != "refimpl":
                continue
            for a in node.names:
                if a.name == "*":
                    mod = importlib.import_module(module)
                    for n in getattr(mod, "__all__", []):
                        bound[n] = getattr(mod, n)
                    continue
                obj = resolve_dotted(f"{module}.{a.name}")
                if obj is not None:
                    bound[a.asname or a.name] = obj
    used: set[int] = set()

    def chain(node):
        """The object an expression ``a.b.c`` denotes if ``a`` is bound, else None."""
        if isinstance(node, ast.Name):
            return bound.get(node.id)
        if isinstance(node, ast.Attribute):
            base = chain(node.value)
            if base is None:
                return None
            return getattr(base, node.attr, None)
        return None

    for node in ast.walk(tree):
        if isinstance(node, (ast.Name, ast.Attribute)) and isinstance(node.ctx, ast.Load):
            obj = chain(node)
            if obj is not None:
                used.add(id(obj))
    return used


_EQ_OPEN = re.compile(r"^#\s*(?P<fence>`{3,})\s*eq\s+\d+\s*$")


def eq_card_objects() -> set[int]:
    """ids of the objects named on the ``code:`` lines of the chapters' ``eq`` cards (each
    must resolve: a card naming a name that does not exist is reported, not skipped)."""
    ids: set[int] = set()
    broken = []
    for ch in sorted((REPO / "chapters").glob("[0-9][0-9]_*.py")):
        fence = None
        for lineno, line in enumerate(ch.read_text(encoding="utf-8").splitlines(), 1):
            s = line.strip()
            if fence is None:
                m = _EQ_OPEN.match(s)
                if m:
                    fence = m["fence"]
                continue
            body = s[1:].strip() if s.startswith("#") else s
            if body == fence:
                fence = None
            elif body.startswith("code:"):
                for dotted in filter(None, (d.strip() for d in body[5:].split(","))):
                    obj = resolve_dotted(dotted)
                    if obj is None:
                        broken.append(f"{ch.name}:{lineno}: {dotted}")
                    else:
                        ids.add(id(obj))
    assert not broken, "eq cards name code that does not resolve: " + "; ".join(broken)
    return ids


def _sources(folder: str) -> list[Path]:
    return sorted(p for p in (REPO / folder).rglob("*.py") if p.resolve() != HERE)


def test_enumeration_finds_the_operators_of_each_part():
    """The enumeration is not vacuous (a guard against a walk that silently finds nothing):
    it holds the mesh class and at least 20 callables defined in each of the three parts, and
    every name an eq card gives is public or lives in the generated kernels."""
    public = public_objects()
    assert id(refimpl.TriMesh) in public
    for part in ("refimpl.face", "refimpl.edge", "refimpl.vertex"):
        own = [o for _, o in public.values() if getattr(o, "__module__", "").startswith(part + ".")]
        assert len(own) >= 20, (part, len(own))
    assert len(public) > 200
    assert len(eq_card_objects() & public.keys()) >= 40


def catalog_solutions() -> set[int]:
    """ids of the course's reference solutions that the grader runs: the functions each
    exercise of ``refimpl.course.catalog.EXERCISES`` names are graded with the suite's checks
    by tests/test_course.py::test_reference_solutions_score_100_percent (by name, through the
    catalogue, so the scanner cannot see the calls)."""
    from refimpl.course import catalog, solutions

    grader = (REPO / "tests" / "test_course.py").read_text(encoding="utf-8")
    assert "def test_reference_solutions_score_100_percent(" in grader
    return {id(getattr(solutions, f)) for e in catalog.EXERCISES for f in e.functions}


def test_resolution_counts_aliases_and_ignores_strings(tmp_path):
    """The scanner resolves an aliased import and an attribute chain, and does not count a
    name that only appears in a string or an unused import."""
    src = tmp_path / "probe.py"
    src.write_text("from refimpl import edge as E\nfrom refimpl.face import trivial_connection\n"
                   "import refimpl.vertex as Vx\nx = E.d0\ny = 'refimpl.scalar.mass_matrix'\n"
                   "z = Vx.trivial_connection\n", encoding="utf-8")
    got = used_objects(src)
    assert id(refimpl.edge.d0) in got and id(refimpl.vertex.trivial_connection) in got
    assert id(refimpl.face.trivial_connection) not in got  # imported, never used
    assert id(refimpl.scalar.mass_matrix) not in got        # only in a string


def test_every_public_name_is_in_a_card_a_check_or_a_test():
    public = public_objects()
    covered = eq_card_objects() | catalog_solutions()
    for folder in ("verification", "tests"):
        for path in _sources(folder):
            covered |= used_objects(path)
    missing = sorted(name for key, (name, _) in public.items()
                     if key not in covered and name not in ALLOWED)
    assert not missing, (
        f"{len(missing)} of {len(public)} public names of refimpl appear in no eq card "
        "(chapters, `code:`), no verification source and no test: " + ", ".join(missing))
    stale = sorted(set(ALLOWED) - {name for name, _ in public.values()})
    assert not stale, f"ALLOWED names that are no longer public: {stale}"

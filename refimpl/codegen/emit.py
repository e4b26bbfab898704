"""Deterministic emitter: named sympy expressions -> a module of numpy kernels.

A chapter derives per-element quantities (hat-function gradients, element
mass and stiffness matrices, ...) in sympy and hands them to :func:`publish`,
which prints one Python module under ``refimpl/_generated/`` with one function
per expression. Every function is vectorized over a batch of elements: an
input declared with component shape ``S`` is passed as an array of shape
``(..., *S)`` and the result of an expression of shape ``R`` comes back with
shape ``(..., *R)`` (the leading batch axes of all inputs broadcast).

Determinism (``tools/regen.py --check`` compares bytes):

* function arguments are the declared array inputs sorted by name; functions
  appear sorted by name;
* common subexpressions come from ``sympy.cse`` with the fixed names
  ``x0, x1, ...`` (``numbered_symbols("x")``) and canonical ordering;
* printing uses :class:`sympy.printing.numpy.NumPyPrinter` with every setting
  pinned in :data:`PRINTER_SETTINGS`; the only import is ``numpy``;
* the header records the chapter, the cell and the sympy version, so a sympy
  upgrade shows up as a reviewed diff.

Where the module goes is decided by the environment, so that the same chapter
file serves the book and the regeneration tool:

* ``REFIMPL_GENERATED_DIR`` set: write ``<dir>/<module>.py`` (this is what
  ``tools/regen.py`` does, one fresh directory per chapter);
* unset: write nothing; compare the rendered text with the checked-in file and
  report whether it is up to date (what a reader running the chapter sees).

``REFIMPL_CODEGEN_ONLY=1`` tells chapters to skip cells that do not feed the
emitter (plots, demonstrations on large meshes); see :func:`codegen_only`.
"""

from __future__ import annotations

import itertools
import keyword
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import sympy
from sympy.printing.numpy import NumPyPrinter

__all__ = [
    "ArrayInput",
    "Kernel",
    "PublishResult",
    "codegen_only",
    "render_module",
    "publish",
    "GENERATED_DIR_ENV",
    "CODEGEN_ONLY_ENV",
    "CHECKED_IN_DIR",
]

GENERATED_DIR_ENV = "REFIMPL_GENERATED_DIR"
CODEGEN_ONLY_ENV = "REFIMPL_CODEGEN_ONLY"
CHECKED_IN_DIR = Path(__file__).resolve().parents[1] / "_generated"

# Elements are processed in blocks so that the cse temporaries of one block
# (a few dozen arrays of this length) stay in cache instead of allocating
# dozens of full-length arrays on million-face meshes.
CHUNK = 16384

PRINTER_SETTINGS = {
    "fully_qualified_modules": True,
    "inline": True,
    "allow_unknown_functions": False,
    "standard": "python3",
    "precision": 17,
    "full_prec": "auto",
    "order": None,
    "human": True,
    "contract": False,
    "user_functions": {},
}

_CSE_NAME = re.compile(r"^x\d+$")
_RESERVED = {"numpy", "_out", "_s", "_e", "_n", "_batch", "_CHUNK", "_as_batch"}
_DTYPES = ("float64", "complex128")

# One writer per generated file: writing the same path twice in one process
# is a bug in the chapter, not something to silently overwrite.
_published: set[str] = set()


def codegen_only() -> bool:
    """True when the chapter runs only to emit kernels (``REFIMPL_CODEGEN_ONLY``)."""
    return os.environ.get(CODEGEN_ONLY_ENV, "") not in ("", "0")


class _Printer(NumPyPrinter):
    # numpy evaluates x**(-1.0) through the generic power loop on some
    # versions; a division is exact and never slower.
    def _print_Pow(self, expr, rational=False):
        if expr.exp.is_Integer and expr.exp < 0:
            base = self.parenthesize(expr.base, sympy.printing.precedence.PRECEDENCE["Pow"])
            if expr.exp == -1:
                return f"1/{base}"
            return f"1/{base}**{-int(expr.exp)}"
        return super()._print_Pow(expr, rational=rational)


def _printer() -> _Printer:
    return _Printer(dict(PRINTER_SETTINGS))


def _print(printer: _Printer, expr, kernel: str) -> str:
    try:
        return printer.doprint(expr)
    except sympy.printing.codeprinter.PrintMethodNotImplementedError as exc:
        raise ValueError(f"kernel {kernel}: cannot print with numpy only ({exc})") from exc


@dataclass(frozen=True)
class ArrayInput:
    """One array argument of a kernel.

    ``symbols`` is a sympy Matrix/Array (or a single Symbol) whose entries are
    the symbols the expressions use; the generated function receives an array
    of shape ``(..., *symbols.shape)`` and binds each symbol to the matching
    slice. ``doc`` states the meaning, shape and units for the docstring.
    """

    name: str
    symbols: object
    doc: str
    dtype: str = "float64"

    @property
    def array(self) -> sympy.Array:
        s = self.symbols
        if isinstance(s, sympy.MatrixBase):
            return sympy.Array(s.tolist())
        return sympy.Array(s)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self.array.shape)

    def entries(self):
        """(index tuple, Symbol) pairs in row-major order."""
        arr = self.array
        if arr.shape == ():
            return [((), arr[()])]
        return [(idx, arr[idx]) for idx in itertools.product(*(range(n) for n in arr.shape))]


@dataclass(frozen=True)
class Kernel:
    """A named expression to emit as ``def <name>(<inputs sorted by name>)``.

    ``expr`` is a sympy scalar, Matrix or Array; ``doc`` is the docstring body
    and must state what the output means, its shape and its units.
    ``intermediates`` is an ordered tuple of ``(Symbol, expression)`` pairs
    printed right after the inputs are unpacked (each may use the inputs and
    earlier intermediates); it lets a chapter name quantities such as edge
    vectors once instead of leaving cse to rediscover them as sums of negated
    coordinates.
    """

    name: str
    expr: object
    inputs: tuple
    doc: str
    dtype: str = "float64"
    intermediates: tuple = ()

    @property
    def out_array(self) -> sympy.Array:
        e = self.expr
        if isinstance(e, sympy.MatrixBase):
            return sympy.Array(e.tolist())
        if isinstance(e, sympy.NDimArray):
            return sympy.Array(e)
        return sympy.Array(sympy.sympify(e))

    @property
    def out_shape(self) -> tuple[int, ...]:
        return tuple(self.out_array.shape)


@dataclass(frozen=True)
class PublishResult:
    module: str
    text: str
    path: Path
    written: bool
    up_to_date: bool | None


def _check_identifier(name: str, what: str) -> None:
    if not name.isidentifier() or keyword.iskeyword(name) or name.startswith("_"):
        raise ValueError(f"{what} {name!r} is not a public Python identifier")
    if name in _RESERVED or _CSE_NAME.match(name):
        raise ValueError(f"{what} {name!r} collides with a name the emitter uses")


def _validate(kernel: Kernel) -> list[ArrayInput]:
    _check_identifier(kernel.name, "kernel name")
    if kernel.dtype not in _DTYPES:
        raise ValueError(f"kernel {kernel.name}: dtype must be one of {_DTYPES}")
    inputs = sorted(kernel.inputs, key=lambda a: a.name)
    names = [a.name for a in inputs]
    if len(set(names)) != len(names):
        raise ValueError(f"kernel {kernel.name}: duplicate input names {names}")
    bound: dict[sympy.Symbol, str] = {}
    for a in inputs:
        _check_identifier(a.name, "input name")
        if a.dtype not in _DTYPES:
            raise ValueError(f"input {a.name}: dtype must be one of {_DTYPES}")
        for _, sym in a.entries():
            if not isinstance(sym, sympy.Symbol):
                raise ValueError(f"input {a.name}: entries must be Symbols, got {sym!r}")
            _check_identifier(sym.name, "symbol")
            if sym.name in names:
                raise ValueError(f"symbol {sym.name} shadows an input name")
            if sym in bound:
                raise ValueError(f"symbol {sym} bound twice ({bound[sym]}, {a.name})")
            bound[sym] = a.name
    for sym, e in kernel.intermediates:
        if not isinstance(sym, sympy.Symbol):
            raise ValueError(f"intermediate {sym!r} must be a Symbol")
        _check_identifier(sym.name, "intermediate")
        if sym in bound or sym.name in names:
            raise ValueError(f"intermediate {sym} is already bound")
        unbound = sorted(str(x) for x in sympy.sympify(e).free_symbols if x not in bound)
        if unbound:
            raise ValueError(f"intermediate {sym} uses unbound symbols {unbound}")
        bound[sym] = "intermediate"
    out = kernel.out_array
    entries = [out[()]] if out.shape == () else list(sympy.flatten(out.tolist()))
    free = set().union(*(sympy.sympify(e).free_symbols for e in entries))
    missing = sorted(str(s) for s in free if s not in bound)
    if missing:
        raise ValueError(f"kernel {kernel.name}: symbols {missing} are not bound to any input")
    return inputs


def _shape_str(shape: tuple[int, ...]) -> str:
    return "(..." + "".join(f", {n}" for n in shape) + ")"


def _tuple_str(shape: tuple[int, ...]) -> str:
    if len(shape) == 1:
        return f"({shape[0]},)"
    return "(" + ", ".join(str(n) for n in shape) + ")"


def _indent(text: str, prefix: str) -> str:
    return "\n".join((prefix + line) if line.strip() else "" for line in text.splitlines())


def _render_kernel(kernel: Kernel) -> tuple[str, set[str]]:
    inputs = _validate(kernel)
    printer = _printer()
    out = kernel.out_array
    out_shape = kernel.out_shape
    out_idx = list(itertools.product(*(range(n) for n in out_shape))) if out_shape else [()]
    exprs = [sympy.sympify(out[i]) for i in out_idx]
    replacements, reduced = sympy.cse(
        exprs, symbols=sympy.numbered_symbols("x"), order="canonical"
    )

    lines: list[str] = []
    sig = ", ".join(a.name for a in inputs)
    lines.append(f"def {kernel.name}({sig}):")
    doc = [kernel.doc.strip(), "", "Parameters", "----------"]
    for a in inputs:
        doc.append(f"{a.name} : array_like, shape {_shape_str(a.shape)}, {a.dtype}")
        doc.extend("    " + ln for ln in a.doc.strip().splitlines())
    doc += ["", "Returns", "-------", f"numpy.ndarray, shape {_shape_str(out_shape)}, {kernel.dtype}"]
    lines.append('    """' + _indent("\n".join(doc), "    ").lstrip())
    lines.append('    """')
    args = ", ".join(f"({a.name}, {_tuple_str(a.shape)}, numpy.{a.dtype})" for a in inputs)
    names = ", ".join(a.name for a in inputs)
    lines.append(f"    _batch, ({names},) = _as_batch(({args},))")
    lines.append(f"    _n = {inputs[0].name}.shape[0]")
    full = f"(_n, {', '.join(map(str, out_shape))})" if out_shape else "(_n,)"
    lines.append(f"    _out = numpy.empty({full}, dtype=numpy.{kernel.dtype})")
    lines.append("    for _s in range(0, _n, _CHUNK):")
    lines.append("        _e = _s + _CHUNK")
    for a in inputs:
        for idx, sym in a.entries():
            sub = "".join(f", {i}" for i in idx)
            lines.append(f"        {sym.name} = {a.name}[_s:_e{sub}]")
    for sym, sub_expr in kernel.intermediates:
        lines.append(f"        {sym.name} = {_print(printer, sub_expr, kernel.name)}")
    for sym, sub_expr in replacements:
        lines.append(f"        {sym.name} = {_print(printer, sub_expr, kernel.name)}")
    for idx, e in zip(out_idx, reduced):
        sub = "".join(f", {i}" for i in idx)
        lines.append(f"        _out[_s:_e{sub}] = {_print(printer, e, kernel.name)}")
    lines.append(f"    return _out.reshape(_batch + {_tuple_str(out_shape)})" if out_shape else "    return _out.reshape(_batch)")
    mods = set(printer.module_imports)
    if mods - {"numpy"}:
        raise ValueError(f"kernel {kernel.name} needs modules {sorted(mods)}; only numpy is allowed")
    return "\n".join(lines) + "\n", mods


_HELPER = '''
def _as_batch(args):
    # Broadcast the leading (batch) axes of all inputs and flatten them to one
    # axis so the kernel body can walk the elements in blocks.
    arrays = []
    for a, shape, dtype in args:
        a = numpy.asarray(a, dtype=dtype)
        if a.shape[a.ndim - len(shape):] != shape or a.ndim < len(shape):
            raise ValueError(f"expected an array of shape (..., {', '.join(map(str, shape))}), got {a.shape}")
        arrays.append((a, shape))
    batch = numpy.broadcast_shapes(*(a.shape[: a.ndim - len(s)] for a, s in arrays))
    flat = tuple(numpy.broadcast_to(a, batch + s).reshape((-1,) + s) for a, s in arrays)
    return batch, flat
'''


def render_module(kernels: Sequence[Kernel], *, chapter: str, cell: str, doc: str) -> str:
    """Return the full text of a generated module (pure function of its arguments)."""
    if not kernels:
        raise ValueError("a generated module needs at least one kernel")
    names = [k.name for k in kernels]
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate kernel names: {names}")
    if "\n" in cell or "\n" in chapter:
        raise ValueError("chapter and cell titles must be single lines")
    parts = [
        f"# GENERATED by {chapter} (cell {cell}) with sympy {sympy.__version__} -- do not edit",
        '"""' + doc.strip(),
        "",
        f"Regenerate with ``python tools/regen.py``; ``python tools/regen.py --check``",
        "fails on any byte difference. Every kernel is vectorized over the leading",
        "axes of its inputs and processes elements in blocks of ``_CHUNK``.",
        '"""',
        "",
        "import numpy",
        "",
        "__all__ = [" + ", ".join(f'"{n}"' for n in sorted(names)) + "]",
        "",
        f"_CHUNK = {CHUNK}",
        "",
        _HELPER.strip("\n"),
        "",
    ]
    for k in sorted(kernels, key=lambda k: k.name):
        text, _ = _render_kernel(k)
        parts += ["", text.rstrip("\n"), ""]
    return "\n".join(parts).rstrip("\n") + "\n"


def publish(
    module: str, kernels: Sequence[Kernel], *, chapter: str, cell: str, doc: str
) -> PublishResult:
    """Render ``module`` and write it where ``REFIMPL_GENERATED_DIR`` says.

    Without that variable nothing is written; the result says whether the
    checked-in ``refimpl/_generated/<module>.py`` matches byte for byte.
    """
    _check_identifier(module, "module name")
    text = render_module(kernels, chapter=chapter, cell=cell, doc=doc)
    target = os.environ.get(GENERATED_DIR_ENV)
    if target:
        path = (Path(target) / f"{module}.py").resolve()
        if str(path) in _published:
            raise RuntimeError(f"{path} was already written in this process (one writer per file)")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(text.encode("utf-8"))
        _published.add(str(path))
        return PublishResult(module, text, path, True, None)
    path = CHECKED_IN_DIR / f"{module}.py"
    current = path.read_bytes() if path.exists() else None
    return PublishResult(module, text, path, False, current == text.encode("utf-8"))

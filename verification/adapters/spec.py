"""``--impl SPEC``: how an implementation is named on the command line.

A spec is one of

- a **built-in name** registered in :mod:`verification.adapters` (``refimpl``, ``libigl``,
  ``gpytoolbox``, ``potpourri3d``, ...);
- ``module.path:factory`` — a third-party Python adapter: ``factory`` is looked up in the
  importable module ``module.path`` and called with no arguments; it must return an
  :class:`~verification.adapters.base.Implementation`;
- a **directory** (an existing path, or anything containing a path separator) holding a
  ``manifest.json``/``manifest.toml`` for the file adapter
  (:mod:`verification.adapters.file_adapter`).

:func:`factory_for` turns a spec into a zero-argument, picklable factory (so worker processes
can rebuild the adapter); :func:`check_spec` validates a spec cheaply (exit status 2 on a bad
spec, before any check runs).
"""

from __future__ import annotations

import functools
import importlib
import os
import re
from pathlib import Path
from typing import Callable

from ..errors import UnknownImplementation
from .base import Implementation

_MODULE_FACTORY = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


def kind_of(spec: str) -> str:
    """``"builtin"``, ``"python"`` or ``"directory"`` (raises UnknownImplementation)."""
    from . import names

    if spec in names():
        return "builtin"
    if os.path.isdir(spec):
        return "directory"
    if _MODULE_FACTORY.match(spec) and os.sep not in spec:
        return "python"
    if os.sep in spec or spec.startswith("."):
        raise UnknownImplementation(f"--impl {spec!r}: no such directory")
    raise UnknownImplementation(
        f"--impl {spec!r} is not a registered adapter ({', '.join(names())}), not "
        "'module.path:factory' and not an existing directory")


def _create_python(spec: str) -> Implementation:
    mod_name, attr = spec.split(":")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise UnknownImplementation(f"--impl {spec!r}: cannot import {mod_name!r}: {exc}") from exc
    factory = getattr(mod, attr, None)
    if not callable(factory):
        raise UnknownImplementation(f"--impl {spec!r}: {mod_name} has no callable {attr!r}")
    try:
        impl = factory()
    except TypeError as exc:
        raise UnknownImplementation(f"--impl {spec!r}: {attr} cannot be called without "
                                    f"arguments: {exc}") from exc
    if not isinstance(impl, Implementation):
        raise UnknownImplementation(
            f"--impl {spec!r}: {attr}() returned {type(impl).__name__}, not a "
            "verification.adapters.base.Implementation")
    return impl


def _create_directory(spec: str) -> Implementation:
    from .file_adapter import FileAdapter

    return FileAdapter(Path(spec))


def create_from_spec(spec: str) -> Implementation:
    """Instantiate the implementation named by ``spec`` (see module docstring)."""
    from . import create

    kind = kind_of(spec)
    if kind == "builtin":
        return create(spec)
    if kind == "python":
        return _create_python(spec)
    return _create_directory(spec)


def factory_for(spec: str) -> Callable[[], Implementation]:
    """A picklable zero-argument factory for ``spec`` (validated first)."""
    kind_of(spec)
    return functools.partial(create_from_spec, spec)

"""Registry of implementation adapters.

Add an adapter with ``@register("name")`` on a zero-argument factory (usually the class), or,
for an adapter of this package, one entry in :data:`BUILTIN`. Its module is imported only when
the adapter is created, so that an optional library that is not installed only fails when it
is requested. The file adapter is not registered: ``--impl DIR`` (a directory with a manifest)
builds one (:mod:`verification.adapters.spec`, :mod:`verification.adapters.file_adapter`).
"""

from __future__ import annotations

import importlib
from typing import Callable

from ..errors import UnknownImplementation
from .base import (
    INTEGER_OPERATORS,
    MASS_KINDS,
    MATRIX_OPERATORS,
    OPERATORS,
    VECTOR_OPERATORS,
    Implementation,
    mass_key,
)

REFERENCE = "refimpl"
_FACTORIES: dict[str, Callable[[], Implementation]] = {}


def register(name: str):
    """Decorator: register ``factory`` (a zero-argument callable returning an Implementation)."""

    def deco(factory: Callable[[], Implementation]):
        if name in _FACTORIES:
            raise ValueError(f"adapter {name!r} is already registered")
        _FACTORIES[name] = factory
        return factory

    return deco


def names() -> list[str]:
    return list(_FACTORIES)


def create(name: str) -> Implementation:
    """Instantiate the adapter registered as ``name``.

    Raises :class:`UnknownImplementation` for an unregistered name; import errors of the
    wrapped library propagate (the CLI reports them as a failed "adapter" result).
    """
    try:
        factory = _FACTORIES[name]
    except KeyError:
        raise UnknownImplementation(
            f"no implementation adapter named {name!r}; registered: {', '.join(names())}"
        ) from None
    return factory()


#: The adapters of this package: name -> (module, class).
BUILTIN: dict[str, tuple[str, str]] = {
    "refimpl": ("refimpl_adapter", "RefimplAdapter"),
    "libigl": ("libigl_adapter", "LibiglAdapter"),
    "gpytoolbox": ("gpytoolbox_adapter", "GpytoolboxAdapter"),
    "potpourri3d": ("potpourri3d_adapter", "Potpourri3dAdapter"),
}


def _lazy(module: str, cls: str) -> Callable[[], Implementation]:
    def factory() -> Implementation:
        return getattr(importlib.import_module(f".{module}", __name__), cls)()

    factory.__name__ = f"_{module}"
    return factory


for _name, (_module, _cls) in BUILTIN.items():
    register(_name)(_lazy(_module, _cls))


__all__ = [
    "BUILTIN",
    "INTEGER_OPERATORS",
    "MASS_KINDS",
    "MATRIX_OPERATORS",
    "OPERATORS",
    "REFERENCE",
    "VECTOR_OPERATORS",
    "Implementation",
    "create",
    "mass_key",
    "names",
    "register",
]

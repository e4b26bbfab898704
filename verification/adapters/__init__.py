"""Registry of implementation adapters.

Add an adapter with ``@register("name")`` on a zero-argument factory (usually the class);
factories are imported lazily so that an optional library that is not installed only fails
when it is requested. Later adapters (gpytoolbox, potpourri3d, file-based) register here.
"""

from __future__ import annotations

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


@register("refimpl")
def _refimpl() -> Implementation:
    from .refimpl_adapter import RefimplAdapter

    return RefimplAdapter()


@register("libigl")
def _libigl() -> Implementation:
    from .libigl_adapter import LibiglAdapter

    return LibiglAdapter()


@register("gpytoolbox")
def _gpytoolbox() -> Implementation:
    from .gpytoolbox_adapter import GpytoolboxAdapter

    return GpytoolboxAdapter()


@register("potpourri3d")
def _potpourri3d() -> Implementation:
    from .potpourri3d_adapter import Potpourri3dAdapter

    return Potpourri3dAdapter()


__all__ = [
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

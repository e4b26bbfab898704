"""Typed errors of the verification suite.

Every failure the suite can diagnose has its own class so that callers (the CLI, tests, other
tools) can tell "the implementation is wrong" from "the suite was misused".
"""

from __future__ import annotations


class VerificationError(Exception):
    """Base class of all errors raised by :mod:`verification`."""


class UnsupportedOperator(VerificationError):
    """An implementation was asked for an operator it does not declare in ``provides``."""

    def __init__(self, implementation: str, operator: str, reason: str | None = None):
        self.implementation = implementation
        self.operator = operator
        self.reason = reason
        msg = f"implementation {implementation!r} does not provide {operator!r}"
        super().__init__(msg + (f": {reason}" if reason else ""))


class AdapterOutputError(VerificationError):
    """An adapter returned something that violates the canonical shape/type of an operator.

    This is a finding about the implementation (wrong layout, wrong size), not a suite bug.
    """


class UnknownImplementation(VerificationError):
    """``--impl NAME`` names no registered adapter."""


class UnknownMesh(VerificationError):
    """A family spec or corpus name could not be resolved."""


class UsageError(VerificationError):
    """A command-line argument names something that cannot be used (a missing mesh file, an
    output path whose directory does not exist, a family beyond the size cap); exit status 2
    before any check runs."""


class FileAdapterError(VerificationError):
    """A file-adapter directory, its manifest or one of its files is malformed or unsafe.

    The message says which manifest entry and file, and what is wrong; it never quotes the
    content or the checksum of any file (see :mod:`verification.adapters.file_adapter`).
    The CLI treats it as a usage error (exit status 2).
    """
class UnknownOperatorName(VerificationError):
    """An adapter's ``provides`` (or ``--require``) names an operator the registry does not
    know; the message names the nearest registered name."""

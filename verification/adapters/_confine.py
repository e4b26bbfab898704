"""Opening files named by an untrusted manifest, confined to one directory.

A manifest path is refused *lexically*, before anything is looked up on disk, when it is
absolute, contains a ``..`` component, a NUL byte, or is empty. The remaining relative path is
resolved one component at a time from the directory's real path with ``lstat``; a symbolic
link is followed by reading its target (``readlink`` of an entry inside the directory) and
checking that target lexically: a relative target may not climb above the directory, an
absolute one must start with the directory's real path. So nothing outside the directory is
ever stat'ed, opened or hashed, and an error about a path that leaves the directory is the
same whether or not its target exists (no existence oracle). Only a regular file is opened
(``O_NOFOLLOW | O_NONBLOCK``, so a FIFO cannot block the suite), and the opened file must be
the inode that was resolved (a file swapped in between is refused).
"""

from __future__ import annotations

import os
import stat

from ..errors import FileAdapterError

#: Longest manifest path accepted (bytes of its UTF-8 encoding).
MAX_PATH_BYTES = 4096
#: Symbolic links followed while resolving one path (the kernel's own limit is 40).
MAX_SYMLINKS = 40


def show(text: str, limit: int = 120) -> str:
    """``repr`` of a manifest string for an error message, cut to ``limit`` characters."""
    r = repr(text)
    return r if len(r) <= limit else r[: limit - 5] + "...'"


def _components(rel: str) -> list[str]:
    return [c for c in rel.split("/") if c not in ("", ".")]


def check_lexically(rel, where: str) -> str:
    """``rel`` if it is an acceptable relative manifest path, else FileAdapterError."""
    if not isinstance(rel, str) or not rel:
        raise FileAdapterError(f"{where}: 'file' must be a non-empty string (a path relative "
                               "to the implementation directory)")
    if "\x00" in rel or len(rel.encode("utf-8", "surrogatepass")) > MAX_PATH_BYTES:
        raise FileAdapterError(f"{where}: file {show(rel)} is not a usable path (NUL byte or "
                               f"longer than {MAX_PATH_BYTES} bytes)")
    if os.path.isabs(rel) or ".." in rel.split("/"):
        raise FileAdapterError(
            f"{where}: file {show(rel)} refused: manifest paths must be relative and stay "
            "inside the implementation directory (no absolute paths, no '..')")
    if not _components(rel):
        raise FileAdapterError(f"{where}: file {show(rel)} names the directory itself")
    return rel


def _escape(where: str, rel: str) -> FileAdapterError:
    return FileAdapterError(
        f"{where}: file {show(rel)} refused: it resolves (through a symbolic link) outside "
        "the implementation directory; links must stay inside it")


def resolve_inside(root: str, rel: str, where: str) -> tuple[str, os.stat_result]:
    """Real path of ``root/rel`` and its ``lstat``, never looking outside ``root``.

    ``root`` must be a real path (``os.path.realpath``) of a directory. Raises
    FileAdapterError for an escape, a missing entry, a link loop, or an entry that is not a
    regular file.
    """
    check_lexically(rel, where)
    pending = list(reversed(_components(rel)))
    cur, hops = root, 0
    while pending:
        name = pending.pop()
        if name == "..":  # only from a link target; cur has no links, so this is lexical
            if cur == root:
                raise _escape(where, rel)
            cur = os.path.dirname(cur)
            continue
        nxt = os.path.join(cur, name)
        try:
            st = os.lstat(nxt)
        except FileNotFoundError:
            raise FileAdapterError(f"{where}: file {show(rel)} not found in the "
                                   "implementation directory") from None
        except OSError as exc:
            raise FileAdapterError(f"{where}: file {show(rel)} cannot be accessed "
                                   f"({exc.strerror})") from None
        if stat.S_ISLNK(st.st_mode):
            hops += 1
            if hops > MAX_SYMLINKS:
                raise FileAdapterError(f"{where}: file {show(rel)}: more than {MAX_SYMLINKS} "
                                       "symbolic links (a loop?)")
            try:
                target = os.readlink(nxt)
            except OSError as exc:
                raise FileAdapterError(f"{where}: file {show(rel)}: unreadable symbolic link "
                                       f"({exc.strerror})") from None
            if "\x00" in target or not target:
                raise _escape(where, rel)
            if os.path.isabs(target):
                parts = _components(target)
                base = _components(root)
                if parts[: len(base)] != base:
                    raise _escape(where, rel)
                cur, parts = root, parts[len(base):]
            else:
                parts = _components(target)
            pending.extend(reversed(parts))
            continue
        if pending and not stat.S_ISDIR(st.st_mode):
            raise FileAdapterError(f"{where}: file {show(rel)}: a path component is not a "
                                   "directory")
        cur = nxt
    if cur == root:
        raise FileAdapterError(f"{where}: file {show(rel)} names the directory itself")
    if not stat.S_ISREG(st.st_mode):
        raise FileAdapterError(f"{where}: file {show(rel)} is not a regular file")
    return cur, st


def open_inside(root: str, rel: str, where: str):
    """``(binary file object, size)`` for ``root/rel`` (see :func:`resolve_inside`)."""
    path, st = resolve_inside(root, rel, where)
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | \
        getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise FileAdapterError(f"{where}: file {show(rel)} cannot be opened "
                               f"({exc.strerror})") from None
    try:
        fst = os.fstat(fd)
        if not stat.S_ISREG(fst.st_mode) or (fst.st_dev, fst.st_ino) != (st.st_dev, st.st_ino):
            raise FileAdapterError(f"{where}: file {show(rel)} changed while it was opened")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        fh = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    return fh, fst.st_size

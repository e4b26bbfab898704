"""A strict Matrix Market reader for the file adapter (untrusted input).

The header (banner, comments, size line) is read and checked first, so that the caller can
compare the declared shape and entry count with what it expects *before* anything is
allocated. The data section is then checked line by line against the grammar below with one
linear-time regular expression (no backtracking across lines), and only data that passed is
handed to SciPy's parser (``scipy.io.mmread``, fast_matrix_market), which on its own would
accept ``0x10`` as 0, ``1e`` as 1 or ``2.5`` as the integer 2.

Grammar of an entry line (one entry per line, no blank lines between entries, blank space
allowed at the end of the file)::

    index  := [0-9]+
    real   := -?([0-9]+(\\.[0-9]*)?|\\.[0-9]+)([eE][+-]?[0-9]+)? | -?(nan|inf|infinity)
    integer:= -?[0-9]{1,18}
    coordinate: index index value [value]    array: value [value]    (2 values: complex)

(no leading ``+``, no hex, no digit separators). Errors give the line number and what was
expected; they never quote the file.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass

import numpy as np

from ..errors import FileAdapterError

#: Longest header (banner, comment lines, size line) read before the size line must appear.
MAX_HEADER_BYTES = 1 << 20
#: Most bytes an entry line may take (a generous bound: 17-digit numbers take ~25 bytes);
#: a data section longer than ``entries × MAX_ENTRY_BYTES`` is refused before it is read.
MAX_ENTRY_BYTES = 320
#: Most digits of a size-line number (so every count fits in int64).
MAX_SIZE_DIGITS = 18

_FORMATS = ("coordinate", "array")
_FIELDS = ("real", "double", "integer", "complex", "pattern")
_SYMMETRIES = ("general", "symmetric", "skew-symmetric", "hermitian")

_SP = rb"[ \t]+"
_IDX = rb"[0-9]+"
_REAL = rb"-?(?:(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|(?i:nan|inf(?:inity)?))"
_INT = rb"-?[0-9]{1,18}"


def _line_patterns(fmt: str, field: str):
    value = _INT if field == "integer" else _REAL
    if field == "complex":
        value = value + _SP + value
    body = (_IDX + _SP + _IDX + _SP + value) if fmt == "coordinate" else value
    line = rb"[ \t]*" + body + rb"[ \t]*"
    return (re.compile(rb"(?:" + line + rb"\r?\n)*+"),
            re.compile(rb"(" + line + rb")?[ \t\r\n]*"))


_PATTERNS = {(f, fl): _line_patterns(f, fl) for f in _FORMATS
             for fl in ("real", "integer", "complex")}


@dataclass(frozen=True)
class Header:
    format: str  # "coordinate" or "array"
    field: str  # "real", "integer" or "complex"
    symmetry: str
    shape: tuple[int, int]
    entries: int  # entry lines in the data section
    header_bytes: int
    header_lines: int

    @property
    def dense(self) -> bool:
        return self.format == "array"


def read_header(fh, where: str) -> Header:
    """Parse banner, comments and size line from ``fh`` (at offset 0); call
    :func:`check_size` before :func:`read_body`."""
    banner = fh.readline(1024)
    if not banner.lower().startswith(b"%%matrixmarket"):
        raise FileAdapterError(f"{where}: not a Matrix Market file (line 1 must be the "
                               "'%%MatrixMarket matrix <format> <field> <symmetry>' banner)")
    try:
        words = banner.decode("ascii").lower().split()
    except UnicodeDecodeError:
        words = []
    if len(words) != 5 or words[1] != "matrix" or words[2] not in _FORMATS or \
            words[3] not in _FIELDS or words[4] not in _SYMMETRIES:
        raise FileAdapterError(
            f"{where}: line 1: banner must be '%%MatrixMarket matrix <format> <field> "
            f"<symmetry>' with format {'/'.join(_FORMATS)}, field real/integer/complex and "
            f"symmetry {'/'.join(_SYMMETRIES)}")
    fmt, field, sym = words[2], words[3], words[4]
    if field == "pattern":
        raise FileAdapterError(f"{where}: line 1: 'pattern' matrices carry no values; write "
                               "the values (field real, integer or complex)")
    field = "real" if field == "double" else field
    if sym == "hermitian" and field != "complex":
        raise FileAdapterError(f"{where}: line 1: 'hermitian' needs field 'complex'")
    used, lines = len(banner), 1
    while True:
        line = fh.readline(MAX_HEADER_BYTES - used + 1)
        used += len(line)
        lines += 1
        if not line:
            raise FileAdapterError(f"{where}: no size line after the banner (end of file)")
        if used > MAX_HEADER_BYTES:
            raise FileAdapterError(f"{where}: no size line in the first {MAX_HEADER_BYTES} "
                                   "bytes")
        if line.startswith(b"%") or not line.strip():
            continue
        break
    toks = line.split()
    want = 3 if fmt == "coordinate" else 2
    if len(toks) != want or not all(t.isdigit() and len(t) <= MAX_SIZE_DIGITS for t in toks):
        raise FileAdapterError(
            f"{where}: line {lines}: size line must be {want} decimal integers "
            f"({'rows columns entries' if want == 3 else 'rows columns'}), at most "
            f"{MAX_SIZE_DIGITS} digits each")
    rows, cols = int(toks[0]), int(toks[1])
    if sym != "general" and rows != cols:
        raise FileAdapterError(f"{where}: line {lines}: a {sym} matrix must be square, "
                               f"declared {rows} x {cols}")
    if fmt == "coordinate":
        entries = int(toks[2])
        if entries > rows * cols:
            raise FileAdapterError(f"{where}: line {lines}: {entries} entries declared for a "
                                   f"{rows} x {cols} matrix")
    elif sym == "general":
        entries = rows * cols
    elif sym == "skew-symmetric":
        entries = rows * (rows - 1) // 2
    else:
        entries = rows * (rows + 1) // 2
    return Header(fmt, field, sym, (rows, cols), entries, used, lines)


def check_size(header: Header, size: int, where: str) -> None:
    """Refuse a ``size``-byte file that cannot hold, or holds far more than, the declared
    entries (before its data are read)."""
    per_line = (2 if header.format == "coordinate" else 0) + (2 if header.field == "complex"
                                                               else 1)
    data, entries = size - header.header_bytes, header.entries
    if data < entries * 2 * per_line - 1:
        raise FileAdapterError(
            f"{where}: the size line declares {entries} entries but the file has only {data} "
            "bytes after it (truncated, or the header lies)")
    if data > entries * MAX_ENTRY_BYTES + 4096:
        raise FileAdapterError(
            f"{where}: {data} bytes of data for {entries} declared entries (more than "
            f"{MAX_ENTRY_BYTES} bytes per entry)")


def _line_of(data: bytes, pos: int, header: Header) -> int:
    return header.header_lines + data.count(b"\n", 0, pos) + 1


def read_body(fh, header: Header, where: str):
    """The matrix: an ndarray (array format) or a duplicate-free scipy COO matrix
    (coordinate format, symmetric storage expanded). ``fh`` must be just after the header."""
    data = fh.read()
    many, last = _PATTERNS[(header.format, header.field)]
    m = many.match(data)
    pos = m.end()
    tail = last.fullmatch(data, pos)
    if tail is None:
        line = _line_of(data, pos, header)
        shape = {"coordinate": "<row> <column> <value>", "array": "<value>"}[header.format]
        kind = "integer" if header.field == "integer" else "decimal number"
        extra = " (real and imaginary part)" if header.field == "complex" else ""
        raise FileAdapterError(
            f"{where}: line {line}: malformed entry or blank line: expected '{shape}' with "
            f"each value a {kind}{extra}; no '+' sign, hex, digit separators or other text")
    found = data.count(b"\n", 0, pos) + (tail.group(1) is not None)
    if found != header.entries:
        raise FileAdapterError(f"{where}: the size line declares {header.entries} entries, "
                               f"the file has {found}")
    return _parse(data, header, where)


def _parse(data: bytes, header: Header, where: str):
    import scipy.io as sio

    sym = header.symmetry if header.dense else "general"
    # symmetric coordinate storage is expanded here (not by the parser) so that an entry given
    # in both triangles is caught as a duplicate instead of being summed
    banner = (f"%%MatrixMarket matrix {header.format} {header.field} {sym}\n"
              f"{header.shape[0]} {header.shape[1]}"
              f"{'' if header.dense else f' {header.entries}'}\n").encode()
    try:
        A = sio.mmread(io.BytesIO(banner + data))
    except Exception as exc:  # noqa: BLE001  (only our own text below: never the file's)
        n = re.match(r"Line (\d+):", str(exc))
        line = f"line {int(n.group(1)) - 2 + header.header_lines}: " if n else ""
        raise FileAdapterError(f"{where}: {line}value out of range or unreadable "
                               f"({type(exc).__name__})") from None
    if header.dense:
        return np.asarray(A)
    A = A.tocoo() if hasattr(A, "tocoo") else A
    r, c, v = (np.asarray(A.row, dtype=np.int64), np.asarray(A.col, dtype=np.int64),
               np.asarray(A.data))
    if header.symmetry != "general":
        diag = r == c
        if header.symmetry == "skew-symmetric" and np.any(v[diag] != 0):
            k = int(np.flatnonzero(diag & (v != 0))[0])
            raise FileAdapterError(f"{where}: line {header.header_lines + k + 1}: diagonal "
                                   "entry in a skew-symmetric file (its diagonal is zero)")
        if header.symmetry == "hermitian" and np.any(v[diag].imag != 0):
            k = int(np.flatnonzero(diag & (v.imag != 0))[0])
            raise FileAdapterError(f"{where}: line {header.header_lines + k + 1}: complex "
                                   "diagonal entry in a hermitian file")
        off = ~diag
        mirrored = {"symmetric": v[off], "skew-symmetric": -v[off],
                    "hermitian": np.conj(v[off])}[header.symmetry]
        r, c, v = (np.concatenate([r, c[off]]), np.concatenate([c, r[off]]),
                   np.concatenate([v, mirrored]))
    key = r * np.int64(max(header.shape[1], 1)) + c
    order = np.argsort(key, kind="stable")
    same = np.flatnonzero(key[order][1:] == key[order][:-1])
    if same.size:
        a, b = order[same[0]], order[same[0] + 1]
        n = header.entries
        if a < n and b < n:
            lines = (f"lines {header.header_lines + 1 + min(a, b)} and "
                     f"{header.header_lines + 1 + max(a, b)}")
        else:
            lines = "once in each triangle of a symmetric file"
        raise FileAdapterError(
            f"{where}: entry ({r[a] + 1}, {c[a] + 1}) (1-based) is given twice ({lines}); "
            "duplicates would be summed, write each entry once")
    import scipy.sparse as sp

    return sp.coo_matrix((v, (r, c)), shape=header.shape)

"""Strict STL reader, binary and ASCII; returns the facets' vertex soup (nF, 3, 3).

Binary: an 80-byte header, a uint32 facet count n, and n records of 50 bytes (normal, three
float32 corners, a uint16 attribute): the file must be exactly 84 + 50 n bytes. ASCII: one
``solid [name]``, then per facet exactly the 21 tokens ``facet normal a b c outer loop vertex
x y z vertex x y z vertex x y z endloop endfacet``, then ``endsolid [name]``, checked token by
token (vectorized); keywords are matched without regard to case.
"""

from __future__ import annotations

import numpy as np

from ..errors import MeshParseError
from ._text import Tokens

_RECORD = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
# Keyword at each of the 21 positions of a facet (None: a number).
_FACET = [b"facet", b"normal", None, None, None, b"outer", b"loop",
          b"vertex", None, None, None, b"vertex", None, None, None, b"vertex", None, None, None,
          b"endloop", b"endfacet"]


def _binary_count(data):
    return int(np.frombuffer(data, "<u4", 1, 80)[0]) if len(data) >= 84 else None


def read_stl(data: bytes, file: str) -> np.ndarray:
    n = _binary_count(data)
    binary_fits = n is not None and len(data) == 84 + 50 * n
    looks_ascii = data.lstrip()[:5].lower() == b"solid"
    if looks_ascii:
        try:
            return _read_ascii(data, file)
        except MeshParseError:
            if not binary_fits:  # some binary writers start their header with "solid" too
                raise
    if binary_fits:
        return _read_binary(data, file, n)
    if n is None:
        raise MeshParseError(file, "a binary STL (84-byte header) or an ASCII STL starting "
                             "with 'solid'", f"{len(data)} bytes", offset=0)
    raise MeshParseError(file, f"a binary STL of 84 + 50 * {n} = {84 + 50 * n} bytes (the facet "
                         "count at byte 80) or an ASCII STL starting with 'solid'",
                         f"{len(data)} bytes", offset=80)


def _read_binary(data, file, n):
    if n == 0:
        raise MeshParseError(file, "at least one facet", "a facet count of 0", offset=80)
    rec = np.frombuffer(data, _RECORD, n, 84)
    soup = rec["v"].astype(np.float64)
    bad = ~np.isfinite(soup).reshape(n, 9).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise MeshParseError(file, "finite vertex coordinates", f"facet {i}",
                             offset=84 + 50 * i + 12)
    return soup


def _read_ascii(data, file):
    T = Tokens(data, file, comment=None)
    if T.n_rows < 2:
        raise MeshParseError(file, "'solid', facets and 'endsolid'", "end of file",
                             line=int(T.row_line[-1]) if T.n_rows else 1)
    if not T.equals_ci([0], b"solid")[0]:
        T.fail_token(0, "'solid'")
    first = int(T.row_count[0])  # 'solid' and its name on the first line
    last_row = T.n_rows - 1
    end = int(T.row_first[last_row])
    if not T.equals_ci([end], b"endsolid")[0]:
        T.fail_token(end, "'endsolid' on the last line (the file may be truncated)")
    body = end - first
    if body % 21 or body == 0:
        # Name the first token that breaks the facet pattern: in the whole facets, in the
        # partial last one, or 'endsolid' standing where the partial facet goes on.
        nf, r = divmod(body, 21)
        _check_facets(T, first, nf, file)
        if body == 0:
            T.fail_row(last_row, "at least one facet before 'endsolid'", T.token(end))
        at = first + 21 * nf
        for j in range(r):  # loop over the (at most 20) tokens of the partial facet
            if _FACET[j] is not None and not T.equals_ci([at + j], _FACET[j])[0]:
                T.fail_token(at + j, f"'{_FACET[j].decode()}'")
        T.fail_token(end, f"'{_FACET[r].decode()}'" if _FACET[r] else "a number")
    nf = body // 21
    _check_facets(T, first, nf, file)
    pos = first + 21 * np.arange(nf, dtype=np.int64)[:, None]
    normals = pos + np.arange(2, 5)
    T.floats(normals.ravel(), "a normal component")
    corners = (pos + np.array([8, 9, 10, 12, 13, 14, 16, 17, 18])).ravel()
    return T.floats(corners, "a vertex coordinate").reshape(nf, 3, 3)


def _check_facets(T, first, nf, file):
    pos = first + 21 * np.arange(nf, dtype=np.int64)
    for j, word in enumerate(_FACET):  # loop over the 21 slots of a facet
        if word is None:
            continue
        ok = T.equals_ci(pos + j, word)
        if not ok.all():
            T.fail_token(int(pos[np.flatnonzero(~ok)[0]] + j), f"'{word.decode()}'")

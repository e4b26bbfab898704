"""Strict PLY reader: ASCII, binary little and big endian (Turk's format, version 1.0).

The header is parsed line by line (bounded by its own length); element counts are checked
against the bytes the body has before any array of their size exists. Bodies are read with
numpy: ASCII by the vectorized tokenizer (one element item per line), binary as structured
records when every list of an element has the same length (triangle meshes), else by one walk
over the items to find where each starts, followed by vectorized gathers.

Faces: the integer list property ``vertex_indices`` (or ``vertex_index``) of element
``face``; vertices: the scalar properties ``x``, ``y``, ``z`` of element ``vertex``. Other
elements and properties are checked against their declared types and skipped.
"""

from __future__ import annotations

import re
import struct

import numpy as np

from ..errors import MeshParseError
from ._text import Tokens

_TYPES = {b"char": "i1", b"int8": "i1", b"uchar": "u1", b"uint8": "u1", b"short": "i2",
          b"int16": "i2", b"ushort": "u2", b"uint16": "u2", b"int": "i4", b"int32": "i4",
          b"uint": "u4", b"uint32": "u4", b"float": "f4", b"float32": "f4", b"double": "f8",
          b"float64": "f8"}
_NAME = re.compile(rb"[A-Za-z0-9_\-.]+")
_COUNT = re.compile(rb"[0-9]{1,18}")
_FORMATS = {b"ascii": None, b"binary_little_endian": "<", b"binary_big_endian": ">"}


class _Prop:
    __slots__ = ("name", "dtype", "count_dtype", "line")

    def __init__(self, name, dtype, count_dtype, line):
        self.name, self.dtype, self.count_dtype, self.line = name, dtype, count_dtype, line

    @property
    def is_list(self):
        return self.count_dtype is not None


class _Element:
    def __init__(self, name, count, line):
        self.name, self.count, self.line, self.props = name, count, line, []


def _parse_header(data: bytes, file: str):
    if not data.startswith(b"ply") or data[3:4] not in (b"\n", b"\r"):
        raise MeshParseError(file, "'ply' alone on the first line", data[:8], offset=0)
    pos, line_no = 0, 0
    fmt = None
    elements: list[_Element] = []
    while True:  # loop over header lines (each consumes at least one byte)
        nl = data.find(b"\n", pos)
        if nl < 0:
            raise MeshParseError(file, "'end_header' to close the PLY header", "end of file",
                                 line=line_no + 1)
        raw = data[pos:nl]
        line_no += 1
        pos = nl + 1
        text = raw[:-1] if raw.endswith(b"\r") else raw
        words = text.split()
        if line_no == 1:
            continue
        if not words:
            raise MeshParseError(file, "a PLY header line", "an empty line", line=line_no)
        key = words[0]
        if line_no == 2:
            if key != b"format" or len(words) != 3 or words[1] not in _FORMATS \
                    or words[2] != b"1.0":
                raise MeshParseError(file, "'format ascii|binary_little_endian|"
                                     "binary_big_endian 1.0' on the second line", text[:40],
                                     line=line_no)
            fmt = words[1]
            continue
        if key in (b"comment", b"obj_info"):
            continue
        if key == b"end_header":
            if len(words) != 1:
                raise MeshParseError(file, "'end_header' alone on its line", text[:40],
                                     line=line_no)
            return fmt, elements, pos, line_no
        if key == b"element":
            if len(words) != 3 or not _NAME.fullmatch(words[1]) or not _COUNT.fullmatch(words[2]):
                raise MeshParseError(file, "'element NAME COUNT' (COUNT of at most 18 digits)",
                                     text[:40], line=line_no)
            if any(e.name == words[1] for e in elements):
                raise MeshParseError(file, "each element declared once", words[1],
                                     line=line_no)
            elements.append(_Element(words[1], int(words[2]), line_no))
            continue
        if key == b"property":
            if not elements:
                raise MeshParseError(file, "'element' before its properties", text[:40],
                                     line=line_no)
            if len(words) == 3 and words[1] in _TYPES and _NAME.fullmatch(words[2]):
                prop = _Prop(words[2], _TYPES[words[1]], None, line_no)
            elif len(words) == 5 and words[1] == b"list" and words[2] in _TYPES and \
                    words[3] in _TYPES and _NAME.fullmatch(words[4]) and \
                    _TYPES[words[2]][0] in "iu":
                prop = _Prop(words[4], _TYPES[words[3]], _TYPES[words[2]], line_no)
            else:
                raise MeshParseError(file, "'property TYPE NAME' or 'property list INTTYPE TYPE "
                                     "NAME' with types char, uchar, short, ushort, int, uint, "
                                     "float, double", text[:40], line=line_no)
            el = elements[-1]
            if any(p.name == prop.name for p in el.props):
                raise MeshParseError(file, f"each property of element {el.name.decode()} "
                                     "declared once", prop.name, line=line_no)
            el.props.append(prop)
            continue
        raise MeshParseError(file, "a PLY header line (comment, obj_info, element, property, "
                             "end_header)", text[:40], line=line_no)


def _roles(elements, file):
    vert = next((e for e in elements if e.name == b"vertex"), None)
    face = next((e for e in elements if e.name == b"face"), None)
    if vert is None or face is None:
        raise MeshParseError(file, "elements 'vertex' and 'face' in the header",
                             "no " + ("'vertex'" if vert is None else "'face'") + " element",
                             line=2)
    names = {p.name: p for p in vert.props}
    for c in (b"x", b"y", b"z"):
        if c not in names or names[c].is_list:
            raise MeshParseError(file, "scalar properties x, y, z of element 'vertex'",
                                 f"no scalar {c.decode()}", line=vert.line)
    fp = {p.name: p for p in face.props}
    lst = fp.get(b"vertex_indices") or fp.get(b"vertex_index")
    if lst is None or not lst.is_list or lst.dtype[0] not in "iu":
        raise MeshParseError(file, "an integer list property vertex_indices (or vertex_index) "
                             "of element 'face'", "none", line=face.line)
    if vert.count == 0 or face.count == 0:
        raise MeshParseError(file, "at least one vertex and one face",
                             f"{vert.count} vertices, {face.count} faces",
                             line=(vert if vert.count == 0 else face).line)
    return vert, face, lst


def _int_range(dtype):
    info = np.iinfo(np.dtype(dtype))
    return int(info.min), int(info.max)


# ------------------------------------------------------------------------------ ASCII
def _read_ascii(data, body, file, elements, first_line, vert, face, lst):
    total_rows = sum(e.count for e in elements)
    # A row of p properties needs at least 2p bytes: refuse impossible counts before
    # tokenizing (which costs memory proportional to the bytes, not the counts).
    need = sum(e.count * 2 * max(len(e.props), 1) for e in elements)
    if need > len(data) - body + 1:
        e = max(elements, key=lambda e: e.count)
        raise MeshParseError(file, f"a body large enough for the declared counts (element "
                             f"{e.name.decode()} has {e.count} items)",
                             f"{len(data) - body} bytes", line=e.line)
    T = Tokens(data[body:], file, comment=None, first_line=first_line)
    if T.n_rows < total_rows:
        raise MeshParseError(file, f"{total_rows} element lines as the header declares",
                             f"{T.n_rows} lines (truncated, or a count too high)",
                             line=int(T.row_line[-1]) if T.n_rows else first_line)
    if T.n_rows > total_rows:
        T.fail_row(total_rows, "the end of the file after the declared elements (is a count "
                   "too low?)", T.token(int(T.row_first[total_rows])))
    out = {}
    r0 = 0
    for e in elements:  # loop over elements and their properties, vectorized over items
        rows = np.arange(r0, r0 + e.count)
        r0 += e.count
        pos = T.row_first[rows].astype(np.int64)
        end = pos + T.row_count[rows]
        for p in e.props:
            short = pos >= end
            if short.any():
                T.fail_row(int(rows[np.flatnonzero(short)[0]]),
                           f"property {p.name.decode()} of element {e.name.decode()}",
                           "end of line")
            if p.is_list:
                cnt = T.ints(pos, f"a list length ({p.name.decode()})")
                lo, hi = _int_range(p.count_dtype)
                bad = (cnt < max(lo, 0)) | (cnt > hi) | (pos + 1 + cnt > end)
                if bad.any():
                    i = int(np.flatnonzero(bad)[0])
                    T.fail_token(pos[i], f"a list length that fits the line and the type "
                                 f"{p.count_dtype} of {p.name.decode()}")
                if p is lst and (cnt < 3).any():
                    T.fail_token(pos[np.flatnonzero(cnt < 3)[0]], "a face of at least 3 vertices")
                offs = np.concatenate(([0], np.cumsum(cnt)))
                tok = np.repeat(pos + 1 - offs[:-1], cnt) + np.arange(offs[-1], dtype=np.int64)
                vals = _values(T, tok, p)
                pos = pos + 1 + cnt
                if p is lst:
                    out["faces"] = (vals, offs, tok)
            else:
                vals = _values(T, pos, p)
                if e is vert and p.name in (b"x", b"y", b"z"):
                    out[p.name] = vals
                pos = pos + 1
        long = pos < end
        if long.any():
            i = int(np.flatnonzero(long)[0])
            T.fail_token(pos[i], f"the end of the line after the properties of element "
                         f"{e.name.decode()}")
    idx, offs, tok = out["faces"]
    bad = (idx < 0) | (idx >= vert.count)
    if bad.any():
        T.fail_token(tok[np.flatnonzero(bad)[0]], f"a vertex index in 0..{vert.count - 1}")
    V = np.stack([out[b"x"], out[b"y"], out[b"z"]], axis=1).astype(np.float64)
    return V, idx.astype(np.int64), offs


def _values(T, tok, p):
    if p.dtype[0] == "f":
        # The declared type decides the value, as in a binary file: round to it.
        with np.errstate(over="ignore"):
            v = T.floats(tok, f"a number ({p.name.decode()})").astype(p.dtype)
        bad = ~np.isfinite(v)
        if bad.any():
            T.fail_token(tok[np.flatnonzero(bad)[0]], f"a number in the range of type "
                         f"{p.dtype} ({p.name.decode()})")
        return v
    v = T.ints(tok, f"an integer ({p.name.decode()})")
    lo, hi = _int_range(p.dtype)
    bad = (v < lo) | (v > hi)
    if bad.any():
        T.fail_token(tok[np.flatnonzero(bad)[0]], f"an integer of type {p.dtype} "
                     f"({p.name.decode()})")
    return v


# ------------------------------------------------------------------------------ binary
def _gather(buf: np.ndarray, positions: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """Values of ``dtype`` at byte ``positions`` of ``buf`` (any alignment)."""
    k = dtype.itemsize
    raw = buf[positions[:, None] + np.arange(k)]
    return raw.view(dtype).ravel()


def _read_binary(data, body, file, elements, endian, vert, face, lst):
    buf = np.frombuffer(data, dtype=np.uint8)
    size = len(data)
    dt = {p: np.dtype(endian + p) for p in set(_TYPES.values())}
    min_need = sum(e.count * sum(dt[p.count_dtype if p.is_list else p.dtype].itemsize
                                 for p in e.props) for e in elements)
    if body + min_need > size:
        e = max(elements, key=lambda e: e.count)
        raise MeshParseError(file, f"at least {min_need} body bytes for the declared counts "
                             f"(element {e.name.decode()} has {e.count} items)",
                             f"{size - body} bytes", offset=size)
    o = body
    out = {}
    for e in elements:  # loop over elements, vectorized over their items
        if e.count == 0:
            continue
        starts, o = _item_starts(data, o, e, dt, file)
        if e is vert:
            out["vstarts"] = starts
        cur = starts
        for p in e.props:
            if p.is_list:
                cnt = _gather(buf, cur, dt[p.count_dtype]).astype(np.int64)
                cur = cur + dt[p.count_dtype].itemsize
                isz = dt[p.dtype].itemsize
                offs = np.concatenate(([0], np.cumsum(cnt)))
                at = np.repeat(cur - offs[:-1] * isz, cnt) + np.arange(offs[-1]) * isz
                vals = _gather(buf, at, dt[p.dtype])
                if p is lst:
                    small = np.flatnonzero(cnt < 3)
                    if len(small):
                        raise MeshParseError(file, "a face of at least 3 vertices",
                                             f"face {small[0]} with {cnt[small[0]]}",
                                             offset=int(starts[small[0]]))
                    out["faces"] = (vals.astype(np.int64), offs, at)
                cur = cur + cnt * isz
            else:
                if e is vert and p.name in (b"x", b"y", b"z"):
                    out[p.name] = _gather(buf, cur, dt[p.dtype]).astype(np.float64)
                cur = cur + dt[p.dtype].itemsize
    if o != size:
        raise MeshParseError(file, "the end of the file after the declared elements (is a "
                             "count too low?)", f"{size - o} more bytes", offset=o)
    idx, offs, at = out["faces"]
    bad = (idx < 0) | (idx >= vert.count)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise MeshParseError(file, f"a vertex index in 0..{vert.count - 1}", str(idx[i]),
                             offset=int(at[i]))
    V = np.stack([out[b"x"], out[b"y"], out[b"z"]], axis=1)
    bad = ~np.isfinite(V).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise MeshParseError(file, "finite vertex coordinates", f"vertex {i}: {V[i].tolist()}",
                             offset=int(out["vstarts"][i]))
    return V, idx, offs


def _item_starts(data, o, e, dt, file):
    """Byte offset of every item of element ``e`` whose data begins at ``o``, and the end."""
    size = len(data)
    fixed = [dt[p.count_dtype if p.is_list else p.dtype].itemsize for p in e.props]
    if not any(p.is_list for p in e.props):
        stride = sum(fixed)
        end = o + e.count * stride
        if end > size:
            raise MeshParseError(file, f"{e.count} items of {stride} bytes (element "
                                 f"{e.name.decode()})", f"{size - o} bytes", offset=size)
        return o + stride * np.arange(e.count, dtype=np.int64), end
    # Same list lengths as the first item for all items (e.g. a triangle mesh): one stride.
    lens, cur = [], o
    for p in e.props:
        if p.is_list:
            c = dt[p.count_dtype]
            if cur + c.itemsize > size:
                raise MeshParseError(file, f"a list length ({p.name.decode()})", "end of file",
                                     offset=cur)
            n = int(np.frombuffer(data, c, 1, cur)[0])
            lens.append(n)
            cur += c.itemsize + max(n, 0) * dt[p.dtype].itemsize
        else:
            cur += dt[p.dtype].itemsize
    stride = cur - o
    if min(lens) >= 0 and o + e.count * stride <= size:
        starts = o + stride * np.arange(e.count, dtype=np.int64)
        buf = np.frombuffer(data, dtype=np.uint8)
        ok = np.ones(e.count, dtype=bool)
        rel = 0
        li = 0
        for p in e.props:
            if p.is_list:
                c = dt[p.count_dtype]
                ok &= _gather(buf, starts + rel, c) == lens[li]
                rel += c.itemsize + lens[li] * dt[p.dtype].itemsize
                li += 1
            else:
                rel += dt[p.dtype].itemsize
        if ok.all():
            return starts, o + e.count * stride
    # Mixed list lengths: walk the items once (each consumes at least one count's bytes).
    endian = dt["i4"].str[0]
    plan = [(p.is_list, struct.Struct(endian + _STRUCT[p.count_dtype]).unpack_from
             if p.is_list else None, fixed[j], dt[p.dtype].itemsize, p.name)
            for j, p in enumerate(e.props)]
    starts = np.empty(e.count, dtype=np.int64)
    cur = o
    for i in range(e.count):  # loop over items, only when list lengths differ
        starts[i] = cur
        for is_list, unpack, csz, isz, name in plan:
            if is_list:
                if cur + csz > size:
                    raise MeshParseError(file, f"a list length ({name.decode()}) of item {i} of "
                                         f"element {e.name.decode()}", "end of file", offset=cur)
                n = unpack(data, cur)[0]
                if n < 0:
                    raise MeshParseError(file, f"a non-negative list length ({name.decode()})",
                                         str(n), offset=cur)
                cur += csz + n * isz
            else:
                cur += csz
        if cur > size:
            raise MeshParseError(file, f"item {i} of element {e.name.decode()}",
                                 "end of file", offset=int(starts[i]))
    return starts, cur


_STRUCT = {"i1": "b", "u1": "B", "i2": "h", "u2": "H", "i4": "i", "u4": "I"}


def read_ply(data: bytes, file: str):
    fmt, elements, body, header_lines = _parse_header(data, file)
    vert, face, lst = _roles(elements, file)
    if _FORMATS[fmt] is None:
        return _read_ascii(data, body, file, elements, header_lines + 1, vert, face, lst)
    return _read_binary(data, body, file, elements, _FORMATS[fmt], vert, face, lst)

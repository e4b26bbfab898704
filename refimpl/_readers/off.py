"""Strict vectorized OFF reader (ASCII; the header keyword may carry the ST, C, N prefixes).

Layout: the keyword, then ``nV nF [nE]`` (on the keyword's line or the next), then exactly nV
vertex lines and nF face lines ``k i_1 ... i_k [colour]``, one per line, '#' comments and blank
lines anywhere. The counts are checked against the lines the file has before any array of
their size exists.
"""

from __future__ import annotations

import re

import numpy as np

from ..errors import MeshParseError
from ._text import Tokens, row_tokens

_HEADER = re.compile(rb"(ST)?(C)?(N)?OFF")


def read_off(data: bytes, file: str):
    T = Tokens(data, file)
    if T.n_rows == 0:
        raise MeshParseError(file, "the OFF keyword", "an empty file", line=1)
    head = T.token(0)
    m = _HEADER.fullmatch(head) if T.length[0] <= 7 else None
    if m is None:
        T.fail_token(0, "the OFF keyword (OFF, COFF, NOFF, CNOFF, STOFF, ...)")
    per_vertex = [3 + (3 if m.group(3) else 0) + (2 if m.group(1) else 0)]
    if m.group(2):  # colours: RGB or RGBA
        per_vertex = [per_vertex[0] + 3, per_vertex[0] + 4]
    if T.row_count[0] > 1:
        count_row, count_tok = 0, np.arange(1, int(T.row_count[0])) + int(T.row_first[0])
    elif T.n_rows > 1:
        count_row = 1
        count_tok = np.arange(int(T.row_count[1])) + int(T.row_first[1])
    else:
        raise MeshParseError(file, "the counts 'nV nF nE'", "end of file",
                             line=int(T.row_line[0]))
    if len(count_tok) not in (2, 3):
        if len(count_tok) and T.equals_ci(count_tok[:1], b"binary")[0]:
            T.fail_token(count_tok[0], "ASCII OFF (binary OFF is not supported)")
        T.fail_row(count_row, "the counts 'nV nF nE'", f"{len(count_tok)} tokens")
    counts = T.ints(count_tok, "a count (non-negative integer)")
    if (counts < 0).any():
        T.fail_token(count_tok[np.flatnonzero(counts < 0)[0]], "a non-negative count")
    nv, nf = int(counts[0]), int(counts[1])
    first = count_row + 1
    have = T.n_rows - first
    if nv + nf > have:
        raise MeshParseError(
            file, f"{nv} vertex lines and {nf} face lines as declared on line "
            f"{int(T.row_line[count_row])}", f"{have} lines (the file is truncated or a count "
            "is too high)", line=int(T.row_line[-1]))
    if nv + nf < have:
        T.fail_row(first + nv + nf, f"the end of the file after the {nv} vertices and {nf} "
                   f"faces declared on line {int(T.row_line[count_row])} (is a count too low?)",
                   T.token(int(T.row_first[first + nv + nf])))
    if nv == 0 or nf == 0:
        T.fail_row(count_row, "at least one vertex and one face", f"nV={nv}, nF={nf}")
    v_rows = np.arange(first, first + nv)
    bad = ~np.isin(T.row_count[v_rows], per_vertex)
    if bad.any():
        r = int(v_rows[np.flatnonzero(bad)[0]])
        T.fail_row(r, f"a vertex line of {' or '.join(map(str, per_vertex))} numbers",
                   f"{int(T.row_count[r])} tokens")
    tok, _ = row_tokens(T, v_rows)
    vals = T.floats(tok)
    width = T.row_count[v_rows].astype(np.int64)
    starts = np.concatenate(([0], np.cumsum(width)[:-1]))
    V = vals[starts[:, None] + np.arange(3)]
    f_rows = np.arange(first + nv, first + nv + nf)
    ktok = T.row_first[f_rows].astype(np.int64)
    k = T.ints(ktok, "a face size (an integer >= 3)")
    if (k < 3).any():
        T.fail_token(ktok[np.flatnonzero(k < 3)[0]], "a face size >= 3")
    extra = T.row_count[f_rows].astype(np.int64) - 1 - k
    bad = (extra < 0) | (extra > 4)
    if bad.any():
        r = int(np.flatnonzero(bad)[0])
        T.fail_row(int(f_rows[r]), f"{k[r]} vertex indices (and at most 4 colour values)",
                   f"{int(T.row_count[f_rows[r]]) - 1} tokens after the face size")
    offsets = np.concatenate(([0], np.cumsum(k)))
    refs = np.repeat(ktok + 1 - offsets[:-1], k) + np.arange(offsets[-1], dtype=np.int64)
    idx = T.ints(refs, "a vertex index")
    bad = (idx < 0) | (idx >= nv)
    if bad.any():
        T.fail_token(refs[np.flatnonzero(bad)[0]], f"a vertex index in 0..{nv - 1}")
    has_colour = np.flatnonzero(extra > 0)
    if len(has_colour):
        colour_tok, _ = row_tokens(T, f_rows[has_colour], 0)
        ofs = np.concatenate(([0], np.cumsum(T.row_count[f_rows[has_colour]])))
        # drop each row's size and indices, keep its trailing colour tokens
        in_row = np.arange(len(colour_tok)) - np.repeat(ofs[:-1], np.diff(ofs))
        keep = in_row >= np.repeat(1 + k[has_colour], np.diff(ofs))
        T.floats(colour_tok[keep], "a colour value")
    return V, idx, offsets

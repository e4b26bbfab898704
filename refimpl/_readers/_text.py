"""Vectorized tokenization and strict number parsing of ASCII mesh data.

A buffer is split into whitespace-separated tokens with numpy (one pass of byte masks, no
Python loop per line or token); each token's syntax is checked by a small deterministic
automaton run over all tokens of one length at once, so the work is proportional to the bytes,
and only then converted (by numpy's float and int casts of fixed-width byte strings, which
round correctly). Anything outside the grammar raises :class:`MeshParseError` naming the line.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ..errors import MeshParseError

# Character classes for the automata: 0 digit, 1 sign, 2 dot, 3 exponent letter, 4 slash,
# 5 anything else.
_CLASS = np.full(256, 5, dtype=np.uint8)
_CLASS[ord("0"):ord("9") + 1] = 0
_CLASS[[ord("+"), ord("-")]] = 1
_CLASS[ord(".")] = 2
_CLASS[[ord("e"), ord("E")]] = 3
_CLASS[ord("/")] = 4


def _table(n_states, moves):
    T = np.full((n_states + 1, 6), n_states, dtype=np.uint8)  # the last state is "dead"
    for (state, cls), to in moves.items():
        T[state, cls] = to
    return T


# [+-]? (digits [. digits?] | . digits) ([eE] [+-]? digits)?   -- no hex, inf, nan, '_'
_FLOAT = _table(9, {(0, 0): 2, (0, 1): 1, (0, 2): 4, (1, 0): 2, (1, 2): 4,
                    (2, 0): 2, (2, 2): 3, (2, 3): 6, (3, 0): 5, (3, 3): 6, (4, 0): 5,
                    (5, 0): 5, (5, 3): 6, (6, 0): 8, (6, 1): 7, (7, 0): 8, (8, 0): 8})
_FLOAT_ACCEPT = np.zeros(10, dtype=bool)
_FLOAT_ACCEPT[[2, 3, 5, 8]] = True
# [+-]? digits
_INT = _table(3, {(0, 0): 2, (0, 1): 1, (1, 0): 2, (2, 0): 2})
_INT_ACCEPT = np.zeros(4, dtype=bool)
_INT_ACCEPT[2] = True
# OBJ vertex reference: i, i/t, i//n, i/t/n, each index an optionally signed integer
_REF = _table(9, {(0, 0): 2, (0, 1): 1, (1, 0): 2, (2, 0): 2, (2, 4): 3,
                  (3, 0): 5, (3, 1): 4, (3, 4): 6, (4, 0): 5, (5, 0): 5, (5, 4): 6,
                  (6, 0): 8, (6, 1): 7, (7, 0): 8, (8, 0): 8})
_REF_ACCEPT = np.zeros(10, dtype=bool)
_REF_ACCEPT[[2, 5, 8]] = True

_WS = np.zeros(256, dtype=bool)
_WS[[9, 10, 11, 12, 13, 32]] = True

# No float of the grammar needs more characters than this to be exact, and int64 holds every
# integer of up to 18 digits: longer tokens are refused before any conversion.
MAX_FLOAT_CHARS = 80
MAX_INT_CHARS = 19


class Tokens:
    """The whitespace-separated tokens of ``data`` (comments from ``comment`` to the end of
    the line removed), grouped into rows, one per non-empty line.

    ``start``/``length``: byte offset in ``data`` and length of each token; ``row_first`` and
    ``row_count``: first token and number of tokens of each row; ``row_line``: its 1-based
    line number in the file (``first_line`` is the number of ``data``'s first line).
    """

    def __init__(self, data: bytes, file: str, *, comment: bytes | None = b"#",
                 first_line: int = 1):
        self.file = file
        self.data = data
        b = np.frombuffer(data, dtype=np.uint8)
        self.bytes = b
        n = len(b)
        itype = np.int32 if n < 2**31 - 1 else np.int64
        nl = b == 10
        line_of_byte = np.cumsum(nl, dtype=itype)
        line_of_byte -= nl  # a newline belongs to the line it ends
        ws = _WS[b]
        if comment is not None and n:
            h = b == comment[0]
            if h.any():
                c = np.cumsum(h, dtype=itype)
                line_starts = np.concatenate(([0], np.flatnonzero(nl) + 1)).astype(itype)
                line_starts = line_starts[line_starts < n]
                before = (c - h)[line_starts]  # '#'s before each line starts
                ws |= (c - before[line_of_byte]) > 0
                del c, h, before, line_starts
        solid = ~ws
        del ws
        edge = np.diff(solid.astype(np.int8), prepend=np.int8(0), append=np.int8(0))
        start = np.flatnonzero(edge == 1).astype(itype)
        end = np.flatnonzero(edge == -1).astype(itype)
        del edge, solid
        self.start = start
        self.length = end - start
        del end
        tline = line_of_byte[start] if len(start) else np.empty(0, dtype=itype)
        del line_of_byte
        first = np.flatnonzero(np.diff(tline, prepend=-1)).astype(itype)
        self.row_first = first
        self.row_count = np.diff(first, append=len(start)).astype(itype)
        self.row_line = tline[first].astype(np.int64) + first_line
        self.n_rows = len(first)
        self.token_line = tline
        self.first_line = first_line

    # ------------------------------------------------------------------ helpers
    def line_of_token(self, t) -> int:
        return int(self.token_line[t]) + self.first_line

    def token(self, t) -> bytes:
        s = int(self.start[t])
        return self.data[s:s + min(int(self.length[t]), 40)]

    def fail_token(self, t, expected):
        raise MeshParseError(self.file, expected, self.token(t), line=self.line_of_token(t))

    def fail_row(self, r, expected, found=None):
        raise MeshParseError(self.file, expected, found, line=int(self.row_line[r]))

    def equals(self, idx, word: bytes) -> np.ndarray:
        """Which of the tokens ``idx`` are exactly ``word`` (ASCII case-sensitive)."""
        idx = np.asarray(idx)
        ok = self.length[idx] == len(word)
        cand = idx[ok]
        hit = np.ones(len(cand), dtype=bool)
        for j, ch in enumerate(word):  # loop over the word's letters
            hit &= self.bytes[self.start[cand] + j] == ch
        out = np.zeros(len(idx), dtype=bool)
        out[np.flatnonzero(ok)[hit]] = True
        return out

    def equals_ci(self, idx, word: bytes) -> np.ndarray:
        """As :meth:`equals`, ignoring ASCII case."""
        idx = np.asarray(idx)
        ok = self.length[idx] == len(word)
        cand = idx[ok]
        hit = np.ones(len(cand), dtype=bool)
        for j, ch in enumerate(word.lower()):
            hit &= (self.bytes[self.start[cand] + j] | 0x20) == ch
        out = np.zeros(len(idx), dtype=bool)
        out[np.flatnonzero(ok)[hit]] = True
        return out

    # ------------------------------------------------------------------ numbers
    def _run(self, idx, table, accept, max_chars, expected, too_long=None):
        """Check tokens ``idx`` against an automaton; return (positions, windows) per length.

        Raises at the first (lowest) token that is not accepted."""
        idx = np.asarray(idx, dtype=np.int64)
        L = self.length[idx]
        if len(idx) and L.max() > max_chars:
            self.fail_token(idx[np.flatnonzero(L > max_chars)[0]], too_long or expected)
        bad = np.zeros(len(idx), dtype=bool)
        groups = []
        for w in np.unique(L).tolist():  # loop over distinct token lengths (at most max_chars)
            pos = np.flatnonzero(L == w)
            windows = sliding_window_view(self.bytes, w)[self.start[idx[pos]]]
            cls = _CLASS[windows]
            state = np.zeros(len(pos), dtype=np.uint8)
            for j in range(w):  # loop over character columns, vectorized over tokens
                state = table[state, cls[:, j]]
            bad[pos] = ~accept[state]
            groups.append((pos, windows))
        if bad.any():
            self.fail_token(idx[np.flatnonzero(bad)[0]], expected)
        return groups

    def floats(self, idx, what="a decimal number") -> np.ndarray:
        """Tokens ``idx`` as float64, each strictly ``[+-]?(d+[.d*]|.d+)([eE][+-]?d+)?``."""
        idx = np.asarray(idx, dtype=np.int64)
        out = np.empty(len(idx), dtype=np.float64)
        for pos, win in self._run(idx, _FLOAT, _FLOAT_ACCEPT, MAX_FLOAT_CHARS, what):
            out[pos] = np.ascontiguousarray(win).view(f"S{win.shape[1]}").ravel().astype(
                np.float64)
        bad = ~np.isfinite(out)
        if bad.any():
            self.fail_token(idx[np.flatnonzero(bad)[0]], "a finite number (this one overflows "
                            "a double)")
        return out

    def ints(self, idx, what="an integer") -> np.ndarray:
        """Tokens ``idx`` as int64, each strictly ``[+-]?d+`` of at most 18 digits."""
        idx = np.asarray(idx, dtype=np.int64)
        out = np.empty(len(idx), dtype=np.int64)
        for pos, win in self._run(idx, _INT, _INT_ACCEPT, MAX_INT_CHARS, what,
                                  what + " of at most 18 digits"):
            if win.shape[1] == MAX_INT_CHARS:  # 19 characters are fine only with a sign
                unsigned = _CLASS[win[:, 0]] != 1
                if unsigned.any():
                    self.fail_token(idx[pos[np.flatnonzero(unsigned)[0]]],
                                    what + " of at most 18 digits")
            out[pos] = np.ascontiguousarray(win).view(f"S{win.shape[1]}").ravel().astype(
                np.int64)
        return out

    def obj_refs(self, idx, what="a vertex reference i, i/t, i//n or i/t/n") -> np.ndarray:
        """The vertex index (before any '/') of OBJ face tokens ``idx``, as int64."""
        idx = np.asarray(idx, dtype=np.int64)
        groups = self._run(idx, _REF, _REF_ACCEPT, 3 * MAX_INT_CHARS + 2, what,
                           "a vertex reference of at most 59 characters")
        vlen = np.empty(len(idx), dtype=np.int64)
        for pos, win in groups:
            slash = win == ord("/")
            has = slash.any(axis=1)
            vlen[pos] = np.where(has, slash.argmax(axis=1), win.shape[1])
        out = np.empty(len(idx), dtype=np.int64)
        if len(idx) and vlen.max() > MAX_INT_CHARS:
            self.fail_token(idx[np.flatnonzero(vlen > MAX_INT_CHARS)[0]],
                            "a vertex index of at most 18 digits")
        for w in np.unique(vlen).tolist():
            pos = np.flatnonzero(vlen == w)
            win = sliding_window_view(self.bytes, w)[self.start[idx[pos]]]
            if w == MAX_INT_CHARS:
                unsigned = _CLASS[win[:, 0]] != 1
                if unsigned.any():
                    self.fail_token(idx[pos[np.flatnonzero(unsigned)[0]]],
                                    "a vertex index of at most 18 digits")
            out[pos] = np.ascontiguousarray(win).view(f"S{w}").ravel().astype(np.int64)
        return out


def row_tokens(T: Tokens, rows, skip: int = 0):
    """Token indices of ``rows`` (all tokens after the first ``skip`` of each), flattened in
    file order, and the offsets of each row's run in that flat array."""
    rows = np.asarray(rows, dtype=np.int64)
    counts = np.maximum(T.row_count[rows].astype(np.int64) - skip, 0)
    offsets = np.concatenate(([0], np.cumsum(counts)))
    first = T.row_first[rows].astype(np.int64) + skip
    flat = np.repeat(first - offsets[:-1], counts) + np.arange(offsets[-1], dtype=np.int64)
    return flat, offsets


def fan_triangles(refs: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Triangles (v0, v_i, v_{i+1}) of polygons stored as runs ``refs[offsets[p]:offsets[p+1]]``
    (every run has >= 3 entries), polygons in order and each polygon's fan in order."""
    k = np.diff(offsets)
    m = k - 2
    first = np.repeat(offsets[:-1], m)
    local = np.arange(m.sum(), dtype=np.int64) - np.repeat(np.cumsum(m) - m, m) + 1
    return np.stack([refs[first], refs[first + local], refs[first + local + 1]], axis=1)

"""Strict vectorized Wavefront OBJ reader (polygonal geometry only).

Statements read: ``v x y z [w]`` (also ``v x y z r g b [a]`` colour extensions), ``f`` with 3 or
more references ``i``, ``i/t``, ``i//n``, ``i/t/n`` (negative = relative to the vertices defined
so far, as the OBJ specification says); ``vt``/``vn``/``vp`` are checked as numbers; the other
statements of the specification are skipped; anything else is an error.
"""

from __future__ import annotations

import numpy as np

from ..errors import MeshParseError
from ._text import Tokens, row_tokens

# Statements of the OBJ specification whose arguments carry no surface geometry for us.
_SKIPPED = [b"o", b"g", b"s", b"mg", b"usemtl", b"mtllib", b"l", b"p", b"cstype", b"deg",
            b"bmat", b"step", b"curv", b"curv2", b"surf", b"parm", b"trim", b"hole", b"scrv",
            b"sp", b"end", b"con", b"bevel", b"c_interp", b"d_interp", b"lod", b"usemap",
            b"maplib", b"shadow_obj", b"trace_obj", b"ctech", b"stech", b"call", b"csh"]


def read_obj(data: bytes, file: str):
    """Return ``(V, polygon vertex indices, polygon offsets)``; indices 0-based, checked."""
    T = Tokens(data, file)
    kw = T.row_first.astype(np.int64)
    is_v = T.equals(kw, b"v")
    is_f = T.equals(kw, b"f")
    is_vt = T.equals(kw, b"vt")
    is_vn = T.equals(kw, b"vn")
    is_vp = T.equals(kw, b"vp")
    known = is_v | is_f | is_vt | is_vn | is_vp
    for word in _SKIPPED:
        known |= T.equals(kw, word)
    if not known.all():
        r = int(np.flatnonzero(~known)[0])
        T.fail_row(r, "an OBJ statement (v, vt, vn, vp, f, or o, g, s, usemtl, ...)",
                   T.token(kw[r]))
    nargs = T.row_count.astype(np.int64) - 1

    def check_arity(mask, allowed, what):
        bad = mask & ~np.isin(nargs, allowed)
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            T.fail_row(r, what, f"{nargs[r]} numbers")

    check_arity(is_v, [3, 4, 6, 7], "'v x y z' with an optional w (or r g b colour)")
    check_arity(is_vt, [1, 2, 3], "'vt u [v [w]]'")
    check_arity(is_vn, [3], "'vn x y z'")
    check_arity(is_vp, [1, 2, 3], "'vp u [v [w]]'")
    if (is_f & (nargs < 3)).any():
        r = int(np.flatnonzero(is_f & (nargs < 3))[0])
        T.fail_row(r, "a face of at least 3 vertices", f"{nargs[r]} vertices")

    other = np.flatnonzero(is_vt | is_vn | is_vp)
    if len(other):
        T.floats(row_tokens(T, other, 1)[0])  # checked, not kept
    v_rows = np.flatnonzero(is_v)
    if not len(v_rows):
        raise MeshParseError(file, "at least one 'v' statement", "none", line=T.n_rows and
                             int(T.row_line[-1]) or 1)
    xyz = (T.row_first[v_rows].astype(np.int64)[:, None] + np.arange(1, 4)).ravel()
    V = T.floats(xyz).reshape(-1, 3)
    f_rows = np.flatnonzero(is_f)
    if not len(f_rows):
        raise MeshParseError(file, "at least one 'f' statement", "none",
                             line=int(T.row_line[-1]))
    refs_tok, offsets = row_tokens(T, f_rows, 1)
    raw = T.obj_refs(refs_tok)
    # Relative (negative) references count back from the vertices defined before the face.
    v_before = np.cumsum(is_v)[f_rows] - is_v[f_rows]
    v_before_tok = np.repeat(v_before, np.diff(offsets))
    idx = np.where(raw > 0, raw - 1, v_before_tok + raw)
    bad = (raw == 0) | (idx < 0) | (idx >= len(V))
    if bad.any():
        t = int(np.flatnonzero(bad)[0])
        T.fail_token(refs_tok[t], f"a vertex index in 1..{len(V)} or -1..-{int(v_before_tok[t])}"
                     if v_before_tok[t] else f"a vertex index in 1..{len(V)}")
    return V, idx, offsets


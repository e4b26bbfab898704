"""Fuzzing the mesh readers (issue 13, section 2): >= 3,000 malformed inputs per run.

Oracle: a deliberately naive reference reader written here (a Python loop per line or item,
``re.fullmatch`` per token, ``float()``/``struct``), implementing the grammar documented by
:func:`refimpl.io.read_mesh` independently of the vectorized readers. For every input
``read_mesh`` must either raise a ``MeshParseError`` exactly when the reference refuses, or
return exactly (bit for bit) the reference's mesh. Nothing else may escape.

Inputs: seeded mutations (byte flips, truncations, token replacements, count inflation,
deletions and duplications of lines) of small valid files in every format, derived from
``decimated-knight.off`` and ``moebius.obj`` of the shared set, plus hypothesis-generated
PLY headers and OBJ/OFF lines (derandomized, no database). Peak memory of the
count-inflation cases is bounded by tracemalloc; no wall clock is used anywhere.
"""

from __future__ import annotations

import re
import struct
import tracemalloc
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from refimpl.errors import MeshParseError
from refimpl.io import PolygonMeshWarning, read_mesh

# ------------------------------------------------------------------ the reference reader
_FLOAT = re.compile(rb"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")
_INT = re.compile(rb"[+-]?[0-9]+")
_REF = re.compile(rb"([+-]?[0-9]+)(/[+-]?[0-9]+(/[+-]?[0-9]+)?|//[+-]?[0-9]+)?")


class Refused(Exception):
    pass


def rfloat(tok):
    if len(tok) > 80 or not _FLOAT.fullmatch(tok):
        raise Refused(tok)
    x = float(tok)
    if not np.isfinite(x):
        raise Refused(tok)
    return x


def rint(tok):
    if not _INT.fullmatch(tok) or len(tok.lstrip(b"+-")) > 18:
        raise Refused(tok)
    return int(tok)


def rows_of(data, comment=True):
    rows = []
    for line in data.split(b"\n"):
        if comment:
            line = line.split(b"#")[0]
        toks = line.split()
        if toks:
            rows.append(toks)
    return rows


def fan(polys):
    return [(p[0], p[i], p[i + 1]) for p in polys for i in range(1, len(p) - 1)]


_OBJ_SKIP = {b"o", b"g", b"s", b"mg", b"usemtl", b"mtllib", b"l", b"p", b"cstype", b"deg",
             b"bmat", b"step", b"curv", b"curv2", b"surf", b"parm", b"trim", b"hole", b"scrv",
             b"sp", b"end", b"con", b"bevel", b"c_interp", b"d_interp", b"lod", b"usemap",
             b"maplib", b"shadow_obj", b"trace_obj", b"ctech", b"stech", b"call", b"csh"}


def ref_obj(data):
    V, polys = [], []
    for toks in rows_of(data):
        k, a = toks[0], toks[1:]
        if k == b"v":
            if len(a) not in (3, 4, 6, 7):
                raise Refused
            V.append([rfloat(x) for x in a][:3])
        elif k in (b"vt", b"vp", b"vn"):
            if len(a) not in ((3,) if k == b"vn" else (1, 2, 3)):
                raise Refused
            [rfloat(x) for x in a]
        elif k == b"f":
            if len(a) < 3:
                raise Refused
            p = []
            for t in a:
                m = _REF.fullmatch(t)
                if not m or len(t) > 59:
                    raise Refused
                i = rint(m.group(1))
                if i == 0:
                    raise Refused
                p.append(i - 1 if i > 0 else len(V) + i)
            polys.append(p)
        elif k not in _OBJ_SKIP:
            raise Refused
    if not V or not polys or any(not 0 <= i < len(V) for p in polys for i in p):
        raise Refused
    return V, polys


def ref_off(data):
    rows = rows_of(data)
    if not rows:
        raise Refused
    m = re.fullmatch(rb"(ST)?(C)?(N)?OFF", rows[0][0])
    if not m:
        raise Refused
    per = 3 + (3 if m.group(3) else 0) + (2 if m.group(1) else 0)
    per = {per + 3, per + 4} if m.group(2) else {per}
    if len(rows[0]) > 1:
        counts, rest = rows[0][1:], rows[1:]
    elif len(rows) > 1:
        counts, rest = rows[1], rows[2:]
    else:
        raise Refused
    if len(counts) not in (2, 3):
        raise Refused
    counts = [rint(c) for c in counts]
    nv, nf = counts[0], counts[1]
    if min(counts) < 0 or nv + nf != len(rest) or nv == 0 or nf == 0:
        raise Refused
    V = []
    for r in rest[:nv]:
        if len(r) not in per:
            raise Refused
        V.append([rfloat(x) for x in r][:3])
    polys = []
    for r in rest[nv:]:
        k = rint(r[0])
        if k < 3 or not 0 <= len(r) - 1 - k <= 4:
            raise Refused
        p = [rint(x) for x in r[1:1 + k]]
        if any(not 0 <= i < nv for i in p):
            raise Refused
        [rfloat(x) for x in r[1 + k:]]
        polys.append(p)
    return V, polys


_PT = {b"char": "b", b"int8": "b", b"uchar": "B", b"uint8": "B", b"short": "h", b"int16": "h",
       b"ushort": "H", b"uint16": "H", b"int": "i", b"int32": "i", b"uint": "I", b"uint32": "I",
       b"float": "f", b"float32": "f", b"double": "d", b"float64": "d"}
_RANGE = {"b": (-128, 127), "B": (0, 255), "h": (-2**15, 2**15 - 1), "H": (0, 2**16 - 1),
          "i": (-2**31, 2**31 - 1), "I": (0, 2**32 - 1)}
_NAME = re.compile(rb"[A-Za-z0-9_\-.]+")


def ref_ply(data):
    if not data.startswith(b"ply") or data[3:4] not in (b"\n", b"\r"):
        raise Refused
    pos, n, fmt, els = 0, 0, None, []
    while True:
        nl = data.find(b"\n", pos)
        if nl < 0:
            raise Refused
        text = data[pos:nl]
        text = text[:-1] if text.endswith(b"\r") else text
        pos, n = nl + 1, n + 1
        w = text.split()
        if n == 1:
            continue
        if not w:
            raise Refused
        if n == 2:
            if w[0] != b"format" or len(w) != 3 or w[2] != b"1.0" or w[1] not in (
                    b"ascii", b"binary_little_endian", b"binary_big_endian"):
                raise Refused
            fmt = w[1]
        elif w[0] in (b"comment", b"obj_info"):
            pass
        elif w[0] == b"end_header" and len(w) == 1:
            break
        elif w[0] == b"element" and len(w) == 3 and _NAME.fullmatch(w[1]) and \
                re.fullmatch(rb"[0-9]{1,18}", w[2]) and w[1] not in [e[0] for e in els]:
            els.append((w[1], int(w[2]), []))
        elif w[0] == b"property" and els and (
                (len(w) == 3 and w[1] in _PT and _NAME.fullmatch(w[2])) or
                (len(w) == 5 and w[1] == b"list" and w[2] in _PT and _PT[w[2]] in _RANGE
                 and w[3] in _PT and _NAME.fullmatch(w[4]))) and \
                w[-1] not in [p[0] for p in els[-1][2]]:
            els[-1][2].append((w[-1], _PT[w[-2]], _PT[w[2]] if len(w) == 5 else None))
        else:
            raise Refused
    el = {e[0]: e for e in els}
    if b"vertex" not in el or b"face" not in el:
        raise Refused
    vp = {p[0]: p for p in el[b"vertex"][2]}
    if any(c not in vp or vp[c][2] is not None for c in (b"x", b"y", b"z")):
        raise Refused
    fp = {p[0]: p for p in el[b"face"][2]}
    lst = fp.get(b"vertex_indices") or fp.get(b"vertex_index")
    if lst is None or lst[2] is None or lst[1] not in _RANGE:
        raise Refused
    nv = el[b"vertex"][1]
    if nv == 0 or el[b"face"][1] == 0:
        raise Refused
    values = {}  # (element, property) -> list of values per item
    if fmt == b"ascii":
        rows = [ln.split() for ln in data[pos:].split(b"\n") if ln.split()]
        if len(rows) != sum(e[1] for e in els):
            raise Refused
        r = 0
        for name, count, props in els:
            for _ in range(count):
                toks, t = rows[r], 0
                r += 1
                for pname, typ, ctyp in props:
                    if t >= len(toks):
                        raise Refused
                    if ctyp is None:
                        v, t = ascii_value(toks[t], typ), t + 1
                    else:
                        c = rint(toks[t])
                        lo, hi = _RANGE[ctyp]
                        if not max(lo, 0) <= c <= hi or t + 1 + c > len(toks):
                            raise Refused
                        if (pname, name) == (lst[0], b"face") and c < 3:
                            raise Refused
                        v = [ascii_value(x, typ) for x in toks[t + 1:t + 1 + c]]
                        t += 1 + c
                    values.setdefault((name, pname), []).append(v)
                if t != len(toks):
                    raise Refused
    else:
        e = "<" if fmt == b"binary_little_endian" else ">"
        o = pos
        for name, count, props in els:
            for _ in range(count):
                for pname, typ, ctyp in props:
                    if ctyp is None:
                        if o + struct.calcsize(typ) > len(data):
                            raise Refused
                        v = struct.unpack_from(e + typ, data, o)[0]
                        o += struct.calcsize(typ)
                    else:
                        if o + struct.calcsize(ctyp) > len(data):
                            raise Refused
                        c = struct.unpack_from(e + ctyp, data, o)[0]
                        o += struct.calcsize(ctyp)
                        if c < 0 or o + c * struct.calcsize(typ) > len(data):
                            raise Refused
                        if (pname, name) == (lst[0], b"face") and c < 3:
                            raise Refused
                        v = list(struct.unpack_from(e + typ * c, data, o))
                        o += c * struct.calcsize(typ)
                    values.setdefault((name, pname), []).append(v)
        if o != len(data):
            raise Refused
    V = [list(c) for c in zip(*(values[(b"vertex", a)] for a in (b"x", b"y", b"z")))]
    if not all(np.isfinite(x) for v in V for x in v):
        raise Refused
    polys = values[(b"face", lst[0])]
    if any(not 0 <= i < nv for p in polys for i in p):
        raise Refused
    return V, polys


def ascii_value(tok, typ):
    if typ in "fd":
        x = rfloat(tok)
        if typ == "f":
            with np.errstate(over="ignore"):
                x = float(np.float32(x))
            if not np.isfinite(x):
                raise Refused
        return x
    v = rint(tok)
    lo, hi = _RANGE[typ]
    if not lo <= v <= hi:
        raise Refused
    return v


_FACET = [b"facet", b"normal", None, None, None, b"outer", b"loop", b"vertex", None, None, None,
          b"vertex", None, None, None, b"vertex", None, None, None, b"endloop", b"endfacet"]


def ref_stl(data):
    n = struct.unpack_from("<I", data, 80)[0] if len(data) >= 84 else None
    fits = n is not None and len(data) == 84 + 50 * n
    if data.lstrip()[:5].lower() == b"solid":
        try:
            return ref_stl_ascii(data)
        except Refused:
            if not fits:
                raise
    if not fits or n == 0:
        raise Refused
    soup = []
    for i in range(n):
        c = struct.unpack_from("<9f", data, 84 + 50 * i + 12)
        if not all(np.isfinite(c)):
            raise Refused
        soup.append(c)
    return weld(np.array(soup, dtype=np.float64).reshape(-1, 3))


def ref_stl_ascii(data):
    rows = rows_of(data, comment=False)
    if len(rows) < 2 or rows[0][0].lower() != b"solid" or rows[-1][0].lower() != b"endsolid":
        raise Refused
    body = [t for r in rows[1:-1] for t in r]
    if not body or len(body) % 21:
        raise Refused
    soup = []
    for f in range(len(body) // 21):
        toks = body[21 * f:21 * f + 21]
        for word, t in zip(_FACET, toks):
            if word is not None and t.lower() != word:
                raise Refused
        [rfloat(t) for t in toks[2:5]]
        soup.append([rfloat(toks[j]) for j in (8, 9, 10, 12, 13, 14, 16, 17, 18)])
    return weld(np.array(soup, dtype=np.float64).reshape(-1, 3))


def weld(points):
    """STL has no connectivity: the documented exact-coordinate weld (vertices sorted)."""
    keys = {}
    for p in sorted({tuple(p) for p in points.tolist()}):
        keys[p] = len(keys)
    V = np.array(list(keys), dtype=np.float64).reshape(-1, 3)
    F = np.array([keys[tuple(p)] for p in points.tolist()], dtype=np.int64).reshape(-1, 3)
    return V, F


def reference(data: bytes, ext: str):
    """(V, F) as the documented grammar gives it, or None if it refuses the file."""
    try:
        if ext == "stl":
            return ref_stl(data)
        V, polys = {"obj": ref_obj, "off": ref_off, "ply": ref_ply}[ext](data)
    except (Refused, IndexError, KeyError, ValueError, OverflowError, struct.error):
        return None
    return (np.array(V, dtype=np.float64).reshape(-1, 3),
            np.array(fan(polys), dtype=np.int64).reshape(-1, 3))


def check(tmp_path, data: bytes, ext: str, name="case"):
    path = tmp_path / f"{name}.{ext}"
    path.write_bytes(data)
    want = reference(data, ext)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PolygonMeshWarning)
        try:
            got = read_mesh(path)
        except MeshParseError as e:
            assert want is None, f"{ext} file refused although valid: {e}"
            assert e.file == path.name and (e.line is not None or e.offset is not None)
            return "refused"
    assert want is not None, f"{ext} file loaded although the grammar refuses it"
    V, F = got
    assert V.dtype == np.float64 and F.dtype == np.int64
    np.testing.assert_array_equal(V, want[0])
    np.testing.assert_array_equal(F, want[1])
    return "loaded"


# ------------------------------------------------------------------ seeds
def _knight_piece(shared_meshes, n_faces):
    """The first ``n_faces`` faces of decimated-knight.off with the vertices they use."""
    tok = (shared_meshes / "decimated-knight.off").read_bytes().split()
    nv = int(tok[1])
    V = np.array(tok[4:4 + 3 * nv], dtype=np.float64).reshape(nv, 3)
    F = np.array(tok[4 + 3 * nv:], dtype=np.int64).reshape(-1, 4)[:n_faces, 1:]
    used, F = np.unique(F, return_inverse=True)
    return V[used], F.reshape(-1, 3)


def _seeds(shared_meshes):
    V, F = _knight_piece(shared_meshes, 12)
    def r(x):
        return repr(float(x))
    obj = "".join(f"v {r(a)} {r(b)} {r(c)}\n" for a, b, c in V) + \
        "".join(f"f {a + 1} {b + 1}/1 {c + 1}//2\n" for a, b, c in F[:-1]) + \
        f"f {F[-1, 0] - len(V)} {F[-1, 1] - len(V)} {F[-1, 2] - len(V)}\n"
    moebius = (shared_meshes / "moebius.obj").read_bytes().split(b"\n")
    quads = b"\n".join([ln for ln in moebius if ln.startswith(b"v ")][:8] +
                       [b"f 1 2 4 3", b"f 3 4 6 5", b"f 5 6 8 7 1"])
    off = f"OFF\n{len(V)} {len(F) + 1} 0\n" + "".join(f"{r(a)} {r(b)} {r(c)}\n" for a, b, c in V)
    off += "".join(f"3 {a} {b} {c}\n" for a, b, c in F) + "4 0 1 2 3 255 0 0\n"
    head = ("ply\nformat {}\ncomment x\nelement vertex %d\nproperty float x\nproperty double y\n"
            "property float z\nproperty uchar q\nelement face %d\nproperty list uchar int "
            "vertex_indices\nelement edge 1\nproperty int a\nproperty int b\nend_header\n"
            % (len(V), len(F)))
    ply_a = head.format("ascii 1.0") + "".join(
        f"{r(a)} {r(b)} {r(c)} 3\n" for a, b, c in V) + "".join(
        f"3 {a} {b} {c}\n" for a, b, c in F) + "0 1\n"
    seeds = [("obj", obj.encode()), ("obj", quads), ("off", off.encode()),
             ("ply", ply_a.encode())]
    for fmt, e in (("binary_little_endian 1.0", "<"), ("binary_big_endian 1.0", ">")):
        body = b"".join(struct.pack(e + "fdfB", a, b, c, 3) for a, b, c in V)
        body += b"".join(struct.pack(e + "B3i", 3, *f) for f in F.tolist())
        body += struct.pack(e + "ii", 0, 1)
        seeds.append(("ply", head.format(fmt).encode() + body))
    # mixed list lengths (the walk over items) in binary
    mixed = head.replace("element face %d" % len(F), "element face 2").format(
        "binary_little_endian 1.0").encode()
    mixed += b"".join(struct.pack("<fdfB", a, b, c, 3) for a, b, c in V)
    mixed += struct.pack("<B3i", 3, 0, 1, 2) + struct.pack("<B4i", 4, 0, 2, 3, 1)
    seeds.append(("ply", mixed + struct.pack("<ii", 0, 1)))
    stl = "solid s\n" + "".join(
        "facet normal 0 0 1\nouter loop\n" + "".join(
            f"vertex {r(x)} {r(y)} {r(z)}\n" for x, y, z in V[f]) + "endloop\nendfacet\n"
        for f in F) + "endsolid s\n"
    seeds.append(("stl", stl.encode()))
    rec = b"".join(struct.pack("<3f9fH", 0, 0, 1, *V[f].ravel().tolist(), 0) for f in F)
    seeds.append(("stl", b"binary".ljust(80, b" ") + struct.pack("<I", len(F)) + rec))
    return seeds


_SWAP = [b"3.9", b"3junk", b"4294967299", b"0x1p3", b"1e", b"1.0.0", b"0junk", b"nan", b"inf",
         b"-1", b"0", b"1", b"-0", b"+2", b"1e999", b"255", b"256", b"-129", b"2/3", b"2//",
         b"99999999999999999999", b"\xff", b"f", b"v", b"vertex", b"facet", b"end_header",
         b"1e-400", b"3.40282357e38"]


def _mutate(rng, data: bytes, ext: str) -> bytes:
    kind = rng.integers(7)
    b = bytearray(data)
    if kind == 0:  # byte flips
        for _ in range(int(rng.integers(1, 4))):
            b[int(rng.integers(len(b)))] = int(rng.integers(256))
        return bytes(b)
    if kind == 1:  # truncation
        return data[:int(rng.integers(len(data)))]
    if kind == 2:  # flip a bit
        p = int(rng.integers(len(b)))
        b[p] ^= 1 << int(rng.integers(8))
        return bytes(b)
    lines = data.split(b"\n")
    if kind == 3 and ext != "stl" or kind == 6:  # count inflation / deflation of a number
        nums = [(i, m) for i, ln in enumerate(lines[:40])
                for m in re.finditer(rb"(?<![0-9.])[0-9]+(?![0-9.])", ln)]
        if nums:
            i, m = nums[int(rng.integers(len(nums)))]
            v = int(m.group())
            new = [v + 1, v - 1, v * 1000, 10**8, 2**32 + v, 2**63, 10**18][rng.integers(7)]
            lines[i] = lines[i][:m.start()] + str(new).encode() + lines[i][m.end():]
            return b"\n".join(lines)
    if kind == 4:  # delete or duplicate a line
        i = int(rng.integers(len(lines)))
        return b"\n".join(lines[:i] + ([lines[i]] * 2 if rng.random() < .5 else []) +
                          lines[i + 1:])
    # token replacement
    i = int(rng.integers(len(lines)))
    toks = lines[i].split(b" ")
    toks[int(rng.integers(len(toks)))] = _SWAP[rng.integers(len(_SWAP))]
    lines[i] = b" ".join(toks)
    return b"\n".join(lines)


# ------------------------------------------------------------------ the tests
def test_seeds_are_valid_and_match_the_reference(tmp_path, shared_meshes):
    for i, (ext, data) in enumerate(_seeds(shared_meshes)):
        assert check(tmp_path, data, ext, f"seed{i}") == "loaded"


def test_mutations(tmp_path, shared_meshes):
    """3,000 seeded mutations: a typed refusal or the reference's exact mesh, each."""
    rng = np.random.default_rng(20261221)
    seeds = _seeds(shared_meshes)
    outcomes = {"refused": 0, "loaded": 0}
    for case in range(3000):
        ext, data = seeds[case % len(seeds)]
        outcomes[check(tmp_path, _mutate(rng, data, ext), ext, f"m{case}")] += 1
    # Both outcomes occur, so neither branch of the oracle is vacuous.
    assert outcomes["refused"] > 1000 and outcomes["loaded"] > 100, outcomes


def test_count_inflation_is_bounded_in_memory(tmp_path, shared_meshes):
    """A header count of up to 2^63 costs memory in proportion to the file, not the count."""
    seeds = _seeds(shared_meshes)
    for n, (ext, data) in enumerate(seeds):
        for claim in (10**8, 4294967300, 2**63 - 1, 10**18):
            if ext == "stl":
                if data.startswith(b"solid"):
                    continue
                bad = data[:80] + struct.pack("<I", claim % 2**32) + data[84:]
            elif ext == "obj":
                continue
            elif ext == "ply":
                bad = re.sub(rb"element face \d+", b"element face %d" % claim, data, count=1)
            else:
                lines = data.split(b"\n")
                lines[1] = lines[1].split()[0] + b" %d 0" % claim
                bad = b"\n".join(lines)
            assert bad != data
            path = tmp_path / f"inflated{n}.{ext}"
            path.write_bytes(bad)
            tracemalloc.start()
            try:
                with pytest.raises(MeshParseError):
                    read_mesh(path)
                peak = tracemalloc.get_traced_memory()[1]
            finally:
                tracemalloc.stop()
            assert peak < 64 * len(bad) + 2**20, (ext, claim, peak)


_ply_types = st.sampled_from([b"char", b"uchar", b"short", b"ushort", b"int", b"uint", b"float",
                              b"double", b"int8", b"uint32", b"float64", b"bogus"])


@st.composite
def ply_files(draw):
    lines = [b"ply", draw(st.sampled_from([b"format ascii 1.0", b"format binary_little_endian 1.0",
                                           b"format binary_big_endian 1.0", b"format ascii 2.0"]))]
    for el in draw(st.lists(st.sampled_from([b"vertex", b"face", b"edge"]), max_size=3)):
        lines.append(b"element " + el + b" %d" % draw(st.sampled_from([0, 1, 2, 3, 2**40])))
        for _ in range(draw(st.integers(0, 4))):
            if draw(st.booleans()):
                lines.append(b"property list " + draw(_ply_types) + b" " + draw(_ply_types) +
                             b" " + draw(st.sampled_from([b"vertex_indices", b"vertex_index"])))
            else:
                lines.append(b"property " + draw(_ply_types) + b" " +
                             draw(st.sampled_from([b"x", b"y", b"z", b"w"])))
    if draw(st.integers(0, 9)) > 0:
        lines.append(b"end_header")
    body = draw(st.one_of(st.binary(max_size=120),
                          st.sampled_from([b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
                                           b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n0 1\n"])))
    return b"\n".join(lines) + b"\n" + body


_HYP = settings(max_examples=250, derandomize=True, database=None, deadline=None,
                suppress_health_check=list(HealthCheck))


@_HYP
@given(data=ply_files())
def test_generated_ply_headers(tmp_path_factory, data):
    check(tmp_path_factory.mktemp("ply"), data, "ply")


_num = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(lambda x: repr(x).encode()),
                 st.integers(-5, 10).map(lambda i: str(i).encode()),
                 st.sampled_from(_SWAP), st.binary(min_size=1, max_size=4))


@_HYP
@given(lines=st.lists(st.tuples(st.sampled_from([b"v", b"f", b"vt", b"vn", b"o", b"#", b"x"]),
                                st.lists(_num, max_size=5)), max_size=12))
def test_generated_obj_lines(tmp_path_factory, lines):
    data = b"".join(k + b" " + b" ".join(a) + b"\n" for k, a in lines)
    check(tmp_path_factory.mktemp("obj"), data, "obj")


@_HYP
@given(nv=st.integers(0, 5), nf=st.integers(0, 4),
       rows=st.lists(st.lists(_num, min_size=0, max_size=6), max_size=10))
def test_generated_off(tmp_path_factory, nv, nf, rows):
    data = b"OFF\n%d %d 0\n" % (nv, nf) + b"".join(b" ".join(r) + b"\n" for r in rows)
    check(tmp_path_factory.mktemp("off"), data, "off")


def test_nothing_but_mesh_errors_escape(tmp_path):
    """Arbitrary bytes under every extension: a MeshParseError, as the reference says."""
    rng = np.random.default_rng(5)
    for i in range(200):
        for ext in ("obj", "off", "ply", "stl"):
            p = tmp_path / f"r{i}.{ext}"
            p.write_bytes(bytes(rng.integers(0, 256, size=int(rng.integers(0, 300)),
                                             dtype=np.uint8)))
            check(tmp_path, p.read_bytes(), ext, f"r{i}")

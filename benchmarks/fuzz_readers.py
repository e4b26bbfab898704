"""Outcome table of mesh readers on a malformed corpus (issue 13, section 2). Not a test.

    python benchmarks/fuzz_readers.py [--reader new|old|plyfile|numpystl] [--n 4000]
        [--corpus DIR] [--timeout 8] [--mem-mb 768]

Builds ~4,000 files over the four formats (seeded, so every run sees the same bytes) from small
hand-made meshes and ``decimated-knight.off`` of the shared set, by the classes of the issue:
bad tokens, count inflation and deflation, truncation, byte flips, generated PLY headers,
tiny faces, non-finite coordinates, fake STL, empty files, encodings, and valid variants that
must load (mixed polygons, ``vertex_index``, binary PLY/STL, CRLF, negative OBJ indices, ...).

Each file is read in a worker process (so that a hang or a crash is seen, and ``SystemExit``
cannot end the run) with its address space capped at ``--mem-mb`` above its start. A case is
labelled by construction: ``reject`` (no valid mesh exists), ``valid`` (the mesh it must give,
compared exactly, by digest of V float64 and F int64), or ``any`` (a byte flip or OBJ truncation
may leave a different valid file: only the exception type counts). Outcomes:

* typed: a ``MeshError`` (or ``OSError``); a plain ``ValueError`` is counted as untyped;
* SystemExit, hang (no answer in ``--timeout`` s), crash (worker killed by a signal),
* memory blow-up: ``MemoryError``/``bad_alloc``, or a tracemalloc peak above 64x size + 64 MB,
* silent corruption: a ``reject`` case that loads, or a ``valid`` case that loads differently,
* valid rejected: a ``valid`` case that raises,
* untyped exception: anything else raised.

``old`` is the reader of commit da4142b (libigl for OBJ/OFF, meshio for PLY/STL), loaded from
git; ``plyfile`` and ``numpystl`` are those libraries' readers (PLY resp. STL cases only), with
the same face handling as the old reader.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import select
import struct
import subprocess
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("REFIMPL_SHARED", ROOT.parent / "shared")) / "meshes"
if not SHARED.is_dir():
    SHARED = Path("/work/shared/meshes")


def digest(V, F) -> str:
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    h = hashlib.sha256()
    h.update(str((V.shape, F.shape)).encode())
    h.update(V.tobytes())
    h.update(F.tobytes())
    return h.hexdigest()


# ---------------------------------------------------------------- base meshes and writers
def _knight():
    """decimated-knight.off by a minimal independent parse (split on whitespace)."""
    tok = (SHARED / "decimated-knight.off").read_text().split()
    nv, nf = int(tok[1]), int(tok[2])
    V = np.array(tok[4:4 + 3 * nv], dtype=np.float64).reshape(nv, 3)
    F = np.array(tok[4 + 3 * nv:], dtype=np.int64).reshape(nf, 4)[:, 1:]
    return V, F


def _bases():
    tet_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    tet_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    kV, kF = _knight()
    rng = np.random.default_rng(7)
    oct_V = np.vstack([np.eye(3), -np.eye(3)]) + rng.normal(scale=1e-3, size=(6, 3))
    oct_F = np.array([[0, 1, 2], [1, 3, 2], [3, 4, 2], [4, 0, 2],
                      [1, 0, 5], [3, 1, 5], [4, 3, 5], [0, 4, 5]])
    return {"tet": (tet_V, [list(f) for f in tet_F]),
            "oct": (oct_V, [list(f) for f in oct_F]),
            # a cube: six quads; and a mixed mesh: a square pyramid (one quad, four triangles)
            "cube": (np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float),
                     [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2],
                      [1, 3, 7, 5]]),
            "pyramid": (np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [.5, .5, 1]]),
                        [[0, 3, 2, 1], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]),
            "knight": (kV, [list(f) for f in kF])}


def fan(polys):
    return np.array([[p[0], p[i], p[i + 1]] for p in polys for i in range(1, len(p) - 1)],
                    dtype=np.int64).reshape(-1, 3)


def fmt(x) -> str:
    return repr(float(x))


def write_obj(V, polys, nl="\n", style="plain"):
    out = ["# fuzz base"]
    out += [f"v {fmt(a)} {fmt(b)} {fmt(c)}" for a, b, c in V]
    if style == "vtvn":
        out += ["vt 0.5 0.5", "vn 0 0 1"]
    n = len(V)
    for p in polys:
        if style == "vtvn":
            out.append("f " + " ".join(f"{i + 1}/1/1" for i in p))
        elif style == "neg":
            out.append("f " + " ".join(str(i - n) for i in p))
        else:
            out.append("f " + " ".join(str(i + 1) for i in p))
    return (nl.join(out) + nl).encode()


def write_off(V, polys, nl="\n"):
    out = ["OFF", f"{len(V)} {len(polys)} 0"]
    out += [f"{fmt(a)} {fmt(b)} {fmt(c)}" for a, b, c in V]
    out += [f"{len(p)} " + " ".join(map(str, p)) for p in polys]
    return (nl.join(out) + nl).encode()


def write_ply(V, polys, form="ascii", name="vertex_indices", vdtype="f8", comment=b"fuzz",
              extra_vertex_prop=False, idx="int"):
    endian = {"ascii": "=", "binary_little_endian": "<", "binary_big_endian": ">"}[form]
    vt = {"f4": "float", "f8": "double"}[vdtype]
    head = [b"ply", f"format {form} 1.0".encode(), b"comment " + comment,
            f"element vertex {len(V)}".encode(),
            f"property {vt} x".encode(), f"property {vt} y".encode(), f"property {vt} z".encode()]
    if extra_vertex_prop:
        head.append(b"property uchar red")
    head += [f"element face {len(polys)}".encode(), f"property list uchar {idx} {name}".encode(),
             b"end_header"]
    h = b"\n".join(head) + b"\n"
    if form == "ascii":
        rows = [" ".join(fmt(x) for x in v) + (" 7" if extra_vertex_prop else "") for v in V]
        rows += [f"{len(p)} " + " ".join(map(str, p)) for p in polys]
        return h + ("\n".join(rows) + "\n").encode()
    ic = {"int": "i4", "uint": "u4"}[idx]
    body = bytearray()
    Vc = np.asarray(V, dtype=endian + vdtype)
    if extra_vertex_prop:
        rec = np.zeros(len(V), dtype=[("v", endian + vdtype, 3), ("r", "u1")])
        rec["v"] = Vc
        rec["r"] = 7
        body += rec.tobytes()
    else:
        body += Vc.tobytes()
    for p in polys:
        body += struct.pack("B", len(p)) + np.asarray(p, dtype=endian + ic).tobytes()
    return h + bytes(body)


def write_stl_ascii(V, tris, nl="\n"):
    out = ["solid fuzz"]
    for t in tris:
        out += ["facet normal 0 0 1", " outer loop"]
        out += [f"  vertex {fmt(a)} {fmt(b)} {fmt(c)}" for a, b, c in V[t]]
        out += [" endloop", "endfacet"]
    out.append("endsolid fuzz")
    return (nl.join(out) + nl).encode()


def write_stl_binary(V, tris, header=b"fuzz binary stl"):
    rec = np.zeros(len(tris), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = np.asarray(V, dtype=np.float32)[np.asarray(tris)]
    return header.ljust(80, b" ") + struct.pack("<I", len(tris)) + rec.tobytes()


def stl_expected(V, tris, f32=False):
    soup = np.asarray(V, dtype=np.float64)[np.asarray(tris)].reshape(-1, 3)
    if f32:
        soup = soup.astype(np.float32).astype(np.float64)
    uniq, inv = np.unique(soup, axis=0, return_inverse=True)
    return uniq, inv.ravel().reshape(-1, 3)


# ---------------------------------------------------------------- the corpus
BAD_INT = [b"3.9", b"3junk", b"4294967299", b"0x3", b"3e0", b"--3", b"+-3", b"3/", b"",
           b"99999999999999999999999", b"-0", b"0", b"nan", b"\xff", b"1,2"]
BAD_INDEX = [t for t in BAD_INT if t not in (b"0", b"-0")]  # 0 is a fine 0-based index
BAD_FLOAT = [b"0x1p3", b"1e", b"1.0.0", b"0junk", b"nan", b"inf", b"-inf", b"NaN", b"1e999",
             b"--1", b"1..", b".", b"e5", b"1_0", b"\xc3\xa9", b"1,5", b"+", b"0x10"]


class Corpus:
    def __init__(self, out: Path):
        self.out = out
        self.cases = []
        out.mkdir(parents=True, exist_ok=True)

    def add(self, ext, cls, data: bytes, expect):
        """expect: "reject", "any", or (V, F) for a file that must load to exactly that."""
        i = len(self.cases)
        path = self.out / f"{i:05d}_{cls}.{ext}"
        path.write_bytes(data)
        label = expect if isinstance(expect, str) else "valid"
        self.cases.append({"path": str(path), "ext": ext, "cls": cls, "label": label,
                           "digest": None if isinstance(expect, str) else digest(*expect)})


def _replace_token(data: bytes, rng, kinds, bad):
    """Replace one token of a line whose first token is in ``kinds`` (b"" = any data line)."""
    lines = data.split(b"\n")
    cand = [i for i, ln in enumerate(lines) if ln.split() and
            (ln.split()[0] in kinds or b"" in kinds)]
    i = cand[rng.integers(len(cand))]
    toks = lines[i].split()
    j = int(rng.integers(1 if toks[0] in kinds and b"" not in kinds else 0, len(toks)))
    toks[j] = bad
    lines[i] = b" ".join(toks)
    return b"\n".join(lines)


def build_corpus(out: Path, n_target: int, seed: int = 13) -> Corpus:
    rng = np.random.default_rng(seed)
    C = Corpus(out)
    B = _bases()
    tri_bases = ["tet", "oct", "knight"]
    small = ["tet", "oct"]

    def valid_all(name):
        V, P = B[name]
        F = fan(P)
        tris = [list(t) for t in F]
        yield "obj", write_obj(V, P), (V, F)
        yield "obj", write_obj(V, P, nl="\r\n"), (V, F)
        yield "obj", write_obj(V, P, style="vtvn"), (V, F)
        yield "obj", write_obj(V, P, style="neg"), (V, F)
        yield "off", write_off(V, P), (V, F)
        yield "off", write_off(V, P, nl="\r\n"), (V, F)
        for form in ("ascii", "binary_little_endian", "binary_big_endian"):
            for name_ in ("vertex_indices", "vertex_index"):
                yield "ply", write_ply(V, P, form, name=name_), (V, F)
            V32 = np.asarray(V, np.float32).astype(np.float64)
            yield "ply", write_ply(V, P, form, vdtype="f4", extra_vertex_prop=True,
                                   comment=b"caf\xe9 \xff not utf-8", idx="uint"), (V32, F)
        yield "stl", write_stl_ascii(V, tris), stl_expected(V, tris)
        yield "stl", write_stl_binary(V, tris), stl_expected(V, tris, f32=True)
        yield "stl", write_stl_binary(V, tris, header=b"solid but binary"), \
            stl_expected(V, tris, f32=True)

    # 1. valid variants that must load, including mixed polygons
    for name in B:
        for ext, data, exp in valid_all(name):
            C.add(ext, "valid", data, exp)
    valid_pool = [(e, d) for name in tri_bases + ["pyramid"] for e, d, _ in valid_all(name)]

    # 2. bad tokens (every one of them must be refused)
    for _ in range(700):
        name = small[rng.integers(2)] if rng.random() < .7 else "knight"
        V, P = B[name]
        which = rng.integers(6)
        if which == 0:
            C.add("obj", "bad_token", _replace_token(write_obj(V, P), rng, [b"f"],
                                                     BAD_INT[rng.integers(len(BAD_INT))]),
                  "reject")
        elif which == 1:
            C.add("obj", "bad_token", _replace_token(write_obj(V, P), rng, [b"v"],
                                                     BAD_FLOAT[rng.integers(len(BAD_FLOAT))]),
                  "reject")
        elif which == 2:
            d = write_off(V, P)
            lines = d.split(b"\n")
            k = int(rng.integers(2, len(lines) - 1))
            toks = lines[k].split()
            j = int(rng.integers(len(toks)))
            is_face = k >= 2 + len(V)
            bad = BAD_INDEX if is_face else BAD_FLOAT
            toks[j] = bad[rng.integers(len(bad))]
            lines[k] = b" ".join(toks)
            C.add("off", "bad_token", b"\n".join(lines), "reject")
        elif which == 3:
            d = write_ply(V, P, "ascii")
            head, body = d.split(b"end_header\n")
            lines = body.split(b"\n")
            k = int(rng.integers(len(lines) - 1))
            toks = lines[k].split()
            j = int(rng.integers(len(toks)))
            is_face = k >= len(V)
            bad = BAD_INDEX if is_face else BAD_FLOAT
            toks[j] = bad[rng.integers(len(bad))]
            lines[k] = b" ".join(toks)
            C.add("ply", "bad_token", head + b"end_header\n" + b"\n".join(lines), "reject")
        elif which == 4:
            d = write_stl_ascii(V, [list(t) for t in fan(P)])
            C.add("stl", "bad_token", _replace_token(d, rng, [b"vertex"],
                                                     BAD_FLOAT[rng.integers(len(BAD_FLOAT))]),
                  "reject")
        else:  # an index past the last vertex, or OBJ index 0
            if rng.random() < .5:
                d = write_obj(V, P).replace(b"\nf 1 ", b"\nf %d " % (len(V) + 1), 1)
                if b"\nf 1 " not in write_obj(V, P):
                    d = write_obj(V, P) + b"f 1 2 %d\n" % (len(V) + 1)
                C.add("obj", "bad_token", d, "reject")
            else:
                d = write_off(V, P).rstrip(b"\n").rsplit(b" ", 1)[0] + b" %d\n" % len(V)
                C.add("off", "bad_token", d, "reject")

    # 3. count inflation (memory) and deflation / mismatches
    big = [10**8, 4294967300, 2**31, 2**32 + 4, 10**12, 2**63 - 1, 2**64 + 3]
    for _ in range(500):
        name = tri_bases[rng.integers(3)]
        V, P = B[name]
        nv, nf = len(V), len(P)
        which = rng.integers(6)
        c = big[rng.integers(len(big))] if rng.random() < .6 else int(rng.integers(1, 5)) * nf + 1
        if which == 0:
            d = write_off(V, P).replace(b"%d %d 0" % (nv, nf), b"%d %d 0" % (nv, c), 1)
            C.add("off", "count_inflation", d, "reject")
        elif which == 1:
            d = write_off(V, P).replace(b"%d %d 0" % (nv, nf), b"%d %d 0" % (c, nf), 1)
            C.add("off", "count_inflation", d, "reject")
        elif which in (2, 3):
            form = ["ascii", "binary_little_endian", "binary_big_endian"][rng.integers(3)]
            d = write_ply(V, P, form)
            el = [b"element face %d" % nf, b"element vertex %d" % nv][rng.integers(2)]
            d = d.replace(el, el.rsplit(b" ", 1)[0] + b" %d" % c, 1)
            C.add("ply", "count_inflation", d, "reject")
        elif which == 4:
            d = bytearray(write_stl_binary(V, [list(t) for t in fan(P)]))
            c = c % 2**32
            d[80:84] = struct.pack("<I", c if c != len(fan(P)) else c + 1)
            C.add("stl", "count_inflation", bytes(d), "reject")
        else:  # one too low / one too high
            delta = [-1, 1][rng.integers(2)]
            if rng.random() < .5:
                d = write_off(V, P).replace(b"%d %d 0" % (nv, nf), b"%d %d 0" % (nv, nf + delta), 1)
                C.add("off", "count_deflation", d, "reject")
            else:
                form = ["ascii", "binary_little_endian", "binary_big_endian"][rng.integers(3)]
                d = write_ply(V, P, form).replace(b"element face %d" % nf,
                                                  b"element face %d" % (nf + delta), 1)
                C.add("ply", "count_deflation", d, "reject")

    # 4. truncation: count-based formats must refuse unless only trailing whitespace went
    for _ in range(600):
        ext, d = valid_pool[rng.integers(len(valid_pool))]
        cut = int(rng.integers(0, len(d)))
        t = d[:cut]
        binary = b"binary_" in d[:200] or (ext == "stl" and not d.startswith(b"solid fuzz"))
        if ext == "obj":
            C.add(ext, "truncation", t, "any")
        elif not binary and t.rstrip() == d.rstrip():
            C.add(ext, "truncation", t, "any")
        else:
            C.add(ext, "truncation", t, "reject")

    # 5. byte flips (any label: a flipped digit is another valid file)
    for _ in range(900):
        ext, d = valid_pool[rng.integers(len(valid_pool))]
        b = bytearray(d)
        for _k in range(int(rng.integers(1, 4))):
            p = int(rng.integers(len(b)))
            b[p] = int(rng.integers(256))
        C.add(ext, "byte_flip", bytes(b), "any")

    # 6. generated PLY headers (random formats, elements, types, junk, missing end_header)
    types = [b"char", b"uchar", b"short", b"ushort", b"int", b"uint", b"float", b"double",
             b"int8", b"uint8", b"int16", b"float32", b"float64", b"bogus", b"list"]
    for _ in range(450):
        lines = [b"ply"]
        if rng.random() < .9:
            lines.append([b"format ascii 1.0", b"format binary_little_endian 1.0",
                          b"format binary_big_endian 1.0", b"format ascii 2.0",
                          b"format foo 1.0"][rng.integers(5)])
        for _e in range(int(rng.integers(0, 4))):
            nm = [b"vertex", b"face", b"edge", b"x"][rng.integers(4)]
            lines.append(b"element " + nm + b" %d" % [0, 1, 3, 10**9][rng.integers(4)])
            for _p in range(int(rng.integers(0, 5))):
                if rng.random() < .3:
                    lines.append(b"property list " + types[rng.integers(len(types))] + b" " +
                                 types[rng.integers(len(types))] + b" " +
                                 [b"vertex_indices", b"vertex_index", b"a"][rng.integers(3)])
                else:
                    lines.append(b"property " + types[rng.integers(len(types))] + b" " +
                                 [b"x", b"y", b"z", b"w"][rng.integers(4)])
        if rng.random() < .8:
            lines.append(b"end_header")
        body = bytes(rng.integers(0, 256, size=int(rng.integers(0, 200)), dtype=np.uint8)) \
            if rng.random() < .5 else b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"
        C.add("ply", "gen_header", b"\n".join(lines) + (b"\n" if rng.random() < .9 else b"") +
              body, "any")
    for tail in (b"", b"\n", b"\ncomment x", b"\nelement vertex 3", b"\nelement vertex 3\n"):
        C.add("ply", "gen_header", b"ply\nformat ascii 1.0" + tail, "reject")
        C.add("ply", "gen_header", b"ply\nformat binary_little_endian 1.0" + tail, "reject")

    # 7. tiny faces and non-finite coordinates
    for name in ["tet", "oct", "knight"]:
        V, P = B[name]
        for k in (1, 2):
            bad = [list(range(k))]
            C.add("obj", "tiny_face", write_obj(V, P + bad), "reject")
            C.add("off", "tiny_face", write_off(V, P + bad), "reject")
            for form in ("ascii", "binary_little_endian", "binary_big_endian"):
                C.add("ply", "tiny_face", write_ply(V, P + bad, form), "reject")
        for val in (np.nan, np.inf, -np.inf):
            W = np.array(V, dtype=float)
            W[int(rng.integers(len(W))), int(rng.integers(3))] = val
            tris = [list(t) for t in fan(P)]
            for form in ("ascii", "binary_little_endian", "binary_big_endian"):
                C.add("ply", "nonfinite", write_ply(W, P, form), "reject")
            C.add("stl", "nonfinite", write_stl_binary(W, tris), "reject")
            txt = {np.nan: b"nan", np.inf: b"inf", -np.inf: b"-inf"}[val]
            for ext, d in (("obj", write_obj(V, P)), ("off", write_off(V, P)),
                           ("stl", write_stl_ascii(V, tris))):
                C.add(ext, "nonfinite", _replace_token(d, rng, [b"v", b"vertex"] if ext != "off"
                                                       else [b"0.0", b"1.0", b"0"], txt)
                      if ext != "off" else d.replace(b"\n" + fmt(V[0][0]).encode() + b" ",
                                                     b"\n" + txt + b" ", 1), "reject")

    # 8. fake STL, empty and whitespace files, no faces, no vertices
    for _ in range(150):
        n = int(rng.integers(1, 40)) * 4
        words = [b"solid", b"facet", b"vertex", b"word", b"outer", b"a"]
        d = b"\n".join(words[rng.integers(len(words))] + b" 1 2 3" for _ in range(n))
        C.add("stl", "fake_stl", d, "reject")
    d = write_stl_ascii(*B["tet"][:1], [[0, 1, 2]])
    C.add("stl", "fake_stl", d.replace(b"endloop", b"endloop\nvertex 1 2 3"), "reject")
    C.add("stl", "fake_stl", d.replace(b"endfacet", b""), "reject")
    for ext in ("obj", "off", "ply", "stl"):
        for d in (b"", b"\n", b"   \n\n", b"# comment only\n", b"\x00" * 100, b"\xff\xfe"):
            C.add(ext, "empty", d, "reject")
    C.add("obj", "empty", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "reject")
    C.add("obj", "empty", b"f 1 2 3\n", "reject")
    C.add("off", "empty", b"OFF\n0 0 0\n", "reject")
    C.add("off", "empty", b"OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n", "reject")
    C.add("stl", "empty", b"\0" * 80 + struct.pack("<I", 0), "reject")
    C.add("stl", "empty", b"solid x\nendsolid x\n", "reject")
    C.add("ply", "empty", write_ply(B["tet"][0], []), "reject")

    # 9. token replacements in random data lines, until the target size
    while len(C.cases) < n_target:
        ext, d = valid_pool[rng.integers(len(valid_pool))]
        if b"binary_" in d[:200] or (ext == "stl" and not d.startswith(b"solid")):
            continue
        pool = BAD_INT + BAD_FLOAT + [b"1", b"0", b"-1", b"2.5", b"f", b"v", b"vertex"]
        C.add(ext, "token_swap", _replace_token(d, rng, [b""], pool[rng.integers(len(pool))]),
              "any")
    return C


# ---------------------------------------------------------------- readers under test
def _load_reader(kind):
    if kind == "new":
        sys.path.insert(0, str(ROOT))
        from refimpl.io import read_mesh
        return read_mesh
    if kind == "old":
        src = subprocess.run(["git", "-C", str(ROOT), "show", "da4142b:refimpl/io.py"],
                             capture_output=True, text=True, check=True).stdout
        ns = {"__name__": "old_io"}
        exec(compile(src, "old_io.py", "exec"), ns)
        return ns["read_mesh"]
    if kind == "plyfile":
        import plyfile

        def read(path):
            if not path.endswith(".ply"):
                raise NotImplementedError
            d = plyfile.PlyData.read(path)
            v = d["vertex"]
            V = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)
            f = d["face"].data
            key = "vertex_indices" if "vertex_indices" in f.dtype.names else "vertex_index"
            polys = list(f[key])
            F = fan([list(p) for p in polys])
            return V, F
        return read
    if kind == "numpystl":
        from stl import mesh as stl_mesh

        def read(path):
            if not path.endswith(".stl"):
                raise NotImplementedError
            m = stl_mesh.Mesh.from_file(path)
            soup = np.asarray(m.vectors, dtype=np.float64).reshape(-1, 3)
            uniq, inv = np.unique(soup, axis=0, return_inverse=True)
            return uniq, inv.ravel().reshape(-1, 3)
        return read
    raise SystemExit(f"unknown reader {kind}")


def worker(kind, mem_mb):
    import resource
    import tracemalloc
    import warnings

    read = _load_reader(kind)
    try:
        from refimpl.errors import MeshError
    except ImportError:
        sys.path.insert(0, str(ROOT))
        from refimpl.errors import MeshError
    with open("/proc/self/statm") as fh:
        vm = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    lim = vm + mem_mb * 2**20
    resource.setrlimit(resource.RLIMIT_AS, (lim, lim))
    warnings.simplefilter("ignore")
    # libraries print (C++ to fd 1 too): keep the protocol channel on a private descriptor
    out = os.fdopen(os.dup(1), "w")
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
    sys.stdout = open(os.devnull, "w")
    for line in sys.stdin:
        path = line.strip()
        size = os.path.getsize(path)
        tracemalloc.start()
        res = {}
        try:
            V, F = read(path)
            res = {"out": "loaded", "digest": digest(V, F)}
        except NotImplementedError:
            res = {"out": "n/a"}
        except MemoryError:
            res = {"out": "blowup", "exc": "MemoryError"}
        except SystemExit as e:
            res = {"out": "SystemExit", "exc": repr(e)[:200]}
        except (MeshError, OSError) as e:
            res = {"out": "typed", "exc": type(e).__name__}
        except BaseException as e:  # noqa: BLE001 - measuring what escapes
            msg = f"{type(e).__name__}: {e}"[:200]
            res = {"out": "blowup" if "bad_alloc" in msg or "alloc" in msg.lower()
                   else "untyped", "exc": msg}
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        res["peak"] = peak
        if peak > 64 * size + 64 * 2**20 and res["out"] != "blowup":
            res["exc"] = f"peak {peak / 2**20:.0f} MB ({res['out']})"
            res["out"] = "blowup"
        out.write(json.dumps(res) + "\n")
        out.flush()


class Pool:
    def __init__(self, kind, mem_mb):
        self.args = [sys.executable, __file__, "--worker", kind, "--mem-mb", str(mem_mb)]
        self.p = None

    def start(self):
        env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1")
        self.p = subprocess.Popen(self.args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, env=env, text=True, bufsize=1)

    def ask(self, path, timeout):
        if self.p is None or self.p.poll() is not None:
            self.start()
        self.p.stdin.write(path + "\n")
        self.p.stdin.flush()
        r, _, _ = select.select([self.p.stdout], [], [], timeout)
        if not r:
            self.p.kill()
            self.p.wait()
            self.p = None
            return {"out": "hang"}
        line = self.p.stdout.readline()
        if not line:
            rc = self.p.wait()
            self.p = None
            return {"out": "crash", "exc": f"exit {rc}"}
        return json.loads(line)


def classify(case, res):
    o = res["out"]
    if o == "loaded":
        if case["label"] == "reject":
            return "silent corruption"
        if case["label"] == "valid":
            return "loaded correctly" if res["digest"] == case["digest"] else "silent corruption"
        return "loaded (any)"
    if case["label"] == "valid" and o in ("typed", "untyped"):
        return "valid rejected"
    return {"typed": "typed MeshError", "untyped": "untyped exception", "hang": "hang",
            "blowup": "memory blow-up", "SystemExit": "SystemExit", "crash": "crash",
            "n/a": "n/a"}[o]


COLS = ["typed MeshError", "loaded correctly", "loaded (any)", "SystemExit", "hang",
        "memory blow-up", "silent corruption", "valid rejected", "untyped exception", "crash"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reader", default="new")
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--corpus", default="/tmp/refimpl_fuzz_corpus")
    ap.add_argument("--timeout", type=float, default=8.0)
    ap.add_argument("--mem-mb", type=int, default=768)
    ap.add_argument("--worker", default=None)
    ap.add_argument("--examples", type=int, default=3)
    a = ap.parse_args()
    if a.worker:
        return worker(a.worker, a.mem_mb)
    t0 = time.time()
    C = build_corpus(Path(a.corpus), a.n)
    pool = Pool(a.reader, a.mem_mb)
    table = defaultdict(Counter)
    examples = defaultdict(list)
    for case in C.cases:
        res = pool.ask(case["path"], a.timeout)
        k = classify(case, res)
        if k == "n/a":
            continue
        table[case["cls"]][k] += 1
        table["ALL " + case["ext"]][k] += 1
        table["ALL"][k] += 1
        if k not in ("typed MeshError", "loaded correctly", "loaded (any)") and \
                len(examples[k]) < a.examples:
            examples[k].append(f"{Path(case['path']).name}: {res.get('exc', '')}")
    if pool.p is not None:
        pool.p.stdin.close()
        pool.p.wait()
    cols = [c for c in COLS if any(table[r][c] for r in table)]
    print(f"reader={a.reader}  cases={sum(table['ALL'].values())}  {time.time() - t0:.0f} s")
    print("| class | " + " | ".join(cols) + " |")
    print("|---|" + "---:|" * len(cols))
    for r in sorted(table, key=lambda r: (r.startswith("ALL"), r)):
        print(f"| {r} | " + " | ".join(str(table[r][c]) for c in cols) + " |")
    for k, ex in examples.items():
        print(f"{k}: " + "; ".join(ex))


if __name__ == "__main__":
    main()

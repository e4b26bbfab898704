"""Reading ``.npz`` archives from an untrusted directory without pickle and without trusting
their sizes.

An ``.npz`` is a zip archive of ``.npy`` members. For each member the zip directory gives
the compressed and the uncompressed size, and the ``.npy`` header (read with
``numpy.lib.format.read_array_header_*``, a bounded literal parse) gives dtype and shape.
Nothing is inflated beyond the header until the caller has checked that shape against what
it expects, the uncompressed size equals header + shape × itemsize exactly, and (for arrays
whose size is not known in advance) the compression ratio is plausible. The data are then
read with a byte limit, so a member whose stream inflates further than its directory entry
says stops there (and fails its CRC check).
"""

from __future__ import annotations

import math
import zipfile

import numpy as np
import numpy.lib.format as npformat

from ..errors import FileAdapterError

#: Most members an archive may hold (the formats used have at most six).
MAX_MEMBERS = 64
#: Longest ``.npy`` header accepted (numpy's own default limit).
MAX_NPY_HEADER = 10000
_METHODS = {zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED, zipfile.ZIP_BZIP2, zipfile.ZIP_LZMA}


class Member:
    """One ``.npy`` member: ``shape``, ``dtype``, ``fortran``, ``nbytes`` (data bytes),
    ``size`` (uncompressed bytes, header included) and ``compressed`` (stored bytes)."""

    def __init__(self, key, info, shape, dtype, fortran, offset):
        self.key, self.info = key, info
        self.shape, self.dtype, self.fortran, self.offset = shape, dtype, fortran, offset
        self.nbytes = math.prod(shape) * dtype.itemsize
        self.size, self.compressed = info.file_size, info.compress_size


class Archive:
    """The members of an ``.npz`` (headers only, see module docstring)."""

    def __init__(self, fh, where: str):
        self.where = where
        try:
            self.zf = zipfile.ZipFile(fh)
            infos = self.zf.infolist()
        except Exception as exc:  # noqa: BLE001  (never quote the archive)
            raise FileAdapterError(f"{where}: not a readable .npz (zip) archive "
                                   f"({type(exc).__name__})") from None
        if len(infos) > MAX_MEMBERS:
            raise FileAdapterError(f"{where}: {len(infos)} archive members (at most "
                                   f"{MAX_MEMBERS})")
        names = [i.filename for i in infos]
        if len(set(names)) != len(names):
            raise FileAdapterError(f"{where}: the archive holds a member name twice")
        self._infos = {}
        for info in infos:
            if not info.filename.endswith(".npy"):
                continue
            if info.flag_bits & 0x1:
                raise FileAdapterError(f"{where}: encrypted archive member")
            if info.compress_type not in _METHODS:
                raise FileAdapterError(f"{where}: archive member uses an unsupported "
                                       "compression method")
            self._infos[info.filename[:-4]] = info
        self._members: dict[str, Member] = {}

    def keys(self) -> set[str]:
        return set(self._infos)

    def member(self, key: str) -> Member:
        """Header of member ``key`` (inflates only the header)."""
        if key in self._members:
            return self._members[key]
        info = self._infos[key]
        where = f"{self.where}: member {key!r}"
        try:
            with self.zf.open(info) as fp:
                version = npformat.read_magic(fp)
                if version == (1, 0):
                    shape, fortran, dtype = npformat.read_array_header_1_0(
                        fp, max_header_size=MAX_NPY_HEADER)
                elif version == (2, 0):
                    shape, fortran, dtype = npformat.read_array_header_2_0(
                        fp, max_header_size=MAX_NPY_HEADER)
                else:
                    raise FileAdapterError(f"{where}: .npy format version {version} (1.0 or "
                                           "2.0 expected)")
                offset = fp.tell()
        except FileAdapterError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise FileAdapterError(f"{where}: not a valid .npy header "
                                   f"({type(exc).__name__})") from None
        if dtype.hasobject:
            raise FileAdapterError(f"{where}: object array refused (it would need pickle; "
                                   ".npz files are read without pickle)")
        if dtype.fields is not None or dtype.subdtype is not None or dtype.kind not in "biufcSU":
            raise FileAdapterError(f"{where}: dtype kind {dtype.kind!r}; numeric arrays only")
        if not all(isinstance(s, int) and s >= 0 for s in shape):
            raise FileAdapterError(f"{where}: invalid shape in the .npy header")
        m = Member(key, info, tuple(shape), dtype, fortran, offset)
        if m.size != offset + m.nbytes:
            raise FileAdapterError(
                f"{where}: the zip directory gives {m.size} uncompressed bytes but the .npy "
                f"header declares {offset + m.nbytes} (shape {m.shape}, {dtype}); the member "
                "is truncated or padded")
        self._members[key] = m
        return m

    def read(self, key: str) -> np.ndarray:
        """Data of member ``key``; call only after checking :meth:`member` (its size)."""
        m = self.member(key)
        where = f"{self.where}: member {key!r}"
        try:
            with self.zf.open(m.info) as fp:
                fp.read(m.offset)
                buf = fp.read(m.nbytes)
                fp.read(1)  # reach the end of the member, where zipfile checks the CRC
        except Exception as exc:  # noqa: BLE001
            raise FileAdapterError(f"{where}: corrupt member data "
                                   f"({type(exc).__name__})") from None
        if len(buf) != m.nbytes:
            raise FileAdapterError(f"{where}: member data end early")
        A = np.frombuffer(buf, dtype=m.dtype)
        return A.reshape(m.shape, order="F" if m.fortran else "C")

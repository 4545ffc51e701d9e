"""Read the members of an ``.npz`` archive that a caller needs, each with a size cap.

``np.load`` reads whatever the archive holds: a 2.9 MB file with a deflated member of 3 GB
of zeros costs 3 GB, and a ``.npy`` header may claim any shape. :func:`read_npz` instead

* refuses an archive whose central directory lists more than MAX_MEMBERS members or takes
  more than MAX_DIRECTORY_BYTES (zipfile would hold all of it in memory);
* reads only the members named by the caller, and never looks at the others;
* checks each member's uncompressed size from the zip directory against its cap before a
  byte is read, and its ``.npy`` header (shape x item size) against that size; zipfile
  then reads no more than that size, however the data inflate;
* never unpickles (object arrays are refused);
* returns the ``lazy`` members, when they are stored uncompressed in C order, as
  :class:`StoredRows`: row blocks read from the file on demand (``rows[a:b]``), so an
  (N, 6) column of a one-hour stream is never in memory whole. Compressed members are
  inflated whole, up to MAX_INFLATED_BYTES in all.

Errors are :class:`NpzError` (a ValueError) with a message that names the member and the cap.
"""

from __future__ import annotations

import math
import os
import struct
import weakref
import zipfile
import zlib

import numpy as np

MAX_MEMBERS = 1024
MAX_DIRECTORY_BYTES = 1 << 20
MAX_NPY_HEADER_BYTES = 10_000  # numpy's own default limit
MAX_INFLATED_BYTES = 256 << 20
"""Compressed members are inflated whole; all of them together up to this many bytes."""

BLOCK_ROWS = 1 << 18  # rows per block in all_finite and blocks


class NpzError(ValueError):
    """The archive or one of its members cannot be read within its caps."""


def _mb(n: int) -> str:
    return f"{n / 1e6:,.1f} MB ({n:,} bytes)"


def _directory(fh) -> tuple[int, int]:
    """(members, central directory bytes) from the end-of-directory record (zip64 too)."""
    fh.seek(0, os.SEEK_END)
    end = fh.tell()
    tail_len = min(end, 22 + 65535)
    fh.seek(end - tail_len)
    tail = fh.read(tail_len)
    i = tail.rfind(b"PK\x05\x06")
    if i < 0 or len(tail) - i < 22:
        raise NpzError("not an .npz archive of arrays (no zip directory)")
    _, _, _, _, n, size, _, _ = struct.unpack("<4s4H2LH", tail[i:i + 22])
    if (n == 0xFFFF or size == 0xFFFFFFFF) and i >= 20 and tail[i - 20:i - 16] == b"PK\x06\x07":
        (offset,) = struct.unpack("<Q", tail[i - 12:i - 4])
        fh.seek(offset)
        rec = fh.read(56)
        if len(rec) == 56 and rec[:4] == b"PK\x06\x06":
            n, size = struct.unpack("<QQ", rec[32:48])
    return n, size


class _File:
    """One open descriptor shared by the lazy members of an archive; closed with the last."""

    def __init__(self, path):
        self.fd = os.open(path, os.O_RDONLY)
        self._finalizer = weakref.finalize(self, os.close, self.fd)

    def pread(self, n: int, offset: int) -> bytes:
        out = bytearray()
        while len(out) < n:
            chunk = os.pread(self.fd, n - len(out), offset + len(out))
            if not chunk:
                raise NpzError("the archive ends inside a member (was it truncated while in use?)")
            out += chunk
        return bytes(out)


class StoredRows:
    """An uncompressed C-order ``.npy`` member, read by rows: ``rows[a:b]`` is an ndarray.

    Quacks like the array for what stream consumers use: ``shape``, ``ndim``, ``dtype``,
    ``len``, slicing along axis 0, ``astype(dtype, copy=False)``.
    """

    def __init__(self, file: _File, offset: int, shape: tuple, dtype: np.dtype, out_dtype: np.dtype | None = None):
        self._file, self._offset, self.shape = file, offset, tuple(shape)
        self._stored = np.dtype(dtype)
        self.dtype = np.dtype(out_dtype) if out_dtype is not None else self._stored
        self._row = int(np.prod(self.shape[1:], dtype=np.int64)) * self._stored.itemsize

    @property
    def ndim(self) -> int:
        return len(self.shape)

    def __len__(self) -> int:
        return self.shape[0]

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        """The whole member in memory: what np.asarray asks for (and what a stream avoids)."""
        a = self[0:len(self)]
        return a if dtype is None else a.astype(dtype)

    def astype(self, dtype, copy: bool = True) -> "StoredRows":
        return StoredRows(self._file, self._offset, self.shape, self._stored, dtype)

    def __getitem__(self, key):
        if isinstance(key, (int, np.integer)):
            k = int(key) + (len(self) if key < 0 else 0)
            if not 0 <= k < len(self):
                raise IndexError(key)
            return self[k:k + 1][0]
        if not isinstance(key, slice) or key.step not in (None, 1):
            raise TypeError("StoredRows reads contiguous row ranges only (rows[a:b])")
        a, b, _ = key.indices(len(self))
        b = max(a, b)
        raw = self._file.pread((b - a) * self._row, self._offset + a * self._row)
        out = np.frombuffer(raw, dtype=self._stored).reshape((b - a, *self.shape[1:]))
        return out.astype(self.dtype) if out.dtype != self.dtype else out.copy()  # writable, owned


def blocks(a, rows: int = BLOCK_ROWS):
    """The array ``a`` (ndarray or StoredRows) in blocks of ``rows`` rows, as ndarrays."""
    if a.ndim == 0:  # a 0-d array has no rows: it is its own block
        yield a
        return
    for i in range(0, len(a), rows):
        yield a[i:i + rows]


def all_finite(a) -> bool:
    """True when no element of ``a`` (ndarray or StoredRows) is NaN or infinite, block by block."""
    return all(bool(np.all(np.isfinite(b))) for b in blocks(a))


def _header(fh, name: str, size: int) -> tuple[tuple, np.dtype, bool, int]:
    """(shape, dtype, fortran_order, header bytes) of the .npy member open in ``fh``."""
    fmt = np.lib.format
    try:
        version = fmt.read_magic(fh)
        read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
        shape, fortran, dtype = read(fh, max_header_size=MAX_NPY_HEADER_BYTES)
    except (ValueError, SyntaxError, struct.error, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise NpzError(f"{name} is not a readable .npy array: {exc}") from None
    if dtype.hasobject:
        raise NpzError(f"{name} holds object arrays; only numeric and text arrays are read")
    return shape, dtype, fortran, fh.tell()


def read_npz(path, caps: dict[str, int], lazy=()) -> dict[str, object]:
    """The members of the .npz at ``path`` that ``caps`` names (name -> most bytes, without
    ``.npy``), as ndarrays, or as StoredRows for the ``lazy`` ones stored uncompressed.
    Members the archive lacks are absent from the result; members ``caps`` does not name
    are never read."""
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise NpzError(f"cannot read: {exc.strerror or exc}") from None
    with fh:
        n, dir_size = _directory(fh)
        if n > MAX_MEMBERS or dir_size > MAX_DIRECTORY_BYTES:
            raise NpzError(f"lists {n:,} members in {_mb(dir_size)} of zip directory; an .npz is read "
                           f"with at most {MAX_MEMBERS:,} members and {_mb(MAX_DIRECTORY_BYTES)} of directory")
        try:
            zf = zipfile.ZipFile(fh)
        except (zipfile.BadZipFile, OSError, ValueError, NotImplementedError, EOFError, RuntimeError,
                struct.error) as exc:  # a damaged directory: zipfile says so in any of these
            raise NpzError(f"not an .npz archive of arrays: {exc}") from None
        shared = None
        inflated = 0
        out: dict[str, object] = {}
        for name, cap in caps.items():
            try:
                info = zf.getinfo(f"{name}.npy")
            except KeyError:
                continue
            if info.flag_bits & 0x1:
                raise NpzError(f"{name} is encrypted")
            if info.file_size > cap:
                raise NpzError(f"{name} holds {_mb(info.file_size)}; the cap for {name} is {_mb(cap)}")
            try:
                with zf.open(info) as member:
                    shape, dtype, fortran, hlen = _header(member, name, info.file_size)
                    nbytes = math.prod(shape) * dtype.itemsize
                    if hlen + nbytes != info.file_size:
                        raise NpzError(f"{name}: its header says shape {shape} of {dtype} ({nbytes:,} bytes), "
                                       f"but the member holds {info.file_size - hlen:,} bytes of data")
                    stored = info.compress_type == zipfile.ZIP_STORED
                    if name in lazy and stored and not fortran and len(shape) >= 1:
                        if shared is None:
                            shared = _File(path)
                        out[name] = StoredRows(shared, _data_offset(fh, info) + hlen, shape, dtype)
                        continue
                    if not stored:
                        inflated += nbytes
                        if inflated > MAX_INFLATED_BYTES:
                            raise NpzError(f"{name} is compressed: compressed members are inflated whole, all "
                                           f"together up to {_mb(MAX_INFLATED_BYTES)}; write the stream "
                                           "uncompressed (maglevctl compile does)")
                    out[name] = _read_whole(member, shape, dtype, fortran, nbytes, name)
            except (zipfile.BadZipFile, OSError, EOFError, NotImplementedError, RuntimeError, zlib.error) as exc:
                raise NpzError(f"{name} cannot be read: {exc}") from None  # damaged or unsupported data
        return out


def _data_offset(fh, info: zipfile.ZipInfo) -> int:
    """Where a stored member's bytes begin: after its local header (whose extra field may
    differ from the central directory's)."""
    fh.seek(info.header_offset)
    local = fh.read(30)
    if len(local) != 30 or local[:4] != b"PK\x03\x04":
        raise NpzError(f"{info.filename}: bad local zip header")
    name_len, extra_len = struct.unpack("<HH", local[26:30])
    return info.header_offset + 30 + name_len + extra_len


def _read_whole(member, shape, dtype, fortran, nbytes, name) -> np.ndarray:
    """The member's data into one array, read in bounded pieces (never more than nbytes)."""
    buf = bytearray(nbytes)
    view = memoryview(buf)
    got = 0
    while got < nbytes:
        k = member.readinto(view[got:got + (16 << 20)])
        if not k:
            raise NpzError(f"{name} ends early: {got:,} of {nbytes:,} bytes")
        got += k
    order = "F" if fortran else "C"
    return np.frombuffer(buf, dtype=dtype).reshape(shape, order=order)

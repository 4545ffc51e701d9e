"""Hostile inputs too big, too binary or too odd to keep in git, made at test time.

``make_all(folder)`` writes them all into ``folder`` (a few seconds: the 3 GB deflated
member is one 16 MB block of zeros compressed once and repeated, the 1000 s stream ~1 GB).
"""

from __future__ import annotations

import zipfile
import zlib
from pathlib import Path

import numpy as np

T = 2e-4
HOME = np.array([0.0, 0.0, 50e-6, 0.0, 0.0, 0.0])
ZEROS = bytes(16 << 20)


def stream_arrays(n: int) -> dict[str, np.ndarray]:
    """A valid stream of n samples holding the home pose, with every per-sample column that
    `maglevctl compile` writes (217 bytes a sample; without the statement table)."""
    still = np.broadcast_to(np.zeros(6), (n, 6))  # written block by block, never whole
    return {"t": np.arange(n) * T, "pos": np.broadcast_to(HOME, (n, 6)), "vel": still, "acc": still,
            "jerk": still, "line": np.ones(n, np.int32), "stmt": np.full(n, -1, np.int32),
            "iteration": np.full(n, -1, np.int32), "site": np.full(n, -1, np.int32)}


class _RepeatDeflate:
    """A compressor for zipfile that deflates 16 MB of zeros once and repeats the bytes."""

    def __init__(self):
        self._z = zlib.compressobj(9, zlib.DEFLATED, -15)
        self._block = self._z.compress(ZEROS) + self._z.flush(zlib.Z_FULL_FLUSH)

    def compress(self, data: bytes) -> bytes:
        assert data == ZEROS
        return self._block

    def flush(self) -> bytes:
        return self._z.flush()


def add_zero_bomb(zf: zipfile.ZipFile, name: str, gigabytes: float, npy_shape=None) -> None:
    """A deflated member of ``gigabytes`` GB of zeros (about 1 MB per GB in the file),
    behind a .npy header of float64 ``npy_shape`` when given."""
    info = zipfile.ZipInfo(name)
    info.compress_type = zipfile.ZIP_DEFLATED
    with zf.open(info, "w", force_zip64=True) as fh:
        fh._compressor = _RepeatDeflate()  # noqa: SLF001 - the fast way to a real bomb
        if npy_shape is not None:
            hdr = np.lib.format.header_data_from_array_1_0(np.zeros((0,)))
            hdr["shape"] = npy_shape
            head = _npy_header(hdr)
            fh._compressor = zlib.compressobj(9, zlib.DEFLATED, -15)  # noqa: SLF001 - header first
            fh.write(head + ZEROS[:(16 << 20) - len(head)])
            fh._compressor = _Tail(fh._compressor)  # noqa: SLF001
        for _ in range(int(gigabytes * 1024 / 16) - (npy_shape is not None)):
            fh.write(ZEROS)


class _Tail(_RepeatDeflate):
    def __init__(self, z):  # continue the stream the header started, then repeat
        self._z = z
        self._block = z.compress(ZEROS) + z.flush(zlib.Z_FULL_FLUSH)


def _npy_header(hdr: dict) -> bytes:
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, hdr)
    return buf.getvalue()


def make_streams(d: Path) -> None:
    np.savez(d / "small.npz", **stream_arrays(13_000))  # 2.9 MB
    with zipfile.ZipFile(d / "extra_bomb.npz", "w", allowZip64=True) as zf:
        for k, v in stream_arrays(13_000).items():
            with zf.open(f"{k}.npy", "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.ascontiguousarray(v))
        add_zero_bomb(zf, "junk.npy", 3)
    with zipfile.ZipFile(d / "pos_bomb.npz", "w", allowZip64=True) as zf:
        with zf.open("t.npy", "w") as fh:
            np.lib.format.write_array(fh, np.arange(200) * T)
        add_zero_bomb(zf, "pos.npy", 3, npy_shape=(3 * 2**30 // 48, 6))
    a = stream_arrays(200)
    with zipfile.ZipFile(d / "lying_header.npz", "w") as zf:
        zf.writestr("t.npy", _npy(a["t"]))
        hdr = np.lib.format.header_data_from_array_1_0(np.zeros((200, 6)))
        hdr["shape"] = (10**12, 6)
        zf.writestr("pos.npy", _npy_header(hdr) + np.tile(HOME, (200, 1)).tobytes())
    n = 200
    base = {"t": np.arange(n) * T, "pos": np.tile(HOME, (n, 1)), "stmt": np.zeros(n, np.int32),
            "line": np.ones(n, np.int32)}
    np.savez(d / "text_without_file.npz", **base, statement_text=np.array(["move x=1mm"]),
             statement_line=np.array([1], np.int32))
    np.savez(d / "string_line.npz", **base, statement_text=np.array(["move x=1mm"]),
             statement_file=np.array(["p.prog"]), statement_line=np.array(["one"]))
    np.savez(d / "escape_text.npz", **base, statement_text=np.array(["move x=1mm \x1b[2J"]),
             statement_file=np.array(["p\x1b[31m.prog"]), statement_line=np.array([1], np.int32))
    np.savez(d / "objects.npz", t=np.arange(3) * T, pos=np.array([object()] * 3))
    bad = base["pos"].copy()
    bad[17, 0] = np.nan
    np.savez(d / "nan.npz", t=base["t"], pos=bad)
    (d / "text.npz").write_text("t,pos\n1,2\n")
    with zipfile.ZipFile(d / "many_members.npz", "w") as zf:
        for i in range(5000):
            zf.writestr(f"m{i}.npy", b"")
    whole = (d / "small.npz").read_bytes()
    (d / "truncated.npz").write_bytes(whole[:len(whole) // 2] + whole[-22:])
    np.savez(d / "long_1000s.npz", **stream_arrays(5_000_001))  # 1000 s, ~1.1 GB as compile writes


def _npy(a: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.lib.format.write_array(buf, a)
    return buf.getvalue()


def make_programs(d: Path) -> None:
    (d / "qq_100k.prog").write_text("move x=1qq\n" * 100_000)
    (d / "over_cap.prog").write_text(("move " + "1 " * 4900 + "\n") * 204)  # 2,000,604 bytes
    rows = "".join(f"{i},0,{70 + i * 0.001:.3f},0\n" for i in range(20_000))
    (d / "far.csv").write_text("col,row,x_mm,y_mm\n" + rows)
    (d / "far.prog").write_text('sites "far.csv"\n')
    (d / "huge_list.toml").write_text("[mass]\ninertia_kgm2 = [" + ", ".join(["1.0"] * 100_000) + "]\n")
    (d / "x\n[limits.x]\nmax = 9\n#.toml").write_text("[springs]\nkz_Npm = 3000.0\n")
    (d / "a\x1b[2Jb.prog").write_text("move x=99mm\n")


def make_all(d: Path) -> None:
    make_streams(d)
    make_programs(d)

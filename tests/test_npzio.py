"""npzio.read_npz: only the members asked for, each within its cap, headers not trusted, and
the big columns read by rows (issue 14, streams)."""

from __future__ import annotations

import resource
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl import npzio
from maglevctl.cli import cli
from maglevctl.plan.load import MEMBER_CAPS, load_stream

sys.path.insert(0, str(Path(__file__).parent / "hostile"))
import make  # noqa: E402

CAPS = {"t": 1 << 20, "pos": 1 << 24}


@pytest.mark.slow
def test_only_the_named_members_are_read_and_a_3gb_extra_is_never_inflated(tmp_path):
    p = tmp_path / "s.npz"
    with zipfile.ZipFile(p, "w", allowZip64=True) as zf:
        for k, v in make.stream_arrays(1000).items():
            with zf.open(f"{k}.npy", "w") as fh:
                np.lib.format.write_array(fh, np.ascontiguousarray(v))
        make.add_zero_bomb(zf, "junk.npy", 3)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    got = npzio.read_npz(p, CAPS)
    assert sorted(got) == ["pos", "t"]
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 200_000  # kB: not 3 GB


@pytest.mark.slow
def test_a_member_past_its_cap_is_refused_from_the_directory(tmp_path):
    p = tmp_path / "s.npz"
    with zipfile.ZipFile(p, "w", allowZip64=True) as zf:
        make.add_zero_bomb(zf, "pos.npy", 1, npy_shape=(2**30 // 48, 6))
    with pytest.raises(npzio.NpzError, match=r"pos holds 1,073.7 MB \(1,073,741,824 bytes\); the cap for pos is"):
        npzio.read_npz(p, CAPS)


def test_a_header_that_claims_more_than_the_member_holds_is_refused(tmp_path):
    p = tmp_path / "s.npz"
    hdr = np.lib.format.header_data_from_array_1_0(np.zeros((10, 6)))
    hdr["shape"] = (10**9, 6)
    with zipfile.ZipFile(p, "w") as zf:
        zf.writestr("pos.npy", make._npy_header(hdr) + bytes(480))
    with pytest.raises(npzio.NpzError, match=r"header says shape \(1000000000, 6\)"):
        npzio.read_npz(p, CAPS)


def test_object_arrays_are_never_unpickled(tmp_path):
    p = tmp_path / "s.npz"
    np.savez(p, pos=np.array([object()] * 3))
    with pytest.raises(npzio.NpzError, match="holds object arrays"):
        npzio.read_npz(p, CAPS)


def test_an_archive_of_many_members_is_refused_before_zipfile_reads_it(tmp_path):
    p = tmp_path / "s.npz"
    with zipfile.ZipFile(p, "w") as zf:
        for i in range(npzio.MAX_MEMBERS + 1):
            zf.writestr(f"{i}.npy", b"")
    with pytest.raises(npzio.NpzError, match="lists 1,025 members"):
        npzio.read_npz(p, CAPS)


def test_stored_rows_read_what_np_load_reads(tmp_path):
    p = tmp_path / "s.npz"
    pos = np.random.default_rng(1).normal(size=(1000, 6))
    np.savez(p, t=np.arange(1000.0), pos=pos, f=np.asfortranarray(pos))
    got = npzio.read_npz(p, {"t": 1 << 20, "pos": 1 << 20, "f": 1 << 20}, lazy=("pos", "f"))
    rows = got["pos"]
    assert isinstance(rows, npzio.StoredRows) and rows.shape == (1000, 6) and len(rows) == 1000
    assert np.array_equal(rows[10:25], pos[10:25]) and np.array_equal(rows[-1], pos[-1])
    assert np.array_equal(rows[990:2000], pos[990:])  # slices clip as numpy's do
    assert rows.astype(np.float32, copy=False)[0:3].dtype == np.float32
    assert np.array_equal(np.asarray(rows), pos) and npzio.all_finite(rows)
    rows[0:2][0, 0] = 99.0  # a block is the caller's own array
    assert rows[0][0] == pos[0, 0]
    assert isinstance(got["f"], np.ndarray) and np.array_equal(got["f"], pos)  # Fortran order: read whole


def test_compressed_members_are_inflated_within_a_budget(tmp_path, monkeypatch):
    p = tmp_path / "s.npz"
    np.savez_compressed(p, t=np.arange(1000.0), pos=np.zeros((1000, 6)))
    got = npzio.read_npz(p, CAPS, lazy=("pos",))
    assert isinstance(got["pos"], np.ndarray) and got["pos"].shape == (1000, 6)
    monkeypatch.setattr(npzio, "MAX_INFLATED_BYTES", 50_000)
    with pytest.raises(npzio.NpzError, match="compressed members are inflated whole"):
        npzio.read_npz(p, CAPS, lazy=("pos",))


def test_a_loaded_stream_reads_its_big_columns_by_rows(tmp_path, stage):
    p = tmp_path / "s.npz"
    np.savez(p, **make.stream_arrays(5000))
    sp = load_stream(p, stage)
    assert isinstance(sp.pos, npzio.StoredRows) and isinstance(sp.jerk, npzio.StoredRows)
    c = sp.chunk(100, 200)
    assert c.pos.shape == (100, 6) and np.array_equal(c.pos[0], make.HOME)


def test_every_stream_member_has_a_cap():
    from maglevctl.plan import streamformat as fmt
    from maglevctl.plan.export import statement_table

    written = set(fmt.PER_SAMPLE) | set(statement_table(())) | set(fmt.EXPOSURE_TABLE)
    assert written == set(MEMBER_CAPS)  # what compile writes is what run reads


def test_compile_writes_the_members_and_dtypes_of_the_format(tmp_path, stage):
    """A compiled step-and-repeat stream holds exactly plan/streamformat.py's members, each
    with the dtype and shape the format names, and loads back."""
    import zipfile

    from maglevctl.pipeline import build
    from maglevctl.plan import streamformat as fmt
    from maglevctl.plan.export import write_stream

    prog = tmp_path / "w.prog"
    prog.write_text("wafer diameter=50mm field=10mm edge=3mm expose=10ms\n")
    b = build(str(prog), stage)
    out = tmp_path / "w.npz"
    write_stream(b.stream, out)
    with zipfile.ZipFile(out) as zf:
        names = {n.removesuffix(".npy") for n in zf.namelist()}
    assert names == set(MEMBER_CAPS)
    data = np.load(out, allow_pickle=False)
    n = len(b.stream)
    for k, (shape, dt) in fmt.PER_SAMPLE.items():
        assert data[k].dtype == dt and data[k].shape == (n, *shape), k
    for k, dt in fmt.STATEMENT_TABLE.items():
        assert data[k].dtype.kind == dt.kind and data[k].shape == (len(b.stream.statements),), k
    assert len(load_stream(out, stage)) == n


@pytest.mark.parametrize("extra, message", [
    (dict(statement_text=np.array(["move x=1mm"]), statement_line=np.array([1])), "come together"),
    (dict(statement_text=np.array(["a"]), statement_file=np.array(["p"]), statement_line=np.array(["1"])),
     "statement_line whole numbers"),
    (dict(statement_text=np.array(["a", "b"]), statement_file=np.array(["p"]), statement_line=np.array([1])),
     "must be 1-D arrays of one length"),
])
def test_a_tampered_statement_table_is_an_error(tmp_path, stage, extra, message):
    p = tmp_path / "s.npz"
    n = 10
    np.savez(p, t=np.arange(n) * stage.sample_period_s, pos=np.tile(make.HOME, (n, 1)), stmt=np.zeros(n, np.int32),
             **extra)
    r = CliRunner().invoke(cli, ["run", str(p)])
    assert r.exit_code == 1 and message in r.stderr and "Traceback" not in r.output, r.output


def test_a_directory_from_a_future_zip_version_is_an_npz_error(tmp_path):
    """zipfile raises NotImplementedError for it (the stream fuzzer found it)."""
    p = tmp_path / "s.npz"
    np.savez(p, t=np.arange(3.0))
    data = bytearray(p.read_bytes())
    cd = data.rfind(b"PK\x01\x02")
    data[cd + 6:cd + 8] = (99).to_bytes(2, "little")  # version needed to extract: 9.9
    p.write_bytes(bytes(data))
    with pytest.raises(npzio.NpzError, match="not an .npz archive of arrays: zip file version 9.9"):
        npzio.read_npz(p, CAPS)

"""Outputs go where the user said, atomically, and nothing is left behind (issue 14, outputs).

Symlinks are written through, FIFOs and devices in place, an output that is an input is
refused, a full disk is one line with exit 1, and SIGINT/SIGTERM/SIGHUP clean up and exit
130/143/129.
"""

from __future__ import annotations

import errno
import os
import signal
import stat
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl import io
from maglevctl.cli import cli

PROG = "move x=1mm\n"


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture
def prog(tmp_path):
    p = tmp_path / "p.prog"
    p.write_text(PROG)
    return p


def leftovers(folder: Path, keep=()) -> list[str]:
    return sorted(f.name for f in folder.iterdir() if f.name not in keep)


def test_symlink_is_kept_and_its_target_replaced(tmp_path, prog):
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "t.csv"
    target.write_text("old")
    target.chmod(0o640)
    link = tmp_path / "link.csv"
    link.symlink_to("real/t.csv")
    r = invoke("compile", prog, "-o", link)
    assert r.exit_code == 0, r.output
    assert link.is_symlink() and os.readlink(link) == "real/t.csv"
    assert target.read_text().startswith("t_s,x_m")
    assert stat.S_IMODE(target.stat().st_mode) == 0o640  # the replaced file keeps its mode
    assert leftovers(tmp_path / "real") == ["t.csv"]


def test_dangling_symlink_creates_its_target(tmp_path, prog):
    link = tmp_path / "link.npz"
    link.symlink_to("made.npz")
    assert invoke("compile", prog, "-o", link).exit_code == 0
    assert link.is_symlink() and np.load(tmp_path / "made.npz")["pos"].shape[1] == 6


def test_fifo_is_written_in_place(tmp_path, prog):
    fifo = tmp_path / "f.csv"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    r = invoke("compile", prog, "-o", fifo)
    reader.join(30)
    assert r.exit_code == 0, r.output
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)  # still a FIFO, not a regular file
    assert got and got[0].startswith(b"t_s,x_m")
    assert leftovers(tmp_path) == ["f.csv", "p.prog"]


def test_character_device_is_never_replaced(tmp_path, prog):
    dev = tmp_path / "null"  # a node of our own: the test must not depend on (or harm) /dev/null
    try:
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except OSError as exc:
        pytest.skip(f"cannot make a device node here: {exc.strerror}")
    link = tmp_path / "null.npz"
    link.symlink_to(dev)
    before = os.stat(dev)
    assert io.is_direct(link) and io.is_direct(dev) and io.is_direct("/dev/stdout") and io.is_direct("/dev/fd/1")
    r = invoke("compile", prog, "-o", link)  # through a symlink
    assert r.exit_code == 0, r.output
    r = invoke("grid", "--wafer", "50mm", "--field", "10mm", "-o", dev)  # the node itself
    assert r.exit_code == 0, r.output
    after = os.stat(dev)
    assert stat.S_ISCHR(after.st_mode) and (after.st_ino, after.st_rdev) == (before.st_ino, before.st_rdev)
    assert leftovers(tmp_path) == ["null", "null.npz", "p.prog"]


@pytest.mark.slow
def test_dev_stdout_redirected_to_a_file_keeps_the_file(tmp_path, prog):
    """A path through /dev/stdout is written in place even when stdout is a regular file
    (a rename would unlink the shell's file), and the report moves to stderr."""
    link = tmp_path / "out.npz"
    link.symlink_to("/dev/stdout")
    sink = tmp_path / "sink.npz"
    with open(sink, "wb") as fh:
        ino = os.fstat(fh.fileno()).st_ino
        r = subprocess.run([sys.executable, "-m", "maglevctl", "compile", str(prog), "-o", str(link)],
                           stdout=fh, stderr=subprocess.PIPE, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert sink.stat().st_ino == ino and "samples" in r.stderr
    assert np.load(sink)["pos"].shape == (591, 6)


@pytest.mark.parametrize("make", ["same", "symlink", "hardlink"])
def test_output_that_is_the_input_is_refused(tmp_path, make):
    src = tmp_path / "prog.csv"
    src.write_text(PROG)
    out = tmp_path / "out.csv"
    if make == "same":
        out = src
    elif make == "symlink":
        out.symlink_to(src)
    else:
        os.link(src, out)
    r = invoke("compile", src, "-o", out)
    assert r.exit_code == 2 and "is the input" in r.stderr, r.output
    assert src.read_text() == PROG


def test_run_save_onto_its_stream_and_compile_onto_a_site_file_are_refused(tmp_path, prog):
    stream = tmp_path / "in.npz"
    assert invoke("compile", prog, "-o", stream).exit_code == 0
    before = stream.read_bytes()
    r = invoke("run", stream, "--save", stream)
    assert r.exit_code == 2 and "is the input" in r.stderr
    assert stream.read_bytes() == before
    (tmp_path / "s.csv").write_text("x_mm,y_mm\n1,1\n")
    (tmp_path / "s.prog").write_text('sites "s.csv"\n')
    r = invoke("compile", tmp_path / "s.prog", "-o", tmp_path / "s.csv")
    assert r.exit_code == 2 and "is the input" in r.stderr
    assert (tmp_path / "s.csv").read_text() == "x_mm,y_mm\n1,1\n"


def test_two_outputs_that_are_one_file_are_refused(tmp_path, prog):
    (tmp_path / "b.npz").symlink_to("a.png")
    r = invoke("run", prog, "--plot", tmp_path / "a.png", "--save", tmp_path / "b.npz")
    assert r.exit_code == 2 and "is also the --save output" in r.stderr


@pytest.mark.slow
@pytest.mark.parametrize("suffix, magic", [(".svg", b"<?xml"), (".pdf", b"%PDF"), (".png", b"\x89PNG")])
def test_grid_plot_is_written_in_its_suffix_format(tmp_path, suffix, magic):
    out = tmp_path / f"w{suffix}"
    r = invoke("grid", "--wafer", "50mm", "--field", "10mm", "--plot", out, "-o", tmp_path / "g.csv")
    assert r.exit_code == 0, r.output
    assert out.read_bytes().startswith(magic)


def test_model_plot_into_a_folder_it_cannot_write_fails_before_computing():
    r = invoke("model", "--plot", "/proc/maglevctl-model.png")
    assert r.exit_code == 2 and "cannot write" in r.stderr
    assert r.stdout == ""  # nothing computed, nothing printed


def test_absurd_save_every_is_refused_and_every_is_a_plain_integer(tmp_path, prog):
    r = invoke("run", prog, "--save", tmp_path / "s.npz", "--save-every", "99999999999999999999999")
    assert r.exit_code == 2 and "--save-every" in r.stderr
    r = invoke("run", prog, "--save", tmp_path / "s.npz", "--save-every", "7")
    assert r.exit_code == 0, r.output
    with np.load(tmp_path / "s.npz", allow_pickle=False) as z:
        assert z["every"].dtype == np.int64 and int(z["every"]) == 7


# ---------------------------------------------------------------------------------------
# A full disk


def test_a_failed_write_removes_the_temporary_file(tmp_path, monkeypatch):
    """Fault injection, for machines where no tmpfs can be mounted: the rename fails."""
    def full(*a):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(io.os, "replace", full)
    with pytest.raises(io.OutputError) as ei:
        io.write_text_atomic(tmp_path / "x.txt", "data")
    assert str(ei.value) == f"cannot write '{tmp_path / 'x.txt'}': No space left on device"
    assert leftovers(tmp_path) == []


@pytest.fixture
def full_disk(tmp_path):
    """A 64 KiB tmpfs: real ENOSPC from the kernel. Needs root and mount(2)."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt)], capture_output=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs to fill ({r.stderr.decode().strip() or 'not root'}); "
                    "test_a_failed_write_removes_the_temporary_file covers the clean-up")
    yield mnt
    subprocess.run(["umount", str(mnt)], check=True)


@pytest.mark.slow  # one subprocess per case
@pytest.mark.parametrize("args", [
    ["compile", "{prog}", "-o", "{disk}/x.npz"],
    ["compile", "{prog}", "-o", "{disk}/x.csv"],
    ["run", "{prog}", "--save", "{disk}/s.npz"],
    ["run", "{prog}", "--plot", "{disk}/s.png"],
    ["grid", "--wafer", "100mm", "--field", "2mm", "-o", "{disk}/g.json", "--format", "json"],
])
def test_full_disk_is_one_line_exit_1_and_nothing_partial(tmp_path, full_disk, args):
    prog = tmp_path / "p.prog"
    prog.write_text("move x=10mm\ndwell 1s\n")
    # in a process of its own, as a user runs it (and its open files end with it)
    r = subprocess.run([sys.executable, "-m", "maglevctl", *[a.format(prog=prog, disk=full_disk) for a in args]],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("error: cannot write '") and last.endswith("': No space left on device"), r.stderr
    assert "Traceback" not in r.stderr
    assert leftovers(full_disk) == []


# ---------------------------------------------------------------------------------------
# Signals: the writer is slowed after its first block, the signal arrives mid-write


SLOW_WRITER = textwrap.dedent("""
    import sys, time
    import numpy as np
    import maglevctl.plan.export as export

    def stall(*a, **k):
        print("WRITING", flush=True)
        time.sleep(60)

    if sys.argv[1] == "npz":
        real = export._block_arrays
        export._block_arrays = lambda c: (stall(), real(c))[1]
    else:
        def partial(fh, *a, **k):
            fh.write("partial" if "b" not in fh.mode else b"partial")
            stall()
        np.savez = partial
        export.csv_rows = lambda block: (stall(), "partial")[1]  # the CSV's rows
    from maglevctl.cli import main
    sys.argv = ["maglevctl", *sys.argv[2:]]
    main()
""")


@pytest.mark.slow  # one subprocess per case
@pytest.mark.parametrize("kind, cmd, sig", [
    ("npz", ["compile", "{prog}", "-o", "{dir}/x.npz"], signal.SIGTERM),
    ("npz", ["compile", "{prog}", "-o", "{dir}/x.npz"], signal.SIGINT),
    ("npz", ["compile", "{prog}", "-o", "{dir}/x.npz"], signal.SIGHUP),
    ("other", ["compile", "{prog}", "-o", "{dir}/x.csv"], signal.SIGTERM),
    ("other", ["run", "{prog}", "--save", "{dir}/s.npz"], signal.SIGTERM),
])
def test_signals_clean_up_and_exit_128_plus_signal(tmp_path, prog, kind, cmd, sig):
    out = tmp_path / "out"
    out.mkdir()
    args = [a.format(prog=prog, dir=out) for a in cmd]
    p = subprocess.Popen([sys.executable, "-c", SLOW_WRITER, kind, *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "WRITING"
        assert leftovers(out)  # the scratch folder or the hidden temporary file exists
        p.send_signal(sig)
        rc = p.wait(60)
    finally:
        p.kill()
    assert rc == 128 + sig, p.stderr.read()
    assert "Traceback" not in p.stderr.read()
    assert leftovers(out) == []

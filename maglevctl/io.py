"""Files in and out: reads with a size cap, writes to exactly the place the user named.

Reading: :func:`read_capped` reads at most ``cap`` bytes whatever ``st_size`` says (it is 0
for /dev/zero, a FIFO or a /proc file) and raises :class:`InputTooLarge`, naming the cap,
past it. Program, site and stage files are all read through it.

Writing: :func:`atomic_path` yields the path to write and decides how it is written:

* a regular file, or a new one: a temporary file beside the file the path leads to (through
  symlinks, so a link stays a link and its target is replaced), renamed over it when the
  writer is done; an existing file keeps its permission bits;
* a FIFO, a character or block device, a socket, or a path that goes through a file
  descriptor link (``/dev/stdout``, ``/dev/fd/N``, ``/proc/self/fd/N``): the target itself,
  written in place. A device node is never replaced by a rename (the tool runs as root), and
  a shell's redirection of stdout to a file keeps its file.

On any error, KeyboardInterrupt or termination signal the temporary file is removed and the
target is left as it was; an OSError comes out as :class:`OutputError`, one line naming the
target (a full disk: ``cannot write 'x.npz': No space left on device``).
"""

from __future__ import annotations

import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

from maglevctl.text import escape


class InputTooLarge(ValueError):
    """An input file is longer than its cap; the message names the file and the cap."""


class OutputError(OSError):
    """Writing an output failed; ``str()`` is one line naming the target and the reason."""

    def __init__(self, target, exc: OSError):
        super().__init__(exc.errno, exc.strerror or str(exc))
        self.target = str(target)

    def __str__(self) -> str:
        return f"cannot write '{escape(self.target)}': {self.strerror}"


def read_capped(path: str | os.PathLike, cap: int, what: str, name: str | None = None) -> bytes:
    """The bytes of the file at ``path``; InputTooLarge when it holds more than ``cap`` bytes.

    Never reads more than ``cap + 1`` bytes, so a device or a FIFO that never ends costs at
    most the cap. ``what`` names the kind of file in the message ("program", "site file"),
    ``name`` the file (default ``path``).
    """
    with open(path, "rb") as fh:
        data = fh.read(cap + 1)
    if len(data) > cap:
        shown = escape(str(path) if name is None else name)
        raise InputTooLarge(f"{what} '{shown}' is larger than the {_size(cap)} cap for {what}s")
    return data


def _size(n: int) -> str:
    return f"{n / 1e6:g} MB ({n:,} bytes)" if n >= 1_000_000 else f"{n:,}-byte"


# ---------------------------------------------------------------------------------------
# Outputs


def _via_fd_link(path: Path) -> bool:
    """True when ``path`` or a link it leads through names an open file descriptor
    (/dev/stdout, /dev/fd/N, /proc/.../fd/N): such a path is written, never replaced."""
    p = os.path.abspath(path)
    for _ in range(40):  # the kernel's own limit on links followed
        if p.startswith(("/proc/", "/dev/fd/")) or p in ("/dev/stdin", "/dev/stdout", "/dev/stderr"):
            return True
        if not os.path.islink(p):
            return False
        p = os.path.abspath(os.path.join(os.path.dirname(p), os.readlink(p)))
    return False


def is_direct(target: str | os.PathLike) -> bool:
    """True when ``target`` is written in place (FIFO, device, fd link), not renamed over."""
    target = Path(target)
    if _via_fd_link(target):
        return True
    try:
        mode = os.stat(target).st_mode
    except OSError:  # missing (or a dangling link): a new regular file
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def is_stdout(target: str | os.PathLike) -> bool:
    """True when writing ``target`` writes this process's standard output (then the
    command's own messages must go to stderr, or they would land inside the output)."""
    try:
        a, b = os.stat(target), os.fstat(1)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def same_regular_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """True when ``a`` and ``b`` are one existing regular file (through symlinks and hard
    links: st_dev and st_ino agree). Devices are not compared: /dev/null may be both."""
    try:
        sa, sb = os.stat(a), os.stat(b)
    except OSError:
        return False
    return stat.S_ISREG(sa.st_mode) and (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


@contextmanager
def writing(target: str | os.PathLike):
    """Turn any OSError raised inside into OutputError naming ``target``."""
    try:
        yield
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(target, exc) from exc


@contextmanager
def atomic_path(target: str | os.PathLike, suffix: str | None = None):
    """Yield the path to write ``target`` through (see the module docstring).

    The temporary file's name ends in ``suffix`` (default: the suffix of ``target`` as the
    user gave it), so a writer that picks its format by the name picks the right one.
    """
    target = Path(target)
    tmp = None
    with writing(target):
        try:
            if is_direct(target):
                yield target
                return
            real = Path(os.path.realpath(target))  # through symlinks: the link itself stays
            fd, name = tempfile.mkstemp(prefix=f".{real.name}.", suffix=target.suffix if suffix is None else suffix,
                                        dir=real.parent)
            os.close(fd)
            tmp = Path(name)
            yield tmp
            os.chmod(tmp, _mode_for(real))
            os.replace(tmp, real)
            tmp = None
        finally:
            if tmp is not None:
                try:
                    os.unlink(tmp)
                except FileNotFoundError:
                    pass


def _mode_for(real: Path) -> int:
    """The permission bits of the file being replaced, else those open() would give (0666 - umask)."""
    try:
        return stat.S_IMODE(os.stat(real).st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def check_writable(target: str | os.PathLike) -> str | None:
    """None when ``target`` can be written, else why not (checked before long work)."""
    shown = escape(str(target))
    target = Path(target)
    if target.is_dir():
        return f"cannot write '{shown}': it is a folder"
    if is_direct(target):  # written in place: it must exist and let us write
        if not target.exists():
            return f"cannot write '{shown}': it does not exist"
        if not os.access(target, os.W_OK):
            return f"cannot write '{shown}': permission denied"
        return None
    parent = Path(os.path.realpath(target)).parent
    if not parent.is_dir():
        return f"cannot write '{shown}': folder '{escape(str(parent))}' does not exist"
    if not os.access(parent, os.W_OK):
        return f"cannot write '{shown}': folder '{escape(str(parent))}' is not writable"
    # os.access says yes to root and on read-only mounts (/sys): create a file to know
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{target.name}.", dir=parent)
    except OSError as exc:
        return f"cannot write '{shown}': {exc.strerror or exc}"
    os.close(fd)
    os.unlink(probe)
    return None


def write_text_atomic(target: str | os.PathLike, text: str) -> None:
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")

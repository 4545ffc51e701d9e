"""Files in and out: reads with a size cap (read_capped); atomic output (write to a temporary
file beside the target, then rename)."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from maglevctl.text import escape


class InputTooLarge(ValueError):
    """An input file is longer than its cap; the message names the file and the cap."""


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



@contextmanager
def atomic_path(target: str | os.PathLike, suffix: str | None = None):
    """Yield a temporary path in the target's folder; on success it replaces ``target``.

    On any exception the temporary file is removed and ``target`` is left untouched.
    """
    target = Path(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix or target.suffix, dir=target.parent or ".")
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp makes the file 0600; give it the mode an ordinary open() would (0666 - umask)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def check_writable(target: str | os.PathLike) -> str | None:
    """None when a file can be created at ``target``, else why not (checked before long work)."""
    parent = Path(target).parent or Path(".")
    if not parent.is_dir():
        return f"cannot write '{target}': folder '{parent}' does not exist"
    if not os.access(parent, os.W_OK):
        return f"cannot write '{target}': folder '{parent}' is not writable"
    if Path(target).is_dir():
        return f"cannot write '{target}': it is a folder"
    # os.access says yes to root and on read-only mounts (/proc, /sys): create a file to know
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{Path(target).name}.", dir=parent)
    except OSError as exc:
        return f"cannot write '{target}': {exc.strerror or exc}"
    os.close(fd)
    os.unlink(probe)
    return None


def write_text_atomic(target: str | os.PathLike, text: str) -> None:
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")

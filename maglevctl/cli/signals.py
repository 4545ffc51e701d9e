"""Signals a command ends on: SIGINT, SIGTERM and SIGHUP clean up, then exit 128 + signal.

Python's default SIGTERM and SIGHUP kill the process at once, leaving the temporary files of
an atomic write and the scratch folder of ``compile`` behind (1.7 GB of partial .npy files).
Here every one of them raises an exception in the main thread, so the ``finally`` blocks of
maglevctl.io and tempfile remove what the command had begun; the command then exits with
the status shells expect (130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP). A second signal
during the clean-up is ignored, so the clean-up finishes.
"""

from __future__ import annotations

import signal

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Terminated(BaseException):
    """A termination signal arrived (BaseException: ``except Exception`` must not stop it)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _handler(signum, frame):
    for s in HANDLED:
        signal.signal(s, signal.SIG_IGN)
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(signum)


def install() -> None:
    """Route the handled signals to clean-up exceptions (main thread, console entry only)."""
    for s in HANDLED:
        if signal.getsignal(s) is not signal.SIG_IGN:  # nohup's SIG_IGN stays
            signal.signal(s, _handler)


def exit_status(exc: BaseException) -> int:
    """128 + the signal's number, as a shell reports a command killed by it."""
    return 128 + (exc.signum if isinstance(exc, Terminated) else int(signal.SIGINT))

"""What every worker holds: the program compiled once and the compiled loop loaded once.

A :class:`Job` is everything a worker needs (picklable, small: paths, the nominal stage as a
dict, the run options); a :class:`Worker` builds from it once per process (serial: the
client's own build) and then runs any number of samples. The program must be readable at
the same path on every worker (a shared file system on a cluster); its SHA-256 is checked,
so a worker that reads another file refuses to run instead of giving other rows.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from maglevctl.sweep.sample import RunOptions, run_sample


class SweepError(RuntimeError):
    """A sweep cannot go on (a worker cannot build the program, a sample failed); the message says why."""


@dataclass(frozen=True)
class Sample:
    """Sample ``index``: its ``params`` {key: value} and the same as stage ``overrides``."""

    index: int
    params: dict
    overrides: dict


@dataclass(frozen=True)
class Job:
    source: str  # absolute path of the program (or a compiled .npz stream)
    source_sha256: str
    nominal: dict = field(hash=False)  # the nominal stage, stage.description.to_dict
    stage_source: str = "builtin:paper"
    options: RunOptions = RunOptions()
    plant: dict | None = field(default=None, hash=False)  # the base plant (--plant), else the nominal stage

    @property
    def base(self) -> dict:
        """The plant the samples' overrides go on top of."""
        return self.nominal if self.plant is None else self.plant

    @property
    def token(self) -> str:
        """A short digest of everything that decides the rows (names the dask plugin)."""
        text = json.dumps([self.source, self.source_sha256, self.nominal, self.plant, self.options.__dict__],
                          sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def is_stream(self) -> bool:
        return self.source.lower().endswith(".npz")


def file_sha256(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def compile_stream(job: Job):
    """The job's setpoint stream on its nominal stage (the plan does not depend on the plant's
    keys a sweep may vary: keys.py refuses limits, home and controllers).

    Raises SweepError when the file is missing or changed, or fails its check; the client
    builds first (cli/sweep_cmd.py), so a worker meets these only when it sees other files.
    """
    from maglevctl.api import load
    from maglevctl.diagnostics import DiagnosticError, render_all
    from maglevctl.stage.description import from_dict

    stage = from_dict(job.nominal, job.stage_source)
    where = f"{socket.gethostname()}:{os.getpid()}"
    try:
        digest = file_sha256(job.source)
    except OSError as exc:
        raise SweepError(f"worker {where} cannot read '{job.source}': {exc.strerror or exc} (the workers must see "
                         "the program at the same path as the client)") from None
    if digest != job.source_sha256:
        raise SweepError(f"worker {where} reads another '{job.source}' than the client (SHA-256 differs)")
    try:
        return load(job.source, stage).stream  # compiled and checked as run_program does
    except DiagnosticError as err:
        errors = [d for d in err.diagnostics if d.severity == "error"]
        raise SweepError(render_all(errors, getattr(err, "sources", None))) from None


class Worker:
    """One process's state: the compiled program and the loaded loop; runs samples.

    ``loads`` counts how often this worker built the program and loaded the loop: 1.
    """

    loads = 0

    def __init__(self, job: Job, stream=None):
        self.job = job
        self.stream = compile_stream(job) if stream is None else stream
        self.name = f"{socket.gethostname()}:{os.getpid()}"
        t0 = time.perf_counter()
        with _machine_lock():
            warm_up(self.stream, job)
        self.load_s = time.perf_counter() - t0
        Worker.loads += 1

    def run(self, sample: Sample) -> dict:
        """The row of ``sample``: index, parameters, figures, and ``wall_s``, ``worker``."""
        t0 = time.perf_counter()
        figs = run_sample(self.stream, self.job.nominal, sample.overrides, self.job.options,
                          where=f"sweep sample {sample.index}", base=self.job.plant)
        return {"sample": sample.index, **sample.params, **figs, "wall_s": time.perf_counter() - t0,
                "worker": self.name}


def warm_up(stream, job: Job) -> None:
    """Load every compiled function a sample uses (numba's cache, or a compile after an
    install): a short run on the nominal stage up to the stream's first site, or of one sample."""
    from dataclasses import replace

    from maglevctl.run.runner import execute
    from maglevctl.stage.description import from_dict

    first = min((e.sample for e in getattr(stream, "exposures", ()) or ()), default=None)
    n = 1 if first is None else min(len(stream), first + 1)
    part = stream.chunk(0, n)
    if first is None:
        part = replace(part, exposures=())
    o = job.options
    execute(from_dict(job.nominal, job.stage_source), part, ideal=o.ideal, feedforward=o.feedforward, settle_m=o.settle_m,
            commutation=o.commutation)


@contextmanager
def _machine_lock():
    """Workers on one machine load the compiled loop one after another: numba writes its
    cache when it compiles, and processes that compile the same cached functions at once
    can crash (numba issue #4807). With a warm cache each load takes about half a second."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    import tempfile

    path = Path(tempfile.gettempdir()) / f"maglevctl-numba-load-{os.getuid()}.lock"
    try:
        fh = open(path, "a")
    except OSError:  # an unwritable temp folder: load without the lock
        yield
        return
    with fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)

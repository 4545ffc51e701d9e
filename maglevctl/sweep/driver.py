"""A sweep from start to end: draw the samples, skip those already done, run the rest on an
executor, write each row as it comes, and put the rows in sample order.

Failures: a sample whose run *faults* (the plant left its envelope: over-current, travel,
vertical range) is a result: its row has ``faults`` > 0 and ``fault``, and is written like
any other. A sample that *fails* (an exception in the run: a bug, or a worker that died)
has no row: it is reported in ``failed`` and not written, so --resume runs it again.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from maglevctl.sweep import executors
from maglevctl.sweep.figures import SCALARS
from maglevctl.sweep.sample import RunOptions, plant_stage
from maglevctl.sweep.spec import SpecError, Vary, draw, grid_size
from maglevctl.sweep.stats import sensitivity, summary
from maglevctl.sweep.store import BOOKKEEPING, ParquetOut, read, schema
from maglevctl.sweep.worker import Job, Sample

FILE_VERSION = 1


@dataclass
class Sweep:
    """What decides the rows: the program (its digest), the nominal stage, the --vary, N and
    --seed, and the run options."""

    job: Job
    varies: list[Vary]
    n: int
    seed: int

    def sample(self, index: int) -> Sample:
        """Sample ``index``, its plant validated as a stage file is (SpecError if refused)."""
        from maglevctl.stage import StageError

        params, overrides = draw(self.varies, self.seed, index, self.job.nominal)
        try:
            plant_stage(self.job.nominal, overrides, f"sweep sample {index}")
        except StageError as exc:
            raise SpecError(f"{exc} (from {', '.join(v.text for v in self.varies)}, --seed {self.seed})") from None
        return Sample(index, params, overrides)

    def meta(self) -> dict:
        """The record a Parquet file keeps (store.py); --resume compares it."""
        import hashlib
        import json

        nominal = hashlib.sha256(json.dumps(self.job.nominal, sort_keys=True).encode()).hexdigest()
        return {"version": FILE_VERSION, "program_sha256": self.job.source_sha256, "stage_sha256": nominal,
                "vary": [v.text for v in self.varies], "seed": self.seed, **self.job.options.__dict__}

    @property
    def ordered(self) -> list[str]:
        """The varied keys a rank correlation can use (see stats.py)."""
        return [v.key.text for v in self.varies if v.key.ordered]

    @property
    def unordered(self) -> list[str]:
        return [v.key.text for v in self.varies if not v.key.ordered]

    @property
    def grid(self) -> int:
        return grid_size(self.varies)


@dataclass
class Outcome:
    """``rows``: samples 0..N-1 that have a row, in order (earlier ones included);
    ``resumed``: how many came from the file; ``failed``: (sample, message)."""

    rows: list[dict]
    resumed: int
    failed: list[tuple[int, str]] = field(default_factory=list)

    @property
    def faulted(self) -> int:
        return sum(1 for r in self.rows if r.get("faults"))

    def results(self) -> list[dict]:
        """The rows without wall-clock time and worker (identical whatever the executor)."""
        return [{k: v for k, v in r.items() if k not in BOOKKEEPING} for r in self.rows]

    def summary(self) -> dict:
        return summary(self.rows, SCALARS)

    def parameter_summary(self, sweep: Sweep) -> dict:
        return summary(self.rows, sweep.ordered)

    def sensitivity(self, sweep: Sweep) -> dict:
        return sensitivity(self.rows, sweep.ordered, sweep.unordered, SCALARS)


def run(sweep: Sweep, executor: str = "serial", *, workers: int | None = None, address: str | None = None,
        out=None, resume: bool = False, stream=None, on_row=None) -> Outcome:
    """Run ``sweep``; write rows to ``out`` (a .parquet path) as they finish.

    ``resume``: skip the samples ``out`` already holds (ResumeError if it holds another
    sweep). ``stream``: the client's compiled program, reused by the serial executor.
    ``on_row(row)`` is called for each new row. On KeyboardInterrupt the rows so far are
    written, then the interrupt goes on.
    """
    prior = read(out, sweep.meta()) if (out is not None and resume) else []
    done = {r["sample"]: r for r in prior}
    todo = [sweep.sample(i) for i in range(sweep.n) if i not in done]
    store = None
    if out is not None:
        store = ParquetOut(out, schema([(v.key.text, v.key.kind) for v in sweep.varies], sweep.meta()), prior)
    rows = {i: r for i, r in done.items() if i < sweep.n}
    failed: list[tuple[int, str]] = []
    if executor == "serial":
        gen = executors.serial(sweep.job, todo, stream)
    elif executor == "processes":
        gen = executors.processes(sweep.job, todo, workers)
    elif executor == "dask":
        gen = executors.dask(sweep.job, todo, workers, address)
    else:
        raise ValueError(f"unknown executor {executor!r} (one of {', '.join(executors.EXECUTORS)})")
    try:
        for index, got in gen if todo else ():
            if isinstance(got, BaseException):
                failed.append((index, f"{type(got).__name__}: {got}"))
                continue
            rows[index] = got
            if store is not None:
                store.add(got)
            if on_row is not None:
                on_row(got)
    finally:
        gen.close()  # an interruption: cancel what has not started, stop the workers
        if store is not None:
            store.close()
    return Outcome([rows[i] for i in sorted(rows)], resumed=sum(1 for i in done if i < sweep.n), failed=sorted(failed))

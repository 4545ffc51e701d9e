"""The sweep's Parquet file: written while the sweep runs, read back by ``--resume``.

A Parquet file is readable only once its footer is written, and pyarrow's ParquetWriter
writes the footer at ``close()``: a sweep killed while the writer is open leaves a file no
reader opens ("Parquet magic bytes not found in footer"). So every flush writes a complete
file, one row group per batch of finished samples, to a temporary file beside the target
and renames it over the target (maglevctl.io.atomic_path): whenever the sweep stops, even
by SIGKILL, the file holds every sample of the last flush. A flush follows every finished
sample unless the last one took more than FLUSH_SHARE of the time since: the cost of
rewriting stays a few per cent however long the sweep. The final write is sorted by sample.

Columns: ``sample``, the varied keys (as given to --vary), the figures (figures.py),
``wall_s`` and ``worker`` (the only columns that differ between executors). The file's
schema metadata ``maglevctl.sweep`` records what decides the rows (program digest, nominal
stage digest, --vary, --seed, run options); --resume refuses a file whose record differs.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from maglevctl.sweep.figures import INTEGERS, LISTS, SCALARS

META_KEY = b"maglevctl.sweep"
FLUSH_SHARE = 0.05
BOOKKEEPING = ("wall_s", "worker")
"""Row fields that are not results: they differ between executors and are left out of --json."""


class ResumeError(ValueError):
    """--resume met a file it cannot continue; the message names the file and the reason."""


def schema(params: list[tuple[str, str]], meta: dict):
    """The Arrow schema; ``params``: (key, kind) with kind "float", "int", "bool" or "str"."""
    import pyarrow as pa

    kinds = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "str": pa.string()}
    fields = [pa.field("sample", pa.int64(), nullable=False)]
    fields += [pa.field(k, kinds[kind]) for k, kind in params]
    fields += [pa.field(n, pa.int64() if n in INTEGERS else pa.float64()) for n in SCALARS]
    fields += [pa.field("fault", pa.string()), pa.field("ok", pa.bool_()),
               pa.field("site_status", pa.list_(pa.string()))]
    fields += [pa.field(n, pa.list_(pa.float64())) for n in LISTS]
    fields += [pa.field("wall_s", pa.float64()), pa.field("worker", pa.string())]
    return pa.schema(fields, metadata={META_KEY: json.dumps(meta, sort_keys=True).encode()})


def read(path: str | Path, meta: dict) -> list[dict]:
    """The rows of an earlier sweep at ``path`` with the same ``meta``; [] when there is no file.

    Raises ResumeError when the file is not one a sweep wrote, or another sweep's.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    p = Path(path)
    if not p.exists():
        return []
    try:
        table = pq.read_table(p)
    except (pa.ArrowException, OSError) as exc:
        raise ResumeError(f"cannot resume from '{path}': {exc}") from None
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise ResumeError(f"cannot resume from '{path}': it was not written by maglevctl sweep")
    theirs = json.loads(raw)
    diff = [k for k in sorted(set(theirs) | set(meta)) if theirs.get(k) != meta.get(k)]
    if diff:
        what = "; ".join(f"{k}: {json.dumps(theirs.get(k))} in the file, {json.dumps(meta.get(k))} now" for k in diff)
        raise ResumeError(f"cannot resume from '{path}': it holds another sweep ({what}); "
                          "leave out --resume to start over")
    return table.to_pylist()


class ParquetOut:
    """Writes rows to ``path`` as they come; ``prior``: rows already there (--resume)."""

    def __init__(self, path: str | Path, schema, prior: list[dict] = ()):
        self.path = Path(path)
        self.schema = schema
        self.batches: list = []  # pyarrow Tables, one row group each
        self.pending: list[dict] = []
        self.last_flush = time.perf_counter()
        self.flush_cost = 0.0
        if prior:
            self.batches.append(self._table(list(prior)))

    def _table(self, rows: list[dict]):
        import pyarrow as pa

        return pa.Table.from_pylist(rows, schema=self.schema)

    def add(self, row: dict) -> None:
        self.pending.append(row)
        if time.perf_counter() - self.last_flush >= self.flush_cost / FLUSH_SHARE:
            self.flush()

    def flush(self) -> None:
        """Write every row so far, each batch a row group, atomically."""
        if self.pending:
            self.batches.append(self._table(self.pending))
            self.pending = []
        self._write(self.batches)

    def close(self) -> None:
        """The final file: every row, sorted by sample."""
        import pyarrow as pa

        if self.pending:
            self.batches.append(self._table(self.pending))
            self.pending = []
        table = pa.concat_tables(self.batches) if self.batches else self._table([])
        self.batches = [table.sort_by("sample")]
        self._write(self.batches)

    def _write(self, batches) -> None:
        import pyarrow.parquet as pq

        from maglevctl.io import atomic_path

        t0 = time.perf_counter()
        with atomic_path(self.path) as tmp:
            with pq.ParquetWriter(tmp, self.schema) as writer:
                for b in batches:
                    writer.write_table(b)
        self.last_flush = time.perf_counter()
        self.flush_cost = self.last_flush - t0

"""`maglevctl sweep`: Monte-Carlo and grid sweeps over the plant's tolerances."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import click

from maglevctl import strictjson
from maglevctl.cli.common import (check_output_paths, echo_warnings, fail_with_diagnostics, load_plant_or_exit,
                                  load_stage_or_exit, loop_options, readable_file_or_exit, stage_option)

PLOT_FORMATS = (".png", ".svg", ".pdf")
EXECUTORS = ("serial", "processes", "dask")  # maglevctl.sweep.executors.EXECUTORS, without importing it for --help


@click.command("sweep")
@click.argument("source", type=click.Path(), metavar="PROGRAM|STREAM.npz")  # checked by readable_file_or_exit
@click.option("--vary", "vary", multiple=True, metavar="KEY=SPEC",
              help="A stage key of the plant and how it varies: 5.91kg±2%, ±0.1kg (normal, the tolerance its sd), "
                   "normal(MEAN,SD), uniform(LO,HI), [a,b,c] (a grid), LO..HI (integers). Repeat for more keys.")
@click.option("--samples", "n", type=click.IntRange(min=1), default=None,
              help="How many samples (default with lists only: one per grid point).")
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), default=0, show_default=True,
              help="Seed of the draws: the same seed gives the same samples, whatever the executor.")
@stage_option
@click.option("--ideal", is_flag=True, help="No sensor noise, no sensor or DAC quantisation.")
@loop_options
@click.option("--executor", type=click.Choice(EXECUTORS), default="serial", show_default=True,
              help="serial: this process; processes: one process per core; dask: a Dask cluster "
                   "(a LocalCluster on this machine without --scheduler).")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Worker processes for processes and a local dask cluster (default: one per core).")
@click.option("--scheduler", "address", default=None, metavar="ADDRESS",
              help="Dask scheduler to run on, e.g. tcp://10.0.0.5:8786 (default: $DASK_SCHEDULER_ADDRESS).")
@click.option("--out", "out_path", type=click.Path(dir_okay=False), default=None, metavar="FILE.parquet",
              help="Write one row per sample, as each finishes.")
@click.option("--resume", is_flag=True, help="Skip the samples --out already holds.")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None, metavar="FILE.png",
              help="Histograms, a tornado chart of the sensitivities, MA/MSD per site (.png, .svg or .pdf).")
def sweep(source, vary, n, seed, stage_path, ideal, feedforward, commutation, settle_m, plant_path, executor, workers,
          address, out_path, resume, as_json, plot_path):
    """Run PROGRAM for many plants drawn from their tolerances; report the distribution of
    every figure of `maglevctl run` and which tolerance moves it most.

    Each --vary names a stage-file key of the plant (mass, force law, coils, DAC, springs,
    sensors, noise; limits, home and controllers are refused) and how it varies. Sample i
    draws from --seed and i alone, so the same command gives the same samples and the
    same rows on any executor. The controller and the feedforward keep the nominal stage
    (--stage); the sampled values change the plant only, on top of --plant when given.

    A sample whose run faults is a result (its row says which fault) and makes the exit
    status 1, as does a sample that fails to run (it gets no row; --resume runs it again).
    Sites out of spec or timed out are figures, not failures.

    Exit status: 0 ok, 1 program error or a sample that faulted or failed, 2 usage error
    (a bad --vary, a sample the stage refuses, a file --resume cannot continue).

    \b
    Examples:
      maglevctl sweep programs/wafer.prog --vary mass.mass_kg=5.91kg±2% --vary noise.seed=0..1000 --samples 64
      maglevctl sweep programs/wafer.prog --vary 'springs.kz_Npm=[2000,2382,2800]' --feedforward --json
      maglevctl sweep programs/wafer.prog --vary mass.mass_kg=±2% --samples 256 --executor dask --out s.parquet
      maglevctl sweep programs/wafer.prog --vary mass.mass_kg=±2% --samples 512 --out s.parquet --resume
    """
    address = _check_options(source, vary, executor, workers, address, out_path, resume, plot_path)
    readable_file_or_exit(source, "stream" if source.lower().endswith(".npz") else "program")
    stage = load_stage_or_exit(stage_path)
    plant = load_plant_or_exit(plant_path, stage)

    from maglevctl.stage.description import to_dict
    from maglevctl.sweep.driver import Sweep
    from maglevctl.sweep.sample import RunOptions
    from maglevctl.sweep.spec import SpecError, grid_size, parse_all
    from maglevctl.sweep.worker import Job, file_sha256

    nominal = to_dict(stage)
    base = None if plant is None else to_dict(plant)
    try:
        varies = parse_all(list(vary), nominal if base is None else base)
    except SpecError as exc:
        raise click.BadParameter(str(exc), param_hint="--vary") from None
    if n is None:
        if any(not v.is_grid for v in varies):
            raise click.BadParameter("give --samples N: a random --vary has no natural number of samples",
                                     param_hint="--samples")
        n = grid_size(varies)
    stream = _build_or_exit(source, stage, as_json)
    job = Job(os.path.abspath(source), file_sha256(source), nominal, stage.source,
              RunOptions(feedforward=feedforward, ideal=ideal, settle_m=settle_m, commutation=commutation), base)
    sw = Sweep(job, varies, n, seed)
    doc = _run(sw, executor, workers, address, out_path, resume, stream, source, stage.source)
    if plot_path:
        from maglevctl.io import atomic_path
        from maglevctl.sweep.plot import plot_sweep

        with atomic_path(plot_path) as tmp:
            plot_sweep(doc, tmp, fmt=Path(plot_path).suffix.lower()[1:])
    if as_json:
        click.echo(strictjson.dumps(doc, indent=1))
    else:
        from maglevctl.sweep.text import report

        click.echo(report(doc), nl=False)
        click.echo(f"  {doc['ran']} sample{'s' if doc['ran'] != 1 else ''} run in {doc['wall_s']:.2f} s wall"
                   + (f", {doc['resumed']} resumed from {out_path}" if doc["resumed"] else "")
                   + (f"; rows in {out_path}" if out_path else ""))
    if not doc["ok"]:
        sys.exit(1)


def _check_options(source, vary, executor, workers, address, out_path, resume, plot_path):
    """Usage errors of the options alone, before any file is read; returns the scheduler's
    address (from DASK_SCHEDULER_ADDRESS when --executor dask names none)."""
    if not vary:
        raise click.UsageError("give at least one --vary KEY=SPEC, e.g. --vary mass.mass_kg=5.91kg±2%")
    check_output_paths(("--plot", plot_path, PLOT_FORMATS), ("--out", out_path, (".parquet",)))
    if resume and out_path is None:
        raise click.BadParameter("only applies with --out FILE.parquet", param_hint="--resume")
    if address is not None and executor != "dask":
        raise click.BadParameter("only applies with --executor dask", param_hint="--scheduler")
    if executor == "dask" and address is None:
        address = os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    if address is not None and workers is not None:
        raise click.BadParameter(f"the cluster at {address} has its own workers", param_hint="--workers")
    if executor == "serial" and workers is not None and workers != 1:
        raise click.BadParameter("the serial executor has one worker: use --executor processes or dask",
                                 param_hint="--workers")
    if source.lower().endswith(".csv"):
        raise click.BadParameter("streams run from .npz (maglevctl compile -o FILE.npz); .csv is for reading",
                                 param_hint="PROGRAM|STREAM.npz")
    return address


def _build_or_exit(source: str, stage, as_json: bool):
    """The program's stream, compiled and checked once here (the serial executor reuses it;
    the other workers compile their own); a program error exits 1 with its diagnostics."""
    from maglevctl.api import load
    from maglevctl.diagnostics import DiagnosticError

    try:
        prog = load(source, stage)
    except DiagnosticError as err:
        if as_json:  # machines get the diagnostics on stdout too, as run --json gives them
            from maglevctl.check.report import diagnostic_json

            click.echo(strictjson.dumps({"ok": False, "program": source, "ran": False,
                                          "diagnostics": [diagnostic_json(d) for d in err.diagnostics]}, indent=1))
        fail_with_diagnostics(err, getattr(err, "sources", None))
    echo_warnings(prog.warnings, prog.sources)
    return prog.stream


def _run(sw, executor, workers, address, out_path, resume, stream, source, stage_source) -> dict:
    """Run the sweep and gather the report; usage errors exit 2, failures 1, Ctrl-C 130."""
    import signal

    from maglevctl.sweep import driver
    from maglevctl.sweep.executors import default_workers
    from maglevctl.sweep.spec import SpecError
    from maglevctl.sweep.store import ResumeError
    from maglevctl.sweep.worker import SweepError

    progress = _progress(sw.n) if sys.stderr.isatty() else None
    done = [0]

    def on_row(row):
        done[0] += 1
        if progress:
            progress(done[0])

    def on_term(signum, frame):  # a kill (SIGTERM) stops like Ctrl-C: the rows so far are written
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, on_term) if _main_thread() else None
    t0 = time.perf_counter()
    try:
        outcome = driver.run(sw, executor, workers=workers, address=address, out=out_path, resume=resume,
                             stream=stream, on_row=on_row)
    except (SpecError, ResumeError) as exc:
        raise click.UsageError(str(exc)) from None
    except SweepError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(1)
    except KeyboardInterrupt:
        click.echo(f"\ninterrupted after {done[0]} new sample{'s' if done[0] != 1 else ''}"
                   + (f"; {out_path} holds them: add --resume to go on" if out_path else ""), err=True)
        sys.exit(130)
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
    wall = time.perf_counter() - t0
    if progress:
        progress(done[0], finished=True)
    o = sw.job.options
    nw = 1 if executor == "serial" else (None if address else (workers or default_workers()))
    rows = outcome.results()
    in_spec = sum(1 for r in rows if r["ok"])
    has_sites = any(r["sites"] for r in rows)
    verdict = (f"{len(rows)} of {sw.n} samples, {outcome.faulted} faulted, {len(outcome.failed)} failed"
               + (f"; every site exposed in spec in {in_spec} of {len(rows)}" if has_sites else ""))
    return {
        "ok": not outcome.failed and not outcome.faulted,
        "verdict": verdict,
        "program": source,
        "stage": stage_source,
        "loop": ("ideal (no noise, no quantisation), " if o.ideal else "")
                + ("acceleration feedforward" if o.feedforward else "feedback only (paper loop)"),
        "settle_window_m": o.settle_m,
        "seed": sw.seed,
        "samples": sw.n,
        "grid_points": sw.grid,
        "executor": executor,
        "workers": nw,
        "scheduler": address,
        "vary": [{"key": v.key.text, "spec": v.text.split("=", 1)[1], "distribution": v.describe(),
                  "ordered": v.key.ordered} for v in sw.varies],
        "resumed": outcome.resumed,
        "ran": len(rows) - outcome.resumed,
        "faulted": outcome.faulted,
        "failed": [{"sample": i, "error": msg} for i, msg in outcome.failed],
        "out": out_path,
        "rows": rows,
        "summary": outcome.summary(),
        "parameters": outcome.parameter_summary(sw),
        "sensitivity": outcome.sensitivity(sw),
        "wall_s": wall,
    }


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _progress(total: int):
    start = time.perf_counter()

    def show(done: int, finished: bool = False):
        el = time.perf_counter() - start
        bar = "#" * int(30 * done / max(total, 1))
        sys.stderr.write(f"\r  [{bar:<30}] {done}/{total} samples  {el:6.1f} s")
        if finished:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return show

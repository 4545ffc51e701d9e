"""maglevctl sweep (issue 16): the same rows on every executor, a sweep that is stopped and
resumed ends with the rows of one that was not, faults and failures, --json, --plot."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl.cli import cli

TINY = "grid cols=2 rows=1 pitch=1mm origin=(0mm,0mm) expose=10ms settle=50nm\n"
VARY = ["--vary", "mass.mass_kg=5.91kg±2%", "--vary", "noise.seed=0..1000"]


@pytest.fixture(scope="module")
def prog(tmp_path_factory):
    p = tmp_path_factory.mktemp("sweep") / "tiny.prog"
    p.write_text(TINY)
    return p


def sweep_json(*argv):
    r = CliRunner().invoke(cli, ["sweep", *map(str, argv), "--json"])
    assert r.exit_code in (0, 1), r.output
    return r.exit_code, json.loads(r.stdout, parse_constant=_no_constants)


def _no_constants(name):
    raise AssertionError(f"non-strict JSON: {name}")


@pytest.fixture(scope="module")
def serial(prog, tmp_path_factory):
    """The reference: 6 samples, serial, with its Parquet file."""
    out = tmp_path_factory.mktemp("serial") / "s.parquet"
    code, doc = sweep_json(prog, *VARY, "--samples", 6, "--feedforward", "--out", out)
    assert code == 0
    return doc, out


@pytest.mark.slow
def test_json_document(serial):
    doc, _ = serial
    for key in ("samples", "rows", "summary", "sensitivity", "resumed"):
        assert key in doc
    assert doc["samples"] == 6 and doc["resumed"] == 0 and len(doc["rows"]) == 6
    rows = doc["rows"]
    assert [r["sample"] for r in rows] == list(range(6))
    assert not any("wall_s" in r or "worker" in r for r in rows)  # rows compare equal across executors
    assert len({r["noise.seed"] for r in rows}) == 6 and len({r["mass.mass_kg"] for r in rows}) == 6
    v = np.array([r["settle_mean_s"] for r in rows])
    s = doc["summary"]["settle_mean_s"]
    assert s["mean"] == pytest.approx(v.mean(), rel=1e-12) and s["sd"] == pytest.approx(v.std(ddof=1), rel=1e-12)
    assert s["p99.7"] == pytest.approx(np.percentile(v, 99.7), rel=1e-12) and s["n"] == 6
    # a heavier platen takes more current to hold up: the coil power rises with the mass, monotonically
    f = doc["sensitivity"]["figures"]["power_mean_W"]
    assert f["rho"]["mass.mass_kg"] == pytest.approx(1.0) and f["top"] == "mass.mass_kg"
    # and by how much: coil power goes with the square of the current, so with the square of the
    # mass; one sd of the mass moves it by twice the mass's relative sd
    m = np.array([r["mass.mass_kg"] for r in rows])
    assert f["effect_rel"]["mass.mass_kg"] == pytest.approx(2 * m.std(ddof=1) / m.mean(), rel=0.1)
    assert doc["sensitivity"]["parameters"] == ["mass.mass_kg"] and doc["sensitivity"]["unordered"] == ["noise.seed"]
    assert doc["sensitivity"]["ranking"][0]["parameter"] == "mass.mass_kg"
    for r in rows:
        assert r["sites"] == 2 and len(r["site_ma_x_m"]) == 2 and r["faults"] == 0


@pytest.mark.slow
def test_parquet_holds_the_json_rows(serial):
    import pyarrow.parquet as pq

    doc, out = serial
    table = pq.read_table(out)
    assert table.num_rows == 6 and b"maglevctl.sweep" in table.schema.metadata
    rows = [{k: v for k, v in r.items() if k not in ("wall_s", "worker")} for r in table.to_pylist()]
    assert rows == doc["rows"]
    assert all(w > 0 for w in table.column("wall_s").to_pylist())


@pytest.mark.slow
def test_same_rows_on_serial_processes_and_a_local_dask_cluster(prog, serial):
    """The same seeds give identical rows on every executor; each dask worker loads once."""
    from distributed import Client, LocalCluster

    doc, _ = serial
    code, proc = sweep_json(prog, *VARY, "--samples", 6, "--feedforward", "--executor", "processes", "--workers", 2)
    assert code == 0 and proc["rows"] == doc["rows"] and proc["workers"] == 2
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        code, dk = sweep_json(prog, *VARY, "--samples", 6, "--feedforward", "--executor", "dask",
                              "--scheduler", cluster.scheduler_address)
        assert code == 0 and dk["rows"] == doc["rows"]
        from maglevctl.sweep.worker import Worker

        loads = client.run(lambda: Worker.loads)
        assert sorted(loads.values()) == [1, 1]  # each worker built and loaded once, for 6 samples
        plugins = client.run(lambda dask_worker: list(dask_worker.plugins))
        # the sweep takes its plugin away from a cluster it did not start
        assert not [name for names in plugins.values() for name in names if name.startswith("maglevctl-sweep")]


@pytest.mark.slow
def test_interrupted_after_k_samples_resumes_to_the_same_rows(prog, serial, tmp_path):
    from maglevctl.stage.description import load_stage, to_dict
    from maglevctl.sweep import driver
    from maglevctl.sweep.sample import RunOptions
    from maglevctl.sweep.spec import parse_all
    from maglevctl.sweep.worker import Job, file_sha256

    doc, _ = serial
    nominal = to_dict(load_stage())
    from maglevctl.units import LENGTH, parse_quantity

    settle = parse_quantity("50nm", LENGTH)  # as the CLI reads its default (not exactly 50e-9)
    job = Job(str(prog), file_sha256(prog), nominal, "builtin:paper", RunOptions(feedforward=True, settle_m=settle))
    sw = driver.Sweep(job, parse_all(VARY[1::2], nominal), 6, 0)
    out = tmp_path / "r.parquet"
    seen = []

    def stop_after_2(row):
        seen.append(row["sample"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        driver.run(sw, out=out, on_row=stop_after_2)
    import pyarrow.parquet as pq

    assert sorted(pq.read_table(out).column("sample").to_pylist()) == [0, 1]  # what was done is kept
    again = driver.run(sw, out=out, resume=True)
    assert again.resumed == 2
    assert again.results() == doc["rows"]
    assert pq.read_table(out).drop_columns(["wall_s", "worker"]).to_pylist() == doc["rows"]
    code, more = sweep_json(prog, *VARY, "--samples", 6, "--feedforward", "--out", out, "--resume")
    assert code == 0 and more["resumed"] == 6 and more["ran"] == 0 and more["rows"] == doc["rows"]


@pytest.mark.slow
def test_killed_sweep_resumes_to_the_same_rows(prog, serial, tmp_path):
    """SIGKILL halfway: the file holds the samples of its last flush and --resume finishes it."""
    import pyarrow.parquet as pq

    doc, _ = serial
    n = 24
    out = tmp_path / "k.parquet"
    argv = [sys.executable, "-m", "maglevctl", "sweep", str(prog), *VARY, "--samples", str(n), "--feedforward",
            "--out", str(out)]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    done = 0
    deadline = time.monotonic() + 300
    while proc.poll() is None and time.monotonic() < deadline:
        if out.exists():
            done = pq.read_table(out).num_rows  # always a complete file: it is renamed into place
            if done >= 3:
                break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert 3 <= done < n, f"not stopped halfway ({done} of {n} rows): {proc.stderr.read().decode()[-500:]}"
    code, resumed = sweep_json(prog, *VARY, "--samples", n, "--feedforward", "--out", out, "--resume")
    assert code == 0 and resumed["resumed"] >= 3 and resumed["ran"] == n - resumed["resumed"]
    assert resumed["rows"][:6] == doc["rows"]  # sample i does not depend on N
    _, whole = sweep_json(prog, *VARY, "--samples", n, "--feedforward")
    assert resumed["rows"] == whole["rows"]


def test_resume_refuses_another_sweeps_file_and_a_broken_one(prog, serial, tmp_path):
    _, out = serial
    r = CliRunner().invoke(cli, ["sweep", str(prog), "--vary", "mass.mass_kg=5.91kg±3%", "--vary", "noise.seed=0..1000",
                                 "--samples", "6", "--feedforward", "--out", str(out), "--resume"])
    assert r.exit_code == 2 and f"cannot resume from '{out}': it holds another sweep (vary:" in r.output
    cut = tmp_path / "cut.parquet"
    cut.write_bytes(out.read_bytes()[:-20])
    r = CliRunner().invoke(cli, ["sweep", str(prog), *VARY, "--samples", "6", "--feedforward", "--out", str(cut), "--resume"])
    assert r.exit_code == 2 and f"cannot resume from '{cut}'" in r.output and "Traceback" not in r.output


@pytest.mark.slow
def test_a_sample_that_faults_is_a_row_and_exit_1(prog, tmp_path):
    # 0.817 A holds the platen up (0.815 A at hover) but not through the moves
    code, doc = sweep_json(prog, "--vary", "coils.max_current_A=[0.817]", "--vary", "coils.trip_current_A=[0.817,2.52]",
                           "--feedforward")
    assert code == 1 and not doc["ok"] and doc["faulted"] == 2 and doc["samples"] == 2
    assert [(r["faults"] > 0, r["fault"], r["ok"]) for r in doc["rows"]] == [(True, "overcurrent", False)] * 2
    r = CliRunner().invoke(cli, ["sweep", str(prog), "--vary", "coils.max_current_A=[0.817]", "--vary",
                                 "coils.trip_current_A=[0.817]", "--feedforward"])
    assert r.exit_code == 1 and "FAULTS in 1 sample (overcurrent): samples 0" in r.output


@pytest.mark.slow
def test_a_sample_that_fails_has_no_row_and_runs_again_on_resume(prog, serial, tmp_path, monkeypatch):
    from maglevctl.sweep import worker

    doc, _ = serial
    real = worker.run_sample

    def broken(stream, nominal, overrides, options, where="", base=None):
        if where.endswith(" 3"):
            raise RuntimeError("boom")
        return real(stream, nominal, overrides, options, where, base)

    monkeypatch.setattr(worker, "run_sample", broken)
    out = tmp_path / "f.parquet"
    code, got = sweep_json(prog, *VARY, "--samples", 6, "--feedforward", "--out", out)
    assert code == 1 and got["failed"] == [{"sample": 3, "error": "RuntimeError: boom"}]
    assert [r["sample"] for r in got["rows"]] == [0, 1, 2, 4, 5]
    monkeypatch.setattr(worker, "run_sample", real)
    code, got = sweep_json(prog, *VARY, "--samples", 6, "--feedforward", "--out", out, "--resume")
    assert code == 0 and got["resumed"] == 5 and got["ran"] == 1 and got["rows"] == doc["rows"]


@pytest.mark.slow
def test_plot_and_text_report(prog, tmp_path):
    png = tmp_path / "s.png"
    r = CliRunner().invoke(cli, ["sweep", str(prog), *VARY, "--samples", "4", "--feedforward", "--plot", str(png)])
    assert r.exit_code == 0, r.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Distribution over the samples (4 asked, 4 with a row)" in r.output
    assert "settle_mean_s" in r.output and "Matters most: mass.mass_kg" in r.output
    assert "noise.seed: no order to rank" in r.output

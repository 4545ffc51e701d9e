"""``run --html``: one self-contained file, checked in a real browser (issue 12).

The browser test needs Debian's ``chromium``. .ci/run installs it and sets
MAGLEVCTL_REQUIRE_CHROMIUM=1, and so does CI's own CI=true: there a missing browser fails
the test instead of skipping it, so a green CI always means the page rendered. On a
developer's machine without chromium the test skips (``apt-get install chromium`` runs it).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl.cli import cli

SITES = "limits accel=0.4m/s^2 jerk=15m/s^3\ngrid cols=3 rows=2 pitch=2mm origin=(-2mm,-1mm) expose=20ms settle=1um\n"


def _browser() -> str:
    exe = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
    if exe:
        return exe
    if os.environ.get("CI") or os.environ.get("MAGLEVCTL_REQUIRE_CHROMIUM"):
        pytest.fail("chromium is not installed, and CI requires the browser test (.ci/run installs it)")
    pytest.skip("chromium is not installed (CI installs it and runs this test)")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("html")
    p = d / "sites.prog"
    p.write_text(SITES)
    r = CliRunner().invoke(cli, ["run", str(p), "--seed", "2", "--html", str(d / "report.html")])
    assert r.exit_code == 0, r.output
    return d / "report.html"


@pytest.mark.slow
def test_the_report_needs_no_network(report):
    text = report.read_text(encoding="utf-8")
    assert not re.search(r"<(script|link)[^>]+(src|href)=[\"']?(https?:)?//", text)  # nothing fetched
    assert "Bokeh" in text and 'id="render-status"' in text
    assert "6 of 6 sites exposed in spec" in text  # the verdict, and the sites table below it
    assert text.split("<table id=\"sites\">", 1)[1].count("<tr>") == 7  # a header and six sites


def _chromium(exe, tmp_path, *args) -> subprocess.CompletedProcess:
    return subprocess.run([exe, "--headless", "--disable-gpu", "--no-sandbox", "--no-first-run",
                           f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=15000", *args],
                          capture_output=True, text=True, timeout=180)


@pytest.mark.slow
def test_the_report_renders_in_headless_chromium(report, tmp_path):
    exe = _browser()
    dom = _chromium(exe, tmp_path, "--dump-dom", report.as_uri()).stdout
    status = re.search(r'id="render-status">([^<]*)<', dom)
    assert status and status.group(1).startswith("rendered 1 plot groups"), dom[-2000:]
    assert re.search(r'id="render-errors"></pre>', dom), "script errors: " + dom[dom.find("render-errors"):][:500]
    site = re.search(r'id="site-status">([^<]*)<', dom)  # the page's script selected the worst site
    assert site and re.match(r"site \d+ at \(", site.group(1)), site
    shot = tmp_path / "shot.png"
    _chromium(exe, tmp_path, "--window-size=1200,1400", f"--screenshot={shot}", report.as_uri())
    import matplotlib.image

    img = matplotlib.image.imread(shot)[..., :3]
    ink = np.any(img < 0.9, axis=2).mean()  # not white: text, axes, lines, the site map
    colours = len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    assert ink > 0.03 and colours > 50, (ink, colours)


@pytest.mark.slow
def test_a_run_that_faults_still_writes_its_report_and_exits_1(tmp_path):
    p = tmp_path / "edge.prog"
    p.write_text("move x=59.99mm\n")  # the loop overshoots a fast move's end: past +-60 mm is a travel fault
    r = CliRunner().invoke(cli, ["run", str(p), "--ideal", "--html", str(tmp_path / "f.html")])
    assert r.exit_code == 1, r.output
    first = (tmp_path / "f.html").read_text(encoding="utf-8").split('id="verdict"><b>', 1)[1].split("<", 1)[0]
    assert "fault" in first

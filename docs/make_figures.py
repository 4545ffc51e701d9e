"""Make the pictures in docs/img/ with the commands a user runs (docs/plots.md shows them).

    python docs/make_figures.py            # all of them, about a minute and a half
    python docs/make_figures.py circle     # the ones whose name contains "circle"

Each run picture is ``maglevctl run programs/NAME.prog --plot docs/img/run_NAME.png``, the
preview is ``maglevctl check programs/star.prog --plot docs/img/preview_star.png``, and the
HTML report's picture is headless Chromium's screenshot of ``run programs/wafer.prog --html``
(skipped without chromium). The seed is the stage's default, so the pictures are the same
every time.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
IMG = ROOT / "docs" / "img"
RUNS = ("step_x", "step_z", "step_50nm", "circle", "star", "sine", "helix", "backforth", "scan_x", "wafer")


def maglevctl(*args: str) -> None:
    r = subprocess.run([sys.executable, "-m", "maglevctl", *args], cwd=ROOT, capture_output=True, text=True)
    if r.returncode not in (0, 1):  # 1: the run reports a fault or a site out of spec, still drawn
        sys.exit(f"maglevctl {' '.join(args)} failed:\n{r.stderr}")
    print(f"maglevctl {' '.join(args)}")


def html_shot(program: str, out: Path) -> None:
    exe = shutil.which("chromium")
    if exe is None:
        print(f"no chromium: {out.name} not made")
        return
    with tempfile.TemporaryDirectory() as d:
        page = Path(d) / "report.html"
        maglevctl("run", program, "--html", str(page))
        subprocess.run([exe, "--headless", "--disable-gpu", "--no-sandbox", "--no-first-run", f"--user-data-dir={d}/p",
                        "--virtual-time-budget=15000", "--window-size=1300,1150", f"--screenshot={out}", page.as_uri()],
                       capture_output=True, timeout=180, check=True)
    print(f"chromium --screenshot={out.relative_to(ROOT)}")


def main(only: list[str]) -> None:
    IMG.mkdir(parents=True, exist_ok=True)
    jobs = [(f"run_{n}", lambda n=n: maglevctl("run", f"programs/{n}.prog", "--plot", f"docs/img/run_{n}.png"))
            for n in RUNS]
    jobs.append(("preview_star", lambda: maglevctl("check", "programs/star.prog", "--plot", "docs/img/preview_star.png")))
    jobs.append(("preview_wafer", lambda: maglevctl("check", "programs/wafer.prog", "--plot",
                                                    "docs/img/preview_wafer.png")))
    jobs.append(("html_wafer", lambda: html_shot("programs/wafer.prog", IMG / "html_wafer.png")))
    for name, job in jobs:
        if not only or any(o in name for o in only):
            job()


if __name__ == "__main__":
    main(sys.argv[1:])

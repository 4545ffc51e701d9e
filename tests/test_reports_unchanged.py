"""The reports of every shipped program, against saved ones: a restructuring must not move a
figure (issue 13). Regenerate deliberately with MAGLEVCTL_UPDATE_GOLDEN=1 when the behaviour
changes on purpose, and say so in the commit.

Each saved file holds, of one program (without the wall-clock keys): ``check --json`` and
``run --ideal --json``, whose every figure must agree (tests/golden_compare.py), and the noisy
``run --json`` (seed 0), whose keys, statuses and strings must; for a few programs the same
with --feedforward."""

import json
import os
from pathlib import Path

import pytest
from click.testing import CliRunner

from golden_compare import differences
from maglevctl.cli import cli

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).parent / "golden" / "reports"
PROGRAMS = sorted(p.name for p in (ROOT / "programs").glob("*.prog"))
VARIANTS = {"wafer.prog": (["--feedforward"],), "backforth.prog": (["--feedforward"],)}
NOISY = ("run", "run --feedforward")  # sections compared by their shape only
CLOCK = ("wall_s", "load_s")


def _json(args):
    r = CliRunner().invoke(cli, args)
    assert r.exit_code in (0, 1), r.output
    out = json.loads(r.stdout)
    for k in CLOCK:
        out.pop(k, None)
    return out


def reports(prog: str) -> dict:
    path = str(ROOT / "programs" / prog)
    out = {"check": _json(["check", path, "--json"]), "run": _json(["run", path, "--json", "--seed", "0"]),
           "run --ideal": _json(["run", path, "--json", "--ideal"])}
    for extra in VARIANTS.get(prog, ()):
        out["run " + " ".join(extra)] = _json(["run", path, "--json", "--seed", "0", *extra])
        out["run --ideal " + " ".join(extra)] = _json(["run", path, "--json", "--ideal", *extra])
    return out


@pytest.mark.slow
@pytest.mark.parametrize("prog", PROGRAMS)
def test_reports_are_the_saved_ones(prog):
    got = reports(prog)
    # programs are named by their path; the saved files must not depend on where the repo lies
    text = json.dumps(got, indent=1, sort_keys=True).replace(str(ROOT), "<repo>")
    saved = GOLDEN / (prog + ".json")
    if os.environ.get("MAGLEVCTL_UPDATE_GOLDEN"):
        saved.write_text(text + "\n", encoding="utf-8")
    assert saved.exists(), f"no saved report {saved.name}; run with MAGLEVCTL_UPDATE_GOLDEN=1"
    old = json.loads(saved.read_text(encoding="utf-8"))
    new = json.loads(text)
    assert sorted(new) == sorted(old)
    diffs = [f"{k}{d}" for k in sorted(new) for d in differences(new[k], old[k], numbers=k not in NOISY)]
    assert not diffs, "\n".join(diffs[:40])

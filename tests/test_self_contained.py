"""The repository stands alone: it cites only files it ships.

Every citation in the code, the stage file and the docs must name something in the
repository (a section of docs/*.md) or the paper by its authors and title, never a file of
the workspace the project was written in. The ``--help`` examples run on shipped files.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
from click.testing import CliRunner

from maglevctl.cli import COMMANDS, cli

ROOT = Path(__file__).resolve().parent.parent
# Spelled in pieces so that this file does not match itself.
FORBIDDEN = ("MODEL" + ".md", "../" + "shared", "shared" + "/seeds", "shared" + "/MODEL", "000_" + "a30f34a349e0b530")


def _tracked() -> list[Path]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [ROOT / p for p in out.decode().split("\0") if p]


def test_no_tracked_file_cites_files_outside_the_repository():
    bad = []
    for path in _tracked():
        if not path.is_file():
            continue
        text = path.read_bytes().decode("utf-8", "replace")
        for word in FORBIDDEN:
            for m in re.finditer(re.escape(word), text):
                line = text.count("\n", 0, m.start()) + 1
                bad.append(f"{path.relative_to(ROOT)}:{line}: {word}")
    assert not bad, "cites files that are not in the repository:\n" + "\n".join(bad)


def _help(args: list[str]) -> str:
    res = CliRunner().invoke(cli, args + ["--help"])
    assert res.exit_code == 0, res.output
    return res.output


# Inputs a --help example reads: a program after the command, or a stage / plant file.
_INPUT = re.compile(r"maglevctl (?:check|compile|run|sweep) (\S+\.prog)\b|--(?:stage|plant) (\S+)")


@pytest.mark.parametrize("command", [None, *sorted(COMMANDS)])
def test_help_examples_read_shipped_files(command):
    examples = [ln for ln in _help([] if command is None else [command]).splitlines()
                if ln.lstrip().startswith("maglevctl ")]
    assert examples, "every command's --help shows examples"
    names = [a or b for ln in examples for a, b in _INPUT.findall(ln)]
    missing = [n for n in names if not (ROOT / n).is_file()]
    assert not missing, f"maglevctl {command or ''} --help cites files not shipped: {missing}"


def test_the_help_check_sees_the_examples():
    """The regular expression above finds the examples it is meant to check."""
    assert "examples/heavy.toml" in [b for _, b in _INPUT.findall(_help(["model"]))]
    assert "programs/wafer.prog" in [a for a, _ in _INPUT.findall(_help(["check"]))]

"""Every JSON document a command prints is RFC 8259 JSON: no NaN, no Infinity (issue 14)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from maglevctl import strictjson
from maglevctl.cli import cli

ROOT = Path(__file__).resolve().parent.parent
HOSTILE = ROOT / "tests" / "hostile"


def test_dumps_turns_non_finite_into_null_and_numpy_into_python():
    doc = {"a": math.nan, "b": [math.inf, -math.inf, 1.5], "c": np.float64("nan"), "d": np.array([1.0, np.inf]),
           "e": (np.int32(3), np.bool_(True)), "f": None, "g": "NaN"}
    text = strictjson.dumps(doc)
    assert strictjson.loads(text) == {"a": None, "b": [None, None, 1.5], "c": None, "d": [1.0, None],
                                      "e": [3, True], "f": None, "g": "NaN"}


@pytest.mark.parametrize("text", ["NaN", "[Infinity]", '{"a": -Infinity}'])
def test_loads_refuses_what_json_loads_accepts(text):
    with pytest.raises(ValueError, match="is not JSON"):
        strictjson.loads(text)


def test_restrict_makes_a_lenient_document_strict():
    assert strictjson.restrict('{"x": Infinity, "y": [NaN, 2]}') == '{"x": null, "y": [null, 2]}'


@pytest.mark.slow
@pytest.mark.parametrize("args", [
    ["check", "programs/wafer.prog", "--json"],
    ["check", "tests/hostile/programs/sine_tiny_cycles.prog", "--json"],  # NaN accelerations in the report
    ["check", "tests/hostile/programs/escapes.prog", "--json"],  # refused: diagnostics only
    ["run", "programs/step_x.prog", "--json"],
    ["run", "tests/hostile/programs/escapes.prog", "--json"],  # refused
    ["model", "--json", "--linear-only"],
    ["grid", "--wafer", "100mm", "--field", "10mm", "--format", "json"],
    ["grid", "--wafer", "100mm", "--field", "10mm", "--format", "json", "--wafer-offset", "40mm,-30mm"],  # sites off the travel
    ["grid", "--wafer", "100mm", "--field", "10mm", "--format", "json", "--wafer-offset", "1000mm,-1000mm"],  # at the
    # edge of its sane range (1e308m, which wrote Infinity, is a usage error: tests/test_hostile_numbers.py)
])
def test_every_command_s_json_parses_strictly(args, monkeypatch):
    monkeypatch.chdir(ROOT)
    r = CliRunner().invoke(cli, args)
    assert r.exit_code in (0, 1), r.output
    assert not re.search(r"\b(NaN|-?Infinity)\b", r.stdout)
    assert isinstance(strictjson.loads(r.stdout), dict)

"""Stage files are checked at load (issue 14): every numeric key against a documented sane
range, and the loop model must be buildable; what loads can be simulated and analysed."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from maglevctl.physics.loopcheck import load_checked_stage as load_stage  # as the CLI loads stage files
from maglevctl.stage import StageError, to_toml
from maglevctl.stage.bounds import BOUNDS, bound_for, leaves
from maglevctl.stage.description import builtin_dict

ROOT = Path(__file__).resolve().parent.parent


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def toml_value(v) -> str:
    """A Python value as a TOML value (floats keep every digit, non-finite ones their TOML names)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    return str(v)


def test_every_numeric_key_has_a_bound_that_holds_the_paper_value():
    for key, value in leaves(builtin_dict()):
        values = value if isinstance(value, list) else [value]
        if all(isinstance(v, str) or isinstance(v, bool) for v in values):
            continue
        rng = bound_for(key)
        assert rng is not None, f"{key} has no range in stage/bounds.py"
        assert all(rng.lo <= v <= rng.hi for v in values), (key, value, rng)


def test_the_bounds_table_of_the_docs_is_the_code_s():
    doc = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    rows = dict(re.findall(r"^\| `([^`]+)` \| (\[.*?\][^|]*?) \|$", doc, flags=re.M))
    assert rows == {k: r.show() for k, r in BOUNDS.items()}


def test_a_stage_file_is_read_with_a_cap(tmp_path):
    with pytest.raises(StageError, match=r"larger than the 1 MB \(1,000,000 bytes\) cap"):
        load_stage("/dev/zero")


def test_a_file_name_with_a_newline_cannot_inject_toml(tmp_path):
    p = write(tmp_path, "[springs]\nkz_Npm = 3000.0\n", "evil\n[mass]\nmass_kg = 99\n#.toml")
    text = to_toml(load_stage(p))
    import tomllib

    assert tomllib.loads(text)["mass"]["mass_kg"] == 5.91
    assert all(not line.startswith("[mass]\nmass") for line in text.splitlines())
    assert "evil\\x0a[mass]" in text


def corners():
    """(key, value) of every bounded key at the two ends of its range (a list key: all its
    elements at once). tests/test_stage_fuzz.py draws from all of them."""
    for key, value in leaves(builtin_dict()):
        rng = bound_for(key)
        if rng is None or key.startswith("home."):
            continue
        for end in (rng.lo, rng.hi):
            yield key, ([end] * len(value) if isinstance(value, list) else end)


def corner_text(key, value) -> str:
    table, _, leaf = key.rpartition(".")
    shown = f"[{', '.join(toml_value(v) for v in value)}]" if isinstance(value, list) else toml_value(value)
    return f"[{table}]\n{leaf} = {shown}\n"


def loads_and_runs_or_is_refused(path, axes=("z",)) -> None:
    """The stage at ``path`` is refused with a StageError naming it, or it loads, prints, its
    loops (``axes``) are analysed as `maglevctl model` does, and 200 periods of hover simulate finitely."""
    from maglevctl.physics import loops
    from maglevctl.sim import Simulator

    try:
        stage = load_stage(path)
    except StageError as exc:
        assert str(path) in str(exc)
        return
    assert to_toml(stage)  # a stage that loads prints (maglevctl stage)
    for a in axes:
        assert math.isfinite(loops.continuous_figures(stage, a).crossover_rad_s)
        assert math.isfinite(loops.discrete_figures(stage, a).phase_margin_deg)
    sim = Simulator(stage)
    n = 200
    home = np.tile(np.array(stage.home.pose), (n, 1))
    res = sim.run(home)
    assert res.faults or (np.all(np.isfinite(res.true)) and np.all(np.isfinite(res.power)))


# the keys whose ends are likeliest to break the arithmetic; all of them in the fuzzer
RISKY = ("mass.", "force_law.", "coils.", "noise.", "controllers.z.", "controllers.sample_period_s",
         "controllers.computation_delay_samples", "springs.kz_Npm", "sensors.vertical_resolution_m")


@pytest.mark.slow
@pytest.mark.parametrize("key, value", [c for c in corners() if c[0].startswith(RISKY)], ids=str)
def test_a_stage_at_a_corner_loads_and_runs_or_is_refused(tmp_path, key, value):
    """No value inside the bounds breaks the simulator or the loop analysis."""
    loads_and_runs_or_is_refused(write(tmp_path, corner_text(key, value)))

"""The hostile corpus: every case is one command line, run by tests/test_hostile.py in a
process of its own under its time and 1 GB memory guards, with the exit code it must end
with and a piece of the message it must print.

Placeholders in ``args``: ``{h}`` this folder, ``{gen}`` the files make.py makes,
``{tmp}`` a folder of the case's own, ``{programs}`` the repository's programs/ (in
``message`` too). ``setup(tmp, gen)`` makes what the case needs in its folder (links, copies). ``absent``: strings
that must appear in neither stdout nor stderr. ``lowering``: a case of issue 14's other
part (language lowering, planner, grid layout).
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

STEP = "{programs}/step_x.prog"


@dataclass(frozen=True)
class Case:
    id: str
    args: tuple[str, ...]
    code: int
    message: str
    absent: tuple[str, ...] = ()
    setup: Callable[[Path, Path], None] | None = None
    lowering: bool = False


PROGRAMS = Path(__file__).resolve().parent.parent.parent / "programs"


def _symlink(name: str, target: str):
    def setup(tmp: Path, gen: Path) -> None:
        os.symlink(target, tmp / name)
    return setup


def _program_named_csv(tmp: Path, gen: Path) -> None:
    shutil.copy(PROGRAMS / "step_x.prog", tmp / "prog.csv")


def _program_and_link(tmp: Path, gen: Path) -> None:
    _program_named_csv(tmp, gen)
    os.symlink(tmp / "prog.csv", tmp / "link.csv")


def _stream_copy(tmp: Path, gen: Path) -> None:
    shutil.copy(gen / "small.npz", tmp / "s.npz")


def stage(name: str, key: str, code: int = 2, cmd: tuple[str, ...] = ("check", STEP)) -> Case:
    return Case(f"stage-{name}", (*cmd, "--stage", f"{{h}}/stages/{name}.toml"), code, key)


CASES: list[Case] = [
    # --- programs: reading with caps, line ends, echoes
    Case("check-dev-zero", ("check", "/dev/zero"), 1,
         "error[E-too-large]: program '/dev/zero' is larger than the 2 MB (2,000,000 bytes) cap for programs"),
    Case("sites-dev-zero", ("check", "{h}/programs/sites_dev_zero.prog"), 1,
         "site file '/dev/zero' is larger than the 20 MB (20,000,000 bytes) cap for site files"),
    Case("sites-not-a-site-list", ("check", "{h}/programs/sites_secret.prog"), 1,
         "missing columns 'x_mm', 'y_mm' in the header", absent=("S3CRET", "root:")),
    Case("vertical-tab-ends-no-comment", ("check", "{h}/programs/vt_comment.prog"), 0, "ok"),
    Case("separators-keep-line-numbers", ("check", "{h}/programs/separators.prog"), 1,
         "separators.prog:2:6: error[E-range]: x = 99 mm is outside the travel"),
    Case("control-characters-escaped", ("check", "{h}/programs/escapes.prog"), 1,
         "\\x1b[2J\\x1b[31mred\\x07", absent=("\x1b", "\x07")),
    Case("file-name-escaped", ("check", "{gen}/a\x1b[2Jb.prog"), 1, "a\\x1b[2Jb.prog:1:6: error[E-range]",
         absent=("\x1b",)),
    Case("missing-program-name-escaped", ("check", "{tmp}/no\nsuch.prog"), 2,
         "cannot read program '", absent=("no\nsuch",)),
    Case("not-utf8", ("check", "{h}/programs/not_utf8.prog"), 1, "not_utf8.prog:2:8: error[E-file]"),
    Case("100k-bad-lines", ("check", "{gen}/qq_100k.prog"), 1, "100000 errors"),
    Case("program-over-cap", ("check", "{gen}/over_cap.prog"), 1, "is larger than the 2 MB (2,000,000 bytes) cap"),
    Case("4900-words", ("check", "{h}/programs/many_words.prog"), 1, "statement of 4901 words; the limit is 64"),
    Case("long-line", ("check", "{h}/programs/long_line.prog"), 1, "characters long; the limit is 10000"),
    Case("nested-tuples", ("check", "{h}/programs/nested_tuples.prog"), 1, "tuples nest deeper than 8 levels"),
    Case("20k-sites-outside", ("check", "{gen}/far.prog"), 1, "outside the travel [-60 mm, 60 mm]"),
    Case("program-is-a-folder", ("check", "{h}"), 2, "cannot read program"),
    # --- stage files: bounds, parser limits, loops, echoes
    stage("int_5000_digits", "not a usable TOML file: an integer has more than 4300 digits"),
    stage("nested_array", "not a usable TOML file: values nested too deep"),
    stage("pitch_1e-300", "key 'force_law.pitch_m' = 1e-300 lies outside the sane range [0.001, 1] m"),
    stage("mass_1e-300", "key 'mass.mass_kg' = 1e-300 lies outside the sane range [0.01, 1000] kg"),
    stage("gain_1e300", "key 'controllers.z.gain' = 1e+300 lies outside the sane range", cmd=("run", STEP)),
    stage("gain_1e-300", "key 'controllers.theta.gain' = 1e-300 lies outside", cmd=("run", STEP)),
    stage("peak_1e300", "key 'noise.peak_hz' = 1e+300 lies outside", cmd=("run", STEP)),
    stage("quality_1e300", "key 'noise.quality' = 1e+300 lies outside", cmd=("run", STEP)),
    stage("seed_-1", "key 'noise.seed' = -1 lies outside the sane range [0, 9223372036854775807]", cmd=("run", STEP)),
    stage("lateral_rms_1e300", "key 'noise.lateral_rms_m' = 1e+300 lies outside", cmd=("run", STEP, "--json")),
    stage("limits_1e300", "lies outside the sane range", cmd=("run", "{programs}/circle.prog")),
    stage("no_crossover", "gives the psi loop no gain crossover below Nyquist", cmd=("model", "--linear-only")),
    stage("name_escape", "key 'name' must be at most 200 characters without control characters", cmd=("stage",)),
    Case("stage-dev-zero", ("stage", "--stage", "/dev/zero"), 2, "larger than the 1 MB (1,000,000 bytes) cap"),
    Case("stage-huge-list", ("stage", "--stage", "{gen}/huge_list.toml"), 2,
         "key 'mass.inertia_kgm2' must be a list of 3 numbers, got [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, ...]"),
    Case("stage-name-with-newline", ("stage", "--stage", "{gen}/x\n[limits.x]\nmax = 9\n#.toml"), 0,
         "# effective stage, from ", absent=("\n[limits.x]\nmax = 9",)),
    # --- streams: only the needed members, each with a cap; memory of a long stream
    Case("stream-3gb-extra-member", ("run", "{gen}/extra_bomb.npz"), 0, "simulated 2.600 s"),
    Case("stream-3gb-pos", ("run", "{gen}/pos_bomb.npz"), 1, "pos holds 3,221.2 MB (3,221,225,472 bytes); the cap"),
    Case("stream-lying-header", ("run", "{gen}/lying_header.npz"), 1,
         "its header says shape (1000000000000, 6) of float64"),
    Case("stream-text-without-file", ("run", "{gen}/text_without_file.npz"), 1, "come together"),
    Case("stream-string-line", ("run", "{gen}/string_line.npz"), 1, "statement_line whole numbers"),
    Case("stream-escaped-text", ("run", "{gen}/escape_text.npz"), 0, "move x=1mm \\x1b[2J", absent=("\x1b",)),
    Case("stream-objects", ("run", "{gen}/objects.npz"), 1, "holds object arrays", absent=("pickle",)),
    Case("stream-nan", ("run", "{gen}/nan.npz", "--json"), 1, "pos holds NaN or infinite values"),
    Case("stream-text", ("run", "{gen}/text.npz"), 1, "not an .npz archive of arrays"),
    Case("stream-5000-members", ("run", "{gen}/many_members.npz"), 1, "lists 5,000 members"),
    Case("stream-truncated", ("run", "{gen}/truncated.npz"), 1, "not an .npz archive of arrays"),
    Case("stream-1000s-in-bounded-memory", ("run", "{gen}/long_1000s.npz"), 0, "simulated 1000.000 s"),
    # --- outputs
    Case("output-is-the-program", ("compile", "{tmp}/prog.csv", "-o", "{tmp}/prog.csv"), 2, "is the input",
         setup=_program_named_csv),
    Case("output-is-the-program-by-link", ("compile", "{tmp}/prog.csv", "-o", "{tmp}/link.csv"), 2, "is the input",
         setup=_program_and_link),
    Case("output-is-the-stream", ("run", "{tmp}/s.npz", "--save", "{tmp}/s.npz"), 2, "is the input",
         setup=_stream_copy),
    Case("output-through-symlink", ("compile", STEP, "-o", "{tmp}/link.npz"), 0, "{tmp}/link.npz: ",
         setup=_symlink("link.npz", "real.npz")),
    Case("output-to-dev-stdout", ("compile", STEP, "-o", "{tmp}/out.csv"), 0, "t_s,x_m,y_m",
         setup=_symlink("out.csv", "/dev/stdout")),
    Case("grid-plot-svg", ("grid", "--wafer", "50mm", "--field", "10mm", "--plot", "{tmp}/w.svg", "-o",
                           "{tmp}/g.csv"), 0, "and {tmp}/w.svg"),
    Case("save-every-absurd", ("run", STEP, "--save", "{tmp}/s.npz", "--save-every", "99999999999999999999999"), 2,
         "is not in the range 1<=x<=20000000"),
    Case("model-plot-unwritable", ("model", "--plot", "/proc/maglevctl-model.png"), 2, "cannot write"),
    Case("plot-suffix", ("run", STEP, "--plot", "{tmp}/x.jpg"), 2, "must end in .png or .svg or .pdf"),
    Case("grid-300mm-0.55mm-plot", ("grid", "--wafer", "300mm", "--field", "0.55mm", "--plot", "{tmp}/w.png"), 0,
         "unreachable"),  # 43 s before the grid part of issue 15
    # --- issue 14's other part: lowering, planner, grid layout
    Case("start-1e300rad", ("check", "{h}/programs/start_1e300.prog"), 1, "error[E-", lowering=True),
    Case("start-1e15rad", ("check", "{h}/programs/start_1e15.prog"), 1, "error[E-", lowering=True),
    Case("star-start-1e17rad", ("check", "{h}/programs/star_1e17.prog"), 1, "error[E-", lowering=True),
    Case("sine-10-cycles", ("check", "{h}/programs/sine_10.prog"), 0, "ok", lowering=True),
    Case("sine-40-cycles", ("check", "{h}/programs/sine_40.prog"), 0, "ok", lowering=True),
    Case("sine-1e-300-cycles", ("check", "{h}/programs/sine_tiny_cycles.prog", "--json"), 1, '"ok": false',
         lowering=True),
    Case("circle-slow-off-centre", ("check", "{h}/programs/circle_slow.prog"), 1, "above the soft limit 60 mm", lowering=True),  # the approach overshoots (issue 11)
    Case("repeat-200000", ("check", "{h}/programs/repeat_200000.prog"), 0, "ok", lowering=True),
    Case("490-nested-repeats", ("check", "{h}/programs/nested_repeats.prog"), 1, "error[E-nesting]", lowering=True),
    # a 1 nm circle and a 200 s move at 1e-10 m/s^2 plan (ruckig refused the long minimum
    # duration with a result its binding cannot name: tests/test_plan_ptp.py)
    Case("radius-1nm", ("check", "{h}/programs/radius_1nm.prog"), 0, "ok", lowering=True),
    Case("radius-1e-300m", ("check", "{h}/programs/radius_1e-300.prog"), 1, "error[E-", lowering=True),
    Case("accel-1e-10", ("check", "{h}/programs/accel_1e-10.prog"), 0, "ok", lowering=True),
    Case("grid-offset-1e12m", ("grid", "--wafer", "100mm", "--field", "10mm", "--offset", "1e12m,0mm"), 2,
         "--offset", lowering=True),
    Case("grid-offset-1e300m", ("grid", "--wafer", "100mm", "--field", "10mm", "--offset", "1e300m,0mm"), 2,
         "--offset", lowering=True),
    Case("grid-wafer-1e300m", ("grid", "--wafer", "1e300m", "--field", "1e299m"), 2, "--wafer", lowering=True),
    Case("grid-wafer-offset-1e308m", ("grid", "--wafer", "100mm", "--field", "10mm", "--wafer-offset",
                                      "1e308m,1e308m", "--format", "json"), 2, "--wafer-offset", lowering=True),
    Case("grid-prog-dwell-73.6s", ("grid", "--wafer", "100mm", "--field", "10mm", "--format", "prog", "--dwell",
                                   "73.6s", "-o", "{tmp}/g.prog"), 1, "would not pass check", lowering=True),
]

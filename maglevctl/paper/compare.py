"""The `maglevctl model` report: every figure the paper states beside the model's own.

``build(stage)`` computes everything from the Stage at run time and returns a ModelReport;
``ModelReport.to_json()`` is the issue's JSON shape (plus extras) and ``format_table`` the
readable table. Units in the JSON are SI (s, m, Hz, deg, N, A, W, rad/s); the table shows
ms / um / nm where that reads better and says so in its unit column.

Columns: ``paper`` is the paper's printed figure (references.py), ``derived`` the figure that
docs/model.md's "Readings of the paper" works out by hand where it gives one, ``model`` ours. ``relation`` says how to read the paper's
figure: "=" printed value, "<" an upper bound, "~" an approximate figure.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from maglevctl.physics import controllers, hover, loops, steps
from maglevctl.paper import references as ref
from maglevctl.sim import steps as sim_steps
from maglevctl.stage.description import AXES, MOTORS, Stage
from maglevctl.stage.geometry import stiffness_vector


@dataclass(frozen=True, slots=True)
class Figure:
    key: str  # stable dotted id, e.g. "loops.z.continuous.phase_margin_deg"
    group: str  # constants | hover | loops | roots | steps
    name: str
    unit: str  # SI unit of paper/model
    paper: float | list | None
    model: float | list | None
    derived: float | list | None = None
    relation: str = "="
    note: str = ""
    source: str = ""  # where the paper (or docs/model.md) states its figure

    def to_json(self) -> dict:
        d = {"key": self.key, "group": self.group, "name": self.name, "unit": self.unit,
             "paper": self.paper, "model": self.model}
        if self.derived is not None:
            d["derived"] = self.derived
        if self.relation != "=":
            d["relation"] = self.relation
        if self.note:
            d["note"] = self.note
        if self.source:
            d["source"] = self.source
        return d


@dataclass
class StepRun:
    """One paper step: linear and (when the simulator exists) nonlinear figures and traces."""

    experiment: steps.StepExperiment
    linear: steps.StepMetrics
    linear_t: np.ndarray
    linear_y: np.ndarray  # absolute position (m)
    nonlinear: sim_steps.NonlinearStep | None = None
    noisy: sim_steps.NonlinearStep | None = None
    error: str | None = None  # why the nonlinear run is missing

    @property
    def headline(self) -> tuple[str, steps.StepMetrics]:
        if self.nonlinear is not None:
            return "nonlinear", self.nonlinear.metrics
        return "linear", self.linear


@dataclass
class ModelReport:
    stage: Stage
    figures: list[Figure]
    hover: hover.Hover
    hover_paper_kf: hover.Hover
    continuous: dict[str, loops.LoopFigures]
    discrete: dict[str, loops.LoopFigures]
    discrete_zoh: dict[str, loops.LoopFigures]  # same loop without the computation delay
    paper_coeffs: dict[str, loops.LoopFigures]  # as implemented, with the printed coefficients
    roots: list[loops.RootRow]
    steps: dict[str, StepRun]
    controllers: dict[str, controllers.DiscreteLeadLag] = field(default_factory=dict)
    plant: Stage | None = None  # a true plant apart from the stage (--plant)
    plant_loops: dict[str, loops.LoopFigures] = field(default_factory=dict)  # the stage's controllers on it

    def to_json(self) -> dict:
        return to_json(self)


def _pair(p: complex) -> list[float]:
    return [float(p.real), float(p.imag)]


def _poles_json(p: np.ndarray) -> list[list[float]]:
    return [_pair(x) for x in p]


def _pct(a: float, b: float) -> float:
    return (a - b) / b * 100.0


# ---------------------------------------------------------------------------------------
# Build


def build(stage: Stage, nonlinear: bool = True, noisy: bool = False, step_duration_s: float = 0.3,
          plant: Stage | None = None) -> ModelReport:
    """Compute the whole report for ``stage``.

    nonlinear: run the paper's steps on the full simulator when maglevctl.sim exists;
    noisy: also run them with noise on (the stage's seed). plant: a true plant apart from the
    stage: its 5 kHz loops with the stage's (nominal) controllers are reported beside.
    """
    ctrl = {a: loops.discrete_controller(stage, a) for a in AXES}
    cont = {a: loops.continuous_figures(stage, a) for a in AXES}
    disc = {a: loops.discrete_figures(stage, a, controller=ctrl[a]) for a in AXES}
    zoh = {a: loops.discrete_figures(stage, a, delay=0, controller=ctrl[a]) for a in AXES}
    paper_c = {}
    for a in AXES:
        p = controllers.paper(stage, a)
        if p is not None:
            paper_c[a] = loops.discrete_figures(stage, a, controller=p)
    h = hover.hover(stage)
    h_paper = hover.hover(stage, stage.force_law.paper_force_constant_NpA)
    roots = loops.root_mapping(stage)
    runs = _steps(stage, ctrl, nonlinear, noisy, step_duration_s)
    mismatch = {}
    if plant is not None:  # the stage's controllers, the plant's mass, springs and force constant
        gain = plant.force_law.force_constant_NpA / stage.force_law.force_constant_NpA
        mismatch = {a: loops.discrete_figures(plant, a, controller=ctrl[a], gain=gain) for a in AXES}
    rep = ModelReport(stage, [], h, h_paper, cont, disc, zoh, paper_c, roots, runs, ctrl, plant, mismatch)
    rep.figures = _figures(rep)
    return rep


def _rate(stage) -> str:
    """The sampling rate as a label: '5 kHz' for the paper's 200 us period."""
    hz = 1.0 / stage.sample_period_s
    return f"{hz / 1e3:g} kHz" if hz >= 1e3 else f"{hz:g} Hz"


def _steps(stage, ctrl, nonlinear, noisy, duration_s) -> dict[str, StepRun]:
    out = {}
    have_sim = nonlinear and sim_steps.nonlinear_available()
    for exp in steps.PAPER_STEPS:
        x0 = steps.initial_position(stage, exp)
        t, y = steps.linear_step(stage, exp.axis, exp.size_m, duration_s, controller=ctrl[exp.axis])
        run = StepRun(exp, steps.step_metrics(t, y + x0, 0.0, x0, exp.size_m), t, y + x0)
        if have_sim:
            try:
                run.nonlinear = sim_steps.nonlinear_step(stage, exp, duration_s, ideal=True)
                if noisy:
                    run.noisy = sim_steps.nonlinear_step(stage, exp, duration_s, ideal=False)
            except steps.StepError as exc:
                run.error = str(exc)
        elif nonlinear:
            run.error = "maglevctl.sim is not available: linear figures only"
        out[exp.axis] = run
    return out


def _figures(r: ModelReport) -> list[Figure]:
    """Every figure of the report, the paper's value beside the model's, section by section."""
    return _constant_figures(r) + _hover_figures(r) + _loop_figures(r) + _root_figures(r) + _step_figures(r)


def _constant_figures(r: ModelReport) -> list[Figure]:
    s = r.stage
    F: list[Figure] = []
    kf = s.force_law.force_constant_NpA
    F.append(Figure("constants.force_constant_NpA", "constants", "force constant K_f", "N/A",
                    ref.FORCE_CONSTANT_NPA, kf,
                    note=f"eq. 4 with the stated G = {s.force_law.G_m3:.4g} m^3 at gap "
                         f"{s.force_law.nominal_gap_m * 1e3:g} mm: {_pct(kf, ref.FORCE_CONSTANT_NPA):+.2f} % "
                         f"(eq. 5's G would give a quarter)", source="paper §2.2"))
    F.append(Figure("constants.current_quantum_A", "constants", "DAC current quantum", "A",
                    ref.CURRENT_QUANTUM_A, s.dac.quantum_A, source="paper §2.2"))
    F.append(Figure("constants.force_quantum_N", "constants", "force quantum", "N",
                    ref.FORCE_QUANTUM_N, s.dac.quantum_A * kf,
                    note="model K_f x DAC quantum" if abs(_pct(kf, ref.FORCE_CONSTANT_NPA)) > 0.05 else "",
                    source="paper §2.2"))
    F.append(Figure("constants.weight_N", "constants", "platen weight", "N", ref.WEIGHT_N,
                    s.mass.weight_N, source="paper §3.1"))
    kz, mz = stiffness_vector(s)[2], s.mass.mass_kg
    F.append(Figure("constants.z_resonance_hz", "constants", "z magnetic-spring resonance", "Hz",
                    ref.Z_RESONANCE_HZ, math.sqrt(kz / mz) / (2 * math.pi), source="paper Fig. 7"))
    kg = hover.gap_stiffness(s)
    F.append(Figure("constants.gap_stiffness_z_Npm", "constants", "z stiffness of the gap law, gamma1 M g", "N/m",
                    ref.KZ_NPM, float(kg[0, 0]),
                    note=f"eq. 19's spring term = {kg[0, 0] / kz:.3f} x K_z; the simulator takes it out of the "
                         f"plant spring, so the hover stiffness stays K_z (physics.model.Model.stiffness)",
                    source="paper eqs. 19-20"))
    return F


def _hover_figures(r: ModelReport) -> list[Figure]:
    s = r.stage
    F: list[Figure] = []
    h, hp = r.hover, r.hover_paper_kf
    for k, m in enumerate(MOTORS):
        F.append(Figure(f"hover.motor_force_N.{m}", "hover", f"hover force motor {m}", "N", None,
                        float(h.motor_force_N[k]), ref.MD_HOVER_FORCE_N[m],
                        note="allocation T^-1 [0,0,Mg,0,0,0]", source="docs/model.md §Geometry"))
    tr = s.coils.transform.replace("_", "-")
    for k, m in enumerate(MOTORS):
        F.append(Figure(f"hover.phase_rms_A.{m}", "hover", f"hover phase rms current {m}", "A",
                        ref.PHASE_CURRENT_A, float(h.phase_rms_A[k]), ref.MD_PHASE_RMS_A[m],
                        note=f"{tr} dq->abc, model K_f" + (" (paper: nominal, all phases)" if k == 0 else ""),
                        source="paper Table 1"))
    F.append(Figure("hover.power_W", "hover", "hover coil power", "W", ref.POWER_W, h.power_W, ref.MD_POWER_W,
                    note=f"sum i^2 R, {tr}, model K_f; paper: 0.56 A in all nine phases",
                    source="paper eq. 18"))
    F.append(Figure("hover.w_per_n", "hover", "hover W/N", "W/N", ref.W_PER_N, h.w_per_n, ref.MD_W_PER_N,
                    note="hover power / weight", source="paper eq. 18"))
    F.append(Figure("hover.paper_kf.power_W", "hover", "hover coil power, paper's K_f", "W", ref.POWER_W,
                    hp.power_W, ref.MD_POWER_W,
                    note=f"docs/model.md §Power's reading: K_f = {hp.force_constant_NpA:g} N/A", source="docs/model.md §Power"))
    F.append(Figure("hover.paper_kf.w_per_n", "hover", "hover W/N, paper's K_f", "W/N", ref.W_PER_N,
                    hp.w_per_n, ref.MD_W_PER_N, source="docs/model.md §Power"))
    F.append(Figure("hover.eq18.power_W", "hover", "eq. 18: 9 i_nom^2 R", "W", ref.POWER_W,
                    hover.paper_power_W(s), note="the paper's own arithmetic on the stage's coils",
                    source="paper eq. 18"))
    return F


def _loop_figures(r: ModelReport) -> list[Figure]:
    F: list[Figure] = []
    for a in AXES:
        lr = ref.LOOPS[a]
        c, d, z0 = r.continuous[a], r.discrete[a], r.discrete_zoh[a]
        F.append(Figure(f"loops.{a}.continuous.phase_margin_deg", "loops", f"{a} PM, continuous", "deg",
                        lr.phase_margin_deg, c.phase_margin_deg, lr.md_phase_margin_deg, source=lr.source))
        F.append(Figure(f"loops.{a}.continuous.crossover_hz", "loops", f"{a} crossover, continuous", "Hz",
                        lr.crossover_hz, c.crossover_hz, lr.md_crossover_hz, source=lr.source))
        if lr.dominant is not None or lr.md_dominant is not None or a in ("z", "theta"):
            F.append(Figure(f"loops.{a}.continuous.dominant_pole", "loops", f"{a} dominant poles", "rad/s",
                            list(lr.dominant) if lr.dominant else None, _pair(c.dominant[0]),
                            list(lr.md_dominant) if lr.md_dominant else None, source=lr.source))
        dz = z0.phase_margin_deg - c.phase_margin_deg
        dd = d.phase_margin_deg - z0.phase_margin_deg
        F.append(Figure(f"loops.{a}.discrete.phase_margin_deg", "loops", f"{a} PM, {_rate(r.stage)}", "deg",
                        lr.phase_margin_deg, d.phase_margin_deg,
                        note=f"{d.controller}; ZOH {dz:+.1f} deg, {d.delay_samples}-sample delay {dd:+.1f} deg",
                        source=lr.source + " (continuous design)"))
        F.append(Figure(f"loops.{a}.discrete.crossover_hz", "loops", f"{a} crossover, {_rate(r.stage)}", "Hz",
                        lr.crossover_hz, d.crossover_hz, source=lr.source + " (continuous design)"))
    return F


def _root_figures(r: ModelReport) -> list[Figure]:
    F: list[Figure] = []
    for row in r.roots:
        if row.paper is None:
            continue
        what = "gain" if row.root == "gain" else f"{row.root.replace('_', ' ')} z-root"
        model_name = "matched gain (at crossover)" if row.root == "gain" else f"exp(-{row.s:g} T)"
        F.append(Figure(f"roots.{row.axis}.{row.root}", "roots", f"{row.axis} discrete {what}", "",
                        row.paper, row.mapped,
                        note=f"{model_name}; printed {row.rel_diff * 100:+.2f} %",
                        source="paper eq. 22" if row.axis == "z" else "paper eq. 24"))
    return F


def _step_figures(r: ModelReport) -> list[Figure]:
    F: list[Figure] = []
    for a, run in r.steps.items():
        kind, m = run.headline
        if run.error and run.nonlinear is None:
            kind = "linear (no nonlinear run: see notes)"
        src = "paper §5.2, " + run.experiment.figure
        tag = f"{a} {run.experiment.size_m * 1e6:g} um step"
        F.append(Figure(f"steps.{a}.rise_s", "steps", f"{tag}: rise 10-90 %", "s", ref.STEP_RISE_MAX_S, m.rise_s,
                        relation="<", note=kind, source=src))
        F.append(Figure(f"steps.{a}.overshoot_pct", "steps", f"{tag}: overshoot", "%", ref.STEP_OVERSHOOT_PCT,
                        m.overshoot_pct, relation="~", note=kind, source=src))
        F.append(Figure(f"steps.{a}.settling_s", "steps", f"{tag}: settling", "s", ref.STEP_SETTLING_S, m.settling_s,
                        relation="~", note=f"{kind}; band {m.band}", source=src))
        F.append(Figure(f"steps.{a}.steady_state_error_m", "steps", f"{tag}: steady-state error", "m",
                        ref.STEP_SSE_M, m.steady_state_error_m, relation="~",
                        note=f"{kind}; mean of the last {steps.TAIL_S * 1e3:g} ms of {m.record_s:g} s", source=src))
        if kind != "linear":
            lm = run.linear
            F.append(Figure(f"steps.{a}.linear.rise_s", "steps", f"{tag}: rise, linear loop", "s",
                            ref.STEP_RISE_MAX_S, lm.rise_s, relation="<", note="linear discrete loop", source=src))
            F.append(Figure(f"steps.{a}.linear.overshoot_pct", "steps", f"{tag}: overshoot, linear loop", "%",
                            ref.STEP_OVERSHOOT_PCT, lm.overshoot_pct, relation="~", note="linear discrete loop",
                            source=src))
            F.append(Figure(f"steps.{a}.linear.settling_s", "steps", f"{tag}: settling, linear loop", "s",
                            ref.STEP_SETTLING_S, lm.settling_s, relation="~", note="linear discrete loop",
                            source=src))
    return F


# ---------------------------------------------------------------------------------------
# JSON


def _metrics_json(m: steps.StepMetrics) -> dict:
    return {"size_m": m.size_m, "initial_m": m.initial_m, "rise_s": m.rise_s, "overshoot_pct": m.overshoot_pct,
            "settling_s": m.settling_s, "band": m.band, "band_fraction": m.band_frac,
            "steady_state_error_m": m.steady_state_error_m, "peak_s": m.peak_s, "record_s": m.record_s}


def _loop_json(f: loops.LoopFigures) -> dict:
    return {"phase_margin_deg": f.phase_margin_deg, "crossover_hz": f.crossover_hz,
            "gain_margin_db": f.gain_margin_db, "dominant_poles": _poles_json(f.dominant),
            "poles": _poles_json(f.poles), "stable": f.stable, "controller": f.controller,
            "delay_samples": f.delay_samples}


def to_json(r: ModelReport) -> dict:
    s = r.stage
    out: dict = {"stage": s.name, "stage_source": s.source,
                 "figures": [f.to_json() for f in r.figures]}
    h, hp = r.hover, r.hover_paper_kf
    out["hover"] = {
        "motor_force_N": h.per_motor("motor_force_N"), "phase_rms_A": h.per_motor("phase_rms_A"),
        "power_W": h.power_W, "w_per_n": h.w_per_n,
        "phase_peak_A": h.per_motor("phase_peak_A"), "motor_power_W": h.per_motor("motor_power_W"),
        "force_constant_NpA": h.force_constant_NpA, "transform": h.transform, "weight_N": h.weight_N,
        "paper_force_constant": {"force_constant_NpA": hp.force_constant_NpA,
                                 "phase_rms_A": hp.per_motor("phase_rms_A"),
                                 "power_W": hp.power_W, "w_per_n": hp.w_per_n},
        "eq18_power_W": hover.paper_power_W(s),
        "gap_stiffness": dict(zip(("z_Npm", "theta_Nmprad", "psi_Nmprad"),
                                  np.diag(hover.gap_stiffness(s)).tolist())),
    }
    out["loops"] = {}
    for a in AXES:
        lr = ref.LOOPS[a]
        disc = _loop_json(r.discrete[a])
        disc["zoh_only"] = _loop_json(r.discrete_zoh[a])
        entry = {"continuous": _loop_json(r.continuous[a]), "discrete": disc,
                 "paper": {"phase_margin_deg": lr.phase_margin_deg, "crossover_hz": lr.crossover_hz,
                           "dominant_poles": ([[lr.dominant[0], lr.dominant[1]], [lr.dominant[0], -lr.dominant[1]]]
                                              if lr.dominant else None)}}
        if a in r.paper_coeffs:
            entry["discrete_paper_coefficients"] = _loop_json(r.paper_coeffs[a])
        out["loops"][a] = entry
    out["root_mapping"] = [{"axis": x.axis, "root": x.root, "continuous": x.s, "mapped": x.mapped,
                            "paper": x.paper, "rel_diff": x.rel_diff} for x in r.roots]
    out["steps"] = {}
    for a, run in r.steps.items():
        kind, m = run.headline
        d = _metrics_json(m)
        d["model"] = kind
        d["linear"] = _metrics_json(run.linear)
        if run.nonlinear is not None:
            d["nonlinear"] = _metrics_json(run.nonlinear.metrics)
        if run.noisy is not None:
            d["noisy"] = _metrics_json(run.noisy.metrics)
        if run.error:
            d["nonlinear_error"] = run.error
        out["steps"][a] = d
    if r.plant is not None:
        out["plant"] = {"source": r.plant.source, "loops": {a: _loop_json(f) for a, f in r.plant_loops.items()}}
    return _clean(out)


def _clean(x):
    """numpy scalars -> float; NaN/inf -> None (JSON has neither)."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


# ---------------------------------------------------------------------------------------
# Table

_DISPLAY = {  # (SI unit, key prefix) -> (shown unit, scale)
    ("s", "steps"): ("ms", 1e3),
    ("m", "steps"): ("nm", 1e9),
}


def _fmt(v, scale: float = 1.0, exact: bool = False) -> str:
    """Model figures to about 4 significant digits; ``exact`` (printed figures) as given."""
    if v is None:
        return "-"
    if isinstance(v, list):
        re, im = v[0] * scale, v[1] * scale
        if exact:
            return f"{re:g} ± {abs(im):g}j"
        return f"{re:.1f} ± {abs(im):.1f}j"
    v = v * scale
    if exact:
        return f"{v:.6g}"
    if v == 0.0:
        return "0"
    a = abs(v)
    if a >= 1e5 or a < 1e-3:
        return f"{v:.5g}"
    if a >= 100:
        return f"{v:.1f}"
    if a >= 10:
        return f"{v:.2f}"
    if a >= 1:
        return f"{v:.3f}"
    return f"{v:.4g}"


GROUP_TITLES = {
    "constants": "Constants",
    "hover": "Hover (gravity held by the three motors)",
    "loops": "Loops: continuous design and as implemented at 5 kHz",
    "roots": "Discrete root mapping: printed coefficient vs exp(sT) / matched gain",
    "steps": "Step responses (paper §5.2)",
}


def format_table(r: ModelReport) -> str:
    """The readable side-by-side table (plain text, one section per group)."""
    rows_by_group: dict[str, list[list[str]]] = {}
    for f in r.figures:
        unit, scale = _DISPLAY.get((f.unit, f.group), (f.unit, 1.0))
        paper = _fmt(f.paper, scale, exact=True)
        if f.paper is not None and f.relation != "=":
            paper = f"{'<' if f.relation == '<' else '~'} {paper}"
        rows_by_group.setdefault(f.group, []).append(
            [f.name, unit or "-", paper, _fmt(f.derived, scale, exact=True), _fmt(f.model, scale), f.note])
    head = ["figure", "unit", "paper", "derived", "model", "note"]
    allrows = [head] + [row for rows in rows_by_group.values() for row in rows]
    widths = [max(len(row[i]) for row in allrows) for i in range(5)]

    def line(row):
        cells = [row[0].ljust(widths[0]), row[1].ljust(widths[1])] + [c.rjust(w) for c, w in zip(row[2:5], widths[2:5])]
        return "  ".join(cells + [row[5]]).rstrip()

    out = [f"maglevctl model: {r.stage.name}", f"stage: {r.stage.source}", ""]
    out.append(line(head))
    for g, rows in rows_by_group.items():
        out.append("")
        out.append(f"== {GROUP_TITLES.get(g, g)}")
        out.extend(line(row) for row in rows)
    out.append("")
    out.extend(_plant_lines(r))
    out.extend(_footnotes(r))
    return "\n".join(out) + "\n"


def _plant_lines(r: ModelReport) -> list[str]:
    """The loops of the stage's controllers on a plant that differs from the stage (--plant)."""
    if r.plant is None:
        return []
    out = [f"== The 5 kHz loops with the plant {r.plant.source} (the controllers of {r.stage.source})",
           f"  {'axis':<6} {'PM deg':>8} {'nominal':>8} {'crossover Hz':>13} {'nominal':>8} {'gain margin':>12}  stable"]
    for a in AXES:
        m, n = r.plant_loops[a], r.discrete[a]
        gm = "-" if m.gain_margin_db is None else f"{m.gain_margin_db:.1f} dB"
        out.append(f"  {a:<6} {m.phase_margin_deg:8.2f} {n.phase_margin_deg:8.2f} {m.crossover_hz:13.2f} "
                   f"{n.crossover_hz:8.2f} {gm:>12}  {'yes' if m.stable else 'NO'}")
    out.append("")
    return out


def _footnotes(r: ModelReport) -> list[str]:
    s = r.stage
    d = s.controllers.computation_delay_samples
    notes = [
        "derived: the figure worked out by hand from the paper in docs/model.md, \"Readings of the paper\".",
        f"{_rate(s)} loop: exact ZOH plant x {s.controllers.discretisation} controller x z^-{d} "
        f"(computation delay {d} sample{'s' if d != 1 else ''}); the paper gives continuous-design figures only.",
        "Dominant poles: the complex closed-loop pair with the largest real part, after dropping poles within "
        f"{loops.CANCEL_REL * 100:g} % of a loop zero (the slow pole at the integrator zero).",
    ]
    runs = list(r.steps.values())
    kinds = {run.headline[0] for run in runs}
    if "nonlinear" in kinds:
        notes.append("Steps: full nonlinear 6-DOF simulation, ideal sensors; metrics on the true position. "
                     "'linear' rows: the single-axis discrete loop alone.")
    errs = {run.error for run in runs if run.error}
    notes.extend(f"Steps: {e}" for e in sorted(errs))
    return notes

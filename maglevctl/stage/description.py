"""The stage description: one typed, frozen value, loaded from TOML.

Every field is in SI units and carries its unit in its name. The built-in default is the
paper's stage (``paper.toml`` beside this module); a user file may set any subset of keys
on top of it. Nothing here computes physics beyond what validation needs; the derived
quantities (allocation matrix, force constant, ...) live in :mod:`maglevctl.stage.allocation`,
:mod:`maglevctl.stage.geometry` and :mod:`maglevctl.physics`.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import tomllib
import types
import typing
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from maglevctl.stage.allocation import check_geometry, hover_phase_amplitudes  # the geometry, apart from loading
from maglevctl.io import InputTooLarge, read_capped
from maglevctl.stage.bounds import MAX_NAME_CHARS, show_number, leaves, out_of_bounds
from maglevctl.text import escape

AXES: tuple[str, ...] = ("x", "y", "z", "theta", "psi", "phi")
"""Axis order used everywhere: every (N, 6) array is laid out in this order."""

MOTORS: tuple[str, ...] = ("A", "B", "C")
BUILTIN_NAME = "builtin:paper"
MAX_STAGE_FILE_BYTES = 1_000_000
"""Longest stage file read (the built-in one is 12 kB)."""


class StageError(ValueError):
    """A stage file is malformed or physically inconsistent. The message names key and file."""


@dataclass(frozen=True, slots=True)
class Mass:
    mass_kg: float
    gravity_mps2: float
    inertia_kgm2: tuple[float, float, float]
    products_kgm2: tuple[float, float, float]
    use_products: bool

    @property
    def weight_N(self) -> float:
        return self.mass_kg * self.gravity_mps2


@dataclass(frozen=True, slots=True)
class Motor:
    x_m: float
    y_m: float
    lateral_axis: str


@dataclass(frozen=True, slots=True)
class Motors:
    A: Motor
    B: Motor
    C: Motor

    def __iter__(self):
        return iter((self.A, self.B, self.C))


@dataclass(frozen=True, slots=True)
class ForceLaw:
    remanence_T: float
    turn_density_per_m2: float
    n_pitches: int
    G_m3: float
    pitch_m: float
    nominal_gap_m: float
    paper_force_constant_NpA: float
    gap_dependence: bool

    @property
    def gamma1_per_m(self) -> float:
        """Fundamental wave number 2 pi / l (1/m)."""
        return 2.0 * math.pi / self.pitch_m

    @property
    def k0_NpA(self) -> float:
        """Eq. 4 prefactor 1/2 mu0M0 eta0 N_m G before the gap exponential (N/A)."""
        return 0.5 * self.remanence_T * self.turn_density_per_m2 * self.n_pitches * self.G_m3

    @property
    def force_constant_NpA(self) -> float:
        """K_f at the nominal gap: f_lat = K_f i_Q, f_z = K_f i_D (N/A)."""
        return self.k0_NpA * math.exp(-self.gamma1_per_m * self.nominal_gap_m)


@dataclass(frozen=True, slots=True)
class Coils:
    resistance_ohm: float
    nominal_current_A: float
    max_current_A: float
    trip_current_A: float
    trip_saturated_s: float
    transform: str


@dataclass(frozen=True, slots=True)
class DAC:
    bits: int
    span_A: float

    @property
    def quantum_A(self) -> float:
        return self.span_A / 2**self.bits


@dataclass(frozen=True, slots=True)
class Springs:
    kz_Npm: float
    ktheta_Nmprad: float
    kpsi_Nmprad: float


@dataclass(frozen=True, slots=True)
class Sensors:
    interferometer_resolution_m: float
    x_beam_y_m: float
    y_beam_baseline_m: float
    vertical_resolution_m: float
    x_range_m: tuple[float, float]  # the hard ranges: past them the sensors lose the platen (a fault)
    y_range_m: tuple[float, float]
    vertical_range_m: tuple[float, float]  # of each vertical reading
    vertical_at_motors: bool


@dataclass(frozen=True, slots=True)
class Noise:
    lateral_rms_m: float
    vertical_rms_m: float
    angular_rms_rad: float
    peak_hz: float
    quality: float
    white_fraction: float
    seed: int


@dataclass(frozen=True, slots=True)
class Disturbance:
    """Force on the platen from outside the loop (the floor, the power cables): per axis a
    seeded band-limited process, like the sensor noise (sim/noise.py), in N and N m."""

    lateral_N: float
    vertical_N: float
    angular_Nm: float
    peak_hz: float
    quality: float


@dataclass(frozen=True, slots=True)
class LeadLag:
    """C(s) = gain (s + zero)/(s + pole) (s + integrator_zero)/s; paper_* are eq. 22/24 form."""

    gain: float
    zero: float
    pole: float
    integrator_zero: float
    paper_gain: float
    paper_zero: float
    paper_pole: float
    paper_integrator_zero: float

    @property
    def has_paper_form(self) -> bool:
        return self.paper_gain != 0.0


@dataclass(frozen=True, slots=True)
class Controllers:
    discretisation: str
    commutation: str
    computation_delay_samples: int
    sample_period_s: float
    x: LeadLag
    y: LeadLag
    z: LeadLag
    theta: LeadLag
    psi: LeadLag
    phi: LeadLag

    def axis(self, name: str) -> LeadLag:
        return getattr(self, name)


@dataclass(frozen=True, slots=True)
class AxisLimits:
    min: float
    max: float
    vel: float
    acc: float
    jerk: float


@dataclass(frozen=True, slots=True)
class Limits:
    """The soft limits: programs keep inside them (the hard ranges are the sensors')."""

    planar_speed_mps: float
    noise_margin_m: float  # how far the true pose may pass a soft limit (noise), lengths
    noise_margin_rad: float  # and angles
    x: AxisLimits
    y: AxisLimits
    z: AxisLimits
    theta: AxisLimits
    psi: AxisLimits
    phi: AxisLimits

    def axis(self, name: str) -> AxisLimits:
        return getattr(self, name)

    def as_arrays(self):
        """(min, max, vel, acc, jerk), each a (6,) tuple in axis order."""
        rows = [self.axis(a) for a in AXES]
        return tuple(tuple(getattr(r, f) for r in rows) for f in ("min", "max", "vel", "acc", "jerk"))


@dataclass(frozen=True, slots=True)
class Home:
    pose: tuple[float, float, float, float, float, float]


@dataclass(frozen=True, slots=True)
class Stage:
    name: str
    mass: Mass
    motors: Motors
    force_law: ForceLaw
    coils: Coils
    dac: DAC
    springs: Springs
    sensors: Sensors
    noise: Noise
    disturbance: Disturbance
    controllers: Controllers
    limits: Limits
    home: Home
    source: str = BUILTIN_NAME  # where it was loaded from; not a TOML key

    @property
    def sample_period_s(self) -> float:
        return self.controllers.sample_period_s


# ---------------------------------------------------------------------------------------
# Loading


def builtin_text() -> str:
    return resources.files("maglevctl.stage").joinpath("paper.toml").read_text(encoding="utf-8")


def builtin_dict() -> dict[str, Any]:
    return tomllib.loads(builtin_text())


def merge_keys(base: dict, over: dict, where: str, path: str = "") -> dict:
    """``base`` (a stage as nested dicts) with the keys of ``over`` on top, as a stage file sets
    them: an unknown key, or a table where a value belongs (or the reverse), is a StageError
    naming the dotted key and ``where``. Used by load_stage and by sweep's sampled plants."""
    out = dict(base)
    for key, val in over.items():
        dotted = f"{path}{key}"
        if key not in base:
            hint = _did_you_mean(key, base.keys())
            raise StageError(f"{where}: unknown key '{dotted}'{hint}")
        if isinstance(base[key], dict):
            if not isinstance(val, dict):
                raise StageError(f"{where}: key '{dotted}' must be a table, got {type(val).__name__}")
            out[key] = merge_keys(base[key], val, where, dotted + ".")
        else:
            if isinstance(val, dict):
                raise StageError(f"{where}: key '{dotted}' must be a value, not a table")
            out[key] = val
    return out


def _did_you_mean(word: str, options) -> str:
    import difflib

    close = difflib.get_close_matches(word, list(options), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _show(value) -> str:
    """A value for a message, bounded: a 10,000-element list or a 5000-digit integer is not echoed whole."""
    import reprlib

    if isinstance(value, int) and not isinstance(value, bool):
        return show_number(value)
    return escape(reprlib.repr(value))


def _convert(tp, value, dotted: str, where: str):
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise StageError(f"{where}: key '{dotted}' must be a table")
        hints = typing.get_type_hints(tp)
        kwargs = {}
        for f in dataclasses.fields(tp):
            if f.name == "source":
                continue
            if f.name not in value:
                raise StageError(f"{where}: missing key '{dotted}.{f.name}'".replace("'.", "'"))
            kwargs[f.name] = _convert(hints[f.name], value[f.name], f"{dotted}.{f.name}".lstrip("."), where)
        return tp(**kwargs)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list) or len(value) != len(args):
            raise StageError(f"{where}: key '{dotted}' must be a list of {len(args)} numbers, got {_show(value)}")
        return tuple(_convert(a, v, f"{dotted}[{i}]", where) for i, (a, v) in enumerate(zip(args, value)))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise StageError(f"{where}: key '{dotted}' must be a number, got {_show(value)}")
        if isinstance(value, int) and abs(value) > 1e300:  # float() would overflow
            raise StageError(f"{where}: key '{dotted}' = {show_number(value)} is not a usable number")
        if not math.isfinite(value):
            raise StageError(f"{where}: key '{dotted}' must be finite, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise StageError(f"{where}: key '{dotted}' must be an integer, got {_show(value)}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise StageError(f"{where}: key '{dotted}' must be true or false, got {_show(value)}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise StageError(f"{where}: key '{dotted}' must be a string, got {_show(value)}")
        return value
    if isinstance(tp, types.UnionType):  # pragma: no cover - not used by the schema
        raise TypeError(tp)
    raise TypeError(f"unsupported schema type {tp!r}")


def from_dict(data: dict[str, Any], where: str = BUILTIN_NAME) -> Stage:
    """Build and validate a Stage from a complete dict (the built-in merged with overrides).

    Every numeric key is checked against its sane range (stage/bounds.py) first, before
    anything is converted or derived from it.
    """
    for key, value in leaves(data):
        problem = out_of_bounds(key, value)
        if problem:
            raise StageError(f"{where}: key '{key}'{problem}")
    stage = _convert(Stage, data, "", where)
    stage = dataclasses.replace(stage, source=where)
    _validate(stage, where)
    return stage


def load_stage(path: str | Path | None = None, base: Stage | None = None) -> Stage:
    """The built-in stage (or ``base``), with the keys of the TOML file at ``path`` on top:
    ``--stage FILE`` on the built-in, ``--plant FILE`` on the nominal stage.

    Raises StageError naming the key and the file for any malformed or inconsistent value,
    and for a value outside its sane range (stage/bounds.py). The file is read up to
    MAX_STAGE_FILE_BYTES. Whether the model can be built from the result is physics'
    question: physics.loopcheck.load_checked_stage asks it too.
    """
    base = builtin_dict() if base is None else to_dict(base)
    if path is None:
        return from_dict(base)
    where = escape(str(path))
    try:
        text = read_capped(path, MAX_STAGE_FILE_BYTES, "stage file").decode("utf-8")
    except InputTooLarge as exc:
        raise StageError(f"{where}: {exc}") from None
    except OSError as exc:
        raise StageError(f"{where}: cannot read stage file: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise StageError(f"{where}: not a TOML text file (not UTF-8 at byte {exc.start})") from None
    try:
        over = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StageError(f"{where}: not valid TOML: {exc}") from None
    except ValueError:  # an integer of more than 4300 digits (int's own conversion limit)
        raise StageError(f"{where}: not a usable TOML file: an integer has more than "
                         f"{sys.get_int_max_str_digits()} digits") from None
    except RecursionError:  # arrays or inline tables nested a thousand deep
        raise StageError(f"{where}: not a usable TOML file: values nested too deep") from None
    return from_dict(merge_keys(base, over, where), where)


def to_dict(stage: Stage) -> dict[str, Any]:
    """The stage as plain TOML-able data (lists for tuples), without ``source``."""

    def conv(v):
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v) if f.name != "source"}
        if isinstance(v, tuple):
            return [conv(x) for x in v]
        return v

    return conv(stage)


def to_toml(stage: Stage) -> str:
    """The effective stage as TOML, keeping the built-in file's citations as comments."""
    import tomlkit

    doc = tomlkit.parse(builtin_text())

    def put(table, data):
        for key, val in data.items():
            if isinstance(val, dict):
                put(table[key], val)
            else:
                cur = table[key]
                cur = cur.unwrap() if hasattr(cur, "unwrap") else cur
                if cur != val:
                    item = tomlkit.item(val)
                    item.comment(f"[{escape(stage.source)}] built-in value {cur!r}")
                    table[key] = item

    put(doc, to_dict(stage))
    # the source is a file name: escaped, a newline in it cannot start a TOML line
    return f"# effective stage, from {escape(stage.source)}\n" + tomlkit.dumps(doc)


# ---------------------------------------------------------------------------------------
# Validation


def _validate(s: Stage, where: str) -> None:
    def need(cond: bool, key: str, msg: str) -> None:
        if not cond:
            raise StageError(f"{where}: key '{key}' {msg}")

    for part in (_validate_body, _validate_sensing, _validate_controllers, _validate_limits):
        part(s, need)
    c, fl = s.coils, s.force_law
    problem = check_geometry(s)
    need(problem is None, "motors", f"give a singular force allocation: {problem}")
    amp = hover_phase_amplitudes(s)
    worst = max(range(3), key=lambda k: amp[k])
    need(amp[worst] <= c.max_current_A, "coils.max_current_A",
         f"({c.max_current_A} A) cannot levitate the platen: at hover motor {MOTORS[worst]} needs a phase "
         f"amplitude of {amp[worst]:.3g} A (mass.mass_kg = {s.mass.mass_kg}, K_f = {fl.force_constant_NpA:.4g} N/A)")


def _validate_body(s: Stage, need) -> None:
    """The name, the mass, the motors, the force law, the coils, the DAC and the springs."""
    need(len(s.name) <= MAX_NAME_CHARS and escape(s.name) == s.name, "name",
         f"must be at most {MAX_NAME_CHARS} characters without control characters, got {_show(s.name)}")
    need(s.mass.mass_kg > 0, "mass.mass_kg", f"must be positive, got {s.mass.mass_kg}")
    need(s.mass.gravity_mps2 > 0, "mass.gravity_mps2", f"must be positive, got {s.mass.gravity_mps2}")
    for name, val in zip(("Ixx", "Iyy", "Izz"), s.mass.inertia_kgm2):
        need(val > 0, "mass.inertia_kgm2", f"{name} must be positive, got {val}")
    if s.mass.use_products:
        import numpy as np

        from maglevctl.stage.geometry import inertia_tensor

        need(bool(np.all(np.linalg.eigvalsh(inertia_tensor(s.mass)) > 0)), "mass.products_kgm2",
             "makes the inertia tensor not positive definite")
    for m in MOTORS:
        mot = getattr(s.motors, m)
        need(mot.lateral_axis in ("x", "y"), f"motors.{m}.lateral_axis", f"must be \"x\" or \"y\", got {mot.lateral_axis!r}")
    fl = s.force_law
    for key in ("remanence_T", "turn_density_per_m2", "G_m3", "pitch_m", "nominal_gap_m"):
        need(getattr(fl, key) > 0, f"force_law.{key}", f"must be positive, got {getattr(fl, key)}")
    need(fl.n_pitches > 0, "force_law.n_pitches", f"must be positive, got {fl.n_pitches}")
    c = s.coils
    for key in ("resistance_ohm", "nominal_current_A", "max_current_A", "trip_current_A", "trip_saturated_s"):
        need(getattr(c, key) > 0, f"coils.{key}", f"must be positive, got {getattr(c, key)}")
    need(c.nominal_current_A <= c.max_current_A, "coils.nominal_current_A",
         f"({c.nominal_current_A} A) exceeds coils.max_current_A ({c.max_current_A} A)")
    need(c.trip_current_A >= c.max_current_A, "coils.trip_current_A",
         f"({c.trip_current_A} A) is below coils.max_current_A ({c.max_current_A} A)")
    need(c.transform in ("power_invariant", "amplitude_invariant"), "coils.transform",
         f"must be \"power_invariant\" or \"amplitude_invariant\", got {c.transform!r}")
    need(1 <= s.dac.bits <= 24, "dac.bits", f"must be 1..24, got {s.dac.bits}")
    need(s.dac.span_A > 0, "dac.span_A", f"must be positive, got {s.dac.span_A}")
    for key in ("kz_Npm", "ktheta_Nmprad", "kpsi_Nmprad"):
        need(getattr(s.springs, key) >= 0, f"springs.{key}", f"must not be negative, got {getattr(s.springs, key)}")


def _validate_sensing(s: Stage, need) -> None:
    """The sensors, their noise and the disturbance on the platen."""
    se = s.sensors
    need(se.interferometer_resolution_m >= 0, "sensors.interferometer_resolution_m", "must not be negative")
    need(se.vertical_resolution_m >= 0, "sensors.vertical_resolution_m", "must not be negative")
    need((se.interferometer_resolution_m > 0) == (se.vertical_resolution_m > 0), "sensors.vertical_resolution_m",
         "and sensors.interferometer_resolution_m must both be positive (sensors quantise) or both 0 (they do not), "
         f"got {se.vertical_resolution_m:g} and {se.interferometer_resolution_m:g}")
    need(se.y_beam_baseline_m > 0, "sensors.y_beam_baseline_m", f"must be positive, got {se.y_beam_baseline_m}")
    need(se.vertical_at_motors, "sensors.vertical_at_motors",
         "must be true: the vertical sensors are modelled at the motor force centres (docs/model.md §Sensors)")
    n = s.noise
    for key in ("lateral_rms_m", "vertical_rms_m", "angular_rms_rad"):
        need(getattr(n, key) >= 0, f"noise.{key}", f"must not be negative, got {getattr(n, key)}")
    _validate_resonance(need, "noise", n, s.controllers.sample_period_s)
    need(0 <= n.white_fraction <= 1, "noise.white_fraction", f"must be in [0, 1], got {n.white_fraction}")
    d = s.disturbance
    for key in ("lateral_N", "vertical_N", "angular_Nm"):
        need(getattr(d, key) >= 0, f"disturbance.{key}", f"must not be negative, got {getattr(d, key)}")
    _validate_resonance(need, "disturbance", d, s.controllers.sample_period_s)
    need(s.controllers.commutation in ("measured", "predicted"), "controllers.commutation",
         f"must be \"measured\" or \"predicted\", got {s.controllers.commutation!r}")
    # below 1e-4 the white share's innovation filter degenerates (its MA roots divide by
    # f^2, which underflows): the stage fuzzer found 1e-8 and less crashing the simulator
    need(n.white_fraction == 0 or n.white_fraction >= 1e-4, "noise.white_fraction",
         f"must be 0 or at least 1e-4, got {n.white_fraction:g}")


def _validate_resonance(need, section: str, r, sample_period_s: float) -> None:
    """A seeded resonance (the sensor noise's or the disturbance's): its peak positive and below
    Nyquist, its quality above 0.5 (the band-pass filter's poles are then complex)."""
    nyquist = 0.5 / sample_period_s
    need(r.peak_hz > 0, f"{section}.peak_hz", f"must be positive, got {r.peak_hz}")
    need(r.peak_hz < nyquist, f"{section}.peak_hz",
         f"({r.peak_hz:g} Hz) must lie below the Nyquist frequency {nyquist:g} Hz")
    need(r.quality > 0.5, f"{section}.quality", f"must be above 0.5, got {r.quality}")


def _validate_controllers(s: Stage, need) -> None:
    """The lead-lag controllers and their sampling."""
    ct = s.controllers
    need(ct.discretisation in ("matched", "paper"), "controllers.discretisation",
         f"must be \"matched\" or \"paper\", got {ct.discretisation!r}")
    need(ct.sample_period_s > 0, "controllers.sample_period_s", f"must be positive, got {ct.sample_period_s}")
    need(0 <= ct.computation_delay_samples <= 10, "controllers.computation_delay_samples",
         f"must be 0..10, got {ct.computation_delay_samples}")
    nyq = math.pi / ct.sample_period_s
    for a in AXES:
        ll = ct.axis(a)
        for key in ("gain", "zero", "pole"):
            need(getattr(ll, key) > 0, f"controllers.{a}.{key}", f"must be positive, got {getattr(ll, key)}")
        need(ll.integrator_zero >= 0, f"controllers.{a}.integrator_zero", "must not be negative")
        for key in ("zero", "pole", "integrator_zero"):  # a root past Nyquist does not map to 5 kHz
            v = getattr(ll, key)
            need(v < nyq, f"controllers.{a}.{key}", f"({v:g} rad/s) is beyond the Nyquist rate {nyq:.0f} rad/s")
        if ll.has_paper_form:
            for key in ("paper_zero", "paper_pole", "paper_integrator_zero"):
                v = getattr(ll, key)
                need(-1 < v < 1, f"controllers.{a}.{key}", f"must lie inside the unit circle, got {v}")
    if ct.discretisation == "paper":
        need(any(ct.axis(a).has_paper_form for a in AXES), "controllers.discretisation",
             "is \"paper\" but no axis has printed discrete coefficients")


def _validate_limits(s: Stage, need) -> None:
    """The soft limits, the noise margins, the hard ranges and the home pose."""
    L = s.limits
    need(L.planar_speed_mps > 0, "limits.planar_speed_mps", f"must be positive, got {L.planar_speed_mps}")
    for a in AXES:
        al = L.axis(a)
        need(al.min < al.max, f"limits.{a}.min", f"({al.min}) must be below limits.{a}.max ({al.max})")
        for key in ("vel", "acc", "jerk"):
            need(getattr(al, key) > 0, f"limits.{a}.{key}", f"must be positive, got {getattr(al, key)}")
    need(L.noise_margin_m >= 0, "limits.noise_margin_m", f"must not be negative, got {L.noise_margin_m}")
    need(L.noise_margin_rad >= 0, "limits.noise_margin_rad", f"must not be negative, got {L.noise_margin_rad}")
    for a, key in (("x", "x_range_m"), ("y", "y_range_m"), ("z", "vertical_range_m")):
        lo, hi = getattr(s.sensors, key)
        al = L.axis(a)
        need(lo < hi, f"sensors.{key}", f"must be [low, high] with low < high, got {[lo, hi]}")
        # the true pose may pass a soft limit by the margin: the hard range must hold it
        m = L.noise_margin_m
        need(lo <= al.min - m and al.max + m <= hi, f"limits.{a}",
             f"[{al.min:g}, {al.max:g}] widened by limits.noise_margin_m ({m:g}) must lie inside the hard range "
             f"sensors.{key} [{lo:g}, {hi:g}]")
    need(L.planar_speed_mps <= math.hypot(L.x.vel, L.y.vel), "limits.planar_speed_mps",
         f"({L.planar_speed_mps}) exceeds what limits.x.vel and limits.y.vel allow together")
    for a, v in zip(AXES, s.home.pose):
        al = L.axis(a)
        need(al.min <= v <= al.max, "home.pose", f"{a} = {v} lies outside limits.{a} [{al.min}, {al.max}]")


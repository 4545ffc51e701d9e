"""The named records the 5 kHz loop reads and writes (numpy structured dtypes, numba records).

Every parameter, every piece of loop state and every accumulator is a named field with a fixed
shape, so nothing is addressed by position: two 3 x 3 matrices cannot trade places unnoticed,
and the compiled loop reads each field at a constant offset. Units are SI (m, rad, N, N*m, A,
s, W); axis order AXES (x, y, z, theta, psi, phi), motor order A, B, C, phase order
[A_a, A_b, A_c, B_a, ..., C_c].

Parameters (``PARAMS``, one read-only record, filled by ``params.pack``) are split by who
holds them, so that what the controller believes and what the plant does can differ:

* ``controller`` (CONTROLLER): the DSP's model: controllers, hover bias, feedforward mass,
  sensor inverses, allocation inverse, force constant, commutation geometry.
* ``drive`` (DRIVE): the DAC and the amplifiers: quantum, clip and trip currents.
* ``plant`` (PLANT): the true platen and motors the simulator integrates.
* ``sensors`` (SENSORS): the true sensor geometry, resolutions and range.
* ``travel`` (TRAVEL): the planar box the beams stay on their mirrors in.
* ``options`` (OPTIONS): which imperfections are on, the delay, sub-steps, decimation.

To add a parameter: add a field to the record it belongs to, fill it in ``params.pack``,
read it in ``kernel``. To add a state: a field in STATE (or SLOT, if it travels with the
computation delay), set in ``params.initial_state``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

F8, I8 = np.float64, np.int64

CONTROLLER = np.dtype([
    ("biquad", F8, (6, 5)),  # per axis [b0, b1, b2, a1, a2]: u[n] = b0 e[n] + b1 e[n-1] + b2 e[n-2] - a1 u[n-1] - a2 u[n-2]
    ("hover_N", F8),  # M g, the hover bias added in z
    ("lateral_inv", F8, (3, 3)),  # S_l^-1: [x, y, phi] from the readings [x_i, y_1, y_2]
    ("vertical_inv", F8, (3, 3)),  # S_v^-1: [z, theta, psi] from the readings [z_1, z_2, z_3]
    ("allocation_inv", F8, (6, 6)),  # T^-1: motor forces u from the modal wrench w
    ("inv_force_constant", F8),  # 1 / K_f (A/N): [i_Q, i_D] = [f_lat, f_z] / K_f
    ("gamma1", F8),  # 2 pi / pitch (1/m): electrical angle per metre
    ("motor_xy", F8, (3, 2)),  # motor force centres [x, y] in the platen frame
    ("lateral_x", I8, (3,)),  # 1: the motor pushes along x, 0: along y
    ("clarke_inv", F8, (3, 2)),  # phase currents = clarke_inv @ [i_alpha, i_beta]
], align=True)

DRIVE = np.dtype([
    ("dac_quantum", F8), ("inv_dac_quantum", F8),  # one DAC step (A) and its reciprocal
    ("max_current", F8),  # the amplifier's clip (A)
    ("trip_current", F8),  # a demand beyond this is an over-current fault (A)
    ("trip_periods", I8),  # periods a phase may stay clipped; the next clipped one trips
], align=True)

PLANT = np.dtype([
    ("Ad", F8, (12, 12)), ("Bd", F8, (12, 6)),  # ZOH over one (sub-)period: x' = Ad x + Bd f, x = [q - home, q']
    ("structure", I8),  # PLANT_AXIS | PLANT_VBLOCK | PLANT_DENSE: which entries of Ad, Bd can be non-zero
    ("half_step_s", F8),  # half a (sub-)period: the force acts at the mid-step pose
    ("home", F8, (6,)),  # the pose the state is taken about
    ("z_home", F8),  # the height at the nominal gap
    ("allocation", F8, (6, 6)),  # T: modal wrench w = T u
    ("force_constant", F8),  # K_f at the nominal gap (N/A)
    ("gamma1", F8),  # 2 pi / pitch (1/m)
    ("motor_xy", F8, (3, 2)),
    ("lateral_x", I8, (3,)),
    ("clarke", F8, (2, 3)),  # [i_alpha, i_beta] = clarke @ phase currents (drops the zero sequence)
    ("weight_N", F8),  # M g
    ("resistance", F8),  # per phase (ohm)
], align=True)

SENSORS = np.dtype([
    ("lateral", F8, (3, 3)),  # S_l: readings [x_i, y_1, y_2] = S_l [x, y, phi]
    ("vertical", F8, (3, 3)),  # S_v: readings [z_1, z_2, z_3] = S_v [z, theta, psi]
    ("lateral_res", F8), ("inv_lateral_res", F8),  # interferometer resolution and reciprocal (0: none)
    ("vertical_res", F8), ("inv_vertical_res", F8),
    ("vertical_lo", F8), ("vertical_hi", F8),  # the vertical sensors' range
], align=True)

TRAVEL = np.dtype([("x_min", F8), ("x_max", F8), ("y_min", F8), ("y_max", F8)], align=True)

OPTIONS = np.dtype([
    ("noise", np.bool_),  # sensor noise (noise columns 0-5)
    ("disturbance", np.bool_),  # force on the platen from outside the loop (noise columns 6-11)
    ("quantise_sensors", np.bool_), ("quantise_dac", np.bool_),
    ("gap_law", np.bool_),  # the force carries e^(-gamma1 dgap)
    ("commutation_error", np.bool_),  # the force acts at the true angle, not the commutated one
    ("saturation", np.bool_),  # clip at max_current (and count it)
    ("feedforward", np.bool_),  # add the given feedforward wrench
    ("commutation_predicted", np.bool_),  # commutate at the pose predicted for when the force acts
    ("error_summary", np.bool_),  # accumulate the error sums (off for callers that reduce the records)
    ("delay", I8),  # computation delay in periods
    ("substeps", I8),  # plant steps per period, the force re-evaluated at each
    ("decimate", I8),  # record every decimate-th period
    ("period_s", F8),
], align=True)

PARAMS = np.dtype([("controller", CONTROLLER), ("drive", DRIVE), ("plant", PLANT), ("sensors", SENSORS),
                   ("travel", TRAVEL), ("options", OPTIONS)], align=True)

COMMUTATION = np.dtype([("angle", F8, (3,)), ("cos", F8, (3,)), ("sin", F8, (3,))], align=True)
"""Per motor, the electrical angle the currents were commutated at, and its cos and sin."""

SLOT = np.dtype([("phase", F8, (9,)), ("comm", COMMUTATION)], align=True)
"""One period's command in the computation-delay line: the nine phase currents (after DAC and
clip) and the commutation they were computed with."""

STATE = np.dtype([
    ("x", F8, (12,)),  # [q - home, q']
    ("e_hist", F8, (6, 2)), ("u_hist", F8, (6, 2)),  # controller e[n-1], e[n-2] and u[n-1], u[n-2]
    ("comm", COMMUTATION),  # the last commutation (its cos and sin are carried forward)
    ("meas_prev", F8, (6,)),  # last period's measured pose (the predicted commutation's velocity)
    ("clipped", I8, (9,)),  # periods in a row each phase has been clipped
    ("step", I8),  # global index of the next period
], align=True)

SUMMARY = np.dtype([
    ("err_max", F8, (6,)), ("err_sq", F8, (6,)),  # measured - ref: max |.| and sum of squares
    ("true_err_max", F8, (6,)), ("true_err_sq", F8, (6,)),  # true - ref
    ("power_sum", F8), ("power_peak", F8),  # total coil power (W)
    ("phase_peak", F8, (9,)), ("phase_sq", F8, (9,)),  # max |i| and sum of i^2 per phase
    ("clipped_periods", F8),  # periods with any phase clipped
    ("clipped_phases", F8),  # clipped phase-periods
    ("motor_peak", F8, (3,)),  # peak power per motor
], align=True)

FAULT = np.dtype([
    ("code", I8),  # 0 none, else FAULT_TRAVEL | FAULT_VRANGE | FAULT_OVERCURRENT | FAULT_NUMERIC
    ("sample", I8),  # global index of the period that could not be taken
    ("axis", I8), ("motor", I8),  # AXES / MOTORS index, -1: none
    ("value", F8), ("limit", F8),
], align=True)

WORK = np.dtype([
    ("pose", F8, (6,)),  # the true pose (absolute) at the sample instant, then mid-step
    ("true_pose", F8, (6,)),  # the true pose at the sample instant, for the summaries and the trace
    ("meas", F8, (6,)),  # the measured pose
    ("noise", F8, (6,)),  # this period's measurement noise in pose space
    ("dist", F8, (6,)),  # this period's force disturbance (N, N m)
    ("readings", F8, (3,)),  # sensor readings
    ("wrench", F8, (6,)),  # the controller's modal wrench command
    ("u", F8, (6,)),  # motor forces [f_Ay, f_By, f_Cx, f_Az, f_Bz, f_Cz]
    ("f", F8, (6,)),  # the wrench on the platen, less the weight
    ("x_next", F8, (12,)),  # the dense plant step's result
    ("phase", F8, (9,)),  # the applied phase currents
], align=True)
"""The kernel's scratch vectors, as the fields of one record: the helpers they pass through
then carry no reference counts (a numba array of its own would be counted at each call)."""

FAULT_TRAVEL, FAULT_VRANGE, FAULT_OVERCURRENT, FAULT_NUMERIC = 1, 2, 3, 4


class Trace(NamedTuple):
    """The recorded periods, one row each: t (N,) s; measured, true (N, 6) poses; control
    (N, 6) the modal wrench command; phase_currents (N, 9) A as applied; power (N,) W;
    motor_power (N, 3) W. t, control, phase_currents and motor_power may have no rows: the
    kernel then does not write them."""

    t: np.ndarray
    measured: np.ndarray
    true: np.ndarray
    control: np.ndarray
    phase_currents: np.ndarray
    power: np.ndarray
    motor_power: np.ndarray
PLANT_AXIS, PLANT_VBLOCK, PLANT_DENSE = 0, 1, 2


def record(dtype: np.dtype, **fields) -> np.ndarray:
    """(1,) array of one ``dtype`` record with every field set from ``fields``, each given once
    and with the field's shape exactly (no broadcasting); a nested record is given as its own
    (1,) array."""
    missing, extra = set(dtype.names) - set(fields), set(fields) - set(dtype.names)
    if missing or extra:
        raise ValueError(f"record fields: missing {sorted(missing)}, unknown {sorted(extra)}")
    out = np.zeros(1, dtype)
    for name, value in fields.items():
        ftype = dtype.fields[name][0]
        if ftype.names:
            if not (isinstance(value, np.ndarray) and value.dtype == ftype and value.shape == (1,)):
                raise ValueError(f"record field {name}: a (1,) {ftype} record wanted")
            out[name] = value[0]
        elif np.shape(value) != ftype.shape:
            raise ValueError(f"record field {name}: shape {ftype.shape} wanted, got {np.shape(value)}")
        else:
            out[name] = value
    return out

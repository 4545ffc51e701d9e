"""The 5 kHz closed loop, compiled with numba (njit, cache=True, nogil, fastmath='contract' only).

``run`` advances the loop one control period T at a time, in the steps of docs/model.md, one
inlined helper each:

1. ``sense``: the true pose through the sensor geometry, noise and quantisation, and back to
   the measured pose m; ``travel`` and the vertical range are the sensor faults.
2. ``control``: six biquads on e = ref - m, the hover bias M g in z, and with feedforward the
   given feedforward wrench (run/runner.py: M a, and the commutation-lag term).
3. ``commutate``: T^-1 w -> [i_Q, i_D] = u / K_f -> inverse DQ at the commutation angle of the
   *measured* pose, or with options.commutation_predicted of the pose predicted for when the
   force acts, m + (m - m_prev)(D + 1/2) (``commutation``) -> Clarke inverse -> nine phase
   demands; ``drive``
   applies the DAC and the amplifier's clip and trips on over-current. The result goes into
   the delay line, a ring of D + 1 slots.
4. Delay: the coils get the slot written D periods ago (computation_delay_samples).
5. ``force``: the applied currents at the *true* pose (mid-step), Clarke -> Rot(gamma1 s) ->
   K_f e^(-gamma1 dgap) per motor (physics.laws.force), modal wrench T u, less the weight.
6. ``plant_step``: the exact ZOH of M q'' + K (q - home) = f over the (sub-)period.
7. ``motor_power``: sum i^2 R over each motor's three applied phases.
8. ``summarise`` every period and ``record`` every decimate-th one. ``fail`` writes the fault
   record (time, axis or motor, value, limit) of whichever step stopped the run.

Parameters, state and accumulators are named records (sim/records.py): ``c`` the controller,
``d`` the drive, ``p`` the plant, ``s`` the sensors, ``o`` the options.

The motor laws come from physics/laws.py, compiled inline here. numba reuses its cache of
this file by this file's own source only, so the cache is used only while physics/laws.py is
the version recorded in ``LAWS_SHA256`` (``tests/test_sim_kernel.py`` holds them together);
otherwise the loop is compiled afresh, with a warning, and stays correct.

Cheaper trigonometry (``sincos``, ``exp_small``): (cos, sin) of the commutation angle are
last period's rotated by the angle step (``commutation``), re-anchored on math.sin/cos every
ANCHOR_PERIODS periods and whenever the step exceeds BIG_STEP_RAD; the true angle in step 5
is the commutated one plus the small angle moved since, by angle addition; the gap
exponential is a series. docs/performance.md has what each saves.

In-position stop (a stepper's wait before an exposure, run/runner.py): with ips[0] = H > 0,
each period counts in ips[1] the periods in a row whose measured error |ref - m| is inside
ipw (6,) on every axis; the period that brings the count to H is completed and the loop
stops after it (ips[2] = 1). The count carries over from one call to the next.

Arithmetic: fastmath='contract' lets LLVM fuse a*b + c into one rounding (FMA); nothing is
reordered, so results stay deterministic on a given machine. The measurement noise is drawn
apart from the loop in blocks (noise.draw_block) and read here per period.

Modes (params.Mode): ideal = no noise, no quantisation; linear = ideal plus no gap law, no
commutation error, no saturation: exactly LTI.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from pathlib import Path

import numpy as np
from numba import njit

from maglevctl.physics import laws
from maglevctl.sim.records import (FAULT_NUMERIC, FAULT_OVERCURRENT, FAULT_TRAVEL, FAULT_VRANGE, PLANT_AXIS,
                                   PLANT_VBLOCK, WORK)

LAWS_SHA256 = "0f56827401b81bc6db2fb750b481529e5b6b871f50338a1444fb777582170556"
"""sha256 of physics/laws.py as this kernel was last compiled against (see module docstring)."""


def laws_sha256() -> str:
    return hashlib.sha256(Path(laws.__file__).read_bytes()).hexdigest()


CACHE = laws_sha256() == LAWS_SHA256
if not CACHE:
    warnings.warn("physics/laws.py is not the version sim/kernel.py records in LAWS_SHA256: the loop is "
                  "compiled without numba's cache (update LAWS_SHA256)", stacklevel=1)

lateral_x = njit(inline="always")(laws.lateral_x)
lateral_y = njit(inline="always")(laws.lateral_y)
height_at = njit(inline="always")(laws.height_at)
dq_commutate = njit(inline="always")(laws.commutate)
motor_force = njit(inline="always")(laws.force)
rotate = njit(inline="always")(laws.rotate)

# reciprocals of the series' denominators: a multiply instead of a divide (vdivsd has ~4x the
# reciprocal throughput of vmulsd). Differs from dividing by at most an ulp per term.
_R3, _R4, _R5, _R6, _R7, _R8 = 1.0 / 3.0, 1.0 / 4.0, 1.0 / 5.0, 1.0 / 6.0, 1.0 / 7.0, 1.0 / 8.0
_R12, _R20, _R30, _R42, _R56 = 1.0 / 12.0, 1.0 / 20.0, 1.0 / 30.0, 1.0 / 42.0, 1.0 / 56.0
ANCHOR_PERIODS = 256  # the commutation (cos, sin) are recomputed exactly this often
BIG_STEP_RAD = 0.05  # an angle step beyond this is recomputed exactly at once


@njit(inline="always", cache=CACHE)
def sincos(a):
    """(sin a, cos a): series for small |a| (the angles here are steps of at most a few mrad),
    else math. For |a| < 2^-8, sin to a^5 and cos to a^4: the first terms left out, a^7/5040
    < 3e-21 and a^6/720 < 5e-18, are far below half an ulp of the results. For |a| < 0.05,
    sin to a^7 and cos to a^8 (error < 1e-17)."""
    if abs(a) < 0.00390625:
        a2 = a * a
        return a * (1.0 - a2 * _R6 * (1.0 - a2 * _R20)), 1.0 - a2 * 0.5 * (1.0 - a2 * _R12)
    if abs(a) < 0.05:
        a2 = a * a
        s = a * (1.0 - a2 * _R6 * (1.0 - a2 * _R20 * (1.0 - a2 * _R42)))
        c = 1.0 - a2 * 0.5 * (1.0 - a2 * _R12 * (1.0 - a2 * _R30 * (1.0 - a2 * _R56)))
        return s, c
    return math.sin(a), math.cos(a)


@njit(inline="always", cache=CACHE)
def exp_small(x):
    """e^x: to x^5 for |x| < 2^-10 (x^6/720 < 2e-21, far below half an ulp of e^x), to x^8
    for |x| < 0.02 (error < 1e-19), else math.exp. x = -gamma1 dgap: 1e-3 is 8 um of gap."""
    if abs(x) < 0.0009765625:
        return 1.0 + x * (1.0 + x * 0.5 * (1.0 + x * _R3 * (1.0 + x * _R4 * (1.0 + x * _R5))))
    if abs(x) < 0.02:
        return 1.0 + x * (1.0 + x * 0.5 * (1.0 + x * _R3 * (1.0 + x * _R4 * (1.0 + x * _R5 * (
            1.0 + x * _R6 * (1.0 + x * _R7 * (1.0 + x * _R8)))))))
    return math.exp(x)


@njit(inline="always", cache=CACHE)
def quantise(v, q, inv_q):
    """v rounded to the nearest multiple of q (inv_q = 1 / q); rint, no division in the loop."""
    return np.rint(v * inv_q) * q


@njit(inline="always", cache=CACHE)
def electrical_angle(gamma1, motor_xy, lat_x, k, x, y, sphi, cphi):
    """gamma1 s_k: the electrical angle of motor k at planar pose (x, y, phi) (physics.laws)."""
    px, py = motor_xy[k, 0], motor_xy[k, 1]
    if lat_x[k]:
        return gamma1 * lateral_x(x, cphi, sphi, px, py)
    return gamma1 * lateral_y(y, cphi, sphi, px, py)


@njit(inline="always", cache=CACHE)
def fail(fault, code, g, axis, motor, value, limit):
    """Write the fault record: what stopped the run at global period g."""
    f = fault[0]
    f.code = code
    f.sample = g
    f.axis = axis
    f.motor = motor
    f.value = value
    f.limit = limit


@njit(inline="always", cache=CACHE)
def finite(x):
    """False if any state is inf or NaN (their sum is then NaN, and inf - inf is NaN too)."""
    z0 = 0.0
    for i in range(12):
        z0 += x[i]
    return z0 - z0 == 0.0


@njit(inline="always", cache=CACHE)
def sense(s, c, o, pose, nz, meas, rd):
    """1. Sensors: meas (6,) from the true pose (6,) plus noise nz (6,) in pose space, through
    the true sensor geometry S_l, S_v, the quantisation, and the controller's inverses. Leaves
    the vertical readings in rd (3,); returns the first vertical sensor out of range, or -1."""
    pl0 = pose[0] + nz[0]
    pl1 = pose[1] + nz[1]
    pl2 = pose[5] + nz[5]
    for j in range(3):
        v = s.lateral[j, 0] * pl0 + s.lateral[j, 1] * pl1 + s.lateral[j, 2] * pl2
        rd[j] = quantise(v, s.lateral_res, s.inv_lateral_res) if o.quantise_sensors else v
    for j in range(3):
        v = c.lateral_inv[j, 0] * rd[0] + c.lateral_inv[j, 1] * rd[1] + c.lateral_inv[j, 2] * rd[2]
        meas[0 if j == 0 else (1 if j == 1 else 5)] = v
    pv0 = pose[2] + nz[2]
    pv1 = pose[3] + nz[3]
    pv2 = pose[4] + nz[4]
    vfault = -1
    for j in range(3):
        v = s.vertical[j, 0] * pv0 + s.vertical[j, 1] * pv1 + s.vertical[j, 2] * pv2
        rd[j] = quantise(v, s.vertical_res, s.inv_vertical_res) if o.quantise_sensors else v
        if vfault < 0 and not (s.vertical_lo <= rd[j] <= s.vertical_hi):
            vfault = j
    for j in range(3):
        meas[2 + j] = c.vertical_inv[j, 0] * rd[0] + c.vertical_inv[j, 1] * rd[1] + c.vertical_inv[j, 2] * rd[2]
    return vfault


@njit(inline="always", cache=CACHE)
def travel(t, pose, meas):
    """(axis, value, limit) of the first of true or measured x, y outside the travel box, or
    axis -1: past it the beams leave the stick mirrors."""
    tf = -1
    tval = 0.0
    tlim = 0.0
    for i in range(2):
        lo = t.x_min if i == 0 else t.y_min
        hi = t.x_max if i == 0 else t.y_max
        for v in (pose[i], meas[i]):
            if tf < 0 and not (lo <= v <= hi):
                tf = i
                tval = v
                tlim = hi if v > hi else lo
    return tf, tval, tlim


@njit(inline="always", cache=CACHE)
def in_window(ref, n, meas, ipw):
    """The measured error |ref - m| of period n is inside ipw (6,) on every axis."""
    inside = True
    for i in range(6):
        if not abs(ref[n, i] - meas[i]) <= ipw[i]:
            inside = False
    return inside


@njit(inline="always", cache=CACHE)
def control(c, o, ref, ff, n, meas, st, w):
    """2. Controllers: w (6,) = C(z) (ref - m) per axis, plus M g in z (the DSP's hover bias at
    the nominal gap) and, with feedforward, the feedforward wrench ff[n] (N, N m)."""
    for i in range(6):
        ei = ref[n, i] - meas[i]
        ui = (c.biquad[i, 0] * ei + c.biquad[i, 1] * st.e_hist[i, 0] + c.biquad[i, 2] * st.e_hist[i, 1]
              - c.biquad[i, 3] * st.u_hist[i, 0] - c.biquad[i, 4] * st.u_hist[i, 1])
        st.e_hist[i, 1] = st.e_hist[i, 0]
        st.e_hist[i, 0] = ei
        st.u_hist[i, 1] = st.u_hist[i, 0]
        st.u_hist[i, 0] = ui
        w[i] = ui
    w[2] += c.hover_N
    if o.feedforward:
        for i in range(6):
            w[i] += ff[n, i]


@njit(inline="always", cache=CACHE)
def commutation(c, k, cx, cy, sphi, cphi, comm, anchor):
    """(cos, sin) of motor k's electrical angle at the planar pose (cx, cy, phi) commutated at,
    and comm (the last commutation) updated to it. Last period's cos and sin rotated by the
    small angle step are exact to a few ulp; they are recomputed with math.sin/cos when
    ``anchor`` is 0 (every ANCHOR_PERIODS periods) or the step exceeds BIG_STEP_RAD."""
    a = electrical_angle(c.gamma1, c.motor_xy, c.lateral_x, k, cx, cy, sphi, cphi)
    da = a - comm.angle[k]
    if anchor != 0 and abs(da) < BIG_STEP_RAD:
        sd, cd = sincos(da)
        ca, sa = rotate(comm.cos[k], comm.sin[k], cd, sd)
    else:
        sa = math.sin(a)
        ca = math.cos(a)
    comm.angle[k] = a
    comm.cos[k] = ca
    comm.sin[k] = sa
    return ca, sa


@njit(inline="always", cache=CACHE)
def commutate(c, d, o, w, meas, st, cmd, anchor, summ):
    """3. The phase currents for wrench w (6,), into the delay-line slot cmd: allocation T^-1
    (block diagonal: lateral forces from x, y, phi, vertical from z, theta, psi;
    params.check_allocation_blocks), [i_Q, i_D] = u / K_f, inverse DQ at the measured pose
    (or the one predicted for when the force acts: module docstring), Clarke inverse, then
    ``drive``. Returns (phase, value, limit) of the first phase that trips (phase -1: none)
    and whether any phase was clipped."""
    cx, cy, cphi_ = meas[0], meas[1], meas[5]
    if o.commutation_predicted:
        # the force of these currents acts D + 1/2 periods on: the pose then, moving on at
        # the velocity of the last period
        lead = o.delay + 0.5
        cx = meas[0] + (meas[0] - st.meas_prev[0]) * lead
        cy = meas[1] + (meas[1] - st.meas_prev[1]) * lead
        cphi_ = meas[5] + (meas[5] - st.meas_prev[5]) * lead
    for i in range(6):
        st.meas_prev[i] = meas[i]
    sphi, cphi = sincos(cphi_)
    T = c.allocation_inv
    ofault = -1
    oval = 0.0
    olim = 0.0
    any_clip = False
    for k in range(3):
        fq = T[k, 0] * w[0] + T[k, 1] * w[1] + T[k, 5] * w[5]
        fd = T[3 + k, 2] * w[2] + T[3 + k, 3] * w[3] + T[3 + k, 4] * w[4]
        iq = fq * c.inv_force_constant
        idd = fd * c.inv_force_constant
        ca, sa = commutation(c, k, cx, cy, sphi, cphi, st.comm, anchor)
        cmd.comm.angle[k] = st.comm.angle[k]
        cmd.comm.cos[k] = ca
        cmd.comm.sin[k] = sa
        ia, ib = dq_commutate(ca, sa, iq, idd)
        for j in range(3):
            pi = 3 * k + j
            cur, clipped, value, limit = drive(d, o, c.clarke_inv[j, 0] * ia + c.clarke_inv[j, 1] * ib, pi, st, summ)
            any_clip = any_clip or clipped
            if ofault < 0 and limit != 0.0:
                ofault = pi
                oval = value
                olim = limit
            cmd.phase[pi] = cur
    return ofault, oval, olim, any_clip


@njit(inline="always", cache=CACHE)
def drive(d, o, demand, pi, st, summ):
    """3. Phase pi's demand (A) through the DAC and the amplifier: (applied current, clipped,
    value, limit), limit 0.0 unless the phase trips: beyond trip_current, or clipped again
    after trip_periods in a row (the value is then the DAC's output). Counts clipped
    phase-periods in summ."""
    i = demand
    value = 0.0
    limit = 0.0
    if abs(i) > d.trip_current:
        value = i
        limit = d.trip_current
    if o.quantise_dac:
        i = quantise(i, d.dac_quantum, d.inv_dac_quantum)
    clipped = False
    if o.saturation:
        if abs(i) > d.max_current:
            if limit == 0.0 and st.clipped[pi] >= d.trip_periods:
                value = i
                limit = d.max_current
            i = d.max_current if i > 0 else -d.max_current
            st.clipped[pi] += 1
            summ.clipped_phases += 1.0
            clipped = True
        else:
            st.clipped[pi] = 0
    return i, clipped, value, limit


@njit(inline="always", cache=CACHE)
def force(p, o, pose, ph, comm, dist, u, f):
    """5. f (6,): the modal wrench less the weight that phase currents ph (9,), commutated at
    ``comm``, produce at the true pose (6,), plus the disturbance dist (6,) from outside the
    loop; u (6,) the motor forces [f_Ay, f_By, f_Cx, f_Az, f_Bz, f_Cz]. The true angle is the
    commutated one plus the small angle moved since."""
    sphi_t, cphi_t = sincos(pose[5])
    for k in range(3):
        ia = p.clarke[0, 0] * ph[3 * k] + p.clarke[0, 1] * ph[3 * k + 1] + p.clarke[0, 2] * ph[3 * k + 2]
        ib = p.clarke[1, 0] * ph[3 * k] + p.clarke[1, 1] * ph[3 * k + 1] + p.clarke[1, 2] * ph[3 * k + 2]
        co = comm.cos[k]
        so = comm.sin[k]
        if o.commutation_error:
            at = electrical_angle(p.gamma1, p.motor_xy, p.lateral_x, k, pose[0], pose[1], sphi_t, cphi_t)
            sd, cd = sincos(at - comm.angle[k])
            ct, st = rotate(co, so, cd, sd)
        else:
            ct = co
            st = so
        kk = p.force_constant
        if o.gap_law:
            dgap = height_at(pose[2], pose[3], pose[4], p.motor_xy[k, 0], p.motor_xy[k, 1]) - p.z_home
            kk = p.force_constant * exp_small(-p.gamma1 * dgap)
        u[k], u[3 + k] = motor_force(kk, ct, st, ia, ib)
    T = p.allocation
    for i in (0, 1, 5):
        f[i] = T[i, 0] * u[0] + T[i, 1] * u[1] + T[i, 2] * u[2]
    for i in (2, 3, 4):
        f[i] = T[i, 3] * u[3] + T[i, 4] * u[4] + T[i, 5] * u[5]
    f[2] -= p.weight_N
    if o.disturbance:
        for i in range(6):
            f[i] += dist[i]


@njit(inline="always", cache=CACHE)
def plant_step(p, x, f, xn):
    """6. x (12,) [q - home, q'] one ZOH step on under the wrench f (6,) held: x = Ad x + Bd f,
    with the exact zeros of Ad, Bd left out (p.structure; xn (12,) scratch)."""
    Ad = p.Ad
    Bd = p.Bd
    if p.structure == PLANT_AXIS:
        for i in range(6):
            q = x[i]
            v = x[6 + i]
            x[i] = Ad[i, i] * q + Ad[i, 6 + i] * v + Bd[i, i] * f[i]
            x[6 + i] = Ad[6 + i, i] * q + Ad[6 + i, 6 + i] * v + Bd[6 + i, i] * f[i]
    elif p.structure == PLANT_VBLOCK:
        # lateral x, y, phi: 2x2 per axis; vertical [z, theta, psi, z', theta', psi']: one 6x6
        # block (the gap law's spring couples them). The terms are summed in the dense order
        # with the exact zeros left out, so this equals the 12x12 path.
        for i in (0, 1, 5):
            q = x[i]
            v = x[6 + i]
            x[i] = Ad[i, i] * q + Ad[i, 6 + i] * v + Bd[i, i] * f[i]
            x[6 + i] = Ad[6 + i, i] * q + Ad[6 + i, 6 + i] * v + Bd[6 + i, i] * f[i]
        v0, v1, v2, v3, v4, v5 = x[2], x[3], x[4], x[8], x[9], x[10]
        f2, f3, f4 = f[2], f[3], f[4]
        for i in (2, 3, 4, 8, 9, 10):
            x[i] = (Ad[i, 2] * v0 + Ad[i, 3] * v1 + Ad[i, 4] * v2 + Ad[i, 8] * v3
                    + Ad[i, 9] * v4 + Ad[i, 10] * v5
                    + Bd[i, 2] * f2 + Bd[i, 3] * f3 + Bd[i, 4] * f4)
    else:
        for i in range(12):
            v = 0.0
            for j in range(12):
                v += Ad[i, j] * x[j]
            for j in range(6):
                v += Bd[i, j] * f[j]
            xn[i] = v
        for i in range(12):
            x[i] = xn[i]


@njit(inline="always", cache=CACHE)
def motor_power(R, ph, k):
    """7. Coil power (W) of motor k: i^2 R over its three applied phase currents. Summed from
    the last phase: the order (and so the fused multiply-adds) of the loop's earlier code
    shape, which LLVM had put that way, kept so the saved reports stay bit-identical."""
    c = ph[3 * k + 2]
    b = ph[3 * k + 1]
    a = ph[3 * k]
    return R * (c * c + (b * b + a * a))


@njit(inline="always", cache=CACHE)
def summarise(o, summ, ref, n, meas, tp, ph, pw, pm0, pm1, pm2):
    """8. Fold period n into the summary: errors (unless the caller reduces them itself),
    power, phase peaks and sums of i^2, motor peaks."""
    if o.error_summary:
        for i in range(6):
            em = meas[i] - ref[n, i]
            summ.err_sq[i] += em * em
            if abs(em) > summ.err_max[i]:
                summ.err_max[i] = abs(em)
            et = tp[i] - ref[n, i]
            summ.true_err_sq[i] += et * et
            if abs(et) > summ.true_err_max[i]:
                summ.true_err_max[i] = abs(et)
    summ.power_sum += pw
    if pw > summ.power_peak:
        summ.power_peak = pw
    for j in range(9):
        if abs(ph[j]) > summ.phase_peak[j]:
            summ.phase_peak[j] = abs(ph[j])
        summ.phase_sq[j] += ph[j] * ph[j]
    if pm0 > summ.motor_peak[0]:
        summ.motor_peak[0] = pm0
    if pm1 > summ.motor_peak[1]:
        summ.motor_peak[1] = pm1
    if pm2 > summ.motor_peak[2]:
        summ.motor_peak[2] = pm2


@njit(inline="always", cache=CACHE)
def record(trace, ri, t, meas, tp, w, ph, pw, pm0, pm1, pm2):
    """8. Row ri of the trace: measured, true and power always; t, control, phase currents
    and motor power when those arrays have rows (Simulator(record="all"))."""
    for i in range(6):
        trace.measured[ri, i] = meas[i]
        trace.true[ri, i] = tp[i]
    trace.power[ri] = pw
    if trace.t.shape[0] > 0:
        trace.t[ri] = t
    if trace.control.shape[0] > 0:
        for i in range(6):
            trace.control[ri, i] = w[i]
    if trace.phase_currents.shape[0] > 0:
        for j in range(9):
            trace.phase_currents[ri, j] = ph[j]
    if trace.motor_power.shape[0] > 0:
        trace.motor_power[ri, 0] = pm0
        trace.motor_power[ri, 1] = pm1
        trace.motor_power[ri, 2] = pm2


@njit(cache=CACHE, nogil=True, fastmath={'contract'})
def run(ref, ff, noise, params, state, line, trace, summary, fault, ipw, ips):
    """Advance the loop over ref (n, 6) absolute poses (ff (n, 6) the feedforward wrench, or
    (1, 6) without feedforward).

    params: (1,) records.PARAMS, read only. state: (1,) records.STATE and line: (D + 1,)
    records.SLOT, the computation-delay ring, both advanced in place. noise (n, 6): the
    measurement noise of each period in pose space (noise.draw_block; not read without noise,
    and may then have no rows). trace: a Trace of arrays with one row per recorded period;
    summary (1,) records.SUMMARY accumulates; fault (1,) records.FAULT is written on a fault.
    noise (n, 12): columns 0-5 the sensor noise in pose space, 6-11 the force disturbance on
    the platen (N, N m) (sim/noise.py; not read with neither on, and may then have no rows).
    ipw (6,) and ips (3,) int64: the in-position stop (module docstring; ips[0] = 0: off).
    Returns the number of periods completed (== n unless a fault or the in-position stop
    ended the run).
    """
    c, d, p, s, o = params[0].controller, params[0].drive, params[0].plant, params[0].sensors, params[0].options
    st = state[0]
    summ = summary[0]
    x = st.x
    R = p.resistance
    n = ref.shape[0]
    nslot = line.shape[0]
    wk = np.zeros(1, WORK)[0]
    pose, tp, meas, nz, rd, dist = wk.pose, wk.true_pose, wk.meas, wk.noise, wk.readings, wk.dist
    w, u, f, xn, ph = wk.wrench, wk.u, wk.f, wk.x_next, wk.phase
    g = st.step
    slot = g % nslot  # ring slot written this period
    rslot = (g + 1) % nslot  # slot read: written D periods ago
    dcnt = g % o.decimate  # record when 0
    anchor = g % ANCHOR_PERIODS  # exact commutation trig when 0
    ip_hold = ips[0]
    ip_count = ips[1]
    ri = 0
    done = 0
    for n_i in range(n):
        if not finite(x):
            fail(fault, FAULT_NUMERIC, g, -1, -1, math.nan, 0.0)
            break
        for i in range(6):
            pose[i] = p.home[i] + x[i]
            tp[i] = pose[i]
        # ---- 1. sensors ------------------------------------------------------------------
        if o.noise:
            for i in range(6):
                nz[i] = noise[n_i, i]
        if o.disturbance:
            for i in range(6):
                dist[i] = noise[n_i, 6 + i]
        vfault = sense(s, c, o, pose, nz, meas, rd)
        tf, tval, tlim = travel(params[0].travel, pose, meas)
        if tf >= 0:
            fail(fault, FAULT_TRAVEL, g, tf, -1, tval, tlim)
            break
        if vfault >= 0:
            v = rd[vfault]
            fail(fault, FAULT_VRANGE, g, 2, vfault, v, s.vertical_hi if v > s.vertical_hi else s.vertical_lo)
            break
        if ip_hold > 0:
            ip_count = ip_count + 1 if in_window(ref, n_i, meas, ipw) else 0
        # ---- 2. controllers ----------------------------------------------------------------
        control(c, o, ref, ff, n_i, meas, st, w)
        # ---- 3. commutation at the measured pose, DAC, clip: into the delay line ----------
        ofault, oval, olim, any_clip = commutate(c, d, o, w, meas, st, line[slot], anchor, summ)
        if ofault >= 0:
            fail(fault, FAULT_OVERCURRENT, g, -1, ofault // 3, oval, olim)
            break
        if any_clip:
            summ.clipped_periods += 1.0
        # ---- 4. delay: the coils get the currents of D periods ago --------------------------
        applied = line[rslot]
        for j in range(9):
            ph[j] = applied.phase[j]
        # ---- 5., 6. force at the true mid-step pose, ZOH plant step (S sub-steps) ----------
        for sub in range(o.substeps):
            # the platen moves up to 5 um per period; the force at the start of the step would
            # bias the commutation by half a step of motion (tests/test_sim_substeps.py)
            for i in range(6):
                pose[i] = p.home[i] + x[i] + p.half_step_s * x[6 + i]
            force(p, o, pose, ph, applied.comm, dist, u, f)
            plant_step(p, x, f, xn)
        # ---- 7. power ----------------------------------------------------------------------
        pm0 = motor_power(R, ph, 0)
        pm1 = motor_power(R, ph, 1)
        pm2 = motor_power(R, ph, 2)
        pw = pm0 + pm1 + pm2
        # ---- 8. summaries (every period) and the trace (every decimate-th) -----------------
        summarise(o, summ, ref, n_i, meas, tp, ph, pw, pm0, pm1, pm2)
        if dcnt == 0:
            record(trace, ri, g * o.period_s, meas, tp, w, ph, pw, pm0, pm1, pm2)
            ri += 1
        g += 1
        done += 1
        slot = rslot
        rslot = rslot + 1 if rslot + 1 < nslot else 0
        dcnt = dcnt + 1 if dcnt + 1 < o.decimate else 0
        anchor = anchor + 1 if anchor < ANCHOR_PERIODS - 1 else 0
        if ip_hold > 0 and ip_count >= ip_hold:
            ips[2] = 1
            break
    st.step = g
    ips[1] = ip_count
    return done

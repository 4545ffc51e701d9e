"""The 5 kHz closed loop, compiled with numba (njit, cache=True, nogil, fastmath='contract' only).

One control period T (200 us) at global sample g, true state x = [q - home, q'] (12,):

1. Sensors. The true pose q gives interferometer readings S_l [x, y, phi] and vertical
   readings S_v [z, theta, psi] (stage.geometry). Noise (noise.py) is added in pose space and
   mapped through the same matrices; each reading is quantised to its resolution; the
   inverse geometry gives the measured pose m. Faults: true or measured x, y outside
   limits.x/y; a vertical reading outside sensors.vertical_range_m; a non-finite state.
2. Control. Six biquads on e = ref - m give the modal wrench; plus M g in z (the DSP's hover
   bias at the nominal gap) and, with feedforward, M ref_acc (the full mass matrix).
3. Currents. u = T^-1 w -> [i_Q, i_D] = u / K_f -> inverse DQ at the commutation angle of
   the MEASURED pose -> Clarke inverse -> 9 phase demands. (cos, sin) of that angle are
   last period's rotated by the angle step (series), re-anchored on math.sin/cos every 256
   periods and whenever the step exceeds 0.05 rad: a few ulp from libm, 6 libm calls saved. A demand beyond trip_current_A is
   an over-current fault. 12-bit DAC rounding, clipping to +-max_current_A (counted; a phase
   clipped for more than trip_saturated_s is an over-current fault).
4. Delay. The phase currents (with the angle they were commutated at) enter a ring buffer
   of computation_delay_samples + 1 slots; the coils get the currents computed D samples ago.
5. Force. From the applied phase currents at the TRUE pose (taken mid-period, q + q' T/2,
   so the commutation is not biased by half a period of motion): Clarke -> Rot(gamma1 s_true) ->
   K_f e^(-gamma1 dgap) per motor (motor.phases_to_forces), modal wrench T u, minus M g.
   cos/sin of the true angle come from the stored commutation angle by angle addition with
   a small-angle series (exact to rounding for |delta| < 0.05 rad, math.cos/sin beyond).
6. Plant. Exact ZOH over T of M q'' + K (q - home) = f. Decoupled axes (no gap law, no
   products of inertia) are 2x2 each; with the gap law's spring taken out of K, z, theta, psi
   couple into one 6x6 block while x, y, phi stay 2x2 (PLANT_VBLOCK, params.plant_structure);
   with mass.use_products the dense 12x12 step. With ``substeps`` S > 1 the period is
   split in S ZOH steps and the force (step 5) is recomputed at each, currents held: the
   test of this against S = 1 measures what the one-evaluation-per-period choice costs.
7. Power sum(i^2 R) over the 9 applied phase currents; per motor.
8. Record every ``decimate``-th global sample; update summaries for every sample. The
   recording arrays t, control, phase currents and motor power may have no rows: then they
   are not written (Simulator(record="pose")); measured, true and power always are.

In-position stop (a stepper's wait before an exposure, run/runner.py): with ips[0] = H > 0,
each period counts in ips[1] the periods in a row whose measured error |ref - m| is inside
ipw (6,) on every axis; the period that brings the count to H is completed and the loop
stops after it (ips[2] = 1). The count carries over from one call to the next.

Arithmetic: fastmath='contract' lets LLVM fuse a*b + c into one rounding (FMA); nothing is
reordered, so results stay deterministic on a given machine, and the only change from plain
IEEE evaluation is the one rounding fewer per fused pair. It made the loop about 14 % faster
(benchmarks/bench_sim.py). The measurement noise is drawn apart from the loop in blocks
(noise.draw_block) and read here per period: it does not depend on the loop's state.

Mode flags (params.pack): noise, sensor quantisation, DAC quantisation, gap dependence,
commutation error (true vs commutated angle), saturation. ideal = no noise, no quantisation;
linear = ideal plus no gap dependence, no commutation error, no saturation: exactly LTI.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


# scalar parameters sc[...]
S_T, S_KF, S_GAMMA1, S_ZHOME, S_R, S_DACQ, S_IMAX, S_ITRIP = 0, 1, 2, 3, 4, 5, 6, 7
S_LATRES, S_VERTRES, S_VLO, S_VHI, S_XMIN, S_XMAX, S_YMIN, S_YMAX = 8, 9, 10, 11, 12, 13, 14, 15
S_PHI1, S_PHI2, S_NOISESV, S_MG, S_NOISEB1, S_NOISEB2 = 16, 17, 18, 19, 20, 21  # noise: KernelParams.noise_args
N_SC = 22
# integer flags fl[...]
F_NOISE, F_QSENS, F_QDAC, F_GAPDEP, F_COMMERR, F_SAT = 0, 1, 2, 3, 4, 5
F_DELAY, F_SUBSTEPS, F_PLANT, F_TRIPSAT, F_FF, F_DECIMATE, F_ERRSUMM = 6, 7, 8, 9, 10, 11, 12
N_FL = 13
# plant structure fl[F_PLANT]: decoupled axes, vertical 6x6 block + lateral 2x2, dense 12x12
PLANT_AXIS, PLANT_VBLOCK, PLANT_DENSE = 0, 1, 2
# summary accumulators summ[...]
U_ERRMAX, U_ERRSQ, U_TERRMAX, U_TERRSQ = 0, 6, 12, 18
U_PSUM, U_PPEAK, U_PHPEAK, U_DACSAT, U_CURSAT = 24, 25, 26, 35, 36
U_PHSQ, U_MPEAK = 37, 46  # per phase sum of i^2 (sample by sample), per motor peak power
N_SUMM = 49
# fault record fault[...]: code (0 none), sample, axis index, motor index, value, limit
FAULT_TRAVEL, FAULT_VRANGE, FAULT_OVERCURRENT, FAULT_NUMERIC = 1, 2, 3, 4
N_FAULT = 6
# delay-buffer slot layout: 9 phases, 3 angles, 3 cos, 3 sin
DB_PH, DB_A, DB_C, DB_S, DB_W = 0, 9, 12, 15, 18


# reciprocals of the series' denominators: a multiply instead of a divide (vdivsd has ~4x the
# reciprocal throughput of vmulsd, and these series run 11 times a period: 66 divides were a
# quarter of the loop's time). Differs from dividing by at most an ulp per term.
_R3, _R4, _R5, _R6, _R7, _R8 = 1.0 / 3.0, 1.0 / 4.0, 1.0 / 5.0, 1.0 / 6.0, 1.0 / 7.0, 1.0 / 8.0
_R12, _R20, _R30, _R42, _R56 = 1.0 / 12.0, 1.0 / 20.0, 1.0 / 30.0, 1.0 / 42.0, 1.0 / 56.0


@njit(inline="always", cache=True)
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


@njit(inline="always", cache=True)
def exp_small(x):
    """e^x: to x^5 for |x| < 2^-10 (x^6/720 < 2e-21, far below half an ulp of e^x), to x^8
    for |x| < 0.02 (error < 1e-19), else math.exp. x = -gamma1 dgap: 1e-3 is 8 um of gap."""
    if abs(x) < 0.0009765625:
        return 1.0 + x * (1.0 + x * 0.5 * (1.0 + x * _R3 * (1.0 + x * _R4 * (1.0 + x * _R5))))
    if abs(x) < 0.02:
        return 1.0 + x * (1.0 + x * 0.5 * (1.0 + x * _R3 * (1.0 + x * _R4 * (1.0 + x * _R5 * (
            1.0 + x * _R6 * (1.0 + x * _R7 * (1.0 + x * _R8)))))))
    return math.exp(x)


@njit(inline="always", cache=True)
def comm_angle(k, x, y, sphi, cphi, mxy, latx, gamma1):
    """Electrical angle gamma1 s_k of motor k at planar pose (x, y, phi)."""
    px, py = mxy[k, 0], mxy[k, 1]
    if latx[k]:
        return gamma1 * (x + cphi * px - sphi * py)
    return gamma1 * (y + sphi * px + cphi * py)


@njit(inline="always", cache=True)
def quantise(v, q, inv_q):
    """v rounded to the nearest multiple of q (inv_q = 1 / q); rint, no division in the loop."""
    return np.rint(v * inv_q) * q


@njit(cache=True)
def command_phases(w, pose, sc, Tinv, mxy, latx, Cinv, slot):
    """Phase demands (slot[0:9]) and commutation angle/cos/sin (slot[9:18]) for wrench w (6,)
    commutated at ``pose`` (6,) (absolute). Used for the hover fill of the delay buffer."""
    sphi, cphi = sincos(pose[5])
    kf = sc[S_KF]
    for k in range(3):
        fq = 0.0
        fd = 0.0
        for j in range(6):
            fq += Tinv[k, j] * w[j]
            fd += Tinv[3 + k, j] * w[j]
        iq = fq / kf
        idd = fd / kf
        a = comm_angle(k, pose[0], pose[1], sphi, cphi, mxy, latx, sc[S_GAMMA1])
        s, c = math.sin(a), math.cos(a)
        ia = c * iq - s * idd
        ib = s * iq + c * idd
        for j in range(3):
            slot[DB_PH + 3 * k + j] = Cinv[j, 0] * ia + Cinv[j, 1] * ib
        slot[DB_A + k] = a
        slot[DB_C + k] = c
        slot[DB_S + k] = s


@njit(cache=True, nogil=True, fastmath={'contract'})
def run(ref, acc, sc, fl, bq, Tm, Tinv, Mm, mxy, latx, Sl, Sl_inv, Sv, Sv_inv, Cinv, Pcl,
        Ad, Bd, home,
        xs, ce, cu, dbuf, cm, satc, step, nzs,
        r_t, r_meas, r_true, r_ctrl, r_ph, r_pw, r_mpw, summ, fault, ipw, ips):
    """Advance the loop over ref (n, 6) (acc (n, 6) or (1, 6) when fl[F_FF] == 0).

    State arrays (xs (12,), ce/cu (6, 2) controller e/u history, dbuf (D+1, 18) delay ring,
    cm (3, 3) last commutation [angle, cos, sin] per motor,
    satc (9,) int64 saturation run lengths, step (1,) int64 global sample index) are
    advanced in place. nzs (n, 6) is the measurement noise of each period in pose space
    (noise.draw_block; not read when fl[F_NOISE] == 0, and may then have no rows). Recording arrays r_* have
    one row per recorded sample; summ (N_SUMM,) accumulates; fault (N_FAULT,) is filled on a
    fault. ipw (6,) and ips (3,) int64: the in-position stop (module docstring; ips[0] = 0:
    off). Returns the number of periods completed (== n unless a fault or the in-position
    stop ended the run).
    """
    n = ref.shape[0]
    # the parameter matrices as flat views (shapes fixed by params.pack): each access is a
    # load at a constant offset, with no stride arithmetic to keep in registers (5 % faster)
    Ad_f = Ad.reshape(-1)
    Bd_f = Bd.reshape(-1)
    bq_f = bq.reshape(-1)
    Sl_inv_f = Sl_inv.reshape(-1)
    Sv_inv_f = Sv_inv.reshape(-1)
    Sl_f = Sl.reshape(-1)
    Sv_f = Sv.reshape(-1)
    Tinv_f = Tinv.reshape(-1)
    Tm_f = Tm.reshape(-1)
    Cinv_f = Cinv.reshape(-1)
    Pcl_f = Pcl.reshape(-1)
    mxy_f = mxy.reshape(-1)
    Mm_f = Mm.reshape(-1)
    T = sc[S_T]
    kf = sc[S_KF]
    gamma1 = sc[S_GAMMA1]
    R = sc[S_R]
    dq = sc[S_DACQ]
    imax = sc[S_IMAX]
    itrip = sc[S_ITRIP]
    lres = sc[S_LATRES]
    vres = sc[S_VERTRES]
    mg = sc[S_MG]
    use_noise = fl[F_NOISE] != 0
    qsens = fl[F_QSENS] != 0
    qdac = fl[F_QDAC] != 0
    gapdep = fl[F_GAPDEP] != 0
    commerr = fl[F_COMMERR] != 0
    sat = fl[F_SAT] != 0
    D = fl[F_DELAY]
    nsub = fl[F_SUBSTEPS]
    plant = fl[F_PLANT]
    tripsat = fl[F_TRIPSAT]
    ff = fl[F_FF] != 0
    dec = fl[F_DECIMATE]
    errsumm = fl[F_ERRSUMM] != 0
    nslot = D + 1
    hdt = 0.5 * T / nsub
    ikf = 1.0 / kf
    ilres = 1.0 / lres if lres > 0 else 0.0
    ivres = 1.0 / vres if vres > 0 else 0.0
    idq = 1.0 / dq

    rec_t = r_t.shape[0] > 0
    rec_ctrl = r_ctrl.shape[0] > 0
    rec_ph = r_ph.shape[0] > 0
    rec_mpw = r_mpw.shape[0] > 0
    pose = np.empty(6)  # true pose (absolute), updated per substep
    tp = np.empty(6)  # true pose at the sample instant
    meas = np.empty(6)
    nz = np.zeros(6)  # noise sample per axis
    rd = np.empty(3)
    w = np.empty(6)
    u = np.empty(6)
    f = np.empty(6)
    xn = np.empty(12)
    ph = np.empty(9)
    g = step[0]
    slot = g % nslot  # ring slot written this period
    rslot = (g + 1) % nslot  # slot read: written D periods ago
    dcnt = g % dec  # record when 0
    anchor = g % 256  # exact commutation trig when 0
    ip_hold = ips[0]
    ip_count = ips[1]
    ri = 0
    done = 0
    for n_i in range(n):
        # ---- 1. true pose, numeric and travel checks ----------------------------------------
        z0 = 0.0
        for i in range(12):
            z0 += xs[i]
        if z0 - z0 != 0.0:  # NaN if any state is inf or NaN (inf - inf is NaN too)
            fault[0] = FAULT_NUMERIC
            fault[1] = g
            fault[2] = -1
            fault[3] = -1
            fault[4] = math.nan
            fault[5] = 0.0
            break
        for i in range(6):
            pose[i] = home[i] + xs[i]
            tp[i] = pose[i]
        # ---- sensors --------------------------------------------------------------------------
        if use_noise:
            for i in range(6):
                nz[i] = nzs[n_i, i]
        # lateral: [x, y, phi] = indices 0, 1, 5
        pl0 = pose[0] + nz[0]
        pl1 = pose[1] + nz[1]
        pl2 = pose[5] + nz[5]
        for j in range(3):
            v = Sl_f[3 * (j) + 0] * pl0 + Sl_f[3 * (j) + 1] * pl1 + Sl_f[3 * (j) + 2] * pl2
            rd[j] = quantise(v, lres, ilres) if qsens else v
        for j in range(3):
            v = Sl_inv_f[3 * (j) + 0] * rd[0] + Sl_inv_f[3 * (j) + 1] * rd[1] + Sl_inv_f[3 * (j) + 2] * rd[2]
            meas[0 if j == 0 else (1 if j == 1 else 5)] = v
        pv0 = pose[2] + nz[2]
        pv1 = pose[3] + nz[3]
        pv2 = pose[4] + nz[4]
        vfault = -1
        for j in range(3):
            v = Sv_f[3 * (j) + 0] * pv0 + Sv_f[3 * (j) + 1] * pv1 + Sv_f[3 * (j) + 2] * pv2
            rd[j] = quantise(v, vres, ivres) if qsens else v
            if vfault < 0 and not (sc[S_VLO] <= rd[j] <= sc[S_VHI]):
                vfault = j
        for j in range(3):
            meas[2 + j] = Sv_inv_f[3 * (j) + 0] * rd[0] + Sv_inv_f[3 * (j) + 1] * rd[1] + Sv_inv_f[3 * (j) + 2] * rd[2]
        tf = -1
        tval = 0.0
        tlim = 0.0
        for i in range(2):
            lo = sc[S_XMIN] if i == 0 else sc[S_YMIN]
            hi = sc[S_XMAX] if i == 0 else sc[S_YMAX]
            for v in (pose[i], meas[i]):
                if tf < 0 and not (lo <= v <= hi):
                    tf = i
                    tval = v
                    tlim = hi if v > hi else lo
        if tf >= 0:
            fault[0] = FAULT_TRAVEL
            fault[1] = g
            fault[2] = tf
            fault[3] = -1
            fault[4] = tval
            fault[5] = tlim
            break
        if vfault >= 0:
            fault[0] = FAULT_VRANGE
            fault[1] = g
            fault[2] = 2
            fault[3] = vfault
            fault[4] = rd[vfault]
            fault[5] = sc[S_VHI] if rd[vfault] > sc[S_VHI] else sc[S_VLO]
            break
        if ip_hold > 0:  # in position: the measured error inside the window on every axis
            inside = True
            for i in range(6):
                if not abs(ref[n_i, i] - meas[i]) <= ipw[i]:
                    inside = False
            ip_count = ip_count + 1 if inside else 0
        # ---- 2. controllers + hover bias + feedforward ---------------------------------------
        for i in range(6):
            ei = ref[n_i, i] - meas[i]
            ui = (bq_f[5 * (i) + 0] * ei + bq_f[5 * (i) + 1] * ce[i, 0] + bq_f[5 * (i) + 2] * ce[i, 1]
                  - bq_f[5 * (i) + 3] * cu[i, 0] - bq_f[5 * (i) + 4] * cu[i, 1])
            ce[i, 1] = ce[i, 0]
            ce[i, 0] = ei
            cu[i, 1] = cu[i, 0]
            cu[i, 0] = ui
            w[i] = ui
        w[2] += mg
        if ff:
            for i in range(6):
                a_i = 0.0
                for j in range(6):
                    a_i += Mm_f[6 * (i) + j] * acc[n_i, j]
                w[i] += a_i
        # ---- 3. allocation -> DQ -> phases at the measured pose -> DAC -> saturation ---------
        sphi, cphi = sincos(meas[5])
        ofault = -1
        oval = 0.0
        olim = 0.0
        any_clip = False
        for k in range(3):
            # T is block diagonal (lateral forces -> x, y, phi; vertical -> z, theta, psi,
            # params.check_allocation_blocks): the 3x3 blocks, dense order minus exact zeros
            fq = Tinv_f[6 * (k) + 0] * w[0] + Tinv_f[6 * (k) + 1] * w[1] + Tinv_f[6 * (k) + 5] * w[5]
            fd = Tinv_f[6 * (3 + k) + 2] * w[2] + Tinv_f[6 * (3 + k) + 3] * w[3] + Tinv_f[6 * (3 + k) + 4] * w[4]
            iq = fq * ikf
            idd = fd * ikf
            a = comm_angle(k, meas[0], meas[1], sphi, cphi, mxy, latx, gamma1)
            da = a - cm[k, 0]
            if anchor != 0 and abs(da) < 0.05:
                # rotate last period's (cos, sin) by the small angle step: exact to a few
                # ulp, re-anchored on math.sin/cos every 256 periods (saves 6 libm calls)
                sd, cd = sincos(da)
                ca = cm[k, 1] * cd - cm[k, 2] * sd
                sa = cm[k, 2] * cd + cm[k, 1] * sd
            else:
                sa = math.sin(a)
                ca = math.cos(a)
            cm[k, 0] = a
            cm[k, 1] = ca
            cm[k, 2] = sa
            ia = ca * iq - sa * idd
            ib = sa * iq + ca * idd
            dbuf[slot, DB_A + k] = a
            dbuf[slot, DB_C + k] = ca
            dbuf[slot, DB_S + k] = sa
            for j in range(3):
                p = Cinv_f[2 * (j) + 0] * ia + Cinv_f[2 * (j) + 1] * ib
                pi = 3 * k + j
                if ofault < 0 and abs(p) > itrip:
                    ofault = pi
                    oval = p
                    olim = itrip
                if qdac:
                    p = quantise(p, dq, idq)
                if sat:
                    if abs(p) > imax:
                        if ofault < 0 and satc[pi] >= tripsat:
                            ofault = pi
                            oval = p
                            olim = imax
                        p = imax if p > 0 else -imax
                        satc[pi] += 1
                        any_clip = True
                        summ[U_CURSAT] += 1.0
                    else:
                        satc[pi] = 0
                dbuf[slot, DB_PH + pi] = p
        if ofault >= 0:
            fault[0] = FAULT_OVERCURRENT
            fault[1] = g
            fault[2] = -1
            fault[3] = ofault // 3
            fault[4] = oval
            fault[5] = olim
            break
        if any_clip:
            summ[U_DACSAT] += 1.0
        # ---- 4. delay: the coils get the currents of D samples ago ---------------------------
        for j in range(9):
            ph[j] = dbuf[rslot, DB_PH + j]
        # ---- 5./6. force at the true pose, ZOH plant (S substeps) ----------------------------
        for sub in range(nsub):
            # force at the mid-(sub)period pose: the platen moves up to 5 um per period, and
            # evaluating at its start biased the commutation by half a period of motion
            # (84 nm of y error at 31 mm/s against 10 sub-steps; see tests/test_sim_substeps.py)
            for i in range(6):
                pose[i] = home[i] + xs[i] + hdt * xs[6 + i]
            sphi_t, cphi_t = sincos(pose[5])
            for k in range(3):
                ia = Pcl_f[3 * (0) + 0] * ph[3 * k] + Pcl_f[3 * (0) + 1] * ph[3 * k + 1] + Pcl_f[3 * (0) + 2] * ph[3 * k + 2]
                ib = Pcl_f[3 * (1) + 0] * ph[3 * k] + Pcl_f[3 * (1) + 1] * ph[3 * k + 1] + Pcl_f[3 * (1) + 2] * ph[3 * k + 2]
                co = dbuf[rslot, DB_C + k]
                so = dbuf[rslot, DB_S + k]
                if commerr:
                    at = comm_angle(k, pose[0], pose[1], sphi_t, cphi_t, mxy, latx, gamma1)
                    sd, cd = sincos(at - dbuf[rslot, DB_A + k])
                    ct = co * cd - so * sd
                    st = so * cd + co * sd
                else:
                    ct = co
                    st = so
                kk = kf
                if gapdep:
                    dgap = pose[2] + mxy_f[2 * (k) + 1] * pose[3] - mxy_f[2 * (k) + 0] * pose[4] - sc[S_ZHOME]
                    kk = kf * exp_small(-gamma1 * dgap)
                u[k] = kk * (ct * ia + st * ib)
                u[3 + k] = kk * (-st * ia + ct * ib)
            for i in (0, 1, 5):
                f[i] = Tm_f[6 * (i) + 0] * u[0] + Tm_f[6 * (i) + 1] * u[1] + Tm_f[6 * (i) + 2] * u[2]
            for i in (2, 3, 4):
                f[i] = Tm_f[6 * (i) + 3] * u[3] + Tm_f[6 * (i) + 4] * u[4] + Tm_f[6 * (i) + 5] * u[5]
            f[2] -= mg
            if plant == PLANT_AXIS:
                for i in range(6):
                    q = xs[i]
                    v = xs[6 + i]
                    xs[i] = Ad_f[12 * (i) + i] * q + Ad_f[12 * (i) + 6 + i] * v + Bd_f[6 * (i) + i] * f[i]
                    xs[6 + i] = Ad_f[12 * (6 + i) + i] * q + Ad_f[12 * (6 + i) + 6 + i] * v + Bd_f[6 * (6 + i) + i] * f[i]
            elif plant == PLANT_VBLOCK:
                # lateral x, y, phi: 2x2 per axis; vertical [z, theta, psi, z', theta', psi']:
                # one 6x6 block (the gap law's spring couples them). The terms are summed in
                # the dense order with the exact zeros left out, so this equals the 12x12 path.
                for i in (0, 1, 5):
                    q = xs[i]
                    v = xs[6 + i]
                    xs[i] = Ad_f[12 * (i) + i] * q + Ad_f[12 * (i) + 6 + i] * v + Bd_f[6 * (i) + i] * f[i]
                    xs[6 + i] = Ad_f[12 * (6 + i) + i] * q + Ad_f[12 * (6 + i) + 6 + i] * v + Bd_f[6 * (6 + i) + i] * f[i]
                v0, v1, v2, v3, v4, v5 = xs[2], xs[3], xs[4], xs[8], xs[9], xs[10]
                f2, f3, f4 = f[2], f[3], f[4]
                for i in (2, 3, 4, 8, 9, 10):
                    xs[i] = (Ad_f[12 * (i) + 2] * v0 + Ad_f[12 * (i) + 3] * v1 + Ad_f[12 * (i) + 4] * v2 + Ad_f[12 * (i) + 8] * v3
                             + Ad_f[12 * (i) + 9] * v4 + Ad_f[12 * (i) + 10] * v5
                             + Bd_f[6 * (i) + 2] * f2 + Bd_f[6 * (i) + 3] * f3 + Bd_f[6 * (i) + 4] * f4)
            else:
                for i in range(12):
                    v = 0.0
                    for j in range(12):
                        v += Ad_f[12 * (i) + j] * xs[j]
                    for j in range(6):
                        v += Bd_f[6 * (i) + j] * f[j]
                    xn[i] = v
                for i in range(12):
                    xs[i] = xn[i]
        # ---- 7. power ------------------------------------------------------------------------
        pm0 = R * (ph[0] * ph[0] + ph[1] * ph[1] + ph[2] * ph[2])
        pm1 = R * (ph[3] * ph[3] + ph[4] * ph[4] + ph[5] * ph[5])
        pm2 = R * (ph[6] * ph[6] + ph[7] * ph[7] + ph[8] * ph[8])
        pw = pm0 + pm1 + pm2
        # ---- 8. summaries (every sample) and recording (every dec-th) ------------------------
        if errsumm:  # off for callers that reduce the recorded error themselves (run.runner)
            for i in range(6):
                em = meas[i] - ref[n_i, i]
                summ[U_ERRSQ + i] += em * em
                if abs(em) > summ[U_ERRMAX + i]:
                    summ[U_ERRMAX + i] = abs(em)
                et = tp[i] - ref[n_i, i]
                summ[U_TERRSQ + i] += et * et
                if abs(et) > summ[U_TERRMAX + i]:
                    summ[U_TERRMAX + i] = abs(et)
        summ[U_PSUM] += pw
        if pw > summ[U_PPEAK]:
            summ[U_PPEAK] = pw
        for j in range(9):
            if abs(ph[j]) > summ[U_PHPEAK + j]:
                summ[U_PHPEAK + j] = abs(ph[j])
            summ[U_PHSQ + j] += ph[j] * ph[j]
        if pm0 > summ[U_MPEAK]:
            summ[U_MPEAK] = pm0
        if pm1 > summ[U_MPEAK + 1]:
            summ[U_MPEAK + 1] = pm1
        if pm2 > summ[U_MPEAK + 2]:
            summ[U_MPEAK + 2] = pm2
        if dcnt == 0:
            for i in range(6):
                r_meas[ri, i] = meas[i]
                r_true[ri, i] = tp[i]
            r_pw[ri] = pw
            if rec_t:
                r_t[ri] = g * T
            if rec_ctrl:
                for i in range(6):
                    r_ctrl[ri, i] = w[i]
            if rec_ph:
                for j in range(9):
                    r_ph[ri, j] = ph[j]
            if rec_mpw:
                r_mpw[ri, 0] = pm0
                r_mpw[ri, 1] = pm1
                r_mpw[ri, 2] = pm2
            ri += 1
        g += 1
        done += 1
        slot = rslot
        rslot = rslot + 1 if rslot + 1 < nslot else 0
        dcnt = dcnt + 1 if dcnt + 1 < dec else 0
        anchor = anchor + 1 if anchor < 255 else 0
        if ip_hold > 0 and ip_count >= ip_hold:
            ips[2] = 1
            break
    step[0] = g
    ips[1] = ip_count
    return done

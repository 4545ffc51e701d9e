"""Per exposure site, streamed: move, settle, exposure window, MA / MSD per axis, status.

The runner tags every sample it runs with the site it belongs to and a phase:

* ``MOVE``   the site's move (plan samples before its exposure);
* ``WAIT``   the wait for in-position before an ``expose=`` exposure (samples the runner
  inserted; the loop stopped it once in position, or at the timeout);
* ``EXPOSE`` the shutter-open samples of an ``expose=`` exposure (skipped after a timeout);
* ``DWELL``  the fixed dwell of a ``dwell=`` site: the shutter opens inside it.

The in-position rule is the one the loop applies (sim.loop.InPosition): the measured error
|ref - measured| inside the site's window on every tested axis for ``hold`` periods in a row;
the shutter opens with the next period. Here it is applied to the measured error of the WAIT
and DWELL samples: for a WAIT it must fire exactly at the wait's last sample (the runner
checks that the two agree), for a DWELL it decides where the exposure starts.

MA and MSD are the mean and the (population) standard deviation of the *true* error (actual
pose minus setpoint) per axis over the exposure, the time the field receives light. Nothing
is kept per sample: running sums per axis, shifted by the exposure's first sample so that
the variance loses nothing to cancellation (errors of nm on offsets of um). One compiled
pass per chunk (numba, GIL-free).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maglevctl.compiled import kernel

NONE, MOVE, WAIT, EXPOSE, DWELL = 0, 1, 2, 3, 4
_NO_PHASE = np.zeros(0, np.int8)
_NO_REP = np.zeros(0, np.int64)

# state st[...] (float64) of the open site
_SITE, _LINE, _NMOVE, _NSETTLE, _NEXP, _COUNT, _OPEN, _START, _REFX, _REFY = range(10)
_SHIFT, _S1, _S2 = 10, 16, 22  # (6,) each
_NST = 28
# one finished site per row of out[...]
_O_SITE, _O_LINE, _O_NMOVE, _O_NSETTLE, _O_NEXP, _O_OPEN, _O_START, _O_REFX, _O_REFY = range(9)
_O_MA, _O_MSD = 9, 15  # (6,) each
_NOUT = 21


@kernel("void(f8[::1], f8[:, ::1], i8)")
def _finish(st, out, j):
    for c, o in ((_SITE, _O_SITE), (_LINE, _O_LINE), (_NMOVE, _O_NMOVE), (_NSETTLE, _O_NSETTLE),
                 (_NEXP, _O_NEXP), (_OPEN, _O_OPEN), (_START, _O_START), (_REFX, _O_REFX), (_REFY, _O_REFY)):
        out[j, o] = st[c]
    m = st[_NEXP]
    for i in range(6):
        if m > 0:
            mean = st[_S1 + i] / m
            out[j, _O_MA + i] = st[_SHIFT + i] + mean
            out[j, _O_MSD + i] = math.sqrt(max(st[_S2 + i] / m - mean * mean, 0.0))
        else:
            out[j, _O_MA + i] = math.nan
            out[j, _O_MSD + i] = math.nan


@kernel("i8(i4[::1], i4[::1], i1[::1], i8, f8[:, ::1], f8[:, ::1], f8[:, ::1], i8, f8[:, ::1], f8[::1], "
        "i8[::1], i8[::1], i8[::1], f8[::1], f8[:, ::1], i8[::1])")
def _site_pass(site, line, phase, a, ref, err, meas_err, g0, win, hold, pstart, pend, pkind, st, out, rep):
    """Advance the open-site state ``st`` over one chunk; finished sites go to ``out`` rows,
    returns how many. site, line (n,) int; ref, err, meas_err (n, 6); g0 the run sample of
    the chunk's first row; win (S, 6), hold (S,) per site index (the in-position test). The
    phase of row k is phase[k] when ``phase`` has rows; else WAIT when a < 0, else that of
    plan sample a + k by the tables pstart, pend, pkind (S,) (Phases). ``rep`` (n,) or
    empty: row k stands for rep[k] equal periods, all in its phase (SiteTracker.add_still)."""
    n_out = 0
    given = phase.shape[0] > 0
    weighted = rep.shape[0] > 0
    for k in range(site.shape[0]):
        r = float(rep[k]) if weighted else 1.0
        s = site[k]
        if s != st[_SITE]:
            if st[_SITE] >= 0:
                _finish(st, out, n_out)
                n_out += 1
            st[:] = 0.0
            st[_SITE] = s
            st[_LINE] = line[k]
            st[_START] = -1.0
        if s < 0:
            continue
        if given:
            ph = phase[k]
        elif a < 0:
            ph = WAIT
        elif s >= pstart.shape[0] or a + k < pstart[s]:  # a site past the tables has no exposure
            ph = MOVE
        elif a + k < pend[s]:
            ph = pkind[s]
        else:
            ph = NONE
        st[_REFX] = ref[k, 0]
        st[_REFY] = ref[k, 1]
        if ph == MOVE:
            st[_NMOVE] += r
            continue
        if ph == NONE:
            continue
        if (ph == WAIT or ph == DWELL) and st[_OPEN] == 0.0 and s < win.shape[0]:
            inside = True
            for i in range(6):
                if not abs(meas_err[k, i]) <= win[s, i]:
                    inside = False
            if not inside:
                st[_COUNT] = 0.0
                st[_NSETTLE] += r
                continue
            need = max(hold[s] - st[_COUNT], 1.0)  # periods until the test fires, this one included
            if r < need:
                st[_COUNT] += r
                st[_NSETTLE] += r
                continue
            st[_COUNT] += need
            st[_NSETTLE] += need
            st[_OPEN] = 1.0  # the shutter opens with the next period
            r -= need
            if r == 0.0:
                continue
        if ph == WAIT:  # a WAIT after the trigger: the loop should have stopped
            st[_NSETTLE] += r
            continue
        # EXPOSE, or DWELL with the shutter open
        if st[_NEXP] == 0.0:
            st[_START] = g0 + k + (float(rep[k]) - r if weighted else 0.0)
            for i in range(6):
                st[_SHIFT + i] = err[k, i]
                st[_S1 + i] = 0.0
                st[_S2 + i] = 0.0
        for i in range(6):
            d = err[k, i] - st[_SHIFT + i]
            st[_S1 + i] += r * d
            st[_S2 + i] += r * d * d
        st[_NEXP] += r
    return n_out


@dataclass(frozen=True)
class SiteResult:
    """One site as run. Durations in s, times from the start of the run; ma, msd (6,) in AXES
    order (m, rad), None when nothing was exposed. status: ``exposed`` (in spec),
    ``out_of_spec`` (exposed, an MA or MSD beyond the spec), ``timeout`` (never in position:
    nothing exposed), ``visited`` (the site asks for no exposure)."""

    index: int
    line: int
    x_m: float
    y_m: float
    move_s: float
    settle_s: float | None  # end of move to shutter open
    wait_s: float  # time spent waiting for in-position (the timeout when it never came)
    expose_start_s: float | None
    expose_s: float
    status: str
    ma: tuple | None
    msd: tuple | None
    window_m: float  # the x/y in-position window
    mode: str | None  # "expose", "dwell", or None (visited)
    dose_Jm2: float | None = None
    focus_m: float = 0.0
    beyond: tuple = ()  # the spec limits broken: ("ma", axis index, value, limit), ...


class SiteTracker:
    """Sites of a run fed chunk by chunk (module docstring); ``sites`` lists the finished
    ones in time order, ``close()`` finishes the last. Holds no samples.

    exposures: the stream's plan.exposure.Exposure rows; window_m: the x/y window of the
    sites whose program gives none; period_s: the control period.
    """

    def __init__(self, exposures, window_m: float, period_s: float, n_sites: int = 0):
        self.T = float(period_s)
        self.window_m = float(window_m)
        top = max(max((e.site for e in exposures), default=-1) + 1, int(n_sites))
        self.phases = Phases(exposures, top)
        self._win = np.full((top, 6), np.inf)
        self._hold = np.zeros(top)
        self.by_site = {e.site: e for e in exposures}
        for e in exposures:
            self._win[e.site] = e.window(window_m)
            self._hold[e.site] = e.n_hold
        self.sites: list[SiteResult] = []
        self._st = np.zeros(_NST)
        self._st[_SITE] = -1.0
        self._out = np.empty((0, _NOUT))

    def add(self, site, line, ref, err, meas_err, g0: int, plan_start: int = -1, phase=None) -> None:
        """site, line (n,) int; ref, err, meas_err (n, 6); g0: the run sample of row 0. The rows
        are plan samples plan_start, plan_start + 1, ... (their phases from the exposure table),
        or with plan_start -1 a wait for in-position; ``phase`` (n,) gives them explicitly."""
        n = len(site)
        if n == 0:
            return
        if len(self._out) < n + 1:
            self._out = np.empty((n + 1, _NOUT))
        ph = _NO_PHASE if phase is None else np.asarray(phase, dtype=np.int8)
        P = self.phases
        k = _site_pass(np.asarray(site), np.asarray(line), ph, int(plan_start), ref, err, meas_err, int(g0),
                       self._win, self._hold, P.start, P.end, P.kind, self._st, self._out, _NO_REP)
        self._collect(k)

    def add_still(self, site: int, line: int, ref, err, n: int, g0: int, plan_start: int) -> None:
        """n equal plan samples plan_start .. plan_start + n - 1 of one site, each with the pose
        ``ref`` (6,) and the error ``err`` (6,) (true = measured): a loop at rest. As ``add`` of
        the n rows would fold them, at the cost of one row per phase they cover."""
        if n <= 0:
            return
        P = self.phases
        cuts = [plan_start, plan_start + n]
        if 0 <= site < len(P.start) - 1:
            cuts[1:1] = [c for c in (int(P.start[site]), int(P.end[site])) if plan_start < c < plan_start + n]
        k = len(cuts) - 1
        if len(self._out) < k + 1:
            self._out = np.empty((k + 1, _NOUT))
        rows = np.repeat(np.asarray(err, dtype=float).reshape(1, 6), k, axis=0)
        refs = np.repeat(np.asarray(ref, dtype=float).reshape(1, 6), k, axis=0)
        rep = np.diff(np.array(cuts, dtype=np.int64))
        done = 0
        for j in range(k):  # one weighted row per phase, each at its own plan sample
            done += _site_pass(np.full(1, site, np.int32), np.full(1, line, np.int32), _NO_PHASE, cuts[j],
                               refs[j:j + 1], rows[j:j + 1], rows[j:j + 1], int(g0 + cuts[j] - plan_start),
                               self._win, self._hold, P.start, P.end, P.kind, self._st, self._out[done:],
                               rep[j:j + 1])
        self._collect(done)

    @property
    def smallest_window_m(self) -> float:
        """The smallest in-position window of x, y or z over the sites (m; inf without one)."""
        w = self._win[:, :3]
        return float(w.min(initial=np.inf))

    @property
    def open_count(self) -> int:
        """Periods in a row inside the window of the open site's in-position test so far."""
        return int(self._st[_COUNT])

    def close(self) -> None:
        """Finish the open site, if any (the run ended inside it)."""
        if self._st[_SITE] >= 0:
            if not len(self._out):
                self._out = np.empty((1, _NOUT))
            _finish(self._st, self._out, 0)
            self._collect(1)
        self._st[:] = 0.0
        self._st[_SITE] = -1.0

    def _collect(self, k: int) -> None:
        rate = 1.0 / self.T  # durations as counts over the rate: 3500 / 5000 = 0.7 exactly
        for row in self._out[:k]:
            s = int(row[_O_SITE])
            e = self.by_site.get(s)
            n_exp = int(row[_O_NEXP])
            if e is None:
                status, mode = "visited", None
            else:
                mode = "dwell" if e.fixed else "expose"
                status = "timeout" if n_exp == 0 else "exposed"
            ma = msd = None
            beyond = []
            if n_exp:
                ma = tuple(float(v) for v in row[_O_MA:_O_MA + 6])
                msd = tuple(float(v) for v in row[_O_MSD:_O_MSD + 6])
                for i in range(6):
                    if abs(ma[i]) > e.spec_ma[i]:
                        beyond.append(("ma", i, ma[i], e.spec_ma[i]))
                    if msd[i] > e.spec_msd[i]:
                        beyond.append(("msd", i, msd[i], e.spec_msd[i]))
                if beyond:
                    status = "out_of_spec"
            n_settle = int(row[_O_NSETTLE])
            self.sites.append(SiteResult(
                index=s, line=int(row[_O_LINE]),
                x_m=e.x_m if e is not None else float(row[_O_REFX]),
                y_m=e.y_m if e is not None else float(row[_O_REFY]),
                move_s=row[_O_NMOVE] / rate,
                settle_s=n_settle / rate if n_exp else None,
                wait_s=n_settle / rate,
                expose_start_s=row[_O_START] / rate if n_exp else None,
                expose_s=n_exp / rate, status=status, ma=ma, msd=msd,
                window_m=float(self._win[s, 0]) if e is not None else math.nan, mode=mode,
                dose_Jm2=None if e is None or math.isnan(e.dose_Jm2) else e.dose_Jm2,
                focus_m=e.focus_m if e is not None else 0.0, beyond=tuple(beyond)))


class Phases:
    """The phase of plan samples (module docstring), from the exposure table, built once:
    MOVE for a site's samples before its exposure, EXPOSE or DWELL inside it, NONE outside
    sites and after an exposure (the stream's last sample)."""

    def __init__(self, exposures, n_sites: int):
        big = np.iinfo(np.int64).max
        self.start = np.full(n_sites + 1, big, np.int64)
        self.end = np.full(n_sites + 1, big, np.int64)
        self.kind = np.full(n_sites + 1, EXPOSE, np.int64)
        for e in exposures:
            self.start[e.site], self.end[e.site] = e.sample, e.end
            self.kind[e.site] = DWELL if e.fixed else EXPOSE
        self.none = n_sites

    def of(self, site: np.ndarray, a: int) -> np.ndarray:
        """(n,) int8 phases of plan samples a .. a + n - 1 whose site indices are ``site``."""
        k = np.arange(a, a + len(site))
        on = site >= 0
        s = np.where(on, site, self.none)
        out = on.astype(np.int8)  # MOVE == 1
        inside = on & (k >= self.start[s])
        out[inside] = self.kind[s[inside]].astype(np.int8)
        out[on & (k >= self.end[s])] = NONE
        return out

"""The two stages of ``run.runner.execute``: the machine, and everything else, on two cores.

The machine (:class:`Machine`) runs the jobs it is given, in order, the way the stage's
controller does: pieces of the planned setpoints (:class:`PlanJob`), and waits for
in-position before an exposure (:class:`WaitJob`). It owns the simulator and the
measurement-noise stream, so it goes from a wait straight on to what follows without asking
anyone: after a wait that timed out it skips the exposure's plan samples itself. Every call
of the loop gives one :class:`Step` (what ran, and the simulator's result) for the reducers.

:class:`LoopThread` runs the machine in a worker thread (the loop holds no GIL while it
runs), so the sending thread meanwhile prepares the next jobs and reduces the steps done;
the worker is at most ``ahead`` steps ahead of the reductions. :class:`Serial` runs it in the
calling thread: the results are the same (tests/test_run.py compares the two).
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass

import numpy as np

from maglevctl.plan.sample import Setpoints
from maglevctl.sim.noise import CHANNELS

_NO_FF = np.zeros((1, 6))  # what the loop reads without feedforward (Simulator.inputs)


class NoiseFeed:
    """Blocks of the run's measurement noise, drawn in order by the sending thread while the
    loop runs (noise.draw_block holds no GIL), ``depth`` blocks ahead of their use."""

    def __init__(self, sim, block: int, depth: int = 2):
        self.sim, self.block, self.depth = sim, int(block), int(depth)
        self._q: queue.Queue = queue.Queue()

    def top_up(self) -> None:
        while self._q.qsize() < self.depth:
            self._q.put(self.sim.draw_noise(self.block))

    def get(self) -> np.ndarray:
        return self._q.get()


class NoiseStream:
    """The measurement noise of the run as one sequence over run samples, drawn in blocks.

    The noise does not depend on the loop, so it is drawn apart from it (noise.draw_block),
    but how many samples a wait for in-position uses is only known once it ran: ``take(n)``
    hands out the next n rows and ``give_back(k)`` returns the last k of them unused, so the
    noise at run sample g is the same however the run is cut. Used by the machine alone;
    ``draw()`` gives the next block (``block`` rows): drawn here, or from a NoiseFeed.
    """

    def __init__(self, sim, block: int, draw=None):
        self.sim = sim
        self.block = max(1, int(block))
        self.on = bool(sim._noise_on)
        self._draw = draw or (lambda: sim.draw_noise(self.block))
        self._blocks: list[tuple[int, np.ndarray]] = []  # (first run sample, (B, 6) rows)
        self.cursor = 0  # next run sample to hand out
        self._drawn = 0
        self._zeros = np.zeros((0, CHANNELS))

    def take(self, n: int) -> np.ndarray:
        """(n, 6) rows for run samples [cursor, cursor + n); C-contiguous."""
        g0 = self.cursor
        self.cursor += n
        if not self.on:  # the loop reads no noise rows; Simulator.inputs wants the shape
            if len(self._zeros) < n:
                self._zeros = np.zeros((max(n, self.block), CHANNELS))
            return self._zeros[:n]
        while self._drawn < g0 + n:
            self._blocks.append((self._drawn, self._draw()))
            self._drawn += self.block
        while len(self._blocks) > 2 and self._blocks[1][0] + len(self._blocks[1][1]) <= g0:
            self._blocks.pop(0)  # wholly used: the loop has its rows already
        parts = [rows[max(g0, b0) - b0: min(g0 + n, b0 + len(rows)) - b0]
                 for b0, rows in self._blocks if b0 < g0 + n and g0 < b0 + len(rows)]
        return parts[0] if len(parts) == 1 else np.ascontiguousarray(np.concatenate(parts))

    def give_back(self, k: int) -> None:
        self.cursor -= k


@dataclass
class PlanJob:
    """Plan samples [a, b): ``block`` their setpoints and tags, ``ref`` (n, 6) C-contiguous,
    ``ff`` (n, 6) the aligned feedforward acceleration or None."""

    a: int
    b: int
    block: Setpoints
    ref: np.ndarray
    ff: np.ndarray | None


@dataclass
class WaitJob:
    """The wait for in-position before ``exposure`` (plan.exposure.Exposure): at rest at
    ``pose`` (6,), until the measured error has been inside ``window`` (6,) for n_hold
    periods in a row, at most n_timeout periods; ``block`` the tags of the site's sample.
    ``after`` (W, 6): a learned wrench by period since the end of the site's move (run/learn.py),
    over the wait and then the exposure; ``index``: the wait's place among the program's."""

    exposure: object
    pose: np.ndarray
    window: np.ndarray
    block: Setpoints
    after: np.ndarray | None = None
    index: int = -1


@dataclass
class Step:
    """One call of the loop. For a PlanJob, ``offset`` plan rows at its start were skipped
    (a timed-out exposure); for a WaitJob, the periods waited before this piece. ``result``
    is the simulator's (None when nothing ran: ``skipped`` inside a timed-out exposure, or
    ``capped`` at the run's length cap). ``final``: the job is done."""

    job: object
    result: object
    ref: np.ndarray | None = None
    offset: int = 0
    reached: bool = False
    final: bool = True
    skipped: bool = False
    capped: bool = False

    @property
    def stopped(self) -> bool:
        """The machine stopped here: a fault, the cap, or a stretch cut short."""
        r = self.result
        return self.capped or (r is not None and (bool(r.faults) or
                                                  (isinstance(self.job, PlanJob) and r.n_steps < len(self.ref))))


class Machine:
    """Runs jobs in order on ``sim`` (module docstring): pieces of at most ``chunk`` periods,
    the run stopping before it would pass ``cap`` samples."""

    def __init__(self, sim, chunk: int, cap: int, feedforward: bool, noise_feed: NoiseFeed | None = None):
        from maglevctl.sim.inposition import InPosition

        self.sim = sim
        self.feed = noise_feed
        self.noise = NoiseStream(sim, chunk, None if noise_feed is None else noise_feed.get)
        self.chunk = int(chunk)
        self.cap = int(cap)
        self.ff = bool(feedforward)
        self.skip_to = 0  # plan samples below this are not run (a timed-out site's exposure)
        self.stopped = False
        self._InPosition = InPosition
        self._after = None  # (exposure, learned wrench by period since its move ended, periods waited)

    def run(self, job):
        """The Steps of ``job`` (a generator)."""
        if self.stopped:
            yield Step(job, None, skipped=True)
            return
        if isinstance(job, PlanJob):
            yield from self._plan(job)
        else:
            yield from self._wait(job)

    def _plan(self, job: PlanJob):
        if job.b <= self.skip_to:
            yield Step(job, None, skipped=True)
            return
        k = max(0, self.skip_to - job.a)
        ref = job.ref[k:]
        if self.sim.step + len(ref) > self.cap:
            self.stopped = True
            yield Step(job, None, capped=True)
            return
        acc = _NO_FF if job.ff is None else job.ff[k:]
        if self._after is not None:
            acc = self._add_after(job.a + k, acc)
        res = self.sim.advance((ref, acc, self.noise.take(len(ref))))
        step = Step(job, res, ref, offset=k)
        self.stopped = step.stopped
        yield step

    def _wait(self, job: WaitJob):
        e = job.exposure
        test = self._InPosition(job.window, e.n_hold)
        waited = 0
        while True:
            n = min(e.n_timeout - waited, self.chunk)
            if self.sim.step + n > self.cap:
                self.stopped = True
                yield Step(job, None, offset=waited, capped=True)
                return
            ref = np.ascontiguousarray(np.repeat(job.pose[None, :], n, axis=0))
            acc = np.zeros((n, 6)) if self.ff else _NO_FF
            if job.after is not None and self.ff:
                part = job.after[waited:waited + n]
                acc[:len(part)] = part
            res = self.sim.advance((ref, acc, self.noise.take(n)), test)
            self.noise.give_back(n - res.n_steps)
            done_before, waited = waited, waited + res.n_steps
            timed_out = not test.reached and waited >= e.n_timeout
            if timed_out:  # never in position: nothing is exposed, the stage moves on
                self.skip_to = max(self.skip_to, e.end)
            final = test.reached or timed_out or bool(res.faults)
            self.stopped = bool(res.faults)
            self._after = (e, job.after, waited) if test.reached and job.after is not None else None
            yield Step(job, res, ref, offset=done_before, reached=test.reached, final=final)
            if final:
                return


    def _add_after(self, a: int, ff: np.ndarray) -> np.ndarray:
        """ff (n, 6) of plan samples a .. with the learned wrench by period since the last
        site's move ended added over its exposure (the waited periods come first)."""
        e, after, waited = self._after
        lo, hi = max(a, e.sample), min(a + len(ff), e.end)
        if hi <= lo:
            if a >= e.end:
                self._after = None
            return ff
        ff = ff.copy()
        i0 = waited + lo - e.sample
        part = after[i0:i0 + hi - lo]
        ff[lo - a:lo - a + len(part)] += part
        return ff


class Serial:
    """Runs the machine on each job when its steps are asked for, in this thread."""

    def __init__(self, machine: Machine):
        self.machine = machine
        self._todo: list = []
        self._steps = iter(())

    def send(self, job) -> None:
        self._todo.append(job)

    def receive(self) -> Step:
        while True:
            step = next(self._steps, None)
            if step is not None:
                return step
            self._steps = self.machine.run(self._todo.pop(0))

    def close(self) -> None:
        self._todo.clear()


class LoopThread:
    """The machine in one worker thread: it runs the jobs sent, in order, as soon as each
    arrives, and hands back each Step; at most ``ahead`` Steps wait to be received (their
    record buffers must not be reused before they are reduced: Simulator(reuse_buffers=)
    needs ahead + 2 sets)."""

    def __init__(self, machine: Machine, ahead: int = 2):
        self.machine = machine
        self._todo: queue.SimpleQueue = queue.SimpleQueue()
        self._done: queue.Queue = queue.Queue(maxsize=ahead)
        self._closing = False
        self._thread = threading.Thread(target=self._work, name="maglevctl-loop", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        while (job := self._todo.get()) is not None and not self._closing:
            try:
                for step in self.machine.run(job):
                    if self._closing:
                        return
                    self._put(step)
            except BaseException as exc:  # handed to receive()
                self._put(exc)
                return

    def _put(self, item) -> None:
        while not self._closing:
            try:
                self._done.put(item, timeout=0.05)
                return
            except queue.Full:
                continue

    def send(self, job) -> None:
        self._todo.put(job)

    def receive(self) -> Step:
        feed = self.machine.feed
        if feed is not None and self.machine.noise.on:
            feed.top_up()  # the noise the machine needs next, drawn while it runs
        r = self._done.get()
        if isinstance(r, BaseException):
            raise r
        return r

    def close(self) -> None:
        self._closing = True  # a worker blocked on a full queue gives up its step
        self._todo.put(None)
        self._thread.join()

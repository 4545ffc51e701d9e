"""The two stages of ``run.runner.execute``: the loop, and everything else, on two cores.

``LoopThread`` advances the simulator over the chunks sent to it, in order, in one worker
thread; the loop (kernel.run) holds no GIL while it runs, so the sending thread meanwhile
reduces the previous chunk and prepares the next. ``Serial`` does the same steps one after
another in the calling thread (one core, or ``threads=False``): the results are the same.
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass

from maglevctl.plan.sample import Setpoints


def chunk_bounds(n: int, chunk: int, edge: int | None = None) -> list[tuple[int, int]]:
    """[start, stop) chunks over n samples, at most ``chunk`` long, growing from at most
    ``edge`` (default chunk // 10) by doubling at the start and shrinking the same way at the end.

    Only the first chunk's preparation and the last one's reduction cannot overlap the loop,
    so those are short. While the loop runs chunk i, the main thread reduces chunk i-1 and
    prepares chunk i+1, each about a quarter of the loop's time per sample; so neighbours are
    kept within a factor of two and the loop never waits (a 5,000-sample chunk followed by a
    50,000-sample one left it idle).

    The sizes follow the profile min(chunk, edge*2**i, edge*2**(m-1-i)) for the fewest m pieces
    that hold n, scaled down to sum to n (uniform scaling keeps the ratios, up to rounding).
    """
    if n <= 0:
        return []
    chunk = max(1, int(chunk))
    edge = max(1, min(chunk, chunk // 10 if edge is None else int(edge)))

    ramp = []  # edge, 2 edge, 4 edge, ... below chunk
    while (edge << len(ramp)) < chunk:
        ramp.append(edge << len(ramp))
    if n <= 2 * sum(ramp):  # all ramp: the fewest pieces whose profile holds n
        m = 1
        while sum(min(chunk, edge << min(i, m - 1 - i)) for i in range(m)) < n:
            m += 1
        prof = [min(chunk, edge << min(i, m - 1 - i)) for i in range(m)]
    else:
        prof = ramp + [chunk] * -(-(n - 2 * sum(ramp)) // chunk) + ramp[::-1]
    total = sum(prof)
    cuts, acc = [0], 0
    for size in prof:
        acc += size
        cuts.append((n * acc + total // 2) // total)  # cumulative rounding: exact tiling
    return [(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


@dataclass
class Chunk:
    """Samples [a, b) ready to run: ``look`` runs ``delay`` + 1 samples past b (for the
    feedforward), ``sp`` is [a, b); ``inputs`` the loop's checked (ref, acc, noise) arrays
    (Simulator.inputs)."""

    a: int
    b: int
    look: Setpoints
    sp: Setpoints
    inputs: tuple


class Serial:
    """Runs each chunk when its result is asked for, in this thread."""

    def __init__(self, sim):
        self.sim = sim
        self._todo: list[Chunk] = []

    def send(self, c: Chunk) -> None:
        self._todo.append(c)

    def receive(self):
        return self.sim.advance(self._todo.pop(0).inputs)

    def close(self) -> None:
        self._todo.clear()


class LoopThread:
    """One worker thread that advances the simulator over the chunks sent, in order, as soon
    as each arrives, so the loop goes from one chunk to the next without waiting for this
    thread (the kernel holds no GIL while it runs)."""

    def __init__(self, sim):
        self.sim = sim
        self._todo: queue.SimpleQueue = queue.SimpleQueue()
        self._done: queue.SimpleQueue = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._work, name="maglevctl-loop", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        while (c := self._todo.get()) is not None:
            try:
                self._done.put(self.sim.advance(c.inputs))
            except BaseException as exc:  # handed to receive(); after a fault: SimulatorHalted
                self._done.put(exc)

    def send(self, c: Chunk) -> None:
        self._todo.put(c)

    def receive(self):
        r = self._done.get()
        if isinstance(r, BaseException):
            raise r
        return r

    def close(self) -> None:
        self._todo.put(None)
        self._thread.join()

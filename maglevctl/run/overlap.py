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
    """[start, stop) chunks over n samples: at most ``chunk`` long, with a short first and
    last one of ``edge`` (default chunk // 10) samples. Only the first chunk's preparation and
    the last one's reduction do not overlap the loop, so they are kept short."""
    chunk = max(1, int(chunk))
    edge = max(1, min(chunk, chunk // 10 if edge is None else int(edge)))
    cuts = [0, min(n, edge)]
    while cuts[-1] + chunk < n - edge:
        cuts.append(cuts[-1] + chunk)
    cuts += [max(cuts[-1], n - edge), n]
    cuts = sorted(set(cuts))
    return [(a, b) for a, b in zip(cuts[:-1], cuts[1:])]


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

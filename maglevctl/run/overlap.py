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


@dataclass
class Chunk:
    """A stretch ready to run: plan samples [a, b) (a == b for a wait), ``sp`` its setpoints
    as run; ``inputs`` the loop's checked (ref, acc, noise) arrays (Simulator.inputs);
    ``in_position``: stop early once in position (sim.loop.InPosition), for a wait."""

    a: int
    b: int
    look: Setpoints | None
    sp: Setpoints
    inputs: tuple
    in_position: object = None


class Serial:
    """Runs each chunk when its result is asked for, in this thread."""

    def __init__(self, sim):
        self.sim = sim
        self._todo: list[Chunk] = []

    def send(self, c: Chunk) -> None:
        self._todo.append(c)

    def receive(self):
        c = self._todo.pop(0)
        return self.sim.advance(c.inputs, c.in_position)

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
                self._done.put(self.sim.advance(c.inputs, c.in_position))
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

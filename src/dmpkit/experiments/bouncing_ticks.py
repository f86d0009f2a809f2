"""Timing of the arm's control ticks in the bouncing experiment (Schaal 2006 [1]_, Section 3.1).

:class:`TickRecord` keeps, per tick, the wall-clock and thread CPU time of each part of the tick
(the ball tracker, the runners, the controller) and the number of times the thread was switched
out, in arrays allocated before the run; :class:`TimedRunner` and :class:`TimedController` time
a runner's ``step`` and the controller's ``apply`` into it.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
"""

from __future__ import annotations

import math
import time

import numpy as np

try:
    import resource
except ImportError:  # pragma: no cover - not a POSIX system
    resource = None

from dmpkit.robot.control import ComputedTorqueController

#: ``getrusage`` of the calling thread (Linux); elsewhere the switch counts stay -1 (unknown).
_THREAD = getattr(resource, "RUSAGE_THREAD", None)


def _switches() -> int:
    usage = resource.getrusage(_THREAD)
    return usage.ru_nvcsw + usage.ru_nivcsw


class TickRecord:
    """Per-tick timings of the parts of a control tick, in arrays allocated before the run.

    Row ``k`` holds tick ``k``: wall-clock (``time.perf_counter``) and thread CPU
    (``time.thread_time``) seconds of each part, and the number of times the thread was switched
    out during the tick (voluntary and involuntary context switches of ``getrusage``; -1 where
    the system does not count them per thread). The
    arrays are written once before the run, so the pages are in memory and the timed code
    allocates nothing that outlives the tick; they grow (a copy, outside any part's timing) only
    if the run has more ticks than ``capacity``.

    Parameters
    ----------
    capacity : int
        Ticks expected (the run's duration times the control rate, plus a margin).
    parts : sequence of str
        Names of the timed parts, in the order of the columns.
    """

    def __init__(self, capacity: int, parts) -> None:
        self.parts = tuple(parts)
        self.n = 0
        self._allocate(max(int(capacity), 1))
        self._switches0 = 0

    def _allocate(self, capacity: int) -> None:
        shape = (capacity, len(self.parts))
        wall, cpu, sw = np.full(shape, np.nan), np.full(shape, np.nan), np.full(capacity, -1)
        if self.n:
            wall[: self.n], cpu[: self.n], sw[: self.n] = (
                self.wall[: self.n], self.cpu[: self.n], self.switches[: self.n])
        self.wall, self.cpu, self.switches = wall, cpu, sw

    def column(self, part: str) -> int:
        """Column of ``part``."""
        return self.parts.index(part)

    def begin(self) -> None:
        """Start a tick (called first in it)."""
        if self.n == self.wall.shape[0]:
            self._allocate(2 * self.n)
        self.n += 1
        if _THREAD is not None:
            self._switches0 = _switches()

    def end(self) -> None:
        """End the tick (called last in it): count the context switches during it."""
        if _THREAD is not None:
            self.switches[self.n - 1] = _switches() - self._switches0

    def put(self, column: int, wall: float, cpu: float) -> None:
        """Store one part's times for the current tick."""
        self.wall[self.n - 1, column] = wall
        self.cpu[self.n - 1, column] = cpu

    def totals(self) -> tuple[np.ndarray, np.ndarray]:
        """Wall and CPU seconds of every tick, summed over its parts (a part not run counts 0)."""
        n = self.n
        return np.nansum(self.wall[:n], axis=1), np.nansum(self.cpu[:n], axis=1)


class TimedRunner:
    """Times each ``step`` of a runner (wall and thread CPU seconds) into a :class:`TickRecord`."""

    def __init__(self, runner, record: TickRecord, part: str) -> None:
        self.runner = runner
        self.record = record
        self.col = record.column(part)

    def __getattr__(self, name):
        """Pass every other attribute (``y``, ``yd``, ...) through to the runner."""
        return getattr(self.runner, name)

    def step(self, dt: float, **kwargs):
        """Step the runner and store the step's wall and thread CPU seconds."""
        c0, p0 = time.perf_counter(), time.thread_time()
        out = self.runner.step(dt, **kwargs)
        self.record.put(self.col, time.perf_counter() - c0, time.thread_time() - p0)
        return out


class TimedController(ComputedTorqueController):
    """The computed-torque controller, timing each ``apply``; it ends the tick's record."""

    def __init__(self, model, record: TickRecord, **kwargs) -> None:
        super().__init__(model, **kwargs)
        self.record = record
        self.col = record.column("controller")

    def apply(self, data, q, qd, qdd):
        """Apply the controller, store its times and end the tick's record."""
        c0, p0 = time.perf_counter(), time.thread_time()
        out = super().apply(data, q, qd, qdd)
        self.record.put(self.col, time.perf_counter() - c0, time.thread_time() - p0)
        self.record.end()
        return out


def switch_summary(run, budget: float) -> dict:
    """Ticks in which the thread was switched out, and the CPU time of those and of the others."""
    switched = np.asarray(run.notes.get("switches", np.zeros(run.tick_cpu.size)))[
        : run.tick_cpu.size] > 0
    cpu = run.tick_cpu
    return {
        "ticks_switched_out": int(switched.sum()),
        "tick_cpu_over_budget_switched_out": int(np.sum(cpu[switched] > budget)),
        "tick_cpu_worst_not_switched_ms": 1e3 * float(cpu[~switched].max())
        if (~switched).any() else math.nan,
        "tick_cpu_worst_switched_ms": 1e3 * float(cpu[switched].max())
        if switched.any() else math.nan,
    }

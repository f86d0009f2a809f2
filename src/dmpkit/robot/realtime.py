"""One real-time rule for the execution loop and every experiment.

Schaal (2006) [1]_ runs every computation of the humanoid's controller in real time at 420 Hz.
Here that claim is measured and judged one way everywhere:

- a tick's **work** is everything the controller computes in it: the sensor events and tick
  callbacks, the steps of the bound primitives (and whatever they do inside: inverse kinematics,
  a learning update), inverse dynamics and the PD law. The physics simulation (``mj_step``) is
  not the controller's work: on the robot it is the world;
- a tick **misses its deadline** when its work takes longer than the budget (the controller
  period) in the thread's own CPU time (``time.thread_time_ns``), which other processes taking
  the core away do not inflate; the wall-clock time of the same work is recorded beside it;
- a run **is real time** when at most 0.1 % of its ticks miss and no tick takes more than twice
  the budget.

:class:`TickTimes` is the per-tick buffer the loop writes (allocated before a run, so a tick
writes into memory it already has), :func:`summarise_ticks` the pure summary of a run (median,
99th and 99.9th percentile and worst tick in CPU and wall-clock time, the misses, the machine's
load), :func:`real_time_holds` the judgement, :func:`describe_ticks` the one sentence every report
prints, and :func:`busy_core` a background load to measure beside.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
   https://doi.org/10.1007/4-431-31381-8_23
"""

from __future__ import annotations

import contextlib
import os
import platform
import subprocess
import sys
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from dmpkit._validation import as_float_array, positive_float

__all__ = [
    "MAX_MISS_RATE",
    "MAX_WORST_FACTOR",
    "RULE",
    "TickTimes",
    "busy_core",
    "describe_ticks",
    "machine_load",
    "real_time_holds",
    "summarise_ticks",
]

#: Largest fraction of ticks whose work may exceed the budget in a real-time run.
MAX_MISS_RATE = 0.001
#: No tick of a real-time run takes more than this many budgets of CPU time.
MAX_WORST_FACTOR = 2.0
#: The rule in words, for the claims of the reports.
RULE = (
    "Real-time rule: a tick's work is everything the controller computes in it (sensor events, "
    "callbacks, primitive steps, inverse kinematics, inverse dynamics and PD, any learning "
    "update), not the physics simulation (mj_step); a tick misses its deadline when its work "
    "exceeds the budget in the thread's CPU time (time.thread_time_ns); the claim holds when at "
    "most 0.1 % of the ticks miss and none takes more than twice the budget. Wall-clock times "
    "of the same work, which also hold the time other processes took the core, are shown "
    "beside."
)


class TickTimes:
    """Thread CPU and wall-clock nanoseconds of each tick's work, in arrays allocated ahead.

    The loop calls :meth:`reset` before a run (it forgets the last run's ticks and allocates the
    rows the run will need), :meth:`begin` at the start of a tick's work and :meth:`end` when
    the torques are computed, so a tick only writes two integers into memory it already has
    (rows grow, by a copy, in :meth:`begin` before the clocks are read, should a run have more
    ticks than reserved). The rows are written when allocated, so their pages are in memory
    before the first tick; they take 16 bytes a tick of one run. With ``max_rows`` the rows are
    a ring: a run longer than that keeps the last ``max_rows`` ticks, so a loop meant to run for
    hours holds bounded memory.

    Parameters
    ----------
    capacity : int
        Rows allocated at the start.
    max_rows : int or None
        The most rows ever held (None: no bound).

    Attributes
    ----------
    n : int
        Ticks recorded (all of them, also those a ring has overwritten).
    """

    def __init__(self, capacity: int = 4096, max_rows: int | None = None) -> None:
        self.max_rows = None if max_rows is None else max(int(max_rows), 1)
        self._rows = np.full((self._bounded(max(int(capacity), 1)), 2), 0, dtype=np.int64)
        self.n = 0
        self._cpu0 = 0
        self._wall0 = 0

    def _bounded(self, rows: int) -> int:
        return rows if self.max_rows is None else min(rows, self.max_rows)

    def reset(self, ticks: int = 0) -> None:
        """Forget the ticks recorded and make room for ``ticks`` rows (at most ``max_rows``)."""
        self.n = 0
        ticks = self._bounded(int(ticks))
        if ticks > self._rows.shape[0]:
            self._rows = np.full((ticks, 2), 0, dtype=np.int64)

    def _grow(self) -> None:
        rows = np.full((self._bounded(2 * self._rows.shape[0]), 2), 0, dtype=np.int64)
        rows[: self.n] = self._rows[: self.n]
        self._rows = rows

    def begin(self) -> None:
        """Start timing a tick's work."""
        if self.n == self._rows.shape[0] and self._bounded(self.n + 1) > self.n:
            self._grow()
        self._wall0 = time.perf_counter_ns()
        self._cpu0 = time.thread_time_ns()

    def end(self) -> tuple[float, float]:
        """Stop timing the tick begun last; return its wall-clock and CPU seconds."""
        cpu = time.thread_time_ns() - self._cpu0
        wall = time.perf_counter_ns() - self._wall0
        row = self.n % self._rows.shape[0]
        self._rows[row, 0] = cpu
        self._rows[row, 1] = wall
        self.n += 1
        return 1e-9 * wall, 1e-9 * cpu

    def _column(self, k: int) -> np.ndarray:
        size = self._rows.shape[0]
        if self.n <= size:
            return 1e-9 * self._rows[: self.n, k]
        start = self.n % size
        return 1e-9 * np.concatenate((self._rows[start:, k], self._rows[:start, k]))

    @property
    def cpu(self) -> np.ndarray:
        """Thread CPU seconds of the ticks held (oldest first), shape (min(n, rows),)."""
        return self._column(0)

    @property
    def wall(self) -> np.ndarray:
        """Wall-clock seconds of the ticks held (oldest first), shape (min(n, rows),)."""
        return self._column(1)


def machine_load() -> dict[str, Any]:
    """Return the machine's load now: 1, 5 and 15 minute load averages, CPU count and model.

    The load averages are None where the system does not give them.
    """
    try:
        load = [round(float(v), 2) for v in os.getloadavg()]
    except (AttributeError, OSError):
        load = [None, None, None]
    return {
        "load_1min": load[0],
        "load_5min": load[1],
        "load_15min": load[2],
        "cpu_count": os.cpu_count(),
        "cpu": _cpu_model(),
    }


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _distribution(seconds: np.ndarray) -> dict[str, float]:
    q50, q99, q999 = np.percentile(seconds, [50.0, 99.0, 99.9])
    return {
        "median": 1e3 * float(q50),
        "p99": 1e3 * float(q99),
        "p999": 1e3 * float(q999),
        "worst": 1e3 * float(seconds.max()),
    }


def summarise_ticks(
    cpu: Any, wall: Any, budget: float, *, load: dict[str, Any] | None = None
) -> dict[str, Any]:
    r"""Summarise the ticks of a run: distributions, deadline misses and the machine's load.

    A tick of the 420 Hz servo loop of Schaal (2006) [1]_ misses its deadline when its CPU time
    exceeds the budget :math:`B`:

    .. math::

        m = \#\{k : c_k > B\}, \qquad \text{miss rate} = m / N,

    with :math:`c_k` the thread CPU time of tick :math:`k`'s work and :math:`N` the ticks.

    Parameters
    ----------
    cpu, wall : array_like (N,)
        Thread CPU and wall-clock seconds of each tick's work (:class:`TickTimes`).
    budget : float
        The controller period (s).
    load : dict, optional
        The machine's load during the run (:func:`machine_load`), kept as given.

    Returns
    -------
    dict
        ``ticks``, ``budget_ms``, ``cpu_ms`` and ``wall_ms`` (each with ``median``, ``p99``,
        ``p999``, ``worst``), ``misses`` (CPU time over budget), ``miss_rate``,
        ``over_twice_budget`` (CPU time over twice the budget), ``wall_over_budget``, ``load``
        and ``real_time`` (:func:`real_time_holds`).

    References
    ----------
    .. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in
       humans and humanoid robotics. In Adaptive Motion of Animals and Machines (pp. 261-280).
       Springer, Tokyo. https://doi.org/10.1007/4-431-31381-8_23
    """
    cpu = as_float_array(cpu, "cpu", ndim=1)
    wall = as_float_array(wall, "wall", ndim=1)
    budget = positive_float(budget, "budget")
    if cpu.size == 0:
        raise ValueError("cpu: a run needs at least one tick")
    if wall.shape != cpu.shape:
        raise ValueError(f"wall must have one time per tick ({cpu.size}), got {wall.size}")
    for name, values in (("cpu", cpu), ("wall", wall)):
        if not np.all(np.isfinite(values)) or np.any(values < 0):
            raise ValueError(f"{name} must hold finite, non-negative seconds")
    if load is not None and not isinstance(load, dict):
        raise TypeError(f"load must be a dict (machine_load()), got {type(load).__name__}")
    misses = int(np.count_nonzero(cpu > budget))
    summary = {
        "ticks": int(cpu.size),
        "budget_ms": 1e3 * budget,
        "cpu_ms": _distribution(cpu),
        "wall_ms": _distribution(wall),
        "misses": misses,
        "miss_rate": misses / cpu.size,
        "over_twice_budget": int(np.count_nonzero(cpu > MAX_WORST_FACTOR * budget)),
        "wall_over_budget": int(np.count_nonzero(wall > budget)),
        "load": load,
    }
    summary["real_time"] = real_time_holds(summary)
    return summary


def real_time_holds(summary: dict[str, Any]) -> bool:
    r"""Judge a run by the real-time rule: few misses and no tick over twice the budget.

    The claim of Schaal (2006) [1]_ that every computation runs in real time holds when

    .. math::

        m \le 0.001\, N \quad\text{and}\quad \max_k c_k \le 2 B,

    counted exactly on the integers of :func:`summarise_ticks` (``misses``, ``ticks``,
    ``over_twice_budget``): a run with exactly 0.1 % misses holds, one tick of 2.01 budgets
    fails it.

    Parameters
    ----------
    summary : dict
        What :func:`summarise_ticks` returned.

    Returns
    -------
    bool
        Whether the run is real time by the rule.

    References
    ----------
    .. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in
       humans and humanoid robotics. In Adaptive Motion of Animals and Machines (pp. 261-280).
       Springer, Tokyo. https://doi.org/10.1007/4-431-31381-8_23
    """
    try:
        misses, ticks, over = (int(summary[k]) for k in ("misses", "ticks", "over_twice_budget"))
    except (KeyError, TypeError) as exc:
        raise TypeError("summary must be what summarise_ticks returned") from exc
    # Integers: misses <= 0.001 * ticks without rounding at the edge.
    return misses * round(1 / MAX_MISS_RATE) <= ticks and over == 0


def describe_ticks(summary: dict[str, Any]) -> str:
    """One sentence of a run's tick times: CPU and wall distributions, misses and the load."""
    def dist(d):
        return (f"median {d['median']:.3f}, 99th {d['p99']:.3f}, 99.9th {d['p999']:.3f}, "
                f"worst {d['worst']:.3f} ms")

    load = summary.get("load") or {}
    where = ""
    if load:
        where = (f"; load average {load.get('load_1min')} (1 min) on {load.get('cpu_count')} "
                 f"CPUs")
    return (
        f"{summary['ticks']} ticks, budget {summary['budget_ms']:.2f} ms; "
        f"CPU {dist(summary['cpu_ms'])}; wall {dist(summary['wall_ms'])}; "
        f"{summary['misses']} deadline misses "
        f"({100 * summary['miss_rate']:.2f} %), {summary['over_twice_budget']} over twice the "
        f"budget, {summary['wall_over_budget']} over budget in wall-clock time{where}"
    )


@contextlib.contextmanager
def busy_core(settle: float = 0.5) -> Iterator[subprocess.Popen]:
    """Keep one core busy with another process (a Python busy loop) while the block runs.

    The process is started, given ``settle`` seconds to be scheduled, and ended (by its own id)
    when the block exits.
    """
    settle = positive_float(settle, "settle", allow_zero=True)
    proc = subprocess.Popen(
        [sys.executable, "-c", "while True: pass"],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        time.sleep(settle)
        yield proc
    finally:
        proc.terminate()
        proc.wait()

"""The one real-time rule: the summary and the judgement of a run's ticks, and what the loop times.

The timing arrays of the rule's tests are synthetic (made here, labelled as such): the edges of
the rule are exact counts, which a measured run cannot be made to hit.
"""

import time

import numpy as np
import pytest

from dmpkit.robot import ComputedTorqueController, ExecutionLoop, arm_model
from dmpkit.robot.realtime import (
    RULE,
    TickTimes,
    busy_core,
    describe_ticks,
    machine_load,
    real_time_holds,
    summarise_ticks,
)

BUDGET = 1.0 / 420.0


def _synthetic(n, misses=0, worst=None, seed=0):
    """Synthetic tick times: n CPU times at 10-30 % of the budget, ``misses`` of them at 1.5
    budgets, the last at ``worst`` budgets if given; wall times 10 % above."""
    rng = np.random.default_rng(seed)
    cpu = BUDGET * rng.uniform(0.1, 0.3, n)
    cpu[rng.choice(n, misses, replace=False)] = 1.5 * BUDGET
    if worst is not None:
        cpu[-1] = worst * BUDGET
    return cpu, 1.1 * cpu


def test_exactly_one_in_a_thousand_misses_holds_one_more_fails():
    cpu, wall = _synthetic(10_000, misses=10)
    s = summarise_ticks(cpu, wall, BUDGET)
    assert s["misses"] == 10 and s["miss_rate"] == pytest.approx(1e-3)
    assert real_time_holds(s) and s["real_time"]
    cpu, wall = _synthetic(10_000, misses=11)
    s = summarise_ticks(cpu, wall, BUDGET)
    assert s["misses"] == 11 and not real_time_holds(s)
    # Fewer ticks than a thousand: one miss is already too many.
    cpu, wall = _synthetic(999, misses=1)
    assert not real_time_holds(summarise_ticks(cpu, wall, BUDGET))


def test_one_tick_over_twice_the_budget_fails_the_run():
    cpu, wall = _synthetic(100_000, worst=2.01)
    s = summarise_ticks(cpu, wall, BUDGET)
    assert s["misses"] == 1 and s["over_twice_budget"] == 1
    assert s["cpu_ms"]["worst"] == pytest.approx(2.01e3 * BUDGET)
    assert not real_time_holds(s)
    cpu, wall = _synthetic(100_000, worst=2.0)
    s = summarise_ticks(cpu, wall, BUDGET)
    assert s["over_twice_budget"] == 0 and real_time_holds(s)


def test_the_misses_are_counted_on_cpu_time_not_on_wall_time():
    """Synthetic: every tick's wall time (preempted) is over budget, its CPU time is not."""
    cpu = np.full(5000, 0.2 * BUDGET)
    wall = np.full(5000, 3.0 * BUDGET)
    s = summarise_ticks(cpu, wall, BUDGET)
    assert s["misses"] == 0 and s["wall_over_budget"] == 5000 and real_time_holds(s)
    assert s["wall_ms"]["median"] == pytest.approx(3e3 * BUDGET)


def test_summary_percentiles_match_the_sorted_ticks():
    cpu, wall = _synthetic(20_000, seed=3)
    s = summarise_ticks(cpu, wall, BUDGET)
    order = np.sort(cpu)
    assert s["cpu_ms"]["worst"] == pytest.approx(1e3 * order[-1])
    assert s["cpu_ms"]["median"] == pytest.approx(1e3 * np.median(cpu))
    # the 99.9th percentile lies among the 21 largest of 20000 ticks
    assert 1e3 * order[-21] <= s["cpu_ms"]["p999"] <= 1e3 * order[-20]
    assert s["cpu_ms"]["median"] <= s["cpu_ms"]["p99"] <= s["cpu_ms"]["p999"]
    assert s["wall_ms"]["p99"] == pytest.approx(1.1 * s["cpu_ms"]["p99"])


def test_summary_keeps_the_load_and_describes_the_run():
    load = machine_load()
    assert load["cpu_count"] >= 1
    cpu, wall = _synthetic(2000)
    s = summarise_ticks(cpu, wall, BUDGET, load=load)
    assert s["load"] is load
    text = describe_ticks(s)
    assert "2000 ticks" in text and "worst" in text and "load average" in text
    assert "0.1 %" in RULE and "twice the budget" in RULE and "thread_time_ns" in RULE


@pytest.mark.parametrize(
    ("cpu", "wall", "budget", "match"),
    [
        ([], [], BUDGET, "at least one tick"),
        ([1e-4, 2e-4], [1e-4], BUDGET, "one time per tick"),
        ([1e-4, -1e-6], [1e-4, 1e-4], BUDGET, "non-negative"),
        ([1e-4, np.nan], [1e-4, 1e-4], BUDGET, "cpu"),
        ([[1e-4]], [[1e-4]], BUDGET, "dimension"),
        ([1e-4], [1e-4], 0.0, "budget"),
    ],
)
def test_bad_timings_are_refused_by_name(cpu, wall, budget, match):
    with pytest.raises(ValueError, match=match):
        summarise_ticks(cpu, wall, budget)


def test_judging_something_else_than_a_summary_is_a_type_error():
    with pytest.raises(TypeError, match="summarise_ticks"):
        real_time_holds({"ticks": 3})
    with pytest.raises(TypeError, match="load"):
        summarise_ticks([1e-4], [1e-4], BUDGET, load=[1.0])


def test_tick_times_grow_past_their_rows_and_reset_per_run():
    times = TickTimes(capacity=2)
    for _ in range(5):
        times.begin()
        wall, cpu = times.end()
        assert 0 <= cpu and 0 <= wall
    assert times.n == 5 and times.cpu.shape == (5,) and times.wall.shape == (5,)
    assert np.all(times.wall >= 0)
    times.reset(100)
    assert times.n == 0 and times.cpu.shape == (0,)


def test_a_tick_writes_into_rows_allocated_before_the_run():
    import tracemalloc

    times = TickTimes(capacity=1)
    times.reset(5000)
    rows = times._rows
    for _ in range(100):
        times.begin()
        times.end()
    tracemalloc.start()
    first = tracemalloc.take_snapshot()
    for _ in range(4000):
        times.begin()
        times.end()
    second = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in second.compare_to(first, "filename")
                if s.traceback[0].filename.endswith("realtime.py"))
    # 4000 ticks kept in a list would add tens of kilobytes
    assert grown < 1024, grown
    assert times._rows is rows and times.n == 4100


def _spin(seconds):
    """Burn ``seconds`` of this thread's CPU time."""
    end = time.thread_time_ns() + int(seconds * 1e9)
    while time.thread_time_ns() < end:
        pass


class Spinning:
    """A runner whose step is known work: it holds a posture and burns ``work`` s of CPU."""

    def __init__(self, y, work):
        self.y = np.asarray(y, float)
        self.yd = np.zeros_like(self.y)
        self.ydd = np.zeros_like(self.y)
        self.work = work

    def step(self, dt, **kwargs):
        _spin(self.work)
        return self.y.copy(), self.yd.copy(), self.ydd.copy()


def test_the_loop_times_the_controllers_work_not_the_physics():
    """A heavy simulation (a 5 us physics step: 476 mj_step calls a tick) beside a runner of
    known work (0.5 ms of CPU a step): the tick's work is the runner's 0.5 ms plus the
    controller's small share, far below the process's CPU time per tick, which holds the
    physics."""
    model = arm_model(timestep=5e-6)
    loop = ExecutionLoop(model, ComputedTorqueController(model))
    work = 5e-4
    loop.bind(Spinning(loop.q, work), loop.joint_names)
    log = loop.run(0.1)
    ticks = loop.timing.n
    assert ticks == log.t.size == 42
    cpu, wall = loop.timing.cpu, loop.timing.wall
    # the log's tick times are the same measurement
    np.testing.assert_array_equal(log.tick_cpu_time, cpu)
    np.testing.assert_array_equal(log.tick_time, wall)
    physics_per_tick = log.cpu_time / ticks - float(np.median(cpu))
    assert np.all(cpu[1:] >= work)
    # The tick's work beyond the runner's (events, controller) is small beside the physics.
    assert np.median(cpu) - work < 0.25 * physics_per_tick
    assert physics_per_tick > work
    # a light controller: the same heavy physics, the tick's work far below it
    loop.bindings[0].runner.work = 0.0
    log = loop.run(0.1)
    assert loop.timing.n == log.t.size
    assert np.median(loop.timing.cpu) < 0.25 * log.cpu_time / loop.timing.n


def test_busy_core_keeps_a_process_running_until_the_block_ends():
    with busy_core(settle=0.05) as proc:
        assert proc.poll() is None
    assert proc.poll() is not None


def test_tick_times_ring_keeps_the_last_ticks_in_order():
    # ticks 6, 7, 8 sleep 30 ms, the others not; a ring of 4 keeps ticks 6..9, oldest first
    times = TickTimes(capacity=2, max_rows=4)
    times.reset(100)
    for k in range(10):
        times.begin()
        if k in (6, 7, 8):
            time.sleep(0.03)
        times.end()
    assert times.n == 10
    assert times.cpu.shape == (4,) and times.wall.shape == (4,)
    assert np.all(times.wall[:3] >= 0.03)
    assert times.wall[3] < 0.03

"""The runners' reliability (audit of issue 29, runners part): the step and resolution checks of
the rollouts at every step, bounded states and setters, bounded rollouts and logs, copies of
event runners, messages that name the argument at fault, and returned arrays that never alias a
runner's state. This file also runs with ``NUMBA_DISABLE_JIT=1`` (scripts/test.sh): each test
holds with the compiled step kernels and with the plain ones."""

import copy
import pickle
import time
import tracemalloc

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import minimum_jerk
from dmpkit import (
    CartesianDMP,
    DiscreteDMP,
    EventRunner,
    PeriodicCartesianDMP,
    RhythmicDMP,
    Superposition,
)
from dmpkit.primitives import obstacles
from dmpkit.primitives.cartesian_coupling import CoupledRunner, RelativePoseCoupling
from dmpkit.primitives.events import TimeReached, VelocityZeroCrossing
from dmpkit.primitives.obstacles import Obstacle, SteeringAngle
from dmpkit.primitives.sequence import Segment, Sequence

# ---------------------------------------------------------------------- models (synthesised data)


def _reach():
    """The README's model: a minimum-jerk reach of 1 s in 2 DOF (synthesised)."""
    t = np.linspace(0.0, 1.0, 200)
    s = minimum_jerk(t)
    return DiscreteDMP().fit(t, np.c_[s, 0.5 * np.sin(np.pi * s)])


def _oscillation():
    """Two periods of a 1 s circle in 2 DOF (synthesised)."""
    t = np.linspace(0.0, 2.0, 401)
    return RhythmicDMP(n_basis=15).fit(t, np.c_[np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)])


def _pose_reach():
    """A 1 s pose reach with a quarter turn about z (synthesised)."""
    t = np.linspace(0.0, 1.0, 101)
    s = minimum_jerk(t)
    half = 0.25 * np.pi * s
    quats = np.c_[np.cos(half), 0 * s, 0 * s, np.sin(half)]
    return CartesianDMP(n_basis=15).fit(t, np.c_[s, s**2, 0 * s], quats)


def _pose_oscillation():
    """Two periods of a 1 s circular pose oscillation with a small wobble (synthesised)."""
    t = np.linspace(0.0, 2.0, 401)
    w = 2 * np.pi * t
    half = 0.1 * np.sin(w)
    quats = np.c_[np.cos(half), np.sin(half), 0 * t, 0 * t]
    return PeriodicCartesianDMP(n_basis=15).fit(
        t, np.c_[0.1 * np.sin(w), 0.1 * np.cos(w), 0 * t], quats, period=1.0
    )


REACH = _reach()
OSCILLATION = _oscillation()
POSE = _pose_reach()
POSE_OSCILLATION = _pose_oscillation()


def _runners():
    """One runner of every kind, each at its start, by name."""
    superposed = Superposition(OSCILLATION).start(rest=np.zeros(2))
    superposed.shift_rest([0.2, 0.1], duration=1.0)
    left, right = POSE.start(), POSE.start()
    return {
        "discrete": REACH.start(goal=[1.0, 0.0]),
        "rhythmic": OSCILLATION.start(),
        "cartesian": POSE.start(),
        "periodic_cartesian": POSE_OSCILLATION.start(),
        "sequence": Sequence([Segment(REACH, goal=[1.0, 1.0])]).start([0.0, 0.0]),
        "events": EventRunner(REACH.start()),
        "superposition": superposed,
        "coupled": CoupledRunner(
            left, right, RelativePoseCoupling.holding(left.state, right.state)
        ),
    }


RUNNERS = list(_runners())


def _values(out):
    """Every number a step returned, flat."""
    if isinstance(out, tuple) and out and isinstance(out[0], tuple):  # the coupled runner
        return np.concatenate([_values(o) for o in out])
    return np.concatenate([np.ravel(np.asarray(a, dtype=float)) for a in out])


# ---------------------------------------------------------------------- M1: steps of every runner


@pytest.mark.parametrize("dt", [1e300, 1e20, 10.0])
@pytest.mark.parametrize("kind", RUNNERS)
def test_runner_step_far_beyond_resolution_is_refused(kind, dt):
    """A step far longer than the movement's resolution (NaN at 1e300, [3488, 2850] at 1e20,
    [1.074, 0.068] at 10 s before) is refused with a message naming dt, as the rollout
    refuses a dt that spans fewer than 20 steps of the movement."""
    runner = _runners()[kind]
    with pytest.raises(ValueError, match=r"dt \("):
        runner.step(dt)


def test_discrete_longest_accepted_step_agrees_with_rollout():
    """The longest step accepted (a twentieth of the duration) gives the rollout's samples at
    that dt: the runner is refused exactly where the rollout is, not earlier, and right where
    it is accepted."""
    dt = REACH.duration_ / 20
    runner = REACH.start(goal=[1.0, 0.0])
    got = np.array([runner.step(dt)[0] for _ in range(20)])
    want = REACH.rollout(goal=[1.0, 0.0], dt=dt).y[1:21]
    np.testing.assert_allclose(got, want, atol=1e-9)
    with pytest.raises(ValueError, match="dt"):
        REACH.rollout(dt=dt * 1.01)
    with pytest.raises(ValueError, match="dt"):
        REACH.start().step(dt * 1.01)


def test_rhythmic_step_after_set_period_1e_9_is_refused():
    """``set_period(1e-9)`` then ``step(0.002)`` gave a velocity of 5e9; the step is now refused
    (it spans 2e6 cycles), naming dt and the period."""
    runner = OSCILLATION.start()
    runner.set_period(1e-9)
    with pytest.raises(ValueError, match=r"dt \(0.002 s\).*period"):
        runner.step(0.002)
    y, yd, ydd = runner.step(1e-12)
    assert np.all(np.isfinite(np.r_[y, yd, ydd]))


@pytest.mark.parametrize("model", ["discrete", "rhythmic", "cartesian", "periodic_cartesian"])
def test_runner_of_weights_corrupted_after_fit_is_refused(model):
    """``weights_[0, 3] = nan`` after the fit gave NaN steps; start() now refuses the model,
    naming weights_."""
    dmp = copy.deepcopy(
        {
            "discrete": REACH,
            "rhythmic": OSCILLATION,
            "cartesian": POSE,
            "periodic_cartesian": POSE_OSCILLATION,
        }[model]
    )
    weights = dmp.dmp_.weights_ if "cartesian" in model else dmp.weights_
    weights[0, 3] = np.nan
    with pytest.raises(ValueError, match="weights_"):
        dmp.start()
    weights[0, 3] = 1e300
    with pytest.raises(ValueError, match="weights_"):
        dmp.start()


@pytest.mark.parametrize("kind", ["discrete", "rhythmic", "cartesian"])
def test_runner_set_state_1e308_is_refused(kind):
    """``set_state(1e308)`` gave -inf accelerations; it is now refused with the runner left as
    it was (its next step is finite)."""
    runner = _runners()[kind]
    with pytest.raises(ValueError, match="magnitude"):
        if kind == "cartesian":
            runner.set_state([1e308, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0])
        else:
            runner.set_state([1e308, 1e308])
    assert np.all(np.isfinite(_values(runner.step(0.01))))


@pytest.mark.parametrize(
    ("kind", "setter"),
    [
        ("discrete", "set_duration"),
        ("cartesian", "set_duration"),
        ("rhythmic", "set_period"),
    ],
)
def test_set_duration_1e300_is_refused_at_the_setter(kind, setter):
    """``set_duration(1e300)`` was accepted and only the next step refused it: the setter now
    refuses durations (and periods) outside [1e-9, 1e9] s, and the runner keeps its old one."""
    runner = _runners()[kind]
    for bad in (1e300, 1e-12):
        with pytest.raises(ValueError, match=setter.split("_")[1]):
            getattr(runner, setter)(bad)
    assert np.all(np.isfinite(_values(runner.step(0.01))))


def test_runners_document_their_accepted_ranges():
    """Every runner's docstring states the steps, states and parameters it accepts."""
    for name, runner in _runners().items():
        doc = type(runner).__doc__ or ""
        assert "Accepted ranges" in doc or "accepts the steps" in doc, name


# ---------------------------------------------------------------------- M2: bounded work


@pytest.mark.parametrize("kwargs", [{"dt": 1e-7}, {"t_end": 1e9}])
def test_sequence_rollout_of_unbounded_length_is_refused_up_front(kwargs):
    """``Sequence.rollout(dt=1e-7)`` ran for minutes (so did ``t_end=1e9``): refused at once,
    by the memory estimate the other rollouts use and the bound on Python-level steps."""
    seq = Sequence([Segment(REACH, goal=[1.0, 1.0])])
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="use a larger dt or a shorter t_end"):
        seq.rollout([0.0, 0.0], **kwargs)
    assert time.perf_counter() - t0 < 5.0


def test_sequence_rollout_of_too_many_python_steps_is_refused():
    """Within the memory bound, more than MAX_PYTHON_STEPS steps (a minute of work) are refused."""
    seq = Sequence([Segment(REACH, goal=[1.0, 1.0])])
    with pytest.raises(ValueError, match="steps, more than"):
        seq.rollout([0.0, 0.0], dt=1e-4, t_end=300.0)


@pytest.mark.parametrize("dt", [1e-9, 1e-300])
def test_obstacle_rollout_of_unbounded_length_is_refused_up_front(dt):
    """``obstacles.rollout(..., dt=1e-9)`` raised MemoryError for 14.9 GiB (1e-300: numpy's
    "maximum allowed dimension exceeded"): refused at once with a message naming dt."""
    with pytest.raises(ValueError, match="dt"):
        obstacles.rollout(REACH, [SteeringAngle(Obstacle([5.0, 5.0]))], dt=dt)


def test_tick_recorder_ring_buffer_stops_growing():
    """A recorder with ``max_rows`` keeps the last rows only: after 20 times as many rows its
    memory has not grown, and the log holds the last ``max_rows`` rows."""
    from dmpkit.robot.recording import TickRecorder

    row = np.zeros(7)

    def add(n):
        for _ in range(n):
            rec.add(float(rec.n), row, row, (row, row, row), row, row)

    tracemalloc.start()
    rec = TickRecorder(7, 7, capacity=10**9, max_rows=500)
    add(1000)
    after_1000 = tracemalloc.get_traced_memory()[0]
    add(19000)
    after_20000 = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    assert after_20000 <= after_1000 * 1.05
    t = rec.column("t")
    np.testing.assert_array_equal(t, np.arange(19500, 20000))
    assert rec.n_dropped == 19500


def test_execution_loop_long_run_keeps_a_bounded_log():
    """``ExecutionLoop(arm).run(1e12)`` is not refused; its log is a ring buffer of the last
    ``max_log_rows`` ticks, so memory stops growing (0.37 MiB per simulated second before)."""
    from dmpkit.robot import ExecutionLoop, arm_model

    class Enough(Exception):
        pass

    arm = arm_model()
    peaks = []
    for ticks in (1600, 6400):

        def stop(loop, ticks=ticks):
            if loop.tick >= ticks:
                raise Enough

        loop = ExecutionLoop(arm, callbacks=[stop], max_log_rows=300)
        tracemalloc.start()
        with pytest.raises(Enough):
            loop.run(1e12)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    assert peaks[1] <= peaks[0] * 1.05
    log = ExecutionLoop(arm, max_log_rows=300).run(2.0)
    assert len(log.t) == 300
    assert log.dropped_ticks == 840 - 300
    assert log.t[-1] == pytest.approx(2.0, abs=0.01)


# ---------------------------------------------------------------------- L3: event runners


def _no_action(runner):
    """An event's action (module level, so that it pickles)."""


@pytest.mark.parametrize("how", ["pickle", "copy", "deepcopy"])
def test_event_runner_copies_and_pickles(how):
    """pickle, copy.copy and copy.deepcopy of an EventRunner raised RecursionError; the copy
    now steps and fires like the original."""
    runner = EventRunner(REACH.start())
    runner.on(TimeReached(0.05), _no_action, name="late")
    twin = {
        "pickle": lambda r: pickle.loads(pickle.dumps(r)),
        "copy": copy.copy,
        "deepcopy": copy.deepcopy,
    }[how](runner)
    if how != "copy":
        for r in (runner, twin):
            for _ in range(10):
                r.step(0.01)
        np.testing.assert_array_equal(twin.y, runner.y)
        assert twin.log == runner.log == [(pytest.approx(0.05), "late")]
    else:
        assert twin.runner is runner.runner
        twin.step(0.01)
        assert runner.t == pytest.approx(0.01)


def test_velocity_zero_crossing_beyond_the_runners_dof_is_a_value_error():
    """``VelocityZeroCrossing(5)`` on a 2-DOF runner raised IndexError at the step; now a
    ValueError naming dof, when the event is registered and when it is evaluated."""
    runner = EventRunner(REACH.start())
    with pytest.raises(ValueError, match=r"dof \(5\)"):
        runner.on(VelocityZeroCrossing(5), _no_action)
    snap = __import__("dmpkit.primitives.events", fromlist=["Snapshot"]).Snapshot
    before = snap(0.0, np.zeros(2), np.zeros(2), None)
    with pytest.raises(ValueError, match=r"dof \(5\)"):
        VelocityZeroCrossing(5)(before, before)


# ---------------------------------------------------------------------- L4, L9: messages


def test_two_d_obstacle_on_a_pose_names_the_obstacle_dimension():
    """A 2-D obstacle on a CartesianDMP said "goal must have 2 entries"; the message now names
    the obstacles' dimension."""
    with pytest.raises(ValueError, match="obstacles are 2-D"):
        POSE.rollout(terms=[SteeringAngle(Obstacle([5.0, 5.0]))])
    with pytest.raises(ValueError, match="obstacles are 2-D"):
        POSE.start().step(0.01, terms=[SteeringAngle(Obstacle([5.0, 5.0]))])


def test_sequence_rollout_dt_5_names_dt():
    """``Sequence.rollout(dt=5)`` said "t must hold at least 3 samples"; it now names dt."""
    seq = Sequence([Segment(REACH, goal=[1.0, 1.0])])
    with pytest.raises(ValueError, match=r"^dt \(5 s\)"):
        seq.rollout([0.0, 0.0], dt=5)
    with pytest.raises(ValueError, match="t_end"):
        seq.rollout([0.0, 0.0], dt=0.01, t_end=0.015)


def test_feedforward_torque_of_nan_is_a_value_error():
    """``feedforward_torque(nan, 0, 0)`` returned NaN torques; it is now a ValueError naming q
    (the servo loop's own NaN guard is unchanged)."""
    from dmpkit.robot import ComputedTorqueController, arm_model

    ctrl = ComputedTorqueController(arm_model())
    with pytest.raises(ValueError, match="q contains NaN"):
        ctrl.feedforward_torque(np.nan, 0, 0)
    with pytest.raises(ValueError, match="qdd"):
        ctrl.feedforward_torque(0.0, 0.0, [0.0, 1.0])
    assert np.all(np.isfinite(ctrl.feedforward_torque(0.1, 0, 0)))


# ---------------------------------------------------------------------- aliasing


def _step_kwargs(kind, path):
    """Keywords that take the plain step (a zero coupling term) where the runner has one."""
    if path == "free" or kind in ("sequence", "events", "coupled"):
        return {}
    return {"coupling": np.zeros(6 if "cartesian" in kind else 2)}


def _arrays(out):
    if isinstance(out, tuple) and out and isinstance(out[0], tuple):
        return [a for o in out for a in o]
    return list(out)


@pytest.mark.parametrize("path", ["free", "coupled"])
@pytest.mark.parametrize("kind", RUNNERS)
def test_returned_arrays_do_not_alias_runner_state(kind, path):
    """Writing into what step and the state's properties return never changes the runner (with
    numba, ``yd[...] = 1e9`` changed ``runner.yd``): the runner's next step equals its twin's."""
    runner, twin = _runners()[kind], _runners()[kind]
    kwargs = _step_kwargs(kind, path)
    for r in (runner, twin):
        r.step(0.01, **kwargs)
    for a in _arrays(runner.step(0.01, **kwargs)):
        a[...] = 1e9
    twin.step(0.01, **kwargs)
    names = ["y", "yd", "ydd", "z", "goal", "state"]
    for name in names:
        value = getattr(runner, name, None)
        if value is None:
            continue
        for a in _arrays(value) if isinstance(value, tuple) else [value]:
            a[...] = 1e9
    np.testing.assert_array_equal(
        _values(runner.step(0.01, **kwargs)), _values(twin.step(0.01, **kwargs))
    )
    if hasattr(runner, "yd"):
        np.testing.assert_array_equal(runner.yd, twin.yd)


# ---------------------------------------------------------------------- the property test

SETTERS = {
    "discrete": ("set_duration", "set_state", "set_goal"),
    "rhythmic": ("set_period", "set_state", "set_amplitude", "set_baseline"),
    "cartesian": ("set_duration",),
    "superposition": (),
    "sequence": (),
    "events": ("set_duration", "set_state"),
    "periodic_cartesian": (),
    "coupled": (),
}

magnitudes = st.one_of(
    st.floats(min_value=-320, max_value=308).map(lambda e: 10.0**e),
    st.sampled_from([0.0, np.nan, np.inf, 1.7e308]),
)
signed = st.tuples(magnitudes, st.sampled_from([1.0, -1.0])).map(lambda p: p[0] * p[1])


@pytest.mark.parametrize("kind", RUNNERS)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_runner_refuses_or_returns_finite_values(kind, data):
    """Any step size, state and parameter (from 1e-320 to 1.7e308, NaN and inf included):
    the runner either refuses it with a ValueError or returns finite values, at every step."""
    runner = _runners()[kind]
    for _ in range(3):
        setter = data.draw(st.sampled_from((None, *SETTERS[kind])))
        if setter in ("set_duration", "set_period"):
            value = data.draw(magnitudes)
        elif setter is not None:
            value = [data.draw(signed) for _ in range(2)]
        if setter is not None:
            try:
                getattr(runner, setter)(value)
            except ValueError:
                pass
        dt = data.draw(magnitudes)
        try:
            out = runner.step(dt)
        except ValueError:
            continue
        assert np.all(np.isfinite(_values(out))), (setter, dt)


@pytest.mark.parametrize("kind", ["discrete", "rhythmic"])
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_runner_step_arguments_refused_or_finite(kind, data):
    """Coupling terms, phase coupling and phase stopping of any size (NaN and inf included):
    refused with a ValueError or finite results."""
    runner = _runners()[kind]
    kwargs = {
        "coupling": [data.draw(signed) for _ in range(2)],
        "phase_coupling": data.draw(signed),
    }
    if kind == "discrete":
        kwargs.update(
            measured=[data.draw(signed) for _ in range(2)],
            alpha_phase_stop=data.draw(magnitudes),
            alpha_pull=data.draw(magnitudes),
        )
    for name in data.draw(st.sets(st.sampled_from(sorted(kwargs)))):
        del kwargs[name]
    try:
        out = runner.step(0.002, **kwargs)
    except ValueError:
        return
    assert np.all(np.isfinite(_values(out))), kwargs
    assert np.all(np.isfinite(_values(runner.step(0.002))))


def test_contact_events_of_a_long_run_are_bounded():
    # Synthetic touches (labelled): one geom pair touching every other physics step, so each
    # touch opens a new event (no merge gap); a recorder keeping at most 4 events.
    from dmpkit.robot.physics import Touch
    from dmpkit.robot.recording import ContactRecorder

    recorder = ContactRecorder(0.0, 0.001, lambda i: f"g{i}", max_events=4)
    touch = Touch(force=1.0, weighted_position=np.zeros(3), position=np.zeros(3),
                  normal=np.array([0.0, 0.0, 1.0]))
    onsets = []
    for k in range(100):
        now = 0.001 * k
        if k % 2 == 0:
            onsets.append(now)
        recorder.update(now, {(0, 1): touch} if k % 2 == 0 else {})
    assert recorder.n_events == 50
    assert 4 <= len(recorder.events) < 8
    assert [e.t for e in recorder.since(47)] == pytest.approx(onsets[47:])
    assert recorder.since(50) == []
    with pytest.raises(ValueError, match="max_events"):
        ContactRecorder(0.0, 0.001, str, max_events=0)

"""Reliability of the numerics: range checks up front, wrapped phases, no silent NaN, setters
that copy and validate before changing state, runners on a snapshot of their model, scale-robust
online learners and a stream whose memory does not grow."""

from __future__ import annotations

import copy
import pickle
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import minimum_jerk
from dmpkit import DiscreteDMP, Trajectory
from dmpkit.learning.adaptive_frequency import AdaptiveFourierOscillator
from dmpkit.learning.rfwr import RFWR
from dmpkit.primitives.events import PhaseReached, TimeReached, VelocityZeroCrossing
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP, _periodicity
from dmpkit.primitives.rhythmic_online import OnlineRhythmicLearner
from dmpkit.primitives.streaming import StreamingDMP
from dmpkit.primitives.superposition import Superposition

T = np.linspace(0.0, 1.0, 200)
S = minimum_jerk(T)
Y = np.c_[S, 0.5 * np.sin(np.pi * S)]
TR = np.arange(0.0, 4.0, 0.002)
YR = np.sin(2 * np.pi * TR / 0.8)


@pytest.fixture(scope="module")
def discrete():
    return DiscreteDMP().fit(T, Y)


@pytest.fixture(scope="module")
def rhythmic():
    return RhythmicDMP().fit(TR, np.c_[YR, np.cos(2 * np.pi * TR / 0.8)])


# ---------------------------------------------------------------------- extreme numbers


def _runner_duration(dmp):
    runner = dmp.start()
    runner.set_duration(1e300)
    return runner.step(0.001)


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda d: d.rollout(duration=1e300), "would need about"),
        (lambda d: d.rollout(dt=1e-300), "would need about"),
        (lambda d: d.rollout(dt=1e-9, t_end=1e7), "use a larger dt or a shorter t_end"),
        (lambda d: d.start().step(1e-300), "at least 1e-12 of the time constant"),
        (_runner_duration, r"duration must be in \[1e-09, 1e\+09\]"),  # at the setter
        (lambda d: d.rollout(duration=1e-12, t_end=0.02), "must span at least 20 steps"),
        (lambda d: DiscreteDMP(alpha_z=1e-300).fit(T, Y), r"alpha_z must be in \[0.001"),
        (lambda d: DiscreteDMP(alpha_z=1e300).fit(T, Y), r"alpha_z must be in \[0.001"),
        (lambda d: DiscreteDMP(beta_z=1e-300).fit(T, Y), "beta_z must be in"),
        (lambda d: DiscreteDMP(width_scale=1e-300).fit(T, Y), "width_scale must be in"),
        (lambda d: DiscreteDMP(hold=1e6).fit(T, Y), r"hold must be in \[0, 100\]"),
        (lambda d: DiscreteDMP(100000).fit(T, Y), "n_basis must be at most 10000"),
        (lambda d: DiscreteDMP(5000, hold=50).fit(np.linspace(0, 1, 20000), np.ones(20000)),
         "the fit of 1 demonstration"),
        (lambda d: DiscreteDMP(convergence=1e-300).fit(T, Y), "convergence must be in"),
    ],
)
def test_extreme_discrete_arguments_are_refused_up_front(discrete, call, fragment):
    with pytest.raises(ValueError, match=fragment):
        call(discrete)


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda r: RhythmicDMP().fit(TR, YR, period=0.0015), "0.75 samples per cycle"),
        (lambda r: RhythmicDMP().fit(TR, YR, period=1e-9), "at least 20 are needed"),
        (lambda r: RhythmicDMP(frequency_ratios=[1, 10**6]).fit(TR, np.c_[YR, YR]),
         "frequency ratio 1000000"),
        (lambda r: r.rollout(frequency=1e4), "samples per cycle"),
        (lambda r: r.rollout(dt=1e-300), "at least 1e-12"),
        (lambda r: r.rollout(t_end=1e12), "would need about"),
        (lambda r: r.start().step(1e-300), "at least 1e-12"),
        (lambda r: RhythmicDMP(alpha_z=1e-300).fit(TR, YR), "alpha_z must be in"),
        (lambda r: RhythmicDMP(10, width_scale=0.01).fit(TR, YR), "width_scale must be in"),
        (lambda r: RhythmicDMP(10**6).fit(TR, YR), "n_basis must be at most"),
    ],
)
def test_extreme_rhythmic_arguments_are_refused_up_front(rhythmic, call, fragment):
    with pytest.raises(ValueError, match=fragment):
        call(rhythmic)


def test_a_low_frequency_rollout_stays_small_and_right(rhythmic):
    # period 1e9 s: the limit-cycle start no longer uses the caller's step (which would ask
    # for 1e12 samples); over 1 s the oscillation barely moves from its start.
    traj = rhythmic.rollout(frequency=1e-9, t_end=1.0)
    start, _ = rhythmic.limit_cycle_state(0.0, frequency=1e-9)
    assert traj.n_samples == 1001
    np.testing.assert_allclose(traj.y, np.broadcast_to(start, traj.y.shape), atol=1e-6)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(
    log_duration=st.floats(-15, 15),
    log_dt=st.floats(-15, 2),
    log_t_end=st.floats(-15, 15),
)
def test_rollout_arguments_give_an_error_or_a_movement_within_its_bounds(
    discrete, log_duration, log_dt, log_t_end
):
    duration, dt, t_end = 10.0**log_duration, 10.0**log_dt, 10.0**log_t_end
    try:
        traj = discrete.rollout(duration=duration, dt=dt, t_end=t_end)
    except ValueError as exc:
        assert str(exc)
        return
    assert traj.n_samples <= 2**31 and np.all(np.isfinite(traj.y))
    # The learned reach never leaves the box of its demonstration by more than a few per cent.
    assert np.all(traj.y >= Y.min(axis=0) - 0.05) and np.all(traj.y <= Y.max(axis=0) + 0.05)


@pytest.mark.parametrize("alpha_z", [1e-3, 1e5])
def test_gains_at_the_ends_of_their_range_still_reproduce_the_demo(alpha_z):
    dmp = DiscreteDMP(alpha_z=alpha_z).fit(T, Y)
    replay = dmp.rollout(dt=T[1])
    assert np.abs(replay.y[: T.size] - Y).max() < 1e-3


def test_phases_are_wrapped(rhythmic):
    big = 1e17
    np.testing.assert_allclose(
        rhythmic.rollout(phase=big).y, rhythmic.rollout(phase=big % (2 * np.pi)).y, atol=1e-12
    )
    assert np.ptp(rhythmic.rollout(phase=big).y) > 1.0
    a = rhythmic.start(phase=big)
    b = rhythmic.start(phase=big % (2 * np.pi))
    np.testing.assert_allclose(a.step(0.001)[0], b.step(0.001)[0], atol=1e-12)


def test_periodicity_ignores_empty_bins_and_a_nan_score_is_refused(monkeypatch):
    times = np.array([0.0, 0.5, 1.0])
    score = _periodicity(times, np.array([[0.0], [1.0], [0.0]]), 0.1)
    assert np.isfinite(score)
    import dmpkit.primitives.rhythmic_dmp as rhythmic_module

    monkeypatch.setattr(rhythmic_module, "_periodicity", lambda *args: float("nan"))
    with pytest.raises(ValueError, match="does not look periodic"):
        RhythmicDMP().fit(TR, YR, period=0.8)


# ---------------------------------------------------------------------- NaN


def test_superposition_refuses_nan_from_its_ik(rhythmic):
    def bad_ik(x):
        return np.array([np.nan, x[0]])

    model = Superposition(rhythmic, ik=bad_ik)
    with pytest.raises(ValueError, match=r"ik\(x\) at x = \[0.1\] returned a non-finite"):
        model.start(rest=[0.1])
    with pytest.raises(ValueError, match="same length"):
        Superposition(rhythmic, ik=lambda x: np.ones(int(1 + 100 * abs(x[0])))).rollout(
            rest=[0.1], rest_goal=[0.3], t_end=0.05
        )


def test_event_thresholds_must_be_finite():
    for make in (lambda: TimeReached(np.nan), lambda: PhaseReached(np.inf)):
        with pytest.raises(ValueError, match="must be finite"):
            make()
    with pytest.raises(ValueError, match="dof must be >= 0"):
        VelocityZeroCrossing(-1)


class _Nan:
    def __init__(self, n_dof: int, after: int):
        self.y = np.zeros(n_dof)
        self.yd = np.zeros(n_dof)
        self.ydd = np.zeros(n_dof)
        self.after = after
        self.calls = 0

    def step(self, dt):
        self.calls += 1
        y = self.y.copy()
        if self.calls > self.after:
            y[0] = np.nan
        return y, self.yd.copy(), self.ydd.copy()


def test_execution_loop_raises_or_stops_on_the_first_non_finite_command():
    from dmpkit.robot import ExecutionLoop, arm_model
    from dmpkit.robot.loop import NonFiniteCommandError

    model = arm_model()
    loop = ExecutionLoop(model)
    start = loop.q_des.copy()
    runner = _Nan(7, after=5)
    runner.y = start.copy()
    loop.bind(runner, loop.joint_names)
    with pytest.raises(NonFiniteCommandError, match=r"tick 6 .*commanded a non-finite state"):
        loop.run(0.5)

    loop = ExecutionLoop(model, on_nonfinite="stop")
    runner = _Nan(7, after=5)
    runner.y = start.copy()
    loop.bind(runner, loop.joint_names)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = loop.run(0.5)
    assert len(caught) == 1 and "run stopped" in str(caught[0].message)
    assert loop.stopped is not None and runner.calls == 6
    assert log.t[-1] < 0.05  # stopped at the first NaN, not 0.5 s of zero torque
    assert np.all(np.isfinite(log.q_des))
    with pytest.raises(ValueError, match="on_nonfinite"):
        ExecutionLoop(model, on_nonfinite="ignore")


# ---------------------------------------------------------------------- state


def test_setters_copy_their_input(discrete, rhythmic):
    goal = np.array([1.5, 0.2])
    runner = discrete.start()
    runner.set_goal(goal)
    goal[:] = 1e9
    np.testing.assert_array_equal(runner.goal_target, [1.5, 0.2])
    runner.step(0.01)
    assert np.all(np.abs(runner.y) < 10)
    r = rhythmic.start(filter_changes=False)
    base, amp = np.array([0.3, 0.1]), np.array([2.0, 1.0])
    r.set_baseline(base)
    r.set_amplitude(amp)
    base[:], amp[:] = 1e9, 1e9
    np.testing.assert_array_equal(r.baseline, [0.3, 0.1])
    np.testing.assert_array_equal(r.amplitude, [2.0, 1.0])


def test_set_state_validates_everything_before_it_changes_anything(discrete, rhythmic):
    for runner in (discrete.start(), rhythmic.start()):
        y_before, yd_before = runner.y.copy(), runner.yd.copy()
        with pytest.raises(ValueError, match="yd contains NaN"):
            runner.set_state([5.0, 5.0], [0.0, np.nan])
        np.testing.assert_array_equal(runner.y, y_before)
        np.testing.assert_array_equal(runner.yd, yd_before)


def test_runners_hold_a_snapshot_of_their_model():
    dmp = RhythmicDMP().fit(TR, YR)
    twin = copy.deepcopy(dmp)
    live, reference = dmp.start(), twin.start()
    dmp.fit(TR, 3 * np.sin(4 * np.pi * TR / 0.8), period=0.8)
    dmp.weights_ *= 7
    for _ in range(200):
        np.testing.assert_array_equal(live.step(0.002)[0], reference.step(0.002)[0])
    disc = DiscreteDMP().fit(T, Y)
    live, reference = disc.start(), copy.deepcopy(disc).start()
    disc.weights_ *= -3  # in place: the runner must not follow
    for _ in range(100):
        np.testing.assert_array_equal(live.step(0.005)[0], reference.step(0.005)[0])


def test_rfwr_refit_with_bad_data_keeps_the_fitted_model():
    X = np.linspace(0, 1, 100)[:, None]
    y = np.sin(6 * X[:, 0])
    model = RFWR().fit(X, y, random_state=0)
    before = model.predict(X)
    bad = X.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="X contains NaN"):
        model.fit(bad, y)
    np.testing.assert_array_equal(model.predict(X), before)


def test_rfwr_learns_extreme_output_scales():
    X = np.linspace(0, 1, 100)[:, None]
    y = np.sin(6 * X[:, 0])
    # By default an extreme output is divided by its largest magnitude: the same model as one
    # told that normalisation of the unscaled output.
    base = RFWR(norm_out=np.abs(y).max()).fit(X, y, random_state=0).predict(X)
    for scale in (1e300, 1e-300):
        scaled = RFWR().fit(X, scale * y, random_state=0).predict(X)
        np.testing.assert_allclose(scaled / scale, base, rtol=1e-6, atol=1e-9)


# ---------------------------------------------------------------------- online learners


def _signal(amplitude: float, offset: float, dt: float = 0.002, seconds: float = 25.0):
    t = np.arange(0.0, seconds, dt)
    wave = np.sin(2 * np.pi * 1.3 * t) + 0.3 * np.sin(2 * np.pi * 2.6 * t + 0.5)
    return dt, amplitude * wave + offset


@pytest.mark.slow
@settings(max_examples=6, deadline=None)
@given(log_amplitude=st.floats(-3, 5), offset=st.floats(-3, 3))
def test_adaptive_oscillator_locks_at_any_amplitude(log_amplitude, offset):
    amplitude = 10.0**log_amplitude
    dt, y = _signal(amplitude, offset * amplitude)
    afo = AdaptiveFourierOscillator(1, frequency=1.0)
    afo.run(dt, y)
    assert abs(afo.frequency - 1.3) < 0.02 * 1.3
    np.testing.assert_allclose(afo.baseline, [offset * amplitude], atol=0.05 * amplitude)


@pytest.mark.slow
def test_online_learner_at_amplitude_1000_and_on_a_constant():
    dt, y = _signal(1000.0, 0.0)
    learner = OnlineRhythmicLearner(1, frequency=1.0)
    for k, sample in enumerate(y):
        learner.update(k * dt, sample)
    assert abs(learner.frequency - 1.3) < 0.02 * 1.3
    constant = OnlineRhythmicLearner(1, frequency=1.0)
    for k in range(5000):
        constant.update(k * 0.002, 1.0)
    assert constant.frequency == pytest.approx(1.0)
    np.testing.assert_allclose(constant.oscillator.baseline, [1.0])
    np.testing.assert_allclose(constant.oscillator.amplitude, [0.0])


def test_adaptive_oscillator_refuses_inputs_out_of_range():
    afo = AdaptiveFourierOscillator(1, frequency=1.0)
    with pytest.raises(ValueError, match=r"dt .* is too long for the oscillator"):
        afo.update(0.1, [0.0])
    with pytest.raises(ValueError, match="y must be at most 1e\\+150"):
        afo.update(0.001, [1e200])


# ---------------------------------------------------------------------- streaming


def test_stream_memory_is_constant_and_its_fit_equals_the_batch_fit():
    n = 4000
    t = np.linspace(0.0, 1.0, n)
    s = minimum_jerk(t)
    demo = Trajectory(t, np.c_[s, s**2], np.c_[30 * t**2 * (1 - t) ** 2, 0 * t],
                      np.c_[60 * t * (1 - t) * (1 - 2 * t), 0 * t])
    stream = StreamingDMP(DiscreteDMP(30), demo.duration)
    sizes = []
    for k in range(n):
        stream.update(demo.t[k], demo.y[k], demo.yd[k], demo.ydd[k])
        if k + 1 in (100, n):
            sizes.append(len(pickle.dumps(stream)))
    assert abs(sizes[1] - sizes[0]) < 16  # the sample counter's bytes, nothing per sample
    batch = DiscreteDMP(30, learner="lwr").fit(demo)
    scale = np.abs(batch.weights_).max()
    np.testing.assert_allclose(stream.to_dmp().weights_, batch.weights_, atol=1e-9 * scale)
    with pytest.raises(ValueError, match="keep_rows=True"):
        stream.regression_rows()
    kept = StreamingDMP(DiscreteDMP(30), demo.duration, keep_rows=True)
    kept.extend(demo.t, demo.y, demo.yd, demo.ydd)
    s_rows, _, _ = kept.regression_rows()
    assert s_rows.size > n


@pytest.mark.parametrize("scale", [1e-300, 1e-150, 1e150, 1e300])
def test_extreme_amplitudes_are_learned_like_unit_ones(scale):
    unit = DiscreteDMP().fit(T, Y).rollout().y
    np.testing.assert_allclose(DiscreteDMP().fit(T, scale * Y).rollout().y / scale, unit,
                               rtol=1e-6, atol=1e-9)
    unit = RhythmicDMP().fit(TR, YR).rollout().y
    np.testing.assert_allclose(RhythmicDMP().fit(TR, scale * YR).rollout().y / scale, unit,
                               rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("scale", [1e-300, 1e-10, 1e10, 1e300])
def test_demonstration_time_scales_out_of_range_are_refused(scale):
    with pytest.raises(ValueError, match=r"duration must be in \[1e-09, 1e\+09\]"):
        DiscreteDMP().fit(T * scale, Y)
    with pytest.raises(ValueError, match=r"duration must be in \[1e-09, 1e\+09\]"):
        RhythmicDMP().fit(TR * scale, YR)


def test_stream_keeps_a_copy_of_its_goal():
    goal = np.array([1.0, 0.5])
    stream = StreamingDMP(DiscreteDMP(10), 1.0, goal=goal)
    goal[:] = 1e9
    stream.extend(T, Y)
    np.testing.assert_array_equal(stream.to_dmp().goal_, [1.0, 0.5])


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["hoffmann2009", "schaal2003"])
def test_queued_updates_equal_one_chunk_and_refusals_change_nothing(formulation):
    one = StreamingDMP(DiscreteDMP(20, formulation), 1.0)
    chunk = StreamingDMP(DiscreteDMP(20, formulation), 1.0)
    for k in range(T.size):
        one.update(T[k], Y[k])
        if k == 50:
            with pytest.raises(ValueError, match="t must increase"):
                one.update(T[k], Y[k])
            with pytest.raises(ValueError, match="y must have 2 entries"):
                one.update(T[k] + 1e-6, Y[k, :1])
            assert one.n_samples_ == 51
    chunk.extend(T, Y)
    assert one.n_samples_ == chunk.n_samples_ == T.size
    scale = np.abs(chunk.to_dmp().weights_).max()
    np.testing.assert_allclose(one.to_dmp().weights_, chunk.to_dmp().weights_,
                               atol=1e-12 * scale)

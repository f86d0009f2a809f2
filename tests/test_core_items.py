"""The smaller items of issue 27: start velocity under a moved goal, float grids, DMPs from
weights, runner reset and time setting, pose DMP weights, short rhythmic clips, limits.

The demonstrations here are synthesised (labelled in each test): analytic curves.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from dmpkit import DiscreteDMP


def moving_start_demo(n: int = 201, duration: float = 1.0):
    """Synthesised: a reach that starts in motion (0.3 and 2 units/s) and ends at rest."""
    t = np.linspace(0.0, duration, n)
    u = t / duration
    step = 10 * u**3 - 15 * u**4 + 6 * u**5
    y = np.stack([0.3 * t + 0.7 * step, np.sin(2 * t) * (1 - step) + 1.5 * step], axis=1)
    return t, y


# ---------------------------------------------------------------------- a. start velocity
@pytest.mark.parametrize("formulation", ["ijspeert2013", "schaal2003"])
def test_amplitude_scaled_start_velocity_reaches_a_moved_goal(formulation):
    t, y = moving_start_demo()
    dmp = DiscreteDMP(30, formulation).fit(t, y)
    assert np.all(np.abs(dmp.start_velocity_) > 0.2)  # the demonstration starts in motion
    goal = dmp.start_ + 2.5 * (dmp.goal_ - dmp.start_)
    replay = dmp.rollout()
    moved = dmp.rollout(goal=goal)
    ratio = (goal - dmp.start_) / (dmp.goal_ - dmp.start_)
    # The amplitude-scaled system is linear in (y - y0, yd0, g - y0): the replay to the moved
    # goal is the demonstration's replay scaled by the ratio, start velocity included.
    np.testing.assert_allclose(
        moved.y - dmp.start_, ratio * (replay.y - dmp.start_), atol=1e-9 * np.abs(goal).max()
    )
    np.testing.assert_allclose(moved.yd[0], ratio * dmp.start_velocity_, rtol=1e-12)
    miss = np.abs(moved.y[-1] - goal) / np.abs(goal - dmp.start_)
    reproduced = np.abs(replay.y[-1] - dmp.goal_) / np.abs(dmp.goal_ - dmp.start_)
    np.testing.assert_allclose(miss, reproduced, rtol=1e-6, atol=1e-9)
    # The batched (affine) path scales each member's start velocity the same way.
    batch = dmp.rollout(goal=np.stack([goal, dmp.goal_]))
    np.testing.assert_allclose(batch.y[0], moved.y, atol=1e-9)
    np.testing.assert_allclose(batch.y[1], replay.y, atol=1e-9)
    # A given start velocity is used as given.
    given = dmp.rollout(goal=goal, start_velocity=dmp.start_velocity_)
    np.testing.assert_allclose(given.yd[0], dmp.start_velocity_)


def test_minjerk_start_velocity_is_not_amplitude_scaled():
    t, y = moving_start_demo()
    dmp = DiscreteDMP(30).fit(t, y)
    moved = dmp.rollout(goal=dmp.goal_ + 1.0)
    np.testing.assert_allclose(moved.yd[0], dmp.start_velocity_, rtol=1e-12)


# ---------------------------------------------------------------------- b. float grids
def test_rollout_keeps_the_last_sample_of_a_single_precision_step():
    # Synthesised 47-frame clip at 30 Hz whose step is stored in single precision.
    step = float(np.float32(0.0333333015))
    t = np.arange(47) * step
    y = np.stack([np.sin(t), 2 * np.cos(t)], axis=1)
    dmp = DiscreteDMP(20).fit(t, y)
    assert dmp.duration_ / (1 / 30) < 46  # floor would drop the last frame
    replay = dmp.rollout(dt=1 / 30)
    assert replay.t.size == 47
    assert replay.t[-1] == dmp.duration_
    assert np.all(np.diff(replay.t) > 0)
    np.testing.assert_allclose(np.diff(replay.t), dmp.duration_ / 46, rtol=1e-12)
    batch = dmp.rollout(dt=1 / 30, weights=np.stack([dmp.weights_] * 2))
    assert batch.t.size == 47 and batch.t[-1] == dmp.duration_
    np.testing.assert_allclose(batch.y[0], replay.y, atol=1e-9)
    # A step that does not divide the duration keeps floor's grid.
    assert dmp.rollout(dt=0.05).t.size == int(dmp.duration_ / 0.05) + 1


# ---------------------------------------------------------------------- c. from weights
@pytest.mark.parametrize("formulation", ["minjerk", "ijspeert2013", "schaal2003"])
def test_from_weights_matches_the_fitted_model(tmp_path, formulation):
    from dmpkit.data.modelfile import load_model, save_model

    t, y = moving_start_demo()
    fitted = DiscreteDMP(25, formulation).fit(t, y)
    built = DiscreteDMP.from_weights(
        fitted.weights_, start=fitted.start_, goal=fitted.goal_, duration=fitted.duration_,
        start_velocity=fitted.start_velocity_, formulation=formulation, names=["a", "b"],
    )
    assert built.n_basis == 25 and built.dof_names_ == ["a", "b"]
    np.testing.assert_array_equal(built.centres_, fitted.centres_)
    goal = fitted.goal_ + np.array([0.4, -0.2])
    np.testing.assert_allclose(built.rollout(goal=goal).y, fitted.rollout(goal=goal).y, atol=1e-12)
    runner = built.start()
    for _ in range(100):
        runner.step(0.001)
    np.testing.assert_allclose(runner.y, fitted.rollout(t_end=0.1).y[-1], atol=1e-9)
    path = save_model(built, tmp_path / "m.json")
    loaded = load_model(path)
    np.testing.assert_allclose(loaded.rollout().y, built.rollout().y, atol=1e-12)


def test_from_weights_zero_weights_minjerk_is_the_minimum_jerk_step():
    dmp = DiscreteDMP.from_weights(np.zeros((1, 30)), start=[0.0], goal=[2.0], duration=2.0)
    replay = dmp.rollout(dt=0.01)
    u = replay.t / 2.0
    # The transport term is the minimum-jerk step as the kernels represent it (item of the
    # formulation), so the replay follows it to the fit's accuracy of that step.
    np.testing.assert_allclose(replay.y[:, 0], 2.0 * (10 * u**3 - 15 * u**4 + 6 * u**5), atol=0.02)


def test_from_weights_refuses_bad_input():
    with pytest.raises(ValueError, match="columns"):
        DiscreteDMP.from_weights(np.zeros((2, 10)), start=[0, 0], goal=[1, 1], duration=1.0,
                                 n_basis=12)
    with pytest.raises(ValueError, match="start"):
        DiscreteDMP.from_weights(np.zeros((2, 10)), start=[0], goal=[1, 1], duration=1.0)
    with pytest.raises(ValueError, match="weights"):
        DiscreteDMP.from_weights(np.full((1, 10), np.nan), start=[0], goal=[1], duration=1.0)
    with pytest.raises(ValueError, match="rfwr"):
        DiscreteDMP.from_weights(np.zeros((1, 10)), start=[0], goal=[1], duration=1.0,
                                 learner="rfwr")
    with pytest.raises(ValueError, match="duration"):
        DiscreteDMP.from_weights(np.zeros((1, 10)), start=[0], goal=[1], duration=-1.0)


# ---------------------------------------------------------------------- d. reset, time, phase
@pytest.mark.parametrize("formulation", ["minjerk", "schaal2003"])
def test_runner_set_time_is_the_replay_at_that_time(formulation):
    t, y = moving_start_demo()
    dmp = DiscreteDMP(30, formulation).fit(t, y)
    replay = dmp.rollout()  # dt = 1 ms
    runner = dmp.start()
    for _ in range(300):
        runner.step(0.002, coupling=np.array([5.0, -5.0]))  # away from the replay
    runner.set_goal(dmp.goal_ + 1.0)
    runner.set_time(0.5)
    # The same exact step map on the same grid: equal to rounding (1e-9 of the extent).
    assert runner.t == 0.5
    np.testing.assert_allclose(runner.y, replay.y[500], atol=1e-9)
    np.testing.assert_allclose(runner.yd, replay.yd[500], atol=1e-8)
    np.testing.assert_allclose(runner.goal, dmp.goal_)
    # movement_primitives' test_set_current_time: another step's replay agrees to its
    # discretisation (the forcing term over a 10 ms step), far below its 0.01.
    runner.set_time(0.5, dt=0.01)
    np.testing.assert_allclose(runner.y, replay.y[500], atol=1e-4)
    # Stepping on from there continues the replay.
    runner.set_time(0.5)
    for _ in range(100):
        runner.step(0.001)
    np.testing.assert_allclose(runner.y, replay.y[600], atol=1e-9)
    runner.reset()
    assert runner.t == 0.0
    np.testing.assert_array_equal(runner.y, dmp.start_)
    np.testing.assert_allclose(runner.yd, dmp.start_velocity_)
    assert runner.phase == float(dmp.phase_system.phase(dmp.phase_system.initial_state()))


@pytest.mark.parametrize("formulation", ["minjerk", "schaal2003"])
def test_runner_set_phase(formulation):
    t, y = moving_start_demo()
    dmp = DiscreteDMP(30, formulation).fit(t, y)
    runner = dmp.start()
    runner.set_phase(0.4)
    assert abs(runner.phase - 0.4) < 1e-9
    replay = dmp.rollout(t_end=runner.t, dt=runner.t / np.ceil(runner.t / 0.001 - 1e-9))
    np.testing.assert_allclose(runner.y, replay.y[-1], atol=1e-9)
    limit = 1.0 - float(dmp.phase_system.phase(dmp.phase_system.initial_state()))
    with pytest.raises(ValueError, match="phase"):
        runner.set_phase(limit)
    with pytest.raises(ValueError, match="phase"):
        runner.set_phase(1.5)
    with pytest.raises(ValueError, match="t"):
        runner.set_time(-1.0)


def test_rhythmic_runner_set_phase_and_reset():
    from dmpkit import RhythmicDMP

    # Synthesised: two periods of a two-DOF oscillation.
    t = np.arange(0.0, 4 * np.pi + 1e-9, 0.01)
    dmp = RhythmicDMP(25).fit(t, np.stack([np.sin(t), np.cos(2 * t)], axis=1))
    runner = dmp.start()
    for _ in range(200):
        runner.step(0.01)
    runner.set_phase(1.0)
    fresh = dmp.start(phase=1.0)
    np.testing.assert_allclose(runner.y, fresh.y, atol=1e-12)
    np.testing.assert_allclose(runner.yd, fresh.yd, atol=1e-12)
    for _ in range(50):
        runner.step(0.01)
        fresh.step(0.01)
    np.testing.assert_allclose(runner.y, fresh.y, atol=1e-10)
    runner.set_amplitude(2 * dmp.amplitude_)
    runner.reset()
    started = dmp.start()
    assert runner.t == 0.0 and runner.phase == started.phase
    np.testing.assert_allclose(runner.y, started.y, atol=1e-12)
    np.testing.assert_allclose(runner.amplitude, dmp.amplitude_)


# ---------------------------------------------------------------------- e. pose DMP
def synthetic_pose(turn: float, shift: float, n: int = 300, duration: float = 1.0):
    """Synthesised: a curved reach and a turn about a tilted axis, at rest at both ends."""
    from dmpkit import PoseTrajectory
    from dmpkit.numerics import quaternion as quat

    t = np.linspace(0.0, duration, n)
    u = t / duration
    m = 10 * u**3 - 15 * u**4 + 6 * u**5
    p = np.stack([0.4 * m + shift, 0.1 * np.sin(np.pi * m), 0.2 * m], axis=1)
    axis = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
    q = quat.exp((turn * m)[:, None] * axis)
    return PoseTrajectory(t, p, q)


def test_cartesian_weights_are_public_and_settable():
    from dmpkit import CartesianDMP

    demo = synthetic_pose(1.0, 0.0)
    dmp = CartesianDMP(20).fit(demo)
    w = dmp.weights_
    assert w.shape == (6, 20)
    np.testing.assert_array_equal(dmp.position_weights_, w[:3])
    np.testing.assert_array_equal(dmp.orientation_weights_, w[3:])
    w[0] += 100.0  # a copy
    assert not np.allclose(dmp.weights_[0], w[0])
    before = dmp.rollout()
    dmp.weights_ = w
    after = dmp.rollout()
    assert np.abs(after.positions[:, 0] - before.positions[:, 0]).max() > 1e-3
    np.testing.assert_allclose(after.positions[:, 1:], before.positions[:, 1:], atol=1e-12)
    with pytest.raises(ValueError, match="weights_"):
        dmp.weights_ = w[:, :5]


def test_cartesian_fits_several_demonstrations():
    from dmpkit import CartesianDMP

    demos = [synthetic_pose(1.0, 0.0), synthetic_pose(1.2, 0.1), synthetic_pose(0.8, -0.1)]
    joint = CartesianDMP(20).fit(demos)
    np.testing.assert_allclose(
        joint.start_position_, np.mean([d.positions[0] for d in demos], axis=0), atol=1e-12
    )
    # The joint fit replays each demonstration's start and goal with one set of weights; its
    # error is the demonstrations' spread about their common shape, well below the spread.
    for demo in demos:
        replay = joint.rollout(
            start_position=demo.positions[0], start_orientation=demo.quaternions[0],
            goal_position=demo.positions[-1], goal_orientation=demo.quaternions[-1],
            dt=demo.t[1] - demo.t[0],
        )
        assert np.abs(replay.positions - demo.positions).max() < 0.02
        np.testing.assert_allclose(replay.positions[-1], demo.positions[-1], atol=5e-3)
    single = CartesianDMP(20).fit([demos[0]])
    alone = CartesianDMP(20).fit(demos[0])
    np.testing.assert_allclose(single.weights_, alone.weights_, atol=1e-10)
    with pytest.raises(TypeError, match="PoseTrajectory"):
        CartesianDMP(20).fit([demos[0], "x"])


def test_cartesian_runner_phase_stopping():
    from dmpkit import CartesianDMP

    demo = synthetic_pose(1.0, 0.0)
    dmp = CartesianDMP(20).fit(demo)
    free, held = dmp.start(), dmp.start()
    stuck = demo.positions[0] + np.array([0.0, 0.0, 0.0])
    for _ in range(300):
        free.step(0.001)
        held.step(0.001, measured_position=stuck, measured_orientation=demo.quaternions[0],
                  alpha_phase_stop=1e4, alpha_pull=0.0)
    # The robot stays at the start: the held phase advances less than the free one, and the
    # plan moves correspondingly less.
    assert held.phase > free.phase + 0.05  # the exponential phase decreases from 1
    assert np.linalg.norm(held.position - stuck) < np.linalg.norm(free.position - stuck)
    # With the measured pose equal to the plan's, phase stopping changes nothing.
    same, ref = dmp.start(), dmp.start()
    for _ in range(100):
        ref.step(0.001)
        same.step(0.001, measured_position=same.position, measured_orientation=same.orientation,
                  alpha_phase_stop=1e4, alpha_pull=10.0)
    np.testing.assert_allclose(same.position, ref.position, atol=1e-10)
    assert abs(same.phase - ref.phase) < 1e-12


# ---------------------------------------------------------------------- f. one-cycle clips
def test_rhythmic_one_period_without_its_closing_sample_is_fitted():
    from dmpkit import RhythmicDMP

    t = np.arange(0, 2 * np.pi, 0.01)  # synthesised: one period of sin, no closing sample
    assert t[-1] < 2 * np.pi
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # it closes: no warning
        dmp = RhythmicDMP(25).fit(t, np.sin(t), period=2 * np.pi)
    replay = dmp.rollout(dt=0.01)
    assert np.abs(replay.y[: t.size, 0] - np.sin(t)).max() < 1e-3
    with pytest.raises(ValueError, match="shorter than one period"):
        RhythmicDMP(25).fit(t[:-5], np.sin(t[:-5]), period=2 * np.pi)


def test_rhythmic_one_cycle_that_does_not_close_is_fitted_with_a_warning():
    from dmpkit import RhythmicDMP

    # Synthesised walk-like cycle: the knee ends 0.6 above its start.
    t = np.linspace(0.0, 1.0, 121)
    ph = 2 * np.pi * t
    y = np.stack([np.sin(ph), 0.5 * np.cos(ph) + 0.6 * t, 0.3 * np.sin(2 * ph)], axis=1)
    with pytest.warns(UserWarning, match=r"knee by 0\.6 ") as record:
        dmp = RhythmicDMP(25).fit(t, y, period=1.0, names=["hip", "knee", "ankle"])
    message = str(record[0].message)
    assert "hip" not in message and "ankle" not in message
    assert dmp.periodicity_ < dmp.min_periodicity  # refused by the score before
    replay = dmp.rollout(dt=t[1])
    # The closing joints are reproduced; the knee's gap is shared out by the periodic basis.
    assert np.abs(replay.y[:120, [0, 2]] - y[:120, [0, 2]]).max() < 0.02
    # A ramp is no cycle.
    with pytest.raises(ValueError, match="does not return to its start"):
        RhythmicDMP(25).fit(t, np.stack([np.sin(ph), 3 * t], axis=1), period=1.0)
    # Two periods are still judged by the periodicity score.
    t2 = np.linspace(0.0, 2.0, 241)
    with pytest.raises(ValueError, match="periodicity score"):
        RhythmicDMP(25).fit(t2, np.sin(2 * np.pi * t2) + 2.0 * t2, period=1.0)


# ---------------------------------------------------------------------- g. limits
def limited_run(dmp, limits, n=1500, dt=0.001, goal=None):
    runner = dmp.start(limits=limits, goal=goal)
    states = [(runner.y, runner.yd, runner.ydd, runner.phase)]
    for _ in range(n):
        runner.step(dt)
        states.append((runner.y, runner.yd, runner.ydd, runner.phase))
    y, yd, ydd, phase = (np.array(c) for c in zip(*states, strict=True))
    return runner, y, yd, ydd, phase


def test_discrete_runner_honours_limits():
    from dmpkit.primitives.limits import Limits

    t, y = moving_start_demo()
    dmp = DiscreteDMP(30).fit(t, y)
    free = dmp.rollout(t_end=1.5)
    vmax, amax = 0.8 * np.abs(free.yd).max(axis=0), 0.6 * np.abs(free.ydd).max(axis=0)
    lo, hi = free.y.min(axis=0) - 0.1, free.y.max(axis=0) - 0.05  # the peak is cut off
    limits = Limits(position=(lo, hi), velocity=vmax, acceleration=amax)
    _, ys, yds, ydds, _ = limited_run(dmp, limits)
    eps = 1e-12
    assert np.all(ys >= lo - eps) and np.all(ys <= hi + eps)
    assert np.all(np.abs(yds[1:]) <= vmax + eps)
    assert np.all(np.abs(ydds[1:]) <= amax + eps)
    # The velocity changes by at most a_max dt per step except where a position bound stops it.
    dv = np.abs(np.diff(yds, axis=0))
    at_bound = (np.abs(ys[1:] - lo) < eps) | (np.abs(ys[1:] - hi) < eps)
    assert np.all((dv <= amax * 0.001 * (1 + 1e-9) + eps) | at_bound)
    # The limits were active (the unlimited plan exceeds them) ...
    assert np.any(np.abs(free.yd) > vmax) and np.any(free.y > hi)
    # ... and the movement still comes to rest at its goal, or at the bound the goal is beyond.
    _, y_long, *_ = limited_run(dmp, limits, n=4000)
    np.testing.assert_allclose(y_long[-1], np.clip(dmp.goal_, lo, hi), atol=1e-3)
    # Limits that never bind change nothing.
    loose = Limits(position=(-1e3, 1e3), velocity=1e3, acceleration=1e6)
    _, y_loose, *_ = limited_run(dmp, loose)
    np.testing.assert_allclose(y_loose, free.y, atol=1e-9)


def test_limits_hold_a_goal_outside_the_bounds_at_the_bound_and_slow_the_phase():
    from dmpkit.primitives.limits import Limits

    t, y = moving_start_demo()
    dmp = DiscreteDMP(30).fit(t, y)
    hi = dmp.goal_ - 0.2
    runner, ys, *_ = limited_run(dmp, Limits(position=(dmp.start_ - 5.0, hi)), n=2000)
    np.testing.assert_allclose(ys[-1], hi, atol=1e-12)
    # Phase stopping while saturated: the phase lags the free one.
    fast = Limits(velocity=0.2)
    *_, phase_plain = limited_run(dmp, fast, n=600)
    _, _, yd_stop, _, phase_stop = limited_run(
        dmp, Limits(velocity=0.2, phase_stop=1e5), n=600
    )
    assert np.all(np.abs(yd_stop[1:]) <= 0.2 + 1e-12)
    assert phase_stop[-1] > phase_plain[-1] + 0.01  # the exponential phase decays from 1
    # A runner with limits keeps them through reset.
    runner.reset()
    for _ in range(2000):
        runner.step(0.001)
    assert np.all(runner.y <= hi + 1e-12)


def test_limits_refuse_bad_input():
    from dmpkit.primitives.limits import Limits

    t, y = moving_start_demo()
    dmp = DiscreteDMP(10).fit(t, y)
    with pytest.raises(ValueError, match="lo must be below hi"):
        dmp.start(limits=Limits(position=(1.0, 0.0)))
    with pytest.raises(ValueError, match=r"limits\.velocity"):
        dmp.start(limits=Limits(velocity=[1.0, -1.0]))
    with pytest.raises(ValueError, match=r"limits\.acceleration"):
        dmp.start(limits=Limits(acceleration=[1.0, 2.0, 3.0]))
    with pytest.raises(TypeError, match="Limits"):
        dmp.start(limits={"velocity": 1.0})


# ---------------------------------------------------------------------- h. plot labels
def test_cli_plot_labels_dof_by_their_names(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    import dmpkit.interface.figures as figures
    from dmpkit import Trajectory
    from dmpkit.cli import main
    from dmpkit.data.io import write_csv
    from dmpkit.data.modelfile import save_model

    t, y = moving_start_demo()
    csv = write_csv(tmp_path / "demo.csv", Trajectory(t, y), ["shoulder", "elbow"])
    model = save_model(DiscreteDMP(10).fit(t, y, names=["hip", "knee"]), tmp_path / "m.json")
    seen = []
    original = figures.plot_overview

    def spy(*args, **kwargs):
        fig = original(*args, **kwargs)
        labels = [label for ax in fig.axes for label in ax.get_legend_handles_labels()[1]]
        seen.append(labels + [ax.get_xlabel() for ax in fig.axes])
        return fig

    monkeypatch.setattr(figures, "plot_overview", spy)
    assert main(["plot", str(csv), "-o", str(tmp_path / "a.png")]) == 0
    assert main(["plot", str(model), str(csv), "-o", str(tmp_path / "b.png")]) == 0
    assert any("shoulder" in label for label in seen[0])
    assert any("elbow" in label for label in seen[0])
    assert any("hip" in label for label in seen[1])  # the first input's names
    assert not any(label.endswith(" y0") for labels in seen for label in labels)


def test_rhythmic_runner_honours_limits():
    from dmpkit import RhythmicDMP
    from dmpkit.primitives.limits import Limits

    # Synthesised: two periods of a two-DOF oscillation.
    t = np.arange(0.0, 4 * np.pi + 1e-9, 0.01)
    dmp = RhythmicDMP(25).fit(t, np.stack([np.sin(t), np.cos(2 * t)], axis=1))
    free = dmp.rollout(t_end=4 * np.pi, dt=0.01)
    limits = Limits(position=(-0.8, 0.9), velocity=1.5, acceleration=3.0)
    runner = dmp.start(limits=limits)
    ys, yds, ydds = [], [], []
    for _ in range(free.t.size - 1):
        y, yd, ydd = runner.step(0.01)
        ys.append(y)
        yds.append(yd)
        ydds.append(ydd)
    ys, yds, ydds = np.array(ys), np.array(yds), np.array(ydds)
    assert np.any(free.y < -0.8) and np.any(np.abs(free.yd) > 1.5)  # the limits bind
    assert np.all(ys >= -0.8 - 1e-12) and np.all(ys <= 0.9 + 1e-12)
    assert np.all(np.abs(yds) <= 1.5 + 1e-12) and np.all(np.abs(ydds) <= 3.0 + 1e-12)
    loose = dmp.start(limits=Limits(velocity=1e3))
    for _ in range(100):
        loose.step(0.01)
    np.testing.assert_allclose(loose.y, free.y[100], atol=1e-9)
    slowed = dmp.start(limits=Limits(velocity=0.5, phase_stop=1e3))
    plain = dmp.start(limits=Limits(velocity=0.5))
    for _ in range(100):
        slowed.step(0.01)
        plain.step(0.01)
    assert slowed.total_phase < plain.total_phase - 0.1


def test_set_time_with_limits_takes_the_limited_steps():
    from dmpkit.primitives.limits import Limits

    t, y = moving_start_demo()
    dmp = DiscreteDMP(30).fit(t, y)
    runner = dmp.start(limits=Limits(velocity=0.3))
    stepped = dmp.start(limits=Limits(velocity=0.3))
    for _ in range(400):
        stepped.step(0.001)
    runner.set_time(0.4)
    np.testing.assert_allclose(runner.y, stepped.y, atol=1e-12)
    assert np.all(np.abs(runner.yd) <= 0.3 + 1e-12)

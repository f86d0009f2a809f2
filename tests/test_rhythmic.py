"""Rhythmic DMP: periodic numerics, period estimation, learning, limit cycle, modulation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from dmpkit import Trajectory
from dmpkit.numerics.periodic import (
    TWO_PI,
    estimate_period,
    periodic_design,
    periodic_shape,
    von_mises_centres,
)
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP

PERIOD = 0.8


def signal(t, period=PERIOD):
    w = TWO_PI / period
    return np.column_stack(
        [
            np.sin(w * t) + 0.3 * np.cos(2 * w * t) + 0.1 * np.sin(3 * w * t + 1.0),
            0.5 * np.cos(w * t + 0.4) + 2.0,
        ]
    )


@pytest.fixture(scope="module")
def model():
    t = np.arange(0.0, 5 * PERIOD, 0.002)
    return RhythmicDMP().fit(t, signal(t), period=PERIOD)


# ---------------------------------------------------------------------- numerics


@settings(max_examples=30, deadline=None)
@given(st.floats(-20.0, 20.0), st.integers(3, 40))
def test_shape_is_periodic_and_its_derivative_is_exact(phi, n_basis):
    centres, widths = von_mises_centres(n_basis)
    rng = np.random.default_rng(n_basis)
    w = rng.normal(size=(2, n_basis))
    p = np.array([phi, phi + 1.0])
    s0, d0 = periodic_shape(p, centres, widths, w)
    s1, _ = periodic_shape(p + TWO_PI, centres, widths, w)
    np.testing.assert_allclose(s0, s1, atol=1e-9)
    h = 1e-6
    sp, _ = periodic_shape(p + h, centres, widths, w)
    sm, _ = periodic_shape(p - h, centres, widths, w)
    np.testing.assert_allclose(d0, (sp - sm) / (2 * h), rtol=1e-5, atol=1e-5)


def test_design_rows_are_normalised():
    centres, widths = von_mises_centres(25)
    design = periodic_design(np.linspace(0, 7, 50), centres, widths)
    np.testing.assert_allclose(design.sum(axis=1), 1.0)
    # Default width: each kernel's standard deviation 1/sqrt(h) equals the spacing 2 pi / N.
    assert 1.0 / np.sqrt(widths[0]) == pytest.approx(2 * np.pi / 25)


@pytest.mark.parametrize("n_basis", [10, 25, 50])
def test_default_width_reproduces_accelerations(n_basis):
    # Narrow kernels (h = 2.5 N) left a ripple at the kernel spacing: 25 kernels reproduced a
    # sine's position to 0.1 % but its acceleration only to 70 % of the amplitude.
    t = np.arange(0.0, 2.0, 0.002)
    w = 2 * np.pi
    dmp = RhythmicDMP(n_basis).fit(
        t, np.sin(w * t)[:, None], w * np.cos(w * t)[:, None], -(w**2) * np.sin(w * t)[:, None],
        period=1.0,
    )
    replay = dmp.rollout(t_end=3.0, dt=0.002)
    late = replay.t > 1.0
    tt = replay.t[late]
    assert np.max(np.abs(replay.y[late, 0] - np.sin(w * tt))) < 2e-3
    assert np.max(np.abs(replay.ydd[late, 0] + w**2 * np.sin(w * tt))) < 0.02 * w**2


@pytest.mark.parametrize("period", [0.45, 0.8, 1.37, 2.2])
def test_period_estimated_within_one_percent_on_noisy_multiharmonic_signal(period):
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 4.5 * period, 0.005)
    y = signal(t, period) + 0.1 * rng.standard_normal((t.size, 2))
    estimate = estimate_period(t, y)
    assert abs(estimate - period) / period < 0.01


def test_fit_estimates_period_itself():
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 6.0, 0.004)
    y = signal(t) + 0.05 * rng.standard_normal((t.size, 2))
    dmp = RhythmicDMP().fit(t, y)
    assert abs(dmp.period_ - PERIOD) / PERIOD < 0.01
    assert dmp.periodicity_ > 0.95


# ---------------------------------------------------------------------- learning and replay


def test_fit_reproduces_demonstration(model):
    traj = model.rollout(t_end=3 * PERIOD, dt=0.002)
    ref = signal(traj.t)
    err = np.sqrt(np.mean((traj.y - ref) ** 2, axis=0))
    assert np.all(err < 0.01 * np.ptp(ref, axis=0))
    np.testing.assert_allclose(model.baseline_, [0.0, 2.0], atol=1e-3)
    np.testing.assert_allclose(model.amplitude_[1], 0.5, rtol=1e-3)


def test_fit_accepts_trajectory_and_lwr():
    t = np.arange(0.0, 3 * PERIOD, 0.002)
    demo = Trajectory(t, signal(t))
    dmp = RhythmicDMP(40, learner="lwr", baseline_estimate="midrange").fit(demo, period=PERIOD)
    traj = dmp.rollout(dt=0.002)
    assert np.sqrt(np.mean((traj.y - signal(traj.t)) ** 2)) < 0.05


@pytest.mark.slow
def test_rollout_matches_reference_integration(model):
    dt = 0.002
    traj = model.rollout(t_end=PERIOD, dt=dt, start=[0.3, 1.5], start_velocity=[0.0, 1.0])
    tau = model.period_ / TWO_PI
    az, bz = 25.0, 25.0 / 4

    def rhs(t, x):
        y, z = x[:2], x[2:]
        f, _ = model.forcing(np.array(t / tau), model.amplitude_, np.zeros(2))
        return np.concatenate([z / tau, (az * (bz * (model.baseline_ - y) - z) + f) / tau])

    x0 = np.concatenate([[0.3, 1.5], tau * np.array([0.0, 1.0])])
    sol = solve_ivp(rhs, (0, traj.t[-1]), x0, t_eval=traj.t, rtol=1e-10, atol=1e-11)
    np.testing.assert_allclose(traj.y, sol.y[:2].T, atol=1e-6)


def test_runner_agrees_with_rollout(model):
    traj = model.rollout(t_end=2 * PERIOD, dt=0.004, phase=1.0)
    runner = model.start(phase=1.0, start=traj.y[0], start_velocity=traj.yd[0])
    np.testing.assert_allclose(runner.ydd, traj.ydd[0], atol=1e-9)
    out = np.array([runner.step(0.004) for _ in range(traj.n_samples - 1)])
    np.testing.assert_allclose(out[:, 0], traj.y[1:], atol=1e-11)
    np.testing.assert_allclose(out[:, 1], traj.yd[1:], atol=1e-9)
    np.testing.assert_allclose(out[:, 2], traj.ydd[1:], atol=1e-7)


def test_default_start_is_on_the_limit_cycle(model):
    traj = model.rollout(t_end=4 * PERIOD, dt=0.002)
    k = round(PERIOD / 0.002)
    np.testing.assert_allclose(traj.y[:k], traj.y[3 * k : 4 * k], atol=1e-8)
    np.testing.assert_allclose(traj.yd[:k], traj.yd[3 * k : 4 * k], atol=1e-6)


def test_anti_phase_offsets():
    t = np.arange(0.0, 3 * PERIOD, 0.002)
    one = signal(t)[:, :1]
    dmp = RhythmicDMP().fit(t, np.hstack([one, one]), period=PERIOD)
    traj = dmp.rollout(t_end=2 * PERIOD, dt=0.002, phase_offsets=[0.0, np.pi])
    half = round(PERIOD / 2 / 0.002)
    np.testing.assert_allclose(traj.y[half:, 0], traj.y[:-half, 1], atol=1e-8)


@pytest.mark.parametrize("ratios", [None, [1, 2]])
def test_figure_eight_with_or_without_frequency_ratios(ratios):
    w = TWO_PI / PERIOD
    t = np.arange(0.0, 4 * PERIOD, 0.002)
    y = np.column_stack([np.sin(w * t), 0.5 * np.sin(2 * w * t)])
    dmp = RhythmicDMP(frequency_ratios=ratios).fit(t, y)
    assert abs(dmp.period_ - PERIOD) / PERIOD < 0.01
    traj = dmp.rollout(t_end=PERIOD, dt=0.002, period=PERIOD)
    ref = np.column_stack([np.sin(w * traj.t), 0.5 * np.sin(2 * w * traj.t)])
    assert np.max(np.abs(traj.y - ref)) < 0.02


# ---------------------------------------------------------------------- limit cycle


def test_push_returns_to_the_same_orbit(model):
    dt = 0.002
    ref = model.start()
    pushed = model.start()
    for k in range(round(4 * PERIOD / dt)):
        ref.step(dt)
        pushed.step(dt)
        if k == 100:
            pushed.set_state(pushed.y + np.array([0.4, -0.3]), pushed.yd + np.array([3.0, 2.0]))
    np.testing.assert_allclose(pushed.y, ref.y, atol=1e-6)
    np.testing.assert_allclose(pushed.yd, ref.yd, atol=1e-5)


@pytest.mark.slow
def test_ten_thousand_cycles_no_phase_drift_constant_amplitude(model):
    per_cycle = 40
    dt = PERIOD / per_cycle
    n_cycles = 10_000
    traj = model.rollout(t_end=n_cycles * PERIOD, dt=dt)
    first = traj.y[:per_cycle]
    last = traj.y[-per_cycle - 1 : -1]
    # Same orbit after 10,000 cycles: same samples (phase) and same extent (amplitude).
    np.testing.assert_allclose(last, first, atol=1e-9)
    np.testing.assert_allclose(np.ptp(last, axis=0), np.ptp(first, axis=0), rtol=1e-9)
    # Upward zero crossings of the first DOF stay at the analytic times k * period.
    y = traj.y[:, 0] - model.baseline_[0]
    k = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    crossing = traj.t[k] + dt * y[k] / (y[k] - y[k + 1])
    drift = (crossing - crossing[0]) - np.round((crossing - crossing[0]) / PERIOD) * PERIOD
    assert crossing.size >= n_cycles - 1
    assert np.max(np.abs(drift)) < 1e-9


def test_runner_phase_tracks_analytic_phase(model):
    dt = PERIOD / 32  # a twentieth of the period is the longest step accepted
    runner = model.start()
    n = 300 * 32
    for _ in range(n):
        runner.step(dt)
    assert runner.cycles == 300
    assert runner.total_phase == pytest.approx(n * dt * TWO_PI / PERIOD, rel=1e-12)


# ---------------------------------------------------------------------- modulation


def _run_with_change(model, change, dt=0.002, n_before=300, n_after=None, **kwargs):
    runner = model.start(**kwargs)
    n_after = n_after or round(5 * PERIOD / dt)
    ys, yds, ydds = [], [], []
    for k in range(n_before + n_after):
        if k == n_before:
            before = runner.y.copy(), runner.yd.copy()
            change(runner)
            # Continuity at the instant of the change.
            np.testing.assert_allclose(runner.y, before[0], rtol=0, atol=1e-12)
            np.testing.assert_allclose(runner.yd, before[1], rtol=1e-12, atol=1e-12)
            ydds.append(runner.ydd.copy())
        y, yd, ydd = runner.step(dt)
        ys.append(y)
        yds.append(yd)
        ydds.append(ydd)
    return runner, np.array(ys), np.array(yds), np.array(ydds)


@pytest.mark.parametrize("filtered", [True, False])


@pytest.mark.parametrize(
    ("change", "target"),
    [
        (lambda r: r.set_frequency(2.0 / PERIOD), {"period": PERIOD / 2}),
        (lambda r: r.set_period(1.5 * PERIOD), {"period": 1.5 * PERIOD}),
        (lambda r: r.set_amplitude([2.0, 0.2]), {"amplitude": [2.0, 0.2]}),
        (lambda r: r.set_baseline([0.5, 1.0]), {"baseline": [0.5, 1.0]}),
    ],
)
def test_modulation_is_continuous_and_reaches_new_orbit(model, change, target, filtered):
    dt = 0.002
    runner, y, yd, ydd = _run_with_change(model, change, dt, filter_changes=filtered)
    # Continuity: no step changes position or velocity by more than the largest rate allows.
    assert np.max(np.abs(np.diff(y, axis=0))) <= 1.05 * dt * np.max(np.abs(yd))
    assert np.max(np.abs(np.diff(yd, axis=0))) <= 1.05 * dt * np.max(np.abs(ydd))
    # The new orbit within a few periods.
    y_lc, yd_lc = model.limit_cycle_state(runner.total_phase, **target)
    scale = np.max(np.abs(yd_lc))
    np.testing.assert_allclose(runner.y, y_lc, atol=1e-4 * max(1.0, scale))
    np.testing.assert_allclose(runner.yd, yd_lc, atol=1e-3 * scale)


def test_a_period_set_at_every_tick_steps_as_the_general_path(model):
    """A metronome that sets the period at every tick, constant for a while, then ramping: the
    compiled step keeps its constants but for the step map and reuses its own shape buffer,
    and agrees with the general (uncompiled) step given the same periods."""
    dt = 0.002
    periods = np.concatenate([np.full(100, PERIOD), np.linspace(PERIOD, 1.3 * PERIOD, 150)])
    fast, general = model.start(), model.start()
    for period in periods:
        fast.set_period(float(period))
        general.set_period(float(period))
        a = fast.step(dt)
        # A zero coupling term takes the general step (forcing in NumPy, step_map per call).
        c = general.step(dt, coupling=np.zeros(model.n_dof_))
        scale = np.abs(c[2]).max() + 1.0
        # Rounding only (measured: 2e-15 in position, 3e-13 of the scale in acceleration over
        # these 250 steps); the tolerances leave room for another CPU's rounding.
        np.testing.assert_allclose(a[0], c[0], rtol=0, atol=1e-10)
        np.testing.assert_allclose(a[2], c[2], rtol=0, atol=1e-9 * scale)
    # The same period again changes nothing at all.
    before = (fast.y.copy(), fast.yd.copy(), fast.ydd.copy(), fast.z.copy())
    fast.set_period(float(periods[-1]))
    for x, y in zip(before, (fast.y, fast.yd, fast.ydd, fast.z), strict=True):
        np.testing.assert_array_equal(x, y)


def test_amplitude_and_baseline_scale_the_orbit(model):
    a = model.rollout(dt=0.002)
    b = model.rollout(dt=0.002, amplitude=3 * model.amplitude_, baseline=[1.0, -1.0])
    np.testing.assert_allclose(b.y - [1.0, -1.0], 3 * (a.y - model.baseline_), atol=1e-9)


def test_frequency_scales_time(model):
    a = model.rollout(dt=0.002, t_end=PERIOD)
    b = model.rollout(dt=0.001, t_end=PERIOD / 2, frequency=2 / PERIOD)
    np.testing.assert_allclose(b.y, a.y, atol=1e-9)
    np.testing.assert_allclose(b.yd, 2 * a.yd, atol=1e-6)


# ---------------------------------------------------------------------- bad input


def test_demo_shorter_than_one_period_is_rejected():
    t = np.arange(0.0, 0.7 * PERIOD, 0.002)
    with pytest.raises(ValueError, match="shorter than one period"):
        RhythmicDMP().fit(t, signal(t), period=PERIOD)


@pytest.mark.parametrize("kind", ["ramp", "noise", "discrete"])
def test_non_periodic_demo_is_rejected(kind):
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 4.0, 0.004)
    y = {
        "ramp": t + 0.05 * np.sin(TWO_PI * t / PERIOD),
        "noise": rng.standard_normal(t.size),
        "discrete": np.tanh(3 * (t - 2)),
    }[kind]
    with pytest.raises(ValueError, match=r"^y "):
        RhythmicDMP().fit(t, y)
    with pytest.raises(ValueError, match=r"^y "):
        RhythmicDMP().fit(t, y, period=PERIOD)


@pytest.mark.parametrize("value", [0.0, -1.0])
def test_bad_frequency_period_amplitude(model, value):
    with pytest.raises(ValueError, match=r"^frequency"):
        model.rollout(frequency=value)
    with pytest.raises(ValueError, match=r"^period"):
        model.start(period=value)
    with pytest.raises(ValueError, match=r"^amplitude"):
        model.rollout(amplitude=value)
    t = np.arange(0.0, 3.0, 0.01)
    with pytest.raises(ValueError, match=r"^period"):
        RhythmicDMP().fit(t, signal(t), period=value)
    runner = model.start()
    with pytest.raises(ValueError, match=r"^frequency"):
        runner.set_frequency(value)
    with pytest.raises(ValueError, match=r"^period"):
        runner.set_period(value)
    with pytest.raises(ValueError, match=r"^amplitude"):
        runner.set_amplitude([value, 1.0])


def test_other_bad_input(model):
    t = np.arange(0.0, 3.0, 0.01)
    with pytest.raises(ValueError, match="frequency_ratios"):
        RhythmicDMP(frequency_ratios=[1, 0]).fit(t, signal(t), period=PERIOD)
    with pytest.raises(ValueError, match="not fitted"):
        RhythmicDMP().rollout()
    with pytest.raises(ValueError, match="phase_offsets"):
        model.rollout(phase_offsets=[0.0])
    with pytest.raises(ValueError, match="period or frequency"):
        model.rollout(period=1.0, frequency=1.0)


# ---------------------------------------------------------------------- model files


@pytest.mark.parametrize("ratios", [None, [1, 2]])
def test_model_file_round_trip_replays_bit_for_bit(tmp_path, ratios):
    from dmpkit.data.modelfile import load_model, model_to_dict, save_model

    t = np.arange(0.0, 3 * PERIOD, 0.002)
    dmp = RhythmicDMP(frequency_ratios=ratios).fit(t, signal(t), period=PERIOD)
    loaded = load_model(save_model(dmp, tmp_path / "rhythmic.json"))
    assert isinstance(loaded, RhythmicDMP)
    assert loaded.rollout(t_end=PERIOD, amplitude=2.0) == dmp.rollout(t_end=PERIOD, amplitude=2.0)
    data = model_to_dict(dmp)
    assert data["model_type"] == "RhythmicDMP"
    assert data["hyperparameters"]["width"] == pytest.approx((25 / (2 * np.pi)) ** 2)


def test_model_file_rejects_bad_values(tmp_path):
    from dmpkit.data.modelfile import model_from_dict, model_to_dict

    t = np.arange(0.0, 3 * PERIOD, 0.002)
    data = model_to_dict(RhythmicDMP().fit(t, signal(t), period=PERIOD))
    data["learned"]["amplitude"] = [1.0, -1.0]
    with pytest.raises(ValueError, match="amplitude"):
        model_from_dict(data)
    data["learned"]["amplitude"] = [1.0, 1.0]
    data["learned"]["frequency_ratios"] = [1.0, 1.5]
    with pytest.raises(ValueError, match="frequency_ratios"):
        model_from_dict(data)


def test_non_uniform_sampling_needs_the_period():
    rng = np.random.default_rng(5)
    t = np.sort(rng.uniform(0.0, 3 * PERIOD, 1500))
    t[0] = 0.0
    with pytest.raises(ValueError, match="uniformly sampled"):
        RhythmicDMP().fit(t, signal(t))
    dmp = RhythmicDMP().fit(t, signal(t), period=PERIOD)
    traj = dmp.rollout(dt=0.002)
    assert np.sqrt(np.mean((traj.y - signal(traj.t)) ** 2)) < 0.02

"""The transformation system's own time constant (``attractor_time``), step independence of
replays on coarse recordings, and fits with many kernels on few samples."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from dmpkit.data.modelfile import load_model, save_model
from dmpkit.primitives.discrete import FAST_ATTRACTOR_TIME, DiscreteDMP, minimum_jerk_step
from dmpkit.primitives.formulations import FORMULATIONS


def _reach(duration=1.0, n=501):
    t = np.linspace(0.0, duration, n)
    u = t / duration
    y = np.column_stack([minimum_jerk_step(u)[0], np.sin(np.pi * u) ** 2 * 0.3])
    return t, y


def _push_left(dmp, steps=1000, after=0.3):
    """Fraction of a 10 % push at T / 2 left ``after`` durations later (velocity kept)."""
    dt = dmp.duration_ / steps
    offset = 0.1 * float(np.max(np.abs(dmp.goal_ - dmp.start_)))
    free, pushed = dmp.start(), dmp.start()
    for k in range(steps // 2 + round(after * steps)):
        if k == steps // 2:
            pushed.set_state(pushed.y + offset, pushed.yd)
        free.step(dt)
        pushed.step(dt)
    return float(np.max(np.abs(pushed.y - free.y)) / offset)


def _critical_left(rate_times_t):
    """A critically damped spring's position push left: (1 + w t) exp(-w t)."""
    return (1.0 + rate_times_t) * np.exp(-rate_times_t)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_fast_attractor_recovers_a_push(formulation):
    t, y = _reach(2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        slow = DiscreteDMP(30, formulation).fit(t, y)
        fast = DiscreteDMP(30, formulation, attractor_time=FAST_ATTRACTOR_TIME).fit(t, y)
    left_slow, left_fast = _push_left(slow), _push_left(fast)
    assert left_fast <= 0.1 < left_slow
    # The spring is critically damped with rate alpha_z / (2 tau_y), tau_y = attractor_time T.
    expected = _critical_left(25.0 / (2.0 * FAST_ATTRACTOR_TIME) * 0.3)
    assert left_fast == pytest.approx(expected, abs=2e-3)


def test_attractor_time_keeps_phase_and_reproduction():
    t, y = _reach()
    base = DiscreteDMP(40).fit(t, y)
    fast = DiscreteDMP(40, attractor_time=0.75).fit(t, y)
    assert fast.tau_for(1.0) == base.tau_for(1.0)
    assert fast.config.alpha_phase == base.config.alpha_phase
    assert fast.config.alpha_goal == base.config.alpha_goal
    ratio = base.tau_for(1.0) / 0.75
    assert fast.config.alpha_z == pytest.approx(25.0 * ratio)
    assert fast.config.beta_z == pytest.approx(fast.config.alpha_z / 4.0)
    extent = np.ptp(y, axis=0).max()
    for dmp in (base, fast):
        replay = dmp.rollout(dt=t[1] - t[0])
        assert np.abs(replay.y[: len(t)] - y).max() < 1e-3 * extent
    moved = fast.rollout(goal=np.array([2.0, 0.0]), dt=1e-3)
    assert np.linalg.norm(moved.y[-1] - [2.0, 0.0]) < 5e-3 * 2.0


def test_attractor_time_none_is_the_default_bitwise():
    t, y = _reach()
    a = DiscreteDMP(30).fit(t, y)
    b = DiscreteDMP(30, attractor_time=None).fit(t, y)
    assert np.array_equal(a.weights_, b.weights_)


@pytest.mark.parametrize("bad", [0.0, -1.0, 1e-6, 1e6, float("nan")])
def test_attractor_time_refused(bad):
    with pytest.raises(ValueError, match="attractor_time"):
        DiscreteDMP(10, attractor_time=bad).fit(*_reach())


def test_attractor_time_model_file_round_trip(tmp_path):
    t, y = _reach()
    dmp = DiscreteDMP(30, attractor_time=0.8).fit(t, y)
    path = tmp_path / "fast.json"
    save_model(dmp, path)
    loaded = load_model(path)
    a, b = dmp.rollout(dt=1e-3), loaded.rollout(dt=1e-3)
    np.testing.assert_allclose(a.y, b.y, atol=1e-12)
    assert loaded.config.alpha_z == pytest.approx(dmp.config.alpha_z)

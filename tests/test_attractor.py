"""The transformation system's own time constant (``attractor_time``), step independence of
replays on coarse recordings, and fits with many kernels on few samples."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from dmpkit.data.modelfile import load_model, save_model
from dmpkit.primitives.discrete import (
    FAST_ATTRACTOR_TIME,
    MIN_KERNEL_SPACING,
    DiscreteDMP,
    UnderdeterminedKernelsWarning,
    determined_kernels,
    minimum_jerk_step,
)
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


def _clip(seed, n=47, rate=30.0, dof=3):
    """A synthetic human-like kick (made here): out and back with a bump, 47 frames at 30 Hz."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    u = t / t[-1]
    y = (np.sin(np.pi * u**1.3)[:, None] * rng.normal(size=dof)
         + np.sin(3 * np.pi * u)[:, None] * rng.normal(size=dof) * 0.2
         + u[:, None] * rng.normal(size=dof) * 0.3
         + rng.normal(size=(n, dof)) * 0.003)
    return t, y


def _step_dependence(dmp, t, y, sub=33):
    """Largest distance between replays at the clip's step and at 1/33 of it, over the extent."""
    step = t[1] - t[0]
    coarse = dmp.rollout(dt=step, t_end=1.5 * t[-1])
    fine = dmp.rollout(dt=step / sub, t_end=1.5 * t[-1])
    m = min(len(coarse.y), len(fine.y[::sub]))
    gap = np.linalg.norm(coarse.y[:m] - fine.y[::sub][:m], axis=1).max()
    return gap / np.ptp(y, axis=0).max()


def test_determined_kernels():
    assert determined_kernels(47) == int(46 / MIN_KERNEL_SPACING) + 1
    assert determined_kernels(2) == 2
    assert determined_kernels(1001) == int(1000 / MIN_KERNEL_SPACING) + 1
    assert determined_kernels(91) >= 50  # 91-sample strokes keep their 50 kernels


@pytest.mark.parametrize("n_basis", [10, 27, 50, 100])
def test_replay_does_not_depend_on_its_step(n_basis):
    t, y = _clip(0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        dmp = DiscreteDMP(n_basis).fit(t, y)
    flagged = [w for w in caught if issubclass(w.category, UnderdeterminedKernelsWarning)]
    assert bool(flagged) == (n_basis > determined_kernels(len(t)))
    if flagged:
        message = str(flagged[0].message)
        assert f"n_basis={n_basis}" in message
        assert f"{determined_kernels(len(t))} kernels instead" in message
    assert dmp.n_basis_ == min(n_basis, determined_kernels(len(t)))
    assert dmp.weights_.shape == (3, dmp.n_basis_)
    assert _step_dependence(dmp, t, y) < 1e-3
    replay = dmp.rollout(dt=t[1] - t[0])
    assert np.sqrt(np.mean(np.sum((replay.y[: len(t)] - y) ** 2, axis=1))) < 0.01 * np.ptp(y)


def test_many_kernels_on_few_samples_fit_without_memory(tmp_path):
    t = np.linspace(0.0, 1.0, 100)
    y = np.column_stack([np.sin(np.pi * t) + t, 0.5 * np.sin(np.pi * t)])
    with pytest.warns(UnderdeterminedKernelsWarning, match="10000"):
        dmp = DiscreteDMP(10000).fit(t, y)
    assert dmp.weights_.shape == (2, determined_kernels(100))
    assert dmp.n_basis == 10000
    replay = dmp.rollout(dt=t[1] - t[0])
    assert np.abs(replay.y[:100] - y).max() < 1e-3
    path = tmp_path / "few.json"
    save_model(dmp, path)
    np.testing.assert_allclose(load_model(path).rollout(dt=0.01).y, dmp.rollout(dt=0.01).y)


def test_fewer_kernels_with_a_hold_kernel():
    t, y = _clip(1)
    with pytest.warns(UnderdeterminedKernelsWarning):
        dmp = DiscreteDMP(60, hold_kernel=True).fit(t, y)
    assert dmp.weights_.shape[1] == determined_kernels(len(t)) + 1
    assert dmp.n_basis_ == determined_kernels(len(t))
    assert _step_dependence(dmp, t, y) < 1e-3


def test_real_clip_replay_does_not_depend_on_its_step():
    """47 frames (20 Hz) of the teleoperated Panda demonstration shipped in robosuite 1.4.1."""
    h5py = pytest.importorskip("h5py")
    from pathlib import Path

    path = Path(__file__).parent / "data" / "robosuite-1.4.1-wipe-panda-demo.hdf5"
    with h5py.File(path, "r") as f:
        q = np.array(f["data/demo_1/states"])[:47, 1:8]
    t = np.arange(47) * 0.05
    with pytest.warns(UnderdeterminedKernelsWarning):
        dmp = DiscreteDMP(50).fit(t, q)
    assert _step_dependence(dmp, t, q) < 1e-3


def _smooth_reach(seed):
    """A synthetic 2-D minimum-jerk transfer with one broad bump, at rest at both ends."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.5, 400)
    u = t / t[-1]
    y = (minimum_jerk_step(u)[0][:, None] * rng.normal(size=2)
         + (np.sin(np.pi * u) ** 2)[:, None] * rng.normal(size=2) * 0.3)
    return t, y


def _overshoot(dmp, t, y):
    replay = dmp.rollout(dt=t[1] - t[0], t_end=2 * t[-1])
    return np.linalg.norm(replay.y[len(t):] - y[-1], axis=1).max() / np.ptp(y, axis=0).max()


def _end_moves(dmp, t, y, draws=10, seed=0):
    rng = np.random.default_rng(seed)
    end = dmp.rollout(dt=t[1] - t[0]).y[len(t) - 1]
    weights = dmp.weights_.copy()
    moves = []
    for _ in range(draws):
        dmp.weights_ = weights * rng.normal(1.0, 0.2, weights.shape)
        moves.append(np.linalg.norm(dmp.rollout(dt=t[1] - t[0]).y[len(t) - 1] - end))
    dmp.weights_ = weights
    return np.array(moves) / np.linalg.norm(y[-1] - y[0])


def test_fast_attractor_with_few_kernels_overshoots_less_and_holds_its_end():
    slow_over, fast_over, slow_moves, fast_moves = [], [], [], []
    for seed in range(4):
        t, y = _smooth_reach(seed)
        slow = DiscreteDMP(10).fit(t, y)
        fast = DiscreteDMP(10, attractor_time=FAST_ATTRACTOR_TIME).fit(t, y)
        slow_over.append(_overshoot(slow, t, y))
        fast_over.append(_overshoot(fast, t, y))
        slow_moves.extend(_end_moves(slow, t, y))
        fast_moves.extend(_end_moves(fast, t, y))
    assert np.median(fast_over) < 0.03 < np.median(slow_over)
    assert np.median(fast_moves) < 0.03
    assert np.median(fast_moves) < np.median(slow_moves)

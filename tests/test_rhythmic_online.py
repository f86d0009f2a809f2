"""Online learning of rhythmic movement: per-kernel RLS and the adaptive frequency oscillator."""

from __future__ import annotations

import numpy as np
import pytest

from dmpkit.learning.adaptive_frequency import AdaptiveFourierOscillator
from dmpkit.learning.online import KernelRLS, rls_update
from dmpkit.primitives.rhythmic_online import OnlineRhythmicLearner

# Every test here runs a simulation or a subprocess: the quick subset (-m "not slow") skips them.
pytestmark = pytest.mark.slow

F = 1.3
W = 2 * np.pi * F


def demo(t):
    y = np.sin(W * t) + 0.5 * np.sin(2 * W * t + 0.7)
    yd = W * np.cos(W * t) + W * np.cos(2 * W * t + 0.7)
    ydd = -(W**2) * np.sin(W * t) - 2 * W**2 * np.sin(2 * W * t + 0.7)
    return y, yd, ydd


def test_rls_without_forgetting_is_the_regularised_weighted_least_squares():
    rng = np.random.default_rng(0)
    n, k = 400, 6
    psi = rng.uniform(0, 1, (n, k))
    r = np.array([0.7, 2.0])
    f = rng.normal(size=(n, 2))
    w = np.zeros((2, k))
    p = np.ones((2, k))
    for i in range(n):
        w, p = rls_update(w, p, psi[i], f[i], r, 1.0)
    # Posterior of a prior w = 0, P = 1: w_i = sum psi r f / (1 + sum psi r^2).
    expected = (f * r).T @ psi / (1.0 + np.outer(r**2, psi.sum(axis=0)))
    np.testing.assert_allclose(w, expected, rtol=1e-10)


def test_rls_forgetting_tracks_a_changed_target():
    rls = KernelRLS(1, 1, forgetting=0.99)
    for _ in range(2000):
        rls.update(np.array([1.0]), np.array([3.0]), np.array([1.0]))
    for _ in range(1000):
        rls.update(np.array([1.0]), np.array([-1.0]), np.array([1.0]))
    assert rls.weights[0, 0] == pytest.approx(-1.0, abs=1e-3)


def test_adaptive_oscillator_learns_frequency_within_two_percent_in_twenty_seconds():
    dt = 0.001
    t = np.arange(0.0, 20.0, dt)
    y, _, _ = demo(t)
    afo = AdaptiveFourierOscillator(1, frequency=1.0)
    estimate = afo.run(dt, y)
    assert abs(estimate[-1] - F) / F < 0.02
    # It keeps the frequency once the signal is learned, and its series reproduces the signal.
    assert np.max(np.abs(estimate[-2000:] - F)) / F < 0.02
    assert abs(afo.error[0]) < 0.1


@pytest.mark.parametrize("adapt", [True, False])
def test_online_learner_reproduces_the_waveform(adapt):
    dt = 0.002
    t = np.arange(0.0, 20.0, dt)
    y, yd, ydd = demo(t)
    learner = OnlineRhythmicLearner(1, frequency=1.0 if adapt else F, adapt_frequency=adapt)
    for k in range(t.size):
        learner.update(t[k], [y[k]], [yd[k]], [ydd[k]])
    assert abs(learner.frequency - F) / F < 0.02
    dmp = learner.to_dmp()
    # Continue the signal from the oscillator's phase with the learned DMP.
    traj = dmp.rollout(t_end=2 / F, dt=dt, phase=learner.phase)
    ref, _, _ = demo(t[-1] + traj.t)
    rms = np.sqrt(np.mean((traj.y[:, 0] - ref) ** 2))
    assert rms < 0.05 * np.ptp(ref)


def test_online_learner_bad_input():
    with pytest.raises(ValueError, match="frequency"):
        OnlineRhythmicLearner(1, frequency=0.0)
    with pytest.raises(ValueError, match="amplitude"):
        OnlineRhythmicLearner(1, amplitude=-1.0)
    with pytest.raises(ValueError, match="forgetting"):
        KernelRLS(1, 5, forgetting=1.5)
    learner = OnlineRhythmicLearner(2)
    with pytest.raises(ValueError, match="y"):
        learner.update(0.0, [1.0])

"""ProDMP: the DMP's exact replay operator carrying a distribution over weights and goal.

The demonstrations are synthesised here: minimum-jerk reaches of 2 DOF with a bump whose height
and goal vary from one to the next (labelled synthetic; the ProMP tests use LASA's recordings).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit.data.trajectory import Trajectory
from dmpkit.primitives.probabilistic.prodmp import ProDMP


def _synthetic_demos(n=6, samples=301, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, samples)
    s = minimum_jerk(t)
    out = []
    for _ in range(n):
        goal = np.array([1.0, 0.5]) + 0.1 * rng.normal(size=2)
        bump = 0.3 * (1 + 0.3 * rng.normal()) * np.sin(np.pi * t) ** 2
        y = np.c_[goal[0] * s + bump, goal[1] * s - 0.5 * bump]
        out.append(Trajectory(t, y))
    return out


@pytest.fixture(scope="module")
def demos():
    return _synthetic_demos()


@pytest.fixture(scope="module", params=["minjerk", "hoffmann2009"])
def prodmp(request, demos):
    return ProDMP(15, request.param).fit(demos)


def test_the_mean_is_the_dmp_replay_of_the_mean_weights(prodmp):
    _t, mean, cov = prodmp.distribution(dt=0.002)
    replay = prodmp.as_dmp().rollout(dt=0.002)
    scale = np.abs(replay.y).max()
    np.testing.assert_allclose(mean, replay.y, rtol=0, atol=1e-9 * scale)
    # From another state and to another duration too.
    start, velocity = np.array([0.2, -0.1]), np.array([0.5, 0.3])
    _, moved, _ = prodmp.distribution(dt=0.002, start=start, start_velocity=velocity,
                                      duration=1.4)
    replay = prodmp.as_dmp().rollout(dt=0.002, start=start, start_velocity=velocity,
                                     duration=1.4)
    np.testing.assert_allclose(moved, replay.y, rtol=0, atol=1e-9 * scale)
    # It starts from the given state with certainty: zero covariance at t = 0.
    assert np.abs(cov[0]).max() < 1e-20


def test_samples_are_the_replays_of_the_sampled_weights(prodmp):
    weights, goals = prodmp.sample_weights(3, rng=4)
    _t, paths = prodmp.sample(3, dt=0.004, rng=4)
    for k in range(3):
        replay = prodmp.as_dmp(weights[k], goals[k]).rollout(dt=0.004)
        np.testing.assert_allclose(paths[k], replay.y, atol=1e-9 * np.abs(replay.y).max())


def test_weight_distribution_is_the_per_demo_fits(demos, prodmp):
    fits = [prodmp._dmp_template().fit(d) for d in demos]
    np.testing.assert_allclose(prodmp.weights_, np.mean([f.weights_ for f in fits], axis=0))
    np.testing.assert_allclose(prodmp.goal_, np.mean([f.goal_ for f in fits], axis=0))
    goals = np.array([f.goal_ for f in fits])
    np.testing.assert_allclose(prodmp.covariance_[-2:, -2:], np.cov(goals.T), rtol=1e-3)
    # The ends of the trajectory distribution follow the goals' spread (the hold brings the
    # replay to its goal).
    _t, _mean, cov = prodmp.distribution(dt=0.002, t_end=2.0)
    np.testing.assert_allclose(np.diagonal(cov[-1]), goals.var(axis=0, ddof=1), rtol=0.1)


def test_conditioning_passes_through_spanned_via_points(demos, prodmp):
    t_via = np.array([0.35, 0.62])
    rows = [np.interp(t_via, demos[1].t, demos[1].y[:, j]) for j in range(2)]
    other = [np.interp(t_via, demos[3].t, demos[3].y[:, j]) for j in range(2)]
    target = 0.5 * (np.array(rows).T + np.array(other).T)
    conditioned, report = prodmp.condition(t_via, target, noise=1e-12)
    assert report.max_residual < 1e-6
    # Measured independently: the conditioned mean DMP replayed on a grid through the via times.
    grid = np.union1d(np.arange(0, 1.0001, 0.001), t_via)
    operator, offset = conditioned.operator(grid)
    reached = (operator @ conditioned.mean_ + offset).reshape(grid.size, 2)
    where = np.searchsorted(grid, t_via)
    assert np.abs(reached[where] - target).max() < 1e-6
    base_operator, base_offset = prodmp.operator(grid)
    prior = (base_operator @ prodmp.mean_ + base_offset).reshape(grid.size, 2)
    # The report's grid holds the via times; its shift there is the whole move to them.
    at = np.searchsorted(report.times, t_via)
    np.testing.assert_allclose(report.shift[at], target - prior[where], atol=1e-6)
    assert report.max_shift >= np.abs(target - prior[where]).max() - 1e-6
    goal = prodmp.goal_ + np.array([0.2, -0.1])
    np.testing.assert_allclose(prodmp.condition_goal(goal).goal_, goal, atol=1e-9)


def test_replanning_is_continuous_and_reproduces_the_plan_from_its_own_state(prodmp):
    replay = prodmp.as_dmp().rollout(dt=0.002)
    k = 200
    _, mean, _ = prodmp.replan(replay.t[k], replay.y[k], replay.yd[k], dt=0.002)
    scale = np.abs(replay.y).max()
    np.testing.assert_allclose(mean, replay.y[k:], atol=1e-9 * scale)
    # From a perturbed state: the position is the state's and the velocity (by differences on
    # a fine grid) the given one, so nothing jumps where the new plan joins.
    position, velocity = replay.y[k] + [0.05, -0.02], replay.yd[k] + [0.3, 0.1]
    _t, mean, cov = prodmp.replan(replay.t[k], position, velocity, dt=1e-4)
    np.testing.assert_allclose(mean[0], position, atol=1e-12)
    np.testing.assert_allclose((mean[1] - mean[0]) / 1e-4, velocity, rtol=0, atol=2e-3)
    assert np.abs(cov[0]).max() < 1e-20
    # It still converges to the goal.
    _, late, _ = prodmp.replan(replay.t[k], position, velocity, dt=0.002, t_end=3.0)
    np.testing.assert_allclose(late[-1], prodmp.goal_, atol=5e-3)


def test_bad_input_is_refused(demos, prodmp):
    with pytest.raises(ValueError, match="formulation"):
        ProDMP(10, "ijspeert2013").fit(demos)
    with pytest.raises(ValueError, match="not fitted"):
        ProDMP().distribution()
    with pytest.raises(ValueError, match="y must have shape"):
        prodmp.condition([0.5], [[1.0]])
    with pytest.raises(ValueError, match="t must be after"):
        prodmp.condition([0.0], [[1.0, 0.0]])
    with pytest.raises(ValueError, match="times"):
        prodmp.operator([0.5, 0.2])

"""Batched rollouts: N weight sets, starts and goals as one product, equal to N rollouts."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from dmpkit import DiscreteDMP
from dmpkit.data.trajectory import Trajectory, TrajectoryBatch
from dmpkit.policy import PIBB, PolicyParameters
from dmpkit.policy.backends import Evaluator, SerialBackend
from dmpkit.policy.tasks import ViapointTask

T = np.linspace(0.0, 0.8, 161)
S = 10 * (T / 0.8) ** 3 - 15 * (T / 0.8) ** 4 + 6 * (T / 0.8) ** 5
REACH = np.c_[S, 0.5 - 0.3 * S, 0.2 * np.sin(4 * T)]  # synthesised: a minimum-jerk reach


def single(model, weights, **kwargs):
    """The reference: a copy of the model with these weights, rolled out on its own."""
    other = copy.deepcopy(model)
    other.weights_ = np.array(weights)
    return other.rollout(**kwargs)


def worst_difference(batch, model, weights, starts, goals, velocities, **kwargs):
    worst = 0.0
    for n in range(len(batch)):
        ref = single(model, weights[n], start=starts[n], goal=goals[n],
                     start_velocity=None if velocities is None else velocities[n], **kwargs)
        np.testing.assert_array_equal(batch.t, ref.t)
        for key in ("y", "yd", "ydd"):
            scale = max(1.0, float(np.abs(getattr(ref, key)).max()))
            diff = np.abs(getattr(batch, key)[n] - getattr(ref, key)).max() / scale
            worst = max(worst, float(diff))
    return worst


@pytest.mark.parametrize("formulation", ["minjerk", "hoffmann2009", "ijspeert2013", "schaal2003"])
def test_a_batch_equals_its_single_rollouts(formulation):
    model = DiscreteDMP(20, formulation=formulation).fit(T, REACH)
    rng = np.random.default_rng(3)
    n = 6
    spread = 0.2 * np.abs(model.weights_).max()
    weights = model.weights_ + spread * rng.standard_normal((n, *model.weights_.shape))
    starts = model.start_ + 0.1 * rng.standard_normal((n, 3))
    goals = model.goal_ + 0.1 * rng.standard_normal((n, 3))
    velocities = 0.3 * rng.standard_normal((n, 3))
    batch = model.rollout(weights=weights, start=starts, goal=goals, start_velocity=velocities,
                          dt=0.002, t_end=1.1)
    assert isinstance(batch, TrajectoryBatch)
    assert batch.y.shape == batch.yd.shape == batch.ydd.shape == (n, batch.t.size, 3)
    assert worst_difference(batch, model, weights, starts, goals, velocities, dt=0.002,
                            t_end=1.1) < 1e-9
    # The default start velocity (the demonstration's) too, and a longer duration.
    batch = model.rollout(weights=weights, start=starts, goal=goals, duration=1.3, dt=0.005)
    assert worst_difference(batch, model, weights, starts, goals, None, duration=1.3,
                            dt=0.005) < 1e-9


def test_shared_arguments_broadcast_and_members_are_trajectories():
    model = DiscreteDMP(15).fit(T, REACH)
    goals = model.goal_ + np.array([[0.0, 0.0, 0.0], [0.3, -0.2, 0.1]])
    batch = model.rollout(goal=goals)  # the model's own weights, two goals
    assert len(batch) == 2 and batch.n_dof == 3
    np.testing.assert_allclose(batch[0].y, model.rollout().y, atol=1e-9)
    members = list(batch)
    assert all(isinstance(m, Trajectory) for m in members)
    np.testing.assert_allclose(members[1].y, model.rollout(goal=goals[1]).y, atol=1e-9)
    # One weight matrix (D, K): the model with those weights, as a Trajectory.
    one = model.rollout(weights=model.weights_ * 1.1)
    assert isinstance(one, Trajectory)
    np.testing.assert_allclose(one.ydd, single(model, model.weights_ * 1.1).ydd, atol=1e-9)
    with pytest.raises(IndexError):
        batch[2]


def test_bad_batches_are_refused():
    model = DiscreteDMP(15).fit(T, REACH)
    w = np.zeros((4, 3, model.weights_.shape[1]))
    with pytest.raises(ValueError, match="duration must be one number"):
        model.rollout(weights=w, duration=[0.5, 0.8, 1.0, 1.2])
    with pytest.raises(ValueError, match="first length"):
        model.rollout(weights=w, goal=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="weights must have"):
        model.rollout(weights=np.zeros((4, 2, model.weights_.shape[1])))
    with pytest.raises(ValueError, match="one per kernel"):
        model.rollout(weights=np.zeros((4, 3, 3)))
    w[1, 0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        model.rollout(weights=w)
    with pytest.raises(TypeError, match="real numbers"):
        model.rollout(weights=np.zeros((4, 3, model.weights_.shape[1])) + 1j)
    with pytest.raises(ValueError, match="overflow"):
        model.rollout(weights=np.full((2, 3, model.weights_.shape[1]), 1e308))
    with pytest.raises(ValueError, match="dt"):
        model.rollout(weights=np.zeros((2, 3, model.weights_.shape[1])), dt=-1.0)


def test_policy_search_evaluates_its_samples_in_one_batch():
    model = DiscreteDMP(15).fit(T, REACH[:, :2])
    task = ViapointTask((0.4, 0.6), goal_weight=1.0)
    rng = np.random.default_rng(0)
    for names in (["weights"], ["weights", "goal", "start"]):
        params = PolicyParameters(model, names)
        evaluator = Evaluator.make(task, params)
        thetas = params.initial + 0.5 * rng.standard_normal((12, params.size))
        jobs = [(theta, 0) for theta in thetas]
        batched = evaluator.batch(jobs)
        assert batched is not None
        looped = [evaluator(theta, 0) for theta in thetas]
        np.testing.assert_allclose(np.array(batched), np.array(looped), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(
            np.array(SerialBackend().run(evaluator, jobs)), np.array(looped), rtol=1e-9
        )
    # A searched duration cannot be batched: one rollout per sample.
    params = PolicyParameters(model, ["weights", "duration"])
    assert params.batch_arguments(np.tile(params.initial, (3, 1))) is None
    assert Evaluator.make(task, params).batch([(params.initial, 0)] * 3) is None


def test_the_batched_search_learns_as_the_looped_one():
    model = DiscreteDMP(15).fit(T, REACH[:, :2])
    task = ViapointTask((0.4, 0.6))

    def looped(m):  # the same cost without batch_costs: one rollout per sample
        return task(m)

    params = PolicyParameters(model, ["weights"])
    fast = PIBB(params, covariance=1.0, seed=2).run(task, 8)
    slow = PIBB(params, covariance=1.0, seed=2).run(looped, 8)
    np.testing.assert_allclose(fast.learning_curve, slow.learning_curve, rtol=1e-8)
    assert fast.learning_curve[-1, 0] < fast.learning_curve[0, 0]


# ---------------------------------------------------------------------- rhythmic

TP = np.arange(0.0, 3.0, 0.004)
WAVE = np.c_[  # synthesised: two harmonics of a 0.75 s period
    np.sin(2 * np.pi * TP / 0.75), 0.4 + 0.5 * np.cos(2 * np.pi * TP / 0.75),
    np.sin(4 * np.pi * TP / 0.75) ** 2,
]


@pytest.mark.parametrize(
    "keywords",
    [{}, {"phase": 1.0, "t_end": 2.0}, {"dt": 0.002, "phase_offsets": [0.0, 1.0, 0.0]},
     {"start": "batched", "start_velocity": [0.1, 0.0, -0.2]}],
)
def test_a_rhythmic_batch_equals_its_single_rollouts(keywords):
    from dmpkit import RhythmicDMP

    model = RhythmicDMP(15).fit(TP, WAVE, period=0.75)
    rng = np.random.default_rng(1)
    n = 4
    weights = model.weights_ + 0.2 * np.abs(model.weights_).max() * rng.standard_normal(
        (n, *model.weights_.shape)
    )
    amplitudes = model.amplitude_ * np.exp(0.1 * rng.standard_normal((n, 3)))
    baselines = model.baseline_ + 0.1 * rng.standard_normal((n, 3))
    starts = 0.3 * rng.standard_normal((n, 3))
    batch_keywords = dict(keywords)
    if keywords.get("start") == "batched":
        batch_keywords["start"] = starts
    batch = model.rollout(weights=weights, amplitude=amplitudes, baseline=baselines,
                          **batch_keywords)
    assert batch.y.shape == (n, batch.t.size, 3)
    worst = 0.0
    for k in range(n):
        other = copy.deepcopy(model)
        other.weights_ = weights[k]
        single_keywords = dict(keywords)
        if keywords.get("start") == "batched":
            single_keywords["start"] = starts[k]
        ref = other.rollout(amplitude=amplitudes[k], baseline=baselines[k], **single_keywords)
        for key in ("y", "yd", "ydd"):
            scale = max(1.0, float(np.abs(getattr(ref, key)).max()))
            worst = max(worst, float(np.abs(getattr(batch, key)[k] - getattr(ref, key)).max())
                        / scale)
    assert worst < 1e-9
    with pytest.raises(ValueError, match="period must be one number"):
        model.rollout(weights=weights, period=[0.5, 0.6, 0.7, 0.8])
    with pytest.raises(ValueError, match="amplitude must be positive"):
        model.rollout(amplitude=-amplitudes)
    params = PolicyParameters(model, ["weights", "amplitude"])
    arguments = params.batch_arguments(np.tile(params.initial, (2, 1)))
    np.testing.assert_allclose(arguments["amplitude"][1], model.amplitude_, rtol=1e-14)
    assert PolicyParameters(model, ["period"]).batch_arguments(
        np.zeros((2, 1))) is None

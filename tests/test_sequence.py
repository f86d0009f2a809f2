"""Sequences of discrete DMPs: each from the last one's state, continuous velocity and
acceleration at the joins, targets reached, and clear errors for bad input."""

import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit.primitives.discrete import DiscreteDMP
from dmpkit.primitives.sequence import Segment, Sequence, acceleration_transient
from dmpkit.primitives.superposition import point_to_point_dmp

GOALS = [[0.3, 0.0], [0.3, 0.3], [0.0, 0.3], [0.0, 0.0], [0.15, 0.1]]


@pytest.fixture(scope="module")
def dmp():
    return point_to_point_dmp(2)


def reaches(dmp, overlap=0.0, blend=0.1, duration=1.0):
    return Sequence([Segment(dmp, g, duration) for g in GOALS], overlap=overlap, blend=blend)


def join_change(seq, dt):
    """Largest step-to-step change of velocity and of acceleration within two steps of any
    join."""
    tr = seq.rollout([0.0, 0.0], dt=dt, t_end=seq.start_times[-1] + 0.05)
    out = []
    for x in (tr.yd, tr.ydd):
        d = np.max(np.abs(np.diff(x, axis=0)), axis=1)
        joins = np.searchsorted(tr.t, seq.start_times[1:] - 1e-9)
        out.append(max(d[j - 2 : j + 3].max() for j in joins))
    return out


def test_acceleration_transient_boundary_values_and_derivatives():
    delta = np.array([2.0, -1.0])
    blend = 0.2
    e0 = acceleration_transient(delta, 0.0, blend)
    np.testing.assert_allclose(e0[0], 0.0)
    np.testing.assert_allclose(e0[1], 0.0)
    np.testing.assert_allclose(e0[2], delta)
    for value in acceleration_transient(delta, blend, blend):
        np.testing.assert_allclose(value, 0.0)
    # Derivatives agree with central differences of the position and velocity.
    h = 1e-6
    for s in (0.03, 0.1, 0.17):
        lo, mid, hi = (acceleration_transient(delta, s + k * h, blend) for k in (-1, 0, 1))
        np.testing.assert_allclose((hi[0] - lo[0]) / (2 * h), mid[1], rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose((hi[1] - lo[1]) / (2 * h), mid[2], rtol=1e-6, atol=1e-9)
    # Near the end, position, velocity and acceleration approach zero continuously.
    for gap in (1e-4, 1e-6):
        late = acceleration_transient(delta, blend * (1 - gap), blend)
        assert max(np.abs(v).max() for v in late) < 10 * gap


def test_targets_reached_after_each_other(dmp):
    seq = reaches(dmp)
    tr = seq.rollout([0.0, 0.0], dt=0.001, t_end=seq.duration + 0.5)
    for tj, goal in zip(seq.start_times[1:], GOALS, strict=False):
        k = int(np.searchsorted(tr.t, tj - 1e-9))
        assert np.linalg.norm(tr.y[k] - goal) < 2e-3
    assert np.linalg.norm(tr.y[-1] - GOALS[-1]) < 2e-3


@pytest.mark.parametrize("overlap", [0.0, 0.35])
def test_acceleration_is_continuous_at_the_joins(dmp, overlap):
    # A continuous signal changes by O(dt) per step; a jump does not shrink with the step.
    smooth = reaches(dmp, overlap=overlap, blend=0.25)
    switched = reaches(dmp, overlap=overlap, blend=0.0)
    (v1, c1), (v2, c2) = join_change(smooth, 0.002), join_change(smooth, 0.001)
    assert c2 < 0.6 * c1
    assert v2 < 0.6 * v1
    (w1, s1), (w2, s2) = join_change(switched, 0.002), join_change(switched, 0.001)
    assert w2 < 0.6 * w1  # velocity is continuous either way
    if overlap > 0:
        assert s2 > 0.9 * s1  # the plain switch does jump in acceleration
        assert s2 > 20 * c2


def test_each_movement_starts_from_the_current_state(dmp):
    seq = reaches(dmp, overlap=0.4, blend=0.0)
    runner = seq.start([0.0, 0.0])
    dt = 0.001
    last = (runner.y.copy(), runner.yd.copy())
    while len(runner.join_times) < 2:
        n_joins = len(runner.join_times)
        state = runner.step(dt)
        if len(runner.join_times) > n_joins:
            # The step that starts a movement continues the previous position and velocity.
            y_pred = last[0] + dt * last[1]
            assert np.linalg.norm(state[0] - y_pred) < 1e-4
            assert np.linalg.norm(state[1] - last[1]) < 0.02 * np.abs(last[1]).max() + 1e-3
        last = (state[0].copy(), state[1].copy())
    assert runner.index == 2
    np.testing.assert_allclose(runner.join_times, seq.start_times[1:3], atol=dt)
    np.testing.assert_allclose(seq.start_times, np.arange(5) * 0.6)


def test_via_points_with_overlap_pass_near_targets(dmp):
    seq = reaches(dmp, overlap=0.3, blend=0.2)
    tr = seq.rollout([0.0, 0.0], dt=0.002, t_end=seq.duration + 0.5)
    assert seq.duration == pytest.approx(5 * 1.0 - 4 * 0.3)
    assert np.linalg.norm(tr.y[-1] - GOALS[-1]) < 2e-3
    for goal in GOALS[:-1]:
        closest = np.min(np.linalg.norm(tr.y[tr.t > 0.5] - goal, axis=1))
        assert closest < 0.1  # cut corners, but near
        assert closest > 1e-3  # not reached: they are via-points


def test_runner_shape(dmp):
    runner = reaches(dmp).start([0.0, 0.0], [0.0, 0.0])
    y, yd, ydd = runner.step(0.01)
    assert y.shape == yd.shape == ydd.shape == (2,)
    assert runner.n_dof == 2
    np.testing.assert_allclose(runner.y, y)
    np.testing.assert_allclose(runner.goal, GOALS[0])


def test_bad_input(dmp):
    with pytest.raises(ValueError, match="at least one Segment"):
        Sequence([]).start([0.0, 0.0])
    with pytest.raises(TypeError, match=r"segments\[0\] must be a Segment"):
        Sequence([(dmp, [1.0, 1.0])]).start([0.0, 0.0])
    with pytest.raises(ValueError, match="not fitted"):
        Sequence([Segment(DiscreteDMP(), [1.0])]).start([0.0])
    with pytest.raises(ValueError, match="DOF"):
        Sequence([Segment(dmp, [1.0, 1.0]), Segment(point_to_point_dmp(3), [1, 1, 1])]).start(
            [0.0, 0.0]
        )
    with pytest.raises(ValueError, match="overlap"):
        reaches(dmp, overlap=1.0).start([0.0, 0.0])
    with pytest.raises(ValueError, match="blend"):
        reaches(dmp, overlap=0.5, blend=0.6).start([0.0, 0.0])
    with pytest.raises(ValueError, match="goal"):
        Sequence([Segment(dmp, [1.0, 2.0, 3.0])]).start([0.0, 0.0])
    with pytest.raises(ValueError, match="start"):
        reaches(dmp).start([0.0])
    with pytest.raises(ValueError, match="dt"):
        reaches(dmp).start([0.0, 0.0]).step(-0.1)


def test_sequence_runner_state_is_read_only():
    import warnings

    t = np.linspace(0.0, 1.0, 200)
    y = minimum_jerk(t)[:, None]
    dmp = DiscreteDMP(20).fit(t, y)
    runner = Sequence([Segment(dmp, np.array([1.0]), 1.0)]).start(np.array([0.0]))
    state = runner.y
    state[0] = 5.0  # a copy: the runner is unchanged
    assert runner.y[0] == 0.0
    with pytest.raises(AttributeError):
        runner.y = np.array([0.5])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        runner.step(0.01)

"""Superposition theta = theta_o + theta_r, inverse kinematics for the rest position, and events."""

from __future__ import annotations

import numpy as np
import pytest

from dmpkit.primitives.events import (
    EventRunner,
    PhaseReached,
    TimeReached,
    VelocityZeroCrossing,
)
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP
from dmpkit.primitives.superposition import Superposition, ik_derivatives

PERIOD = 0.5
DT = 0.002
L1, L2 = 1.0, 0.8


def ik(x):
    """Analytic IK of a planar 2-link arm (elbow down)."""
    c2 = (x @ x - L1**2 - L2**2) / (2 * L1 * L2)
    q2 = np.arccos(np.clip(c2, -1.0, 1.0))
    q1 = np.arctan2(x[1], x[0]) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
    return np.array([q1, q2])


def fk(q):
    return np.array(
        [
            L1 * np.cos(q[0]) + L2 * np.cos(q[0] + q[1]),
            L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1]),
        ]
    )


@pytest.fixture(scope="module")
def rhythmic():
    t = np.arange(0.0, 3 * PERIOD, DT)
    w = 2 * np.pi / PERIOD
    y = np.column_stack([0.3 * np.sin(w * t), 0.2 * np.sin(w * t + 0.5) + 0.1 * np.cos(2 * w * t)])
    return RhythmicDMP().fit(t, y, period=PERIOD)


X0 = np.array([1.2, 0.5])
X1 = np.array([1.0, 0.9])


def _step_all(runner, n, hook=None):
    out = []
    for k in range(n):
        if hook is not None:
            hook(k, runner)
        out.append(runner.step(DT))
    return np.array(out)


def _assert_continuous(states, dt=DT):
    """No step moves position or velocity by more than the largest rate allows."""
    y, yd, ydd = states[:, 0], states[:, 1], states[:, 2]
    assert np.max(np.abs(np.diff(y, axis=0))) <= 1.05 * dt * np.max(np.abs(yd))
    assert np.max(np.abs(np.diff(yd, axis=0))) <= 1.05 * dt * np.max(np.abs(ydd))


def test_ik_round_trip_and_derivatives():
    q = ik(X0)
    np.testing.assert_allclose(fk(q), X0, atol=1e-12)
    xd, xdd = np.array([0.3, -0.2]), np.array([1.0, 0.5])
    q, qd, qdd = ik_derivatives(ik, X0, xd, xdd, step=1e-4)
    # Differentiate the composition q(t) = ik(x0 + xd t + xdd t^2 / 2) at t = 0.
    h = 1e-4
    path = [ik(X0 + xd * s + 0.5 * xdd * s**2) for s in (-h, 0.0, h)]
    np.testing.assert_allclose(qd, (path[2] - path[0]) / (2 * h), rtol=1e-6)
    np.testing.assert_allclose(qdd, (path[2] - 2 * path[1] + path[0]) / h**2, rtol=1e-4)


def test_joint_space_superposition_is_rest_plus_oscillation(rhythmic):
    model = Superposition(rhythmic)
    rest = np.array([0.4, -0.2])
    traj = model.rollout(rest, t_end=2 * PERIOD, dt=DT)
    osc = rhythmic.rollout(t_end=2 * PERIOD, dt=DT, baseline=rest)
    np.testing.assert_allclose(traj.y, osc.y, atol=1e-9)
    np.testing.assert_allclose(traj.yd, osc.yd, atol=1e-7)


@pytest.mark.slow
@pytest.mark.parametrize("with_ik", [False, True])
def test_runner_agrees_with_rollout_and_shift_arrives(rhythmic, with_ik):
    model = Superposition(rhythmic, ik=ik if with_ik else None)
    start, goal = (X0, X1) if with_ik else (np.array([0.2, 0.3]), np.array([-0.4, 0.8]))
    k_shift = 150
    n = round(3.0 / DT)
    traj = model.rollout(start, rest_goal=goal, shift_time=k_shift * DT, t_end=n * DT, dt=DT)
    runner = model.start(start)

    def hook(k, r):
        if k == k_shift:
            r.shift_rest(goal)

    states = _step_all(runner, n, hook)
    # (The rollout starts on the orbit of its own step, the runner on a finer one.)
    np.testing.assert_allclose(states[:, 0], traj.y[1:], atol=1e-6)
    np.testing.assert_allclose(states[:, 1], traj.yd[1:], atol=1e-4)
    np.testing.assert_allclose(states[200:, 0], traj.y[201:], atol=1e-10)
    _assert_continuous(states)
    # After the shift the oscillation is centred on the new rest position.
    q_goal = ik(goal) if with_ik else goal
    last = traj.y[-round(PERIOD / DT) :]
    osc = rhythmic.rollout(t_end=PERIOD, dt=DT, baseline=np.zeros(2))
    np.testing.assert_allclose(last.mean(axis=0), q_goal + osc.y[:-1].mean(axis=0), atol=1e-3)
    np.testing.assert_allclose(runner.rest_joint, q_goal, atol=1e-3)


def test_retargeting_mid_shift_is_continuous(rhythmic):
    model = Superposition(rhythmic, ik=ik)
    runner = model.start(X0)

    def hook(k, r):
        if k == 50:
            r.shift_rest(X1)
        if k == 200:
            r.shift_rest(np.array([1.3, 0.2]))

    _assert_continuous(_step_all(runner, 800, hook))


def test_rhythm_is_independent_of_the_rest_shift(rhythmic):
    model = Superposition(rhythmic)
    a = model.rollout(np.zeros(2), t_end=2.0, dt=DT)
    b = model.rollout(np.zeros(2), rest_goal=[1.0, -1.0], shift_time=0.3, t_end=2.0, dt=DT)
    runner = model.start(np.zeros(2))
    move = runner.model.discrete.rollout(
        start=[0.0, 0.0], goal=[1.0, -1.0], dt=DT, t_end=2.0 - 0.3
    )
    k0 = round(0.3 / DT)
    np.testing.assert_allclose(b.y[k0:] - move.y, a.y[k0:], atol=1e-9)


def test_superposition_bad_input(rhythmic):
    with pytest.raises(TypeError, match="rhythmic"):
        Superposition("not a dmp")
    with pytest.raises(ValueError, match="rest"):
        Superposition(rhythmic, ik=ik).start()
    with pytest.raises(ValueError, match="rest"):
        Superposition(rhythmic).start([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="baseline"):
        Superposition(rhythmic).start([0.0, 0.0], baseline=[1.0, 1.0])
    with pytest.raises(ValueError, match="amplitude"):
        Superposition(rhythmic).start([0.0, 0.0], amplitude=0.0)


# ---------------------------------------------------------------------- events


def test_velocity_zero_crossing_starts_a_discrete_movement_continuously(rhythmic):
    """The drumming pattern: at the impact (the elbow's velocity crosses zero upwards) move the
    rest position to the cymbal, and back at the next impact but two."""
    model = Superposition(rhythmic)
    # The shift is made by the second joint; the first (the stick's elbow) keeps drumming.
    drum, cymbal = np.array([0.0, 0.0]), np.array([0.0, 0.4])
    runner = EventRunner(model.start(drum))
    hits = []

    rests = []

    def impact(r):
        hits.append(r.t)
        rests.append(r.rest.copy())
        if len(hits) == 1:
            r.shift_rest(cymbal, duration=0.4 * PERIOD)
        elif len(hits) == 3:
            r.shift_rest(drum, duration=0.4 * PERIOD)

    event = runner.on(VelocityZeroCrossing(0, "rising"), impact, name="impact")
    states = _step_all(runner, round(6 * PERIOD / DT))
    _assert_continuous(states)
    assert len(event.times) >= 5
    # Each firing is at a zero crossing of the first DOF's velocity, from below.
    k = np.round(np.array(event.times) / DT).astype(int) - 1
    assert np.all(states[k - 1, 1, 0] < 0)
    assert np.all(states[k, 1, 0] >= 0)
    # Impacts stay one period apart: the rhythm is not disturbed by the discrete movements.
    np.testing.assert_allclose(np.diff(event.times), PERIOD, atol=1.5 * DT)
    assert runner.log[0][1] == "impact"
    # The second joint's rest position went to the cymbal and back.
    np.testing.assert_allclose(rests[1], cymbal, atol=0.02)
    np.testing.assert_allclose(rests[2], cymbal, atol=1e-3)
    assert runner.rest[1] == pytest.approx(0.0, abs=1e-3)


def test_phase_and_time_events(rhythmic):
    runner = EventRunner(rhythmic.start())
    phases, times = [], []
    runner.on(PhaseReached(np.pi), lambda r: phases.append(r.total_phase))
    runner.on(TimeReached(0.3), lambda r: times.append(r.t), once=True)
    _step_all(runner, round(3 * PERIOD / DT))
    assert len(phases) == 3
    step = 2 * np.pi * DT / PERIOD
    for k, p in enumerate(phases):
        assert np.pi + 2 * np.pi * k <= p < np.pi + 2 * np.pi * k + step + 1e-12
    assert times == [pytest.approx(0.3, abs=DT)]


def test_event_bad_input(rhythmic):
    with pytest.raises(ValueError, match="direction"):
        VelocityZeroCrossing(0, "sideways")
    runner = EventRunner(rhythmic.start())
    with pytest.raises(TypeError, match="condition"):
        runner.on(3, print)
    with pytest.raises(TypeError, match="action"):
        runner.on(TimeReached(1.0), None)

"""Every runner of dmpkit has the shape of :class:`dmpkit.primitives.runner.Runner`.

``isinstance`` against a runtime-checkable protocol only checks that the members exist, so each
runner is also stepped: ``step(dt)`` must return ``(y, yd, ydd)`` as finite arrays of one length,
equal to the runner's state after the step, with its time advanced by ``dt``.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit import DiscreteDMP, RhythmicDMP
from dmpkit.data.trajectory import Trajectory
from dmpkit.numerics import quaternion as quat
from dmpkit.primitives.cartesian_discrete import CartesianDMP
from dmpkit.primitives.cartesian_periodic import PeriodicCartesianDMP
from dmpkit.primitives.cartesian_pose import CartesianState
from dmpkit.primitives.events import EventRunner, TimeReached
from dmpkit.primitives.runner import PoseRunner, Runner
from dmpkit.primitives.sequence import Segment, Sequence
from dmpkit.primitives.superposition import Superposition, point_to_point_dmp

T = np.linspace(0.0, 1.0, 201)
S = minimum_jerk(T)
TP = np.linspace(0.0, 2.0, 401)
PERIODIC = np.c_[np.sin(2 * np.pi * TP), np.cos(2 * np.pi * TP)]


def _discrete():
    return DiscreteDMP(15).fit(T, np.c_[S, 0.5 * S]).start()


def _rhythmic():
    return RhythmicDMP(15).fit(TP, PERIODIC, period=1.0).start()


def _superposed():
    return Superposition(RhythmicDMP(15).fit(TP, PERIODIC, period=1.0)).start()


def _sequence():
    dmp = point_to_point_dmp(2)
    goals = ([0.3, 0.1], [0.0, 0.4])
    return Sequence([Segment(dmp, g, 0.5) for g in goals]).start([0.0, 0.0])


def _events():
    runner = EventRunner(_discrete())
    runner.on(TimeReached(0.5), lambda r: None)
    return runner


def _trajectory():
    from dmpkit.robot.loop import TrajectoryRunner

    return TrajectoryRunner(Trajectory(T, np.c_[S], np.c_[np.gradient(S, T)],
                                       np.c_[np.gradient(np.gradient(S, T), T)]))


RUNNERS = {
    "DiscreteRunner": _discrete,
    "RhythmicRunner": _rhythmic,
    "SuperposedRunner": _superposed,
    "SequenceRunner": _sequence,
    "EventRunner": _events,
    "TrajectoryRunner": _trajectory,
}


@pytest.mark.parametrize("name", sorted(RUNNERS))
def test_runner_satisfies_the_protocol(name):
    if name == "TrajectoryRunner":
        pytest.importorskip("mujoco")
    runner = RUNNERS[name]()
    assert isinstance(runner, Runner), f"{name} lacks a member of Runner"
    dt = 0.002
    t0 = float(runner.t)
    for k in range(1, 6):
        out = runner.step(dt)
        assert isinstance(out, tuple) and len(out) == 3
        y, yd, ydd = (np.asarray(v) for v in out)
        assert y.ndim == 1 and y.shape == yd.shape == ydd.shape
        assert np.all(np.isfinite(np.concatenate([y, yd, ydd])))
        np.testing.assert_array_equal(y, runner.y)
        np.testing.assert_array_equal(yd, runner.yd)
        np.testing.assert_array_equal(ydd, runner.ydd)
        assert runner.t == pytest.approx(t0 + k * dt, abs=1e-12)


def _pose_demo():
    p = np.c_[0.2 * S, 0.1 * S, 0.3 + 0.0 * S]
    q = quat.exp(np.c_[0.0 * S, 0.0 * S, 0.8 * S])
    return p, q


@pytest.mark.parametrize("periodic", [False, True])
def test_cartesian_runners_satisfy_the_pose_protocol(periodic):
    if periodic:
        p = np.c_[0.1 * np.sin(2 * np.pi * TP), 0.1 * np.cos(2 * np.pi * TP), 0.0 * TP]
        q = quat.exp(np.c_[0.0 * TP, 0.0 * TP, 0.3 * np.sin(2 * np.pi * TP)])
        runner = PeriodicCartesianDMP(15).fit(TP, p, q, period=1.0).start()
    else:
        runner = CartesianDMP(15).fit(T, *_pose_demo()).start()
    assert isinstance(runner, PoseRunner)
    for _ in range(5):
        out = runner.step(0.002)
        assert isinstance(out, CartesianState)
        for a, b in zip(out, runner.state, strict=True):
            np.testing.assert_array_equal(a, b)
        assert np.isclose(np.linalg.norm(out.orientation), 1.0)


def test_an_object_without_state_is_not_a_runner():
    class StepOnly:
        def step(self, dt):
            return np.zeros(1), np.zeros(1), np.zeros(1)

    assert not isinstance(StepOnly(), Runner)

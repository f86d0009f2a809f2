"""The LASA shapes learned and replayed, and the online scenarios of ``dmpkit demo``.

One :class:`~dmpkit.DiscreteDMP` [1]_ (library defaults, 50 kernels) is fitted to every
demonstration of a LASA handwriting shape [2]_ and replayed on the demonstration's time grid,
with the relative RMS error of the replay (:func:`learn_shape`); a fitted model is stepped
online with its runner through a push in mid-movement (:func:`run_push`) and through a goal that
jumps in mid-movement (:func:`run_goal_jump`). The report of :mod:`dmpkit.interface.demo` shows
the results.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
.. [2] S. M. Khansari-Zadeh and A. Billard, "Learning stable nonlinear dynamical systems with
   Gaussian mixture models," *IEEE Transactions on Robotics* 27(5), 2011, pp. 943-957 (the LASA
   handwriting data set).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dmpkit.data.lasa import load_shape
from dmpkit.data.trajectory import Trajectory
from dmpkit.primitives.discrete import DiscreteDMP

#: Kernels per DOF of every model.
N_BASIS = 50
#: How long (in movement durations) the online scenarios and the new-goal replays run.
HORIZON = 3.0


@dataclass
class ShapeResult:
    """The demonstrations of one shape, a model per demonstration, and its replays."""

    name: str
    demos: list[Trajectory]
    models: list[DiscreteDMP] = field(default_factory=list)
    replays: list[Trajectory] = field(default_factory=list)
    errors: np.ndarray = field(default_factory=lambda: np.zeros(0))


def relative_rms_error(replay: np.ndarray, demo: Trajectory) -> float:
    """``sqrt(mean_t |y_replay(t) - y_demo(t)|^2) / extent``.

    The RMS distance between replayed positions (T, D) and the demo's at the same times, relative to
    the demo's largest per-DOF range.
    """
    diff = replay - demo.y
    return float(np.sqrt(np.mean(np.sum(diff**2, axis=1))) / demo.extent)


def replay_on_grid(model: DiscreteDMP, demo: Trajectory) -> Trajectory:
    """Replay ``model`` with its defaults, sampled at the demo's (uniform) times."""
    dt = demo.duration / (demo.n_samples - 1)
    replay = model.rollout(dt=dt)
    if replay.n_samples != demo.n_samples:
        raise RuntimeError(f"replay has {replay.n_samples} samples, the demo {demo.n_samples}")
    return Trajectory(demo.t, replay.y, replay.yd, replay.ydd)


def learn_shape(name: str) -> ShapeResult:
    """Fit and replay every demonstration of one LASA shape.

    Each model learns from the recorded positions alone: the data set's stored velocities,
    integrated, drift from its positions by up to 0.4 % of the extent, so the library's own
    differentiation is used. ``DiscreteDMP.fit`` also learns that the movement holds still at its
    last point after the recording (its ``hold`` hyperparameter).
    """
    result = ShapeResult(name, load_shape(name))
    errors = []
    for demo in result.demos:
        model = DiscreteDMP(N_BASIS).fit(demo.t, demo.y)
        replay = replay_on_grid(model, demo)
        result.models.append(model)
        result.replays.append(replay)
        errors.append(relative_rms_error(replay.y, demo))
    result.errors = np.array(errors)
    return result


# ---------------------------------------------------------------------- scenarios


def _unit_normal(velocity: np.ndarray) -> np.ndarray:
    speed = float(np.hypot(*velocity[:2]))
    if speed == 0.0:
        return np.array([0.0, 1.0])
    return np.array([-velocity[1], velocity[0]]) / speed


def run_push(model: DiscreteDMP, demo: Trajectory, *, push_fraction: float = 0.2):
    """Step the runner with a push at half the duration.

    The push displaces the planned position sideways by ``push_fraction`` of the extent (velocity
    kept); stepping goes on to ``HORIZON`` durations.
    """
    dt = model.duration_ / 500
    runner = model.start()
    push_at = 250
    pushed_from = pushed_to = None
    ys = [runner.y.copy()]
    for k in range(round(500 * HORIZON)):
        if k == push_at:
            pushed_from = runner.y.copy()
            pushed_to = pushed_from + push_fraction * demo.extent * _unit_normal(runner.yd)
            runner.set_state(pushed_to, runner.yd)
            ys.append(runner.y.copy())
        y, _, _ = runner.step(dt)
        ys.append(y)
    return np.array(ys), pushed_from, pushed_to, dt


def run_goal_jump(model: DiscreteDMP, new_goal: np.ndarray | None, goal_filter: bool):
    """Step the runner; at 40 % of the duration move the goal to ``new_goal`` (``None``: no jump).

    Returns times, positions and accelerations.
    """
    dt = model.duration_ / 500
    runner = model.start(filter_changes=goal_filter)
    t, ys, ydds = [0.0], [runner.y.copy()], [runner.ydd.copy()]
    for k in range(round(500 * HORIZON)):
        if k == 200 and new_goal is not None:
            runner.set_goal(new_goal)
        y, _, ydd = runner.step(dt)
        t.append(runner.t)
        ys.append(y)
        ydds.append(ydd)
    return np.array(t), np.array(ys), np.array(ydds)

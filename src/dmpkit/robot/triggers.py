"""Sensor events: conditions on measured signals, checked at every controller tick.

An event watches a signal of the simulated robot, a position and its velocity (a site or a body in
the world frame, some joints, or a function of one's own), and runs an action in the first tick in
which a condition of :mod:`dmpkit.primitives.events` holds between the snapshots of two
consecutive ticks. ``VelocityZeroCrossing(2, "rising")`` on a stick tip fires when its measured
vertical velocity turns from downward to upward: the moment of impact, as the robot measures it
(Schaal 2006 [1]_, Section 2.2). :meth:`dmpkit.robot.loop.ExecutionLoop.on` makes them.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from dmpkit.primitives.events import Snapshot
from dmpkit.robot.binding import joint_selection
from dmpkit.robot.control import JointMap
from dmpkit.robot.physics import Physics

__all__ = ["SensorEvent", "measured_signal"]

Signal = Callable[[Any], tuple[np.ndarray, np.ndarray]]


@dataclass
class SensorEvent:
    """A condition on a measured signal, checked at the start of every tick, and its action.

    ``signal(loop) -> (y, yd)`` is the measured position and velocity (a site's position and
    linear velocity, joint angles and velocities, ...); the condition is one of
    :mod:`dmpkit.primitives.events` (``condition(before, after) -> bool`` on two
    :class:`~dmpkit.primitives.events.Snapshot`, taken at consecutive ticks), so
    ``VelocityZeroCrossing(2, "rising")`` on a stick tip fires at the bottom of a stroke as
    measured, not as planned. ``action(loop)`` runs in the tick that detects the condition, before
    the runners step. After firing, the event stays quiet for ``refractory`` seconds.

    Attributes
    ----------
    signal : callable
        ``signal(loop) -> (y, yd)``.
    condition : callable
        ``condition(before, after) -> bool``.
    action : callable
        ``action(loop)``.
    refractory : float
        Quiet time (s) after firing.
    once : bool
        Whether the event fires at most once.
    name : str
    times : list of float
        Times (s) at which it fired.
    last : Snapshot or None
        The snapshot of the last tick.
    """

    signal: Callable[[Any], tuple[np.ndarray, np.ndarray]]
    condition: Callable[[Snapshot, Snapshot], bool]
    action: Callable[[Any], object]
    refractory: float = 0.0
    once: bool = False
    name: str = ""
    times: list[float] = field(default_factory=list)
    last: Snapshot | None = None

    @property
    def active(self) -> bool:
        """Whether the event may still fire (not a ``once`` event that has fired)."""
        return not (self.once and self.times)

    def check(self, loop: Any) -> bool:
        """Take this tick's snapshot; fire the action if the condition holds.

        Returns whether it fired.
        """
        y, yd = self.signal(loop)
        now = Snapshot(loop.t, np.asarray(y, float), np.asarray(yd, float), None)
        before, self.last = self.last, now
        if before is None or not self.active:
            return False
        if self.times and now.t - self.times[-1] < self.refractory:
            return False
        if not self.condition(before, now):
            return False
        self.times.append(now.t)
        self.action(loop)
        return True


def measured_signal(
    physics: Physics,
    joints: JointMap,
    *,
    site: str | None = None,
    body: str | None = None,
    names: Sequence[str] | None = None,
    signal: Signal | None = None,
) -> Signal:
    """Return ``signal(loop) -> (y, yd)`` of exactly one source.

    Parameters
    ----------
    physics : Physics
        The simulation whose model names the site or body.
    joints : JointMap
        The controller's joints (``names`` are looked up there).
    site, body : str, optional
        Position and linear velocity in the world frame (the body's frame origin).
    names : sequence of str, optional
        Measured angles and velocities of these joints, in the given order.
    signal : callable, optional
        A signal of one's own, returned as it is.

    Raises
    ------
    ValueError
        Unless exactly one source is given, or for an unknown site, body or joint.
    """
    given = [x is not None for x in (site, body, names, signal)]
    if sum(given) != 1:
        raise ValueError("give exactly one of site, body, joints or signal")
    # The id resolved once: the signal is read at every tick.
    if site is not None:
        kind = mujoco.mjtObj.mjOBJ_SITE
        sid = physics.id(kind, site, "site")

        def from_site(lp, _i=sid, _k=kind):
            return lp.data.site_xpos[_i].copy(), lp.physics.object_velocity(_k, _i)

        return from_site
    if body is not None:
        kind = mujoco.mjtObj.mjOBJ_BODY
        bid = physics.id(kind, body, "body")

        def from_body(lp, _i=bid, _k=kind):
            return lp.data.xpos[_i].copy(), lp.physics.object_velocity(_k, _i)

        return from_body
    if names is not None:
        index = joint_selection(joints, names)

        def from_joints(lp, _i=index):
            return lp.q[_i], lp.qd[_i]

        return from_joints
    if not callable(signal):
        raise TypeError("signal must be callable, signal(loop) -> (y, yd)")
    return signal

r"""Ball flight for the tennis forehand: where and when a thrown ball reaches the hitting zone.

Schaal (2006) [1]_ turns the ball's predicted position into the forehand's goal; this module
predicts it.

The ball flies without air drag, so its flight is the parabola

.. math::

    \mathbf p(t) = \mathbf p_0 + \mathbf v_0 t + \tfrac12 \mathbf g t^2,
    \qquad \mathbf g = (0, 0, -9.81)\ \mathrm{m/s^2},

and it reaches the hitting zone, the vertical plane :math:`x = x_h` in front of the robot, at
:math:`t_h = (x_h - x_0) / v_{0x}` (the horizontal velocity is constant). The simulator
integrates the same motion with a semi-implicit Euler step ``h``, which lags the parabola by
:math:`g h t / 2` in height (about 3 mm after a second at ``h = 0.5`` ms).

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (section 2.2: the ball position turned into a joint-space goal).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmpkit._validation import as_float_array, positive_float, vector

#: Gravity (m/s^2), as in the models of :mod:`dmpkit.robot.models`.
GRAVITY = np.array([0.0, 0.0, -9.81])


class MissesHittingZoneError(ValueError):
    """A ball whose flight never reaches the hitting zone."""


@dataclass(frozen=True)
class BallState:
    """Position (m) and velocity (m/s) of the ball at time ``t`` (s)."""

    position: np.ndarray
    velocity: np.ndarray
    t: float = 0.0

    def __post_init__(self) -> None:
        """Check the position, velocity and time of the ball."""
        object.__setattr__(self, "position", vector(self.position, "position", 3))
        object.__setattr__(self, "velocity", vector(self.velocity, "velocity", 3))
        t = float(self.t)
        if not np.isfinite(t):
            raise ValueError(f"t must be finite, got {self.t}")
        object.__setattr__(self, "t", t)


def ball_position(state: BallState, t) -> np.ndarray:
    """Ballistic position (m) at times ``t`` (s, same clock as ``state.t``); shape (len(t), 3)."""
    dt = np.atleast_1d(as_float_array(t, "t")) - state.t
    return (
        state.position
        + dt[:, None] * state.velocity
        + 0.5 * dt[:, None] ** 2 * GRAVITY
    )


def ball_velocity(state: BallState, t) -> np.ndarray:
    """Ballistic velocity (m/s) at times ``t``; shape (len(t), 3)."""
    dt = np.atleast_1d(as_float_array(t, "t")) - state.t
    return state.velocity + dt[:, None] * GRAVITY


@dataclass(frozen=True)
class Crossing:
    """Where and when the ball reaches the hitting plane."""

    t: float
    position: np.ndarray
    velocity: np.ndarray


def predict_crossing(
    state: BallState,
    plane_x: float,
    *,
    radius: float = 0.0,
    floor: float = 0.0,
) -> Crossing:
    """When and where the ball's centre reaches the hitting plane ``x = plane_x``.

    Parameters
    ----------
    state : BallState
    plane_x : float
        The hitting plane (m); the ball comes from larger ``x``.
    radius : float
        Ball radius (m): the ball lands when its centre is ``radius`` above the floor.
    floor : float
        Floor height (m).

    Raises
    ------
    MissesHittingZoneError
        If the ball moves away from the plane or parallel to it, is already past it, or lands
        on the floor before it reaches it.
    """
    if not isinstance(state, BallState):
        raise TypeError(f"state must be a BallState, got {type(state).__name__}")
    x_h = float(plane_x)
    radius = positive_float(radius, "radius", allow_zero=True)
    x0, vx = state.position[0], state.velocity[0]
    if x0 <= x_h:
        raise MissesHittingZoneError(
            f"ball never reaches the hitting zone: it is already at x = {x0:.3f} m, at or past "
            f"the hitting plane x = {x_h:.3f} m"
        )
    if vx >= 0.0:
        raise MissesHittingZoneError(
            f"ball never reaches the hitting zone: it moves away from it or parallel to it "
            f"(velocity x = {vx:.3f} m/s, the plane x = {x_h:.3f} m is behind it)"
        )
    t_h = (x_h - x0) / vx
    # Landing: z0 + vz t - g t^2 / 2 = floor + radius, the positive root.
    z0, vz, g = state.position[2] - floor - radius, state.velocity[2], -GRAVITY[2]
    if z0 < 0.0:
        raise MissesHittingZoneError(
            f"ball never reaches the hitting zone: it starts below the floor (z = "
            f"{state.position[2]:.3f} m)"
        )
    t_land = (vz + np.sqrt(vz * vz + 2.0 * g * z0)) / g
    if t_land < t_h:
        raise MissesHittingZoneError(
            f"ball never reaches the hitting zone: it lands on the floor {t_land:.3f} s after "
            f"the throw, {t_h - t_land:.3f} s before it would reach the plane x = {x_h:.3f} m"
        )
    t = state.t + t_h
    return Crossing(t, ball_position(state, t)[0], ball_velocity(state, t)[0])


def launch_state(
    target,
    speed: float,
    *,
    distance: float = 8.0,
    height: float = 1.0,
    t: float = 0.0,
) -> BallState:
    """Return the throw from a launcher ``distance`` in front of ``target`` that passes through it.

    The launcher stands at ``(target_x + distance, target_y, height)``; the ball leaves it with
    the horizontal speed ``speed`` towards ``-x`` and the vertical speed that brings it through
    ``target`` after the flight time :math:`T = d / v`:
    :math:`v_z = (z_t - z_0 + g T^2 / 2) / T`.

    Parameters
    ----------
    target : array (3,)
        Where the ball's centre crosses the hitting plane (m).
    speed : float
        Horizontal ball speed (m/s), > 0.
    distance, height : float
        Launcher distance in front of the target and launch height (m).
    t : float
        Launch time (s).
    """
    target = vector(target, "target", 3)
    speed = float(speed)
    if not np.isfinite(speed) or speed <= 0.0:
        raise ValueError(f"speed must be a positive ball speed (m/s), got {speed}")
    distance = positive_float(distance, "distance")
    height = positive_float(height, "height")
    flight = distance / speed
    vz = (target[2] - height - 0.5 * GRAVITY[2] * flight**2) / flight
    return BallState(
        np.array([target[0] + distance, target[1], height]), np.array([-speed, 0.0, vz]), t
    )

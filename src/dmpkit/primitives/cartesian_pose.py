r"""Poses and their rates: the types of the Cartesian primitives and the log chart's rates.

A pose is a position and a unit quaternion ``(w, x, y, z)``; :class:`PoseTrajectory` holds
sampled poses (a demonstration or a replay), :class:`CartesianState` one desired pose with its
world-frame rates. The Cartesian primitives (:mod:`dmpkit.primitives.cartesian_discrete`) learn the
orientation as the rotation vector ``r`` of the logarithmic map relative to a reference, as in
Ude et al. (2014) [1]_ and Koutras and Doulgeri [2]_,

.. math::

    q = \operatorname{Exp}(r) \otimes q_\mathrm{ref},

and :func:`world_rates` turns the rates of ``r`` back into the angular velocity and acceleration;
:func:`pose_demonstration` checks a demonstration, :func:`chart_samples` and :func:`chart_rates`
give the ``(p, r)`` coordinates' rates, and :func:`pose_samples` turns a trajectory of ``(p, r)``
into poses.

References
----------
.. [1] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
.. [2] Koutras, L., Doulgeri, Z. (2020). A correct formulation for the orientation dynamic movement
   primitives for robot control in the Cartesian space. Conference on Robot Learning (CoRL 2019),
   PMLR 100.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from dmpkit._validation import as_float_array, vector
from dmpkit.data.trajectory import Trajectory
from dmpkit.numerics import quaternion as quat

MAX_DEMO_ROTATION = 2.0 * np.pi - 0.1
"""Largest accepted rotation (rad) of a demonstration relative to its goal: the log chart is
singular at 2 pi."""


class CartesianState(NamedTuple):
    """A desired pose and its rates (world frame)."""

    position: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray


@dataclass(frozen=True, eq=False)
class PoseTrajectory:
    """Sampled poses: positions ``(T, 3)`` and unit quaternions ``(T, 4)`` as ``(w, x, y, z)``.

    Optionally also world-frame velocities, angular velocities and accelerations ``(T, 3)``.
    """

    t: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray
    velocities: np.ndarray | None = None
    angular_velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None
    angular_accelerations: np.ndarray | None = None

    def __post_init__(self) -> None:
        """Check the arrays: shapes, finite values, unit quaternions made continuous."""
        t = as_float_array(self.t, "t", ndim=1)
        n = t.size
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "positions", _rows(self.positions, "positions", n, 3))
        object.__setattr__(self, "quaternions", quat.unit_quaternions(self.quaternions,
                                                                      "quaternions", n))
        for name in ("velocities", "angular_velocities", "accelerations",
                     "angular_accelerations"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _rows(value, name, n, 3))

    @classmethod
    def _from_checked(cls, *fields) -> PoseTrajectory:
        """Return a trajectory from arrays known to be valid (computed ones), without the checks."""
        out = object.__new__(cls)
        for name, value in zip(cls.__dataclass_fields__, fields, strict=False):
            object.__setattr__(out, name, value)
        for name in list(cls.__dataclass_fields__)[len(fields):]:
            object.__setattr__(out, name, None)
        return out

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    def __len__(self) -> int:
        """Return the number of samples."""
        return self.n_samples


def _rows(value, name: str, n: int, width: int) -> np.ndarray:
    arr = as_float_array(value, name, ndim=2)
    if arr.shape != (n, width):
        raise ValueError(f"{name} must have shape ({n}, {width}) (one row per sample of t), "
                         f"got {arr.shape}")
    return arr


def world_rates(r, rd, rdd, omega_ref=None, alpha_ref=None):
    r"""Angular velocity and acceleration of ``Exp(r(t)) q_ref(t)``.

    .. math::

        \omega = J_l(r) \dot r + R(r) \omega_\mathrm{ref}, \qquad
        \dot\omega = \frac{d}{dt}\big(J_l(r)\dot r\big) + R(r)\dot\omega_\mathrm{ref}
        + (J_l(r)\dot r) \times R(r)\omega_\mathrm{ref},

    with ``R(r)`` the rotation matrix of ``Exp(r)``; the reference's rates are zero by default.
    """
    omega, alpha = quat.rates(r, rd, rdd)
    if omega_ref is not None:
        rot = quat.to_matrix(quat.exp(r))
        carried = np.einsum("...ij,...j->...i", rot, omega_ref)
        alpha = alpha + quat.cross(omega, carried)
        if alpha_ref is not None:
            alpha = alpha + np.einsum("...ij,...j->...i", rot, alpha_ref)
        omega = omega + carried
    return omega, alpha


def pose_demonstration(t, positions, quaternions, velocities, angular_velocities):
    """Check a pose demonstration given as arrays or as a :class:`PoseTrajectory`.

    Parameters
    ----------
    t : array (T,) or PoseTrajectory
        Sample times, or the whole demonstration (then every other argument is None).
    positions : array (T, 3) or None
    quaternions : array (T, 4) or None
        Unit quaternions ``(w, x, y, z)``; ``q`` and ``-q`` may be mixed.
    velocities, angular_velocities : arrays (T, 3) or None
        World-frame rates, both or neither.

    Returns
    -------
    demo : PoseTrajectory
        The checked demonstration.
    quaternions : array (T, 4)
        Its quaternions made continuous on S^3 (a sample given as ``-q`` flipped).
    """
    if isinstance(t, PoseTrajectory):
        if any(v is not None for v in (positions, quaternions, velocities, angular_velocities)):
            raise ValueError("positions, quaternions and velocities must not be given together "
                             "with a PoseTrajectory")
        demo = t
    else:
        if positions is None or quaternions is None:
            raise ValueError("positions and quaternions are required when t is an array of times")
        demo = PoseTrajectory(t, positions, quaternions, velocities, angular_velocities)
    if (demo.velocities is None) != (demo.angular_velocities is None):
        raise ValueError("velocities and angular_velocities must be given together or not at all")
    return demo, quat.continuous(demo.quaternions)


def pose_samples(traj: Trajectory, ref: np.ndarray) -> PoseTrajectory:
    """Return the poses of a six-DOF ``(p, r)`` trajectory around the fixed reference ``ref``.

    Parameters
    ----------
    traj : Trajectory
        Positions ``p`` (columns 0-2) and rotation vectors ``r`` (columns 3-5) with their first
        and second derivatives.
    ref : array (4,)
        The reference quaternion ``q_ref`` of ``q = Exp(r) q_ref``.

    Returns
    -------
    PoseTrajectory
        The poses with every world-frame rate (:func:`world_rates`).
    """
    r, rd, rdd = traj.y[:, 3:], traj.yd[:, 3:], traj.ydd[:, 3:]
    omega, alpha = world_rates(r, rd, rdd)
    return PoseTrajectory._from_checked(traj.t, traj.y[:, :3], quat.product(quat.exp(r), ref),
                                        traj.yd[:, :3], omega, traj.ydd[:, :3], alpha)


def unit_quaternion(value, name: str) -> np.ndarray:
    """Return the unit quaternion ``(w, x, y, z)`` given as argument ``name``, checked, (4,)."""
    return quat.unit_quaternions(vector(value, name, 4), name)


def chart_rates(r: np.ndarray, velocity, angular_velocity,
                names: tuple[str, str] = ("velocity", "angular_velocity")) -> np.ndarray | None:
    r"""Return the rates ``(dp/dt, dr/dt)`` (6,) of a pose's linear and angular velocity.

    .. math::

        \dot r = J_l(r)^{-1} \omega ,

    the inverse of the left Jacobian of the exponential map at ``r`` (see :func:`world_rates`).

    Parameters
    ----------
    r : array (3,)
        The pose's rotation vector.
    velocity, angular_velocity : arrays (3,) or None
        World-frame linear and angular velocity, both or neither.
    names : tuple of 2 str
        The arguments' names in the messages.

    Returns
    -------
    array (6,) or None
        None when neither velocity is given.

    Raises
    ------
    ValueError
        One velocity is given without the other, or either is not 3 finite numbers.
    """
    linear, angular = names
    if (velocity is None) != (angular_velocity is None):
        raise ValueError(f"{linear} and {angular} must be given together")
    if velocity is None:
        return None
    rd, _ = quat.log_rates(r, vector(angular_velocity, angular, 3))
    return np.concatenate([vector(velocity, linear, 3), rd])


def chart_samples(demo: PoseTrajectory, r: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Return a demonstration's samples ``(p, r)`` (T, 6) and their rates (None without velocities).

    Parameters
    ----------
    demo : PoseTrajectory
        The demonstration (from :func:`pose_demonstration`).
    r : array (T, 3)
        Its rotation vectors relative to the model's reference orientation.
    """
    yd = None
    if demo.velocities is not None:
        rd, _ = quat.log_rates(r, demo.angular_velocities)
        yd = np.hstack([demo.velocities, rd])
    return np.hstack([demo.positions, r]), yd

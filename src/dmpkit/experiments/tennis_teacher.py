"""A synthetic teacher for the tennis forehand: a minimum-jerk racket path turned into joint angles.

Schaal (2006) [2]_ taught the forehand with an exoskeleton. No recording of a human forehand is
available, so the demonstration is made. The teacher passes
through four key postures of the right arm and torso: ready, end of the backswing, contact and
end of the follow-through. A joint-space guide joins them with minimum-jerk segments (quintic
polynomials with the boundary position, velocity and acceleration of each segment, the solution
of Flash & Hogan [1]_ for given boundary conditions): at rest at the ready posture, a pause at
the end of the backswing and of the follow-through, and moving through the contact with the
racket at :data:`CONTACT_SPEED`. The racket's path is planned in Cartesian space: minimum-jerk
segments through the racket-centre positions of the guide at the key times and half-way
between them, with the guide's racket velocities there (so every knot is reachable). The torso
and the wrist follow the guide (the trunk rotation leads the arm, as in a human forehand), and
inverse kinematics of the shoulder and elbow (:func:`dmpkit.robot.ik.solve_ik`, started from the
guide posture and pulled towards it in the null space) places the racket centre on the
Cartesian path. Gaussian noise stands in for the exoskeleton's sensors.

References
----------
.. [1] T. Flash and N. Hogan, "The coordination of arm movements: an experimentally confirmed
   mathematical model," *Journal of Neuroscience* 5(7), 1985, pp. 1688-1703.
.. [2] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (section 2.2, Fig. 3: the forehand taught with an exoskeleton).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dmpkit._validation import as_float_array, positive_float
from dmpkit.data.trajectory import Trajectory
from dmpkit.robot.ik import solve_ik

#: The swing's joints: torso (3) and right arm (7), in this order.
TORSO_JOINTS = ("waist_flex", "waist_lat", "waist_rot")
ARM_JOINTS = (
    "right_shoulder_flex",
    "right_shoulder_abd",
    "right_humeral_rot",
    "right_elbow",
    "right_wrist_pro",
    "right_wrist_flex",
    "right_wrist_dev",
)
SWING_JOINTS = TORSO_JOINTS + ARM_JOINTS
#: The joints whose IK places the racket on its path (shoulder and elbow); the torso and the
#: wrist follow the guide.
PLACING_JOINTS = ARM_JOINTS[:4]
RACKET_SITE = "racket_center"

#: Key postures of the forehand (:data:`SWING_JOINTS` order, rad): ready, end of backswing,
#: contact, end of follow-through. The ready posture is the model's ``ready`` keyframe.
KEY_POSTURES = {
    "ready": (0.10, 0.00, -0.10, -0.18, 0.48, 0.56, 0.77, 0.93, 0.03, 0.38),
    "backswing": (0.09, 0.01, -0.60, 0.48, -0.06, -0.96, 0.76, 1.25, -1.00, 0.46),
    "contact": (0.08, 0.01, 0.15, 0.06, 0.00, -0.21, 1.10, 0.39, -0.75, 0.14),
    "finish": (0.07, 0.06, 0.60, -0.31, 0.89, 1.10, 1.90, -0.09, 0.80, -0.04),
}
#: Times (s) of the key postures in the demonstration.
KEY_TIMES = (0.0, 0.5, 0.85, 1.3)
#: Racket speed at contact (m/s).
CONTACT_SPEED = 3.0


def quintic(p0, v0, a0, p1, v1, a1, duration: float, t):
    r"""Return the quintic with the given boundary position, velocity and acceleration.

    With its derivatives, at times ``t`` in ``[0, duration]``.

    With zero boundary velocities and accelerations this is the minimum-jerk movement

    .. math::

        p(t) = p_0 + (p_1 - p_0)\,(10 \sigma^3 - 15 \sigma^4 + 6 \sigma^5),
        \qquad \sigma = t / T,

    of Flash & Hogan (1985); in general it minimises :math:`\int_0^T \dddot p^2 dt` among
    the paths with those boundary conditions.

    Parameters
    ----------
    p0, v0, a0, p1, v1, a1 : arrays (D,)
        Boundary position, velocity and acceleration at ``0`` and ``duration``.
    duration : float
    t : array (N,)

    Returns
    -------
    p, v, a : arrays (N, D)
    """
    T = positive_float(duration, "duration")
    p0, v0, a0, p1, v1, a1 = (np.atleast_1d(np.asarray(x, float)) for x in (p0, v0, a0, p1, v1, a1))
    # p(t) = c0 + c1 t + c2 t^2 + c3 t^3 + c4 t^4 + c5 t^5; c0..c2 from the start.
    c0, c1, c2 = p0, v0, a0 / 2.0
    m = np.array(
        [[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]]
    )
    rhs = np.stack(
        [p1 - (c0 + c1 * T + c2 * T**2), v1 - (c1 + 2 * c2 * T), a1 - 2 * c2]
    )
    c3, c4, c5 = np.linalg.solve(m, rhs)
    t = np.asarray(t, float)[:, None]
    p = c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * c5))))
    v = c1 + t * (2 * c2 + t * (3 * c3 + t * (4 * c4 + t * 5 * c5)))
    a = 2 * c2 + t * (6 * c3 + t * (12 * c4 + t * 20 * c5))
    return p, v, a


def minimum_jerk_path(knot_times, positions, velocities, t) -> np.ndarray:
    """Piecewise minimum-jerk path through knots with given velocities (zero accelerations).

    Parameters
    ----------
    knot_times : array (K,)
        Increasing knot times.
    positions, velocities : arrays (K, D)
    t : array (N,)
        Sample times within ``[knot_times[0], knot_times[-1]]``.

    Returns
    -------
    array (N, D)
    """
    knots = as_float_array(knot_times, "knot_times", ndim=1)
    if knots.size < 2 or np.any(np.diff(knots) <= 0):
        raise ValueError("knot_times must hold at least two increasing times")
    pos = as_float_array(positions, "positions", ndim=2)
    vel = as_float_array(velocities, "velocities", ndim=2)
    t = as_float_array(t, "t", ndim=1)
    out = np.empty((t.size, pos.shape[1]))
    seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, knots.size - 2)
    zero = np.zeros(pos.shape[1])
    for k in range(knots.size - 1):
        rows = seg == k
        if np.any(rows):
            out[rows] = quintic(
                pos[k], vel[k], zero, pos[k + 1], vel[k + 1], zero,
                knots[k + 1] - knots[k], t[rows] - knots[k],
            )[0]
    return out


def _catmull_rom(values: np.ndarray, times: np.ndarray, k: int) -> np.ndarray:
    """Knot velocity from its neighbours (Catmull-Rom), zero at the first and last knot."""
    if k in (0, len(times) - 1):
        return np.zeros(values.shape[1])
    return (values[k + 1] - values[k - 1]) / (times[k + 1] - times[k - 1])


@dataclass(frozen=True)
class TeacherDemo:
    """The synthetic forehand.

    Attributes
    ----------
    t : array (T,)
        Sample times (s).
    q : array (T, 10)
        Recorded joint angles (:data:`SWING_JOINTS`), with sensor noise.
    q_clean : array (T, 10)
        The joint angles before the noise.
    racket : array (T, 3)
        Racket-centre path of the clean joint angles (forward kinematics).
    racket_planned : array (T, 3)
        The minimum-jerk racket path the IK tracked.
    contact_time : float
        Time of the contact key pose.
    ik_error : array (T,)
        Distance (m) between the planned and the IK racket position.
    noise_std : float
        Standard deviation of the sensor noise (rad).
    """

    t: np.ndarray
    q: np.ndarray
    q_clean: np.ndarray
    racket: np.ndarray
    racket_planned: np.ndarray
    contact_time: float
    ik_error: np.ndarray
    noise_std: float

    @property
    def duration(self) -> float:
        """Duration of the demonstration (s)."""
        return float(self.t[-1] - self.t[0])

    def trajectory(self) -> Trajectory:
        """Return the recorded joint angles as a :class:`~dmpkit.Trajectory` (positions only)."""
        return Trajectory(self.t, self.q)


def _pose(model: mujoco.MjModel, data: mujoco.MjData, adr: np.ndarray, q) -> tuple:
    data.qpos[adr] = q
    mujoco.mj_kinematics(model, data)
    site = data.site(RACKET_SITE)
    return site.xpos.copy(), site.xmat.reshape(3, 3).copy()


def _derivative(path, t: np.ndarray, h: float = 1e-5) -> np.ndarray:
    """Central difference of ``path(t)`` (rows of positions) at the times ``t``."""
    return (path(t + h) - path(t - h)) / (2.0 * h)


def _site_jacobian(model, data, adr, q) -> np.ndarray:
    """Jacobian (3, 10) of the racket centre with respect to the swing joints at ``q``."""
    _pose(model, data, adr, q)
    mujoco.mj_comPos(model, data)
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, None, model.site(RACKET_SITE).id)
    dof = np.array([model.jnt_dofadr[model.joint(j).id] for j in SWING_JOINTS])
    return jacp[:, dof]


def make_teacher_demo(
    model: mujoco.MjModel,
    *,
    rate: float = 200.0,
    noise_std: float = 0.002,
    seed: int = 0,
) -> TeacherDemo:
    """Return the synthetic forehand demonstration on the tennis humanoid.

    Parameters
    ----------
    model : mujoco.MjModel
        :func:`dmpkit.robot.humanoid.humanoid_tennis_model` (any model with the swing joints and
        the ``racket_center`` site).
    rate : float
        Sampling rate (Hz), within 100-500 as motion-capture and exoskeleton recordings.
    noise_std : float
        Standard deviation of the Gaussian sensor noise added to every joint angle (rad).
    seed : int
        Seed of the noise.

    Returns
    -------
    TeacherDemo
    """
    rate = positive_float(rate, "rate")
    if not 100.0 <= rate <= 500.0:
        raise ValueError(f"rate must be within 100-500 Hz, got {rate}")
    noise_std = positive_float(noise_std, "noise_std", allow_zero=True)
    data = mujoco.MjData(model)
    if model.nkey > 0:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    adr = np.array([model.joint(j).qposadr[0] for j in SWING_JOINTS])
    keys = np.array(list(KEY_POSTURES.values()))
    knots = np.array(KEY_TIMES)
    contact = list(KEY_POSTURES).index("contact")
    # Joint-space guide: minimum-jerk segments through the key postures, the contact passed
    # with the Catmull-Rom velocity scaled to the racket speed CONTACT_SPEED.
    vel_joints = np.array([_catmull_rom(keys, knots, k) for k in range(len(knots))])
    jac = _site_jacobian(model, data, adr, keys[contact])
    vel_joints[contact] *= CONTACT_SPEED / np.linalg.norm(jac @ vel_joints[contact])
    # Cartesian racket path: minimum-jerk segments through the racket's positions at the key
    # postures and at the guide's mid-segment postures, with the guide's racket velocities.
    cart_knots = np.sort(np.concatenate([knots, 0.5 * (knots[1:] + knots[:-1])]))
    cart_q = minimum_jerk_path(knots, keys, vel_joints, cart_knots)
    cart_qd = _derivative(lambda tt: minimum_jerk_path(knots, keys, vel_joints, tt), cart_knots)
    positions = np.array([_pose(model, data, adr, q)[0] for q in cart_q])
    vel_p = np.array(
        [_site_jacobian(model, data, adr, q) @ qd for q, qd in zip(cart_q, cart_qd, strict=True)]
    )
    t = np.arange(0.0, knots[-1] + 0.5 / rate, 1.0 / rate)
    guide = minimum_jerk_path(knots, keys, vel_joints, t)
    p_path = minimum_jerk_path(cart_knots, positions, vel_p, t)
    # The torso and the wrist follow the guide; IK of the shoulder and elbow places the racket
    # centre on the path, their redundant DOF pulled towards the guide posture.
    q_clean = np.empty((t.size, len(SWING_JOINTS)))
    racket = np.empty((t.size, 3))
    for k in range(t.size):
        data.qpos[adr] = guide[k]
        result = solve_ik(
            model, RACKET_SITE, p_path[k], joints=PLACING_JOINTS, q0=guide[k, 3:7],
            rest=guide[k, 3:7], rest_gain=0.3, data=data, restarts=0, max_iter=100,
        )
        q_clean[k] = guide[k]
        q_clean[k, 3:7] = result.q
        racket[k] = result.position
    rng = np.random.default_rng(seed)
    q = q_clean + rng.normal(0.0, noise_std, q_clean.shape)
    return TeacherDemo(
        t=t,
        q=q,
        q_clean=q_clean,
        racket=racket,
        racket_planned=p_path,
        contact_time=float(knots[contact]),
        ik_error=np.linalg.norm(racket - p_path, axis=1),
        noise_std=noise_std,
    )

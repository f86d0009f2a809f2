r"""The arm's rest posture following a Cartesian rest pose of the racket (Schaal 2006 [1]_).

The rest pose (racket position and face tilt) is moved by a discrete DMP; the joints follow it by
one damped least-squares update per control tick, resolved motion rate control [2]_ with error
feedback and a pull of the redundant degree of freedom towards the home posture
(:class:`CartesianRestRunner`, :func:`rest_velocity`). A fixed amount of work per tick: no
inverse-kinematics solve and no iteration.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
.. [2] D. E. Whitney, "Resolved motion rate control of manipulators and human prostheses," *IEEE
   Transactions on Man-Machine Systems* 10(2), 1969.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from dmpkit._jit import jit, warm
from dmpkit._validation import positive_float
from dmpkit.primitives.superposition import point_to_point_dmp
from dmpkit.robot.builders import ARM_JOINT_NAMES

ARM_JOINTS = ARM_JOINT_NAMES
#: Joints of the oscillation: the three flexion hinges, parallel at the rest posture.
OSCILLATION_JOINTS = ("shoulder_flex", "elbow", "wrist_flex")
SITE = "racket_center"
#: Radius of the racket face (m): an impact farther from its centre is not on the racket.
RACKET_RADIUS = 0.10


def _rotation_xy(tilt: np.ndarray) -> np.ndarray:
    """World rotation tipping the z axis towards ``(tilt_x, tilt_y)``.

    ``R e_z`` has horizontal components ``(sin b cos c, -sin c)`` ~ ``(tilt_x, tilt_y)`` for small
    angles.
    """
    b, c = float(tilt[0]), -float(tilt[1])
    cb, sb, cc, sc = math.cos(b), math.sin(b), math.cos(c), math.sin(c)
    ry = np.array([[cb, 0.0, sb], [0.0, 1.0, 0.0], [-sb, 0.0, cb]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cc, -sc], [0.0, sc, cc]])
    return rx @ ry


class CartesianRestRunner:
    """The arm's rest posture following a Cartesian rest pose of the racket.

    Position ``p_o`` and face tilt, both moved by one discrete DMP, mapped to joints by a Jacobian
    update per step.

    Parameters
    ----------
    model : mujoco.MjModel
    q_home : array (7,)
        Rest posture at the start (the racket's pose there is the initial rest pose).
    gain : float
        Error feedback ``K_p = K_r`` (1/s) of the differential IK.
    null_gain : float
        Pull of the redundant DOF towards ``q_home`` (1/s).
    damping : float
        Damping of the pseudo-inverse.
    duration : float
        Duration of the discrete DMP moving the rest pose (s); new goals reach it through the
        DMP's goal filter.

    Attributes
    ----------
    y, yd, ydd : arrays (7,)
        Joint rest posture, velocity and acceleration.
    pose : array (5,)
        Wanted rest pose ``(x, y, z, tilt_x, tilt_y)``.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        q_home: np.ndarray,
        *,
        gain: float = 60.0,
        null_gain: float = 2.0,
        damping: float = 1e-3,
        duration: float = 0.3,
    ) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.sid = model.site(SITE).id
        self.qadr = np.array([model.joint(n).qposadr[0] for n in ARM_JOINTS])
        self.dadr = np.array([model.joint(n).dofadr[0] for n in ARM_JOINTS])
        self.q_home = np.asarray(q_home, float).copy()
        self.gain = positive_float(gain, "gain")
        self.null_gain = positive_float(null_gain, "null_gain", allow_zero=True)
        self.damping = positive_float(damping, "damping")
        self._jp = np.zeros((3, model.nv))
        self._jr = np.zeros((3, model.nv))
        self._jac = np.zeros((6, len(ARM_JOINTS)))
        self._task = np.zeros(6)
        first = int(self.dadr[0])
        contiguous = np.array_equal(self.dadr, np.arange(first, first + len(ARM_JOINTS)))
        self._cols = slice(first, first + len(ARM_JOINTS)) if contiguous else self.dadr
        p, rot = self._fk(self.q_home)
        self.home_rotation = rot.copy()
        self.pose = np.concatenate([p, [0.0, 0.0]])
        self.pose_velocity = np.zeros(5)
        self.pose_acceleration = np.zeros(5)
        self.discrete = point_to_point_dmp(5).start(
            start=self.pose, start_velocity=np.zeros(5), goal=self.pose, duration=duration,
            filter_changes=True,
        )
        self.y = self.q_home.copy()
        self.yd = np.zeros(7)
        self.ydd = np.zeros(7)
        self.t = 0.0
        warm(rest_velocity, lambda: (self._jac, self._task, self.y, self.q_home,
                                     self.null_gain, self.damping**2))

    def _fk(self, q: np.ndarray):
        self.data.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.site_xpos[self.sid].copy(), self.data.site_xmat[self.sid].reshape(3, 3)

    def shift(self, goal: np.ndarray) -> None:
        """Send the rest pose to ``goal = (x, y, z, tilt_x, tilt_y)``.

        The goal of the discrete DMP moves there through its goal filter (one runner for the whole
        run, so no step matrices are recomputed at a new goal).
        """
        self.discrete.set_goal(goal)

    def step(self, dt: float):
        """Advance the Cartesian rest pose and the joint rest posture by ``dt``.

        A fixed amount of work per call: one forward kinematics, one site Jacobian and one
        compiled damped least-squares solve (:func:`rest_velocity`), no iteration and no array
        that grows.
        """
        self.pose, self.pose_velocity, self.pose_acceleration = self.discrete.step(dt)
        m, d = self.model, self.data
        q = self.y
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, self._jp, self._jr, self.sid)
        jac = self._jac
        jac[:3] = self._jp[:, self._cols]
        jac[3:] = self._jr[:, self._cols]
        rot = d.site_xmat[self.sid].reshape(3, 3)
        want = _rotation_xy(self.pose[3:]) @ self.home_rotation
        task = self._task
        task[:3] = self.pose_velocity[:3] + self.gain * (self.pose[:3] - d.site_xpos[self.sid])
        task[3:] = self.gain * _rotation_vector(want @ rot.T)
        task[3] -= self.pose_velocity[4]
        task[4] += self.pose_velocity[3]
        qd = rest_velocity(jac, task, q, self.q_home, self.null_gain, self.damping**2)
        self.ydd = (qd - self.yd) / dt
        self.yd = qd
        self.y = q + qd * dt
        self.t += dt
        return self.y.copy(), self.yd.copy(), self.ydd.copy()


@jit
def rest_velocity(jac, task, q, q_home, null_gain, damping2):
    r"""Return the joint velocity of the damped least-squares rest update.

    .. math::

        \dot\theta = n + J^T (J J^T + \lambda^2 I)^{-1} (v - J n),\qquad
        n = k_n (\theta_{home} - \theta),

    which is ``J^+ v + (I - J^+ J) n`` with the damped pseudo-inverse
    ``J^+ = J^T (J J^T + lambda^2 I)^{-1}``, solved by a Cholesky factorisation of the
    6 x 6 symmetric positive definite matrix (a fixed number of operations).
    """
    m, n = jac.shape
    null = null_gain * (q_home - q)
    a = np.empty((m, m))
    b = np.empty(m)
    for i in range(m):
        acc = task[i]
        for k in range(n):
            acc -= jac[i, k] * null[k]
        b[i] = acc
        for j in range(i + 1):
            acc = 0.0
            for k in range(n):
                acc += jac[i, k] * jac[j, k]
            a[i, j] = acc
        a[i, i] += damping2
    # Cholesky a = L L^T, in place in the lower triangle.
    for j in range(m):
        acc = a[j, j]
        for k in range(j):
            acc -= a[j, k] * a[j, k]
        a[j, j] = math.sqrt(acc)
        for i in range(j + 1, m):
            acc = a[i, j]
            for k in range(j):
                acc -= a[i, k] * a[j, k]
            a[i, j] = acc / a[j, j]
    for i in range(m):
        acc = b[i]
        for k in range(i):
            acc -= a[i, k] * b[k]
        b[i] = acc / a[i, i]
    for i in range(m - 1, -1, -1):
        acc = b[i]
        for k in range(i + 1, m):
            acc -= a[k, i] * b[k]
        b[i] = acc / a[i, i]
    out = null.copy()
    for k in range(n):
        acc = 0.0
        for i in range(m):
            acc += jac[i, k] * b[i]
        out[k] += acc
    return out


def _rotation_vector(rot: np.ndarray) -> np.ndarray:
    """Axis times angle of a rotation matrix."""
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, rot.reshape(-1))
    vel = np.empty(3)
    mujoco.mju_quat2Vel(vel, quat, 1.0)
    return vel

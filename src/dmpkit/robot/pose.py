r"""A pose runner bound to joints: inverse kinematics of a site at every step.

A Cartesian primitive (the protocol :class:`~dmpkit.primitives.runner.PoseRunner`, e.g.
``CartesianDMP(...).fit(...).start()``) plans a position and an orientation, not joint angles.
:class:`PoseJointRunner` turns it into a joint-space runner the execution loop can bind: at each
step it solves the inverse kinematics of a site for the planned pose (warm-started at the last
solution, so the redundant arm does not jump between branches) and maps the planned twist to
joint velocities through the site's Jacobian :math:`J = [J_p; J_r]`,

.. math::

    \dot q_k = J^{+} \begin{bmatrix} v \\ \omega \end{bmatrix}
    + (I - J^{+} J) \frac{q_k - q_{k-1}}{\Delta t},
    \qquad \ddot q_k = \frac{\dot q_k - \dot q_{k-1}}{\Delta t}:

the least-squares solution for the planned twist, plus the motion of the IK solutions along the
self-motion of a redundant arm (which the twist does not determine), so the commanded velocity is
the rate of the commanded positions; the acceleration is the change of that velocity over the
step.
The joint-space plan then drives the robot through the computed-torque controller as any other
runner (Ude et al. 2014 [1]_ for the orientation DMPs, Schaal 2006 [2]_ for the servo).

References
----------
.. [1] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space
   dynamic movement primitives. IEEE International Conference on Robotics and Automation
   (ICRA), 2997-3004.
.. [2] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from dmpkit._validation import positive_float
from dmpkit.primitives.runner import PoseRunner
from dmpkit.robot.ik import InverseKinematics, UnreachableTargetError

__all__ = ["PoseJointRunner"]


class PoseJointRunner:
    """A :class:`~dmpkit.primitives.runner.PoseRunner` as a joint runner, through IK of a site.

    Parameters
    ----------
    model : mujoco.MjModel
    site : str
        The site that follows the planned pose.
    runner : PoseRunner
        The Cartesian primitive in progress.
    joints : sequence of str, optional
        Joints the IK moves (default: every hinge and slide); bind the runner to
        :attr:`joint_names`.
    q0 : array, optional
        Initial guess of the first solve and rest posture of the redundant DOF (default: the
        model's first keyframe).
    max_iter : int
        Iterations of each solve (warm-started, so few are needed).
    **options
        Further keyword arguments of :func:`~dmpkit.robot.ik.solve_ik`.

    Attributes
    ----------
    t : float
        Time (s) since the runner started (the pose runner's own clock).
    y, yd, ydd : arrays (n,)
        Joint positions, velocities and accelerations of the current pose.
    residual : float
        Position error (m) of the last IK solve.

    Raises
    ------
    UnreachableTargetError
        At a step whose pose the IK cannot reach.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        site: str,
        runner: PoseRunner,
        *,
        joints: Sequence[str] | None = None,
        q0=None,
        max_iter: int = 30,
        **options: Any,
    ) -> None:
        if not isinstance(runner, PoseRunner):
            raise TypeError(
                f"runner must be a pose runner (state and step), got {type(runner).__name__}"
            )
        options.setdefault("restarts", 0)
        self.runner = runner
        self.ik = InverseKinematics(
            model, site, joints=joints, q0=q0, warm_start=True, max_iter=max_iter, **options
        )
        self.model = model
        self._data = mujoco.MjData(model)
        self._site = model.site(site).id
        self._dofs = self.ik.chain.dof
        self._jp = np.zeros((3, model.nv))
        self._jr = np.zeros((3, model.nv))
        self.t = 0.0
        self.residual = float("nan")
        self.y, self.yd = self._joint_state(runner.state)
        self.ydd = np.zeros_like(self.yd)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints the runner drives, in the order of its output."""
        return self.ik.joint_names

    def _joint_state(self, state, dt: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions (IK) and velocities (Jacobian least squares) of a Cartesian state.

        With ``dt > 0`` the null-space part of the velocity is the IK solution's change since
        the last state over ``dt``.
        """
        result = self.ik.solve(state.position, state.orientation)
        if not result.reachable:
            raise UnreachableTargetError(np.asarray(state.position, float), result)
        q = result.q.copy()
        self.residual = float(result.position_error)
        data = self._data
        data.qpos[self.ik.chain.qpos] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)
        mujoco.mj_jacSite(self.model, data, self._jp, self._jr, self._site)
        jac = np.vstack([self._jp[:, self._dofs], self._jr[:, self._dofs]])
        twist = np.concatenate([state.velocity, state.angular_velocity])
        pinv = np.linalg.pinv(jac)
        qd = pinv @ twist
        if dt > 0:
            qd += (q - self.y) / dt - pinv @ (jac @ ((q - self.y) / dt))
        return q, qd

    def step(self, dt: float, **kwargs: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Step the pose runner by ``dt`` (its own keyword arguments); return ``(y, yd, ydd)``."""
        dt = positive_float(dt, "dt")
        state = self.runner.step(dt, **kwargs)
        q, qd = self._joint_state(state, dt)
        self.ydd = (qd - self.yd) / dt
        self.y, self.yd = q, qd
        self.t += dt
        return self.y, self.yd, self.ydd

"""Part 4 of the poses experiment: a pose movement replayed on the 7-DOF arm at 420 Hz.

A :class:`~dmpkit.primitives.cartesian_discrete.CartesianDMP` (the orientation of Ude et al. (2014)
[2]_) drives the simulated arm's joints through inverse kinematics with orientation
(:class:`PoseOnArm`), under computed-torque control at the 420 Hz servo rate of the robot of
Schaal (2006) [1]_; :func:`arm_replay` measures the tracking of the planned pose, the reach of a
new goal pose and the time of each controller tick. MuJoCo is imported only when they run.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In Adaptive Motion of Animals and Machines (pp. 261-280). Springer.
.. [2] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dmpkit.experiments.poses_data import minimum_jerk
from dmpkit.experiments.poses_measures import angle_deg
from dmpkit.numerics import quaternion as Q
from dmpkit.primitives.cartesian_discrete import CartesianDMP

#: The controller's tick budget (s): one period at 420 Hz.
TICK_BUDGET = 1.0 / 420.0
#: The arm's tool site.
SITE = "fingertip"
#: The arm's new goal pose relative to the demonstrated one: a shift (m, world frame) and a turn
#: (rotation vector, rad, world frame) of 20 deg.
ARM_GOAL_SHIFT = np.array([-0.03, 0.03, -0.03])
ARM_GOAL_TURN = np.radians(20.0) * np.array([0.6, 0.0, 0.8])


class PoseOnArm:
    """A :class:`~dmpkit.primitives.cartesian_runner.CartesianRunner` driving an arm's joints.

    Each step: the pose's next sample, inverse kinematics with orientation (warm-started at the
    last solution), the joint velocity from the site Jacobian (least squares on the linear and
    angular velocity) and the joint acceleration by differencing it. Bound to an
    :class:`~dmpkit.robot.ExecutionLoop`, it is stepped once per controller tick.
    """

    def __init__(self, model, site: str, runner, q0: np.ndarray) -> None:
        import mujoco

        from dmpkit.robot import InverseKinematics

        self._mj = mujoco
        self.model, self.runner = model, runner
        self.ik = InverseKinematics(model, site, q0=q0, warm_start=True, restarts=0, max_iter=30)
        self.data = mujoco.MjData(model)
        self.sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
        self.dofs = self.ik.chain.dof
        self._jac = np.zeros((6, model.nv))
        self.y = np.array(q0, float)
        self.yd = np.zeros_like(self.y)
        self.ydd = np.zeros_like(self.y)

    def step(self, dt: float):
        """Advance the pose by ``dt``; return the joints' position, velocity and acceleration."""
        mj = self._mj
        state = self.runner.step(dt)
        q = self.ik(state.position, state.orientation)
        self.data.qpos[:] = q
        mj.mj_kinematics(self.model, self.data)
        mj.mj_comPos(self.model, self.data)
        mj.mj_jacSite(self.model, self.data, self._jac[:3], self._jac[3:], self.sid)
        qd = np.linalg.lstsq(self._jac[:, self.dofs],
                             np.r_[state.velocity, state.angular_velocity], rcond=None)[0]
        self.ydd = (qd - self.yd) / dt
        self.y, self.yd = q, qd
        return q, qd, self.ydd


def _site_pose(model, data, sid: int, qpos: np.ndarray):
    import mujoco

    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, data.site_xmat[sid].copy())
    return data.site_xpos[sid].copy(), quat


def arm_replay(duration: float = 1.5, factor: float = 1.2, video: Path | None = None,
               fps: float = 20.0) -> dict:
    """Replay a pose movement on the 7-DOF arm to a new goal pose at 420 Hz.

    The demonstration (synthetic) is the fingertip's pose along a joint-space minimum-jerk movement
    from the arm's home posture; the replay's goal pose is moved by 5 cm and turned by 20 deg
    from the demonstrated one. The loop runs ``factor`` times the duration. Measured: the
    fingertip's pose against the planned pose at every tick (the simulated arm) and at the
    commanded joints (the IK), the final pose against the new goal, and the tick times
    (:func:`~dmpkit.experiments.realtime.tick_summary`).
    """
    import mujoco

    from dmpkit.experiments.realtime import tick_summary
    from dmpkit.robot import ComputedTorqueController, ExecutionLoop, arm_model

    model = arm_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    home = data.qpos.copy()
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, SITE)
    target = home + np.array([0.5, 0.3, -0.4, -0.5, 0.8, 0.3, -0.2])
    t = np.linspace(0.0, duration, 301)
    poses = [_site_pose(model, data, sid, home + s * (target - home))
             for s in minimum_jerk(t / duration)]
    p = np.array([a for a, _ in poses])
    q = Q.continuous(np.array([b for _, b in poses]))
    dmp = CartesianDMP(30).fit(t, p, q)
    goal_p = p[-1] + ARM_GOAL_SHIFT
    goal_q = Q.product(Q.exp(ARM_GOAL_TURN), q[-1])
    loop = ExecutionLoop(model, ComputedTorqueController(model), sites=[SITE])
    driver = PoseOnArm(model, SITE, dmp.start(goal_position=goal_p, goal_orientation=goal_q),
                       loop.q)
    loop.bind(driver, loop.joint_names)
    log = loop.run(factor * duration)
    period = loop.controller.period
    # The ticks fall on physics steps (the first at or after each k / 420 s): the plan is sampled
    # at the physics step, and read at each tick's own time.
    step = float(model.opt.timestep)
    plan = dmp.rollout(goal_position=goal_p, goal_orientation=goal_q, dt=step,
                       t_end=factor * duration + 2 * period)
    at = np.round(np.asarray(log.t) / step).astype(int)
    n = int(np.sum(at < len(plan.t)))
    at = at[:n]
    arm = [_site_pose(model, data, sid, row) for row in log.qpos[:n]]
    arm_p = np.array([a for a, _ in arm])
    arm_q = np.array([b for _, b in arm])
    # The joints commanded at tick k are the IK of the pose at k / 420 s (the runner's clock).
    commanded = dmp.rollout(goal_position=goal_p, goal_orientation=goal_q, dt=period,
                            t_end=(n - 1) * period)
    n_cmd = min(n, len(commanded.t))
    cmd_plan_p, cmd_plan_q = commanded.positions[:n_cmd], commanded.quaternions[:n_cmd]
    cmd = [_site_pose(model, data, sid, row) for row in log.q_des[:n_cmd]]
    cmd_p = np.array([a for a, _ in cmd])
    cmd_q = np.array([b for _, b in cmd])
    pos_err = 1000 * np.linalg.norm(arm_p - plan.positions[at], axis=1)
    ori_err = angle_deg(arm_q, plan.quaternions[at])
    out = {
        "rate_hz": 1.0 / period,
        "ticks": len(log.t),
        "t": log.t[:n],
        "plan": plan,
        "arm_positions": arm_p,
        "position_error_mm": pos_err,
        "orientation_error_deg": ori_err,
        "max_position_error_mm": float(np.max(pos_err)),
        "max_orientation_error_deg": float(np.max(ori_err)),
        "ik_position_error_mm": 1000 * float(np.max(np.linalg.norm(cmd_p - cmd_plan_p,
                                                                   axis=1))),
        "ik_orientation_error_deg": float(np.max(angle_deg(cmd_q, cmd_plan_q))),
        "plan_final_position_error_mm": 1000 * float(np.linalg.norm(plan.positions[at[-1]]
                                                                    - goal_p)),
        "plan_final_orientation_error_deg": float(angle_deg(plan.quaternions[at[-1]], goal_q)),
        "max_joint_error_rad": float(np.max(np.abs(log.q - log.q_des))),
        "final_joint_error_rad": float(np.max(np.abs(log.q[-1] - log.q_des[-1]))),
        "final_position_error_mm": 1000 * float(np.linalg.norm(arm_p[-1] - goal_p)),
        "final_orientation_error_deg": float(angle_deg(arm_q[-1], goal_q)),
        "goal_shift_mm": 1000 * float(np.linalg.norm(goal_p - p[-1])),
        "goal_turn_deg": float(angle_deg(goal_q, q[-1])),
        "tick_time_s": np.asarray(log.tick_time),
        "tick_cpu_time_s": np.asarray(log.tick_cpu_time),
        "tick_times": tick_summary(log.tick_cpu_time, log.tick_time, period),
        "demo_positions": p,
        "goal": (goal_p, goal_q),
        "video": None,
    }
    if video is not None:
        from dmpkit.robot.render import animate_log

        out["video"] = animate_log(model, log, video, fps=fps, camera="iso", width=400,
                                   height=300, bodies=("upper_arm",), sites=[SITE])
    return out

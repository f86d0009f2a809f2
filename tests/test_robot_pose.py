"""A Cartesian pose primitive bound to the arm's joints through inverse kinematics."""

import mujoco
import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit import CartesianDMP
from dmpkit.numerics import quaternion as Q
from dmpkit.primitives.runner import Runner
from dmpkit.robot import ExecutionLoop, UnreachableTargetError, arm_model
from dmpkit.robot.pose import PoseJointRunner

pytestmark = pytest.mark.slow  # a Cartesian fit and a simulated second


def _site_pose(model, data, sid, q):
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, data.site_xmat[sid])
    return data.site_xpos[sid].copy(), quat


@pytest.fixture(scope="module")
def reach():
    """Synthetic demonstration: the fingertip pose along a joint-space minimum-jerk reach."""
    model = arm_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    home = data.qpos.copy()
    sid = model.site("fingertip").id
    target = home + np.array([0.4, 0.2, -0.3, -0.4, 0.5, 0.2, -0.2])
    t = np.linspace(0.0, 0.6, 121)
    joints = home + minimum_jerk(t / 0.6)[:, None] * (target - home)
    poses = [_site_pose(model, data, sid, qk) for qk in joints]
    p = np.array([a for a, _ in poses])
    q = Q.continuous(np.array([b for _, b in poses]))
    return model, CartesianDMP(20).fit(t, p, q), p, q


def test_a_pose_primitive_drives_the_arm_through_ik(reach):
    model, dmp, p, q = reach
    loop = ExecutionLoop(model, sites=["fingertip"])
    driver = PoseJointRunner(model, "fingertip", dmp.start(), q0=loop.q)
    assert driver.joint_names == loop.joint_names and isinstance(driver, Runner)
    loop.set_state(driver.y, driver.yd)
    loop.bind(driver, driver.joint_names)
    log = loop.run(0.8)
    plan = dmp.rollout(dt=loop.controller.period, t_end=0.8)
    n = min(len(plan.t), len(log.t))
    data = mujoco.MjData(model)
    sid = model.site("fingertip").id
    # The commanded joints put the fingertip at the planned pose (IK within 0.1 mm, 0.01 rad).
    for k in range(0, n, 20):
        commanded_p, commanded_q = _site_pose(model, data, sid, log.q_des[k])
        assert np.linalg.norm(commanded_p - plan.positions[k]) < 1e-4
        assert Q.angle_between(commanded_q, plan.quaternions[k]) < 1e-2
    # The commanded velocity is the rate of the commanded positions (planned at k / 420 s; the
    # ticks themselves land on the 1 ms physics steps), self-motion of the redundant arm included.
    rate = np.gradient(log.q_des[:n], loop.controller.period, axis=0)
    gap = (log.qd_des - rate)[2 : n - 2]
    assert np.abs(gap).max() < 0.02 and np.sqrt(np.mean(gap**2)) < 2e-3  # 7e-3 without it
    # The simulated arm follows (computed torque at 420 Hz) and ends at the goal pose.
    assert np.max(np.linalg.norm(log.sites["fingertip"][:n] - plan.positions[:n], axis=1)) < 5e-3
    end_p, end_q = _site_pose(model, data, sid, log.qpos[-1])
    assert np.linalg.norm(end_p - p[-1]) < 5e-3 and Q.angle_between(end_q, q[-1]) < 0.02
    assert driver.t == pytest.approx(loop.tick * loop.controller.period - loop.controller.period)


def test_pose_joint_runner_checks_its_input_and_the_workspace(reach):
    model, dmp, p, _ = reach
    with pytest.raises(TypeError, match="pose runner"):
        PoseJointRunner(model, "fingertip", dmp.start().step)
    with pytest.raises(ValueError, match="site"):
        PoseJointRunner(model, "nose", dmp.start())
    far = dmp.start(goal_position=p[-1] + np.array([0.0, 0.0, 3.0]), duration=0.3)
    driver = PoseJointRunner(model, "fingertip", far)
    with pytest.raises(UnreachableTargetError, match="unreachable"):
        for _ in range(200):
            driver.step(1 / 420)

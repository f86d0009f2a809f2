"""Inverse kinematics: reachable targets to within 1 mm inside the joint limits, unreachable ones
reported with the closest reachable point."""

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmpkit.robot import (
    InverseKinematics,
    UnreachableTargetError,
    arm_model,
    humanoid_drummer_model,
    solve_ik,
)

ARM = arm_model()
LOWER, UPPER = ARM.jnt_range.T
SHOULDER = np.array([0.0, 0.0, 1.2])
REACH = 0.67


def _fk(q, site="fingertip", model=ARM):
    data = mujoco.MjData(model)
    data.qpos[: q.size] = q
    mujoco.mj_kinematics(model, data)
    return data.site(site).xpos.copy(), data.site(site).xmat.copy()


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(u=st.lists(st.floats(0.02, 0.98), min_size=7, max_size=7))
def test_reachable_targets_are_reached_within_limits(u):
    """Targets made by forward kinematics of random postures inside the limits are reachable."""
    q_true = LOWER + np.asarray(u) * (UPPER - LOWER)
    target, _ = _fk(q_true)
    ik = InverseKinematics(ARM, "fingertip")
    result = ik.solve(target)
    assert result.reachable
    assert result.position_error < 1e-4  # 0.1 mm, well inside the 1 mm requirement
    assert np.all(result.q >= LOWER - 1e-12) and np.all(result.q <= UPPER + 1e-12)
    position, _ = _fk(result.q)
    assert np.linalg.norm(position - target) == pytest.approx(result.position_error, abs=1e-12)


def test_orientation_targets_are_reached():
    q_true = np.array([0.5, 0.3, 0.2, 1.0, 0.3, 0.2, 0.1])
    position, xmat = _fk(q_true)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, xmat)
    result = solve_ik(ARM, "fingertip", position, quat, q0=np.zeros(7))
    assert result.reachable
    assert result.position_error < 1e-4 and result.orientation_error < 1e-3
    _, achieved = _fk(result.q)
    np.testing.assert_allclose(achieved, xmat, atol=2e-3)


@pytest.mark.parametrize("direction", [[1, 0, 0], [0.3, -1, 0.2], [0.5, 0, -1]])
def test_unreachable_target_gives_the_closest_reachable_point(direction):
    """A target 2 m away: the closest reachable point is at full reach towards it."""
    d = np.asarray(direction, float)
    d /= np.linalg.norm(d)
    target = SHOULDER + 2.0 * d
    ik = InverseKinematics(ARM, "fingertip")
    result = ik.solve(target)
    assert not result.reachable
    closest = result.position
    assert np.linalg.norm(closest - SHOULDER) == pytest.approx(REACH, abs=2e-3)
    assert np.dot(closest - SHOULDER, d) / REACH > 0.99
    assert result.position_error == pytest.approx(np.linalg.norm(target - closest))
    with pytest.raises(UnreachableTargetError, match="closest reachable point") as info:
        ik(target)
    np.testing.assert_allclose(info.value.result.position, closest, atol=1e-3)
    assert isinstance(info.value, ValueError)


def test_joint_limits_bind_when_the_target_needs_more_range():
    """With the elbow limited to [0, 0.3] rad, a point 0.35 m from the shoulder is out of reach:
    IK stops at the limit rather than bending past it."""
    model = arm_model()
    elbow = model.joint("elbow").id
    model.jnt_range[elbow] = [0.0, 0.3]
    target = SHOULDER + np.array([0.3, -0.1, -0.15])
    result = solve_ik(model, "fingertip", target)
    assert not result.reachable
    assert 0.0 <= result.q[3] <= 0.3
    assert result.q[3] == pytest.approx(0.3, abs=1e-9)
    assert np.all(result.q >= model.jnt_range[:, 0]) and np.all(result.q <= model.jnt_range[:, 1])
    # With the full range the same target is reachable.
    assert solve_ik(ARM, "fingertip", target).reachable


def test_ik_on_a_subset_of_joints_of_the_humanoid():
    model = humanoid_drummer_model()
    joints = [
        f"right_{n}"
        for n in (
            "shoulder_flex",
            "shoulder_abd",
            "humeral_rot",
            "elbow",
            "wrist_pro",
            "wrist_flex",
            "wrist_dev",
        )
    ]
    ik = InverseKinematics(model, "right_stick_tip", joints=joints)
    drum = model.body("drum")
    target = drum.pos + np.array([0.05, -0.1, model.geom("drum").size[1] + 0.02])
    q = ik(target)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    for name, value in zip(joints, q, strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    assert np.linalg.norm(data.site("right_stick_tip").xpos - target) < 1e-3
    # The other joints kept the keyframe posture.
    assert (
        data.qpos[model.joint("left_elbow").qposadr[0]]
        == model.key_qpos[0][model.joint("left_elbow").qposadr[0]]
    )


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="site"):
        solve_ik(ARM, "no_site", [0.3, 0, 1])
    with pytest.raises(ValueError, match="position"):
        solve_ik(ARM, "fingertip", [0.3, 0])
    with pytest.raises(ValueError, match="joints"):
        solve_ik(ARM, "fingertip", [0.3, 0, 1], joints=["elbow", "knee"])


def test_ik_callable_is_a_smooth_function_of_the_target():
    """What the superposition's Cartesian rest position needs: ``ik(x)`` depends on ``x`` alone,
    and its finite-difference Jacobian inverts the site Jacobian (``J_site Dik = I``)."""
    ik = InverseKinematics(ARM, "fingertip")
    x = np.array([0.42, -0.12, 1.02])
    q = ik(x)
    ik([0.3, 0.1, 1.3])  # solving elsewhere in between changes nothing
    np.testing.assert_array_equal(ik(x), q)
    h = 1e-4
    dik = np.column_stack([(ik(x + h * e) - ik(x - h * e)) / (2 * h) for e in np.eye(3)])
    data = mujoco.MjData(ARM)
    data.qpos[:] = q
    mujoco.mj_forward(ARM, data)
    jacp = np.zeros((3, ARM.nv))
    mujoco.mj_jacSite(ARM, data, jacp, None, ARM.site("fingertip").id)
    np.testing.assert_allclose(jacp @ dik, np.eye(3), atol=1e-4)
    # Second differences at two step sizes agree: no jumps between neighbouring solutions.
    u = np.array([0.6, -0.64, 0.48])
    second = [(ik(x + s * u) - 2 * q + ik(x - s * u)) / s**2 for s in (1e-4, 2e-4)]
    np.testing.assert_allclose(second[0], second[1], atol=1e-3 * (1 + np.abs(second[1]).max()))

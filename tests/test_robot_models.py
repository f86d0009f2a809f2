"""The robot models: structure, limits, contacts, and the restitution of the ball contacts."""

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from dmpkit.robot import (
    arm_model,
    ball_bouncing_model,
    humanoid_drummer_model,
    joint_table,
    restitution_solref,
    unilateral_restitution,
)

DOCS = Path(__file__).resolve().parents[1] / "docs" / "robot.md"
BUILDERS = {"arm": arm_model, "humanoid": humanoid_drummer_model, "ball": ball_bouncing_model}


def _at_key(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    return data


@pytest.mark.parametrize("name", list(BUILDERS))
def test_every_hinge_is_limited_and_torque_limited(name):
    model = BUILDERS[name]()
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    assert model.nu == len(hinges)
    for a in range(model.nu):
        j = model.actuator_trnid[a, 0]
        assert model.actuator(a).name == model.joint(j).name
        assert model.actuator_ctrllimited[a] and model.actuator_forcelimited[a]
        assert model.actuator_ctrlrange[a, 1] > 0
        assert model.jnt_limited[j]
        lo, hi = model.jnt_range[j]
        assert lo < 0 <= hi or lo <= 0 < hi
        dof = model.jnt_dofadr[j]
        assert model.dof_damping[dof] > 0 and model.dof_armature[dof] > 0
    assert model.opt.timestep <= 1e-3  # physics at 1 kHz or faster


def test_arm_is_a_seven_dof_anthropomorphic_chain():
    model = arm_model()
    names = [model.joint(j).name for j in range(model.njnt)]
    assert names == [
        "shoulder_flex",
        "shoulder_abd",
        "humeral_rot",
        "elbow",
        "wrist_pro",
        "wrist_flex",
        "wrist_dev",
    ]
    # Shoulder joints share the upper-arm body, wrist joints the hand body.
    assert len({model.jnt_bodyid[j] for j in range(3)}) == 1
    assert len({model.jnt_bodyid[j] for j in range(4, 7)}) == 1
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    shoulder = data.xpos[model.body("upper_arm").id]
    reach = np.linalg.norm(data.site("fingertip").xpos - shoulder)
    assert reach == pytest.approx(0.67, abs=1e-9)  # 0.30 + 0.27 + 0.10 m, arm hanging
    arm_mass = sum(model.body(b).mass[0] for b in ("upper_arm", "forearm", "hand"))
    assert arm_mass == pytest.approx(3.75, rel=1e-6)  # ~5 % of a 75 kg adult


def test_humanoid_has_thirty_dofs_a_fixed_pelvis_and_static_instruments():
    model = humanoid_drummer_model()
    assert model.nv == 30 and model.nq == 30
    assert model.body("pelvis").jntnum[0] == 0 and model.body("pelvis").parentid[0] == 0
    for side in ("right", "left"):
        assert (
            sum(
                model.joint(j).name.startswith(side + "_")
                and "hip" not in model.joint(j).name
                and "knee" not in model.joint(j).name
                and "ankle" not in model.joint(j).name
                for j in range(model.njnt)
            )
            == 7
        )
    for body in ("drum", "cymbal"):
        assert model.body(body).jntnum[0] == 0 and model.body(body).weldid[0] == 0


def test_sticks_above_the_drum_at_rest_and_hit_it_when_the_wrists_flex():
    model = humanoid_drummer_model()
    data = _at_key(model)
    assert data.ncon == 0
    for side in ("right", "left"):
        tip = data.site(f"{side}_stick_tip").xpos
        top = model.body("drum").pos[2] + model.geom("drum").size[1]
        assert 0.02 < tip[2] - top < 0.06
    for side in ("right", "left"):
        data.qpos[model.joint(f"{side}_wrist_flex").qposadr[0]] = -0.5
    mujoco.mj_forward(model, data)
    pairs = {
        frozenset((model.geom(c.geom1).name, model.geom(c.geom2).name))
        for c in data.contact[: data.ncon]
    }
    assert pairs == {frozenset(("drum", "right_stick")), frozenset(("drum", "left_stick"))}


def test_left_stick_reaches_the_cymbal():
    from dmpkit.robot.humanoid import CYMBAL_POSTURE

    model = humanoid_drummer_model()
    data = mujoco.MjData(model)
    for name, value in CYMBAL_POSTURE.items():
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    tip = data.site("left_stick_tip").xpos
    centre = model.body("cymbal").pos
    assert np.linalg.norm(tip[:2] - centre[:2]) < 1e-5
    assert tip[2] - centre[2] == pytest.approx(0.04, abs=1e-5)


def test_unilateral_restitution_is_monotone_from_one():
    zetas = np.linspace(0.0, 0.9, 50)
    e = [unilateral_restitution(z) for z in zetas]
    assert e[0] == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.diff(e) < 0)


def _drop_restitution(restitution):
    """Drop the ball on the floor (away from the racket) and measure v_out / v_in."""
    model = ball_bouncing_model(restitution=restitution)
    data = mujoco.MjData(model)
    ball = model.joint("ball")
    data.qpos[ball.qposadr[0] : ball.qposadr[0] + 3] = [-0.6, 0.0, 0.25]
    v_in = v_out = None
    prev = 0.0
    for _ in range(2000):
        mujoco.mj_step(model, data)
        vz = data.qvel[ball.dofadr[0] + 2]
        if v_in is None and data.ncon > 0:
            v_in = prev
        if v_in is not None and data.ncon == 0 and vz > 0:
            v_out = vz
            break
        prev = vz
    return -v_out / v_in


@pytest.mark.parametrize("e", [0.5, 0.8])
def test_ball_bounces_with_the_requested_restitution(e):
    assert _drop_restitution(e) == pytest.approx(e, abs=0.03)


def test_restitution_solref_rejects_bad_values():
    with pytest.raises(ValueError, match="restitution"):
        restitution_solref(1.5)
    with pytest.raises(ValueError, match="frequency"):
        restitution_solref(0.5, frequency=-1.0)
    tc, zeta = restitution_solref(0.5, frequency=400.0, dmax=0.99)
    zeta_eff = zeta * np.sqrt(0.99)
    assert unilateral_restitution(zeta_eff) == pytest.approx(0.5, abs=1e-12)
    assert 1.0 / (tc * zeta_eff) == pytest.approx(400.0)


@pytest.mark.parametrize("name", list(BUILDERS))
def test_docs_hold_the_joint_table_of_each_model(name):
    assert joint_table(BUILDERS[name]()) in DOCS.read_text()


@pytest.mark.slow
def test_the_core_does_not_import_mujoco():
    code = (
        "import sys, dmpkit; assert 'mujoco' not in sys.modules and 'dmpkit.robot' not in "
        "sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)

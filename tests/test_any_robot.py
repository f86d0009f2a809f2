"""Any robot: models that ship in packages on the index, driven through dmpkit.robot.Robot.

Each robot is loaded from its own file, tracks a DMP joint trajectory through the execution loop
with computed torque, solves an IK target at its site and renders one headless frame. The files
are those of gymnasium (installed with the test extra), dm_control (its manipulator and its
Kinova Jaco arm, when installed), example-robot-data (its UR5 URDF with package:// meshes, when
installed) and mujoco-menagerie (Panda and UR5e: its wheel carries only a registry and fetches
the models from GitHub at first use, so the test skips where that cannot be reached). One URDF
and the position servos of one test are synthesised here, and labelled as such.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import ctypes.util
import importlib.metadata
import importlib.util
from functools import cache
from pathlib import Path

import mujoco
import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit import DiscreteDMP
from dmpkit.cli import main
from dmpkit.data.io import read_trajectory
from dmpkit.data.modelfile import save_model
from dmpkit.robot.robot import Robot, resolve_package_path

EGL_MISSING = (
    os.environ.get("MUJOCO_GL", "egl") == "egl" and ctypes.util.find_library("EGL") is None
)
needs_gl = pytest.mark.skipif(EGL_MISSING, reason="no libEGL on this machine")


def _package_dir(name: str) -> Path | None:
    spec = importlib.util.find_spec(name)
    return None if spec is None or spec.origin is None else Path(spec.origin).parent


GYM = _package_dir("gymnasium")
GYM_ASSETS = GYM / "envs" / "mujoco" / "assets" if GYM else None
DMC = _package_dir("dm_control")



def _track(robot: Robot, delta: float = 0.3, duration: float = 1.0, start=None):
    """Track a DMP from the robot's home posture (or ``start``) to ``delta`` rad further (inside
    the limits)."""
    loop = robot.loop()
    if start is not None:
        loop.set_state(start)
    q0 = loop.q_des.copy()
    lo, hi = robot.joint_range.T
    goal = np.clip(q0 + delta, lo + 0.05, hi - 0.05)
    t = np.linspace(0.0, duration, 201)
    dmp = DiscreteDMP(n_basis=15).fit(t, q0 + minimum_jerk(t / t[-1])[:, None] * (goal - q0))
    loop.bind(dmp.start(), robot.joints)
    log = loop.run(duration + 0.3)
    rms = float(np.sqrt(np.mean((log.q - log.q_des) ** 2)))
    return loop, log, goal, rms


def _check(robot: Robot, *, rms_max=2e-3, render=True, start=None):
    """Track, solve IK at the end-effector's final point, render; returns the tracking RMS."""
    loop, log, goal, rms = _track(robot, start=start)
    # The robot really moved, and ends at the DMP's goal.
    assert np.abs(log.q[-1] - log.q[0]).max() > 0.1
    assert np.abs(log.q[-1] - goal).max() < 2e-2
    assert rms < rms_max, rms
    assert loop.controller.n_nan == 0
    # IK at the site: the point the end effector reached, solved from the home posture.
    target = log.sites[robot.site][-1]
    assert np.linalg.norm(target - log.sites[robot.site][0]) > 1e-3
    result = robot.ik().solve(target)
    assert result.reachable
    data = mujoco.MjData(robot.model)
    adr = [robot.model.jnt_qposadr[robot.model.joint(j).id] for j in robot.joints]
    data.qpos[adr] = result.q
    mujoco.mj_kinematics(robot.model, data)
    np.testing.assert_allclose(data.site(robot.site).xpos, target, atol=1e-3)
    if render and not EGL_MISSING:
        frame = robot.render(width=96, height=72)
        assert frame.shape == (72, 96, 3)
        assert frame.std() > 2.0  # not a blank image
    return rms


# ---------------------------------------------------------------------- gymnasium


@needs_gl
@pytest.mark.skipif(GYM is None, reason="gymnasium not installed")
@pytest.mark.parametrize(
    ("name", "body"), [("reacher.xml", "fingertip"), ("pusher_v5.xml", "tips_arm")]
)
def test_gymnasium_arms_track_solve_and_render(name, body):
    """Gymnasium's Reacher and Pusher arms: no sites in the files, so one is added at the tip;
    they step at 10 ms, so the physics step is set to 1 ms for the 420 Hz servo."""
    robot = Robot.from_file(GYM_ASSETS / name, site="tip", site_body=body, timestep=0.001)
    assert set(robot.motors.values()) == {"kept"}  # gymnasium's actuators are torque motors
    # The object/target slides are not actuated and are left out of the default joints.
    assert all(j.startswith(("joint", "r_")) for j in robot.joints)
    _check(robot)


# ---------------------------------------------------------------------- dm_control


@needs_gl
@pytest.mark.skipif(DMC is None, reason="dm_control not installed (pip install dm_control)")
def test_dm_control_manipulator():
    robot = Robot.from_file(
        DMC / "suite" / "manipulator.xml",
        ["arm_root", "arm_shoulder", "arm_elbow", "arm_wrist"],
        "grasp",
    )
    _check(robot)


@needs_gl
@pytest.mark.skipif(DMC is None, reason="dm_control not installed (pip install dm_control)")
def test_dm_control_jaco_velocity_servos_become_torque_motors(tmp_path):
    """The Jaco arm as dm_control builds it: velocity servos (gain kv, bias -kv qdot) with a force
    range, rewritten into torque motors whose ctrlrange is that force range."""
    from dm_control import mjcf
    from dm_control.entities.manipulators.kinova import jaco_arm

    mjcf.export_with_assets(jaco_arm.JacoArm().mjcf_model, tmp_path, "jaco.xml")
    original = mujoco.MjModel.from_xml_path(str(tmp_path / "jaco.xml"))
    assert np.all(original.actuator_biastype == int(mujoco.mjtBias.mjBIAS_AFFINE))
    robot = Robot.from_file(tmp_path / "jaco.xml", site="wristsite")
    assert set(robot.motors.values()) == {"rewritten"}
    m = robot.model
    assert np.all(m.actuator_biastype == int(mujoco.mjtBias.mjBIAS_NONE))
    np.testing.assert_array_equal(m.actuator_ctrlrange, original.actuator_forcerange)
    with pytest.raises(ValueError, match=r"joint 'joint_1' is driven by .*, not a torque motor"):
        Robot.from_file(tmp_path / "jaco.xml", site="wristsite", motors="keep")
    # qpos0 (all zeros) is outside joint_2's and joint_3's limits: start upright instead.
    _check(robot, start=[0.0, np.pi, np.pi, 0.0, 0.0, 0.0])


# ---------------------------------------------------------------------- position servos


def test_position_servos_become_torque_motors():
    """Synthesised: gymnasium's Pusher with its motors turned into position servos (kp = 50,
    force range +-3) through MjSpec, as menagerie's Panda has them."""
    if GYM is None:
        pytest.skip("gymnasium not installed")
    spec = mujoco.MjSpec.from_file(str(GYM_ASSETS / "pusher_v5.xml"))
    for act in spec.actuators:
        act.set_to_position(kp=50.0)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-3.0, 3.0]
    spec.option.timestep = 0.001
    servo = spec.compile()
    assert np.all(servo.actuator_biastype == int(mujoco.mjtBias.mjBIAS_AFFINE))
    robot = Robot.from_spec(spec, site="tip", site_body="tips_arm")
    assert set(robot.motors.values()) == {"rewritten"}
    m = robot.model
    np.testing.assert_array_equal(m.actuator_ctrlrange, np.tile([-3.0, 3.0], (m.nu, 1)))
    np.testing.assert_array_equal(m.actuator_biasprm, 0.0)
    np.testing.assert_array_equal(m.actuator_gainprm[:, 0], 1.0)
    np.testing.assert_allclose(robot.controller().torque_limit, 3.0 * m.actuator_gear[:, 0])
    _track_rms = _track(robot)[3]
    assert _track_rms < 2e-3


# ---------------------------------------------------------------------- URDF

def _box_obj(half=0.02) -> str:
    """A Wavefront OBJ of a cube (synthesised): 8 vertices, 12 triangles."""
    v = [(x, y, z) for x in (-half, half) for y in (-half, half) for z in (-half, half)]
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    lines = [f"v {x} {y} {z}" for x, y, z in v]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


_URDF = """<?xml version="1.0"?>
<robot name="two_link">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0 0 0.15"/><mass value="1.0"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://toy_description/meshes/box.obj"/></geometry>
    </visual>
    <visual><geometry><mesh filename="package://toy_description/meshes/link1.dae"/></geometry>
    </visual>
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.03" length="0.3"/>
    </geometry></collision>
  </link>
  <link name="link2">
    <inertial><origin xyz="0 0 0.15"/><mass value="0.5"/>
      <inertia ixx="0.005" iyy="0.005" izz="0.0005" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.15"/>
      <geometry><mesh filename="package://toy_description/meshes/box.obj"/></geometry>
    </collision>
  </link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="link1"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="40" velocity="3"/></joint>
  <joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="20" velocity="3"/>
  </joint>
</robot>
"""


def _toy_package(root: Path) -> Path:
    """Synthesised ROS package toy_description: urdf/two_link.urdf and meshes/box.obj."""
    pkg = root / "ws" / "src" / "toy_description"
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "urdf").mkdir()
    (pkg / "meshes" / "box.obj").write_text(_box_obj())
    (pkg / "urdf" / "two_link.urdf").write_text(_URDF)
    return pkg / "urdf" / "two_link.urdf"


def test_urdf_with_package_meshes_gets_motors(tmp_path):
    """Synthesised URDF: package:// meshes found upward from the file, or in package_roots;
    a .dae visual dropped; a motor added per joint with the URDF's effort as ctrlrange."""
    urdf = _toy_package(tmp_path)
    robot = Robot.from_file(urdf, site="tip", site_body="link2", site_pos=(0, 0, 0.3))
    assert robot.joints == ("shoulder", "elbow")
    assert robot.motors == {"shoulder": "added", "elbow": "added"}
    m = robot.model
    assert m.nmesh == 1
    np.testing.assert_array_equal(m.actuator_ctrlrange, [[-40.0, 40.0], [-20.0, 20.0]])
    # The same package found through package_roots from a copy of the file elsewhere.
    elsewhere = tmp_path / "elsewhere.urdf"
    elsewhere.write_text(urdf.read_text())
    with pytest.raises(ValueError, match="package 'toy_description' not found"):
        Robot.from_file(elsewhere, site="tip", site_body="link2")
    roots = {"toy_description": urdf.parent.parent}
    with pytest.MonkeyPatch.context() as mp:  # ROS_PACKAGE_PATH: a folder holding the package
        mp.setenv("ROS_PACKAGE_PATH", str(urdf.parent.parent.parent))
        assert Robot.from_file(elsewhere, site="tip", site_body="link2").model.nmesh == 1
    assert Robot.from_file(elsewhere, site="tip", site_body="link2", package_roots=roots)
    assert resolve_package_path("package://toy_description/meshes/box.obj", urdf) == (
        urdf.parent.parent / "meshes" / "box.obj"
    ).resolve()
    _check(robot, render=not EGL_MISSING)


def _example_robot_data_ur5() -> Path | None:
    """example-robot-data's UR5 URDF (the package installs under cmeel.prefix/share)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    path = "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
    return Path(dist.locate_file(path))


ERD_UR5 = _example_robot_data_ur5()


@needs_gl
@pytest.mark.skipif(
    ERD_UR5 is None or not ERD_UR5.is_file(),
    reason="example-robot-data not installed (pip install example-robot-data: 131 MB, too "
    "large for the test extra)",
)
def test_example_robot_data_ur5_urdf():
    """The UR5 URDF of example-robot-data: package://example-robot-data/... meshes (STL
    collision, DAE visual), no actuators, effort limits."""
    robot = Robot.from_file(ERD_UR5, site="tool", site_body="wrist_3_link", site_pos=(0, 0.1, 0))
    assert len(robot.joints) == 6 and set(robot.motors.values()) == {"added"}
    assert robot.model.nmesh > 0
    _check(robot)


# ---------------------------------------------------------------------- menagerie


_MENAGERIE_FAILED: list[str] = []  # after one failed download, the others are not tried


@cache
def _menagerie_path(name: str, entry: str) -> Path | str:
    """The entry's file, or why it cannot be had."""
    try:
        import mujoco_menagerie as mm
    except ImportError:
        return "mujoco-menagerie not installed"
    if _MENAGERIE_FAILED:
        return _MENAGERIE_FAILED[0]
    try:
        return mm.get(name).xml(entry)
    except mm.DownloadError as exc:
        _MENAGERIE_FAILED.append(
            "mujoco-menagerie's wheel carries only its registry and downloads each robot from "
            f"GitHub at first use, which failed here ({type(exc).__name__})"
        )
        return _MENAGERIE_FAILED[0]


def _menagerie(name: str, entry: str) -> Path:
    path = _menagerie_path(name, entry)
    if isinstance(path, str):
        pytest.skip(path)
    return path


@needs_gl
@pytest.mark.parametrize(
    ("name", "entry", "site", "body"),
    [
        ("franka_emika_panda", "panda_nohand", "tool", "link7"),
        ("universal_robots_ur5e", "ur5e", "attachment_site", None),
    ],
)
def test_menagerie_arms(name, entry, site, body):
    """Menagerie's Panda (position servos: rewritten) and UR5e."""
    path = _menagerie(name, entry)
    robot = Robot.from_file(path, site=site, site_body=body, site_pos=(0, 0, 0.107))
    if name == "franka_emika_panda":
        assert "rewritten" in robot.motors.values()
    _check(robot)


# ---------------------------------------------------------------------- errors


def test_errors_name_the_file_joint_and_site(tmp_path):
    path = GYM_ASSETS / "reacher.xml"
    with pytest.raises(ValueError, match=r"no joint 'nope' \(joints: joint0, joint1"):
        Robot.from_file(path, ["joint0", "nope"], "tip", site_body="fingertip")
    with pytest.raises(ValueError, match=r"reacher.xml: no site 'ee' \(sites: none"):
        Robot.from_file(path, site="ee")
    with pytest.raises(ValueError, match=r"no body 'hand'.*bodies: world, body0"):
        Robot.from_file(path, site="ee", site_body="hand")
    with pytest.raises(ValueError, match="no file"):
        Robot.from_file(tmp_path / "missing.xml")
    with pytest.raises(ValueError, match="motors must be one of"):
        Robot.from_file(path, site="t", site_body="fingertip", motors="servo")


# ---------------------------------------------------------------------- CLI


def _model_file(tmp_path, n: int) -> Path:
    t = np.linspace(0.0, 0.8, 161)
    demo = 0.4 * minimum_jerk(t / t[-1])[:, None] * np.linspace(1.0, 0.5, n)
    return save_model(DiscreteDMP(n_basis=15).fit(t, demo), tmp_path / "model.json")


@pytest.mark.skipif(GYM is None, reason="gymnasium not installed")
def test_cli_run_writes_the_executed_trajectory(tmp_path, capsys):
    model = _model_file(tmp_path, 2)
    out = tmp_path / "run.csv"
    argv = ["run", str(model), "--robot", str(GYM_ASSETS / "reacher.xml"), "--joints",
            "joint0", "joint1", "--site", "tip", "--site-body", "fingertip", "--timestep",
            "0.001", "--hold", "0.2", "-o", str(out)]
    assert main(argv) == 0
    assert "tracking RMS" in capsys.readouterr().out
    traj = read_trajectory(out)
    assert traj.n_dof == 2
    assert traj.duration == pytest.approx(1.0, abs=0.01)
    np.testing.assert_allclose(traj.y[-1], [0.4, 0.2], atol=5e-3)  # the model's goal


@needs_gl
@pytest.mark.skipif(GYM is None, reason="gymnasium not installed")
def test_cli_run_video(tmp_path):
    model = _model_file(tmp_path, 2)
    out = tmp_path / "run.gif"
    argv = ["run", str(model), "--robot", str(GYM_ASSETS / "reacher.xml"), "--site", "tip",
            "--site-body", "fingertip", "--timestep", "0.001", "--width", "96", "--height",
            "72", "--fps", "10", "-o", str(out)]
    assert main(argv) == 0
    assert out.stat().st_size > 1000


@pytest.mark.skipif(GYM is None, reason="gymnasium not installed")
def test_cli_run_errors_are_one_line(tmp_path, capsys):
    model = _model_file(tmp_path, 2)
    robot = str(GYM_ASSETS / "reacher.xml")
    base = ["run", str(model), "--robot", robot, "-o", str(tmp_path / "r.csv")]
    assert main([*base, "--joints", "joint0", "jointX", "--site", "t", "--site-body",
                 "fingertip"]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "no joint 'jointX'" in err and "joint0, joint1" in err
    assert main([*base, "--site", "ee"]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "reacher.xml: no site 'ee'" in err
    assert main([*base, "--joints", "joint0", "--site", "t", "--site-body", "fingertip"]) == 1
    err = capsys.readouterr().err.strip()
    assert "has 2 DOF" in err and "drives 1 joints" in err
    assert main([*base[:-1], str(tmp_path / "r.txt"), "--site", "t"]) == 1
    assert "-o must end in" in capsys.readouterr().err
    assert main([*base, "--hold", "-1"]) == 1
    assert "--hold must be >= 0" in capsys.readouterr().err
    assert main([*base, "--period", "1", "--site", "t", "--site-body", "fingertip"]) == 1
    assert "--period does not apply to a DiscreteDMP" in capsys.readouterr().err


@pytest.mark.skipif(DMC is None or GYM is None, reason="dm_control and gymnasium needed")
def test_from_model_and_a_keyframe_beside_an_added_motor(tmp_path):
    """from_model wraps a model whose joints have motors, and records further sites; a motor
    added beside a keyframe's ctrl extends that ctrl (synthesised: Reacher with one motor
    deleted and a keyframe added)."""
    m = mujoco.MjModel.from_xml_path(str(DMC / "suite" / "manipulator.xml"))
    robot = Robot.from_model(m, ["arm_root", "arm_shoulder"], "grasp", sites=["pinch"])
    log = robot.loop().run(0.05)
    assert set(log.sites) == {"grasp", "pinch"}
    assert robot.motors == {"arm_root": "kept", "arm_shoulder": "kept"}
    with pytest.raises(ValueError, match="joint 'finger' has no actuator"):
        Robot.from_model(m, ["finger"], "grasp")
    spec = mujoco.MjSpec.from_file(str(GYM_ASSETS / "reacher.xml"))
    spec.delete(spec.actuators[1])
    key = spec.add_key(name="home")
    key.qpos = np.zeros(spec.compile().nq)
    key.ctrl = [0.0]
    robot = Robot.from_spec(spec, ["joint0", "joint1"], "tip", site_body="fingertip")
    assert robot.motors == {"joint0": "kept", "joint1": "added"}
    assert robot.model.key_ctrl.shape == (1, 2)

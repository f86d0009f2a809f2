"""The robot layer: primitives driving simulated robots in MuJoCo.

MuJoCo models built in code or read from any MJCF or URDF file (:class:`~dmpkit.robot.robot.Robot`),
computed-torque control at 420 Hz, inverse kinematics, an execution
loop that drives primitives on a simulated robot, and rendering. The loop is composed of the
simulation (:mod:`~dmpkit.robot.physics`), the runners bound to joints
(:mod:`~dmpkit.robot.binding`, :mod:`~dmpkit.robot.pose` for Cartesian primitives), sensor events
(:mod:`~dmpkit.robot.triggers`) and what a run records (:mod:`~dmpkit.robot.recording`).

This package imports ``mujoco`` and Pillow; nothing in the core imports it. ``MUJOCO_GL`` defaults
to ``egl`` (headless rendering) when this package is imported before ``mujoco``.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from dmpkit.robot.bouncing_models import BOUNCE_POSTURE, ball_bouncing_mjcf, ball_bouncing_model
from dmpkit.robot.builders import (
    ARM_HOME,
    STICK_LENGTH,
    STICK_RADIUS,
    ArmGeometry,
    JointSpec,
    arm_mjcf,
    arm_model,
    restitution_solref,
    unilateral_restitution,
)
from dmpkit.robot.control import (
    CONTROL_RATE,
    ComputedTorqueController,
    JointMap,
    actuated_joints,
    inverse_dynamics,
    inverse_dynamics_model,
    pd_gains,
    torque_limits,
    uses_discrete_inverse,
)
from dmpkit.robot.humanoid import (
    CLEARANCE,
    CYMBAL_POSTURE,
    CYMBAL_RADIUS,
    DRUM_POSTURE,
    DRUM_RADIUS,
    TENNIS_READY_POSTURE,
    PlayingSurface,
    humanoid_drummer_mjcf,
    humanoid_drummer_model,
    humanoid_parts,
    humanoid_tennis_mjcf,
    humanoid_tennis_model,
    playing_surfaces,
)
from dmpkit.robot.ik import (
    IKResult,
    InverseKinematics,
    UnreachableTargetError,
    solve_ik,
)
from dmpkit.robot.loop import (
    Binding,
    ContactEvent,
    ExecutionLog,
    ExecutionLoop,
    SensorEvent,
    TrajectoryRunner,
)
from dmpkit.robot.models import joint_table
from dmpkit.robot.pose import PoseJointRunner
from dmpkit.robot.render import (
    CAMERA_PRESETS,
    FrameRenderer,
    animate_log,
    framing_camera,
    log_frames,
    make_camera,
    mp4_available,
    render_frame,
    render_qpos,
    robot_bodies,
    save_gif,
    save_mp4,
    save_png,
    save_video,
)
from dmpkit.robot.robot import Robot, resolve_package_path

__all__ = [
    "ARM_HOME",
    "BOUNCE_POSTURE",
    "CAMERA_PRESETS",
    "CLEARANCE",
    "CONTROL_RATE",
    "CYMBAL_POSTURE",
    "CYMBAL_RADIUS",
    "DRUM_POSTURE",
    "DRUM_RADIUS",
    "STICK_LENGTH",
    "STICK_RADIUS",
    "TENNIS_READY_POSTURE",
    "ArmGeometry",
    "Binding",
    "ComputedTorqueController",
    "ContactEvent",
    "ExecutionLog",
    "ExecutionLoop",
    "FrameRenderer",
    "IKResult",
    "InverseKinematics",
    "JointMap",
    "JointSpec",
    "PlayingSurface",
    "PoseJointRunner",
    "Robot",
    "SensorEvent",
    "TrajectoryRunner",
    "UnreachableTargetError",
    "actuated_joints",
    "animate_log",
    "arm_mjcf",
    "arm_model",
    "ball_bouncing_mjcf",
    "ball_bouncing_model",
    "framing_camera",
    "humanoid_drummer_mjcf",
    "humanoid_drummer_model",
    "humanoid_parts",
    "humanoid_tennis_mjcf",
    "humanoid_tennis_model",
    "inverse_dynamics",
    "inverse_dynamics_model",
    "joint_table",
    "log_frames",
    "make_camera",
    "mp4_available",
    "pd_gains",
    "playing_surfaces",
    "render_frame",
    "render_qpos",
    "resolve_package_path",
    "restitution_solref",
    "robot_bodies",
    "save_gif",
    "save_mp4",
    "save_png",
    "save_video",
    "solve_ik",
    "torque_limits",
    "unilateral_restitution",
    "uses_discrete_inverse",
]

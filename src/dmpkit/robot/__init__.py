"""The robot layer: MuJoCo models built in code, computed-torque control at 420 Hz, inverse
kinematics, an execution loop that drives primitives on a simulated robot, and rendering.

This package imports ``mujoco`` and Pillow; nothing in the core imports it. ``MUJOCO_GL`` defaults
to ``egl`` (headless rendering) when this package is imported before ``mujoco``.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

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
    TrajectoryRunner,
)
from dmpkit.robot.models import (
    ArmGeometry,
    JointSpec,
    arm_mjcf,
    arm_model,
    ball_bouncing_mjcf,
    ball_bouncing_model,
    humanoid_drummer_mjcf,
    humanoid_drummer_model,
    joint_table,
    restitution_solref,
    unilateral_restitution,
)
from dmpkit.robot.render import (
    CAMERA_PRESETS,
    FrameRenderer,
    animate_log,
    make_camera,
    render_frame,
    render_qpos,
    save_gif,
    save_png,
)

__all__ = [
    "CAMERA_PRESETS",
    "CONTROL_RATE",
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
    "TrajectoryRunner",
    "UnreachableTargetError",
    "actuated_joints",
    "animate_log",
    "arm_mjcf",
    "arm_model",
    "ball_bouncing_mjcf",
    "ball_bouncing_model",
    "humanoid_drummer_mjcf",
    "humanoid_drummer_model",
    "inverse_dynamics",
    "inverse_dynamics_model",
    "joint_table",
    "make_camera",
    "pd_gains",
    "render_frame",
    "render_qpos",
    "restitution_solref",
    "save_gif",
    "save_png",
    "solve_ik",
    "torque_limits",
    "unilateral_restitution",
    "uses_discrete_inverse",
]

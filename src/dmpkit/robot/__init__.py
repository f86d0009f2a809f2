"""The robot layer: MuJoCo models built in code, computed-torque control at 420 Hz, inverse
kinematics, an execution loop that drives primitives on a simulated robot, and rendering.

This package imports ``mujoco``; nothing in the core imports it. ``MUJOCO_GL`` defaults to ``egl``
(headless rendering) when this package is imported before ``mujoco``.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from dmpkit.robot.models import (  # noqa: E402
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
)

__all__ = [
    "ArmGeometry",
    "JointSpec",
    "arm_mjcf",
    "arm_model",
    "ball_bouncing_mjcf",
    "ball_bouncing_model",
    "humanoid_drummer_mjcf",
    "humanoid_drummer_model",
    "joint_table",
    "restitution_solref",
]

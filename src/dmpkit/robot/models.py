"""Robot models built in code: MJCF text assembled from small functions, no mesh files.

The scenes, each returned as a compiled ``mujoco.MjModel`` (and available as MJCF text), all
importable from here:

* :func:`~dmpkit.robot.builders.arm_model` (:mod:`dmpkit.robot.builders`, with the building
  blocks): a 7-DOF anthropomorphic arm like the Sarcos Dexterous Arm (shoulder 3, elbow 1,
  wrist 3) with human-like segment lengths and masses and a ``fingertip`` site.
* :func:`~dmpkit.robot.humanoid.humanoid_drummer_model` and
  :func:`~dmpkit.robot.humanoid.humanoid_tennis_model` (:mod:`dmpkit.robot.humanoid`): a 30-DOF
  humanoid on a fixed pelvis (waist 3, neck 3, two 7-DOF arms, legs 5 + 5) holding drumsticks
  before a drum and a cymbal, or a racket before a thrown ball.
* :func:`~dmpkit.robot.bouncing_models.ball_bouncing_model` and
  :func:`~dmpkit.robot.bouncing_models.vertical_bouncing_model`
  (:mod:`dmpkit.robot.bouncing_models`): the arm with a racket in its hand and a free ball above
  it, and a vertical racket and ball; the ball's contacts have a coefficient of restitution set
  through ``solref`` (:func:`~dmpkit.robot.builders.restitution_solref`).

This module itself holds what every scene shares at run time: :func:`joint_table` and
:func:`joint_ids`.

Conventions shared by all scenes. Angles are radians, lengths metres, masses kilograms. Every hinge
is driven by one ``motor`` actuator of the same name with ``gear = 1``, so ``ctrl`` is the joint
torque in N m, limited by ``ctrlrange`` (the URDF ``effort`` limit) and ``forcerange``. Joints have
viscous ``damping``, reflected motor ``armature`` and Coulomb ``frictionloss`` (URDF ``friction``).
Only the parts meant to touch (stick, drum, cymbal, racket, ball, floor) collide. The default
integrator is ``implicitfast`` at a 1 ms step (physics at 1 kHz).
"""

from __future__ import annotations

import mujoco

from dmpkit.robot.bouncing_models import BOUNCE_POSTURE as BOUNCE_POSTURE
from dmpkit.robot.bouncing_models import VERTICAL_RACKET_HALF as VERTICAL_RACKET_HALF
from dmpkit.robot.bouncing_models import ball_bouncing_mjcf as ball_bouncing_mjcf
from dmpkit.robot.bouncing_models import ball_bouncing_model as ball_bouncing_model
from dmpkit.robot.bouncing_models import vertical_bouncing_mjcf as vertical_bouncing_mjcf
from dmpkit.robot.bouncing_models import vertical_bouncing_model as vertical_bouncing_model
from dmpkit.robot.builders import ARM_HOME as ARM_HOME
from dmpkit.robot.builders import ARM_JOINT_NAMES as ARM_JOINT_NAMES
from dmpkit.robot.builders import DEFAULT_TIMESTEP as DEFAULT_TIMESTEP
from dmpkit.robot.builders import GHOST as GHOST
from dmpkit.robot.builders import INTEGRATORS as INTEGRATORS
from dmpkit.robot.builders import STICK_LENGTH as STICK_LENGTH
from dmpkit.robot.builders import STICK_RADIUS as STICK_RADIUS
from dmpkit.robot.builders import TOUCH as TOUCH
from dmpkit.robot.builders import ArmGeometry as ArmGeometry
from dmpkit.robot.builders import JointSpec as JointSpec
from dmpkit.robot.builders import arm_body as arm_body
from dmpkit.robot.builders import arm_joints as arm_joints
from dmpkit.robot.builders import arm_mjcf as arm_mjcf
from dmpkit.robot.builders import arm_model as arm_model
from dmpkit.robot.builders import drumstick as drumstick
from dmpkit.robot.builders import fingertip as fingertip
from dmpkit.robot.builders import keyframe as keyframe
from dmpkit.robot.builders import racket as racket
from dmpkit.robot.builders import restitution_solref as restitution_solref
from dmpkit.robot.builders import scene as scene
from dmpkit.robot.builders import site_positions as site_positions
from dmpkit.robot.builders import unilateral_restitution as unilateral_restitution
from dmpkit.robot.humanoid import CLEARANCE as CLEARANCE
from dmpkit.robot.humanoid import CYMBAL_POSTURE as CYMBAL_POSTURE
from dmpkit.robot.humanoid import CYMBAL_RADIUS as CYMBAL_RADIUS
from dmpkit.robot.humanoid import DRUM_POSTURE as DRUM_POSTURE
from dmpkit.robot.humanoid import DRUM_RADIUS as DRUM_RADIUS
from dmpkit.robot.humanoid import PELVIS_HEIGHT as PELVIS_HEIGHT
from dmpkit.robot.humanoid import RACKET_GRIP_ANGLE as RACKET_GRIP_ANGLE
from dmpkit.robot.humanoid import RACKET_HEAD_HALF_THICKNESS as RACKET_HEAD_HALF_THICKNESS
from dmpkit.robot.humanoid import RACKET_HEAD_OFFSET as RACKET_HEAD_OFFSET
from dmpkit.robot.humanoid import RACKET_HEAD_RADIUS as RACKET_HEAD_RADIUS
from dmpkit.robot.humanoid import RACKET_MASSES as RACKET_MASSES
from dmpkit.robot.humanoid import SHOULDER_OFFSET as SHOULDER_OFFSET
from dmpkit.robot.humanoid import TENNIS_BALL_MASS as TENNIS_BALL_MASS
from dmpkit.robot.humanoid import TENNIS_BALL_RADIUS as TENNIS_BALL_RADIUS
from dmpkit.robot.humanoid import TENNIS_READY_POSTURE as TENNIS_READY_POSTURE
from dmpkit.robot.humanoid import PlayingSurface as PlayingSurface
from dmpkit.robot.humanoid import humanoid_drummer_mjcf as humanoid_drummer_mjcf
from dmpkit.robot.humanoid import humanoid_drummer_model as humanoid_drummer_model
from dmpkit.robot.humanoid import humanoid_joints as humanoid_joints
from dmpkit.robot.humanoid import humanoid_parts as humanoid_parts
from dmpkit.robot.humanoid import humanoid_tennis_mjcf as humanoid_tennis_mjcf
from dmpkit.robot.humanoid import humanoid_tennis_model as humanoid_tennis_model
from dmpkit.robot.humanoid import playing_surfaces as playing_surfaces


def joint_table(model: mujoco.MjModel) -> str:
    """Return a markdown table of the model's hinges.

    Axis, range, torque limit, damping, armature, friction loss (the tables of ``docs/robot.md`` are
    produced by this function).
    """
    rows = [
        "| # | joint | axis | range (rad) | torque limit (N m) | damping | armature "
        "| frictionloss |",
        "|---|---|---|---|---|---|---|---|",
    ]
    k = 0
    for j in range(model.njnt):
        if int(model.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_HINGE):
            continue
        name = model.joint(j).name
        dof = model.jnt_dofadr[j]
        act = [a for a in range(model.nu) if model.actuator_trnid[a, 0] == j]
        torque = f"{model.actuator_ctrlrange[act[0], 1]:g}" if act else "-"
        lo, hi = model.jnt_range[j]
        axis = " ".join(f"{a:+g}" for a in model.jnt_axis[j])
        rows.append(
            f"| {k} | `{name}` | {axis} | [{lo:g}, {hi:g}] | {torque} | "
            f"{model.dof_damping[dof]:g} | {model.dof_armature[dof]:g} | "
            f"{model.dof_frictionloss[dof]:g} |"
        )
        k += 1
    return "\n".join(rows)


def joint_ids(model: mujoco.MjModel, names) -> list[int]:
    """Joint ids of ``names`` (a sequence of joint names), with errors naming the argument."""
    if isinstance(names, str):
        raise TypeError("joints must be a sequence of joint names, got a string")
    ids = []
    for name in names:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise ValueError(f"joints: the model has no joint {name!r}")
        ids.append(j)
    return ids


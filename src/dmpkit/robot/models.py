"""Robot models built in code: MJCF text assembled from small functions, no mesh files.

The scenes, each returned as a compiled ``mujoco.MjModel`` (and available as MJCF text), each
imported from the module that defines it:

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


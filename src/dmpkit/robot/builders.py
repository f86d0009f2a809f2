"""MJCF building blocks and the 7-DOF arm: joints, segments, tools, scene and keyframes.

The scenes of :mod:`dmpkit.robot.models` are assembled from these functions as MJCF text, with
no mesh files. Conventions: angles in radians, lengths in metres, masses in kilograms; every
hinge is driven by one ``motor`` actuator of the same name with ``gear = 1`` (``ctrl`` is the
joint torque); only the parts meant to touch collide (collision bits :data:`TOUCH`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dmpkit._validation import positive_float

#: Default physics step (s): 1 kHz.
DEFAULT_TIMESTEP = 0.001
INTEGRATORS = ("implicitfast", "implicit", "Euler", "RK4")

# Collision bits: parts that may touch have contype 2 and/or conaffinity 2; the rest have 0.
TOUCH = 'contype="2" conaffinity="2"'
GHOST = 'contype="0" conaffinity="0"'

#: Drumstick length from its end in the fist to the tip (m); its radius (m).
STICK_LENGTH = 0.40
STICK_RADIUS = 0.009



@dataclass(frozen=True)
class JointSpec:
    """One hinge of a model: name, axis in the parent frame, range, torque limit and losses."""

    name: str
    axis: tuple[float, float, float]
    range: tuple[float, float]
    torque: float
    damping: float
    armature: float
    frictionloss: float

    def mjcf(self) -> str:
        """Return the MJCF ``<joint>`` element of this hinge."""
        axis = " ".join(f"{a:g}" for a in self.axis)
        return (
            f'<joint name="{self.name}" type="hinge" axis="{axis}" limited="true" '
            f'range="{self.range[0]:g} {self.range[1]:g}" damping="{self.damping:g}" '
            f'armature="{self.armature:g}" frictionloss="{self.frictionloss:g}"/>'
        )

    def actuator(self) -> str:
        """Return the MJCF ``<motor>`` element that drives this hinge."""
        t = self.torque
        return (
            f'<motor name="{self.name}" joint="{self.name}" gear="1" ctrllimited="true" '
            f'ctrlrange="{-t:g} {t:g}" forcelimited="true" forcerange="{-t:g} {t:g}"/>'
        )


@dataclass(frozen=True)
class ArmGeometry:
    """Segment lengths (m) and masses (kg) of an anthropomorphic arm.

    The defaults are those of an adult of about 75 kg (upper arm 0.30 m / 2.1 kg, forearm
    0.27 m / 1.2 kg, hand 0.10 m / 0.45 kg to the fingertip), close to the Sarcos Dexterous Arm.
    """

    upper_arm: float = 0.30
    forearm: float = 0.27
    hand: float = 0.10
    upper_arm_mass: float = 2.1
    forearm_mass: float = 1.2
    hand_mass: float = 0.45


def arm_joints(prefix: str = "", side: str = "right") -> list[JointSpec]:
    """Return the seven hinges of an arm, proximal to distal.

    The arm hangs along ``-z`` at zero angles. Positive shoulder/elbow/wrist flexion moves the
    segment forward (``+x``), positive abduction moves it away from the body, so the same angles
    give mirror-image postures on both sides.
    """
    if side not in ("right", "left"):
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    s = 1.0 if side == "right" else -1.0
    p = prefix
    return [
        JointSpec(f"{p}shoulder_flex", (0, -1, 0), (-1.0, 3.0), 60.0, 0.5, 0.02, 0.1),
        JointSpec(f"{p}shoulder_abd", (-s, 0, 0), (-0.5, 2.8), 60.0, 0.5, 0.02, 0.1),
        JointSpec(f"{p}humeral_rot", (0, 0, s), (-1.5, 1.5), 30.0, 0.3, 0.01, 0.05),
        JointSpec(f"{p}elbow", (0, -1, 0), (0.0, 2.6), 40.0, 0.3, 0.01, 0.05),
        JointSpec(f"{p}wrist_pro", (0, 0, s), (-1.5, 1.5), 10.0, 0.1, 0.005, 0.02),
        JointSpec(f"{p}wrist_flex", (0, -1, 0), (-1.2, 1.2), 10.0, 0.1, 0.005, 0.02),
        JointSpec(f"{p}wrist_dev", (-s, 0, 0), (-0.4, 0.6), 10.0, 0.1, 0.005, 0.02),
    ]


ARM_JOINT_NAMES = tuple(joint.name for joint in arm_joints())
"""The arm's seven hinges in model order (shoulder 3, elbow, wrist 3), unprefixed."""


def arm_body(
    prefix: str, side: str, pos: tuple[float, float, float], geo: ArmGeometry, tool: str
) -> tuple[str, list[JointSpec]]:
    """MJCF of an arm subtree and its joints; ``tool`` is the MJCF placed in the hand body."""
    j = arm_joints(prefix, side)
    ua, fa = geo.upper_arm, geo.forearm
    x, y, z = pos
    body = f"""
    <body name="{prefix}upper_arm" pos="{x:g} {y:g} {z:g}">
      {j[0].mjcf()}{j[1].mjcf()}{j[2].mjcf()}
      <geom name="{prefix}upper_arm" type="capsule" fromto="0 0 0 0 0 {-ua:g}" size="0.045"
            mass="{geo.upper_arm_mass:g}" {GHOST} rgba="0.75 0.6 0.5 1"/>
      <body name="{prefix}forearm" pos="0 0 {-ua:g}">
        {j[3].mjcf()}
        <geom name="{prefix}forearm" type="capsule" fromto="0 0 0 0 0 {-fa:g}" size="0.035"
              mass="{geo.forearm_mass:g}" {GHOST} rgba="0.75 0.6 0.5 1"/>
        <body name="{prefix}hand" pos="0 0 {-fa:g}">
          {j[4].mjcf()}{j[5].mjcf()}{j[6].mjcf()}
          <geom name="{prefix}hand" type="box" pos="0 0 {-geo.hand / 2:g}"
                size="0.012 0.035 {geo.hand / 2:g}" mass="{geo.hand_mass:g}" {GHOST}
                rgba="0.8 0.65 0.55 1"/>
          {tool}
        </body>
      </body>
    </body>"""
    return body, j


def fingertip(prefix: str, geo: ArmGeometry) -> str:
    """Return the MJCF of the ``fingertip`` site at the end of the hand."""
    return f'<site name="{prefix}fingertip" pos="0 0 {-geo.hand:g}" size="0.01" rgba="1 0 0 1"/>'


def drumstick(prefix: str, length: float = STICK_LENGTH) -> str:
    """Return a stick held in the fist, continuing the hand's long axis, with a tip site."""
    return f"""<geom name="{prefix}stick" type="capsule" fromto="0 0 -0.06 0 0 {-0.06 - length:g}"
          size="{STICK_RADIUS:g}" mass="0.05" {TOUCH} rgba="0.85 0.75 0.5 1"/>
          <site name="{prefix}stick_tip" pos="0 0 {-0.06 - length:g}" size="0.012"
          rgba="1 0 0 1"/>"""


def racket(prefix: str) -> str:
    """Return a table-tennis-like racket: handle along the hand axis, face normal along x."""
    return f"""<geom name="{prefix}racket_handle" type="capsule" fromto="0 0 -0.04 0 0 -0.14"
          size="0.012" mass="0.05" {GHOST} rgba="0.5 0.3 0.2 1"/>
          <geom name="{prefix}racket" type="cylinder" pos="0 0 -0.24" zaxis="1 0 0"
          size="0.10 0.006" mass="0.1" {GHOST} rgba="0.8 0.1 0.1 1"/>
          <site name="{prefix}racket_center" pos="0.006 0 -0.24" size="0.01" rgba="1 1 0 1"/>"""


def scene(
    name: str,
    timestep: float,
    integrator: str,
    body: str,
    joints,
    extra: str = "",
    contact: str = "",
    keyframes: str = "",
) -> str:
    """Return a whole MJCF scene: options, defaults, a floor, ``bodies`` and their motors."""
    timestep = positive_float(timestep, "timestep")
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    actuators = "\n    ".join(j.actuator() for j in joints)
    return f"""<mujoco model="{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep:.17g}" integrator="{integrator}" gravity="0 0 -9.81"/>
  <visual><global offwidth="1280" offheight="960"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.35 0.4 0.45" rgb2="0.3 0.35 0.4"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light pos="0.5 -1 3" dir="-0.2 0.3 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" size="3 3 0.1" material="grid" contype="0"
          conaffinity="2"/>
    {body}
    {extra}
  </worldbody>
  <contact>{contact}</contact>
  <actuator>
    {actuators}
  </actuator>
  {keyframes}
</mujoco>
"""


def keyframe(name: str, joints, values: dict[str, float], tail: tuple[float, ...] = ()) -> str:
    """Return the MJCF keyframe ``name``: the named joint values (others 0), then ``tail``."""
    q = [values.get(j.name, 0.0) for j in joints] + list(tail)
    return f'<key name="{name}" qpos="{" ".join(f"{v:.6g}" for v in q)}"/>'


ARM_HOME = {"shoulder_flex": 0.4, "shoulder_abd": 0.2, "elbow": 1.2, "wrist_flex": 0.2}


def arm_mjcf(
    *,
    timestep: float = DEFAULT_TIMESTEP,
    integrator: str = "implicitfast",
    geometry: ArmGeometry | None = None,
) -> str:
    """MJCF text of the 7-DOF arm; the shoulder is on a pedestal at (0, 0, 1.2)."""
    geo = ArmGeometry() if geometry is None else geometry
    arm, joints = arm_body("", "right", (0.0, 0.0, 0.0), geo, fingertip("", geo))
    body = f"""<body name="base" pos="0 0 1.2">
      <geom name="pedestal" type="cylinder" pos="0 0.12 -0.6" size="0.06 0.6" {GHOST}
            rgba="0.3 0.3 0.3 1"/>
      {arm}
    </body>"""
    keys = f"<keyframe>{keyframe('home', joints, ARM_HOME)}</keyframe>"
    return scene("sarcos_like_arm", timestep, integrator, body, joints, keyframes=keys)


def arm_model(**kwargs) -> mujoco.MjModel:
    """Return the compiled 7-DOF arm (keyword arguments of :func:`arm_mjcf`)."""
    return mujoco.MjModel.from_xml_string(arm_mjcf(**kwargs))


def site_positions(xml: str, posture: dict[str, float]) -> dict[str, np.ndarray]:
    """Return the world positions of every site of ``xml`` at a posture (kinematics only)."""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for name, value in posture.items():
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    return {model.site(i).name: data.site_xpos[i].copy() for i in range(model.nsite)}


def restitution_solref(
    restitution: float, frequency: float = 400.0, dmax: float = 0.99
) -> tuple[float, float]:
    """``solref = (timeconst, dampratio)`` giving a contact the coefficient of restitution ``e``.

    MuJoCo's soft contact, with impedance ``d = dmax`` (``solimp = (dmax, dmax, ...)``), makes the
    penetration ``r`` obey ``r'' = -b r' - k r`` with ``b = 2 / (dmax tc)`` and
    ``k = 1 / (dmax tc^2 zeta^2)`` (MuJoCo documentation, "Solver parameters"): a linear
    spring-damper of natural frequency ``w = 1 / (tc zeta sqrt(dmax))`` and damping ratio
    ``zeta_eff = zeta sqrt(dmax)``. The contact is unilateral: it ends when the spring-damper
    force ``k r + b r'`` falls to zero, not when ``r`` does, so the exit-to-entry speed ratio is
    the function ``e(zeta_eff)`` of :func:`unilateral_restitution`, inverted here by bisection.
    ``tc`` then follows from the chosen ``w``.

    Parameters
    ----------
    restitution : float
        Coefficient of restitution ``e`` in (0, 1).
    frequency : float
        Natural frequency ``w`` of the contact (rad/s). The contact lasts about ``pi / w`` and the
        penetration is about ``v / w``; the physics step ``h`` must resolve it (``w h <= 0.2``
        keeps ``e`` within a few per cent).
    dmax : float
        Impedance used in the matching ``solimp``.

    Returns
    -------
    (timeconst, dampratio) : tuple of float
    """
    e = positive_float(restitution, "restitution")
    if not 0.0 < e < 1.0:
        raise ValueError(f"restitution must be in (0, 1), got {e}")
    w = positive_float(frequency, "frequency")
    dmax = positive_float(dmax, "dmax")
    if dmax >= 1.0:
        raise ValueError(f"dmax must be in (0, 1), got {dmax}")
    lo, hi = 1e-9, 0.999
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if unilateral_restitution(mid) > e:
            lo = mid
        else:
            hi = mid
    zeta_eff = 0.5 * (lo + hi)
    return 1.0 / (w * zeta_eff), zeta_eff / np.sqrt(dmax)


def unilateral_restitution(zeta: float) -> float:
    """Exit/entry speed ratio of ``r'' + 2 zeta w r' + w^2 r = 0`` released at zero force.

    With ``r(0) = 0``, ``r'(0) = 1`` and ``w = 1`` (the ratio does not depend on ``w`` or on the
    entry speed), the contact force ``-(2 zeta r' + r)`` first returns to zero at the time ``t*``
    where ``2 zeta r'(t*) + r(t*) = 0``; the ratio is ``-r'(t*)``. Closed form for ``zeta < 1``
    with ``wd = sqrt(1 - zeta^2)``: ``r = exp(-zeta t) sin(wd t) / wd``.
    """
    z = float(zeta)
    wd = np.sqrt(1.0 - z * z)
    # 2z r' + r = exp(-z t)/wd [2 z (wd cos - z sin) + sin] = 0
    #   =>  tan(wd t) = -2 z wd / (1 - 2 z^2)
    t = np.arctan2(-2.0 * z * wd, 1.0 - 2.0 * z * z) % np.pi
    t = t if t > 0 else np.pi
    t /= wd
    rd = np.exp(-z * t) * (np.cos(wd * t) - z * np.sin(wd * t) / wd)
    return float(-rd)

"""Robot models built in code: MJCF text assembled from small functions, no mesh files.

Three scenes, each returned as a compiled ``mujoco.MjModel`` (and available as MJCF text):

* :func:`arm_model`: a 7-DOF anthropomorphic arm like the Sarcos Dexterous Arm (shoulder 3,
  elbow 1, wrist 3) with human-like segment lengths and masses and a ``fingertip`` site.
* :func:`humanoid_drummer_model`: a 30-DOF humanoid on a fixed pelvis (waist 3, neck 3, two
  7-DOF arms, legs 5 + 5) holding drumsticks (sites ``right_stick_tip``, ``left_stick_tip``), with a
  drum and a cymbal in front of it.
* :func:`ball_bouncing_model`: the arm with a racket in its hand and a free ball above it; the
  ball-racket and ball-floor contacts have a coefficient of restitution set through ``solref``
  (:func:`restitution_solref`).

Conventions shared by all scenes. Angles are radians, lengths metres, masses kilograms. Every hinge
is driven by one ``motor`` actuator of the same name with ``gear = 1``, so ``ctrl`` is the joint
torque in N m, limited by ``ctrlrange`` (the URDF ``effort`` limit) and ``forcerange``. Joints have
viscous ``damping``, reflected motor ``armature`` and Coulomb ``frictionloss`` (URDF ``friction``).
Only the parts meant to touch (stick, drum, cymbal, racket, ball, floor) collide. The default
integrator is ``implicitfast`` at a 1 ms step (physics at 1 kHz).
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
_TOUCH = 'contype="2" conaffinity="2"'
_GHOST = 'contype="0" conaffinity="0"'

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


def _arm_body(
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
            mass="{geo.upper_arm_mass:g}" {_GHOST} rgba="0.75 0.6 0.5 1"/>
      <body name="{prefix}forearm" pos="0 0 {-ua:g}">
        {j[3].mjcf()}
        <geom name="{prefix}forearm" type="capsule" fromto="0 0 0 0 0 {-fa:g}" size="0.035"
              mass="{geo.forearm_mass:g}" {_GHOST} rgba="0.75 0.6 0.5 1"/>
        <body name="{prefix}hand" pos="0 0 {-fa:g}">
          {j[4].mjcf()}{j[5].mjcf()}{j[6].mjcf()}
          <geom name="{prefix}hand" type="box" pos="0 0 {-geo.hand / 2:g}"
                size="0.012 0.035 {geo.hand / 2:g}" mass="{geo.hand_mass:g}" {_GHOST}
                rgba="0.8 0.65 0.55 1"/>
          {tool}
        </body>
      </body>
    </body>"""
    return body, j


def _fingertip(prefix: str, geo: ArmGeometry) -> str:
    return f'<site name="{prefix}fingertip" pos="0 0 {-geo.hand:g}" size="0.01" rgba="1 0 0 1"/>'


def _drumstick(prefix: str, length: float = STICK_LENGTH) -> str:
    """Return a stick held in the fist, continuing the hand's long axis, with a tip site."""
    return f"""<geom name="{prefix}stick" type="capsule" fromto="0 0 -0.06 0 0 {-0.06 - length:g}"
          size="{STICK_RADIUS:g}" mass="0.05" {_TOUCH} rgba="0.85 0.75 0.5 1"/>
          <site name="{prefix}stick_tip" pos="0 0 {-0.06 - length:g}" size="0.012"
          rgba="1 0 0 1"/>"""


def _racket(prefix: str) -> str:
    """Return a table-tennis-like racket: handle along the hand axis, face normal along x."""
    return f"""<geom name="{prefix}racket_handle" type="capsule" fromto="0 0 -0.04 0 0 -0.14"
          size="0.012" mass="0.05" {_GHOST} rgba="0.5 0.3 0.2 1"/>
          <geom name="{prefix}racket" type="cylinder" pos="0 0 -0.24" zaxis="1 0 0"
          size="0.10 0.006" mass="0.1" {_GHOST} rgba="0.8 0.1 0.1 1"/>
          <site name="{prefix}racket_center" pos="0.006 0 -0.24" size="0.01" rgba="1 1 0 1"/>"""


def _scene(
    name: str,
    timestep: float,
    integrator: str,
    body: str,
    joints,
    extra: str = "",
    contact: str = "",
    keyframes: str = "",
) -> str:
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


def _key(name: str, joints, values: dict[str, float], tail: tuple[float, ...] = ()) -> str:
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
    arm, joints = _arm_body("", "right", (0.0, 0.0, 0.0), geo, _fingertip("", geo))
    body = f"""<body name="base" pos="0 0 1.2">
      <geom name="pedestal" type="cylinder" pos="0 0.12 -0.6" size="0.06 0.6" {_GHOST}
            rgba="0.3 0.3 0.3 1"/>
      {arm}
    </body>"""
    keys = f"<keyframe>{_key('home', joints, ARM_HOME)}</keyframe>"
    return _scene("sarcos_like_arm", timestep, integrator, body, joints, keyframes=keys)


def arm_model(**kwargs) -> mujoco.MjModel:
    """Return the compiled 7-DOF arm (keyword arguments of :func:`arm_mjcf`)."""
    return mujoco.MjModel.from_xml_string(arm_mjcf(**kwargs))


def humanoid_joints() -> list[JointSpec]:
    """Return the 30 hinges of the humanoid in model order (waist, neck, arms, legs)."""
    out = [
        JointSpec("waist_flex", (0, -1, 0), (-0.5, 0.8), 150.0, 5.0, 0.1, 0.5),
        JointSpec("waist_lat", (1, 0, 0), (-0.5, 0.5), 150.0, 5.0, 0.1, 0.5),
        JointSpec("waist_rot", (0, 0, 1), (-0.8, 0.8), 100.0, 5.0, 0.1, 0.5),
        JointSpec("neck_pan", (0, 0, 1), (-1.2, 1.2), 20.0, 0.5, 0.01, 0.05),
        JointSpec("neck_tilt", (0, -1, 0), (-0.6, 0.8), 20.0, 0.5, 0.01, 0.05),
        JointSpec("neck_roll", (1, 0, 0), (-0.5, 0.5), 20.0, 0.5, 0.01, 0.05),
    ]
    out += arm_joints("right_", "right") + arm_joints("left_", "left")
    for side, s in (("right", 1.0), ("left", -1.0)):
        out += [
            JointSpec(f"{side}_hip_flex", (0, -1, 0), (-0.5, 2.0), 150.0, 3.0, 0.05, 0.3),
            JointSpec(f"{side}_hip_abd", (-s, 0, 0), (-0.4, 0.8), 150.0, 3.0, 0.05, 0.3),
            JointSpec(f"{side}_hip_rot", (0, 0, s), (-0.8, 0.8), 80.0, 2.0, 0.05, 0.3),
            JointSpec(f"{side}_knee", (0, 1, 0), (0.0, 2.4), 100.0, 2.0, 0.05, 0.3),
            JointSpec(f"{side}_ankle", (0, -1, 0), (-0.8, 0.6), 50.0, 1.0, 0.02, 0.1),
        ]
    return out


#: Pelvis height (m) and shoulder position in the torso frame (m, right shoulder at -y).
PELVIS_HEIGHT = 1.0
SHOULDER_OFFSET = (0.0, 0.2, 0.45)

#: Drumming posture: both sticks 4 cm above the drum head, elbows and wrists doing the work.
DRUM_POSTURE = {
    "right_shoulder_flex": 0.3,
    "right_shoulder_abd": 0.1,
    "right_humeral_rot": 0.2,
    "right_elbow": 1.0,
    "right_wrist_flex": -0.2,
    "left_shoulder_flex": 0.3,
    "left_shoulder_abd": 0.1,
    "left_humeral_rot": 0.2,
    "left_elbow": 1.0,
    "left_wrist_flex": -0.2,
    "right_hip_flex": 0.1,
    "left_hip_flex": 0.1,
    "right_knee": 0.2,
    "left_knee": 0.2,
    "right_ankle": 0.1,
    "left_ankle": 0.1,
}
#: Left-arm posture with the left stick 4 cm above the cymbal (the rest as DRUM_POSTURE). The
#: cymbal is placed by it: its face level with the drum head (within 1 mm), 6 cm beyond the
#: drum's rim on the left, so a stick moving between the two passes over both rims, never under.
CYMBAL_POSTURE = {
    **DRUM_POSTURE,
    "left_shoulder_flex": 0.224,
    "left_shoulder_abd": 0.445,
    "left_humeral_rot": -0.047,
    "left_elbow": 0.936,
}
#: Stick clearance above drum and cymbal in their postures (m); radii of drum and cymbal (m).
CLEARANCE = 0.04
DRUM_RADIUS = 0.30
CYMBAL_RADIUS = 0.20


def humanoid_parts() -> dict[str, tuple[str, ...]]:
    """Return the humanoid's joint names by part.

    ``waist``, ``neck``, ``right_arm``, ``left_arm``, ``right_leg``, ``left_leg`` (model order
    within each part).
    """
    names = [j.name for j in humanoid_joints()]
    parts = {
        "waist": names[0:3],
        "neck": names[3:6],
        "right_arm": names[6:13],
        "left_arm": names[13:20],
        "right_leg": names[20:25],
        "left_leg": names[25:30],
    }
    return {k: tuple(v) for k, v in parts.items()}


@dataclass(frozen=True)
class PlayingSurface:
    """The circular playing face of an instrument of the drummer scene (world frame).

    Attributes
    ----------
    geom : str
        The instrument's geom (a cylinder).
    centre : array (3,)
        Centre of its upper face.
    radius : float
        Radius of the face (m); beyond it is the rim.
    """

    geom: str
    centre: np.ndarray
    radius: float

    def radial_distance(self, point) -> float:
        """Horizontal distance of ``point`` from the face's centre (m)."""
        p = np.asarray(point, float)
        return float(np.hypot(p[0] - self.centre[0], p[1] - self.centre[1]))

    def height(self, point) -> float:
        """Height of ``point`` above the face (m; negative below it)."""
        return float(np.asarray(point, float)[2] - self.centre[2])


def playing_surfaces(model: mujoco.MjModel) -> dict[str, PlayingSurface]:
    """Return the drum head and the cymbal of a compiled :func:`humanoid_drummer_model`.

    By name (``"drum"``, ``"cymbal"``), read from the model (body positions and cylinder sizes).
    """
    out = {}
    for name in ("drum", "cymbal"):
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if g < 0:
            raise ValueError(f"model: no geom {name!r}; use humanoid_drummer_model()")
        body = model.geom_bodyid[g]
        centre = model.body_pos[body] + model.geom_pos[g]
        centre = centre + np.array([0.0, 0.0, model.geom_size[g, 1]])
        out[name] = PlayingSurface(name, centre, float(model.geom_size[g, 0]))
    return out


def _tips(xml: str, posture: dict[str, float]) -> dict[str, np.ndarray]:
    """Site positions of a model at a posture (kinematics only)."""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for name, value in posture.items():
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    return {model.site(i).name: data.site_xpos[i].copy() for i in range(model.nsite)}


def humanoid_drummer_mjcf(
    *, timestep: float = DEFAULT_TIMESTEP, integrator: str = "implicitfast"
) -> str:
    """MJCF text of the drumming humanoid with its drum and cymbal."""
    geo = ArmGeometry(upper_arm=0.29, forearm=0.26, hand=0.08)
    sx, sy, sz = SHOULDER_OFFSET
    right, _ = _arm_body("right_", "right", (sx, -sy, sz), geo, _drumstick("right_"))
    left, _ = _arm_body("left_", "left", (sx, sy, sz), geo, _drumstick("left_"))
    joints = humanoid_joints()
    jm = {j.name: j.mjcf() for j in joints}

    def leg(side: str, y: float) -> str:
        p = f"{side}_"
        return f"""
      <body name="{p}thigh" pos="0 {y:g} -0.05">
        {jm[p + "hip_flex"]}{jm[p + "hip_abd"]}{jm[p + "hip_rot"]}
        <geom name="{p}thigh" type="capsule" fromto="0 0 0 0 0 -0.42" size="0.065" mass="8"
              {_GHOST} rgba="0.35 0.4 0.6 1"/>
        <body name="{p}shank" pos="0 0 -0.42">
          {jm[p + "knee"]}
          <geom name="{p}shank" type="capsule" fromto="0 0 0 0 0 -0.42" size="0.05"
                mass="3.5" {_GHOST} rgba="0.35 0.4 0.6 1"/>
          <body name="{p}foot" pos="0 0 -0.42">
            {jm[p + "ankle"]}
            <geom name="{p}foot" type="box" pos="0.05 0 -0.04" size="0.11 0.045 0.03" mass="1"
                  {_GHOST} rgba="0.2 0.2 0.2 1"/>
          </body>
        </body>
      </body>"""

    body = f"""<body name="pelvis" pos="0 0 {PELVIS_HEIGHT:g}">
      <geom name="pelvis" type="capsule" fromto="0 -0.1 0 0 0.1 0" size="0.09" mass="10"
            {_GHOST} rgba="0.35 0.4 0.6 1"/>
      <body name="torso" pos="0 0 0.05">
        {jm["waist_flex"]}{jm["waist_lat"]}{jm["waist_rot"]}
        <geom name="torso" type="capsule" fromto="0 0 0.05 0 0 0.4" size="0.13" mass="25"
              {_GHOST} rgba="0.35 0.5 0.45 1"/>
        <geom name="shoulders" type="capsule" fromto="0 -0.17 0.43 0 0.17 0.43" size="0.06"
              mass="3" {_GHOST} rgba="0.35 0.5 0.45 1"/>
        <body name="head" pos="0 0 0.52">
          {jm["neck_pan"]}{jm["neck_tilt"]}{jm["neck_roll"]}
          <geom name="head" type="sphere" pos="0 0 0.1" size="0.1" mass="5" {_GHOST}
                rgba="0.8 0.65 0.55 1"/>
        </body>
        {right}
        {left}
      </body>
      {leg("right", -0.1)}
      {leg("left", 0.1)}
    </body>"""
    probe = _scene("probe", timestep, integrator, body, joints)
    drum_tips = _tips(probe, DRUM_POSTURE)
    dx, dy, dz = 0.5 * (drum_tips["right_stick_tip"] + drum_tips["left_stick_tip"])
    dz -= CLEARANCE
    cx, cy, cz = _tips(probe, CYMBAL_POSTURE)["left_stick_tip"]
    cz -= CLEARANCE
    extra = f"""<body name="drum" pos="{dx:g} {dy:g} {dz - 0.12:g}">
      <geom name="drum" type="cylinder" size="{DRUM_RADIUS:g} 0.12" {_TOUCH}
            rgba="0.6 0.15 0.15 1"/>
      <geom name="drum_stand" type="cylinder" pos="0 0 -0.45" size="0.03 0.33" {_GHOST}
            rgba="0.3 0.3 0.3 1"/>
    </body>
    <body name="cymbal" pos="{cx:g} {cy:g} {cz:g}">
      <geom name="cymbal" type="cylinder" pos="0 0 -0.004" size="{CYMBAL_RADIUS:g} 0.004" {_TOUCH}
            rgba="0.85 0.7 0.2 1"/>
      <geom name="cymbal_stand" type="cylinder" pos="0 0 {-cz / 2:g}" size="0.015 {cz / 2:g}"
            {_GHOST} rgba="0.3 0.3 0.3 1"/>
    </body>"""
    keys = f"<keyframe>{_key('drum', joints, DRUM_POSTURE)}</keyframe>"
    return _scene("humanoid_drummer", timestep, integrator, body, joints, extra, keyframes=keys)


def humanoid_drummer_model(**kwargs) -> mujoco.MjModel:
    """Return the compiled 30-DOF drumming humanoid (arguments of :func:`humanoid_drummer_mjcf`)."""
    return mujoco.MjModel.from_xml_string(humanoid_drummer_mjcf(**kwargs))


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


#: Racket-holding posture of the ball-bouncing arm (forearm forward, racket face up).
BOUNCE_POSTURE = {"shoulder_flex": 0.3, "elbow": 1.27, "wrist_flex": 0.0}


def ball_bouncing_mjcf(
    *,
    restitution: float = 0.5,
    contact_frequency: float = 400.0,
    timestep: float = 0.0005,
    integrator: str = "implicitfast",
    ball_radius: float = 0.02,
    ball_mass: float = 0.0027,
    ball_height: float = 0.4,
) -> str:
    """MJCF text of the arm with a racket and a free ball ``ball_height`` above the racket.

    The ball touches only the racket face and the floor, through explicit contact pairs whose
    ``solref`` comes from :func:`restitution_solref` (frictionless, ``condim = 1``: only the
    tilt of the racket's face steers the ball sideways). The physics step defaults to 0.5 ms
    (2 kHz) so that the contact (natural frequency ``contact_frequency``, about 8 ms long) is
    resolved.
    """
    geo = ArmGeometry()
    arm, joints = _arm_body("", "right", (0.0, 0.0, 0.0), geo, _racket(""))
    tc, zeta = restitution_solref(restitution, contact_frequency)
    # Racket centre at the bouncing posture, for placing the ball (computed, not guessed).
    probe = _scene(
        "probe", timestep, integrator, f'<body name="base" pos="0 0 1.2">{arm}</body>', joints
    )
    cx, cy, cz = _tips(probe, BOUNCE_POSTURE)["racket_center"]
    r = positive_float(ball_radius, "ball_radius")
    body = f"""<body name="base" pos="0 0 1.2">
      <geom name="pedestal" type="cylinder" pos="0 0.12 -0.6" size="0.06 0.6" {_GHOST}
            rgba="0.3 0.3 0.3 1"/>
      {arm}
    </body>"""
    extra = f"""<body name="ball" pos="{cx:.6f} {cy:.6f} {cz + r + ball_height:.6f}">
      <freejoint name="ball"/>
      <geom name="ball" type="sphere" size="{r:g}"
            mass="{positive_float(ball_mass, "ball_mass"):g}" {_GHOST} rgba="1 0.95 0.8 1"/>
    </body>"""
    solref = f'solref="{tc:.6g} {zeta:.6f}" solimp="0.99 0.99 0.001"'
    contact = f"""
    <pair geom1="ball" geom2="racket" condim="1" {solref}/>
    <pair geom1="ball" geom2="floor" condim="1" {solref}/>"""
    # The ball's free joint comes after the arm in qpos (bodies are numbered in tree order).
    ball_q = (cx, cy, cz + r + ball_height, 1.0, 0.0, 0.0, 0.0)
    keys = f"<keyframe>{_key('home', joints, BOUNCE_POSTURE, ball_q)}</keyframe>"
    return _scene("ball_bouncing", timestep, integrator, body, joints, extra, contact, keys)


def ball_bouncing_model(**kwargs) -> mujoco.MjModel:
    """Return the compiled ball-bouncing scene (keyword arguments of :func:`ball_bouncing_mjcf`)."""
    return mujoco.MjModel.from_xml_string(ball_bouncing_mjcf(**kwargs))


#: Half thickness (m) of the vertical scene's racket slab.
VERTICAL_RACKET_HALF = 0.005


def vertical_bouncing_mjcf(
    *,
    restitution: float = 0.5,
    contact_frequency: float = 800.0,
    timestep: float = 0.00025,
    gravity: float = 9.81,
    racket_frequency: float = 0.0,
    racket_mass: float = 1000.0,
    ball_radius: float = 0.02,
    ball_mass: float = 0.0027,
) -> str:
    """MJCF text of the vertical-only bouncing task.

    A ball and a racket, each on a vertical slide joint (``ball_z``, ``racket_z``), touching through
    one frictionless contact pair.

    The racket is a heavy slab (``racket_mass``, gravity-compensated) on a joint spring of
    natural frequency ``racket_frequency`` (rad/s, 0 for none) around height 0: started on a
    sine, it keeps oscillating as ``A sin(w t + phi)`` with no control and is practically
    unaffected by the ball (the infinitely heavy racket of the impact map). The racket's top face
    is at ``racket_z + VERTICAL_RACKET_HALF``; the ball's contact solref comes from
    :func:`restitution_solref`. No actuators; the ``Euler`` integrator.
    """
    timestep = positive_float(timestep, "timestep")
    g = positive_float(gravity, "gravity")
    w = positive_float(racket_frequency, "racket_frequency", allow_zero=True)
    m = positive_float(racket_mass, "racket_mass")
    r = positive_float(ball_radius, "ball_radius")
    tc, zeta = restitution_solref(restitution, contact_frequency)
    half = VERTICAL_RACKET_HALF
    return f"""<mujoco model="vertical_bouncing">
  <option timestep="{timestep:.17g}" integrator="Euler" gravity="0 0 {-g:.17g}"/>
  <worldbody>
    <body name="racket" gravcomp="1">
      <joint name="racket_z" type="slide" axis="0 0 1" stiffness="{m * w * w:.17g}"
             springref="0" damping="0"/>
      <geom name="racket" type="box" size="0.1 0.1 {half:g}" mass="{m:g}" contype="0"
            conaffinity="0"/>
    </body>
    <body name="ball" pos="0 0 {half + r:g}">
      <joint name="ball_z" type="slide" axis="0 0 1" damping="0"/>
      <geom name="ball" type="sphere" size="{r:g}"
            mass="{positive_float(ball_mass, "ball_mass"):g}" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <contact>
    <pair geom1="ball" geom2="racket" condim="1" solref="{tc:.6g} {zeta:.6f}"
          solimp="0.99 0.99 0.001"/>
  </contact>
</mujoco>
"""


def vertical_bouncing_model(**kwargs) -> mujoco.MjModel:
    """Return the compiled vertical bouncing scene.

    Keyword arguments are those of :func:`vertical_bouncing_mjcf`.
    """
    return mujoco.MjModel.from_xml_string(vertical_bouncing_mjcf(**kwargs))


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


#: Ready posture of the tennis humanoid: racket in front of the right hip, its head forward and
#: up, face vertical; left arm forward for balance (the joints not named here are at zero).
TENNIS_READY_POSTURE = {
    "waist_flex": 0.1,
    "waist_rot": -0.1,
    "right_shoulder_flex": -0.18,
    "right_shoulder_abd": 0.48,
    "right_humeral_rot": 0.56,
    "right_elbow": 0.77,
    "right_wrist_pro": 0.93,
    "right_wrist_flex": 0.03,
    "right_wrist_dev": 0.38,
    "left_shoulder_flex": 0.6,
    "left_shoulder_abd": 0.1,
    "left_elbow": 1.2,
    "right_hip_flex": 0.1,
    "left_hip_flex": 0.1,
    "right_knee": 0.2,
    "left_knee": 0.2,
    "right_ankle": 0.1,
    "left_ankle": 0.1,
}
#: Tennis ball radius (m) and mass (kg) of the ITF rules (6.54-6.86 cm, 56-59.4 g).
TENNIS_BALL_RADIUS = 0.0335
TENNIS_BALL_MASS = 0.0577
#: Racket head: elliptical face approximated by a disc (radius, half thickness, m), its centre
#: on the hand's long axis (m below the wrist), and the masses of head and handle (kg).
RACKET_HEAD_RADIUS = 0.13
RACKET_HEAD_HALF_THICKNESS = 0.01
RACKET_HEAD_OFFSET = 0.40
RACKET_MASSES = (0.2, 0.1)
#: The racket leaves the fist at this angle (rad) to the forearm's line, towards the thumb
#: (radial side), as in an eastern forehand grip; its face stays parallel to the palm.
RACKET_GRIP_ANGLE = 1.0


def humanoid_tennis_mjcf(
    *,
    restitution: float = 0.75,
    contact_frequency: float = 600.0,
    timestep: float = 0.0005,
    integrator: str = "implicitfast",
) -> str:
    """MJCF text of the drumming humanoid with a tennis racket in its right hand and a free ball.

    The drumming humanoid's body is reused as it is (:func:`humanoid_drummer_mjcf`); its right
    stick, its left stick and the instruments are removed and a racket takes the right stick's
    place in the hand: a handle along the hand's long axis and a disc-shaped head whose face
    normal is the hand's ``+x`` (the palm side), with the site ``racket_center`` at the centre of
    the face, oriented like the hand. A ball (free joint ``ball``, geom ``ball``) touches only
    the racket head, through one contact pair whose ``solref`` gives it the coefficient of
    ``restitution`` (:func:`restitution_solref`, frictionless). The ball's contact lasts about
    ``pi / contact_frequency`` (5 ms at the default, as a tennis ball on strings), which the
    0.5 ms physics step resolves (``w h = 0.3``). The keyframe ``ready`` holds
    :data:`TENNIS_READY_POSTURE` with the ball 6 m in front of the robot, at rest.
    """
    spec = mujoco.MjSpec.from_string(
        humanoid_drummer_mjcf(timestep=timestep, integrator=integrator)
    )
    spec.modelname = "humanoid_tennis"
    for body in list(spec.worldbody.bodies):
        if body.name != "pelvis":
            spec.delete(body)
    for side in ("right_", "left_"):
        hand = spec.body(side + "hand")
        for element in [*hand.geoms, *hand.sites]:
            if element.name.startswith(side + "stick"):
                spec.delete(element)
    for key in list(spec.keys):
        spec.delete(key)
    hand = spec.body("right_hand")
    head_mass, handle_mass = RACKET_MASSES
    r, h, d = RACKET_HEAD_RADIUS, RACKET_HEAD_HALF_THICKNESS, RACKET_HEAD_OFFSET
    grip = hand.add_body(name="racket_grip", pos=[0, 0, -0.05], euler=[-RACKET_GRIP_ANGLE, 0, 0])
    grip.add_geom(
        name="racket_handle", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.014, 0, 0],
        fromto=[0, 0, 0.03, 0, 0, -(d - r)], mass=handle_mass, contype=0, conaffinity=0,
        rgba=[0.25, 0.25, 0.3, 1],
    )
    grip.add_geom(
        name="racket", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[r, h, 0], pos=[0, 0, -d],
        zaxis=[1, 0, 0], mass=head_mass, contype=0, conaffinity=0, rgba=[0.15, 0.35, 0.8, 1],
    )
    grip.add_site(name="racket_center", pos=[0, 0, -d], size=[0.01, 0, 0], rgba=[1, 1, 0, 1])
    ball = spec.worldbody.add_body(name="ball", pos=[6.0, -0.6, 1.0])
    ball.add_freejoint(name="ball")
    ball.add_geom(
        name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[TENNIS_BALL_RADIUS, 0, 0],
        mass=TENNIS_BALL_MASS, contype=0, conaffinity=0, rgba=[0.85, 0.95, 0.2, 1],
    )
    tc, zeta = restitution_solref(restitution, contact_frequency)
    spec.add_pair(
        geomname1="ball", geomname2="racket", condim=1, solref=[tc, zeta],
        solimp=[0.99, 0.99, 0.001, 0.5, 2],
    )
    joints = humanoid_joints()
    q = [TENNIS_READY_POSTURE.get(j.name, 0.0) for j in joints] + [6.0, -0.6, 1.0, 1, 0, 0, 0]
    spec.add_key(name="ready", qpos=q)
    return spec.to_xml()


def humanoid_tennis_model(**kwargs) -> mujoco.MjModel:
    """Return the compiled tennis humanoid (keyword arguments of :func:`humanoid_tennis_mjcf`)."""
    return mujoco.MjModel.from_xml_string(humanoid_tennis_mjcf(**kwargs))

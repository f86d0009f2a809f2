"""The 30-DOF humanoid: its joints, the drumming scene (drum, cymbal, sticks) and the tennis scene.

Built from the blocks of :mod:`dmpkit.robot.builders` on a fixed pelvis (waist 3, neck 3, two
7-DOF arms, legs 5 + 5), like the humanoid of Schaal (2006) [1]_.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dmpkit.robot.builders import (
    DEFAULT_TIMESTEP,
    GHOST,
    TOUCH,
    ArmGeometry,
    JointSpec,
    arm_body,
    arm_joints,
    drumstick,
    keyframe,
    restitution_solref,
    scene,
    site_positions,
)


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


def humanoid_drummer_mjcf(
    *,
    timestep: float = DEFAULT_TIMESTEP,
    integrator: str = "implicitfast",
    instrument_solref: tuple[float, float] | None = None,
    instrument_solimp: tuple[float, ...] | None = None,
) -> str:
    """MJCF text of the drumming humanoid with its drum and cymbal.

    ``instrument_solref`` (timeconst, dampratio) and ``instrument_solimp`` (3 or 5 numbers) set
    MuJoCo's contact parameters of the drum head and the cymbal (for example from
    :func:`restitution_solref`); left out, MuJoCo's defaults (``solref = 0.02 1``,
    ``solimp = 0.9 0.95 0.001``): a soft, critically damped contact.
    """
    contact = _contact_attributes(instrument_solref, instrument_solimp)
    geo = ArmGeometry(upper_arm=0.29, forearm=0.26, hand=0.08)
    sx, sy, sz = SHOULDER_OFFSET
    right, _ = arm_body("right_", "right", (sx, -sy, sz), geo, drumstick("right_"))
    left, _ = arm_body("left_", "left", (sx, sy, sz), geo, drumstick("left_"))
    joints = humanoid_joints()
    jm = {j.name: j.mjcf() for j in joints}

    def leg(side: str, y: float) -> str:
        p = f"{side}_"
        return f"""
      <body name="{p}thigh" pos="0 {y:g} -0.05">
        {jm[p + "hip_flex"]}{jm[p + "hip_abd"]}{jm[p + "hip_rot"]}
        <geom name="{p}thigh" type="capsule" fromto="0 0 0 0 0 -0.42" size="0.065" mass="8"
              {GHOST} rgba="0.35 0.4 0.6 1"/>
        <body name="{p}shank" pos="0 0 -0.42">
          {jm[p + "knee"]}
          <geom name="{p}shank" type="capsule" fromto="0 0 0 0 0 -0.42" size="0.05"
                mass="3.5" {GHOST} rgba="0.35 0.4 0.6 1"/>
          <body name="{p}foot" pos="0 0 -0.42">
            {jm[p + "ankle"]}
            <geom name="{p}foot" type="box" pos="0.05 0 -0.04" size="0.11 0.045 0.03" mass="1"
                  {GHOST} rgba="0.2 0.2 0.2 1"/>
          </body>
        </body>
      </body>"""

    body = f"""<body name="pelvis" pos="0 0 {PELVIS_HEIGHT:g}">
      <geom name="pelvis" type="capsule" fromto="0 -0.1 0 0 0.1 0" size="0.09" mass="10"
            {GHOST} rgba="0.35 0.4 0.6 1"/>
      <body name="torso" pos="0 0 0.05">
        {jm["waist_flex"]}{jm["waist_lat"]}{jm["waist_rot"]}
        <geom name="torso" type="capsule" fromto="0 0 0.05 0 0 0.4" size="0.13" mass="25"
              {GHOST} rgba="0.35 0.5 0.45 1"/>
        <geom name="shoulders" type="capsule" fromto="0 -0.17 0.43 0 0.17 0.43" size="0.06"
              mass="3" {GHOST} rgba="0.35 0.5 0.45 1"/>
        <body name="head" pos="0 0 0.52">
          {jm["neck_pan"]}{jm["neck_tilt"]}{jm["neck_roll"]}
          <geom name="head" type="sphere" pos="0 0 0.1" size="0.1" mass="5" {GHOST}
                rgba="0.8 0.65 0.55 1"/>
        </body>
        {right}
        {left}
      </body>
      {leg("right", -0.1)}
      {leg("left", 0.1)}
    </body>"""
    probe = scene("probe", timestep, integrator, body, joints)
    drum_tips = site_positions(probe, DRUM_POSTURE)
    dx, dy, dz = 0.5 * (drum_tips["right_stick_tip"] + drum_tips["left_stick_tip"])
    dz -= CLEARANCE
    cx, cy, cz = site_positions(probe, CYMBAL_POSTURE)["left_stick_tip"]
    cz -= CLEARANCE
    extra = f"""<body name="drum" pos="{dx:g} {dy:g} {dz - 0.12:g}">
      <geom name="drum" type="cylinder" size="{DRUM_RADIUS:g} 0.12" {TOUCH}
            rgba="0.6 0.15 0.15 1"{contact}/>
      <geom name="drum_stand" type="cylinder" pos="0 0 -0.45" size="0.03 0.33" {GHOST}
            rgba="0.3 0.3 0.3 1"/>
    </body>
    <body name="cymbal" pos="{cx:g} {cy:g} {cz:g}">
      <geom name="cymbal" type="cylinder" pos="0 0 -0.004" size="{CYMBAL_RADIUS:g} 0.004" {TOUCH}
            rgba="0.85 0.7 0.2 1"{contact}/>
      <geom name="cymbal_stand" type="cylinder" pos="0 0 {-cz / 2:g}" size="0.015 {cz / 2:g}"
            {GHOST} rgba="0.3 0.3 0.3 1"/>
    </body>"""
    keys = f"<keyframe>{keyframe('drum', joints, DRUM_POSTURE)}</keyframe>"
    return scene("humanoid_drummer", timestep, integrator, body, joints, extra, keyframes=keys)


def _contact_attributes(solref, solimp) -> str:
    """`` solref="..." solimp="..."`` for the instruments' geoms (empty for MuJoCo's defaults)."""
    text = ""
    if solref is not None:
        ref = np.asarray(solref, float)
        if ref.shape != (2,) or not np.all(np.isfinite(ref)) or ref[0] <= 0:
            raise ValueError(
                f"instrument_solref must be (timeconst > 0, dampratio), got {solref!r}"
            )
        text += f' solref="{ref[0]:.6g} {ref[1]:.6g}"'
    if solimp is not None:
        imp = np.asarray(solimp, float)
        if imp.shape not in ((3,), (5,)) or not np.all(np.isfinite(imp)) or not (
            0 < imp[0] < 1 and 0 < imp[1] < 1 and imp[2] > 0
        ):
            raise ValueError(
                "instrument_solimp must be (dmin, dmax, width[, midpoint, power]) with dmin, "
                f"dmax in (0, 1) and width > 0, got {solimp!r}"
            )
        text += ' solimp="' + " ".join(f"{v:.6g}" for v in imp) + '"'
    return text


def humanoid_drummer_model(**kwargs) -> mujoco.MjModel:
    """Return the compiled 30-DOF drumming humanoid (arguments of :func:`humanoid_drummer_mjcf`)."""
    return mujoco.MjModel.from_xml_string(humanoid_drummer_mjcf(**kwargs))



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


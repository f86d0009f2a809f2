"""Ball-bouncing scenes: the arm with a racket and a free ball, and a vertical racket and ball.

The ball's contacts have the coefficient of restitution of
:func:`~dmpkit.robot.builders.restitution_solref`, as the ball-bouncing study of Schaal
(2006) [1]_ needs.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
"""

from __future__ import annotations

import mujoco

from dmpkit._validation import positive_float
from dmpkit.robot.builders import (
    GHOST,
    ArmGeometry,
    arm_body,
    keyframe,
    racket,
    restitution_solref,
    scene,
    site_positions,
)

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
    arm, joints = arm_body("", "right", (0.0, 0.0, 0.0), geo, racket(""))
    tc, zeta = restitution_solref(restitution, contact_frequency)
    # Racket centre at the bouncing posture, for placing the ball (computed, not guessed).
    probe = scene(
        "probe", timestep, integrator, f'<body name="base" pos="0 0 1.2">{arm}</body>', joints
    )
    cx, cy, cz = site_positions(probe, BOUNCE_POSTURE)["racket_center"]
    r = positive_float(ball_radius, "ball_radius")
    body = f"""<body name="base" pos="0 0 1.2">
      <geom name="pedestal" type="cylinder" pos="0 0.12 -0.6" size="0.06 0.6" {GHOST}
            rgba="0.3 0.3 0.3 1"/>
      {arm}
    </body>"""
    extra = f"""<body name="ball" pos="{cx:.6f} {cy:.6f} {cz + r + ball_height:.6f}">
      <freejoint name="ball"/>
      <geom name="ball" type="sphere" size="{r:g}"
            mass="{positive_float(ball_mass, "ball_mass"):g}" {GHOST} rgba="1 0.95 0.8 1"/>
    </body>"""
    solref = f'solref="{tc:.6g} {zeta:.6f}" solimp="0.99 0.99 0.001"'
    contact = f"""
    <pair geom1="ball" geom2="racket" condim="1" {solref}/>
    <pair geom1="ball" geom2="floor" condim="1" {solref}/>"""
    # The ball's free joint comes after the arm in qpos (bodies are numbered in tree order).
    ball_q = (cx, cy, cz + r + ball_height, 1.0, 0.0, 0.0, 0.0)
    keys = f"<keyframe>{keyframe('home', joints, BOUNCE_POSTURE, ball_q)}</keyframe>"
    return scene("ball_bouncing", timestep, integrator, body, joints, extra, contact, keys)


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


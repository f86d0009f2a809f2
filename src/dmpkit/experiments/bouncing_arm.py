r"""Ball bouncing with the simulated 7-DOF arm.

A joint-space oscillation whose rest posture follows the ball (Schaal 2006 [1]_, Sections 2.1
and 3.1).

The racket's up-down movement is a rhythmic DMP in joint space (shoulder, elbow and wrist flexion,
learned from a synthetic demonstration: the designed racket sine mapped through the inverse of the
sagittal Jacobian at the rest posture, so the racket moves vertically without tilting to first
order). The rest posture ``theta_o`` is moved by a discrete DMP planned in Cartesian space: after
every impact its goal becomes the point where the ball will come down, so the oscillation stays
under the ball. The Cartesian rest pose is mapped to joints by a Jacobian-based update per control
tick (differential inverse kinematics with error feedback, resolved motion rate control [2]_), not
by IK solves (:mod:`dmpkit.experiments.bouncing_rest`):

.. math::

    \dot\theta_o = J^+ \begin{pmatrix} \dot p_o + K_p (p_o - p(\theta_o)) \\
        \omega_o + K_r\, e_R \end{pmatrix} + (I - J^+ J)\, k_n (\theta_{home} - \theta_o),

integrated over the tick, with ``J`` the racket site's 6 x 7 Jacobian at ``theta_o``, ``e_R``
the rotation vector from the racket's orientation to the wanted one and ``J^+`` the damped
pseudo-inverse; the rest acceleration is the difference of consecutive rest velocities. The
execution loop adds rest posture and oscillation per joint (``theta = theta_o + theta_r``) and a
computed-torque controller tracks the sum at 420 Hz.

A frictionless racket can only push along its face normal, so the ball's sideways velocity changes
only through the racket's tilt. With tracking on, the same discrete movement therefore also tilts
the face by a few milliradians: the tilt that sends the ball, at the next impact, back towards the
workspace centre (an addition of ours, which Schaal (2006) does not describe; without it a tilt
error of a milliradian makes the ball's sideways speed grow bounce after bounce).

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
.. [2] D. E. Whitney, "Resolved motion rate control of manipulators and human prostheses," *IEEE
   Transactions on Man-Machine Systems* 10(2), 1969 (the Jacobian-based rest update).
"""

from __future__ import annotations

import gc
import itertools
import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from dmpkit._validation import positive_float
from dmpkit.experiments.bouncing_rest import (
    ARM_JOINTS,
    OSCILLATION_JOINTS,
    RACKET_RADIUS,
    SITE,
    CartesianRestRunner,
)
from dmpkit.experiments.impact_map import SineDesign
from dmpkit.experiments.realtime import tick_summary
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP
from dmpkit.primitives.superposition import point_to_point_dmp
from dmpkit.robot.bouncing_models import ball_bouncing_model
from dmpkit.robot.control import CONTROL_RATE, ComputedTorqueController
from dmpkit.robot.loop import ExecutionLoop

__all__ = [
    "ArmRun",
    "BallTracker",
    "arm_drop_test",
    "arm_summary",
    "joint_oscillator",
    "oscillation_direction",
    "run_arm",
]


class _Embedded:
    """A runner of some joints as a runner of all arm joints (zeros elsewhere)."""

    def __init__(self, runner, index: np.ndarray, size: int) -> None:
        self.runner = runner
        self.index = index
        self.size = size
        self.y, self.yd, self.ydd = (np.zeros(size) for _ in range(3))
        self._sync()

    def _sync(self):
        self.y[self.index] = self.runner.y
        self.yd[self.index] = self.runner.yd
        self.ydd[self.index] = self.runner.ydd

    def step(self, dt: float):
        self.runner.step(dt)
        self._sync()
        return self.y.copy(), self.yd.copy(), self.ydd.copy()


def oscillation_direction(model: mujoco.MjModel, q: np.ndarray) -> np.ndarray:
    """Return the joint velocities of the three flexion hinges that move the racket straight up.

    At unit speed without tilting it (the inverse of the sagittal Jacobian: rows x, z and pitch).
    """
    data = mujoco.MjData(model)
    qadr = [model.joint(n).qposadr[0] for n in ARM_JOINTS]
    data.qpos[qadr] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    jp = np.zeros((3, model.nv))
    jr = np.zeros((3, model.nv))
    sid = model.site(SITE).id
    mujoco.mj_jacSite(model, data, jp, jr, sid)
    cols = [model.joint(n).dofadr[0] for n in OSCILLATION_JOINTS]
    sag = np.vstack([jp[0, cols], jp[2, cols], jr[1, cols]])
    return np.linalg.solve(sag, np.array([0.0, 1.0, 0.0]))


def joint_oscillator(design: SineDesign, direction: np.ndarray, *, n_basis: int = 50):
    """Return a 3-DOF :class:`RhythmicDMP` learned from the racket sine mapped to the joints.

    The flexion joints follow the synthetic demonstration ``theta_r(t) = direction x_P(t)``, one
    period at 1 ms.
    """
    t = np.linspace(0.0, design.period, 1001)
    x, xd, xdd = design.racket()(t)
    demo = [np.outer(v, direction) for v in (x, xd, xdd)]
    return RhythmicDMP(n_basis).fit(t, *demo, period=design.period)


@dataclass
class ArmRun:
    """What one run of the arm recorded (one row per controller tick unless stated)."""

    t: np.ndarray
    ball: np.ndarray
    ball_velocity: np.ndarray
    racket: np.ndarray
    racket_velocity: np.ndarray
    impacts: np.ndarray
    impact_rows: np.ndarray
    lost_at: float
    tick_time: np.ndarray
    tick_cpu: np.ndarray
    qpos: np.ndarray
    tracking: bool
    duration: float
    wall_time: float
    notes: dict = field(default_factory=dict)

    @property
    def n_bounces(self) -> int:
        """Number of impacts recorded."""
        return int(self.impacts.size)


class BallTracker:
    """Tick callback: reads the ball (perfect perception) and detects impacts.

    After each one it sends the rest pose to where the ball will land, tilted to send it back to
    the centre. Every tick writes one row ``(t, ball position, ball velocity, racket position,
    racket velocity)`` into :attr:`rows`, an array allocated for ``capacity`` ticks (doubled if a
    run is longer).
    """

    #: Columns of a row.
    ROW = 13

    def __init__(
        self,
        model,
        rest: CartesianRestRunner | None,
        *,
        design: SineDesign,
        impact_height: float,
        alpha: float,
        centre: np.ndarray,
        return_bounces: float = 3.0,
        max_tilt: float = 0.05,
        reach: float = 0.15,
        capacity: int = 4096,
    ) -> None:
        self.rest = rest
        self.design = design
        self.impact_height = impact_height
        self.alpha = alpha
        self.centre = np.asarray(centre, float)
        self.return_bounces = return_bounces
        self.max_tilt = max_tilt
        self.reach = reach
        j = model.joint("ball")
        self.qadr = j.qposadr[0]
        self.dadr = j.dofadr[0]
        self.sid = model.site(SITE).id
        self.radius = float(model.geom("ball").size[0])
        self._rows = np.full((max(int(capacity), 1), self.ROW), np.nan)
        self.impacts: list[float] = []
        self.impact_rows: list[int] = []
        self.lost_at = math.nan
        self._vel = np.zeros(6)
        self._falling = False
        self.n_ticks = 0

    @property
    def rows(self) -> np.ndarray:
        """The rows of the ticks so far, shape (ticks, 13)."""
        return self._rows[: self.n_ticks]

    def __call__(self, loop: ExecutionLoop) -> None:
        """Read the ball, detect an impact and move the rest pose (one control tick)."""
        if self.n_ticks == self._rows.shape[0]:
            self._rows = np.concatenate([self._rows, np.full_like(self._rows, np.nan)])
        d = loop.data
        row = self._rows[self.n_ticks]
        row[0] = d.time
        row[1:4] = d.qpos[self.qadr : self.qadr + 3]
        row[4:7] = d.qvel[self.dadr : self.dadr + 3]
        mujoco.mj_objectVelocity(loop.model, d, mujoco.mjtObj.mjOBJ_SITE, self.sid, self._vel, 0)
        row[7:10] = d.site_xpos[self.sid]
        row[10:13] = self._vel[3:]
        pos, vel, racket = row[1:4], row[4:7], row[7:10]
        self.n_ticks += 1
        if vel[2] < -0.3:
            self._falling = True
        elif (
            self._falling
            and vel[2] > 0.3
            and math.isnan(self.lost_at)
            and abs(pos[2] - racket[2]) < 0.1
            and math.hypot(pos[0] - racket[0], pos[1] - racket[1]) < RACKET_RADIUS
        ):
            self._falling = False
            self.impacts.append(float(d.time))
            self.impact_rows.append(self.n_ticks - 1)
            if self.rest is not None:
                self._plan(pos, vel)
        if math.isnan(self.lost_at) and pos[2] < racket[2] - 0.1:
            self.lost_at = float(d.time)

    def _plan(self, pos: np.ndarray, vel: np.ndarray) -> None:
        g = self.design.g
        dz = pos[2] - (self.impact_height + self.radius)
        flight = (vel[2] + math.sqrt(max(vel[2] ** 2 + 2.0 * g * dz, 0.0))) / g
        land = pos[:2] + vel[:2] * flight
        offset = land - self.centre
        dist = float(np.linalg.norm(offset))
        if dist > self.reach:
            land = self.centre + offset * (self.reach / dist)
        # Sideways velocity wanted after the next impact: back to the centre in a few flights.
        u_want = -(land - self.centre) / (self.return_bounces * self.design.period)
        v_rel = self.design.v_star + self.design.racket_velocity
        tilt = (u_want - vel[:2]) / ((1.0 + self.alpha) * v_rel)
        norm = float(np.linalg.norm(tilt))
        if norm > self.max_tilt:
            tilt *= self.max_tilt / norm
        goal = np.array([land[0], land[1], self.rest.pose[2], tilt[0], tilt[1]])
        self.rest.shift(goal)


def _arm_scene(restitution: float, timestep: float, g: float):
    model = ball_bouncing_model(restitution=restitution, timestep=timestep)
    model.opt.gravity[:] = (0.0, 0.0, -g)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    return model, data


def _place_ball(model, data, position) -> None:
    bj = model.joint("ball")
    data.qpos[bj.qposadr[0] : bj.qposadr[0] + 7] = [*position, 1.0, 0.0, 0.0, 0.0]
    data.qvel[bj.dofadr[0] : bj.dofadr[0] + 6] = 0.0


def arm_drop_test(
    *, height: float = 0.35, restitution: float = 0.5, timestep: float = 0.0005, g: float = 9.81
) -> float:
    """Coefficient of restitution of the arm's racket, measured as ``sqrt(h2 / h1)``.

    The ball falls from ``height`` above the face of the racket, held still by the controller, and
    rebounds to ``h2``.
    """
    model, data = _arm_scene(restitution, timestep, g)
    sid = model.site(SITE).id
    mujoco.mj_forward(model, data)
    face = data.site_xpos[sid].copy()
    radius = float(model.geom("ball").size[0])
    _place_ball(model, data, face + np.array([0.0, 0.0, radius + height]))
    mujoco.mj_forward(model, data)
    loop = ExecutionLoop(model, ComputedTorqueController(model, joints=ARM_JOINTS), data=data)
    zs = []
    loop.callbacks.append(lambda lp: zs.append(lp.data.qpos[model.joint("ball").qposadr[0] + 2]))
    loop.run(math.sqrt(2.0 * height / g) * 2.2)
    z = np.array(zs) - radius - face[2]
    k = int(np.argmin(z))
    return float(math.sqrt(max(z[k:].max(), 0.0) / height))


def _warm_up(dmp: RhythmicDMP, dt: float) -> None:
    """Compile the primitives' step kernels and fill their caches for the tick ``dt``.

    Done before the timed run.
    """
    dmp.start().step(dt)
    runner = point_to_point_dmp(5).start(
        start=np.zeros(5), start_velocity=np.zeros(5), goal=np.ones(5), duration=0.3,
        filter_changes=True,
    )
    runner.step(dt)
    runner.set_goal(np.zeros(5))
    runner.step(dt)


def run_arm(
    design: SineDesign,
    duration: float,
    *,
    tracking: bool = True,
    alpha: float,
    restitution: float = 0.5,
    timestep: float = 0.0005,
    frame_every: int = 17,
) -> ArmRun:
    """Bounce the ball on the arm's racket for ``duration`` seconds, or until it falls.

    ``alpha`` is the restitution the tilt law assumes (the drop-test value), ``restitution`` the
    model's nominal one. With ``tracking`` off the rest posture stays where it started (open
    loop). The configuration is kept every ``frame_every`` ticks for a video.
    """
    duration = positive_float(duration, "duration")
    model, data = _arm_scene(restitution, timestep, design.g)
    qadr = [model.joint(n).qposadr[0] for n in ARM_JOINTS]
    dadr = [model.joint(n).dofadr[0] for n in ARM_JOINTS]
    q_home = data.qpos[qadr].copy()
    rest = CartesianRestRunner(model, q_home)
    direction = oscillation_direction(model, q_home)
    dmp = joint_oscillator(design, direction)
    _warm_up(dmp, 1.0 / CONTROL_RATE)
    # The oscillator starts half a period before the impact phase and the ball at the apex
    # above the impact point, so the first impact is on the designed orbit.
    osc = dmp.start(phase=(design.impact_phase - math.pi) % (2.0 * math.pi))
    index = np.array([ARM_JOINTS.index(n) for n in OSCILLATION_JOINTS])
    q0 = q_home.copy()
    q0[index] += osc.y
    dq0 = np.zeros(7)
    dq0[index] = osc.yd
    data.qpos[qadr] = q0
    data.qvel[dadr] = dq0
    centre = rest.pose[:2].copy()
    impact_height = rest.pose[2] + design.impact_height
    radius = float(model.geom("ball").size[0])
    _place_ball(model, data, [centre[0], centre[1], impact_height + radius + design.height])
    mujoco.mj_forward(model, data)
    period = 1.0 / CONTROL_RATE
    capacity = math.ceil(duration / period) + 16
    controller = ComputedTorqueController(model, joints=ARM_JOINTS)
    tracker = BallTracker(
        model,
        rest if tracking else None,
        design=design,
        impact_height=impact_height,
        alpha=alpha,
        centre=centre,
        capacity=capacity,
    )
    loop = ExecutionLoop(model, controller, data=data, callbacks=[tracker])
    loop.bind(rest, ARM_JOINTS)
    loop.bind(_Embedded(osc, index, 7), ARM_JOINTS)
    frames, tick_cpu, tick_wall = [], [], []
    wall0 = time.perf_counter()
    gc_was = gc.isenabled()
    gc.disable()
    try:
        remaining = duration
        while remaining > 1e-9:
            step = min(5.0, remaining)
            frames.append(loop.run(step).qpos[::frame_every])
            tick_cpu.append(loop.timing.cpu)
            tick_wall.append(loop.timing.wall)
            remaining -= step
            if not math.isnan(tracker.lost_at) and data.time > tracker.lost_at + 0.5:
                break
    finally:
        if gc_was:
            gc.enable()
    wall = time.perf_counter() - wall0
    rows = tracker.rows
    return ArmRun(
        t=rows[:, 0],
        ball=rows[:, 1:4],
        ball_velocity=rows[:, 4:7],
        racket=rows[:, 7:10],
        racket_velocity=rows[:, 10:13],
        impacts=np.array(tracker.impacts),
        impact_rows=np.array(tracker.impact_rows, int),
        lost_at=tracker.lost_at,
        tick_time=np.concatenate(tick_wall),
        tick_cpu=np.concatenate(tick_cpu),
        qpos=np.concatenate(frames),
        tracking=tracking,
        duration=float(data.time),
        wall_time=wall,
        notes={
            "impact_height": impact_height,
            "centre": centre,
            "direction": direction,
            "frame_dt": frame_every * controller.period,
            "budget": controller.period,
        },
    )


def arm_summary(run, design) -> dict:
    """Bounces, apex statistics, racket acceleration at impact and tick times of an arm run."""
    rows = run.impact_rows
    dt = float(run.notes["budget"])
    apex = []
    for a, b in itertools.pairwise(rows):
        apex.append(float(run.ball[a:b, 2].max()))
    # Racket vertical acceleration at contact onset: about 3 ticks before the ball is seen
    # rising again, by a central difference of the racket's measured velocity.
    onset = np.clip(rows - 3, 1, run.racket_velocity.shape[0] - 2)
    acc = (run.racket_velocity[onset + 1, 2] - run.racket_velocity[onset - 1, 2]) / (2 * dt)
    offset = run.ball[rows, :2] - run.racket[rows, :2]
    return {
        "bounces": run.n_bounces,
        "simulated_s": run.duration,
        "lost_at_s": run.lost_at,
        "apex_mean_m": float(np.mean(apex)) if apex else math.nan,
        "apex_sd_mm": 1e3 * float(np.std(apex)) if apex else math.nan,
        "accel_at_impact_mean": float(np.mean(acc)) if acc.size else math.nan,
        "accel_at_impact_range": (float(acc.min()), float(acc.max())) if acc.size else None,
        "accel_at_impact": acc,
        "ball_offset_on_racket_max_mm": 1e3 * float(np.max(np.linalg.norm(offset, axis=1)))
        if offset.size else math.nan,
        "racket_travel_mm": 1e3 * float(np.max(np.linalg.norm(
            run.racket[rows, :2] - run.racket[rows[0], :2], axis=1))) if rows.size else 0.0,
        "tick_times": tick_summary(run.tick_cpu, run.tick_time, dt),
        "wall_s": run.wall_time,
    }

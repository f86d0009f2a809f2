"""One forehand trial in MuJoCo: a thrown ball, a planned swing, and what happened.

The trial is the imitation example of Schaal (2006) [1]_ (Fig. 3) on the simulated humanoid.

A :class:`TennisScene` holds the tennis humanoid
(:func:`dmpkit.robot.humanoid.humanoid_tennis_model`), the learned swing
(:mod:`dmpkit.experiments.tennis_swing`) and the teacher's contact geometry.
:meth:`TennisScene.aim` turns a ball's initial state into a swing plan: the predicted crossing of
the hitting plane (:mod:`dmpkit.experiments.tennis_ball`), the racket-centre target that puts the
ball on the face's centre at that time, the joint goal by IK and the via-point DMP, checked
against the joint and torque limits. :meth:`TennisScene.play` runs a plan on the simulated robot
(computed-torque control at 420 Hz through :class:`~dmpkit.robot.loop.ExecutionLoop`) with the
ball thrown, and :func:`measure_trial` reads the hit, the contact offset on the face, the timing
error and the outgoing ball from the log.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (section 2.2, Fig. 3).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from dmpkit.experiments.tennis_ball import BallState, launch_state, predict_crossing
from dmpkit.experiments.tennis_swing import (
    SwingModel,
    SwingPlan,
    check_plan,
    contact_bounds,
    learn_swing,
    plan_demo,
    plan_via_point,
    validate_plan,
)
from dmpkit.experiments.tennis_teacher import RACKET_SITE, SWING_JOINTS, make_teacher_demo
from dmpkit.robot.control import ComputedTorqueController, torque_limits
from dmpkit.robot.humanoid import (
    RACKET_HEAD_HALF_THICKNESS,
    TENNIS_BALL_RADIUS,
    humanoid_tennis_model,
)
from dmpkit.robot.ik import UnreachableTargetError, solve_ik
from dmpkit.robot.loop import ExecutionLog, ExecutionLoop

#: Joints the contact IK moves (torso, shoulder, elbow); the wrist keeps the teacher's
#: contact angles, so the racket's orientation changes only with the arm's.
AIM_JOINTS = SWING_JOINTS[:7]
#: The ball's centre sits this far from the racket centre, along the face normal, at contact.
CONTACT_STANDOFF = TENNIS_BALL_RADIUS + RACKET_HEAD_HALF_THICKNESS
#: Distance (rad) every planned swing keeps from the joint limits: room for the controller's
#: tracking error.
JOINT_CLEARANCE = 0.02


@dataclass(frozen=True)
class Aim:
    """What re-aiming decided for one ball."""

    ball: BallState
    t_contact: float
    ball_at_contact: np.ndarray
    racket_target: np.ndarray
    normal: np.ndarray
    plan: SwingPlan


class TennisScene:
    """The tennis humanoid, its teacher and the learned swing.

    Parameters
    ----------
    reaction_time : float
        Delay (s) between the throw and the swing's start (rounded up to a controller tick).
    seed : int
        Seed of the teacher's sensor noise.
    """

    def __init__(self, *, reaction_time: float = 0.1, seed: int = 0) -> None:
        self.model = humanoid_tennis_model()
        self.demo = make_teacher_demo(self.model, seed=seed)
        self.swing: SwingModel = learn_swing(self.demo)
        self.controller = ComputedTorqueController(self.model)
        period = self.controller.period
        self.t_start = math.ceil(float(reaction_time) / period - 1e-9) * period
        self._data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, self._data, 0)
        self.hold = self._data.qpos[self.controller.joints.qpos].copy()
        self._adr = np.array([self.model.joint(j).qposadr[0] for j in SWING_JOINTS])
        self._aim_index = [SWING_JOINTS.index(j) for j in AIM_JOINTS]
        rc, normal = self.racket_pose(self.swing.contact)
        #: The teacher's racket centre and face normal at contact, and the ball's centre there.
        self.teacher_racket = rc
        self.teacher_normal = normal
        self.nominal_ball = rc + CONTACT_STANDOFF * normal
        self.plane_x = float(self.nominal_ball[0])
        self.torque_limit = torque_limits(self.model, self.controller.joints)
        self.swing_index = self.controller.joints.subset(SWING_JOINTS)
        # One step of a runner compiles its kernel now rather than inside the first swing's tick.
        self.swing.dmp.start(start=self.swing.ready).step(period)

    def racket_pose(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Racket-centre position and face normal for swing-joint angles ``q``."""
        self._data.qpos[self._adr] = q
        mujoco.mj_kinematics(self.model, self._data)
        site = self._data.site(RACKET_SITE)
        return site.xpos.copy(), site.xmat.reshape(3, 3)[:, 0].copy()

    # ------------------------------------------------------------------ aiming
    def contact_posture(self, ball_point, *, bounds=None, iterations: int = 4) -> tuple:
        """Return the swing-joint angles that put the ball ``CONTACT_STANDOFF`` before the face.

        The ball's centre goes in front of the racket face's centre: IK of the racket centre (joints
        :data:`AIM_JOINTS`, the redundancy pulled towards the teacher's contact), with the face
        normal of the found posture fed back into the target a few times. Returns ``(q,
        racket_target, normal)``.

        ``bounds = (low, high)`` (arrays over :data:`SWING_JOINTS`) narrows the joint ranges the
        IK may use, e.g. to those of :func:`~dmpkit.experiments.tennis_swing.contact_bounds`.

        Raises
        ------
        UnreachableTargetError
            If the racket cannot reach the point (the message gives the closest one).
        """
        ball_point = np.asarray(ball_point, float)
        q = self.swing.contact.copy()
        normal = self.teacher_normal
        rest = self.swing.contact[self._aim_index]
        model = self.model
        if bounds is not None:
            model = copy.deepcopy(self.model)
            ids = [model.joint(j).id for j in AIM_JOINTS]
            low = np.maximum(model.jnt_range[ids, 0], np.asarray(bounds[0])[self._aim_index])
            high = np.minimum(model.jnt_range[ids, 1], np.asarray(bounds[1])[self._aim_index])
            if np.any(low > high):
                j = AIM_JOINTS[int(np.argmax(low - high))]
                raise ValueError(
                    f"contact point: no posture of joint {j!r} keeps the swing within its limits"
                )
            model.jnt_range[ids, 0], model.jnt_range[ids, 1] = low, high
            rest = np.clip(rest, low, high)
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        for _ in range(iterations):
            target = ball_point - CONTACT_STANDOFF * normal
            data.qpos[self._adr] = q
            result = solve_ik(
                model, RACKET_SITE, target, joints=AIM_JOINTS, q0=rest, rest=rest,
                data=data, restarts=4, reach_tolerance=1e-3,
            )
            if not result.reachable:
                raise UnreachableTargetError(target, result)
            q = self.swing.contact.copy()
            q[self._aim_index] = result.q
            _, normal = self.racket_pose(q)
        return q, ball_point - CONTACT_STANDOFF * normal, normal

    def swing_bounds(self, t_contact: float) -> tuple[np.ndarray, np.ndarray]:
        """Return the contact postures whose swing keeps clear of the joint limits.

        The swing to ``t_contact`` keeps :data:`JOINT_CLEARANCE` from the limits
        (:func:`~dmpkit.experiments.tennis_swing.contact_bounds`).
        """
        ids = [self.model.joint(j).id for j in SWING_JOINTS]
        return contact_bounds(
            self.swing, self.t_start, t_contact, self.model.jnt_range[ids, 0],
            self.model.jnt_range[ids, 1], clearance=JOINT_CLEARANCE,
        )

    def aim(self, ball: BallState, *, torque_headroom: float = 0.9) -> Aim:
        """Plan the re-aimed swing for a thrown ball.

        Raises
        ------
        MissesHittingZoneError
            If the ball never reaches the hitting plane.
        UnreachableTargetError
            If the racket cannot reach the ball's crossing point.
        ValueError
            If the ball arrives before the swing can start, or the swing to it would leave the
            joint limits or need more than ``torque_headroom`` of a torque limit.
        """
        crossing = predict_crossing(ball, self.plane_x, radius=TENNIS_BALL_RADIUS)
        q_contact, target, normal = self.contact_posture(
            crossing.position, bounds=self.swing_bounds(crossing.t)
        )
        plan = plan_via_point(self.swing, q_contact, self.t_start, crossing.t)
        validate_plan(
            check_plan(self.model, plan, self.hold),
            torque_headroom=torque_headroom,
            clearance=JOINT_CLEARANCE - 1e-6,
        )
        return Aim(ball, crossing.t, crossing.position, target, normal, plan)

    def demo_swing(self) -> SwingPlan:
        """Return the teacher's swing as learned, started at the reaction time (the baseline)."""
        return plan_demo(self.swing, self.t_start)

    # ------------------------------------------------------------------ running
    def play(self, plan: SwingPlan, ball: BallState, *, tail: float = 0.1) -> ExecutionLog:
        """Throw ``ball`` and execute ``plan`` on the simulated robot; returns the log."""
        model = self.model
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        ball_joint = model.joint("ball")
        qa, va = ball_joint.qposadr[0], ball_joint.dofadr[0]
        data.qpos[qa : qa + 3] = ball.position
        data.qpos[qa + 3 : qa + 7] = (1.0, 0.0, 0.0, 0.0)
        data.qvel[va : va + 3] = ball.velocity
        self.controller.n_ticks = self.controller.n_saturated = self.controller.n_nan = 0
        dmp = self.swing.dmp
        runner = dmp.start(
            start=self.swing.ready, start_velocity=np.zeros(len(SWING_JOINTS)),
            goal=plan.goals[0], duration=plan.durations[0],
        )
        started = []

        def start_swing(loop: ExecutionLoop) -> None:
            if not started and loop.t >= plan.t_start - 1e-9:
                loop.bind(runner, SWING_JOINTS)
                started.append(loop.t)

        loop = ExecutionLoop(
            model, self.controller, data=data, sites=(RACKET_SITE,), callbacks=[start_swing]
        )
        return loop.run(plan.t_start + plan.duration + tail)


@dataclass(frozen=True)
class TrialResult:
    """What one swing at one ball did.

    Attributes
    ----------
    hit : bool
        The ball touched the racket head and left forwards (towards ``+x``).
    touched : bool
        The ball touched the racket head.
    contact_error : float
        Distance (m) on the face from its centre to the first contact point; for a miss, the
        closest approach of the ball's centre to the racket centre (m).
    timing_error : float
        First contact minus the planned contact time (s); ``nan`` for a miss.
    tracking_error : float
        Distance (m) of the racket centre from its planned position at the planned contact time.
    outgoing : array (3,)
        Ball velocity (m/s) after the contact (``nan`` for a miss).
    joint_margin : float
        Smallest distance (rad) of the measured swing joints to their limits.
    saturated_ticks : int
        Controller ticks with a torque at its limit.
    torque_ratio : float
        Largest measured torque as a fraction of its limit.
    correlation : array (10,)
        Pearson correlation of each swing joint's measured angle with the teacher's, after
        time normalisation.
    """

    hit: bool
    touched: bool
    contact_error: float
    timing_error: float
    tracking_error: float
    outgoing: np.ndarray
    joint_margin: float
    saturated_ticks: int
    torque_ratio: float
    correlation: np.ndarray

    @property
    def direction(self) -> tuple[float, float]:
        """Azimuth and elevation (degrees) of the outgoing ball."""
        v = self.outgoing
        return (
            float(np.degrees(np.arctan2(v[1], v[0]))),
            float(np.degrees(np.arctan2(v[2], np.hypot(v[0], v[1])))),
        )


def shape_correlation(
    t: np.ndarray, q: np.ndarray, t0: float, duration: float, teacher_t, teacher_q, n: int = 200
) -> np.ndarray:
    r"""Return the per-DOF Pearson correlation of ``q`` with the teacher's joint angles.

    Over ``[t0, t0 + duration]``, both resampled on the normalised time ``u in [0, 1]``:

    .. math::

        r_j = \frac{\sum_k (q_j(u_k) - \bar q_j)(q^T_j(u_k) - \bar q^T_j)}
        {\sqrt{\sum_k (q_j(u_k) - \bar q_j)^2 \sum_k (q^T_j(u_k) - \bar q^T_j)^2}}.
    """
    u = np.linspace(0.0, 1.0, n)
    tt = np.asarray(teacher_t, float)
    a = np.array([np.interp(t0 + u * duration, t, col) for col in q.T]).T
    b = np.array([np.interp(tt[0] + u * (tt[-1] - tt[0]), tt, col) for col in teacher_q.T]).T
    a = a - a.mean(axis=0)
    b = b - b.mean(axis=0)
    den = np.sqrt((a * a).sum(axis=0) * (b * b).sum(axis=0))
    return np.where(den > 0, (a * b).sum(axis=0) / np.where(den > 0, den, 1.0), np.nan)


def measure_trial(scene: TennisScene, plan: SwingPlan, log: ExecutionLog) -> TrialResult:
    """Read one trial's outcome from its log (see :class:`TrialResult`)."""
    model = scene.model
    ball_joint = model.joint("ball")
    qa = ball_joint.qposadr[0]
    ball = log.qpos[:, qa : qa + 3]
    racket = log.sites[RACKET_SITE]
    index = scene.swing_index
    q = log.q[:, index]
    hits = [c for c in log.contacts if c.involves("ball") and c.other("ball") == "racket"]
    t_plan = plan.t_contact
    planned = np.array(
        [np.interp(t_plan - plan.t_start, plan.trajectory.t, col) for col in plan.trajectory.y.T]
    )
    rc_plan, _ = scene.racket_pose(planned)
    rc_now = np.array([np.interp(t_plan, log.t, col) for col in racket.T])
    tracking = float(np.linalg.norm(rc_now - rc_plan))
    outgoing = np.full(3, np.nan)
    if hits:
        first = hits[0]
        qpos = np.array([np.interp(first.t, log.t, col) for col in log.qpos.T])
        rc, normal = scene.racket_pose(qpos[scene._adr])
        offset = first.position - rc
        contact_error = float(np.linalg.norm(offset - (offset @ normal) * normal))
        timing = float(first.t - t_plan)
        after = (first.t_end if first.t_end is not None else first.t) + 0.005
        k = int(np.searchsorted(log.t, after))
        if k + 1 < log.t.size:
            outgoing = (ball[k + 1] - ball[k]) / (log.t[k + 1] - log.t[k])
    else:
        window = np.abs(log.t - t_plan) < 0.15
        dist = np.linalg.norm(ball - racket, axis=1)
        contact_error = float(dist[window].min() if np.any(window) else dist.min())
        timing = float("nan")
    ids = [model.joint(j).id for j in SWING_JOINTS]
    lo, hi = model.jnt_range[ids, 0], model.jnt_range[ids, 1]
    margin = float(np.minimum(q - lo, hi - q).min())
    ratio = np.abs(log.torque) / scene.torque_limit
    saturated = int(np.sum(np.any(ratio >= 1.0 - 1e-9, axis=1)))
    corr = shape_correlation(
        log.t, q, plan.t_start, plan.duration, scene.demo.t, scene.demo.q_clean
    )
    return TrialResult(
        hit=bool(hits) and bool(np.isfinite(outgoing[0]) and outgoing[0] > 0.0),
        touched=bool(hits),
        contact_error=contact_error,
        timing_error=timing,
        tracking_error=tracking,
        outgoing=outgoing,
        joint_margin=margin,
        saturated_ticks=saturated,
        torque_ratio=float(ratio.max()),
        correlation=corr,
    )


@dataclass(frozen=True)
class DesignComparison:
    """Compare the two follow-through designs kinematically on one ball.

    See :mod:`dmpkit.experiments.tennis_swing`: joint-limit margin (rad), inverse-dynamics torque
    as a fraction of the limit, the largest jump of the planned acceleration between two
    samples (rad/s^2), and the largest difference of the joint velocities at contact from the
    teacher's, time-scaled (rad/s).
    """

    design: str
    joint_margin: float
    torque_ratio: float
    acceleration_jump: float
    contact_velocity_error: float


def compare_designs(scene: TennisScene, ball: BallState) -> list[DesignComparison]:
    """Both follow-through designs planned for ``ball`` and measured (no simulation)."""
    from dmpkit.experiments.tennis_swing import plan_chained

    crossing = predict_crossing(ball, scene.plane_x, radius=TENNIS_BALL_RADIUS)
    q_contact, _, _ = scene.contact_posture(
        crossing.position, bounds=scene.swing_bounds(crossing.t)
    )
    demo = scene.demo
    k = int(np.argmin(np.abs(demo.t - scene.swing.demo_contact)))
    qd_demo = np.gradient(demo.q_clean, demo.t, axis=0)[k]
    out = []
    for fn in (plan_via_point, plan_chained):
        plan = fn(scene.swing, q_contact, scene.t_start, crossing.t)
        check = check_plan(scene.model, plan, scene.hold)
        tr = plan.trajectory
        scale = (crossing.t - scene.t_start) / scene.swing.demo_contact
        j = int(np.argmin(np.abs(tr.t - (crossing.t - scene.t_start))))
        out.append(
            DesignComparison(
                plan.design,
                check.joint_margin,
                check.torque_ratio,
                float(np.abs(np.diff(tr.ydd, axis=0)).max()),
                float(np.abs(tr.yd[j] - qd_demo / scale).max()),
            )
        )
    return out


def launch_for(scene: TennisScene, dy: float, dz: float, speed: float) -> BallState:
    """Return the throw that crosses the hitting plane ``(dy, dz)`` from the teacher's contact."""
    b = scene.nominal_ball
    return launch_state([scene.plane_x, b[1] + dy, b[2] + dz], speed)

r"""Re-aiming the learned forehand: a joint goal from the contact point, a speed from the ball.

The forehand of Schaal (2006) [1]_ is one multi-joint discrete DMP learned from the teacher's
joint angles, re-aimed through its goal and temporal scaling [2]_. For a new
ball, inverse kinematics turns the racket-centre position at contact (with the teacher's racket
orientation there) into joint angles :math:`\mathbf q_c`; the movement must pass through them at
the contact time and then follow through. Two ways of doing this are provided and compared by
the tennis experiment:

* **one DMP with a via-point** (:func:`plan_via_point`): the DMP spans the whole demonstration,
  ready posture to the end of the follow-through, and its goal :math:`\mathbf g` is placed so
  that the movement passes through :math:`\mathbf q_c` at the contact time. The transformation
  system is linear in its goal, so for a fixed start, duration and forcing term the position at
  any time is affine in the goal,

  .. math::

      \mathbf y(t_c; \mathbf g) = \mathbf y(t_c; \mathbf g_0)
          + \mathbf H(t_c) \odot (\mathbf g - \mathbf g_0),

  with :math:`\mathbf H` the response to a unit goal step (one rollout), and the goal that puts
  the contact on :math:`\mathbf q_c` is solved for exactly, DOF by DOF;
* **two chained DMPs** (:func:`plan_chained`): one from the ready posture to the contact posture
  (learned from the demonstration up to the contact, its goal solved in the same way so that it
  is at :math:`\mathbf q_c` at the contact time) and one for the follow-through, started from the
  first one's state at the contact, its goal the teacher's end of the follow-through shifted by
  the same joint offset as the contact.

The duration follows from the timing: the swing starts at ``t_start`` and must reach the contact
at ``t_contact``; the teacher reached it after ``t_c^demo`` of a ``T^demo`` movement, so the
temporal scaling gives the duration :math:`T = T^{demo} (t_{contact} - t_{start}) / t_c^{demo}`.

Every plan is checked before it is executed: the joint goal must be reachable, and the whole
planned swing must stay within the joint limits and need no more than the torque limits (its
inverse dynamics); otherwise a ``ValueError`` names what is wrong.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (section 2.2, Fig. 3).
.. [2] A. J. Ijspeert, J. Nakanishi, H. Hoffmann, P. Pastor and S. Schaal, "Dynamical movement
   primitives: learning attractor models for motor behaviors," *Neural Computation* 25(2),
   2013, pp. 328-373 (goal and temporal scaling, section 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dmpkit._validation import positive_float, vector
from dmpkit.data.differentiation import differentiate
from dmpkit.data.trajectory import Trajectory
from dmpkit.experiments.tennis_teacher import RACKET_SITE, SWING_JOINTS, TeacherDemo
from dmpkit.primitives.discrete import DiscreteDMP
from dmpkit.robot.control import (
    actuated_joints,
    inverse_dynamics,
    inverse_dynamics_model,
    torque_limits,
)
from dmpkit.robot.ik import UnreachableTargetError, solve_ik

#: Rollout step (s) of the plans and their checks.
PLAN_DT = 0.002
#: Smallest goal response ``H(t_c)`` accepted by the via-point solve (below it the goal would
#: have to move many times further than the contact point).
MIN_RESPONSE = 0.05
#: Bandwidth of the smoother that differentiates the recorded joint angles (fraction of the
#: demonstration's duration: 13 ms for the 1.3 s forehand).
SMOOTHING = 0.01
#: Fraction of the nominal movement completed at the end of the demonstration. Schaal's 95 %
#: leaves the goal's pull only half complete at the contact (65 % of the swing), so a via-point
#: there would need the goal moved twice as far as the contact; at 99.9 % it is 93 % complete.
CONVERGENCE = 0.999


@dataclass(frozen=True)
class SwingModel:
    """The learned forehand: the DMP(s) and the teacher's timing.

    Attributes
    ----------
    dmp : DiscreteDMP
        The whole swing, ready posture to the end of the follow-through.
    approach, follow : DiscreteDMP
        The two chained parts, split at the contact.
    demo_duration, demo_contact : float
        Duration of the demonstration and time of its contact (s).
    ready, contact, finish : arrays (10,)
        Teacher's postures at the start, the contact and the end (noise-free).
    """

    dmp: DiscreteDMP
    approach: DiscreteDMP
    follow: DiscreteDMP
    demo_duration: float
    demo_contact: float
    ready: np.ndarray
    contact: np.ndarray
    finish: np.ndarray


def learn_swing(
    demo: TeacherDemo,
    *,
    n_basis: int = 50,
    bandwidth: float = SMOOTHING,
    convergence: float = CONVERGENCE,
) -> SwingModel:
    """Fit the forehand DMP to the teacher's recorded joint angles, and the two chained parts.

    The recorded angles are differentiated once for all three fits with the Whittaker smoother
    of bandwidth ``bandwidth`` (a fraction of the demonstration's duration), wide enough that
    the sensor noise does not reach the accelerations the DMP learns. The fits weigh those
    accelerations against the noisy angles by generalised cross-validation
    (``forcing_weight="gcv"``): with the fixed default weight the kernels follow the noise of
    the angles, and the follow-through (91 samples) replayed with accelerations up to six times
    the smoothed demonstration's.
    """
    if not isinstance(demo, TeacherDemo):
        raise TypeError(f"demo must be a TeacherDemo, got {type(demo).__name__}")
    k = int(np.argmin(np.abs(demo.t - demo.contact_time)))
    t, q = demo.t, demo.q
    qd, qdd = differentiate(t, q, "whittaker", bandwidth=positive_float(bandwidth, "bandwidth"))
    options = {"convergence": convergence, "forcing_weight": "gcv"}
    dmp = DiscreteDMP(n_basis, **options).fit(t, q, qd, qdd)
    approach = DiscreteDMP(n_basis, hold=0.0, **options).fit(
        t[: k + 1], q[: k + 1], qd[: k + 1], qdd[: k + 1]
    )
    follow = DiscreteDMP(n_basis, **options).fit(t[k:] - t[k], q[k:], qd[k:], qdd[k:])
    return SwingModel(
        dmp=dmp,
        approach=approach,
        follow=follow,
        demo_duration=demo.duration,
        demo_contact=float(t[k]),
        ready=demo.q_clean[0].copy(),
        contact=demo.q_clean[k].copy(),
        finish=demo.q_clean[-1].copy(),
    )


@dataclass(frozen=True)
class SwingPlan:
    """A swing ready to execute.

    Attributes
    ----------
    design : str
        ``"via-point"`` (one DMP) or ``"chained"`` (two DMPs), or ``"demo"`` (the teacher's
        swing unchanged).
    t_start, t_contact : float
        Start of the swing and planned contact (s, simulation clock).
    q_contact : array (10,)
        Joint goal at the contact (IK of the racket target).
    goals, durations : tuple of arrays / floats
        Goal and duration of each DMP, in order of execution.
    trajectory : Trajectory
        The planned joint trajectory from ``t_start`` (times relative to ``t_start``).
    """

    design: str
    t_start: float
    t_contact: float
    q_contact: np.ndarray
    goals: tuple
    durations: tuple
    trajectory: Trajectory

    @property
    def duration(self) -> float:
        """Total duration of the plan (s)."""
        return float(sum(self.durations))

    def contact_error(self) -> np.ndarray:
        """Planned minus wanted joint angles at the contact time (rad)."""
        tr = self.trajectory
        t = self.t_contact - self.t_start
        return np.array([np.interp(t, tr.t, col) for col in tr.y.T]) - self.q_contact


def _rollout_until(dmp: DiscreteDMP, start, goal, duration, t_end, start_velocity=None):
    n = max(int(np.ceil(t_end / PLAN_DT)), 1)
    return dmp.rollout(
        start=start,
        start_velocity=np.zeros(start.size) if start_velocity is None else start_velocity,
        goal=goal,
        duration=duration,
        dt=t_end / n,
        t_end=t_end,
    )


def via_point_goal(
    dmp: DiscreteDMP, start, duration: float, t_via: float, q_via, start_velocity=None
) -> np.ndarray:
    """Return the goal that makes ``dmp`` pass ``q_via`` at ``t_via``.

    The DMP starts at ``start`` and lasts ``duration``; the goal comes from the goal's affine action
    on the rollout (see the module notes).

    Raises
    ------
    ValueError
        If the goal has (almost) no effect on the position at ``t_via``.
    """
    g0 = dmp.goal_.copy()
    base = _rollout_until(dmp, start, g0, duration, t_via, start_velocity).y[-1]
    unit = _rollout_until(dmp, start, g0 + 1.0, duration, t_via, start_velocity).y[-1]
    response = unit - base
    if np.any(response < MIN_RESPONSE):
        raise ValueError(
            f"t_via: at {t_via:.3f} s of a {duration:.3f} s movement the goal moves the position "
            f"by only {response.min():.3f} per unit, too little to place a via-point"
        )
    return g0 + (q_via - base) / response


def contact_bounds(
    model: SwingModel,
    t_start: float,
    t_contact: float,
    lower,
    upper,
    *,
    clearance: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Return the contact postures whose via-point swing stays within the joint limits.

    With the goal placed by :func:`via_point_goal`, the planned swing is

    .. math::

        \mathbf y(t) = \mathbf y_0(t) + \mathbf r(t) \odot (\mathbf q_c - \mathbf y_0(t_c)),
        \qquad \mathbf r(t) = \mathbf H(t) / \mathbf H(t_c),

    (:math:`\mathbf y_0` the swing with the teacher's goal), so
    :math:`l + c \le \mathbf y(t) \le u - c` for all :math:`t` is an interval of
    :math:`\mathbf q_c` for each joint. Returns its bounds ``(low, high)``; a joint whose
    interval is empty has ``low > high``.

    Parameters
    ----------
    model : SwingModel
    t_start, t_contact : float
        Start of the swing and contact time (s).
    lower, upper : arrays (10,)
        Joint limits.
    clearance : float
        Distance (rad) the planned swing keeps from every limit.
    """
    scale = swing_timing(model, t_start, t_contact)
    duration = model.demo_duration * scale
    t_via = t_contact - t_start
    dmp, start = model.dmp, model.ready
    n = start.size
    lower = vector(lower, "lower", n) + positive_float(clearance, "clearance", allow_zero=True)
    upper = vector(upper, "upper", n) - clearance
    base = _rollout_until(dmp, start, dmp.goal_, duration, duration)
    unit = _rollout_until(dmp, start, dmp.goal_ + 1.0, duration, duration)
    response = unit.y - base.y
    at = np.array([np.interp(t_via, base.t, col) for col in response.T])
    y_via = np.array([np.interp(t_via, base.t, col) for col in base.y.T])
    if np.any(at < MIN_RESPONSE):
        raise ValueError(
            f"t_contact: at {t_via:.3f} s of a {duration:.3f} s swing the goal moves the "
            f"position by only {at.min():.3f} per unit, too little to place a via-point"
        )
    ratio = response / at
    low = np.full(n, -np.inf)
    high = np.full(n, np.inf)
    for j in range(n):
        r, y = ratio[:, j], base.y[:, j]
        pos, neg, flat = r > 1e-9, r < -1e-9, np.abs(r) <= 1e-9
        if np.any(flat & ((y < lower[j]) | (y > upper[j]))):
            low[j], high[j] = np.inf, -np.inf
            continue
        if np.any(pos):
            low[j] = max(low[j], np.max((lower[j] - y[pos]) / r[pos]))
            high[j] = min(high[j], np.min((upper[j] - y[pos]) / r[pos]))
        if np.any(neg):
            low[j] = max(low[j], np.max((upper[j] - y[neg]) / r[neg]))
            high[j] = min(high[j], np.min((lower[j] - y[neg]) / r[neg]))
    return y_via + low, y_via + high


def swing_timing(model: SwingModel, t_start: float, t_contact: float) -> float:
    """Return the time scale ``T / T^demo`` that puts the contact at ``t_contact``.

    For a swing started at ``t_start``.
    """
    t_start = float(t_start)
    t_contact = float(t_contact)
    if not np.isfinite(t_start) or not np.isfinite(t_contact):
        raise ValueError("t_start and t_contact must be finite")
    if t_contact <= t_start:
        raise ValueError(
            f"t_contact: the ball reaches the hitting zone at {t_contact:.3f} s, not after the "
            f"swing's start at {t_start:.3f} s"
        )
    return (t_contact - t_start) / model.demo_contact


def plan_via_point(
    model: SwingModel, q_contact, t_start: float, t_contact: float
) -> SwingPlan:
    """One DMP over the whole swing, its goal placed so it passes ``q_contact`` at contact."""
    q_contact = vector(q_contact, "q_contact", model.ready.size)
    scale = swing_timing(model, t_start, t_contact)
    duration = model.demo_duration * scale
    t_via = t_contact - t_start
    goal = via_point_goal(model.dmp, model.ready, duration, t_via, q_contact)
    traj = _rollout_until(model.dmp, model.ready, goal, duration, duration)
    return SwingPlan("via-point", t_start, t_contact, q_contact, (goal,), (duration,), traj)


def plan_chained(
    model: SwingModel, q_contact, t_start: float, t_contact: float
) -> SwingPlan:
    """Two DMPs: the approach to ``q_contact`` at contact, then the follow-through from there."""
    q_contact = vector(q_contact, "q_contact", model.ready.size)
    scale = swing_timing(model, t_start, t_contact)
    d1 = t_contact - t_start
    d2 = (model.demo_duration - model.demo_contact) * scale
    g1 = via_point_goal(model.approach, model.ready, d1, d1, q_contact)
    first = _rollout_until(model.approach, model.ready, g1, d1, d1)
    g2 = model.finish + (q_contact - model.contact)
    second = _rollout_until(model.follow, first.y[-1], g2, d2, d2, start_velocity=first.yd[-1])
    traj = Trajectory(
        np.concatenate([first.t, first.t[-1] + second.t[1:]]),
        np.vstack([first.y, second.y[1:]]),
        np.vstack([first.yd, second.yd[1:]]),
        np.vstack([first.ydd, second.ydd[1:]]),
    )
    return SwingPlan("chained", t_start, t_contact, q_contact, (g1, g2), (d1, d2), traj)


def plan_demo(model: SwingModel, t_start: float) -> SwingPlan:
    """Return the teacher's swing as learned, unchanged (goal and duration of the demonstration)."""
    d = model.demo_duration
    traj = _rollout_until(model.dmp, model.ready, model.dmp.goal_, d, d)
    k = int(np.argmin(np.abs(traj.t - model.demo_contact)))
    return SwingPlan(
        "demo", t_start, t_start + model.demo_contact, traj.y[k].copy(), (model.dmp.goal_,),
        (d,), traj,
    )


def contact_posture(
    mj_model: mujoco.MjModel, target, quat, q_rest, *, tolerance: float = 0.002
) -> np.ndarray:
    """Return the joint angles (:data:`SWING_JOINTS`) that put the racket centre at ``target``.

    With the orientation ``quat``, the redundancy pulled towards ``q_rest`` (the teacher's contact).

    Raises
    ------
    UnreachableTargetError
        (a ``ValueError``) If the racket cannot reach ``target`` to ``tolerance`` (m) with that
        orientation; the message gives the closest point.
    """
    target = vector(target, "target", 3)
    data = mujoco.MjData(mj_model)
    if mj_model.nkey > 0:
        mujoco.mj_resetDataKeyframe(mj_model, data, 0)
    result = solve_ik(
        mj_model, RACKET_SITE, target, quat, joints=SWING_JOINTS, q0=q_rest, rest=q_rest,
        reach_tolerance=positive_float(tolerance, "tolerance"), orientation_tolerance=0.05,
        data=data,
    )
    if not result.reachable:
        raise UnreachableTargetError(target, result)
    return result.q


@dataclass(frozen=True)
class PlanCheck:
    """Limits of a planned swing.

    The smallest distance to a joint limit (rad, negative when outside) and the largest
    inverse-dynamics torque as a fraction of the limit.
    """

    joint_margin: float
    torque_ratio: float
    worst_joint: str
    worst_torque_joint: str


def check_plan(mj_model: mujoco.MjModel, plan: SwingPlan, hold: np.ndarray) -> PlanCheck:
    """Return the joint-limit margin and inverse-dynamics torque of a planned swing.

    The joints outside the swing are held at ``hold`` (the full controller vector of
    :func:`actuated_joints`).
    """
    joints = actuated_joints(mj_model)
    index = joints.subset(SWING_JOINTS)
    ids = [mj_model.joint(j).id for j in SWING_JOINTS]
    lo, hi = mj_model.jnt_range[ids, 0], mj_model.jnt_range[ids, 1]
    tr = plan.trajectory
    margin = np.minimum(tr.y - lo, hi - tr.y).min(axis=0)
    inv_model = inverse_dynamics_model(mj_model)
    inv = mujoco.MjData(inv_model)
    limit = torque_limits(mj_model, joints)
    q = np.tile(hold, (tr.n_samples, 1))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    q[:, index], qd[:, index], qdd[:, index] = tr.y, tr.yd, tr.ydd
    ratio = np.zeros(joints.size)
    for k in range(tr.n_samples):
        tau = inverse_dynamics(inv_model, inv, joints, q[k], qd[k], qdd[k])
        ratio = np.maximum(ratio, np.abs(tau) / limit)
    return PlanCheck(
        joint_margin=float(margin.min()),
        torque_ratio=float(ratio.max()),
        worst_joint=SWING_JOINTS[int(np.argmin(margin))],
        worst_torque_joint=joints.names[int(np.argmax(ratio))],
    )


def validate_plan(
    check: PlanCheck, *, torque_headroom: float = 0.9, clearance: float = 0.0
) -> None:
    """Raise a ``ValueError`` naming the problem if a plan is unsafe.

    Unsafe: it comes closer than ``clearance`` (rad) to a joint limit or needs more than
    ``torque_headroom`` of a torque limit.
    """
    if check.joint_margin < clearance:
        raise ValueError(
            f"contact point: the swing to it would come {check.joint_margin:.3f} rad from the "
            f"limit of joint {check.worst_joint!r} (at least {clearance:.3f} rad required)"
        )
    if check.torque_ratio > torque_headroom:
        raise ValueError(
            f"contact point: the swing to it would need {100 * check.torque_ratio:.0f} % of the "
            f"torque limit of joint {check.worst_torque_joint!r} (at most "
            f"{100 * torque_headroom:.0f} % allowed): the ball arrives too soon for this swing"
        )

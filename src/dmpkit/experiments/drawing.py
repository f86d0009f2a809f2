"""3-D drawing from joint-space oscillations: the 2/3 power law and apparent planarity.

The paper's robot drew ellipses and figure 8s with nothing but oscillations of its joints, and
its fingertip showed the same "invariants" as human drawing: the two-thirds power law for small
patterns, its breakdown (two branches of ``v`` against ``R^{1/3}``) for large ones, and figure 8s
that look piecewise planar. This module repeats that on the simulated 7-DOF arm:

1. a requested pattern (an ellipse or a figure 8 in a plane in front of the arm) is turned once,
   offline, into joint oscillations ``q_j(t) = c_j + a_j cos(m_j w t) + b_j sin(m_j w t)``, each
   joint a pure sinusoid at the pattern's frequency (``m_j = 1``) or, for the figure 8's
   horizontal stroke, at twice it (``m_j = 2``): amplitudes, phases and midpoints are the least
   squares fit of the fingertip's path to the pattern (:func:`design_oscillation`);
2. a rhythmic DMP learns those oscillations in joint space (:func:`joint_dmp`) and drives the arm
   in MuJoCo through computed torque at 420 Hz, which records the fingertip (:func:`draw`);
3. :mod:`dmpkit.experiments.power_law` measures the law and the lobes' planes.

It also shows the sequencing of point-to-point movements (:class:`dmpkit.primitives.sequence.
Sequence`) on the same arm: reaches through several targets, each starting from the state the
last one left.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (section 3.2, Figs. 5 and 6).
.. [2] S. Schaal and D. Sternad, "Origins and violations of the 2/3 power law in rhythmic
   three-dimensional arm movements," *Experimental Brain Research* 136, 2001, pp. 60-72.
.. [3] A. J. Ijspeert, J. Nakanishi, H. Hoffmann, P. Pastor and S. Schaal, "Dynamical movement
   primitives: learning attractor models for motor behaviors," *Neural Computation* 25, 2013,
   pp. 328-373.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import least_squares

from dmpkit._validation import choice, positive_float, positive_int
from dmpkit.experiments.power_law import PowerLawAnalysis, fit_plane
from dmpkit.primitives.rhythmic import RhythmicDMP
from dmpkit.primitives.sequence import Segment, Sequence
from dmpkit.primitives.superposition import point_to_point_dmp
from dmpkit.robot.control import CONTROL_RATE, ComputedTorqueController
from dmpkit.robot.ik import solve_ik
from dmpkit.robot.loop import ExecutionLog, ExecutionLoop
from dmpkit.robot.models import ARM_HOME, arm_model

KINDS = ("ellipse", "figure8")
PLANES = ("frontal", "oblique")
#: The joints that oscillate; the wrist holds its posture (drawing with the arm, as the paper's
#: subjects did).
DRAWING_JOINTS = ("shoulder_flex", "shoulder_abd", "humeral_rot", "elbow")
#: Centre of every pattern (m, world frame): in front of the right shoulder, at chest height.
PATTERN_CENTRE = (0.40, -0.12, 1.00)
#: Angle (deg) of the oblique plane about the vertical, from the frontal plane.
OBLIQUE_ANGLE = 45.0
SITE = "fingertip"


@dataclass(frozen=True)
class DrawingPattern:
    """A requested fingertip pattern in a plane in front of the arm.

    Parameters
    ----------
    kind : {"ellipse", "figure8"}
        An ellipse ``u = W/2 cos phi, v = H/2 sin phi``, or an upright figure 8
        ``u = W/2 sin 2 phi, v = H/2 sin phi`` (two lobes, one above the other, node at the
        centre), with ``phi = 2 pi f t``.
    width, height : float
        Extents (m) along the plane's horizontal axis ``u`` and its vertical axis ``v``.
    plane : {"frontal", "oblique"}
        The frontal plane (normal along ``x``, the arm's forward direction) or that plane
        turned by :data:`OBLIQUE_ANGLE` about the vertical.
    frequency : float
        Cycles per second.
    centre : tuple of 3 floats
        Centre of the pattern in the world frame (m).
    """

    kind: str
    width: float
    height: float
    plane: str = "frontal"
    frequency: float = 1.0
    centre: tuple[float, float, float] = PATTERN_CENTRE

    def __post_init__(self) -> None:
        choice(self.kind, "kind", KINDS)
        choice(self.plane, "plane", PLANES)
        positive_float(self.width, "width")
        positive_float(self.height, "height")
        positive_float(self.frequency, "frequency")
        if np.shape(self.centre) != (3,):
            raise ValueError(f"centre must have 3 entries, got {self.centre!r}")

    @property
    def period(self) -> float:
        return 1.0 / self.frequency

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors ``u`` (horizontal) and ``v`` (vertical) of the pattern's plane."""
        a = np.radians(OBLIQUE_ANGLE if self.plane == "oblique" else 0.0)
        return np.array([np.sin(a), np.cos(a), 0.0]), np.array([0.0, 0.0, 1.0])

    def normal(self) -> np.ndarray:
        u, v = self.axes()
        return np.cross(u, v)

    def points(self, phase: np.ndarray) -> np.ndarray:
        """Fingertip targets (N, 3) at the pattern phases ``phase`` (rad)."""
        phase = np.asarray(phase, float)
        u, v = self.axes()
        if self.kind == "ellipse":
            a, b = 0.5 * self.width * np.cos(phase), 0.5 * self.height * np.sin(phase)
        else:
            a, b = 0.5 * self.width * np.sin(2.0 * phase), 0.5 * self.height * np.sin(phase)
        return np.asarray(self.centre) + a[:, None] * u + b[:, None] * v


@dataclass(frozen=True)
class JointOscillation:
    """Joint sinusoids ``q_j(t) = c_j + a_j cos(m_j w t) + b_j sin(m_j w t)``.

    Attributes
    ----------
    joints : tuple of str
    midpoint, cos, sin : arrays (n,)
        ``c_j``, ``a_j``, ``b_j`` (rad).
    ratios : array (n,) of int
        Frequency multipliers ``m_j`` (1 or 2).
    frequency : float
        ``w / 2 pi`` (Hz).
    rest : dict of str to float
        Posture of the joints that do not oscillate.
    path_error : float
        RMS distance (m) between the fingertip's kinematic path and the requested pattern.
    """

    joints: tuple[str, ...]
    midpoint: np.ndarray
    cos: np.ndarray
    sin: np.ndarray
    ratios: np.ndarray
    frequency: float
    rest: dict
    path_error: float

    @property
    def amplitude(self) -> np.ndarray:
        """Amplitude ``sqrt(a^2 + b^2)`` of each joint (rad)."""
        return np.hypot(self.cos, self.sin)

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations (T, n) at times ``t``."""
        w = 2.0 * np.pi * self.frequency * self.ratios
        arg = np.asarray(t, float)[:, None] * w
        c, s = np.cos(arg), np.sin(arg)
        q = self.midpoint + self.cos * c + self.sin * s
        qd = w * (self.sin * c - self.cos * s)
        qdd = -(w**2) * (self.cos * c + self.sin * s)
        return q, qd, qdd


class _Kinematics:
    """Fingertip position and Jacobian of the arm on scratch data."""

    def __init__(self, model: mujoco.MjModel, joints, rest: dict) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        if model.nkey > 0:
            mujoco.mj_resetDataKeyframe(model, self.data, 0)
        for name, value in rest.items():
            self.data.qpos[model.joint(name).qposadr[0]] = value
        self.qadr = np.array([model.joint(j).qposadr[0] for j in joints])
        self.dadr = np.array([model.joint(j).dofadr[0] for j in joints])
        self.sid = model.site(SITE).id
        self._jac = np.zeros((3, model.nv))

    def position(self, q: np.ndarray) -> np.ndarray:
        self.data.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.site_xpos[self.sid].copy()

    def jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = self.position(q)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_jacSite(self.model, self.data, self._jac, None, self.sid)
        return p, self._jac[:, self.dadr].copy()


def design_oscillation(
    pattern: DrawingPattern,
    *,
    model: mujoco.MjModel | None = None,
    joints=DRAWING_JOINTS,
    n_samples: int = 64,
    regularisation: float = 1e-6,
) -> JointOscillation:
    """Find, once and offline, the joint sinusoids whose fingertip draws ``pattern``.

    The midpoint posture ``q_c`` puts the fingertip at the pattern's centre (damped least squares
    from the model's home posture). The first guess of the oscillation maps the pattern through
    the pseudo-inverse of the fingertip Jacobian ``J`` at ``q_c``,
    ``dq(t) = J^+ (p(t) - p_c)``; for a figure 8 each joint keeps only the harmonic (``w`` or
    ``2 w``) in which its guess is larger, so every joint is a pure sinusoid. Midpoints,
    amplitudes and phases are then refined by nonlinear least squares on the fingertip's path,

    .. math::

        \\min_{c, a, b} \\sum_k \\lVert \\mathrm{FK}(q(\\phi_k)) - p(\\phi_k) \\rVert^2
        + \\lambda \\lVert (c - q_c, a, b) \\rVert^2 ,

    with ``lambda`` (``regularisation``, m^2 / rad^2) choosing among the redundant solutions.

    Returns
    -------
    JointOscillation
    """
    if not isinstance(pattern, DrawingPattern):
        raise TypeError(f"pattern must be a DrawingPattern, got {type(pattern).__name__}")
    model = arm_model() if model is None else model
    n_samples = positive_int(n_samples, "n_samples", minimum=16)
    lam = positive_float(regularisation, "regularisation", allow_zero=True)
    joints = tuple(joints)
    rest = {k: v for k, v in ARM_HOME.items() if k not in joints}
    kin = _Kinematics(model, joints, rest)
    n = len(joints)
    home = np.array([ARM_HOME.get(j, 0.0) for j in joints])
    lo = np.array([model.joint(j).range[0] for j in joints])
    hi = np.array([model.joint(j).range[1] for j in joints])
    centre = np.asarray(pattern.centre, float)

    def centre_residual(q):
        return np.concatenate([kin.position(q) - centre, np.sqrt(1e-4) * (q - home)])

    qc = least_squares(centre_residual, home, bounds=(lo, hi)).x
    phase = 2.0 * np.pi * np.arange(n_samples) / n_samples
    target = pattern.points(phase)
    _, jac = kin.jacobian(qc)
    guess = np.linalg.pinv(jac) @ (target - centre).T  # (n, N)
    ratios = np.ones(n, dtype=int)
    if pattern.kind == "figure8":
        one = np.abs(guess @ np.exp(1j * phase)) / n_samples
        two = np.abs(guess @ np.exp(2j * phase)) / n_samples
        ratios = np.where(two > one, 2, 1)
    basis_c = np.cos(np.outer(phase, ratios))  # (N, n)
    basis_s = np.sin(np.outer(phase, ratios))
    a0 = 2.0 * np.mean(guess.T * basis_c, axis=0)
    b0 = 2.0 * np.mean(guess.T * basis_s, axis=0)
    root = np.sqrt(lam)

    def unpack(x):
        return x[:n], x[n : 2 * n], x[2 * n :]

    def residual(x):
        c, a, b = unpack(x)
        q = c + a * basis_c + b * basis_s
        path = np.array([kin.position(qk) for qk in q]) - target
        return np.concatenate([path.ravel(), root * (c - qc), root * a, root * b])

    def jacobian(x):
        c, a, b = unpack(x)
        q = c + a * basis_c + b * basis_s
        rows = np.zeros((3 * n_samples + 3 * n, 3 * n))
        for k, qk in enumerate(q):
            _, jk = kin.jacobian(qk)
            rows[3 * k : 3 * k + 3, :n] = jk
            rows[3 * k : 3 * k + 3, n : 2 * n] = jk * basis_c[k]
            rows[3 * k : 3 * k + 3, 2 * n :] = jk * basis_s[k]
        rows[3 * n_samples :, :] = root * np.eye(3 * n)
        return rows

    fit = least_squares(residual, np.concatenate([qc, a0, b0]), jac=jacobian, xtol=1e-12)
    c, a, b = unpack(fit.x)
    path = residual(fit.x)[: 3 * n_samples].reshape(n_samples, 3)
    osc = JointOscillation(
        joints, c, a, b, ratios, pattern.frequency, rest,
        float(np.sqrt(np.mean(np.sum(path**2, axis=1)))),
    )
    reach_lo, reach_hi = c - osc.amplitude, c + osc.amplitude
    if np.any(reach_lo < lo) or np.any(reach_hi > hi):
        bad = [j for j, l_, h_, a_, b_ in zip(joints, lo, hi, reach_lo, reach_hi, strict=True)
               if a_ < l_ or b_ > h_]
        raise ValueError(f"pattern: the oscillation leaves the range of joints {bad}")
    return osc


def joint_dmp(oscillation: JointOscillation, *, n_basis: int = 50) -> RhythmicDMP:
    """A rhythmic DMP in joint space learned from one period of the oscillation.

    Joints at twice the pattern's frequency get the frequency ratio 2 on the shared phase.
    """
    period = 1.0 / oscillation.frequency
    t = np.linspace(0.0, 2.0 * period, 2 * 420 + 1)
    q, qd, qdd = oscillation.at(t)
    dmp = RhythmicDMP(n_basis, frequency_ratios=[int(m) for m in oscillation.ratios])
    return dmp.fit(t, q, qd, qdd, period=period)


def draw(
    oscillation: JointOscillation,
    *,
    cycles: int = 4,
    n_basis: int = 50,
    model: mujoco.MjModel | None = None,
) -> ExecutionLog:
    """Drive the arm with the joint-space DMP of ``oscillation`` for ``cycles`` periods.

    The arm starts on the DMP's limit cycle (posture and velocity of phase 0); the computed-torque
    controller runs at 420 Hz and the log holds the fingertip at every tick.
    """
    cycles = positive_int(cycles, "cycles")
    model = arm_model() if model is None else model
    dmp = joint_dmp(oscillation, n_basis=n_basis)
    runner = dmp.start()
    loop = ExecutionLoop(model, ComputedTorqueController(model), sites=[SITE])
    if oscillation.rest:
        loop.set_state(list(oscillation.rest.values()), joints=list(oscillation.rest))
    loop.start_from(runner, oscillation.joints)
    loop.bind(runner, oscillation.joints)
    return loop.run(cycles / oscillation.frequency)


# ---------------------------------------------------------------------- the conditions

#: Major axes (m, along the plane's horizontal) of the small, medium and large ellipses.
ELLIPSE_SIZES = (("small", 0.07), ("medium", 0.20), ("large", 0.50))
#: Minor over major axis of every ellipse.
ELLIPSE_ASPECT = 0.5
#: Height (m) of every figure 8 and its width/height ratios.
FIGURE8_HEIGHT = 0.30
FIGURE8_RATIOS = (("small", 0.25), ("medium", 0.5), ("large", 1.0))


def drawing_model() -> mujoco.MjModel:
    """The 7-DOF arm with a physics step of half the 420 Hz controller period, so the ticks
    (and the fingertip samples) are exactly uniform at 420 Hz."""
    return arm_model(timestep=0.5 / CONTROL_RATE)


def ellipse(size: float, plane: str, frequency: float = 1.0) -> DrawingPattern:
    """An ellipse of major axis ``size`` (horizontal) and minor axis ``ELLIPSE_ASPECT size``."""
    return DrawingPattern("ellipse", size, ELLIPSE_ASPECT * size, plane, frequency)


def figure8(ratio: float, frequency: float = 1.0) -> DrawingPattern:
    """A frontal figure 8 of height :data:`FIGURE8_HEIGHT` and width ``ratio`` times that."""
    return DrawingPattern("figure8", ratio * FIGURE8_HEIGHT, FIGURE8_HEIGHT, "frontal", frequency)


def harmonic_trace(
    pattern: DrawingPattern, cycles: int, rate: float = CONTROL_RATE
) -> tuple[np.ndarray, np.ndarray]:
    """The pattern drawn by an ideal harmonic Cartesian generator, sampled at ``rate``.

    For an ellipse ``u = a cos wt, v = b sin wt`` the law is exact:
    ``v = w (a b)^{1/3} R^{1/3}`` (so ``beta = 1/3`` and ``k = w (ab)^{1/3}``).
    """
    cycles = positive_int(cycles, "cycles")
    rate = positive_float(rate, "rate")
    t = np.arange(int(round(cycles * pattern.period * rate)) + 1) / rate
    return t, pattern.points(2.0 * np.pi * pattern.frequency * t)


@dataclass
class DrawingTrial:
    """One pattern drawn by the arm.

    Attributes
    ----------
    label : str
        Size or ratio name ("small", "medium", "large").
    pattern : DrawingPattern
    oscillation : JointOscillation
    t, fingertip : arrays
        The analysed cycles (the first cycle, the approach to the orbit, is dropped).
    log : ExecutionLog
    """

    label: str
    pattern: DrawingPattern
    oscillation: JointOscillation
    t: np.ndarray
    fingertip: np.ndarray
    log: ExecutionLog

    @property
    def phase(self) -> np.ndarray:
        """The pattern's phase ``2 pi f t`` (mod 2 pi) at each analysed sample."""
        return np.mod(2.0 * np.pi * self.pattern.frequency * self.t, 2.0 * np.pi)


def run_trial(
    label: str,
    pattern: DrawingPattern,
    *,
    cycles: int,
    model: mujoco.MjModel | None = None,
) -> DrawingTrial:
    """Design, learn and draw ``pattern``; keep all cycles but the first."""
    cycles = positive_int(cycles, "cycles", minimum=2)
    model = drawing_model() if model is None else model
    osc = design_oscillation(pattern, model=model)
    log = draw(osc, cycles=cycles, model=model)
    keep = log.t >= pattern.period - 1e-9
    return DrawingTrial(label, pattern, osc, log.t[keep], log.sites[SITE][keep], log)


def branch_gain_difference(analysis: PowerLawAnalysis, phase: np.ndarray) -> float:
    """How far apart the two halves of an ellipse lie in ``v`` against ``R^{1/3}``.

    The cycle is split in halves at the two ends of the major axis (``phi = 0, pi``) and again
    at the ends of the minor axis (``phi = pi/2, 3 pi/2``); for each split the gain
    ``k_0 = sum v R^{1/3} / sum R^{2/3}`` is fitted to each half through the origin. Returns
    the larger relative difference ``|k_a / k_b - 1|`` of the two splits: 0 on the single line
    of the law, large where the plot shows two branches.
    """
    kin, used = analysis.kinematics, analysis.used
    v, x = kin.speed[used], np.cbrt(kin.radius[used])
    ph = phase[used]
    out = 0.0
    for shift in (0.0, 0.5 * np.pi):
        half = np.mod(ph - shift, 2.0 * np.pi) < np.pi
        ka = float(v[half] @ x[half] / (x[half] @ x[half]))
        kb = float(v[~half] @ x[~half] / (x[~half] @ x[~half]))
        out = max(out, abs(ka / kb - 1.0))
    return out


def half_flatness(trial: DrawingTrial, shift: float) -> float:
    """Mean flatness of the two half-cycles ``[shift, shift + pi)`` and the rest of every
    cycle of a figure 8 (the lobes for ``shift = 0``; halves that cross the node for
    ``shift = pi / 2``)."""
    period = trial.pattern.period
    cycle = np.floor((trial.t - trial.t[0]) / period + 1e-9).astype(int)
    half = np.mod(trial.phase - shift, 2.0 * np.pi) < np.pi
    values = []
    for c in np.unique(cycle):
        if np.sum(cycle == c) < 0.9 * period * CONTROL_RATE:
            continue
        for side in (half, ~half):
            values.append(fit_plane(trial.fingertip[(cycle == c) & side]).flatness)
    return float(np.mean(values))


# ---------------------------------------------------------------------- sequencing

#: Reach targets (m) relative to :data:`PATTERN_CENTRE`: five reaches, four joins.
REACH_TARGETS = (
    (0.00, 0.10, 0.08),
    (0.05, -0.12, 0.05),
    (-0.05, -0.10, -0.10),
    (0.05, 0.12, -0.08),
    (0.00, 0.00, 0.00),
)


@dataclass
class SequenceTrial:
    """A sequence of reaches executed on the arm.

    Attributes
    ----------
    name : str
    sequence : Sequence
    targets : array (n, 3)
        Fingertip targets.
    goals : array (n, 4)
        Their joint-space goals (inverse kinematics).
    join_times : array (n - 1,)
        When each movement after the first started.
    log : ExecutionLog
    """

    name: str
    sequence: Sequence
    targets: np.ndarray
    goals: np.ndarray
    join_times: np.ndarray
    log: ExecutionLog


def reach_goals(model: mujoco.MjModel, targets: np.ndarray) -> np.ndarray:
    """Joint goals of :data:`DRAWING_JOINTS` that put the fingertip on each target (the wrist
    at the home posture), each solved from the previous goal."""
    home = np.array([ARM_HOME.get(j, 0.0) for j in DRAWING_JOINTS])
    scratch = mujoco.MjData(model)
    if model.nkey > 0:
        mujoco.mj_resetDataKeyframe(model, scratch, 0)
    goals, q0 = [], home
    for target in targets:
        result = solve_ik(
            model, SITE, target, joints=DRAWING_JOINTS, q0=q0, rest=home, data=scratch
        )
        if not result.reachable:
            raise ValueError(f"targets: {np.round(target, 3)} is out of the arm's reach")
        goals.append(result.q)
        q0 = result.q
    return np.array(goals)


def run_sequence(
    name: str,
    *,
    overlap: float,
    blend: float,
    duration: float = 0.8,
    hold: float = 0.6,
    model: mujoco.MjModel | None = None,
) -> SequenceTrial:
    """Reach through :data:`REACH_TARGETS` with a :class:`Sequence` of joint-space discrete
    DMPs (minimum-jerk shaped, :func:`~dmpkit.primitives.superposition.point_to_point_dmp`),
    driven through computed torque from the home posture."""
    model = drawing_model() if model is None else model
    targets = np.asarray(PATTERN_CENTRE) + np.array(REACH_TARGETS)
    goals = reach_goals(model, targets)
    dmp = point_to_point_dmp(len(DRAWING_JOINTS))
    sequence = Sequence(
        [Segment(dmp, g, duration) for g in goals], overlap=overlap, blend=blend
    )
    loop = ExecutionLoop(model, ComputedTorqueController(model), sites=[SITE])
    runner = sequence.start(loop.q[loop.joint_index(DRAWING_JOINTS)])
    loop.bind(runner, DRAWING_JOINTS)
    log = loop.run(sequence.duration + hold)
    return SequenceTrial(name, sequence, targets, goals, np.array(runner.join_times), log)


def join_jumps(t: np.ndarray, x: np.ndarray, join_times: np.ndarray, window: int = 2) -> dict:
    """Tick-to-tick changes of a signal at the joins, beside the largest change elsewhere.

    ``d_k = max_j |x_{k+1, j} - x_{k, j}|``; at each join the largest ``d_k`` within ``window``
    ticks of it, elsewhere the largest ``d_k`` more than ``window`` ticks from every join (and
    after the first ticks). A jump at a join stands out as a change larger than any of the
    smooth movement's; a continuous join is no larger.
    """
    d = np.max(np.abs(np.diff(x, axis=0)), axis=1)
    near = np.zeros(d.size, dtype=bool)
    near[: window + 1] = True
    at = []
    for tj in join_times:
        j = int(np.searchsorted(t, tj - 1e-9))
        lo, hi = max(j - window, 0), min(j + window + 1, d.size)
        near[lo:hi] = True
        at.append(float(d[lo:hi].max()))
    elsewhere = float(d[~near].max())
    peak = float(np.max(np.abs(x)))
    return {
        "at_joins": at,
        "elsewhere_max": elsewhere,
        "ratio": max(at) / elsewhere,
        "at_joins_over_peak": max(at) / peak,
    }


def sequence_measures(trial: SequenceTrial) -> dict:
    """Continuity at the joins (desired and measured joint velocity and acceleration, measured
    fingertip velocity and acceleration) and the fingertip's distance to each target."""
    log = trial.log
    dt = float(np.mean(np.diff(log.t)))
    tip = log.sites[SITE]
    tip_v = log.site_velocities[SITE]
    idx = np.array([log.joint_names.index(j) for j in DRAWING_JOINTS])
    qdd = np.gradient(log.qd[:, idx], dt, axis=0)
    tip_a = np.gradient(tip_v, dt, axis=0)
    signals = {
        "desired_joint_velocity": log.qd_des[:, idx],
        "desired_joint_acceleration": log.qdd_des[:, idx],
        "measured_joint_velocity": log.qd[:, idx],
        "measured_joint_acceleration": qdd,
        "measured_fingertip_velocity": tip_v,
        "measured_fingertip_acceleration": tip_a,
    }
    jumps = {k: join_jumps(log.t, v, trial.join_times) for k, v in signals.items()}
    reach_times = np.concatenate([trial.join_times, [log.t[-1]]])
    at_reach, closest = [], []
    bounds = np.concatenate([[0.0], trial.join_times, [log.t[-1] + 1.0]])
    for i, (target, tr) in enumerate(zip(trial.targets, reach_times, strict=True)):
        k = int(np.searchsorted(log.t, tr - 1e-9))
        k = min(k, len(log.t) - 1)
        at_reach.append(float(np.linalg.norm(tip[k] - target)))
        seg = (log.t >= bounds[i]) & (log.t < bounds[min(i + 2, bounds.size - 1)])
        closest.append(float(np.min(np.linalg.norm(tip[seg] - target, axis=1))))
    return {
        "jumps": jumps,
        "target_error_at_join_m": at_reach,
        "closest_approach_m": closest,
        "join_times_s": trial.join_times,
    }

"""The drawing arm in simulation: joint oscillations that draw a pattern, and reach sequences.

A requested pattern (:mod:`dmpkit.experiments.drawing_patterns`) is turned once, offline, into
joint oscillations ``q_j(t) = c_j + a_j cos(m_j w t) + b_j sin(m_j w t)`` whose fingertip draws it
(:func:`design_oscillation`); a rhythmic DMP [2]_ learns them in joint space (:func:`joint_dmp`)
and drives the simulated 7-DOF arm in MuJoCo through computed torque at 420 Hz, which records the
fingertip (:func:`draw`, :func:`run_trial`), as the robot of Schaal (2006) [1]_ drew with nothing
but oscillations of its joints. The same arm also reaches through several targets with a
sequence of discrete DMPs, each starting from the state the last one left (:func:`run_sequence`).

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (section 3.2).
.. [2] A. J. Ijspeert, J. Nakanishi, H. Hoffmann, P. Pastor and S. Schaal, "Dynamical movement
   primitives: learning attractor models for motor behaviors," *Neural Computation* 25, 2013,
   pp. 328-373.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import least_squares

from dmpkit._validation import positive_float, positive_int
from dmpkit.experiments.drawing_patterns import PATTERN_CENTRE, TRACE_MARGIN, DrawingPattern
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP
from dmpkit.primitives.sequence import Segment, Sequence
from dmpkit.primitives.superposition import point_to_point_dmp
from dmpkit.robot.builders import ARM_HOME, arm_model
from dmpkit.robot.control import CONTROL_RATE, ComputedTorqueController
from dmpkit.robot.ik import solve_ik
from dmpkit.robot.loop import ExecutionLog, ExecutionLoop

#: The joints that oscillate; the wrist holds its posture (drawing with the arm, as the subjects
#: of Schaal and Sternad did).
DRAWING_JOINTS = ("shoulder_flex", "shoulder_abd", "humeral_rot", "elbow")
#: The arm's site that draws.
SITE = "fingertip"


# ---------------------------------------------------------------------- drawing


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
    r"""Find, once and offline, the joint sinusoids whose fingertip draws ``pattern``.

    The midpoint posture ``q_c`` puts the fingertip at the pattern's centre (damped least squares
    from the model's home posture). The first guess of the oscillation maps the pattern through
    the pseudo-inverse of the fingertip Jacobian ``J`` at ``q_c``,
    ``dq(t) = J^+ (p(t) - p_c)``; for a figure 8 each joint keeps only the harmonic (``w`` or
    ``2 w``) in which its guess is larger, so every joint is a pure sinusoid. Midpoints,
    amplitudes and phases are then refined by nonlinear least squares on the fingertip's path,

    .. math::

        \min_{c, a, b} \sum_k \lVert \mathrm{FK}(q(\phi_k)) - p(\phi_k) \rVert^2
        + \lambda \lVert (c - q_c, a, b) \rVert^2 ,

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
    """Return a rhythmic DMP in joint space learned from one period of the oscillation.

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
    margin: float = 0.0,
) -> ExecutionLog:
    """Drive the arm with the joint-space DMP of ``oscillation`` for ``cycles`` periods.

    And ``margin`` seconds more.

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
    margin = positive_float(margin, "margin", allow_zero=True)
    return loop.run(cycles / oscillation.frequency + margin)


def drawing_model() -> mujoco.MjModel:
    """Return the 7-DOF arm with a physics step of half the 420 Hz controller period.

    The ticks (and the fingertip samples) are then exactly uniform at 420 Hz.
    """
    return arm_model(timestep=0.5 / CONTROL_RATE)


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
        return self.pattern.phase_at(self.t)


def run_trial(
    label: str,
    pattern: DrawingPattern,
    *,
    cycles: int,
    model: mujoco.MjModel | None = None,
) -> DrawingTrial:
    """Design, learn and draw ``pattern``; keep all cycles but the first.

    The kept trace starts :data:`TRACE_MARGIN` before the second cycle and ends as long after
    the last, so that ``cycles - 1`` whole cycles remain once the analysis has trimmed the
    derivative filter's edges.
    """
    cycles = positive_int(cycles, "cycles", minimum=2)
    model = drawing_model() if model is None else model
    osc = design_oscillation(pattern, model=model)
    log = draw(osc, cycles=cycles, model=model, margin=TRACE_MARGIN)
    keep = log.t >= pattern.period - TRACE_MARGIN - 1e-9
    return DrawingTrial(label, pattern, osc, log.t[keep], log.sites[SITE][keep], log)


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
    """Return the joint goals of :data:`DRAWING_JOINTS` that put the fingertip on each target.

    The wrist stays at the home posture; each goal is solved from the previous one.
    """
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
    """Reach through :data:`REACH_TARGETS` with a :class:`Sequence` of joint-space DMPs.

    The discrete DMPs are (minimum-jerk shaped,
    :func:`~dmpkit.primitives.superposition.point_to_point_dmp`), driven through computed torque
    from the home posture.
    """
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

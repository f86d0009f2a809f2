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
from dmpkit.primitives.rhythmic import RhythmicDMP
from dmpkit.robot.control import ComputedTorqueController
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
    data = mujoco.MjData(model)
    if model.nkey > 0:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    for name, value in oscillation.rest.items():
        data.qpos[model.joint(name).qposadr[0]] = value
    for name, q, qd in zip(oscillation.joints, runner.y, runner.z / runner.tau, strict=True):
        data.qpos[model.joint(name).qposadr[0]] = q
        data.qvel[model.joint(name).dofadr[0]] = qd
    loop = ExecutionLoop(model, ComputedTorqueController(model), data=data, sites=[SITE])
    loop.bind(runner, oscillation.joints)
    return loop.run(cycles / oscillation.frequency)

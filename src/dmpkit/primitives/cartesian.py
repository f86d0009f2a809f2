r"""Cartesian pose DMPs: a position and a unit-quaternion orientation on one phase.

Discrete (:class:`CartesianDMP`) and periodic (:class:`PeriodicCartesianDMP`) pose primitives,
and the coupling that keeps two end effectors at a relative pose (:class:`CoupledRunner`).

The orientation is represented, as in Ude et al. (2014) [1]_, by the logarithmic map of the
rotation relative to a reference orientation ``q_ref`` (the goal, or the rest orientation of an
oscillation),

.. math::

    r = 2 \log(q \otimes \bar q_\mathrm{ref}) \in \mathbb{R}^3, \qquad
    q = \operatorname{Exp}(r) \otimes q_\mathrm{ref}.

Ude et al. integrate the angular velocity, ``tau deta/dt = alpha_z (beta_z 2 log(g q*) - eta) +
f``, ``tau dq/dt = eta q / 2``; the goal-relative error then obeys the spring only to first order.
Here the transformation system acts on ``r`` itself (the formulation of Koutras and Doulgeri
[2]_): ``r`` is one more point-attractor DOF of the position DMP, so position and orientation
share the phase, the basis, the learner, the exact discretisation and the convergence guarantee of
:class:`dmpkit.primitives.discrete.DiscreteDMP`, and their coupling terms. The orientation is
``Exp(r) q_ref`` at every step, never integrated, so it stays on the unit sphere to rounding
error. For a periodic movement the same chart around the rest orientation carries a
:class:`dmpkit.primitives.rhythmic.RhythmicDMP` (the periodic quaternion DMP of Abu-Dakka et al.
[3]_, written in the same log coordinates).

The double cover: demonstration quaternions are first made continuous on S^3 (a sample given as
``-q`` is flipped), and the goal-relative rotation vectors are unwrapped backwards from the goal
(``r + 2 pi k r / |r|``, the branches of one rotation), so a demonstration that turns by more than
180 deg (up to, but not including, 360 deg relative to its goal) is learned as it turned, not the
short way round. A new start is put on the branch nearest the demonstration's, so ``q0`` and
``-q0`` replay the same movement.

With ``scaling="similarity"`` a replay to a new start and goal rotates and scales the learned
movement as a whole, the frame-independent spatial scaling of Koutras and Doulgeri [5]_.

Two arms are coupled through their relative pose (:class:`RelativePoseCoupling`), as in the
bimanual coupling of Gams et al. [4]_.

References
----------
.. [1] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
.. [2] Koutras, L., Doulgeri, Z. (2020). A correct formulation for the orientation dynamic movement
   primitives for robot control in the Cartesian space. Conference on Robot Learning (CoRL 2019),
   PMLR 100.
.. [3] Abu-Dakka, F. J., Saveriano, M., Peternel, L. (2021). Periodic DMP formulation for
   quaternion trajectories. IEEE International Conference on Advanced Robotics (ICAR).
.. [4] Gams, A., Nemec, B., Ijspeert, A. J., Ude, A. (2014). Coupling movement primitives:
   interaction with the environment and bimanual tasks. IEEE Transactions on Robotics 30(4),
   816-830.
.. [5] Koutras, L., Doulgeri, Z. (2020). A novel DMP formulation for global and frame independent
   spatial scaling in the task space. IEEE International Conference on Robot and Human
   Interactive Communication (RO-MAN).
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from dmpkit._estimator import ParamsMixin
from dmpkit._validation import as_float_array, choice, positive_float, vector
from dmpkit.data.trajectory import Trajectory
from dmpkit.numerics import quaternion as quat
from dmpkit.primitives.discrete import DEFAULT_FORMULATION, DiscreteDMP, DiscreteRunner
from dmpkit.primitives.rhythmic import RhythmicDMP, RhythmicRunner

MAX_DEMO_ROTATION = 2.0 * np.pi - 0.1
"""Largest accepted rotation (rad) of a demonstration relative to its goal: the log chart is
singular at 2 pi."""


class CartesianState(NamedTuple):
    """A desired pose and its rates (world frame)."""

    position: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray


@dataclass(frozen=True, eq=False)
class PoseTrajectory:
    """Sampled poses: positions ``(T, 3)`` and unit quaternions ``(T, 4)`` as ``(w, x, y, z)``.

    Optionally also world-frame velocities, angular velocities and accelerations ``(T, 3)``.
    """

    t: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray
    velocities: np.ndarray | None = None
    angular_velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None
    angular_accelerations: np.ndarray | None = None

    def __post_init__(self) -> None:
        """Check the arrays: shapes, finite values, unit quaternions made continuous."""
        t = as_float_array(self.t, "t", ndim=1)
        n = t.size
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "positions", _rows(self.positions, "positions", n, 3))
        object.__setattr__(self, "quaternions", quat.unit_quaternions(self.quaternions,
                                                                      "quaternions", n))
        for name in ("velocities", "angular_velocities", "accelerations",
                     "angular_accelerations"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _rows(value, name, n, 3))

    @classmethod
    def _from_checked(cls, *fields) -> PoseTrajectory:
        """Return a trajectory from arrays known to be valid (computed ones), without the checks."""
        out = object.__new__(cls)
        for name, value in zip(cls.__dataclass_fields__, fields, strict=False):
            object.__setattr__(out, name, value)
        for name in list(cls.__dataclass_fields__)[len(fields):]:
            object.__setattr__(out, name, None)
        return out

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.t.size)

    def __len__(self) -> int:
        """Return the number of samples."""
        return self.n_samples


def _rows(value, name: str, n: int, width: int) -> np.ndarray:
    arr = as_float_array(value, name, ndim=2)
    if arr.shape != (n, width):
        raise ValueError(f"{name} must have shape ({n}, {width}) (one row per sample of t), "
                         f"got {arr.shape}")
    return arr


def world_rates(r, rd, rdd, omega_ref=None, alpha_ref=None):
    r"""Angular velocity and acceleration of ``Exp(r(t)) q_ref(t)``.

    .. math::

        \omega = J_l(r) \dot r + R(r) \omega_\mathrm{ref}, \qquad
        \dot\omega = \frac{d}{dt}\big(J_l(r)\dot r\big) + R(r)\dot\omega_\mathrm{ref}
        + (J_l(r)\dot r) \times R(r)\omega_\mathrm{ref},

    with ``R(r)`` the rotation matrix of ``Exp(r)``; the reference's rates are zero by default.
    """
    omega, alpha = quat.rates(r, rd, rdd)
    if omega_ref is not None:
        rot = quat.to_matrix(quat.exp(r))
        carried = np.einsum("...ij,...j->...i", rot, omega_ref)
        alpha = alpha + quat.cross(omega, carried)
        if alpha_ref is not None:
            alpha = alpha + np.einsum("...ij,...j->...i", rot, alpha_ref)
        omega = omega + carried
    return omega, alpha


def _pose_demo(t, positions, quaternions, velocities, angular_velocities):
    """Return the validated demonstration arrays, quaternions continuous on S^3."""
    if isinstance(t, PoseTrajectory):
        if any(v is not None for v in (positions, quaternions, velocities, angular_velocities)):
            raise ValueError("positions, quaternions and velocities must not be given together "
                             "with a PoseTrajectory")
        demo = t
    else:
        if positions is None or quaternions is None:
            raise ValueError("positions and quaternions are required when t is an array of times")
        demo = PoseTrajectory(t, positions, quaternions, velocities, angular_velocities)
    if (demo.velocities is None) != (demo.angular_velocities is None):
        raise ValueError("velocities and angular_velocities must be given together or not at all")
    return demo, quat.continuous(demo.quaternions)


# ---------------------------------------------------------------------- discrete

SCALINGS = ("none", "similarity")
"""How a replay to a new start and goal maps the demonstration (see :class:`CartesianDMP`)."""


def similarity(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    r"""Return the matrix ``S = (|b| / |a|) R`` with ``S a = b``.

    ``R`` is the smallest rotation taking the direction of ``a`` to that of ``b`` (about ``a x b``,
    Rodrigues' formula); the identity when ``a`` or ``b`` is shorter than ``tol``.

    .. math::

        R = I + [k]_\times + \frac{1 - c}{|k|^2} [k]_\times^2, \qquad
        k = \hat a \times \hat b, \quad c = \hat a \cdot \hat b,

    and, for opposite directions (``c = -1``), the half turn about an axis normal to ``a``.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    if na < tol or nb < tol:
        return np.eye(3)
    ua, ub = a / na, b / nb
    k = np.cross(ua, ub)
    c = float(ua @ ub)
    sk = float(np.linalg.norm(k))
    if sk < 1e-12 and c < 0.0:
        normal = np.cross(ua, np.eye(3)[int(np.argmin(np.abs(ua)))])
        normal /= np.linalg.norm(normal)
        rot = 2.0 * np.outer(normal, normal) - np.eye(3)
    else:
        kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        rot = np.eye(3) + kx + (kx @ kx) * ((1.0 - c) / sk**2 if sk > 0.0 else 0.5)
    return (nb / na) * rot


@dataclass
class _Frame:
    """The map from the inner DMP's coordinates ``x`` to the replay's coordinates ``y``.

    ``y = goal + S (x - anchor)`` (``S`` block-diagonal over position and rotation vector), and
    the orientation's reference quaternion.
    """

    goal: np.ndarray
    anchor: np.ndarray
    scale: np.ndarray
    reference: np.ndarray
    start: np.ndarray
    demo: tuple[np.ndarray, np.ndarray]
    identity: bool

    @classmethod
    def make(cls, scaling, start, goal, demo_start, demo_goal, reference) -> _Frame:
        demo = (demo_start.copy(), demo_goal.copy())
        if scaling == "none":
            return cls(goal.copy(), goal.copy(), np.eye(6), reference, start.copy(), demo, True)
        scale = np.zeros((6, 6))
        scale[:3, :3] = similarity(demo_goal[:3] - demo_start[:3], goal[:3] - start[:3])
        scale[3:, 3:] = similarity(demo_goal[3:] - demo_start[3:], goal[3:] - start[3:])
        return cls(goal.copy(), demo_goal.copy(), scale, reference, start.copy(), demo, False)

    def with_goal(self, goal: np.ndarray) -> _Frame:
        """Return the map of the same movement to another goal."""
        return _Frame.make("none" if self.identity else "similarity", self.start, goal,
                           *self.demo, self.reference)

    def to_inner(self, y: np.ndarray, yd: np.ndarray | None = None):
        """``x`` (and ``dx/dt``) of a replay state."""
        if self.identity:
            return y, yd
        inv = np.linalg.inv(self.scale)
        return self.anchor + inv @ (y - self.goal), None if yd is None else inv @ yd

    def from_inner(self, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray):
        """``(y, dy/dt, d2y/dt2)`` (rows or sample arrays) of inner states."""
        if self.identity:
            return x, xd, xdd
        s = self.scale
        return self.goal + (x - self.anchor) @ s.T, xd @ s.T, xdd @ s.T


_DISCRETE_DEFAULTS = {
    name: parameter.default
    for name, parameter in inspect.signature(DiscreteDMP.__init__).parameters.items()
    if name not in ("self", "n_basis", "formulation")
}
"""The inner discrete DMP's keyword hyperparameters and their defaults (its signature's)."""


class CartesianDMP(ParamsMixin):
    r"""A discrete DMP of a pose: 3 position DOF and a unit-quaternion orientation.

    Parameters
    ----------
    n_basis : int
        Gaussian kernels per DOF (six DOF: position and goal-relative rotation vector).
    formulation : str
        Transformation system of both parts, one of
        :data:`dmpkit.primitives.formulations.FORMULATIONS` (default: the discrete DMP's,
        ``"minjerk"``, which reaches moved goals at the duration).
    scaling : {"none", "similarity"}
        How a replay to a new start and goal generalises the demonstration. ``"none"`` (the
        default) is the formulation's own generalisation: the forcing term acts unchanged in
        world coordinates. ``"similarity"`` runs the learned DMP from the demonstration's own
        start to its goal and maps it by ``y = g + S (x - g_demo)``, with ``S`` the rotation and
        scaling that takes the demonstrated displacement ``g_demo - y0_demo`` to the new
        ``g - y0`` (separately for the position and for the rotation vector; the spatial scaling
        of Koutras and Doulgeri's frame-independent formulation): the replay is the
        demonstration turned and stretched onto the new start and goal, whatever the
        formulation. It is the identity for the demonstration's own start and goal and where
        either displacement is zero; a goal change mid-movement makes the map anew (no goal
        filter).
    learner, alpha_z, beta_z, alpha_phase, alpha_goal, width_scale, ridge : optional
        Hyperparameters of the inner :class:`~dmpkit.primitives.discrete.DiscreteDMP`, with its
        defaults and meanings, checked there (at :meth:`fit`).
    convergence, differentiation, rfwr_params, hold, objective, forcing_weight : optional
        The inner DMP's other hyperparameters, likewise. Every hyperparameter is a named
        argument stored unchanged, so ``get_params``, ``set_params`` and scikit-learn's
        ``clone`` work as for the discrete DMP.

    Attributes
    ----------
    dmp_ : DiscreteDMP
        The fitted six-DOF DMP on ``(p, r)``, ``r = 2 log(q g*)`` unwrapped along the demo.
    start_position_, goal_position_ : arrays (3,)
    start_orientation_, goal_orientation_ : arrays (4,)
        The demonstration's first and last quaternion (on one continuous branch).
    start_rotation_ : array (3,)
        The demonstration's goal-relative rotation vector at its start (``|r|`` may exceed pi).
    duration_ : float

    Notes
    -----
    Per DOF of ``x = (p, r)`` the transformation system is the discrete DMP's,
    ``tau dz/dt = alpha_z (beta_z (x_g - x) - z) + u(s)``, ``tau dx/dt = z``, with the goal
    ``x_g = (g_p, 0)``; the orientation is :math:`q = \operatorname{Exp}(r) \otimes g`. Because
    the system on ``r`` is linear and exactly discretised, ``r -> 0`` and ``q -> g`` exactly as
    ``p -> g_p``.

    Examples
    --------
    >>> dmp = CartesianDMP().fit(t, positions, quaternions)            # doctest: +SKIP
    >>> replay = dmp.rollout(goal_orientation=[0, 0, 0, 1], duration=2.0)  # doctest: +SKIP
    """

    def __init__(
        self,
        n_basis: int = 50,
        formulation: str = DEFAULT_FORMULATION,
        *,
        scaling: str = "none",
        learner: str = _DISCRETE_DEFAULTS["learner"],
        alpha_z: float = _DISCRETE_DEFAULTS["alpha_z"],
        beta_z: float | None = _DISCRETE_DEFAULTS["beta_z"],
        alpha_phase: float | None = _DISCRETE_DEFAULTS["alpha_phase"],
        alpha_goal: float | None = _DISCRETE_DEFAULTS["alpha_goal"],
        width_scale: float = _DISCRETE_DEFAULTS["width_scale"],
        ridge: float = _DISCRETE_DEFAULTS["ridge"],
        convergence: float = _DISCRETE_DEFAULTS["convergence"],
        differentiation: str = _DISCRETE_DEFAULTS["differentiation"],
        rfwr_params: dict | None = _DISCRETE_DEFAULTS["rfwr_params"],
        hold: float = _DISCRETE_DEFAULTS["hold"],
        objective: str = _DISCRETE_DEFAULTS["objective"],
        forcing_weight: float = _DISCRETE_DEFAULTS["forcing_weight"],
    ) -> None:
        self.n_basis = n_basis
        self.formulation = formulation
        self.scaling = scaling
        self.learner = learner
        self.alpha_z = alpha_z
        self.beta_z = beta_z
        self.alpha_phase = alpha_phase
        self.alpha_goal = alpha_goal
        self.width_scale = width_scale
        self.ridge = ridge
        self.convergence = convergence
        self.differentiation = differentiation
        self.rfwr_params = rfwr_params
        self.hold = hold
        self.objective = objective
        self.forcing_weight = forcing_weight

    def _inner(self) -> DiscreteDMP:
        choice(self.scaling, "scaling", SCALINGS)
        dmp = DiscreteDMP(self.n_basis, self.formulation,
                          **{name: getattr(self, name) for name in _DISCRETE_DEFAULTS})
        _ = dmp.config  # validates the inner hyperparameters
        return dmp

    def check_fitted(self) -> None:
        """Raise ``ValueError`` unless the model has been fitted (or loaded from a file)."""
        if not hasattr(self, "dmp_"):
            raise ValueError("this CartesianDMP is not fitted yet: call fit(t, positions, "
                             "quaternions) first")

    def fit(
        self,
        t: np.ndarray | PoseTrajectory,
        positions: np.ndarray | None = None,
        quaternions: np.ndarray | None = None,
        velocities: np.ndarray | None = None,
        angular_velocities: np.ndarray | None = None,
    ) -> CartesianDMP:
        """Learn a pose movement from one demonstration.

        Parameters
        ----------
        t : array (T,) or PoseTrajectory
            Sample times, or the demonstration.
        positions : array (T, 3)
        quaternions : array (T, 4)
            Unit quaternions ``(w, x, y, z)``; ``q`` and ``-q`` may be mixed.
        velocities, angular_velocities : arrays (T, 3), optional
            World-frame linear and angular velocities (together); differentiated when missing.

        Returns
        -------
        self
        """
        inner = self._inner()
        demo, q = _pose_demo(t, positions, quaternions, velocities, angular_velocities)
        goal = q[-1]
        r = quat.unwrap(quat.log(quat.product(q, quat.conjugate(goal))), reverse=True)
        turn = float(np.max(np.linalg.norm(r, axis=1)))
        if turn > MAX_DEMO_ROTATION:
            raise ValueError(
                f"quaternions: the demonstration turns {np.degrees(turn):.1f} deg away from its "
                f"goal orientation; at most {np.degrees(MAX_DEMO_ROTATION):.1f} deg can be learned"
            )
        yd = None
        if demo.velocities is not None:
            rd, _ = quat.log_rates(r, demo.angular_velocities)
            yd = np.hstack([demo.velocities, rd])
        inner.fit(demo.t, np.hstack([demo.positions, r]), yd)
        self.dmp_ = inner
        self.start_position_ = demo.positions[0].copy()
        self.goal_position_ = demo.positions[-1].copy()
        self.start_orientation_ = q[0].copy()
        self.goal_orientation_ = goal.copy()
        self.start_rotation_ = r[0].copy()
        self.duration_ = float(inner.duration_)
        return self

    # ------------------------------------------------------------------ replay
    def _resolve(self, start_position, start_orientation, goal_position, goal_orientation,
                 start_velocity, start_angular_velocity):
        """Return the inner DMP's start and start velocity (or None) and the :class:`_Frame`."""
        self.check_fitted()
        scaling = choice(self.scaling, "scaling", SCALINGS)
        p0 = self.start_position_ if start_position is None else vector(
            start_position, "start_position", 3)
        pg = self.goal_position_ if goal_position is None else vector(
            goal_position, "goal_position", 3)
        q0 = self.start_orientation_ if start_orientation is None else quat.unit_quaternions(
            vector(start_orientation, "start_orientation", 4), "start_orientation")
        g = self.goal_orientation_ if goal_orientation is None else quat.unit_quaternions(
            vector(goal_orientation, "goal_orientation", 4), "goal_orientation")
        r0 = quat.nearest_branch(
            quat.principal_log(quat.product(q0, quat.conjugate(g))), self.start_rotation_
        )
        # The reference's sign that makes Exp(r0) q_ref equal q0 (not -q0).
        ref = g if np.dot(quat.product(quat.exp(r0), g), q0) >= 0.0 else -g
        if (start_velocity is None) != (start_angular_velocity is None):
            raise ValueError("start_velocity and start_angular_velocity must be given together")
        y0 = np.concatenate([p0, r0])
        frame = _Frame.make(
            scaling, y0, np.concatenate([pg, np.zeros(3)]),
            np.concatenate([self.start_position_, self.start_rotation_]),
            np.concatenate([self.goal_position_, np.zeros(3)]), ref,
        )
        yd0 = None
        if start_velocity is not None:
            rd0, _ = quat.log_rates(r0, vector(start_angular_velocity,
                                               "start_angular_velocity", 3))
            yd0 = np.concatenate([vector(start_velocity, "start_velocity", 3), rd0])
        x0, xd0 = frame.to_inner(y0, yd0)
        return x0, xd0, frame

    def start(
        self,
        *,
        start_position: np.ndarray | None = None,
        start_orientation: np.ndarray | None = None,
        goal_position: np.ndarray | None = None,
        goal_orientation: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
        start_angular_velocity: np.ndarray | None = None,
        duration: float | None = None,
        goal_filter: bool = False,
    ) -> CartesianRunner:
        """Return a :class:`CartesianRunner` at ``t = 0`` of a new movement.

        Defaults: the demonstration's poses and duration, its initial velocity scaled to the new
        duration.
        """
        x0, xd0, frame = self._resolve(start_position, start_orientation, goal_position,
                                       goal_orientation, start_velocity, start_angular_velocity)
        if goal_filter and not frame.identity:
            raise ValueError("goal_filter needs scaling='none' (with 'similarity' a goal change "
                             "maps the movement anew)")
        runner = self.dmp_.start(start=x0, start_velocity=xd0, goal=frame.anchor,
                                 duration=duration, goal_filter=goal_filter)
        return CartesianRunner(runner, frame)

    def rollout(
        self,
        *,
        start_position: np.ndarray | None = None,
        start_orientation: np.ndarray | None = None,
        goal_position: np.ndarray | None = None,
        goal_orientation: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
        start_angular_velocity: np.ndarray | None = None,
        duration: float | None = None,
        dt: float = 0.001,
        t_end: float | None = None,
        terms: Sequence = (),
    ) -> PoseTrajectory:
        """Replay the pose movement open loop.

        Parameters
        ----------
        start_position, goal_position : arrays (3,), optional
        start_orientation, goal_orientation : arrays (4,), optional
            New start and goal pose (default: the demonstration's).
        start_velocity, start_angular_velocity : arrays (3,), optional
            Initial rates (together; default: the demonstration's, scaled to the new duration).
        duration : float, optional
            Movement time (default: the demonstration's).
        dt : float
            Sampling step.
        t_end : float, optional
            Integrate until this time instead of ``duration``.
        terms : sequence of coupling terms
            Position coupling terms ``term(t, y, yd, tau) -> (3,)`` (e.g. the obstacle terms of
            :mod:`dmpkit.primitives.obstacles`), evaluated at every step on the state; without
            terms the rollout is the closed-form exact propagation of the discrete DMP.

        Returns
        -------
        PoseTrajectory
            Samples at ``k dt`` with every rate.
        """
        if terms:
            return _stepped_rollout(
                self.start(start_position=start_position, start_orientation=start_orientation,
                           goal_position=goal_position, goal_orientation=goal_orientation,
                           start_velocity=start_velocity,
                           start_angular_velocity=start_angular_velocity, duration=duration),
                terms, dt, t_end,
            )
        x0, xd0, frame = self._resolve(start_position, start_orientation, goal_position,
                                       goal_orientation, start_velocity, start_angular_velocity)
        traj = self.dmp_.rollout(start=x0, start_velocity=xd0, goal=frame.anchor,
                                 duration=duration, dt=dt, t_end=t_end)
        y, yd, ydd = frame.from_inner(traj.y, traj.yd, traj.ydd)
        return _pose_samples(Trajectory._from_checked(traj.t, y, yd, ydd), frame.reference)


def _pose_samples(traj: Trajectory, ref: np.ndarray) -> PoseTrajectory:
    """Return the poses of a six-DOF ``(p, r)`` trajectory around the fixed reference ``ref``."""
    r, rd, rdd = traj.y[:, 3:], traj.yd[:, 3:], traj.ydd[:, 3:]
    omega, alpha = world_rates(r, rd, rdd)
    return PoseTrajectory._from_checked(traj.t, traj.y[:, :3], quat.product(quat.exp(r), ref),
                          traj.yd[:, :3], omega, traj.ydd[:, :3], alpha)


def _stepped_rollout(runner, terms, dt, t_end) -> PoseTrajectory:
    """Step ``runner`` with position coupling ``terms`` and collect its states."""
    dt = positive_float(dt, "dt")
    t_end = runner.duration if t_end is None else positive_float(t_end, "t_end")
    n_steps = int(np.floor(t_end / dt + 1e-9))
    if n_steps < 1:
        raise ValueError(f"dt ({dt}) must be smaller than the rollout time ({t_end})")
    for term in terms:
        check = getattr(term, "check_goal", None)
        if check is not None:
            check(runner.target_goal_position)
    states = [runner.state]
    for _ in range(n_steps):
        states.append(runner.step(dt, terms=terms))
    cols = [np.array(col) for col in zip(*states, strict=True)]
    return PoseTrajectory._from_checked(np.arange(n_steps + 1) * dt, *cols)


class CartesianRunner:
    """A pose movement of a :class:`CartesianDMP` in progress, advanced by :meth:`step`.

    A thin handle on a :class:`~dmpkit.primitives.discrete.DiscreteRunner` of the six DOF
    ``x``, mapped to the replay's ``y = (p, r) = g + S (x - x_g)`` (the identity with
    ``scaling="none"``), with the orientation ``Exp(r) q_ref`` around the fixed reference
    ``q_ref`` (the goal orientation at the start, with the sign that continues the start
    quaternion). Goal changes, duration changes, state overwrites and coupling terms act as on
    the discrete runner, through that map.
    """

    def __init__(self, runner: DiscreteRunner, frame: _Frame) -> None:
        if runner.n_dof != 6:
            raise ValueError(f"runner must have 6 DOF (position and rotation vector), "
                             f"got {runner.n_dof}")
        self.runner = runner
        self.frame = frame
        self.reference = frame.reference
        self._state = self._state_of(runner.y, runner.yd, runner.ydd)

    # ------------------------------------------------------------------ state
    def _state_of(self, x, xd, xdd) -> CartesianState:
        y, yd, ydd = self.frame.from_inner(x, xd, xdd)
        self._y = y
        r = y[3:]
        omega, alpha = world_rates(r, yd[3:], ydd[3:])
        orientation = quat.product(quat.exp(r), self.reference)
        return CartesianState(y[:3].copy(), orientation, yd[:3].copy(), omega, ydd[:3].copy(),
                              alpha)

    @property
    def state(self) -> CartesianState:
        """The current desired pose and its rates."""
        return self._state

    @property
    def position(self) -> np.ndarray:
        """Position of the pose, (3,)."""
        return self._state.position.copy()

    @property
    def orientation(self) -> np.ndarray:
        """Orientation as a unit quaternion ``(w, x, y, z)``."""
        return self._state.orientation.copy()

    @property
    def velocity(self) -> np.ndarray:
        """Linear velocity in the world frame, (3,)."""
        return self._state.velocity.copy()

    @property
    def angular_velocity(self) -> np.ndarray:
        """Angular velocity in the world frame, (3,)."""
        return self._state.angular_velocity.copy()

    @property
    def rotation_vector(self) -> np.ndarray:
        """``r`` of ``q = Exp(r) q_ref``."""
        return self._y[3:].copy()

    @property
    def t(self) -> float:
        """Time since the start of the movement (s)."""
        return self.runner.t

    @property
    def tau(self) -> float:
        """Temporal scaling ``tau`` of the movement."""
        return self.runner.tau

    @property
    def phase(self) -> float:
        """Phase of the canonical system."""
        return self.runner.phase

    @property
    def duration(self) -> float:
        """Movement duration; setting it rescales ``tau`` for the rest of the movement."""
        return self.runner.duration

    @duration.setter
    def duration(self, value: float) -> None:
        self.runner.duration = value

    @property
    def target_goal_position(self) -> np.ndarray:
        """The goal position the filtered goal is heading for, (3,)."""
        return self._target()[:3]

    @property
    def goal_orientation(self) -> np.ndarray:
        """The orientation the (filtered) goal is heading to."""
        return quat.product(quat.exp(self._target()[3:]), self.reference)

    def _target(self) -> np.ndarray:
        return self.runner.target_goal if self.frame.identity else self.frame.goal.copy()

    def _chart(self, orientation: np.ndarray, name: str, near: np.ndarray) -> np.ndarray:
        q = quat.unit_quaternions(vector(orientation, name, 4), name)
        return quat.nearest_branch(
            quat.principal_log(quat.product(q, quat.conjugate(self.reference))), near
        )

    def set_goal(self, position: np.ndarray | None = None,
                 orientation: np.ndarray | None = None) -> None:
        """Move the goal pose.

        The new orientation is reached by the rotation nearest to the current one (its rotation
        vector is the branch nearest the current ``r``).
        """
        target = self._target()
        if position is not None:
            target[:3] = vector(position, "position", 3)
        if orientation is not None:
            target[3:] = self._chart(orientation, "orientation", self.rotation_vector)
        if self.frame.identity:
            self.frame.goal, self.frame.anchor = target.copy(), target.copy()
            self.runner.set_goal(target)
            return
        # Similarity scaling: the map is made anew for the movement's start and the new goal,
        # and the current state carried over (position and velocity stay continuous).
        y, yd = self._y.copy(), self.frame.scale @ self.runner.yd
        self.frame = self.frame.with_goal(target)
        self.runner.set_state(*self.frame.to_inner(y, yd))
        self._state = self._state_of(self.runner.y, self.runner.yd, self.runner.ydd)

    def set_state(self, position: np.ndarray, orientation: np.ndarray,
                  velocity: np.ndarray | None = None,
                  angular_velocity: np.ndarray | None = None) -> None:
        """Overwrite the planned pose (and rates) with, e.g., the measured robot pose."""
        r = self._chart(orientation, "orientation", self.rotation_vector)
        y = np.concatenate([vector(position, "position", 3), r])
        yd = None
        if (velocity is None) != (angular_velocity is None):
            raise ValueError("velocity and angular_velocity must be given together")
        if velocity is not None:
            rd, _ = quat.log_rates(r, vector(angular_velocity, "angular_velocity", 3))
            yd = np.concatenate([vector(velocity, "velocity", 3), rd])
        self.runner.set_state(*self.frame.to_inner(y, yd))
        self._state = self._state_of(self.runner.y, self.runner.yd, self.runner.ydd)

    # ------------------------------------------------------------------ stepping
    def step(
        self,
        dt: float,
        *,
        coupling: np.ndarray | None = None,
        terms: Sequence = (),
        phase_coupling: float = 0.0,
    ) -> CartesianState:
        """Advance by ``dt`` and return the new desired pose and rates.

        Parameters
        ----------
        dt : float
            Step length (> 0).
        coupling : array (6,), optional
            World-frame linear and angular coupling ``(C_p, C_omega)`` added to ``tau^2`` times
            the acceleration and angular acceleration, held over the step. The angular part
            enters the rotation-vector system as ``J_l(r)^{-1} C_omega``.
        terms : sequence of coupling terms
            Position terms ``term(t, y, yd, tau) -> (3,)`` evaluated on the current state and
            added to ``C_p`` (obstacle avoidance, :mod:`dmpkit.primitives.obstacles`).
        phase_coupling : float
            ``C_c`` added to ``tau ds/dt``.
        """
        total = None
        if coupling is not None:
            total = vector(coupling, "coupling", 6).copy()
        if terms:
            state = self._state
            push = np.zeros(3)
            for term in terms:
                push += term(self.runner.t, state.position, state.velocity, self.runner.tau)
            total = np.concatenate([push, np.zeros(3)]) if total is None else total + np.r_[
                push, 0.0, 0.0, 0.0]
        if total is not None:
            if np.any(total[3:]):
                total[3:] = np.linalg.solve(quat.left_jacobian(self._y[3:]), total[3:])
            if not self.frame.identity:
                total = np.linalg.solve(self.frame.scale, total)
        y, yd, ydd = self.runner.step(dt, coupling=total, phase_coupling=phase_coupling)
        self._state = self._state_of(y, yd, ydd)
        return self._state


# ---------------------------------------------------------------------- periodic


class PeriodicCartesianDMP:
    """A rhythmic DMP of a pose: position and orientation oscillating around a rest pose.

    Parameters
    ----------
    n_basis : int
        Von Mises kernels per DOF.
    **options
        Further hyperparameters of :class:`~dmpkit.primitives.rhythmic.RhythmicDMP`
        (``alpha_z``, ``width``, ``learner``, ``ridge``, ...), checked there.

    Attributes
    ----------
    dmp_ : RhythmicDMP
        The fitted six-DOF rhythmic DMP on ``(p, r)``, ``r = 2 log(q m*)`` around the rest
        orientation ``m``.
    rest_position_ : array (3,)
        The rhythmic DMP's position baseline (the demonstration's mean position).
    rest_orientation_ : array (4,)
        The intrinsic mean ``m`` of the demonstration's orientations.
    period_ : float

    Notes
    -----
    Per DOF of ``x = (p, r)``, the rhythmic transformation system
    ``tau dz/dt = alpha_z (beta_z (g - x) - z) + f(phi)``, ``tau dx/dt = z``, ``tau dphi/dt = 1``
    of :mod:`dmpkit.primitives.rhythmic`; the orientation is ``Exp(r) m(t)`` around a rest
    orientation ``m(t)`` that may move (a superposed discrete :class:`CartesianDMP`), and the
    position ``p_rest(t) + p - g_p``. The oscillation is expressed in the world frame, as the
    position's is. With fixed parameters ``x`` converges to one periodic orbit, so the orientation
    repeats exactly, cycle after cycle.
    """

    def __init__(self, n_basis: int = 25, **options) -> None:
        self.n_basis = n_basis
        self.options = options

    def _inner(self) -> RhythmicDMP:
        dmp = RhythmicDMP(self.n_basis, **self.options)
        _ = dmp.config  # validates the inner hyperparameters
        return dmp

    def check_fitted(self) -> None:
        """Raise ``ValueError`` unless the model has been fitted (or loaded from a file)."""
        if not hasattr(self, "dmp_"):
            raise ValueError("this PeriodicCartesianDMP is not fitted yet: call fit first")

    def fit(
        self,
        t: np.ndarray | PoseTrajectory,
        positions: np.ndarray | None = None,
        quaternions: np.ndarray | None = None,
        velocities: np.ndarray | None = None,
        angular_velocities: np.ndarray | None = None,
        *,
        period: float | None = None,
    ) -> PeriodicCartesianDMP:
        """Learn a periodic pose movement (several periods; ``period`` estimated when missing).

        The rest orientation is the intrinsic mean of the demonstration's orientations; each
        orientation is mapped to its rotation vector from it (principal branch, made continuous).
        """
        inner = self._inner()
        demo, q = _pose_demo(t, positions, quaternions, velocities, angular_velocities)
        rest = quat.mean(q)
        r = quat.unwrap(quat.principal_log(quat.product(q, quat.conjugate(rest))))
        if float(np.max(np.linalg.norm(r, axis=1))) > MAX_DEMO_ROTATION:
            raise ValueError("quaternions: the oscillation turns too far from its mean "
                             "orientation to be learned")
        yd = None
        if demo.velocities is not None:
            rd, _ = quat.log_rates(r, demo.angular_velocities)
            yd = np.hstack([demo.velocities, rd])
        inner.fit(demo.t, np.hstack([demo.positions, r]), yd, period=period)
        self.dmp_ = inner
        self.rest_position_ = inner.baseline_[:3].copy()
        self.rest_orientation_ = rest
        self.period_ = float(inner.period_)
        return self

    def start(
        self,
        *,
        period: float | None = None,
        amplitude: float = 1.0,
        rest_position: np.ndarray | None = None,
        rest_orientation: np.ndarray | None = None,
        rest: CartesianRunner | None = None,
        phase: float = 0.0,
    ) -> PeriodicCartesianRunner:
        """Return a :class:`PeriodicCartesianRunner` on the limit cycle at ``phase``.

        Parameters
        ----------
        period : float, optional
            New period (s).
        amplitude : float
            Factor on the demonstration's amplitudes, position and orientation alike.
        rest_position, rest_orientation : arrays (3,), (4,), optional
            A fixed rest pose (default: the demonstration's).
        rest : CartesianRunner, optional
            A discrete pose movement stepped along with the oscillation, whose pose is the moving
            rest pose (``rest_position`` and ``rest_orientation`` must then be omitted).
        phase : float
            Initial phase (rad).
        """
        self.check_fitted()
        scale = positive_float(amplitude, "amplitude")
        if rest is not None and (rest_position is not None or rest_orientation is not None):
            raise ValueError("give rest or a fixed rest_position/rest_orientation, not both")
        if rest is not None and not isinstance(rest, CartesianRunner):
            raise TypeError(f"rest must be a CartesianRunner, got {type(rest).__name__}")
        p = self.rest_position_ if rest_position is None else vector(
            rest_position, "rest_position", 3)
        m = self.rest_orientation_ if rest_orientation is None else quat.unit_quaternions(
            vector(rest_orientation, "rest_orientation", 4), "rest_orientation")
        runner = self.dmp_.start(period=period, amplitude=self.dmp_.amplitude_ * scale,
                                 phase=phase)
        return PeriodicCartesianRunner(runner, self.dmp_.baseline_[:3], p, m, rest)

    def rollout(
        self,
        *,
        t_end: float | None = None,
        dt: float = 0.001,
        period: float | None = None,
        amplitude: float = 1.0,
        rest_position: np.ndarray | None = None,
        rest_orientation: np.ndarray | None = None,
        phase: float = 0.0,
    ) -> PoseTrajectory:
        """Replay the oscillation around a fixed rest pose (default one period).

        By the closed-form exact propagation of the rhythmic DMP.
        """
        self.check_fitted()
        scale = positive_float(amplitude, "amplitude")
        p = self.rest_position_ if rest_position is None else vector(
            rest_position, "rest_position", 3)
        m = self.rest_orientation_ if rest_orientation is None else quat.unit_quaternions(
            vector(rest_orientation, "rest_orientation", 4), "rest_orientation")
        traj = self.dmp_.rollout(t_end=t_end, dt=dt, period=period,
                                 amplitude=self.dmp_.amplitude_ * scale, phase=phase)
        out = _pose_samples(traj, m)
        return PoseTrajectory._from_checked(out.t, out.positions - self.dmp_.baseline_[:3] + p,
                              out.quaternions, out.velocities, out.angular_velocities,
                              out.accelerations, out.angular_accelerations)


class PeriodicCartesianRunner:
    """An oscillating pose in progress, optionally around a moving rest pose.

    The rhythmic runner (:attr:`runner`) may be modulated as usual (``runner.period``,
    ``runner.amplitude``); :meth:`step` returns the superposed pose.
    """

    def __init__(self, runner: RhythmicRunner, baseline: np.ndarray, rest_position: np.ndarray,
                 rest_orientation: np.ndarray, rest: CartesianRunner | None = None) -> None:
        self.runner = runner
        self._baseline = np.array(baseline, float)
        self.rest = rest
        self._fixed = CartesianState(np.array(rest_position, float),
                                     np.array(rest_orientation, float), *np.zeros((4, 3)))
        self._state = self._combine(runner.y, runner.z / runner.tau, np.zeros(6), self._rest())

    def _rest(self) -> CartesianState:
        return self._fixed if self.rest is None else self.rest.state

    def _combine(self, y, yd, ydd, rest: CartesianState) -> CartesianState:
        r = y[3:]
        omega, alpha = world_rates(r, yd[3:], ydd[3:], rest.angular_velocity,
                                   rest.angular_acceleration)
        return CartesianState(
            rest.position + y[:3] - self._baseline,
            quat.product(quat.exp(r), rest.orientation),
            rest.velocity + yd[:3],
            omega,
            rest.acceleration + ydd[:3],
            alpha,
        )

    @property
    def state(self) -> CartesianState:
        """The current pose and its rates."""
        return self._state

    @property
    def phase(self) -> float:
        """The rhythmic phase, wrapped to ``[0, 2 pi)``."""
        return self.runner.phase

    @property
    def total_phase(self) -> float:
        """The unwrapped rhythmic phase."""
        return self.runner.total_phase

    def step(self, dt: float, *, coupling: np.ndarray | None = None) -> CartesianState:
        """Advance the oscillation (and the moving rest pose) by ``dt``.

        ``coupling`` (6,) is added to the rhythmic system's ``tau dz/dt`` of ``(p, r)``.
        """
        y, yd, ydd = self.runner.step(dt, coupling=coupling)
        rest = self._fixed if self.rest is None else self.rest.step(dt)
        self._state = self._combine(y, yd, ydd, rest)
        return self._state


# ---------------------------------------------------------------------- coupled limbs


@dataclass(frozen=True)
class RelativePoseCoupling:
    r"""A spring-damper between two end effectors that holds ``right = left * T_rel``.

    With ``T_rel = (d, q_d)`` given in the left effector's frame, the desired right pose is
    ``p* = p_l + R_l d``, ``q* = q_d`` applied after ``q_l`` (``q* = q_l q_d``), and the errors

    .. math::

        e_p = p^* - p_r, \quad e_o = 2 \log(q^* \bar q_r), \quad
        \dot e_p = v_l + \omega_l \times R_l d - v_r, \quad \dot e_o = \omega_l - \omega_r,

    give the coupling ``C = tau^2 (k e + c de/dt)`` (world frame, linear and angular), added to the
    right arm with the weight ``1 - leader_weight`` and subtracted from the left arm with
    ``leader_weight`` (0: the left arm leads and only the right one follows, as in the
    leader-follower coupling of Gams et al. 2014; 0.5: both yield equally).

    Parameters
    ----------
    relative_position : array (3,)
    relative_orientation : array (4,)
    stiffness : float
        ``k`` in 1/s^2.
    damping : float, optional
        ``c`` in 1/s (default ``2 sqrt(k)``, critical).
    leader_weight : float
        Share of the correction borne by the left arm, in ``[0, 1]``.
    """

    relative_position: np.ndarray
    relative_orientation: np.ndarray
    stiffness: float = 400.0
    damping: float | None = None
    leader_weight: float = 0.0

    def __post_init__(self) -> None:
        """Check the relative pose and the gains; the damping defaults to critical."""
        object.__setattr__(self, "relative_position",
                           vector(self.relative_position, "relative_position", 3))
        object.__setattr__(self, "relative_orientation", quat.unit_quaternions(
            vector(self.relative_orientation, "relative_orientation", 4),
            "relative_orientation"))
        k = positive_float(self.stiffness, "stiffness")
        c = 2.0 * np.sqrt(k) if self.damping is None else positive_float(
            self.damping, "damping", allow_zero=True)
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(self, "damping", c)
        w = positive_float(self.leader_weight, "leader_weight", allow_zero=True)
        if w > 1.0:
            raise ValueError(f"leader_weight must be in [0, 1], got {w}")

    @classmethod
    def holding(cls, left: CartesianState, right: CartesianState, **options):
        """Return the coupling that keeps the relative pose the two states have now."""
        q_rel = quat.product(quat.conjugate(left.orientation), right.orientation)
        d = quat.rotate(quat.conjugate(left.orientation), right.position - left.position)
        return cls(d, q_rel, **options)

    def errors(self, left: CartesianState, right: CartesianState):
        """``(e_p, e_o, de_p/dt, de_o/dt)`` of the right pose from the desired one."""
        arm = quat.rotate(left.orientation, self.relative_position)
        desired = quat.product(left.orientation, self.relative_orientation)
        e_p = left.position + arm - right.position
        e_o = quat.principal_log(quat.product(desired, quat.conjugate(right.orientation)))
        de_p = left.velocity + quat.cross(left.angular_velocity, arm) - right.velocity
        de_o = left.angular_velocity - right.angular_velocity
        return e_p, e_o, de_p, de_o

    def __call__(self, left: CartesianState, right: CartesianState, tau_left: float,
                 tau_right: float) -> tuple[np.ndarray, np.ndarray]:
        """Coupling ``(C_left, C_right)``, arrays (6,) for :meth:`CartesianRunner.step`."""
        e_p, e_o, de_p, de_o = self.errors(left, right)
        pull = self.stiffness * np.concatenate([e_p, e_o]) + self.damping * np.concatenate(
            [de_p, de_o])
        w = self.leader_weight
        return -w * tau_left**2 * pull, (1.0 - w) * tau_right**2 * pull


class CoupledRunner:
    """Two :class:`CartesianRunner` stepped together, held at a relative pose.

    Parameters
    ----------
    left, right : CartesianRunner
    coupling : RelativePoseCoupling, optional
        Default: hold the relative pose the two runners start with.
    """

    def __init__(self, left: CartesianRunner, right: CartesianRunner,
                 coupling: RelativePoseCoupling | None = None) -> None:
        for name, runner in (("left", left), ("right", right)):
            if not isinstance(runner, CartesianRunner):
                raise TypeError(f"{name} must be a CartesianRunner, got {type(runner).__name__}")
        self.left, self.right = left, right
        self.coupling = (RelativePoseCoupling.holding(left.state, right.state)
                         if coupling is None else coupling)

    def relative_error(self) -> tuple[float, float]:
        """Position (m) and orientation (rad) error of the right pose from the desired one."""
        e_p, e_o, _, _ = self.coupling.errors(self.left.state, self.right.state)
        return float(np.linalg.norm(e_p)), float(np.linalg.norm(e_o))

    def step(self, dt: float, *, terms_left: Sequence = (), terms_right: Sequence = ()):
        """Advance both by ``dt``; returns ``(left_state, right_state)``."""
        c_left, c_right = self.coupling(self.left.state, self.right.state, self.left.tau,
                                        self.right.tau)
        return (
            self.left.step(dt, coupling=c_left, terms=terms_left),
            self.right.step(dt, coupling=c_right, terms=terms_right),
        )

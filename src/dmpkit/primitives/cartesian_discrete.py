r"""The discrete pose DMP: a position and a unit-quaternion orientation on one phase.

:class:`CartesianDMP` learns a pose movement from one demonstration and replays it to new
poses. The orientation is the rotation vector ``r = 2 log(q g*)`` of Ude et al. (2014) [1]_
relative to the goal ``g``, unwrapped backwards from the goal so that a demonstration that turns
by more than 180 deg is learned as it turned; the transformation system acts on ``r`` itself, one
more point-attractor DOF of the position DMP (the formulation of Koutras and Doulgeri [2]_). The
replay runs in :class:`~dmpkit.primitives.cartesian_runner.CartesianRunner`.

References
----------
.. [1] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
.. [2] Koutras, L., Doulgeri, Z. (2020). A correct formulation for the orientation dynamic movement
   primitives for robot control in the Cartesian space. Conference on Robot Learning (CoRL 2019),
   PMLR 100.
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence

import numpy as np

from dmpkit._estimator import ParamsMixin
from dmpkit._jit import single_thread_blas
from dmpkit._validation import choice, vector
from dmpkit.data.trajectory import Trajectory
from dmpkit.numerics import quaternion as quat
from dmpkit.primitives.cartesian_pose import (
    MAX_DEMO_ROTATION,
    PoseTrajectory,
    chart_rates,
    chart_samples,
    pose_demonstration,
    pose_samples,
    unit_quaternion,
)
from dmpkit.primitives.cartesian_runner import CartesianRunner, stepped_rollout
from dmpkit.primitives.cartesian_scaling import SCALINGS, PoseFrame
from dmpkit.primitives.discrete import DEFAULT_FORMULATION, DiscreteDMP

_DISCRETE_DEFAULTS = {
    name: parameter.default
    for name, parameter in inspect.signature(DiscreteDMP.__init__).parameters.items()
    if name not in ("self", "n_basis", "formulation", "attractor_time")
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
    learner, alpha_z, beta_z, alpha_phase, alpha_goal, width_scale, ridge, hold_kernel : optional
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
    weights_ : array (6, K)
        The forcing weights, position rows first (a property over :attr:`dmp_`'s, settable).
    position_weights_, orientation_weights_ : arrays (3, K)
        Its two parts.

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
        hold_kernel: bool = _DISCRETE_DEFAULTS["hold_kernel"],
        objective: str = _DISCRETE_DEFAULTS["objective"],
        forcing_weight: float | str = _DISCRETE_DEFAULTS["forcing_weight"],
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
        self.hold_kernel = hold_kernel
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

    @single_thread_blas
    def fit(
        self,
        t: np.ndarray | PoseTrajectory,
        positions: np.ndarray | None = None,
        quaternions: np.ndarray | None = None,
        velocities: np.ndarray | None = None,
        angular_velocities: np.ndarray | None = None,
    ) -> CartesianDMP:
        """Learn a pose movement from one demonstration, or several fitted jointly.

        Parameters
        ----------
        t : array (T,), PoseTrajectory or sequence of PoseTrajectory
            Sample times, or the demonstration, or several (each in the chart around its own
            goal orientation; the regression rows of all are stacked, as
            :meth:`DiscreteDMP.fit <dmpkit.primitives.discrete.DiscreteDMP.fit>` does). The
            model's start and goal are then the demonstrations' means (positions averaged; the
            goal quaternion the normalised mean of the goals on one hemisphere, the start the
            mean start rotation vector around it).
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
        if isinstance(t, (list, tuple)):
            if any(v is not None for v in (positions, quaternions, velocities,
                                           angular_velocities)):
                raise ValueError("positions, quaternions and velocities must not be given "
                                 "together with a sequence of PoseTrajectory")
            if not t or not all(isinstance(d, PoseTrajectory) for d in t):
                raise TypeError("t must be an array, a PoseTrajectory or a non-empty sequence "
                                "of PoseTrajectory")
            given = [(d, None, None, None, None) for d in t]
        else:
            given = [(t, positions, quaternions, velocities, angular_velocities)]
        charted, goals = [], []
        for k, arguments in enumerate(given):
            demo, q = pose_demonstration(*arguments)
            goal = q[-1]
            r = quat.unwrap(quat.log(quat.product(q, quat.conjugate(goal))), reverse=True)
            turn = float(np.max(np.linalg.norm(r, axis=1)))
            if turn > MAX_DEMO_ROTATION:
                which = f"demonstration {k}" if len(given) > 1 else "the demonstration"
                raise ValueError(
                    f"quaternions: {which} turns {np.degrees(turn):.1f} deg away from its "
                    f"goal orientation; at most {np.degrees(MAX_DEMO_ROTATION):.1f} deg can be "
                    "learned"
                )
            y, yd = chart_samples(demo, r)
            charted.append(Trajectory(demo.t, y, yd))
            goals.append(goal)
        if len(charted) == 1:
            inner.fit(charted[0].t, charted[0].y, charted[0].yd)
        else:
            inner.fit(charted)
        goals = np.array(goals)
        goals *= np.where(goals @ goals[0] < 0.0, -1.0, 1.0)[:, None]
        goal = goals.mean(axis=0)
        goal = goals[0] if len(goals) == 1 else goal / np.linalg.norm(goal)
        self.dmp_ = inner
        self.start_position_ = inner.start_[:3].copy()
        self.goal_position_ = inner.goal_[:3].copy()
        self.start_rotation_ = inner.start_[3:].copy()
        self.start_orientation_ = quat.product(quat.exp(self.start_rotation_), goal)
        if len(charted) == 1:  # the demonstration's own first quaternion
            self.start_orientation_ = q[0].copy()
        self.goal_orientation_ = goal.copy()
        self.duration_ = float(inner.duration_)
        return self

    # ------------------------------------------------------------------ weights
    @property
    def weights_(self) -> np.ndarray:
        """The forcing weights (6, K): rows 0-2 the position's, 3-5 the rotation vector's.

        A copy; assigning an array of the same shape replaces the model's weights (e.g. the
        samples of a policy search), as :attr:`DiscreteDMP.weights_
        <dmpkit.primitives.discrete.DiscreteDMP.weights_>` of :attr:`dmp_` holds them.
        """
        self.check_fitted()
        return np.array(self.dmp_.weights_, copy=True)

    @weights_.setter
    def weights_(self, value) -> None:
        self.check_fitted()
        w = np.asarray(value, dtype=float)
        if w.shape != self.dmp_.weights_.shape:
            raise ValueError(f"weights_ must have shape {self.dmp_.weights_.shape}, got "
                             f"{w.shape}")
        if not np.all(np.isfinite(w)):
            raise ValueError("weights_ must be finite")
        self.dmp_.weights_ = w.copy()

    @property
    def position_weights_(self) -> np.ndarray:
        """The position part of :attr:`weights_`, (3, K) (a copy)."""
        return self.weights_[:3]

    @property
    def orientation_weights_(self) -> np.ndarray:
        """The orientation (rotation-vector) part of :attr:`weights_`, (3, K) (a copy)."""
        return self.weights_[3:]

    # ------------------------------------------------------------------ replay
    def _resolve(self, start_position, start_orientation, goal_position, goal_orientation,
                 start_velocity, start_angular_velocity):
        """Return the inner DMP's start and start velocity (or None) and the :class:`PoseFrame`."""
        self.check_fitted()
        scaling = choice(self.scaling, "scaling", SCALINGS)
        p0 = self.start_position_ if start_position is None else vector(
            start_position, "start_position", 3)
        pg = self.goal_position_ if goal_position is None else vector(
            goal_position, "goal_position", 3)
        q0 = self.start_orientation_ if start_orientation is None else unit_quaternion(
            start_orientation, "start_orientation")
        g = self.goal_orientation_ if goal_orientation is None else unit_quaternion(
            goal_orientation, "goal_orientation")
        r0 = quat.nearest_branch(
            quat.principal_log(quat.product(q0, quat.conjugate(g))), self.start_rotation_
        )
        # The reference's sign that makes Exp(r0) q_ref equal q0 (not -q0).
        ref = g if np.dot(quat.product(quat.exp(r0), g), q0) >= 0.0 else -g
        yd0 = chart_rates(r0, start_velocity, start_angular_velocity,
                          ("start_velocity", "start_angular_velocity"))
        y0 = np.concatenate([p0, r0])
        frame = PoseFrame.make(
            scaling, y0, np.concatenate([pg, np.zeros(3)]),
            np.concatenate([self.start_position_, self.start_rotation_]),
            np.concatenate([self.goal_position_, np.zeros(3)]), ref,
        )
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
        filter_changes: bool = False,
    ) -> CartesianRunner:
        """Return a :class:`CartesianRunner` at ``t = 0`` of a new movement.

        Defaults: the demonstration's poses and duration, its initial velocity scaled to the new
        duration. ``filter_changes`` moves the goal of :meth:`CartesianRunner.set_goal` through
        the goal filter, as :meth:`DiscreteDMP.start <dmpkit.primitives.discrete.DiscreteDMP.start>`
        does.
        """
        x0, xd0, frame = self._resolve(start_position, start_orientation, goal_position,
                                       goal_orientation, start_velocity, start_angular_velocity)
        if filter_changes and not frame.identity:
            raise ValueError("filter_changes needs scaling='none' (with 'similarity' a goal "
                             "change maps the movement anew)")
        runner = self.dmp_.start(start=x0, start_velocity=xd0, goal=frame.anchor,
                                 duration=duration, filter_changes=filter_changes)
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
            return stepped_rollout(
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
        return pose_samples(Trajectory._from_checked(traj.t, y, yd, ydd), frame.reference)

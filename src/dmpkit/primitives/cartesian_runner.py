r"""The runner of a discrete pose movement: one step at a time, with goal changes and coupling.

:class:`CartesianRunner` advances a pose movement of a
:class:`~dmpkit.primitives.cartesian_discrete.CartesianDMP`: a discrete runner of the six DOF
``x = (p, r)``, mapped to the replay by the spatial scaling (:mod:`dmpkit.primitives.
cartesian_scaling`), the orientation ``Exp(r) q_ref`` of Ude et al. (2014) [1]_ in the
formulation of Koutras and Doulgeri [2]_, never integrated. :func:`stepped_rollout` collects the
states of a runner stepped with coupling terms.

References
----------
.. [1] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
.. [2] Koutras, L., Doulgeri, Z. (2020). A correct formulation for the orientation dynamic movement
   primitives for robot control in the Cartesian space. Conference on Robot Learning (CoRL 2019),
   PMLR 100.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dmpkit._validation import grid_steps, positive_float, python_steps, state_vector, vector
from dmpkit.numerics import quaternion as quat
from dmpkit.primitives.cartesian_pose import (
    CartesianState,
    PoseTrajectory,
    chart_rates,
    unit_quaternion,
    world_rates,
)
from dmpkit.primitives.cartesian_scaling import PoseFrame
from dmpkit.primitives.discrete import DiscreteRunner


def stepped_rollout(runner, terms, dt, t_end) -> PoseTrajectory:
    """Step ``runner`` with position coupling ``terms`` and collect its states.

    Parameters
    ----------
    runner : CartesianRunner
        A movement at its start.
    terms : sequence of coupling terms
        Position terms ``term(t, y, yd, tau) -> (3,)``; a term with a ``check_goal`` method is
        first shown the goal position.
    dt : float
        Step length (> 0).
    t_end : float or None
        How long to step (default: the movement's duration).

    Returns
    -------
    PoseTrajectory
        The states at ``k dt``, ``k = 0 ... floor(t_end / dt)``.
    """
    dt = positive_float(dt, "dt")
    runner.runner._check_step(dt)
    t_end = runner.duration if t_end is None else positive_float(t_end, "t_end")
    # Each sample is held as a state of six small arrays in a list: about 100 floats' worth.
    n_steps = grid_steps(t_end, dt, 1, 100, "a stepped pose rollout")
    python_steps(t_end / dt, f"a stepped pose rollout of {t_end:g} s every {dt:g} s",
                 "use a larger dt or a shorter t_end")
    for term in terms:
        check = getattr(term, "check_goal", None)
        if check is not None:
            check(runner.goal_position_target)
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

    Accepted ranges: those of the discrete runner (a step of at most a twentieth of the
    duration, a duration in ``[1e-9, 1e9]`` s, positions, velocities and coupling terms of
    magnitude at most ``1e100``); anything outside is refused with a ``ValueError``, and within,
    every returned value is finite. The states returned hold the caller's arrays: changing them
    never changes the runner.
    """

    def __init__(self, runner: DiscreteRunner, frame: PoseFrame) -> None:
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
        """The current desired pose and its rates (the caller's copy)."""
        return _copied(self._state)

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
        """Movement duration (read-only; :meth:`set_duration` changes it)."""
        return self.runner.duration

    def set_duration(self, duration: float) -> None:
        """Change the movement's duration: ``tau`` is rescaled for the rest of the movement."""
        self.runner.set_duration(duration)

    @property
    def goal_position_target(self) -> np.ndarray:
        """The goal position the (filtered) goal is heading for, (3,); as ``goal_target``."""
        return self._target()[:3]

    @property
    def goal_orientation_target(self) -> np.ndarray:
        """The goal orientation the (filtered) goal is heading for, a unit quaternion (4,)."""
        return quat.product(quat.exp(self._target()[3:]), self.reference)

    def _target(self) -> np.ndarray:
        return self.runner.goal_target if self.frame.identity else self.frame.goal.copy()

    def _chart(self, orientation: np.ndarray, name: str, near: np.ndarray) -> np.ndarray:
        q = unit_quaternion(orientation, name)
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
            target[:3] = state_vector(position, "position", 3)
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
        y = np.concatenate([state_vector(position, "position", 3), r])
        yd = chart_rates(r, velocity, angular_velocity)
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
        measured_position: np.ndarray | None = None,
        measured_orientation: np.ndarray | None = None,
        alpha_phase_stop: float = 0.0,
        alpha_pull: float = 0.0,
    ) -> CartesianState:
        """Advance by ``dt`` and return the new desired pose and rates.

        Phase stopping (Ijspeert et al. 2013, Section 3.2) acts as in
        :meth:`DiscreteRunner.step <dmpkit.primitives.discrete_runner.DiscreteRunner.step>` on
        the six DOF ``x = (p, r)``: with a measured pose the phase runs slower by ``1 +
        alpha_phase_stop |x~ - x|^2`` and ``alpha_pull (x~ - x)`` pulls the plan towards it,
        with ``x~`` the measured position and the measured orientation's rotation vector (the
        branch nearest the plan's, in the runner's chart; mapped into the learned frame with
        ``scaling="similarity"``). A part not measured is taken as the plan's (no error).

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
        measured_position : array (3,), optional
        measured_orientation : array (4,), optional
            The measured pose for phase stopping (either or both).
        alpha_phase_stop, alpha_pull : float
            Gains ``alpha_px`` and ``alpha_py`` of phase stopping.
        """
        measured = None
        if measured_position is not None or measured_orientation is not None:
            y = self._y.copy()
            if measured_position is not None:
                y[:3] = state_vector(measured_position, "measured_position", 3)
            if measured_orientation is not None:
                y[3:] = self._chart(measured_orientation, "measured_orientation", y[3:])
            measured = self.frame.to_inner(y, np.zeros(6))[0]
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
        y, yd, ydd = self.runner.step(
            dt, coupling=total, phase_coupling=phase_coupling, measured=measured,
            alpha_phase_stop=alpha_phase_stop, alpha_pull=alpha_pull,
        )
        self._state = self._state_of(y, yd, ydd)
        return _copied(self._state)


def _copied(state: CartesianState) -> CartesianState:
    """Return a state of new arrays: what a runner hands out is never its own."""
    return CartesianState(*(np.array(a, copy=True) for a in state))

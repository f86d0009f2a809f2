r"""The online execution of a discrete DMP: :class:`DiscreteRunner`, advanced step by step.

A runner holds the phase, the transformation state of every DOF and the (optionally filtered)
goal of one movement. Each step evaluates the forcing term at the current phase and applies the
exact step map of the transformation system, with the coupling terms and phase stopping of
Ijspeert et al. (2013) [1]_ and the moving goal of Hoffmann et al. (2009) [2]_.

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
.. [2] Hoffmann, H., Pastor, P., Park, D.-H., Schaal, S. (2009). Biologically-inspired dynamical
   systems for movement generation: automatic real-time goal adaptation and obstacle avoidance.
   IEEE International Conference on Robotics and Automation, 2587-2592.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from dmpkit._jit import USE_NUMBA, warm
from dmpkit._validation import (
    MIN_STEP_RATIO,
    MIN_STEPS_PER_DURATION,
    STATE_LIMIT,
    TIME_RANGE,
    bounded_float,
    bounded_scalar,
    finite_learned,
    flag,
    gain,
    positive_float,
    runner_step,
    state_vector,
    vector,
)
from dmpkit.data.trajectory import Trajectory, check_times
from dmpkit.numerics.forcing import (
    forcing,
    free_running_rollout,
    free_running_step,
    step_constants,
    with_step,
)
from dmpkit.numerics.phase import (
    phase_at,
    phase_transition,
    step_phase,
)
from dmpkit.numerics.transformation import (
    GOAL,
    U_Y,
    U_Z,
    outputs,
    step_map,
)
from dmpkit.primitives.discrete_plan import DiscreteConfig, _Plan
from dmpkit.primitives.discrete_transport import transport_weights
from dmpkit.primitives.formulations import get_formulation
from dmpkit.primitives.limits import Limits, saturate

if TYPE_CHECKING:
    from dmpkit.primitives.discrete import DiscreteDMP


def resolve_movement(
    dmp: DiscreteDMP,
    start: np.ndarray | None = None,
    start_velocity: np.ndarray | None = None,
    goal: np.ndarray | None = None,
    duration: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Return ``(start, start_velocity, goal, duration)`` of a replay, defaults the demos'.

    Parameters
    ----------
    dmp : DiscreteDMP
        A fitted model.
    start, goal : arrays (D,), optional
        Default :attr:`DiscreteDMP.start_` and :attr:`DiscreteDMP.goal_`.
    start_velocity : array (D,), optional
        Default the demonstrations' initial velocity expressed at the replay's speed,
        ``start_velocity_ * duration_ / duration``. In the amplitude-scaled formulations
        (``ijspeert2013``, ``schaal2003``), whose forcing term scales with ``g - y0``, it is
        scaled the same way, per DOF, by ``(g - y0) / (goal_ - start_)``: the replay is then the
        demonstration's movement scaled by that ratio, and a demonstration that starts in
        motion reaches a moved goal as one at rest does. A DOF whose demonstrated amplitude is
        zero (to ``1e-12`` of its start and goal) keeps the unscaled velocity.
    duration : float, optional
        Default :attr:`DiscreteDMP.duration_`.
    """
    dmp.check_fitted()
    n = dmp.n_dof_
    duration = dmp.duration_ if duration is None else positive_float(duration, "duration")
    start = dmp.start_.copy() if start is None else vector(start, "start", n)
    goal = dmp.goal_.copy() if goal is None else vector(goal, "goal", n)
    if start_velocity is None:
        # The demo's initial velocity, expressed at the replay's speed.
        start_velocity = dmp.start_velocity_ * (dmp.duration_ / duration)
        if get_formulation(dmp.formulation).amplitude_scaled:
            start_velocity = start_velocity * amplitude_ratio(
                dmp.goal_ - dmp.start_, goal - start,
                np.abs(dmp.start_) + np.abs(dmp.goal_),
            )
    else:
        start_velocity = vector(start_velocity, "start_velocity", n)
    return start, start_velocity, goal, duration


def amplitude_ratio(
    demonstrated: np.ndarray, new: np.ndarray, scale: np.ndarray
) -> np.ndarray:
    """Return ``new / demonstrated`` per DOF, 1 where the demonstrated amplitude is zero.

    Zero means at most ``1e-12 (1 + scale)`` in magnitude (``scale``: the DOF's magnitude).
    """
    degenerate = np.abs(demonstrated) <= 1e-12 * (1.0 + scale)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio = np.where(degenerate, 1.0, new / np.where(degenerate, 1.0, demonstrated))
    return ratio


def movement_plan(
    config: DiscreteConfig, centres: np.ndarray, widths: np.ndarray, weights: np.ndarray
) -> _Plan:
    """Return the plan a runner steps: a model's frozen configuration and fitted kernels.

    With the ``minjerk`` formulation the plan also holds the weights of its minimum-jerk
    transport term (:func:`~dmpkit.primitives.discrete_transport.transport_weights`).
    """
    form = get_formulation(config.formulation)
    system = config.phase_system
    transport = None
    if form.transport:
        transport = transport_weights(
            system, config.alpha_z, config.beta_z, config.convergence, centres, widths
        )
    return _Plan(
        form=form, system=system, alpha_z=config.alpha_z, beta_z=config.beta_z,
        goal_gain=config.alpha_goal, convergence=config.convergence, centres=centres,
        widths=widths, weights=weights, transport=transport,
    )


class DiscreteRunner:
    """A movement of a :class:`DiscreteDMP` in progress, advanced by :meth:`step`.

    Made by :meth:`DiscreteDMP.start` or, with the same keywords, ``DiscreteRunner(dmp, ...)``.
    The runner holds the phase, the transformation state ``(y, z)`` of every DOF and the
    (optionally filtered) goal. Its state is read-only (:attr:`y`, :attr:`yd`, :attr:`ydd`,
    :attr:`z`, :attr:`goal`); between steps the goal (:meth:`set_goal`), the duration
    (:meth:`set_duration`) and the state itself (:meth:`set_state`) may be changed, and each step
    may add coupling terms.

    Accepted ranges: a step ``dt`` from ``1e-12 tau`` (the step matrices' resolution) to a
    twentieth of the duration (the longest step :meth:`DiscreteDMP.rollout` accepts; a longer one
    does not resolve the forcing term and is refused, not sub-stepped); a duration in ``[1e-9,
    1e9]`` s; positions, velocities, goals, coupling terms and phase-stopping gains of magnitude
    at most ``1e100`` (:data:`~dmpkit._validation.STATE_LIMIT`; the phase's slowing factor too),
    and a model whose learned arrays are finite and
    within that bound. Anything outside is refused with a ``ValueError``; within, every returned
    value is finite. The arrays returned (by :meth:`step` and the state's properties) are the
    caller's: changing them never changes the runner.

    Parameters
    ----------
    dmp : DiscreteDMP
        A fitted model; the runner keeps its own copy of the learned arrays and reads the
        hyperparameters from its frozen :attr:`~DiscreteDMP.config`.
    start, start_velocity, goal, duration : optional
        As for :meth:`DiscreteDMP.rollout` (default the demonstrations').
    filter_changes : bool
        Move the goal of :meth:`set_goal` through the goal filter (default False: it jumps).
    alpha_filter : float, optional
        The filter's gain (default the model's ``alpha_goal``, ``alpha_z / 2``).
    limits : Limits, optional
        Position, velocity and acceleration limits of the commanded state, applied after
        every step (:mod:`dmpkit.primitives.limits`: the state saturates, and the phase slows
        while saturated with ``phase_stop`` > 0). A runner with limits always takes the general
        step (not the compiled free-running one).
    """

    def __init__(
        self,
        dmp: DiscreteDMP,
        *,
        start: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        duration: float | None = None,
        filter_changes: bool = False,
        alpha_filter: float | None = None,
        limits: Limits | None = None,
    ) -> None:
        start, start_velocity, goal, duration = resolve_movement(
            dmp, start, start_velocity, goal, duration
        )
        _check_movement(dmp, start, start_velocity, goal, duration)
        config = dmp.config
        # The runner's own copy of the learned arrays: refitting or editing the model later
        # does not reach a movement in progress.
        plan = movement_plan(
            config, dmp.centres_.copy(), dmp.widths_.copy(), np.array(dmp.weights_, copy=True)
        )
        if alpha_filter is not None:
            plan = replace(plan, goal_gain=gain(alpha_filter, "alpha_filter"))
        if limits is not None and not isinstance(limits, Limits):
            raise TypeError(f"limits must be a Limits, got {type(limits).__name__}")
        bounds = None if limits is None else limits.resolved(goal.size)
        self._build(plan, start, start_velocity, goal, duration, filter_changes, bounds)

    @classmethod
    def _from_plan(cls, plan, start, start_velocity, goal, duration, filter_changes=False):
        """Return a runner of resolved arguments (the model's own rollout takes this path)."""
        runner = cls.__new__(cls)
        runner._build(plan, start, start_velocity, goal, duration, filter_changes)
        return runner

    def _build(
        self, plan, start, start_velocity, goal, duration, filter_changes, bounds=None
    ) -> None:
        self._started = (
            plan, start.copy(), np.array(start_velocity, float), goal.copy(), float(duration),
            filter_changes, bounds,
        )
        self._bounds = bounds
        self._saturation = np.zeros(goal.size)
        self._plan = self._base_plan = plan
        self._channel = U_Y if plan.form.velocity_form else U_Z
        ch = self._channel
        self._layout = ("y", "z", (ch, "p0"), (ch, "m0"), (ch, "p1"), (ch, "m1"))
        self._fast_key = None
        self._gate_index = 1 if plan.system.n_state == 2 else 0
        self.start_position = start.copy()
        self._filter = flag(filter_changes, "filter_changes")
        self._target = goal.copy()
        self._goal = goal.copy()
        self._goal_stage = goal.copy()
        self.t = 0.0
        self._tau = plan.tau_for(duration)
        self._duration = float(duration)
        self._longest = _longest_step(self._duration)
        self.phase_state = plan.system.initial_state()
        self._set_span(goal)
        self._still = np.zeros(goal.size)
        self._rates_key = None
        # y, z, u and du/dt in one buffer, updated in place by every step.
        self._state = np.empty((4, goal.size))
        self._yz = self._state[:2]
        self._u, self._du = self._state[2], self._state[3]
        u, du = self._forcing_now(self._tau, 0.0, None)
        self._yz[0] = start
        self._yz[1] = self._tau * start_velocity - (u if self._channel == U_Y else 0.0)
        self._yd, self._ydd = self._outputs_now(u, du)
        # Compile the step kernel now (or load it from the cache), never inside a control tick.
        warm(free_running_step, self._warm_arguments)

    # ------------------------------------------------------------------ copies
    def __getstate__(self) -> dict:
        """Return the attributes for ``pickle`` and ``copy``, less the views of the buffer."""
        state = self.__dict__.copy()
        for view in ("_yz", "_u", "_du"):
            state.pop(view, None)
        return state

    def __setstate__(self, state: dict) -> None:
        """Restore the attributes and make the views of the buffer again (a copy's own)."""
        self.__dict__.update(state)
        self._yz = self._state[:2]
        self._u, self._du = self._state[2], self._state[3]

    # ------------------------------------------------------------------ state
    @property
    def y(self) -> np.ndarray:
        """Desired position (read-only; :meth:`set_state` overwrites it)."""
        return self._yz[0].copy()

    @property
    def z(self) -> np.ndarray:
        """Scaled velocity state ``z`` of the transformation system (read-only)."""
        return self._yz[1].copy()

    @property
    def yd(self) -> np.ndarray:
        """Desired velocity (read-only; :meth:`set_state` overwrites it)."""
        return self._yd.copy()

    @property
    def ydd(self) -> np.ndarray:
        """Desired acceleration (read-only: the transformation system's output)."""
        return self._ydd.copy()

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom."""
        return int(self._yz.shape[1])

    @property
    def phase(self) -> float:
        """Current phase ``s``."""
        return float(self._plan.system.phase(self.phase_state))

    @property
    def duration(self) -> float:
        """Movement duration (read-only; :meth:`set_duration` changes it)."""
        return self._duration

    def set_duration(self, duration: float) -> None:
        """Change the movement's duration: ``tau`` is rescaled for the rest of the movement.

        The planned velocity stays continuous (``tau dy/dt = z + u_y`` is kept). The duration
        must lie in ``[1e-9, 1e9]`` s; it also bounds the step (at most a twentieth of it).
        """
        value = bounded_float(duration, "duration", *TIME_RANGE, why="seconds")
        tau = self._plan.tau_for(value)
        # Keep the planned velocity continuous: tau dy/dt = z + u_y.
        u_y = self._u if self._channel == U_Y else 0.0
        self._yz[1] = (self._yz[1] + u_y) * (tau / self._tau) - u_y
        self._tau, self._duration = tau, value
        self._longest = _longest_step(value)
        self._rates_key = None

    @property
    def tau(self) -> float:
        """Temporal scaling ``tau`` of the movement."""
        return self._tau

    @property
    def filter_changes(self) -> bool:
        """Whether :meth:`set_goal` moves the goal through the goal filter."""
        return self._filter

    @property
    def alpha_filter(self) -> float | None:
        """Gain ``alpha_g`` of the goal filter (None without it)."""
        return self._base_plan.goal_gain if self._filter else None

    @property
    def goal(self) -> np.ndarray:
        """The goal ``g`` now, (D,) (the filtered one on its way to :attr:`goal_target`)."""
        return self._goal.copy()

    @property
    def goal_target(self) -> np.ndarray:
        """The goal the (filtered) goal is heading for, (D,)."""
        return self._target.copy()

    def set_goal(self, goal: np.ndarray) -> None:
        """Move the goal, the movement's attractor (the rhythmic DMP's baseline).

        With ``filter_changes`` the effective goal ``g`` follows the new goal ``G`` through two
        cascaded first-order stages, ``tau dh/dt = alpha_g (G - h)`` and ``tau dg/dt = alpha_g (h -
        g)``: the first is the goal filter of Ijspeert et al. (2013), the second makes ``dg/dt``
        continuous as well. The acceleration forms' ``ydd`` depends on ``g`` and the velocity form's
        (``schaal2003``) on ``dg/dt``, so neither acceleration jumps. Without the filter the goal
        jumps.
        """
        goal = state_vector(goal, "goal", self.n_dof)
        self._target = goal
        if not self._filter:
            self._goal = goal.copy()
            self._set_span(goal)
        self._rates_key = None

    def set_state(self, y: np.ndarray, yd: np.ndarray | None = None) -> None:
        """Overwrite the planned position (and velocity) with, e.g., the measured robot state.

        Both are checked before either is set: a rejected call leaves the runner as it was.
        """
        y = state_vector(y, "y", self.n_dof)
        if yd is not None:
            yd = state_vector(yd, "yd", self.n_dof)
        self._yz[0] = y
        if yd is not None:
            self._yz[1] = self._tau * yd - (self._u if self._channel == U_Y else 0.0)
            self._yd = yd

    # ------------------------------------------------------------------ time
    def reset(self) -> None:
        """Go back to the movement as started: ``t = 0``, the initial phase and state.

        Start, start velocity, goal and duration are those the runner was started with (changes
        by :meth:`set_goal`, :meth:`set_duration` and :meth:`set_state` are undone).
        """
        self._build(*self._started)

    def set_time(self, t: float, *, dt: float = 0.001) -> None:
        r"""Move the movement to time ``t`` of its free-running replay.

        The runner is :meth:`reset` and then takes ``n = ceil(t / dt)`` free-running steps of
        ``t / n`` (no coupling, the goal as started; the limits, if any, act on them): without
        limits its phase, state and :attr:`t` are then
        those of :meth:`DiscreteDMP.rollout` with that step at ``t``, to rounding (the same
        exact step map). Against a rollout of another step they differ by the discretisation of
        the forcing term over a step (the step map holds it as a cubic Hermite polynomial), of
        order ``dt^4``.

        Parameters
        ----------
        t : float
            Time (s), from 0 to ``1e9``.
        dt : float
            The longest step of the replay to ``t`` (default 1 ms, the rollout's default), at
            most a twentieth of the duration.
        """
        t = bounded_float(t, "t", 0.0, TIME_RANGE[1], why="seconds")
        dt = positive_float(dt, "dt")
        self.reset()
        if t == 0.0:
            return
        n = max(1, int(np.ceil(t / dt - 1e-9)))
        step = t / n
        self._check_step(step)
        if USE_NUMBA and self._bounds is None:
            self._replay(step, n)
        else:  # with limits: the limited steps
            for _ in range(n):
                self.step(step)
        self.t = t

    def set_phase(self, phase: float, *, dt: float = 0.001) -> None:
        """Move the movement to the time at which its canonical system reaches ``phase``.

        The time is found on the free-running phase (exact) and the runner moves there by
        :meth:`set_time`, so :attr:`phase` equals ``phase`` to the root finder's ``1e-12`` of
        the duration. ``phase`` must lie between the phase at the start (1 for the exponential
        system, 0 for the second-order one) and the limit it only approaches (0 or 1).
        """
        from scipy.optimize import brentq

        system, tau = self._base_plan.system, self._started_tau()
        first = float(system.phase(system.initial_state()))
        last = 1.0 - first
        target = bounded_float(phase, "phase", min(first, last), max(first, last))
        if target == last:
            raise ValueError(
                f"phase must differ from {last:g}, which the canonical system only approaches"
            )

        def remaining(time: float) -> float:
            return float(system.phase(phase_at(system, np.array([time]), tau)[0])) - target

        if target == first:
            self.set_time(0.0, dt=dt)
            return
        hi = self._started[4]
        while np.sign(remaining(hi)) == np.sign(remaining(0.0)):
            hi *= 2.0
            if hi > TIME_RANGE[1]:
                raise ValueError(f"phase {target:g} is not reached within {TIME_RANGE[1]:g} s")
        time = brentq(remaining, 0.0, hi, xtol=1e-12 * self._started[4], rtol=1e-15)
        self.set_time(time, dt=dt)

    def _started_tau(self) -> float:
        return self._started[0].tau_for(self._started[4])

    # ------------------------------------------------------------------ internals
    def _check_step(self, dt: float) -> None:
        """Refuse a step outside ``[1e-12 tau, duration / 20]`` (see the class)."""
        runner_step(
            dt, self._tau, self._longest,
            f"a twentieth of the movement's duration ({self._duration:g} s)",
        )

    def _forcing_now(self, tau_phase: float, phase_coupling: float, dgoal):
        """Return the forcing input and rate at the current phase (cached while unchanged)."""
        key = (tau_phase, phase_coupling)
        if dgoal is None and key == self._rates_key:
            return self._u, self._du
        u, du = self._forcing_at(self.phase_state, self._goal, dgoal, tau_phase, phase_coupling)
        self._u[:] = u
        self._du[:] = du
        self._rates_key = None if dgoal is not None else key
        return self._u, self._du

    def _set_span(self, goal: np.ndarray) -> None:
        self._plan = self._base_plan.for_goal(goal, self.start_position)
        self._span = goal - self.start_position
        self._amplitude = self._plan.amplitude(goal, self.start_position)
        self._fixed = np.array([self._amplitude, self._span, goal])
        self._fast_key = None  # the step kernel's constants hold the goal

    def _forcing_at(self, phase_state, goal, dgoal, tau_phase, phase_coupling):
        plan = self._plan
        system = plan.system
        rates = system.rates(phase_state, tau_phase, phase_coupling)
        if dgoal is None:
            amplitude, span, dgoal = self._amplitude, self._span, self._still
        else:
            amplitude, span = plan.amplitude(goal, self.start_position), goal - self.start_position
            plan = self._base_plan.for_goal(goal, self.start_position)
        phase = (
            system.phase(phase_state)[None], system.phase(rates)[None],
            system.gate(phase_state)[None], system.gate(rates)[None],
        )
        u, du = forcing(
            *phase, plan.centres, plan.widths, plan.weights, amplitude, span, dgoal, plan.spring,
            plan.amplitude_rate,
        )
        transport = self._base_plan.transport
        if transport is not None and np.any(dgoal):
            # d/dt of (g - y0) gate Phi(s; v) through the moving goal.
            none = np.zeros(1)
            carried, _ = forcing(
                *phase, plan.centres, plan.widths, transport[None], np.ones(1), none, none, 0.0,
                0.0,
            )
            du = du + carried[0, 0] * dgoal
        return u[0], du[0]

    def _goal_moving(self) -> bool:
        return not (
            np.array_equal(self._goal, self._target)
            and np.array_equal(self._goal_stage, self._target)
        )

    def _constants(self, dt: float, previous: np.ndarray | None = None) -> np.ndarray:
        """Return the step kernel's packed constants (:func:`step_constants`) for step ``dt``.

        ``previous``: the constants of another step length at the same ``tau`` and goal, of
        which only the step's parts are replaced (:func:`with_step`).
        """
        plan = self._plan
        phi, offset = phase_transition(plan.system, dt / self._tau)
        a, b = plan.system.matrices
        layout = (*self._layout, (GOAL, "const"))
        step = step_map(plan.alpha_z, plan.beta_z, self._tau, dt, layout)
        pack = np.column_stack([phi, offset, a, b])
        if previous is not None:
            return with_step(previous, step, pack)
        params = np.array([self._tau, self._gate_index, plan.spring, plan.amplitude_rate])
        return step_constants(
            pack, plan.basis, plan.weights_t, plan.floor_sums, self._fixed, params, step
        )

    def _warm_arguments(self) -> tuple:
        """Arguments of the step kernel of the types a step passes, on copies of the state."""
        return self.phase_state.copy(), self._constants(1.0), self._state.copy()

    def _replay(self, dt: float, n_steps: int) -> Trajectory:
        """Take ``n_steps`` free-running steps of ``dt`` in one compiled call.

        They start from the current state; returns a trajectory that starts with it.
        """
        # The trajectory's own check of its times (the trajectory is built unchecked below).
        times = check_times(self.t + np.arange(n_steps + 1) * dt, "the rollout's times")
        out = np.empty((3, n_steps + 1, self.n_dof))
        out[0, 0], out[1, 0], out[2, 0] = self._yz[0], self._yd, self._ydd
        free_running_rollout(self.phase_state, self._constants(dt), self._state, out)
        if not np.all(np.isfinite(out[:, -1])):
            # A non-finite forcing value stays in every later sample of the linear recursion.
            _check_forcing(out, out, self._plan, self._goal, self.start_position)
        self.t = float(times[-1])
        self._yd, self._ydd = out[1, -1].copy(), out[2, -1].copy()
        # Finite (checked above) and shaped by construction.
        return Trajectory._from_checked(times, out[0], out[1], out[2])

    def _free_step(self, dt: float):
        """Take the common step, uncoupled with a fixed goal, as one compiled kernel call."""
        key = (dt, self._tau)
        if key != self._fast_key:
            # A new dt at the same tau and goal (a measured tick length) replaces the step's
            # parts of the constants only.
            kept = self._fast_key is not None and self._fast_key[1] == self._tau
            self._fast = self._constants(dt, self._fast if kept else None)
            self._fast_key = key
        if self._rates_key != (self._tau, 0.0):
            self._forcing_now(self._tau, 0.0, None)
        out = free_running_step(self.phase_state, self._fast, self._state)
        self.t += dt
        self._yd = out[1]
        self._ydd = out[2]
        # The caller's copy (never the runner's state); rows by index: three views, cheaper than
        # unpacking the array by iteration.
        mine = out.copy()
        return mine[0], mine[1], mine[2]

    def _outputs_now(self, u, du):
        plan = self._plan
        vel = self._channel == U_Y
        zero = np.zeros_like(u)
        return outputs(
            self._yz[0], self._yz[1], u if vel else zero, du if vel else zero,
            zero if vel else u, self._goal, plan.alpha_z, plan.beta_z, self._tau,
        )

    def step(
        self,
        dt: float,
        *,
        coupling: np.ndarray | None = None,
        phase_coupling: float = 0.0,
        measured: np.ndarray | None = None,
        alpha_phase_stop: float = 0.0,
        alpha_pull: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""Advance the movement by ``dt`` and return the new desired ``(y, yd, ydd)``.

        With the coupling terms and phase stopping of Ijspeert et al. (2013), Section 3.2, the
        step integrates

        .. math::

            \tau \dot z = \alpha_z (\beta_z (g - y) - z) + f + C_t, \qquad
            \tau \dot y = z + \alpha_{py} (\tilde y - y), \qquad
            \tau \dot x = \frac{-\alpha_x x + C_c}{1 + \alpha_{px} \lVert \tilde y - y
            \rVert^2}

        (shown for the exponential phase; the second-order phase is slowed by the same factor).

        Parameters
        ----------
        dt : float
            Step length (> 0); may change from step to step.
        coupling : array (D,), optional
            Transformation coupling ``C_t`` added to ``tau dz/dt`` (Ijspeert et al. 2013, Section
            3.2), held over the step.
        phase_coupling : float
            Canonical coupling ``C_c`` added to ``tau dx/dt``, held over the step.
        measured : array (D,), optional
            Measured position ``y~`` for phase stopping (Ijspeert et al. 2013): the phase runs
            slower by ``1 + alpha_phase_stop |y~ - y|^2`` and ``alpha_pull (y~ - y)`` is added to
            ``tau dy/dt``, pulling the plan towards the robot.
        alpha_phase_stop, alpha_pull : float
            Gains ``alpha_px`` and ``alpha_py`` of phase stopping.

        Notes
        -----
        The phase is advanced exactly; the forcing input is evaluated at both ends of the step
        with its analytic rate, and the transformation system is integrated exactly with the
        forcing and the goal held as cubic Hermite polynomials, by the same step matrices that
        ``rollout`` uses (:func:`dmpkit.numerics.transformation.step_map`).
        """
        if type(dt) is not float:
            if isinstance(dt, bool) or not isinstance(dt, (int, np.floating, np.integer)):
                raise TypeError(f"dt must be a real number, got {type(dt).__name__}")
            dt = float(dt)
        if not 0.0 < dt < np.inf:
            raise ValueError(f"dt must be > 0 and finite, got {dt}")
        if not MIN_STEP_RATIO * self._tau <= dt <= self._longest:
            self._check_step(dt)
        if (
            USE_NUMBA
            and coupling is None
            and measured is None
            and not phase_coupling
            and not (self._filter and self._goal_moving())
            and self._bounds is None
        ):
            return self._free_step(dt)
        plan = self._plan
        system = plan.system
        tau_phase = self._tau
        layout = self._layout
        rows = [None, None, None, None, None, None]
        if phase_coupling:
            phase_coupling = bounded_scalar(phase_coupling, "phase_coupling")
        if measured is not None:
            error = state_vector(measured, "measured", self.n_dof) - self._yz[0]
            stop = bounded_float(alpha_phase_stop, "alpha_phase_stop", 0.0, STATE_LIMIT)
            slowing = 1.0 + stop * float(error @ error)
            if not slowing <= STATE_LIMIT:
                raise ValueError(
                    f"alpha_phase_stop ({stop:g}) times the squared tracking error of measured "
                    f"({float(error @ error):g}) must be at most {STATE_LIMIT:g}"
                )
            tau_phase = self._tau * slowing
            layout += ((U_Y, "const"),)
            rows.append(bounded_float(alpha_pull, "alpha_pull", 0.0, STATE_LIMIT) * error)
        if self._bounds is not None and self._bounds[4] > 0.0:
            # Phase stopping by the previous step's saturation (dmpkit.primitives.limits).
            error = self._saturation
            tau_phase = tau_phase * min(1.0 + self._bounds[4] * float(error @ error),
                                        STATE_LIMIT)
        if coupling is not None:
            layout += ((U_Z, "const"),)
            rows.append(state_vector(coupling, "coupling", self.n_dof))
        goal0 = self._goal
        if self._filter and self._goal_moving():
            # Exact solution of the cascade over the step (equal rates r = alpha_g / tau).
            rate = plan.goal_gain / self._tau
            stage0 = self._goal_stage - self._target
            lag0 = goal0 - self._target
            decay = np.exp(-rate * dt)
            stage1 = stage0 * decay
            lag1 = (lag0 + stage0 * (rate * dt)) * decay
            settled = np.max(np.abs(lag1) + np.abs(stage1)) <= 1e-13 * (
                1.0 + np.max(np.abs(self._target))
            )
            goal1 = self._target.copy() if settled else self._target + lag1
            self._goal_stage = self._target.copy() if settled else self._target + stage1
            dgoal0 = rate * (stage0 - lag0)
            dgoal1 = np.zeros_like(goal1) if settled else rate * (stage1 - lag1)
            layout += ((GOAL, "p0"), (GOAL, "m0"), (GOAL, "p1"), (GOAL, "m1"))
            rows += [goal0, dgoal0, goal1, dgoal1]
        else:
            goal1 = goal0
            dgoal0 = dgoal1 = None
            layout += ((GOAL, "const"),)
            rows.append(goal0)
        u0, du0 = self._forcing_now(tau_phase, phase_coupling, dgoal0)
        phase1 = step_phase(system, self.phase_state, dt, tau_phase, phase_coupling)
        u1, du1 = self._forcing_at(phase1, goal1, dgoal1, tau_phase, phase_coupling)
        rows[0], rows[1] = self._yz
        rows[2], rows[3], rows[4], rows[5] = u0, du0, u1, du1
        step = step_map(plan.alpha_z, plan.beta_z, self._tau, dt, layout)
        result = step @ np.array(rows)
        if self._bounds is not None:
            y, v, a, saturated = saturate(
                self._bounds, dt, self._yz[0], self._yd, result[0], result[2], result[3]
            )
            self._saturation = (result[0] - y) + self._tau * (result[2] - v)
            if saturated:
                # The saturated state is the runner's: tau dy/dt = z + u_y.
                result[0], result[2], result[3] = y, v, a
                result[1] = self._tau * v - (u1 if self._channel == U_Y else 0.0)
        self._yz[:] = result[:2]
        self._yd, self._ydd = result[2], result[3]
        if dgoal1 is not None:
            self._set_span(goal1)
        self._goal = goal1
        self.phase_state = phase1
        self._u[:] = u1
        self._du[:] = du1
        self._rates_key = None if dgoal1 is not None else (tau_phase, phase_coupling)
        self.t += dt
        return result[0].copy(), result[2].copy(), result[3].copy()


# ---------------------------------------------------------------------- helpers


def _longest_step(duration: float) -> float:
    """Return the longest step of a movement of ``duration`` s: a twentieth (to rounding)."""
    return duration / MIN_STEPS_PER_DURATION * (1.0 + 1e-12)


def _check_movement(dmp, start, start_velocity, goal, duration) -> None:
    """Refuse a movement outside the runner's accepted ranges (see :class:`DiscreteRunner`)."""
    finite_learned({"weights_": dmp.weights_, "centres_": dmp.centres_, "widths_": dmp.widths_})
    bounded_float(duration, "duration", *TIME_RANGE, why="seconds")
    for name, value in (("start", start), ("start_velocity", start_velocity), ("goal", goal)):
        state_vector(value, name, value.size)


def _check_forcing(
    u: np.ndarray, du: np.ndarray, plan: _Plan, goal: np.ndarray | None = None,
    start: np.ndarray | None = None,
) -> None:
    """Refuse a forcing term that is not finite.

    E.g. kernels so narrow that all of them vanish between their centres; the message names the
    model's parameters rather than a symptom downstream, or the goal and start when they are so
    large that the spring and the amplitude-scaled forcing overflow.
    """
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(du))):
        if goal is not None:
            with np.errstate(all="ignore"):
                scale = np.max(np.abs(np.concatenate([goal, start, goal - start])))
                scale *= plan.alpha_z * plan.beta_z * max(1.0, float(np.abs(plan.weights).max()))
            if not scale < 1e300:
                raise ValueError(
                    f"goal ({goal.tolist()}) and start ({start.tolist()}) are out of range: the "
                    "spring and the forcing term scaled by them overflow"
                )
        raise ValueError(
            "the model's forcing term is not finite: its kernels (widths from "
            f"{plan.widths.min():.3g} to {plan.widths.max():.3g}) or weights (largest "
            f"{np.abs(plan.weights).max():.3g}) are out of range"
        )



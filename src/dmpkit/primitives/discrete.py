"""Discrete (point-attractor) DMPs: learn from demonstrations, replay offline or step online.

A :class:`DiscreteDMP` is a thin handle on pure functions: the phase systems and basis of
:mod:`dmpkit.numerics`, the exact discretisation of the transformation system, the formulations
of :mod:`dmpkit.primitives.formulations` and the learners of :mod:`dmpkit.learning`. Offline
``rollout`` and online :class:`DiscreteRunner` steps go through the same step matrices and forcing
evaluation, so they agree to rounding error.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dmpkit._validation import (
    as_float_array,
    choice,
    positive_float,
    positive_int,
    vector,
)
from dmpkit.data.differentiation import differentiate, is_uniform
from dmpkit.data.trajectory import Trajectory
from dmpkit.learning.lwr import LEARNERS, fit_lwr, fit_ridge
from dmpkit.numerics.basis import (
    centres_in_time,
    gaussian_activations,
    normalized_design,
    normalized_shape,
)
from dmpkit.numerics.linear import cached_hermite_step, propagate
from dmpkit.numerics.phase import phase_at, phase_on_grid, step_phase
from dmpkit.numerics.transformation import input_contribution, outputs, step_matrices
from dmpkit.primitives.formulations import Formulation, get_formulation

DEFAULT_FORMULATION = "hoffmann2009"


class DegenerateAmplitudeWarning(UserWarning):
    """A DOF's goal (nearly) equals its start under an amplitude-scaled formulation."""


@dataclass(frozen=True)
class _PhaseSample:
    """Phase, gate and their time derivatives at a set of instants."""

    s: np.ndarray
    ds: np.ndarray
    gate: np.ndarray
    dgate: np.ndarray


class DiscreteDMP:
    """A multi-DOF discrete DMP on one shared phase (paper Eq. 4-6 and its later variants).

    Parameters
    ----------
    n_basis : int
        Number of Gaussian kernels per DOF (ignored by the ``"rfwr"`` learner, which grows its own).
    formulation : {"hoffmann2009", "schaal2003", "ijspeert2013"}
        Transformation system; see :mod:`dmpkit.primitives.formulations`. The default,
        ``"hoffmann2009"``, has no ``(g - y0)`` factor, so movements whose start equals their goal
        are learned and goals on the other side of the start are not mirrored.
    learner : {"ridge", "lwr"}
        ``"ridge"``: global regularised least squares on the normalised basis (the default, the
        most accurate); ``"lwr"``: per-kernel locally weighted regression, the paper's family.
    alpha_z, beta_z : float
        Transformation gains (default 25 and ``alpha_z / 4``, critical damping).
    alpha_phase : float, optional
        Canonical-system gain (default ``alpha_z`` for the second-order phase, ``alpha_z / 3`` for
        the exponential one).
    alpha_goal : float, optional
        Goal-filter gain of ``tau dg/dt = alpha_g (G - g)`` used by online goal changes (default
        ``alpha_z / 2``).
    width_scale : float
        Kernel standard deviation as a fraction of the centre spacing (0.55, as DCP07).
    ridge : float
        Relative regularisation of the ``"ridge"`` learner.
    convergence : float
        Fraction of the nominal movement completed at the demo's end, which fixes ``tau``
        (0.95 as in the paper).
    differentiation : {"auto", "savgol", "spline", "gradient"}
        How ``fit`` differentiates demonstrations given without velocities.

    Attributes
    ----------
    weights_ : array (D, K)
    centres_, widths_ : arrays (K,)
        Kernel centres ``c_i`` and widths ``h_i`` on the phase.
    start_, goal_, start_velocity_ : arrays (D,)
        The demonstrations' mean start, goal and initial velocity.
    duration_ : float
        The demonstrations' mean duration.
    """

    def __init__(
        self,
        n_basis: int = 50,
        formulation: str = DEFAULT_FORMULATION,
        *,
        learner: str = "ridge",
        alpha_z: float = 25.0,
        beta_z: float | None = None,
        alpha_phase: float | None = None,
        alpha_goal: float | None = None,
        width_scale: float = 0.55,
        ridge: float = 1e-10,
        convergence: float = 0.95,
        differentiation: str = "auto",
    ) -> None:
        self.n_basis = n_basis
        self.formulation = formulation
        self.learner = learner
        self.alpha_z = alpha_z
        self.beta_z = beta_z
        self.alpha_phase = alpha_phase
        self.alpha_goal = alpha_goal
        self.width_scale = width_scale
        self.ridge = ridge
        self.convergence = convergence
        self.differentiation = differentiation

    # ------------------------------------------------------------------ configuration
    def _config(self) -> tuple[Formulation, float, float]:
        """Validate the hyperparameters; return the formulation and the gains."""
        positive_int(self.n_basis, "n_basis")
        form = get_formulation(self.formulation)
        choice(self.learner, "learner", LEARNERS)
        alpha_z = positive_float(self.alpha_z, "alpha_z")
        beta_z = alpha_z / 4.0 if self.beta_z is None else positive_float(self.beta_z, "beta_z")
        positive_float(self.width_scale, "width_scale")
        positive_float(self.ridge, "ridge", allow_zero=True)
        conv = positive_float(self.convergence, "convergence")
        if conv >= 1.0:
            raise ValueError(f"convergence must be in (0, 1), got {conv}")
        return form, alpha_z, beta_z

    @property
    def phase_system(self):
        """The canonical system of the chosen formulation."""
        form, alpha_z, _ = self._config()
        if self.alpha_phase is not None:
            positive_float(self.alpha_phase, "alpha_phase")
        return form.make_phase(alpha_z, self.alpha_phase)

    @property
    def stiffness(self) -> float:
        """``K = alpha_z beta_z``."""
        _, alpha_z, beta_z = self._config()
        return alpha_z * beta_z

    @property
    def goal_gain(self) -> float:
        """``alpha_g`` of the goal filter."""
        if self.alpha_goal is None:
            return self.alpha_z / 2.0
        return positive_float(self.alpha_goal, "alpha_goal")

    def tau_for(self, duration: float) -> float:
        """Temporal scaling ``tau`` that makes the nominal system ``convergence`` done at
        ``duration`` (SPEC 1.3)."""
        duration = positive_float(duration, "duration")
        return self.phase_system.tau_for_duration(duration, self.convergence)

    @property
    def n_dof_(self) -> int:
        self._check_fitted()
        return int(self.weights_.shape[0])

    def _check_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise ValueError("this DiscreteDMP is not fitted yet: call fit(t, y) before rollout")

    # ------------------------------------------------------------------ learning
    def fit(
        self,
        t: np.ndarray | Trajectory | Sequence[Trajectory],
        y: np.ndarray | None = None,
        yd: np.ndarray | None = None,
        ydd: np.ndarray | None = None,
    ) -> DiscreteDMP:
        """Learn the forcing term from one or several demonstrations.

        Parameters
        ----------
        t : array (T,), Trajectory, or sequence of Trajectory
            Sample times (need not be uniform), or demonstrations. Several demonstrations are
            fitted jointly: their regression rows are stacked.
        y : array (T, D) or (T,)
            Positions, when ``t`` is an array.
        yd, ydd : arrays (T, D), optional
            Velocities and accelerations; differentiated from ``y`` when missing.

        Returns
        -------
        self

        Notes
        -----
        Each demonstration is translated so its start is ``y0`` and its goal is the last sample;
        ``tau`` makes the nominal system 95 % converged at its end (SPEC 1.3). The forcing target
        is ``f_target = tau^2 ydd - alpha_z (beta_z (g - y) - tau yd)`` for the acceleration forms,
        and the paper's ``f_target = tau yd - z_demo`` for ``schaal2003``, with ``z_demo`` the
        exact solution of ``tau dz/dt = alpha_z (beta_z (g - y_demo) - z)`` along the demo
        (started at ``tau yd(0)`` so a demo that begins in motion is matched from its first
        sample; for a demo at rest this is the paper's zero). The target minus the formulation's
        offset is regressed on ``A(g, y0) * gate * Phi(s)``.
        """
        form, alpha_z, beta_z = self._config()
        demos = _as_demos(t, y, yd, ydd, self.differentiation)
        n_dof = demos[0].n_dof
        for k, demo in enumerate(demos):
            if demo.n_dof != n_dof:
                raise ValueError(
                    f"demonstrations must share one number of DOF; demo 0 has {n_dof}, "
                    f"demo {k} has {demo.n_dof}"
                )
        system = self.phase_system
        centres, widths = centres_in_time(
            system, self.n_basis, self.width_scale, self.convergence
        )
        stiffness = alpha_z * beta_z
        rows_s, rows_xi, rows_target = [], [], []
        for demo in demos:
            times = demo.t - demo.t[0]
            tau = system.tau_for_duration(demo.duration, self.convergence)
            states = phase_at(system, times, tau)
            s, gate = system.phase(states), system.gate(states)
            start, goal = demo.y[0], demo.y[-1]
            if form.amplitude_scaled:
                _warn_degenerate(goal - start, np.ptp(demo.y, axis=0))
            if form.velocity_form:
                z_demo = _integrate_spring(demo, times, goal, alpha_z, beta_z, tau)
                target = tau * demo.yd - z_demo
            else:
                target = tau**2 * demo.ydd - alpha_z * (beta_z * (goal - demo.y) - tau * demo.yd)
            amplitude = form.amplitude(goal, start, stiffness)
            rows_s.append(s)
            rows_xi.append(gate[:, None] * amplitude)
            rows_target.append(target - form.offset(goal, start, s, stiffness))
        s = np.concatenate(rows_s)
        xi = np.concatenate(rows_xi)
        target = np.concatenate(rows_target)
        if self.learner == "ridge":
            weights = fit_ridge(normalized_design(s, centres, widths), xi, target, self.ridge)
        else:
            weights = fit_lwr(gaussian_activations(s, centres, widths), xi, target)
        self.centres_ = centres
        self.widths_ = widths
        self.weights_ = weights
        self.start_ = np.mean([d.y[0] for d in demos], axis=0)
        self.goal_ = np.mean([d.y[-1] for d in demos], axis=0)
        self.start_velocity_ = np.mean([d.yd[0] for d in demos], axis=0)
        self.duration_ = float(np.mean([d.duration for d in demos]))
        return self

    # ------------------------------------------------------------------ evaluation helpers
    def _phase_sample(self, states: np.ndarray, tau: float, coupling: float = 0.0) -> _PhaseSample:
        system = self.phase_system
        rates = system.rates(states, tau, coupling)
        return _PhaseSample(
            system.phase(states), system.phase(rates), system.gate(states), system.gate(rates)
        )

    def _forcing(
        self, p: _PhaseSample, goal: np.ndarray, dgoal, start: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        form = get_formulation(self.formulation)
        shape, dshape = normalized_shape(p.s, self.centres_, self.widths_, self.weights_)
        return form.forcing(
            shape, dshape, p.s, p.ds, p.gate, p.dgate, goal, dgoal, start, self.stiffness
        )

    def _resolve(self, start, start_velocity, goal, duration):
        """Rollout arguments with the demonstration's values as defaults."""
        self._check_fitted()
        n = self.n_dof_
        duration = self.duration_ if duration is None else positive_float(duration, "duration")
        start = self.start_.copy() if start is None else vector(start, "start", n)
        goal = self.goal_.copy() if goal is None else vector(goal, "goal", n)
        if start_velocity is None:
            # The demo's initial velocity, expressed at the replay's speed.
            start_velocity = self.start_velocity_ * (self.duration_ / duration)
        else:
            start_velocity = vector(start_velocity, "start_velocity", n)
        return start, start_velocity, goal, duration

    def forcing_term(
        self,
        t: np.ndarray,
        *,
        start: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        duration: float | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Phase ``s(t)`` (shape (T,)) and free-running forcing input ``u(t)`` (shape (T, D))."""
        start, _, goal, duration = self._resolve(start, None, goal, duration)
        t = as_float_array(t, "t", ndim=1)
        tau = self.tau_for(duration)
        p = self._phase_sample(phase_at(self.phase_system, t, tau), tau)
        u, _ = self._forcing(p, goal, 0.0, start)
        return p.s, u

    # ------------------------------------------------------------------ offline replay
    def rollout(
        self,
        *,
        start: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        duration: float | None = None,
        dt: float = 0.001,
        t_end: float | None = None,
    ) -> Trajectory:
        """Replay the movement open loop.

        Parameters
        ----------
        start, goal : arrays (D,), optional
            New start and goal (default: the demonstrations').
        start_velocity : array (D,), optional
            Initial velocity (default: the demonstrations' initial velocity scaled to the new
            duration, so a demo that begins in motion is reproduced).
        duration : float, optional
            Movement time; ``tau`` scales with it (default: the demonstrations').
        dt : float
            Sampling step.
        t_end : float, optional
            Integrate until this time instead of ``duration`` (e.g. to watch convergence).

        Returns
        -------
        Trajectory
            Samples at ``k dt`` for ``k = 0 .. floor(t_end / dt)`` with ``y``, ``yd``, ``ydd``.
        """
        start, start_velocity, goal, duration = self._resolve(
            start, start_velocity, goal, duration
        )
        dt = positive_float(dt, "dt")
        t_end = duration if t_end is None else positive_float(t_end, "t_end")
        n_steps = int(np.floor(t_end / dt + 1e-9))
        if n_steps < 1:
            raise ValueError(f"dt ({dt}) must be smaller than the rollout time ({t_end})")
        _, alpha_z, beta_z = self._config()
        tau = self.tau_for(duration)
        system = self.phase_system
        states = phase_on_grid(system, n_steps, dt, tau)
        p = self._phase_sample(states, tau)
        u, du = self._forcing(p, goal, 0.0, start)
        vel = get_formulation(self.formulation).velocity_form
        phi, gamma = step_matrices(alpha_z, beta_z, tau, dt)
        u_y = (u[:-1], du[:-1], u[1:], du[1:]) if vel else None
        u_z = None if vel else (u[:-1], du[:-1], u[1:], du[1:])
        g_row = np.broadcast_to(goal, (n_steps, goal.size))
        drive = input_contribution(gamma, (u_y, u_z, (g_row, None, g_row, None)))
        z0 = tau * start_velocity - (u[0] if vel else 0.0)
        yz = propagate(phi, np.stack([start, z0]), drive)
        zero = np.zeros_like(u)
        yd, ydd = outputs(
            yz[:, 0],
            yz[:, 1],
            u if vel else zero,
            du if vel else zero,
            zero if vel else u,
            goal,
            alpha_z,
            beta_z,
            tau,
        )
        return Trajectory(np.arange(n_steps + 1) * dt, yz[:, 0], yd, ydd)

    # ------------------------------------------------------------------ online execution
    def start(
        self,
        *,
        start: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        duration: float | None = None,
        goal_filter: bool = False,
    ) -> DiscreteRunner:
        """A :class:`DiscreteRunner` at ``t = 0`` of a new movement, to be stepped online."""
        start, start_velocity, goal, duration = self._resolve(
            start, start_velocity, goal, duration
        )
        return DiscreteRunner(self, start, start_velocity, goal, duration, bool(goal_filter))


class DiscreteRunner:
    """A movement of a :class:`DiscreteDMP` in progress, advanced by :meth:`step`.

    The runner holds the phase, the transformation state ``(y, z)`` of every DOF and the
    (optionally filtered) goal. Everything may be changed between steps: the goal
    (:meth:`set_goal`), the duration (:attr:`duration`) and the state itself (:meth:`set_state`),
    and each step may add coupling terms.
    """

    def __init__(
        self,
        dmp: DiscreteDMP,
        start: np.ndarray,
        start_velocity: np.ndarray,
        goal: np.ndarray,
        duration: float,
        goal_filter: bool,
    ) -> None:
        self.dmp = dmp
        self.form = get_formulation(dmp.formulation)
        _, self.alpha_z, self.beta_z = dmp._config()
        self.system = dmp.phase_system
        self.start_position = start.copy()
        self.goal_filter = goal_filter
        self._target = goal.copy()
        self.goal = goal.copy()
        self.t = 0.0
        self._tau = dmp.tau_for(duration)
        self._duration = duration
        self.phase_state = self.system.initial_state()
        p = dmp._phase_sample(self.phase_state, self._tau)
        u, du = dmp._forcing(p, self.goal, 0.0, self.start_position)
        self.y = start.copy()
        self.z = self._tau * start_velocity - (u if self.form.velocity_form else 0.0)
        self._u, self._du = u, du
        self.yd, self.ydd = self._outputs(u, du, np.zeros_like(u), np.zeros_like(u))

    @property
    def n_dof(self) -> int:
        return int(self.y.size)

    @property
    def phase(self) -> float:
        """Current phase ``s``."""
        return float(self.system.phase(self.phase_state))

    @property
    def duration(self) -> float:
        """Movement duration; setting it rescales ``tau`` for the rest of the movement."""
        return self._duration

    @duration.setter
    def duration(self, value: float) -> None:
        tau = self.dmp.tau_for(value)
        # z = tau * yd - u_y: keep the current velocity continuous across the change.
        self.z = self.z * (tau / self._tau)
        self._tau, self._duration = tau, float(value)

    @property
    def tau(self) -> float:
        return self._tau

    @property
    def target_goal(self) -> np.ndarray:
        """The goal the (filtered) goal is heading to."""
        return self._target.copy()

    def set_goal(self, goal: np.ndarray) -> None:
        """Move the goal. With ``goal_filter`` the effective goal follows
        ``tau dg/dt = alpha_g (G - g)`` (SPEC 1.5) so the acceleration does not jump."""
        goal = vector(goal, "goal", self.n_dof)
        self._target = goal
        if not self.goal_filter:
            self.goal = goal.copy()

    def set_state(self, y: np.ndarray, yd: np.ndarray | None = None) -> None:
        """Overwrite the planned position (and velocity) with, e.g., the measured robot state."""
        self.y = vector(y, "y", self.n_dof)
        if yd is not None:
            yd = vector(yd, "yd", self.n_dof)
            self.z = self._tau * yd - (self._u if self.form.velocity_form else 0.0)
            self.yd = yd

    def _outputs(self, u, du, pull, coupling):
        vel = self.form.velocity_form
        zero = np.zeros_like(u)
        return outputs(
            self.y,
            self.z,
            (u if vel else zero) + pull,
            du if vel else zero,
            (zero if vel else u) + coupling,
            self.goal,
            self.alpha_z,
            self.beta_z,
            self._tau,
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
        """Advance the movement by ``dt`` and return the new desired ``(y, yd, ydd)``.

        Parameters
        ----------
        dt : float
            Step length (> 0); may change from step to step.
        coupling : array (D,), optional
            Transformation coupling ``C_t`` added to ``tau dz/dt`` (NC13 §3.2), held over the step.
        phase_coupling : float
            Canonical coupling ``C_c`` added to ``tau dx/dt``.
        measured : array (D,), optional
            Measured position ``y~`` for phase stopping (SPEC 1.5): the phase runs slower by
            ``1 + alpha_phase_stop |y~ - y|^2`` and ``alpha_pull (y~ - y)`` is added to
            ``tau dy/dt``, pulling the plan towards the robot.
        alpha_phase_stop, alpha_pull : float
            Gains ``alpha_px`` and ``alpha_py`` of phase stopping.
        """
        dt = positive_float(dt, "dt")
        n = self.n_dof
        coupling_t = np.zeros(n) if coupling is None else vector(coupling, "coupling", n)
        phase_coupling = float(as_float_array(phase_coupling, "phase_coupling", ndim=0))
        pull = np.zeros(n)
        slow = 1.0
        if measured is not None:
            error = vector(measured, "measured", n) - self.y
            slow = 1.0 + positive_float(alpha_phase_stop, "alpha_phase_stop", allow_zero=True) * (
                float(error @ error)
            )
            pull = positive_float(alpha_pull, "alpha_pull", allow_zero=True) * error
        dmp = self.dmp
        tau_phase = self._tau * slow
        # Goal: exact exponential filter towards the target over the step.
        rate = dmp.goal_gain / self._tau
        g0, dg0 = self.goal, rate * (self._target - self.goal)
        decay = np.exp(-rate * dt)
        g1 = self._target + (self.goal - self._target) * decay
        dg1 = dg0 * decay
        new_phase = step_phase(self.system, self.phase_state, dt, tau_phase, phase_coupling)
        p0 = dmp._phase_sample(self.phase_state, tau_phase, phase_coupling)
        p1 = dmp._phase_sample(new_phase, tau_phase, phase_coupling)
        u0, du0 = dmp._forcing(p0, g0, dg0, self.start_position)
        u1, du1 = dmp._forcing(p1, g1, dg1, self.start_position)
        phi, gamma = step_matrices(self.alpha_z, self.beta_z, self._tau, dt)
        if self.form.velocity_form:
            u_y = (u0 + pull, du0, u1 + pull, du1)
            u_z = (coupling_t, None, coupling_t, None)
        else:
            u_y = (pull, None, pull, None)
            u_z = (u0 + coupling_t, du0, u1 + coupling_t, du1)
        drive = input_contribution(gamma, (u_y, u_z, (g0, dg0, g1, dg1)))
        yz = phi @ np.stack([self.y, self.z]) + drive
        self.y, self.z = yz[0], yz[1]
        self.goal = g1
        self.phase_state = new_phase
        self.t += dt
        self._u, self._du = u1, du1
        self.yd, self.ydd = self._outputs(u1, du1, pull, coupling_t)
        return self.y.copy(), self.yd.copy(), self.ydd.copy()


# ---------------------------------------------------------------------- helpers


def _as_demos(t, y, yd, ydd, method: str) -> list[Trajectory]:
    """Normalise ``fit``'s arguments to a list of trajectories with derivatives."""
    if isinstance(t, Trajectory) or (
        isinstance(t, (list, tuple)) and len(t) > 0 and isinstance(t[0], Trajectory)
    ):
        demos = [t] if isinstance(t, Trajectory) else list(t)
        for k, demo in enumerate(demos):
            if not isinstance(demo, Trajectory):
                raise TypeError(f"t[{k}] must be a Trajectory, got {type(demo).__name__}")
        if y is not None or yd is not None or ydd is not None:
            raise ValueError("y, yd and ydd must not be given together with Trajectory demos")
    elif isinstance(t, (list, tuple)) and len(t) == 0:
        raise ValueError("t must hold at least one demonstration, got an empty sequence")
    else:
        if y is None:
            raise ValueError("y is required when t is an array of times")
        demos = [Trajectory(t, y, yd, ydd)]
    out = []
    for demo in demos:
        if demo.yd is None or demo.ydd is None:
            vel, acc = differentiate(demo.t, demo.y, method)
            demo = Trajectory(
                demo.t,
                demo.y,
                vel if demo.yd is None else demo.yd,
                acc if demo.ydd is None else demo.ydd,
            )
        out.append(demo)
    return out


def _warn_degenerate(amplitude: np.ndarray, extent: np.ndarray) -> None:
    small = np.abs(amplitude) <= 1e-3 * np.maximum(extent, np.finfo(float).tiny)
    if np.any(small):
        warnings.warn(
            f"DOF {np.flatnonzero(small).tolist()}: goal equals start to 0.1 % of the extent; an "
            "amplitude-scaled formulation cannot represent this movement. Use "
            "formulation='hoffmann2009'.",
            DegenerateAmplitudeWarning,
            stacklevel=3,
        )


def _integrate_spring(
    demo: Trajectory, times: np.ndarray, goal: np.ndarray, alpha_z: float, beta_z: float, tau: float
) -> np.ndarray:
    """``z_demo`` of ``tau dz/dt = alpha_z (beta_z (g - y_demo) - z)``, exact for a cubic-Hermite
    interpolation of the demo through its positions and velocities (SPEC 1.2 step 4)."""
    k = alpha_z * beta_z
    a = np.array([[-alpha_z / tau]])
    b = np.array([[-k / tau, k / tau]])
    z0 = tau * demo.yd[0][None, :]
    steps = np.diff(times)
    g = np.broadcast_to(goal, (steps.size, goal.size))

    def contribution(gamma, lo, hi):
        quad = (demo.y[lo:hi], demo.yd[lo:hi], demo.y[lo + 1 : hi + 1], demo.yd[lo + 1 : hi + 1])
        rows = g[lo:hi]
        return input_contribution(gamma, (quad, (rows, None, rows, None)))

    if is_uniform(times):
        phi, gamma = cached_hermite_step(a, b, float(steps.mean()))
        return propagate(phi, z0, contribution(gamma, 0, steps.size))[:, 0]
    z = np.empty((times.size, goal.size))
    z[0] = z0[0]
    for i, h in enumerate(steps):
        phi, gamma = cached_hermite_step(a, b, float(h))
        z[i + 1] = phi[0, 0] * z[i] + contribution(gamma, i, i + 1)[0, 0]
    return z

r"""Discrete (point-attractor) DMPs: learn from demonstrations, replay offline or step online.

A :class:`DiscreteDMP` is a thin handle on pure functions: the phase systems and basis of
:mod:`dmpkit.numerics`, the exact discretisation of the transformation system, the formulations
of :mod:`dmpkit.primitives.formulations` and the learners of :mod:`dmpkit.learning`. Offline
``rollout`` and online :class:`DiscreteRunner` steps go through the same step matrices and forcing
evaluation, so they agree to rounding error.

Per DOF, the model is the point attractor of Schaal (2006) [1]_ in one of four formulations
(:mod:`dmpkit.primitives.formulations`); in the acceleration form of Ijspeert et al. (2013) [2]_

.. math::

    \tau \dot z = \alpha_z (\beta_z (g - y) - z) + f(x), \qquad \tau \dot y = z, \qquad
    f(x) = \frac{\sum_i \psi_i(x) w_i}{\sum_i \psi_i(x)}\, x\, (g - y_0),

with the canonical system of :mod:`dmpkit.numerics.phase`. Learning regresses the forcing target
computed from a demonstration on the normalised basis, or (the default) minimises the replay's
own position error, an affine function of the weights (:func:`replay_design`); the
``minjerk`` default carries a moved goal along a minimum-jerk step
(:func:`transport_weights`). The online runner adds the goal filter,
the coupling terms and phase stopping of [2]_ and the moving-goal form of Hoffmann et al. [3]_.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
.. [2] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
.. [3] Hoffmann, H., Pastor, P., Park, D.-H., Schaal, S. (2009). Biologically-inspired dynamical
   systems for movement generation: automatic real-time goal adaptation and obstacle avoidance.
   IEEE International Conference on Robotics and Automation, 2587-2592.
"""

from __future__ import annotations

import threading
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache

import numpy as np
from scipy.interpolate import make_interp_spline

from dmpkit._estimator import ParamsMixin, check_dof_names, default_dof_names
from dmpkit._jit import USE_NUMBA, warm
from dmpkit._validation import (
    MIN_STEPS_PER_DURATION,
    as_float_array,
    bounded_float,
    check_memory,
    choice,
    demo_duration,
    gain,
    grid_steps,
    n_basis_count,
    positive_float,
    step_ratio,
    vector,
)
from dmpkit.data.differentiation import is_uniform, with_derivatives
from dmpkit.data.trajectory import Trajectory
from dmpkit.learning.lwr import LEARNERS, RegressionBlock, fit_lwr, gram_blocks, solve_ridge
from dmpkit.numerics.basis import centres_in_time, normalized_design
from dmpkit.numerics.forcing import (
    floor_sums,
    forcing,
    free_running_rollout,
    free_running_step,
    step_constants,
)
from dmpkit.numerics.linear import cached_hermite_step, propagate
from dmpkit.numerics.phase import (
    PhaseSystem,
    phase_at,
    phase_on_grid,
    phase_transition,
    step_phase,
)
from dmpkit.numerics.transformation import (
    GOAL,
    U_Y,
    U_Z,
    input_contribution,
    outputs,
    step_map,
    step_matrices,
)
from dmpkit.primitives.formulations import Formulation, get_formulation

DEFAULT_FORMULATION = "minjerk"
OBJECTIVES = ("auto", "replay", "forcing")
HOLD_SPACING = 4
"""The rows of the learned hold at the goal are this many demo sample steps apart."""
HOLD_FORCING_WEIGHT = 100.0
"""In the ``"replay"`` objective the forcing rows of the hold weigh this much more than those of
the recording (on LASA the largest drift from the goal after the duration falls from 90 % to 19 %
of the extent, that of the forcing fit being 38 %; the reproduction errors are unchanged)."""
SAMPLES_PER_KERNEL = 10
"""A demonstration with fewer samples than this per kernel is fitted on rows interpolated onto
a finer grid, so the forcing term is constrained between its samples too."""


@dataclass(frozen=True)
class DiscreteConfig:
    """The validated hyperparameters of a :class:`DiscreteDMP`, with their defaults resolved.

    Returned by :attr:`DiscreteDMP.config`: a snapshot (changing the model's hyperparameters
    afterwards does not change it) of what the model computes with.

    Attributes
    ----------
    formulation : str
        Name of the transformation system's formulation.
    alpha_z, beta_z : float
        Transformation gains (``beta_z`` resolved to ``alpha_z / 4`` when not given).
    alpha_phase : float
        Gain of the canonical system (resolved from the formulation when not given).
    alpha_goal : float
        Gain of the goal filter (resolved to ``alpha_z / 2`` when not given).
    convergence : float
        Fraction of its way the phase has covered at the end of the duration.
    width_scale, ridge : float
        Kernel width relative to the centre spacing; regularisation of the ridge learner.
    phase_system : PhaseSystem
        The canonical system these gains make.
    """

    formulation: str
    alpha_z: float
    beta_z: float
    alpha_phase: float
    alpha_goal: float
    convergence: float
    width_scale: float
    ridge: float
    phase_system: PhaseSystem

    def tau_for(self, duration: float) -> float:
        """Return the temporal scaling ``tau`` of a movement of ``duration`` seconds.

        At ``duration`` the phase has covered the fraction ``convergence`` of its way.
        """
        duration = positive_float(duration, "duration")
        return self.phase_system.tau_for_duration(duration, self.convergence)


class DegenerateAmplitudeWarning(UserWarning):
    """A DOF's goal (nearly) equals its start under an amplitude-scaled formulation."""


@dataclass(frozen=True)
class _Plan:
    """A fitted model's validated configuration, resolved once for fast replay and stepping."""

    form: Formulation
    system: PhaseSystem
    alpha_z: float
    beta_z: float
    goal_gain: float
    convergence: float
    centres: np.ndarray
    widths: np.ndarray
    weights: np.ndarray
    transport: np.ndarray | None = None
    """Weights ``v`` (K,) of the minimum-jerk transport term, for the ``minjerk`` form."""

    def __post_init__(self) -> None:
        # One memory layout for the compiled kernels: a C- and an F-ordered weight matrix (the
        # fit's, and a moved goal's) are two specialisations of a kernel, and the second one
        # would compile (seconds) at its first use, e.g. at a goal change inside a control loop.
        object.__setattr__(self, "weights", np.ascontiguousarray(self.weights, dtype=float))

    @property
    def stiffness(self) -> float:
        return self.alpha_z * self.beta_z

    def tau_for(self, duration: float) -> float:
        return self.system.tau_for_duration(duration, self.convergence)

    @cached_property
    def basis(self) -> np.ndarray:
        """Centres and widths stacked, shape (2, K)."""
        return np.array([self.centres, self.widths])

    @cached_property
    def weights_t(self) -> np.ndarray:
        """The weights transposed, (K, D), a writable C-ordered copy for the step kernel."""
        return np.array(self.weights.T, order="C")

    @cached_property
    def floor_sums(self) -> np.ndarray:
        """The kernel sums the step kernel uses far from every kernel (:func:`floor_sums`)."""
        return floor_sums(self.centres, self.widths, self.weights_t)

    @property
    def spring(self) -> float:
        """Coefficient ``c`` of the spring-cancelling offset ``c s (g - y0)``."""
        return self.form.spring_coefficient(self.stiffness)

    @property
    def amplitude_rate(self) -> float:
        """1 where the amplitude is ``g - y0`` (it moves with the goal), else 0."""
        return 1.0 if self.form.amplitude_scaled else 0.0

    def amplitude(self, goal: np.ndarray, start: np.ndarray) -> np.ndarray:
        return self.form.amplitude(goal, start, self.stiffness)

    def for_goal(self, goal: np.ndarray, start: np.ndarray) -> _Plan:
        """Return the plan of a movement from ``start`` to ``goal``.

        With a transport term the weights of DOF ``j`` become ``w_j + (g_j - y0_j) v / K``, so
        that ``K gate Phi(s; w_j) + (g_j - y0_j) gate Phi(s; v)`` is one kernel average; other
        plans are returned as they are.
        """
        if self.transport is None:
            return self
        span = (goal - start) / self.stiffness
        return replace(self, weights=self.weights + np.outer(span, self.transport), transport=None)

    def forcing_on_grid(self, states, rates, goal, start):
        """Return the forcing input and its rate, arrays (T, D), along a free-running phase."""
        plan = self.for_goal(goal, start)
        system = plan.system
        s, ds, gate, dgate = (
            np.ascontiguousarray(v)
            for v in (
                system.phase(states),
                system.phase(rates),
                system.gate(states),
                system.gate(rates),
            )
        )
        return forcing(
            s, ds, gate, dgate, plan.centres, plan.widths, plan.weights,
            plan.amplitude(goal, start), goal - start, np.zeros(goal.size), plan.spring, 0.0,
        )


class DiscreteDMP(ParamsMixin):
    r"""A multi-DOF discrete DMP on one shared phase (Schaal 2006, equations 4-6, and variants).

    Per DOF, a linear spring-damper towards the goal :math:`g` carries a learned forcing input,
    in the velocity equation (``schaal2003``) or, as here for the acceleration forms, in

    .. math::

        \tau \dot z = \alpha_z (\beta_z (g - y) - z) + A\, \mathrm{gate}(s)\,
        \frac{\sum_i \psi_i(s) w_i}{\sum_i \psi_i(s)} + O(s), \qquad \tau \dot y = z,

    with :math:`\psi_i(s) = \exp(-h_i (s - c_i)^2)` on the phase :math:`s` of the canonical
    system, the amplitude :math:`A` and offset :math:`O` of the formulation
    (:mod:`dmpkit.primitives.formulations`). ``fit`` computes the forcing target of each
    demonstration sample, e.g. for the acceleration forms

    .. math::

        f_\mathrm{target} = \tau^2 \ddot y - \alpha_z (\beta_z (g - y) - \tau \dot y),

    and regresses it on the normalised basis; a replay scales the learned shape to a new start,
    goal and duration.

    Parameters
    ----------
    n_basis : int
        Number of Gaussian kernels per DOF (ignored by the ``"rfwr"`` learner, which grows its own).
    formulation : {"minjerk", "hoffmann2009", "schaal2003", "ijspeert2013"}
        Transformation system; see :mod:`dmpkit.primitives.formulations`. The default,
        ``"minjerk"``, has no ``(g - y0)`` factor, so movements whose start equals their goal
        are learned and goals on the other side of the start are not mirrored, and it carries a
        moved goal's displacement along a minimum-jerk profile, so a replay to a new goal arrives
        at the duration itself. ``"hoffmann2009"`` (the default before) lets the goal's pull grow
        as the phase decays instead, and arrives late.
    learner : {"ridge", "lwr", "rfwr"}
        ``"ridge"``: global regularised least squares on the normalised basis (the default, the
        most accurate); ``"lwr"``: per-kernel locally weighted regression, as in Schaal (2006);
        ``"rfwr"``: receptive field weighted regression, which grows its own kernels
        (:mod:`dmpkit.learning.rfwr`).
    alpha_z, beta_z : float
        Transformation gains (default 25 and ``alpha_z / 4``, critical damping).
    alpha_phase : float, optional
        Canonical-system gain (default ``alpha_z`` for the second-order phase, ``alpha_z / 3`` for
        the exponential one).
    alpha_goal : float, optional
        Goal-filter gain of ``tau dg/dt = alpha_g (G - g)`` used by online goal changes (default
        ``alpha_z / 2``).
    width_scale : float
        Kernel standard deviation as a fraction of the centre spacing (0.55, as in Schaal's
        reference implementation).
    ridge : float
        Relative regularisation of the ``"ridge"`` learner.
    convergence : float
        Fraction of the nominal movement completed at the demo's end, which fixes ``tau``
        (0.95 as in Schaal 2006).
    differentiation : {"auto", "whittaker", "spline", "savgol", "gradient"}
        How ``fit`` differentiates demonstrations given without velocities or accelerations
        (:func:`dmpkit.data.differentiation.differentiate`; ``"auto"`` is the Whittaker
        smoother with a bandwidth of 0.3 % of the duration).
    rfwr_params : dict, optional
        Hyperparameters passed to the RFWR learner.
    hold : float
        ``fit`` also learns that the movement stays at its goal for this fraction of the
        demonstration's duration after its end (rows at rest at the last sample). Without them
        the forcing term is unconstrained once the phase passes the last kernel, and the replay
        drifts from the goal after the demonstrated duration before it converges.
    objective : {"auto", "replay", "forcing"}
        What ``fit`` minimises. ``"forcing"``: the squared error of the forcing term against its
        target computed from the demonstration's derivatives (acceleration level, the classical
        fit). ``"replay"``: the squared position error of the replay itself on the
        demonstration's own samples, regularised by the forcing error (which also holds the
        movement at its goal after the demonstrated duration) with relative weight
        ``forcing_weight``; a bias of the forcing fit no longer integrates into position drift.
        ``"auto"`` (default): ``"replay"`` with the ``"ridge"`` learner, ``"forcing"`` with
        ``"lwr"`` and ``"rfwr"``, which keep their local form.
    forcing_weight : float
        Relative weight ``mu`` of the forcing error in the ``"replay"`` objective (both errors
        normalised by the trace of their Gram matrices; the hold's forcing rows weigh
        :data:`HOLD_FORCING_WEIGHT` times more).

    Attributes
    ----------
    weights_ : array (D, K)
    centres_, widths_ : arrays (K,)
        Kernel centres ``c_i`` and widths ``h_i`` on the phase.
    start_, goal_, start_velocity_ : arrays (D,)
        The demonstrations' mean start, goal and initial velocity.
    duration_ : float
        The demonstrations' mean duration.
    dof_names_ : list of str
        One name per DOF (``fit``'s ``names``, default ``y0, y1, ...``).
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
        rfwr_params: dict | None = None,
        hold: float = 0.3,
        objective: str = "auto",
        forcing_weight: float = 1e-6,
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
        self.rfwr_params = rfwr_params
        self.hold = hold
        self.objective = objective
        self.forcing_weight = forcing_weight

    # ------------------------------------------------------------------ configuration
    def _config(self) -> dict:
        """Validate the hyperparameters and resolve their defaults."""
        n_basis_count(self.n_basis)
        form = get_formulation(self.formulation)
        choice(self.learner, "learner", LEARNERS)
        alpha_z = gain(self.alpha_z, "alpha_z")
        beta_z = alpha_z / 4.0 if self.beta_z is None else gain(self.beta_z, "beta_z")
        alpha_phase = None if self.alpha_phase is None else gain(self.alpha_phase, "alpha_phase")
        goal_gain = (
            alpha_z / 2.0 if self.alpha_goal is None else gain(self.alpha_goal, "alpha_goal")
        )
        bounded_float(
            self.width_scale, "width_scale", 0.1, 10.0,
            "below 0.1 of the spacing neighbouring kernels no longer overlap and the basis has "
            "gaps; above 10 every kernel covers the whole movement",
        )
        positive_float(self.ridge, "ridge", allow_zero=True)
        bounded_float(
            self.hold, "hold", 0.0, 100.0,
            "a fraction of the demonstration's duration; beyond 100 the phase is zero to "
            "double precision and further rows constrain nothing",
        )
        conv = positive_float(self.convergence, "convergence")
        if conv >= 1.0:
            raise ValueError(f"convergence must be in (0, 1), got {conv}")
        bounded_float(
            conv, "convergence", 1e-3, 0.9999,
            "closer to 1 the phase spends the demonstration in its last per mille",
        )
        if self.rfwr_params is not None and not isinstance(self.rfwr_params, dict):
            raise TypeError(f"rfwr_params must be a dict, got {type(self.rfwr_params).__name__}")
        choice(self.objective, "objective", OBJECTIVES)
        if self.objective == "replay" and self.learner != "ridge":
            raise ValueError(
                f"objective='replay' needs learner='ridge' (the {self.learner!r} learner fits "
                "each kernel locally); use objective='forcing' or 'auto'"
            )
        positive_float(self.forcing_weight, "forcing_weight", allow_zero=True)
        return {
            "form": form,
            "system": form.make_phase(alpha_z, alpha_phase),
            "alpha_z": alpha_z,
            "beta_z": beta_z,
            "goal_gain": goal_gain,
            "convergence": conv,
        }

    def _plan(self) -> _Plan:
        self._check_fitted()
        config = self._config()
        transport = None
        if config["form"].transport:
            transport = transport_weights(
                config["system"], config["alpha_z"], config["beta_z"], config["convergence"],
                self.centres_, self.widths_,
            )
        return _Plan(
            **config, centres=self.centres_, widths=self.widths_, weights=self.weights_,
            transport=transport,
        )

    @property
    def phase_system(self) -> PhaseSystem:
        """The canonical system of the chosen formulation."""
        return self._config()["system"]

    def tau_for(self, duration: float) -> float:
        """Return the temporal scaling ``tau`` that makes the nominal system ``convergence`` done.

        At ``duration``, the phase has covered the fraction ``convergence`` of its way.
        """
        duration = positive_float(duration, "duration")
        config = self._config()
        return config["system"].tau_for_duration(duration, config["convergence"])

    @property
    def config(self) -> DiscreteConfig:
        """The validated hyperparameters with their defaults resolved (a frozen snapshot).

        Raises
        ------
        ValueError, TypeError
            A hyperparameter is out of its range or of the wrong type.
        """
        config = self._config()
        return DiscreteConfig(
            formulation=config["form"].name,
            alpha_z=config["alpha_z"],
            beta_z=config["beta_z"],
            alpha_phase=float(config["system"].alpha),
            alpha_goal=config["goal_gain"],
            convergence=config["convergence"],
            width_scale=float(self.width_scale),
            ridge=float(self.ridge),
            phase_system=config["system"],
        )

    @property
    def n_dof_(self) -> int:
        """Number of degrees of freedom of the fitted model."""
        self._check_fitted()
        return int(self.weights_.shape[0])

    def check_fitted(self) -> None:
        """Raise ``ValueError`` unless the model has been fitted (or loaded from a file)."""
        if not hasattr(self, "weights_"):
            raise ValueError("this DiscreteDMP is not fitted yet: call fit(t, y) before rollout")

    _check_fitted = check_fitted

    # ------------------------------------------------------------------ learning
    def fit(
        self,
        t: np.ndarray | Trajectory | Sequence[Trajectory],
        y: np.ndarray | None = None,
        yd: np.ndarray | None = None,
        ydd: np.ndarray | None = None,
        *,
        names: Sequence[str] | None = None,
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
        names : sequence of str, optional
            One name per DOF (e.g. a CSV header's), kept as :attr:`dof_names_` and written to
            model files and replay CSVs (default ``y0, y1, ...``).

        Returns
        -------
        self

        Notes
        -----
        Each demonstration is translated so its start is ``y0`` and its goal is the last sample;
        ``tau`` makes the nominal system 95 % converged at its end. The forcing target
        is ``f_target = tau^2 ydd - alpha_z (beta_z (g - y) - tau yd)`` for the acceleration forms,
        and Schaal's (2006) ``f_target = tau yd - z_demo`` for ``schaal2003``, with ``z_demo`` the
        exact solution of ``tau dz/dt = alpha_z (beta_z (g - y_demo) - z)`` along the demo
        (started at ``tau yd(0)`` so a demo that begins in motion is matched from its first
        sample; for a demo at rest this is Schaal's zero). The target minus the formulation's
        offset is regressed on ``A(g, y0) * gate * Phi(s)``.
        """
        config = self._config()
        form, system = config["form"], config["system"]
        alpha_z, beta_z = config["alpha_z"], config["beta_z"]
        demos = _as_demos(t, y, yd, ydd, self.differentiation)
        n_dof = demos[0].n_dof
        for k, demo in enumerate(demos):
            if demo.n_dof != n_dof:
                raise ValueError(
                    f"demonstrations must share one number of DOF; demo 0 has {n_dof}, "
                    f"demo {k} has {demo.n_dof}"
                )
        dof_names = default_dof_names(n_dof) if names is None else check_dof_names(names, n_dof)
        stiffness = alpha_z * beta_z
        rows = sum(
            max(d.n_samples, SAMPLES_PER_KERNEL * self.n_basis + 1)
            + self.hold * (d.n_samples - 1) / HOLD_SPACING
            for d in demos
        )
        replay = self.learner == "ridge" and self.objective != "forcing"
        # The replay design holds about 16 numbers per sample and column (kernels and DOF).
        largest = max(d.n_samples for d in demos)
        check_memory(
            rows * (self.n_basis + 6 * n_dof)
            + (16 * largest * (self.n_basis + n_dof) if replay else 0),
            f"the fit of {len(demos)} demonstration(s) ({rows:.3g} regression rows of "
            f"{self.n_basis} kernels)",
            "use fewer kernels (n_basis), a shorter hold or a coarser demonstration",
        )
        centres, widths = centres_in_time(
            system, self.n_basis, self.width_scale, config["convergence"]
        )
        blocks, replays, designs = [], [], []
        for demo in demos:
            demo_duration(demo.duration)
            tau = system.tau_for_duration(demo.duration, config["convergence"])
            n_recorded = demo.n_samples
            demo = _hold_at_goal(demo, self.hold)
            times = demo.t - demo.t[0]
            # The phase and the normalised basis on every row, computed once (and kept for a
            # refit on this grid) for the transport, the replay design and the Gram matrix.
            states, basis = _phase_rows(system, tau, times, centres, widths)
            s, gate = system.phase(states), system.gate(states)
            start, goal = demo.y[0], demo.y[-1]
            if form.amplitude_scaled:
                _warn_degenerate(goal - start, np.ptp(demo.y, axis=0))
            if form.velocity_form:
                z_demo = _integrate_spring(demo, times, goal, alpha_z, beta_z, tau)
                target = tau * demo.yd - z_demo
            else:
                # tau^2 ydd - alpha_z (beta_z (g - y) - tau yd), accumulated in place.
                target = demo.ydd * tau**2
                target += (alpha_z * tau) * demo.yd
                target += stiffness * (demo.y - goal)
            target -= form.offset(goal, start, s, stiffness)
            transport = None
            if form.transport:
                # On the time-spaced kernels, for RFWR too: its replay carries the transport on
                # the kernels it grew (the same minimum-jerk step, fitted on those).
                transport = transport_weights(
                    system, alpha_z, beta_z, config["convergence"], centres, widths
                )
                carried = gate * (basis @ transport)
                target -= np.outer(carried, goal - start)
            if replay:
                # Positions on the recorded samples; the hold is constrained by the forcing rows.
                design, free, gram = _replay_rows(
                    form, system, alpha_z, beta_z, tau, times[:n_recorded], centres, widths,
                    start, demo.yd[0], goal, transport, states[:n_recorded], basis[:n_recorded],
                )
                replays.append((gram, design.T @ (demo.y[:n_recorded] - free)))
            dense = SAMPLES_PER_KERNEL * self.n_basis + 1
            if self.learner != "rfwr" and n_recorded < dense:
                # RFWR grows its own kernels; the fixed bases need rows between coarse samples.
                s, gate, target = _densify_rows(
                    system, tau, times, n_recorded, dense, s, gate, target
                )
                basis = normalized_design(s, centres, widths)
            n_hold = times.size - n_recorded
            if replay and n_hold:
                # The replay rows end with the recording: the hold is the forcing rows' to keep.
                rows = np.ones(gate.size)
                rows[-n_hold:] = np.sqrt(HOLD_FORCING_WEIGHT)
                gate, target = gate * rows, target * rows[:, None]
            designs.append(basis * gate[:, None])
            blocks.append(
                RegressionBlock(
                    s,
                    gate,
                    form.amplitude(goal, start, stiffness),
                    target,
                )
            )
        if self.learner == "rfwr":
            from dmpkit.learning.rfwr import fit_forcing_rfwr

            centres, widths, weights = fit_forcing_rfwr(
                np.concatenate([b.s for b in blocks]),
                np.concatenate([b.regressor for b in blocks]),
                np.concatenate([b.target for b in blocks]),
                **(self.rfwr_params or {}),
            )
        elif self.learner == "ridge":
            grams, rhss = gram_blocks(blocks, centres, widths, designs)
            if replay:
                grams, rhss = _replay_objective(grams, rhss, replays, self.forcing_weight)
            amplitudes = np.array([block.amplitude for block in blocks])
            weights = solve_ridge(grams, rhss, amplitudes, self.ridge)
        else:
            weights = fit_lwr(blocks, centres, widths)
        self.centres_ = np.array(centres)
        self.widths_ = np.array(widths)
        self.weights_ = weights
        self.start_ = sum(d.y[0] for d in demos) / len(demos)
        self.goal_ = sum(d.y[-1] for d in demos) / len(demos)
        self.start_velocity_ = sum(d.yd[0] for d in demos) / len(demos)
        self.duration_ = sum(d.duration for d in demos) / len(demos)
        self.dof_names_ = dof_names
        return self

    # ------------------------------------------------------------------ evaluation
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
        plan = self._plan()
        tau = plan.tau_for(duration)
        states = phase_at(plan.system, t, tau)
        u, _ = plan.forcing_on_grid(states, plan.system.rates(states, tau), goal, start)
        return plan.system.phase(states), u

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
        if duration < MIN_STEPS_PER_DURATION * dt:
            raise ValueError(
                f"duration ({duration:g} s) must span at least {MIN_STEPS_PER_DURATION} steps of "
                f"dt ({dt:g} s); use a smaller dt"
            )
        n_steps = grid_steps(t_end, dt, start.size, 12, "a rollout")
        plan = self._plan()
        tau = plan.tau_for(duration)
        step_ratio(dt, tau)
        if USE_NUMBA:
            # Compiled: the online step's kernel, run for every step in one call.
            return DiscreteRunner(plan, start, start_velocity, goal, duration)._replay(dt, n_steps)
        states = phase_on_grid(plan.system, n_steps, dt, tau)
        u, du = plan.forcing_on_grid(states, plan.system.rates(states, tau), goal, start)
        _check_forcing(u, du, plan)
        vel = plan.form.velocity_form
        phi, gamma = step_matrices(plan.alpha_z, plan.beta_z, tau, dt)
        forcing = (u[:-1], du[:-1], u[1:], du[1:])
        g_row = np.broadcast_to(goal, (n_steps, goal.size))
        drive = input_contribution(
            gamma, [(U_Y if vel else U_Z, forcing), (GOAL, (g_row, None, g_row, None))]
        )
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
            plan.alpha_z,
            plan.beta_z,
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
        """Return a :class:`DiscreteRunner` at ``t = 0`` of a new movement, to be stepped online."""
        start, start_velocity, goal, duration = self._resolve(
            start, start_velocity, goal, duration
        )
        plan = self._plan()
        # The runner's own copy of the learned arrays: refitting or editing the model later
        # does not reach a movement in progress.
        plan = replace(
            plan,
            centres=plan.centres.copy(),
            widths=plan.widths.copy(),
            weights=plan.weights.copy(),
        )
        return DiscreteRunner(plan, start, start_velocity, goal, duration, goal_filter)


class DiscreteRunner:
    """A movement of a :class:`DiscreteDMP` in progress, advanced by :meth:`step`.

    The runner holds the phase, the transformation state ``(y, z)`` of every DOF and the
    (optionally filtered) goal. Everything may be changed between steps: the goal
    (:meth:`set_goal`), the duration (:attr:`duration`) and the state itself (:meth:`set_state`),
    and each step may add coupling terms.
    """

    def __init__(
        self,
        plan: _Plan,
        start: np.ndarray,
        start_velocity: np.ndarray,
        goal: np.ndarray,
        duration: float,
        goal_filter: bool = False,
    ) -> None:
        self._plan = self._base_plan = plan
        self._channel = U_Y if plan.form.velocity_form else U_Z
        ch = self._channel
        self._layout = ("y", "z", (ch, "p0"), (ch, "m0"), (ch, "p1"), (ch, "m1"))
        self._fast_key = None
        self._gate_index = 1 if plan.system.n_state == 2 else 0
        self.start_position = start.copy()
        self.goal_filter = bool(goal_filter)
        self._target = goal.copy()
        self.goal = goal.copy()
        self._goal_stage = goal.copy()
        self.t = 0.0
        self._tau = plan.tau_for(duration)
        self._duration = float(duration)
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
        self.yd, self.ydd = self._outputs_now(u, du)
        # Compile the step kernel now (or load it from the cache), never inside a control tick.
        warm(free_running_step, self._warm_arguments)

    # ------------------------------------------------------------------ state
    @property
    def y(self) -> np.ndarray:
        """Desired position."""
        return self._yz[0].copy()

    @property
    def z(self) -> np.ndarray:
        """Scaled velocity state ``z`` of the transformation system."""
        return self._yz[1].copy()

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
        """Movement duration; setting it rescales ``tau`` for the rest of the movement."""
        return self._duration

    @duration.setter
    def duration(self, value: float) -> None:
        value = positive_float(value, "duration")
        tau = self._plan.tau_for(value)
        # Keep the planned velocity continuous: tau dy/dt = z + u_y.
        u_y = self._u if self._channel == U_Y else 0.0
        self._yz[1] = (self._yz[1] + u_y) * (tau / self._tau) - u_y
        self._tau, self._duration = tau, value
        self._rates_key = None

    @property
    def tau(self) -> float:
        """Temporal scaling ``tau`` of the movement."""
        return self._tau

    @property
    def target_goal(self) -> np.ndarray:
        """The goal the (filtered) goal is heading to."""
        return self._target.copy()

    def set_goal(self, goal: np.ndarray) -> None:
        """Move the goal.

        With ``goal_filter`` the effective goal ``g`` follows the new goal ``G`` through two
        cascaded first-order stages, ``tau dh/dt = alpha_g (G - h)`` and ``tau dg/dt = alpha_g (h -
        g)``: the first is the goal filter of Ijspeert et al. (2013), the second makes ``dg/dt``
        continuous as well. The acceleration forms' ``ydd`` depends on ``g`` and the velocity form's
        (``schaal2003``) on ``dg/dt``, so neither acceleration jumps.
        """
        goal = vector(goal, "goal", self.n_dof)
        self._target = goal
        if not self.goal_filter:
            self.goal = goal.copy()
            self._set_span(goal)
        self._rates_key = None

    def set_state(self, y: np.ndarray, yd: np.ndarray | None = None) -> None:
        """Overwrite the planned position (and velocity) with, e.g., the measured robot state.

        Both are checked before either is set: a rejected call leaves the runner as it was.
        """
        y = vector(y, "y", self.n_dof)
        if yd is not None:
            yd = vector(yd, "yd", self.n_dof)
        self._yz[0] = y
        if yd is not None:
            self._yz[1] = self._tau * yd - (self._u if self._channel == U_Y else 0.0)
            self.yd = yd

    # ------------------------------------------------------------------ internals
    def _forcing_now(self, tau_phase: float, phase_coupling: float, dgoal):
        """Return the forcing input and rate at the current phase (cached while unchanged)."""
        key = (tau_phase, phase_coupling)
        if dgoal is None and key == self._rates_key:
            return self._u, self._du
        u, du = self._forcing_at(self.phase_state, self.goal, dgoal, tau_phase, phase_coupling)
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
            np.array_equal(self.goal, self._target)
            and np.array_equal(self._goal_stage, self._target)
        )

    def _constants(self, dt: float) -> np.ndarray:
        """Return the step kernel's packed constants (:func:`step_constants`) for step ``dt``."""
        plan = self._plan
        phi, offset = phase_transition(plan.system, dt / self._tau)
        a, b = plan.system.matrices
        layout = (*self._layout, (GOAL, "const"))
        step = step_map(plan.alpha_z, plan.beta_z, self._tau, dt, layout)
        params = np.array([self._tau, self._gate_index, plan.spring, plan.amplitude_rate])
        return step_constants(
            np.column_stack([phi, offset, a, b]), plan.basis, plan.weights_t, plan.floor_sums,
            self._fixed, params, step,
        )

    def _warm_arguments(self) -> tuple:
        """Arguments of the step kernel of the types a step passes, on copies of the state."""
        return self.phase_state.copy(), self._constants(1.0), self._state.copy()

    def _replay(self, dt: float, n_steps: int) -> Trajectory:
        """Take ``n_steps`` free-running steps of ``dt`` in one compiled call.

        They start from the current state; returns a trajectory that starts with it.
        """
        out = np.empty((3, n_steps + 1, self.n_dof))
        out[0, 0], out[1, 0], out[2, 0] = self._yz[0], self.yd, self.ydd
        free_running_rollout(self.phase_state, self._constants(dt), self._state, out[:, 1:])
        if not np.all(np.isfinite(out[:, -1])):
            # A non-finite forcing value stays in every later sample of the linear recursion.
            _check_forcing(out, out, self._plan)
        times = self.t + np.arange(n_steps + 1) * dt
        self.t = float(times[-1])
        self.yd, self.ydd = out[1, -1].copy(), out[2, -1].copy()
        return Trajectory(times, out[0], out[1], out[2])

    def _free_step(self, dt: float):
        """Take the common step, uncoupled with a fixed goal, as one compiled kernel call."""
        key = (dt, self._tau)
        if key != self._fast_key:
            self._fast = self._constants(dt)
            self._fast_key = key
        if self._rates_key != (self._tau, 0.0):
            self._forcing_now(self._tau, 0.0, None)
        out = free_running_step(self.phase_state, self._fast, self._state)
        self.t += dt
        # Rows by index: three views, cheaper than unpacking the array by iteration.
        yd = self.yd = out[1]
        ydd = self.ydd = out[2]
        return out[0], yd, ydd

    def _outputs_now(self, u, du):
        plan = self._plan
        vel = self._channel == U_Y
        zero = np.zeros_like(u)
        return outputs(
            self._yz[0], self._yz[1], u if vel else zero, du if vel else zero,
            zero if vel else u, self.goal, plan.alpha_z, plan.beta_z, self._tau,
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
        if dt < 1e-12 * self._tau:
            step_ratio(dt, self._tau)
        if (
            USE_NUMBA
            and coupling is None
            and measured is None
            and not phase_coupling
            and not (self.goal_filter and self._goal_moving())
        ):
            return self._free_step(dt)
        plan = self._plan
        system = plan.system
        tau_phase = self._tau
        layout = self._layout
        rows = [None, None, None, None, None, None]
        if phase_coupling:
            phase_coupling = float(as_float_array(phase_coupling, "phase_coupling", ndim=0))
        if measured is not None:
            error = vector(measured, "measured", self.n_dof) - self._yz[0]
            stop = positive_float(alpha_phase_stop, "alpha_phase_stop", allow_zero=True)
            tau_phase = self._tau * (1.0 + stop * float(error @ error))
            layout += ((U_Y, "const"),)
            rows.append(positive_float(alpha_pull, "alpha_pull", allow_zero=True) * error)
        if coupling is not None:
            layout += ((U_Z, "const"),)
            rows.append(vector(coupling, "coupling", self.n_dof))
        goal0 = self.goal
        if self.goal_filter and self._goal_moving():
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
        self._yz[:] = result[:2]
        self.yd, self.ydd = result[2], result[3]
        if dgoal1 is not None:
            self._set_span(goal1)
        self.goal = goal1
        self.phase_state = phase1
        self._u[:] = u1
        self._du[:] = du1
        self._rates_key = None if dgoal1 is not None else (tau_phase, phase_coupling)
        self.t += dt
        return result[0].copy(), result[2].copy(), result[3].copy()


# ---------------------------------------------------------------------- helpers


def _check_forcing(u: np.ndarray, du: np.ndarray, plan: _Plan) -> None:
    """Refuse a forcing term that is not finite.

    E.g. kernels so narrow that all of them vanish between their centres; the message names the
    model's parameters rather than a symptom downstream.
    """
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(du))):
        raise ValueError(
            "the model's forcing term is not finite: its kernels (widths from "
            f"{plan.widths.min():.3g} to {plan.widths.max():.3g}) or weights (largest "
            f"{np.abs(plan.weights).max():.3g}) are out of range"
        )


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
    return [with_derivatives(demo, method) for demo in demos]


def _replay_objective(grams, rhss, replays, forcing_weight):
    """Return the normal equations of ``|e_replay|^2 / S_p + mu |e_forcing|^2 / S_f``.

    One set per demonstration.

    ``S_p`` and ``S_f`` are the summed traces of the replay and forcing Gram matrices, so
    ``mu`` (``forcing_weight``) is dimensionless; the result is scaled by ``S_p``.
    """
    scale_p = sum(np.trace(g) for g, _ in replays)
    scale_f = sum(np.trace(g) for g in grams)
    mu = forcing_weight * scale_p / scale_f if scale_f > 0 else 0.0
    return (
        [gp + mu * gf for (gp, _), gf in zip(replays, grams, strict=True)],
        [rp + mu * rf for (_, rp), rf in zip(replays, rhss, strict=True)],
    )


_POSITION = np.array([1.0, 0.0])
"""The position row of the transformation system's state ``(y, z)``."""


def replay_design(
    form: Formulation,
    system: PhaseSystem,
    alpha_z: float,
    beta_z: float,
    tau: float,
    times: np.ndarray,
    centres: np.ndarray,
    widths: np.ndarray,
    start: np.ndarray,
    start_velocity: np.ndarray,
    goal: np.ndarray,
    transport: np.ndarray | None = None,
    *,
    states: np.ndarray | None = None,
    basis: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Return the replay's positions at ``times`` as an affine function of the weights.

    For a fixed start, goal and ``tau`` the transformation system is linear and the forcing input
    is linear in the weights, so the replay of DOF ``j`` is

    .. math::

        y_j(t_k) = y^{\mathrm{free}}_j(t_k) + A_j \sum_i M_{ki} w_{ji},

    with ``y_free`` the replay with every weight zero and column ``M_{:, i}`` the response of the
    transformation system to the gated basis function ``gate(t) B_i(s(t))`` alone. By
    superposition ``y_free`` is itself a combination of four responses shared by every DOF,

    .. math::

        y^{\mathrm{free}}_j = y_{0j}\, r_{y} + \tau \dot y_{0j}\, r_{z} + g_j\, r_{g}
        + (g_j - y_{0j})\, r_{O},

    to a unit start position, a unit start velocity, a unit goal and the formulation's unit
    offset ``O(s)`` (with the transport term, for ``minjerk``). The ``K + 4`` columns are one
    pass of the exact discretisation that :meth:`DiscreteDMP.rollout` uses (a linear filter,
    :func:`dmpkit.numerics.linear.propagate`) per run of equal steps, whatever the number of DOF.

    ``transport`` holds the weights ``v`` of a minimum-jerk transport term
    ``(g - y0) gate Phi(s; v)``, part of ``y_free`` (``minjerk`` formulation). ``states``
    (the phase states at ``times``, :func:`dmpkit.numerics.phase.phase_at`) and ``basis`` (the
    normalised basis rows ``B(s(t))``, :func:`dmpkit.numerics.basis.normalized_design` without a
    gate) may be passed when the caller has them already.

    Returns
    -------
    design : array (T, K)
        ``M``.
    free : array (T, D)
        ``y_free``.

    References
    ----------
    Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P. and Schaal, S. (2013). Dynamical
    movement primitives: learning attractor models for motor behaviors. *Neural Computation*
    25(2), 328-373.
    """
    design, free, _ = _replay_rows(
        form, system, alpha_z, beta_z, tau, times, centres, widths, start, start_velocity, goal,
        transport, states, basis,
    )
    return design, free


def _replay_rows(
    form, system, alpha_z, beta_z, tau, times, centres, widths, start, start_velocity, goal,
    transport, states, basis,
):
    """Return :func:`replay_design`'s ``design`` and ``free`` and the Gram matrix ``M^T M``.

    The unit responses and ``M^T M`` depend on the grid alone and are kept for the last few
    grids (:class:`_ResponseCache`).
    """
    n_basis = centres.size
    key = (
        form, system, float(alpha_z), float(beta_z), float(tau), centres.tobytes(),
        widths.tobytes(), None if transport is None else transport.tobytes(), times.tobytes(),
    )
    cached = _RESPONSES.get(key)
    if cached is None:
        responses = _unit_responses(
            form, system, alpha_z, beta_z, tau, times, centres, widths, transport, states, basis
        )
        design = responses[:, :n_basis]
        cached = (responses, design.T @ design)
        _RESPONSES.put(key, cached)
    responses, gram = cached
    unit = np.array([start, tau * start_velocity, goal, goal - start])
    return responses[:, :n_basis], responses[:, n_basis:] @ unit, gram


class _ResponseCache:
    """The arrays of the last few time grids, for repeated fits on one grid (thread-safe).

    Several demonstrations of one length and duration (or a model refitted on new data of the
    same grid) share their replay design and basis: only their combination with each start,
    goal and target differs. Entries above :data:`RESPONSE_CACHE_NUMBERS` numbers are not kept.
    """

    def __init__(self, entries: int) -> None:
        self._entries = entries
        self._store: dict = {}
        self._lock = threading.Lock()

    def get(self, key):
        with self._lock:
            value = self._store.pop(key, None)
            if value is not None:
                self._store[key] = value  # most recent last
            return value

    def put(self, key, value) -> None:
        """Keep ``value``, an array or a tuple of arrays, made read-only."""
        arrays = value if isinstance(value, tuple) else (value,)
        if sum(a.size for a in arrays) > RESPONSE_CACHE_NUMBERS:
            return
        for a in arrays:
            a.setflags(write=False)
        with self._lock:
            self._store[key] = value
            while len(self._store) > self._entries:
                self._store.pop(next(iter(self._store)))


RESPONSE_CACHE_NUMBERS = 500_000
"""Most numbers (4 MB) of one kept entry: e.g. a replay design of 9000 samples x 54 columns; the
two caches of 8 entries hold at most 64 MB."""
_RESPONSES = _ResponseCache(8)
_PHASE_ROWS = _ResponseCache(8)


def _phase_rows(system, tau, times, centres, widths) -> tuple[np.ndarray, np.ndarray]:
    """Return the phase states (T, n) and the normalised basis (T, K) at ``times``, read-only.

    Kept for the last few grids, like the replay design.
    """
    key = (system, float(tau), times.tobytes(), centres.tobytes(), widths.tobytes())
    rows = _PHASE_ROWS.get(key)
    if rows is None:
        states = phase_at(system, times, tau)
        rows = (states, normalized_design(system.phase(states), centres, widths))
        _PHASE_ROWS.put(key, rows)
    return rows


def _unit_responses(
    form, system, alpha_z, beta_z, tau, times, centres, widths, transport, states, basis
) -> np.ndarray:
    """Return the positions (T, K + 4) of :func:`replay_design`'s unit responses.

    The columns are the responses to each gated kernel, to a unit start, a unit start velocity, a
    unit goal and the unit offset, each by one pass of the exact linear filter.
    """
    n_basis = centres.size
    if states is None:
        states = phase_at(system, times, tau)
    rates = system.rates(states, tau)
    s, ds = system.phase(states), system.phase(rates)
    gate, dgate = system.gate(states), system.gate(rates)
    if basis is None:
        basis = normalized_design(s, centres, widths)
    # dB_i/ds = B_i (g_i - sum_k B_k g_k), with g_i = psi_i' / psi_i = -2 h_i (s - c_i).
    slope = s[:, None] - centres
    slope *= -2.0 * widths
    dbasis = slope - np.einsum("tk,tk->t", basis, slope)[:, None]
    dbasis *= basis
    spring = form.spring_coefficient(alpha_z * beta_z)
    offset, doffset = spring * s, spring * ds
    if transport is not None:
        carried, dcarried = basis @ transport, dbasis @ transport
        offset = offset + gate * carried
        doffset = doffset + dgate * carried + gate * ds * dcarried
    # hermite[k, 0] and hermite[k, 1]: each column's input and its rate at sample k. Columns:
    # the K unit kernels, then the unit start, start velocity, goal and offset.
    hermite = np.zeros((times.size, 2, n_basis + 4))
    np.multiply(gate[:, None], basis, out=hermite[:, 0, :n_basis])
    np.multiply(dgate[:, None], basis, out=hermite[:, 1, :n_basis])
    hermite[:, 1, :n_basis] += (gate * ds)[:, None] * dbasis
    hermite[:, 0, -1], hermite[:, 1, -1] = offset, doffset
    goal_row = np.zeros(n_basis + 4)
    goal_row[-2] = 1.0
    state = np.zeros((2, n_basis + 4))
    state[0, -4] = state[1, -3] = 1.0
    if form.velocity_form:
        state[1] -= hermite[0, 0]
    channel = U_Y if form.velocity_form else U_Z
    positions = np.empty((times.size, n_basis + 4))
    positions[0] = state[0]
    # Sample k's and k + 1's (input, rate) rows are contiguous: a (T - 1, 4, C) window view.
    pairs = np.lib.stride_tricks.as_strided(
        hermite,
        shape=(times.size - 1, 4, n_basis + 4),
        strides=(hermite.strides[0], hermite.strides[1], hermite.strides[2]),
        writeable=False,
    )
    runs = _uniform_runs(times)
    for lo, hi in runs:
        phi, gamma = step_matrices(alpha_z, beta_z, tau, (times[hi] - times[lo]) / (hi - lo))
        # input_contribution's product: (2, 4) x (4, C) per step, plus the constant goal.
        drive = gamma[:, 4 * channel : 4 * channel + 4] @ pairs[lo:hi]
        drive += np.outer(gamma[:, 4 * GOAL] + gamma[:, 4 * GOAL + 2], goal_row)
        if hi == runs[-1][1]:
            # The last run: its positions alone (no state to hand on).
            positions[lo + 1 : hi + 1] = propagate(phi, state, drive, output=_POSITION)[1:]
        else:
            run = propagate(phi, state, drive)
            positions[lo + 1 : hi + 1] = run[1:, 0]
            state = run[-1]
    return positions



TRANSPORT_SAMPLES = 1000
"""Samples per unit duration on which the minimum-jerk transport weights are fitted."""
TRANSPORT_HOLD = 0.5
"""The transport is also fitted to stay at 1 for this fraction of the duration after it."""
TRANSPORT_FORCING_WEIGHT = 1.0
"""``forcing_weight`` of the transport's replay fit: its forcing target is exact, so it weighs as
much as the replay (of the settings tried, the smallest error at the duration, 6e-5)."""


def minimum_jerk_step(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Return the minimum-jerk step from 0 to 1 over ``u`` in [0, 1] and its first two derivatives.

    .. math::

        m(u) = 10 u^3 - 15 u^4 + 6 u^5, \qquad m = 1 \text{ for } u > 1

    References
    ----------
    Flash, T. and Hogan, N. (1985). The coordination of arm movements: an experimentally
    confirmed mathematical model. *Journal of Neuroscience* 5(7), 1688-1703.
    """
    u = np.clip(u, 0.0, 1.0)
    m = u**3 * (10.0 + u * (-15.0 + 6.0 * u))
    dm = 30.0 * u**2 * (1.0 - u) ** 2
    ddm = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    return m, dm, ddm


def transport_forcing(
    u: np.ndarray, tau: float, alpha_z: float, beta_z: float, duration: float
) -> np.ndarray:
    r"""Return the forcing input that moves the transformation system along the minimum-jerk step.

    The step ``m(t / T)`` goes from 0 to 1 exactly, at ``u = t / T``:

    .. math::

        f_m = \tau^2 \ddot m + \alpha_z \tau \dot m - \alpha_z \beta_z (1 - m)
    """
    m, dm, ddm = minimum_jerk_step(u)
    rate = tau / duration
    return rate**2 * ddm + alpha_z * rate * dm - alpha_z * beta_z * (1.0 - m)


def transport_weights(
    system: PhaseSystem,
    alpha_z: float,
    beta_z: float,
    convergence: float,
    centres: np.ndarray,
    widths: np.ndarray,
) -> np.ndarray:
    r"""Return the weights ``v`` (K,) whose forcing term moves a DMP along the minimum-jerk step.

    With the forcing term ``gate Phi(s; v)``, the replay from 0 to goal 1 over the duration ``T``
    is ``m(t / T)`` (:func:`minimum_jerk_step`) and stays at 1 afterwards.

    They are the weights the ``ijspeert2013`` form learns from that unit step, with its exact
    derivatives and the replay objective (:data:`TRANSPORT_FORCING_WEIGHT`), on the given
    kernels; by the system's time invariance one set serves every duration. The replay of the
    step then ends within about 1e-4 of 1 at the duration (50 kernels) and stays within about
    0.15 % of it afterwards. Memoised on the kernels and gains.

    .. math::

        f_{target}(t) = \tau^2 \ddot m + \alpha_z \tau \dot m - \alpha_z \beta_z (1 - m)
    """
    return _transport_cached(
        system, float(alpha_z), float(beta_z), float(convergence),
        tuple(np.asarray(centres, float)), tuple(np.asarray(widths, float)),
    )


@lru_cache(maxsize=32)
def _transport_cached(system, alpha_z, beta_z, convergence, centres, widths) -> np.ndarray:
    centres, widths = np.array(centres), np.array(widths)
    times = np.arange(round(TRANSPORT_SAMPLES * (1.0 + TRANSPORT_HOLD)) + 1) / TRANSPORT_SAMPLES
    tau = system.tau_for_duration(1.0, convergence)
    m = minimum_jerk_step(times)[0]
    target = transport_forcing(times, tau, alpha_z, beta_z, 1.0)
    states = phase_at(system, times, tau)
    block = RegressionBlock(system.phase(states), system.gate(states), np.ones(1), target[:, None])
    grams, rhss = gram_blocks([block], centres, widths)
    design, free = replay_design(
        get_formulation("ijspeert2013"), system, alpha_z, beta_z, tau, times, centres, widths,
        np.zeros(1), np.zeros(1), np.ones(1),
    )
    replays = [(design.T @ design, design.T @ (m[:, None] - free))]
    grams, rhss = _replay_objective(grams, rhss, replays, TRANSPORT_FORCING_WEIGHT)
    weights = solve_ridge(grams, rhss, np.ones((1, 1)), 1e-10)[0]
    weights.setflags(write=False)
    return weights


def _uniform_runs(times: np.ndarray, rtol: float = 1e-9) -> list[tuple[int, int]]:
    """Index ranges ``(lo, hi)`` of ``times`` over which the step is constant."""
    steps = np.diff(times)
    breaks = np.flatnonzero(np.abs(np.diff(steps)) > rtol * steps[1:]) + 1
    edges = np.concatenate([[0], breaks, [steps.size]])
    return list(zip(edges[:-1].tolist(), edges[1:].tolist(), strict=True))


def _densify_rows(system, tau, times, n_recorded, dense, s, gate, target):
    """Regression rows of a coarsely sampled demonstration on ``dense`` uniform times.

    The phase and gate are exact at the new times; the forcing target, computed at the
    recorded samples, is interpolated by a cubic spline. A least-squares forcing term fitted only
    at a handful of samples is otherwise free to oscillate between them; rows at rest after the
    recording (``times[n_recorded:]``) are kept as they are.
    """
    t_dense = np.linspace(0.0, times[n_recorded - 1], dense)
    spline = make_interp_spline(times[:n_recorded], target[:n_recorded], k=min(3, n_recorded - 1))
    states = phase_at(system, t_dense, tau)
    return (
        np.concatenate([system.phase(states), s[n_recorded:]]),
        np.concatenate([system.gate(states), gate[n_recorded:]]),
        np.concatenate([spline(t_dense), target[n_recorded:]]),
    )


def hold_times(t_last: float, duration: float, n_samples: int, hold: float) -> np.ndarray:
    """Sample times of the learned hold at the goal after a demonstration ending at ``t_last``.

    They cover ``hold`` times the demonstration's ``duration``, :data:`HOLD_SPACING` demo sample
    steps apart: the rest segment is smooth, so this sparser sampling constrains it as well.
    """
    step = HOLD_SPACING * duration / (n_samples - 1)
    extra = max(1, round(hold * duration / step))
    return t_last + step * np.arange(1, extra + 1)


def _hold_at_goal(demo: Trajectory, hold: float) -> Trajectory:
    """Return the demonstration followed by ``hold`` times its duration at rest at its end."""
    if hold == 0.0:
        return demo
    extra_t = hold_times(demo.t[-1], demo.duration, demo.n_samples, hold)
    t = np.concatenate([demo.t, extra_t])
    rest = np.zeros((extra_t.size, demo.n_dof))
    return Trajectory._from_checked(
        t,
        np.concatenate([demo.y, np.broadcast_to(demo.y[-1], rest.shape)]),
        np.concatenate([demo.yd, rest]),
        np.concatenate([demo.ydd, rest]),
    )


def _warn_degenerate(amplitude: np.ndarray, extent: np.ndarray) -> None:
    small = np.abs(amplitude) <= 1e-3 * np.maximum(extent, np.finfo(float).tiny)
    if np.any(small):
        warnings.warn(
            f"DOF {np.flatnonzero(small).tolist()}: goal equals start to 0.1 % of the extent; an "
            "amplitude-scaled formulation cannot represent this movement. Use "
            "formulation='minjerk' (the default) or 'hoffmann2009'.",
            DegenerateAmplitudeWarning,
            stacklevel=3,
        )


def _integrate_spring(
    demo: Trajectory, times: np.ndarray, goal: np.ndarray, alpha_z: float, beta_z: float, tau: float
) -> np.ndarray:
    """Return ``z_demo`` of ``tau dz/dt = alpha_z (beta_z (g - y_demo) - z)``.

    Exact for a cubic-Hermite interpolation of the demo through its positions and velocities.
    """
    k = alpha_z * beta_z
    a = np.array([[-alpha_z / tau]])
    b = np.array([[-k / tau, k / tau]])
    z0 = tau * demo.yd[0][None, :]
    steps = np.diff(times)
    g = np.broadcast_to(goal, (steps.size, goal.size))

    def contribution(gamma, lo, hi):
        quad = (demo.y[lo:hi], demo.yd[lo:hi], demo.y[lo + 1 : hi + 1], demo.yd[lo + 1 : hi + 1])
        rows = g[lo:hi]
        return input_contribution(gamma, [(0, quad), (1, (rows, None, rows, None))])

    if is_uniform(times):
        phi, gamma = cached_hermite_step(a, b, float(steps.mean()))
        return propagate(phi, z0, contribution(gamma, 0, steps.size))[:, 0]
    z = np.empty((times.size, goal.size))
    z[0] = z0[0]
    for i, h in enumerate(steps):
        phi, gamma = cached_hermite_step(a, b, float(h))
        z[i + 1] = phi[0, 0] * z[i] + contribution(gamma, i, i + 1)[0, 0]
    return z

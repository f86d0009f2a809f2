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
The replay fit's forcing weight may be chosen by the generalised cross-validation of Craven and
Wahba [4]_.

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
.. [4] Craven, P., Wahba, G. (1979). Smoothing noisy data with spline functions: estimating the
   correct degree of smoothing by the method of generalized cross-validation. Numerische
   Mathematik, 31(4), 377-403.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from dmpkit._estimator import FittedMixin, ParamsMixin, check_dof_names, default_dof_names
from dmpkit._jit import USE_NUMBA, single_thread_blas
from dmpkit._validation import (
    as_float_array,
    bounded_float,
    check_memory,
    choice,
    demo_duration,
    gain,
    movement_grid,
    n_basis_count,
    positive_float,
    step_ratio,
    vector,
)
from dmpkit.data.differentiation import LINEAR_METHODS, with_derivatives
from dmpkit.data.trajectory import Trajectory, TrajectoryBatch
from dmpkit.learning.lwr import (
    LEARNERS,
    RegressionBlock,
    fit_lwr,
    gram_blocks,
    per_amplitude,
    solve_ridge,
)
from dmpkit.learning.rfwr_dmp import fit_forcing_rfwr
from dmpkit.numerics.basis import centres_in_time, normalized_design
from dmpkit.numerics.linear import propagate
from dmpkit.numerics.phase import (
    PhaseSystem,
    phase_at,
    phase_on_grid,
)
from dmpkit.numerics.transformation import (
    GOAL,
    U_Y,
    U_Z,
    input_contribution,
    outputs,
    step_matrices,
)
from dmpkit.primitives.discrete_batch import batch_rollout
from dmpkit.primitives.discrete_plan import DegenerateAmplitudeWarning, DiscreteConfig, _Plan
from dmpkit.primitives.discrete_replay import HOLD_FORCING_WEIGHT as HOLD_FORCING_WEIGHT
from dmpkit.primitives.discrete_replay import (
    HOLD_SPACING,
    SAMPLES_PER_KERNEL,
    _as_demos,
    _densify_rows,
    _held_targets,
    _hold_at_goal,
    _phase_rows,
    _replay_forcing_rows,
    _replay_objective,
    _replay_rows,
    _warn_degenerate,
    forcing_target,
    free_start_velocity,
    hold_times,
    replay_design,
    replay_fit_operator,
    replay_gcv_weights,
    target_response,
    unit_times,
)
from dmpkit.primitives.discrete_runner import (
    DiscreteRunner,
    _check_forcing,
    movement_plan,
    resolve_movement,
)
from dmpkit.primitives.discrete_transport import (
    minimum_jerk_step,
    transport_forcing,
    transport_weights,
)
from dmpkit.primitives.formulations import get_formulation
from dmpkit.primitives.limits import Limits

__all__ = [
    "DegenerateAmplitudeWarning",
    "DiscreteConfig",
    "DiscreteDMP",
    "DiscreteRunner",
    "hold_times",
    "minimum_jerk_step",
    "replay_design",
    "transport_forcing",
    "transport_weights",
]

DEFAULT_FORMULATION = "minjerk"
MIN_KERNEL_SPACING = 1.75
"""Kernels closer in time than this many sample steps of the shortest demonstration are more
than its samples determine: ``fit`` warns and fits on fewer (:func:`determined_kernels`). On
47-frame clips (30 Hz, synthetic) replays at the clip's step and at 1/33 of it then agree within
0.092 % of the extent; 1.7 steps apart they differ by up to 0.19 %, 1.5 by 0.43 %."""


class UnderdeterminedKernelsWarning(UserWarning):
    """``fit`` was asked for more kernels than the demonstration's samples determine."""


def determined_kernels(n_samples: int) -> int:
    """Return the most kernels that a demonstration of ``n_samples`` determines.

    Kernels equally spaced in time, at least :data:`MIN_KERNEL_SPACING` sample steps apart (and
    at least 2).
    """
    return max(2, int(np.floor((n_samples - 1) / MIN_KERNEL_SPACING)) + 1)

FAST_ATTRACTOR_TIME = 0.9
"""An ``attractor_time`` that leaves at most 10 % of a push after 0.3 durations (8 %)."""
OBJECTIVES = ("auto", "replay", "forcing")
class DiscreteDMP(FittedMixin, ParamsMixin):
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
        At most :func:`determined_kernels` of the shortest demonstration's sample count are
        fitted (kernels at least :data:`MIN_KERNEL_SPACING` sample steps apart); ``fit`` warns
        and fits that many where more are asked for (:attr:`n_basis_`).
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
    hold_kernel : bool
        With a hold (``hold > 0``) and a fixed basis (``"ridge"``, ``"lwr"``), one more kernel
        follows the ``n_basis`` of the movement, one centre spacing after the duration, so
        ``weights_`` has ``n_basis + 1`` columns. Past the duration the normalised basis is the
        last kernel alone: without this one the kernel centred at the duration must both shape
        the movement's end and hold the goal. With it the ``"replay"`` objective of the
        acceleration-level formulations holds the goal by position rows (replay rows at the goal
        weighing :data:`~dmpkit.primitives.discrete_replay.HOLD_POSITION_WEIGHT` of a
        recording's row) instead of forcing rows. On recordings that end in motion or carry hand
        noise (LASA, the noisy benchmark) it reproduces them better and leaves the goal less
        after the duration; a demonstration that ends exactly at rest is held more firmly
        without it (default ``False``).
    objective : {"auto", "replay", "forcing"}
        What ``fit`` minimises. ``"forcing"``: the squared error of the forcing term against its
        target computed from the demonstration's derivatives (acceleration level, the classical
        fit). ``"replay"``: the squared position error of the replay itself on the
        demonstration's own samples, regularised by the forcing error (which also holds the
        movement at its goal after the demonstrated duration) with relative weight
        ``forcing_weight``; a bias of the forcing fit no longer integrates into position drift.
        ``"auto"`` (default): ``"replay"`` with the ``"ridge"`` learner, ``"forcing"`` with
        ``"lwr"`` and ``"rfwr"``, which keep their local form.
    forcing_weight : float or "gcv"
        Relative weight ``mu`` of the forcing error in the ``"replay"`` objective (both errors
        normalised by the trace of their Gram matrices; the hold's forcing rows weigh
        :data:`~dmpkit.primitives.discrete_replay.HOLD_FORCING_WEIGHT` times more). ``"gcv"``:
        each DOF's weight is chosen from 1e-10 to 1e4 by generalised cross-validation of the
        replay's position error (Craven and Wahba, 1979), the hold keeping the weight it has at
        the default 1e-6 (:func:`~dmpkit.primitives.discrete_replay.replay_gcv_weights`). For
        positions with sensor noise and derivatives smoothed apart from them, which the fixed
        weight lets the kernels ignore: the replay follows the noise with accelerations several
        times the movement's. It costs a few milliseconds a fit (the general path, not the
        linear operator of a recording of positions).
    attractor_time : float, optional
        The transformation system's own time constant ``tau_y`` over the duration ``T``
        (:math:`\tau_y \dot z = \alpha_z (\beta_z (g - y) - z) + f`, :math:`\tau_y \dot y =
        z`), the phase keeping its ``tau``. ``None`` (default): the paper's constants, ``tau_y =
        tau`` (2.78 T for the exponential phase), a spring that leaves 61 % of a push 0.3 T
        later. ``1.0`` is movement_primitives' ``tau = T`` (11 % left), ``0.9`` leaves 8 %
        (:data:`FAST_ATTRACTOR_TIME`), ``0.75`` 4 %. The price: a replay to a moved goal
        misses it at ``T`` by more (``minjerk``, a reach sent twice as far: 0.012 % of the
        displacement by default, 0.08 % at ``1.0``, 0.17 % at ``0.75``). Implemented as the
        gains ``r alpha_z`` and ``r beta_z`` with ``r = tau / tau_y`` (the same system written
        on the phase's ``tau``), so :attr:`config` reports those; the phase and goal-filter
        gains keep their defaults of ``alpha_z``.

    Attributes
    ----------
    weights_ : array (D, K)
    n_basis_ : int
        The number of kernels fitted (``K`` without the hold kernel).
    centres_, widths_ : arrays (K,)
        Kernel centres ``c_i`` and widths ``h_i`` on the phase.
    start_, goal_, start_velocity_ : arrays (D,)
        The demonstrations' mean start, goal and initial velocity.
    duration_ : float
        The demonstrations' mean duration.
    dof_names_ : list of str
        One name per DOF (``fit``'s ``names``, default ``y0, y1, ...``).
    forcing_weight_ : array (D,)
        The ``"replay"`` objective's forcing weight of each DOF (GCV's choice with ``"gcv"``;
        ``forcing_weight`` itself otherwise, unused by the ``"forcing"`` objective).
    """

    # What the replay reads beside the weights, and what fixes the number of kernels that a
    # model file's weights must match.
    _replay_params = (
        "formulation", "alpha_z", "beta_z", "alpha_phase", "alpha_goal", "convergence",
        "n_basis", "hold", "hold_kernel", "learner", "attractor_time",
    )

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
        hold_kernel: bool = False,
        objective: str = "auto",
        forcing_weight: float | str = 1e-6,
        attractor_time: float | None = None,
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
        self.hold_kernel = hold_kernel
        self.objective = objective
        self.forcing_weight = forcing_weight
        self.attractor_time = attractor_time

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
        if not isinstance(self.hold_kernel, (bool, np.bool_)):
            raise TypeError(f"hold_kernel must be a bool, got {type(self.hold_kernel).__name__}")
        if self.rfwr_params is not None and not isinstance(self.rfwr_params, dict):
            raise TypeError(f"rfwr_params must be a dict, got {type(self.rfwr_params).__name__}")
        choice(self.objective, "objective", OBJECTIVES)
        if self.objective == "replay" and self.learner != "ridge":
            raise ValueError(
                f"objective='replay' needs learner='ridge' (the {self.learner!r} learner fits "
                "each kernel locally); use objective='forcing' or 'auto'"
            )
        if isinstance(self.forcing_weight, str):
            if self.forcing_weight != "gcv":
                raise ValueError(
                    f"forcing_weight must be a number >= 0 or 'gcv', got {self.forcing_weight!r}"
                )
            if self.objective == "forcing" or self.learner != "ridge":
                raise ValueError(
                    "forcing_weight='gcv' chooses the weight of the 'replay' objective; "
                    f"objective={self.objective!r} with learner={self.learner!r} fits the "
                    "forcing term alone"
                )
        else:
            positive_float(self.forcing_weight, "forcing_weight", allow_zero=True)
        system = form.make_phase(alpha_z, alpha_phase)
        if self.attractor_time is not None:
            attractor = bounded_float(
                self.attractor_time, "attractor_time", 1e-3, 1e3,
                "a fraction of the duration: below 1e-3 the spring is stiffer than any step "
                "resolves, above 1e3 it no longer pulls within the movement",
            )
            # tau_y = attractor T in tau_y dz/dt = alpha_z (beta_z (g - y) - z) is, on the phase's
            # tau, the gains r alpha_z and r beta_z with r = tau / tau_y (tau / T is fixed).
            ratio = system.tau_for_duration(1.0, conv) / attractor
            alpha_z, beta_z = ratio * alpha_z, ratio * beta_z
        return {
            "form": form,
            "system": system,
            "alpha_z": alpha_z,
            "beta_z": beta_z,
            "goal_gain": goal_gain,
            "convergence": conv,
        }

    def _has_hold_kernel(self) -> bool:
        """Whether the fit adds a hold kernel after the ``n_basis`` kernels."""
        return bool(self.hold_kernel) and self.hold > 0 and self.learner != "rfwr"

    def _kernel_layout(self, config: dict) -> tuple[np.ndarray, np.ndarray, bool]:
        """Return the fit's kernel centres and widths, and whether it has a hold kernel."""
        held = self._has_hold_kernel()
        centres, widths = centres_in_time(
            config["system"], self.n_basis, self.width_scale, config["convergence"], int(held)
        )
        return centres, widths, held

    def _plan(self) -> _Plan:
        self.check_fitted()
        return movement_plan(self.config, self.centres_, self.widths_, self.weights_)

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



    # ------------------------------------------------------------------ construction
    @classmethod
    def from_weights(
        cls,
        weights: np.ndarray,
        *,
        start: np.ndarray,
        goal: np.ndarray,
        duration: float,
        start_velocity: np.ndarray | None = None,
        names: Sequence[str] | None = None,
        **hyperparameters,
    ) -> DiscreteDMP:
        r"""Return a model of given forcing weights, without a demonstration.

        The model is what :meth:`fit` leaves: it rolls out, starts runners and is written to and
        read from model files like a fitted one, with ``start``, ``goal``, ``duration`` and
        ``start_velocity`` as its "demonstration's" defaults. The weights are those of
        :attr:`weights_`: the forcing input is ``A gate(s) sum_i psi_i w_i / sum_i psi_i``
        with the formulation's amplitude ``A`` (``g - y0`` or ``alpha_z beta_z``), on the kernels
        the hyperparameters lay out (``n_basis`` centres spaced evenly in time, plus the hold
        kernel with ``hold_kernel=True``). With zero weights the ``minjerk`` model is the
        minimum-jerk step from ``start`` to ``goal`` and the others the plain spring-damper.

        Parameters
        ----------
        weights : array (D, K) or (K,)
            Forcing weights (one row per DOF; a 1-D array is one DOF).
        start, goal : arrays (D,)
            Start and goal of the default movement.
        duration : float
            Duration of the default movement (s).
        start_velocity : array (D,), optional
            Initial velocity of the default movement (default zero).
        names : sequence of str, optional
            DOF names (default ``y0, y1, ...``).
        **hyperparameters
            The constructor's keywords; ``n_basis`` defaults to the weights' columns (less the
            hold kernel). The ``"rfwr"`` learner, whose kernels are grown by its fit, is refused.

        Returns
        -------
        DiscreteDMP

        Raises
        ------
        ValueError
            Weights, start, goal or velocity of the wrong shape or not finite, a ``n_basis``
            that does not match the weights' columns, or the ``"rfwr"`` learner.
        """
        w = as_float_array(weights, "weights")
        if w.ndim == 1:
            w = w[None, :]
        if w.ndim != 2 or w.shape[1] < 1:
            raise ValueError(f"weights must have shape (D, K) or (K,), got {np.shape(weights)}")
        if not np.all(np.isfinite(w)):
            raise ValueError("weights must be finite")
        held = bool(hyperparameters.get("hold_kernel", False))
        hyperparameters.setdefault("n_basis", w.shape[1] - int(held))
        model = cls(**hyperparameters)
        if model.learner == "rfwr":
            raise ValueError(
                "learner='rfwr' grows its own kernels in fit; from_weights lays out the fixed "
                "kernels of 'ridge' or 'lwr'"
            )
        config = model._config()
        centres, widths, held = model._kernel_layout(config)
        if w.shape[1] != centres.size:
            raise ValueError(
                f"weights must have {centres.size} columns (n_basis {model.n_basis}"
                f"{' and the hold kernel' if held else ''}), got {w.shape[1]}"
            )
        n_dof = w.shape[0]
        model.centres_ = np.array(centres)
        model.widths_ = np.array(widths)
        model.weights_ = w.copy()
        model.start_ = vector(start, "start", n_dof)
        model.goal_ = vector(goal, "goal", n_dof)
        model.start_velocity_ = (
            np.zeros(n_dof) if start_velocity is None
            else vector(start_velocity, "start_velocity", n_dof)
        )
        model.duration_ = demo_duration(duration, "duration")
        model.dof_names_ = (
            default_dof_names(n_dof) if names is None else check_dof_names(names, n_dof)
        )
        weight = model.forcing_weight
        model.forcing_weight_ = np.full(n_dof, 0.0 if isinstance(weight, str) else float(weight))
        return model

    # ------------------------------------------------------------------ learning
    @single_thread_blas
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

        One recording given as positions alone, fitted by the ``"replay"`` objective with
        derivatives from a linear method (``"auto"``, ``"whittaker"``, ``"gradient"``), takes a
        shortcut with the same result: every term of the objective is then linear in the
        positions, and the fit is one product with a matrix kept for the time grid
        (:func:`~dmpkit.primitives.discrete_replay.replay_fit_operator`).
        """
        self._config()
        demos = _as_demos(t, y, yd, ydd)
        determined = determined_kernels(min(d.n_samples for d in demos))
        if self.learner != "rfwr" and self.n_basis > determined:
            return self._fit_fewer(determined, demos, names)
        return self._fit_demos(demos, names)

    def _fit_demos(self, demos: list[Trajectory], names) -> DiscreteDMP:
        config = self._config()
        form, system = config["form"], config["system"]
        alpha_z, beta_z = config["alpha_z"], config["beta_z"]
        # Which derivatives the fit computes; where the velocities are estimated, the replay fit
        # estimates the start velocity too.
        derived = [(demo.yd is None, demo.ydd is None) for demo in demos]
        estimated = [yd for yd, _ in derived]
        n_dof = demos[0].n_dof
        for k, demo in enumerate(demos):
            demo_duration(demo.duration)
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
        centres, widths, held = self._kernel_layout(config)
        gcv = replay and isinstance(self.forcing_weight, str)
        # With a hold kernel the replay objective holds the goal by position rows, in the
        # acceleration-level formulations (in schaal2003's velocity form they also bend the
        # start of a coarsely sampled demonstration: its forcing rows hold it).
        position_hold = replay and held and not form.velocity_form
        dense = SAMPLES_PER_KERNEL * self.n_basis + 1
        transport = _transport(config, centres, widths)
        if (
            len(demos) == 1
            and demos[0].yd is None
            and demos[0].ydd is None
            and replay
            and not form.velocity_form
            and self.differentiation in LINEAR_METHODS
            and demos[0].n_samples >= dense
            and not gcv
        ):
            # Positions alone: their derivatives, and so the whole replay fit, are linear in the
            # positions (replay_fit_operator).
            return self._fit_linear(
                demos[0], config, centres, widths, transport, dof_names, position_hold
            )
        demos = [with_derivatives(demo, self.differentiation) for demo in demos]
        blocks, replays, designs, velocities = [], [], [], [None] * len(demos)
        residual_norms, hold_rows, answers = [], [], []
        # The grids on a unit duration, with the tau of a unit duration (unit_times): the
        # phase rows and the replay design are kept per sample count, not per duration.
        unit_tau = system.tau_for_duration(1.0, config["convergence"])
        for k, demo in enumerate(demos):
            tau = system.tau_for_duration(demo.duration, config["convergence"])
            n_recorded, duration = demo.n_samples, demo.duration
            unit = unit_times(demo.t, self.hold)
            demo = _hold_at_goal(demo, self.hold)
            times = demo.t - demo.t[0]
            # The phase and the normalised basis on every row, computed once (and kept for a
            # refit on this grid) for the transport, the replay design and the Gram matrix.
            states, basis = _phase_rows(system, unit_tau, unit, centres, widths)
            s, gate = system.phase(states), system.gate(states)
            start, goal = demo.y[0], demo.y[-1]
            if form.amplitude_scaled:
                _warn_degenerate(goal - start, np.ptp(demo.y, axis=0))
            target = forcing_target(form, demo, times, goal, alpha_z, beta_z, tau)
            target -= form.offset(goal, start, s, stiffness)
            if transport is not None:
                carried = gate * (basis @ transport)
                target -= np.outer(carried, goal - start)
            n_hold = times.size - n_recorded
            if replay:
                # Positions on the recorded samples, and on the hold's with a position hold (else
                # the hold is the forcing rows' to keep). The start velocity on the unit
                # duration: tau * yd0 is the same in both.
                known = np.zeros(n_dof) if estimated[k] else demo.yd[0] * duration
                replayed = times.size if position_hold else n_recorded
                design, free, gram, response = _replay_rows(
                    form, system, alpha_z, beta_z, unit_tau, unit[:replayed], centres, widths,
                    start, known, goal, transport, states[:replayed], basis[:replayed],
                    n_recorded,
                )
                residual = _held_targets(demo.y[:n_recorded], replayed - n_recorded) - free
                if estimated[k]:
                    gram, rhs, offset, slope = free_start_velocity(
                        design, gram, residual, response
                    )
                    velocities[k] = (offset, slope, tau)
                else:
                    rhs = design.T @ residual
                replays.append((gram, rhs))
                if gcv:
                    # The residual's norm off the start velocity, the hold's forcing rows, and
                    # how the forcing target answers the replay's own kernel responses (the
                    # forcing rows' share of the fit's effective parameters), processed with it.
                    norm = np.einsum("td,td->d", residual, residual)
                    if estimated[k]:
                        norm -= offset**2 * float(response @ response)
                    residual_norms.append(norm)
                    hold_rows.append(0 if position_hold else n_hold)
                    answer = target_response(
                        form, system, alpha_z, beta_z, unit_tau, unit, n_recorded,
                        design[:n_recorded],
                        np.outer(response[:n_recorded], slope) if estimated[k] else None,
                        derived[k], self.differentiation, centres, widths, transport,
                    )
                    target = np.concatenate([target, answer], axis=1)
            if self.learner != "rfwr" and n_recorded < dense:
                # RFWR grows its own kernels; the fixed bases need rows between coarse samples.
                s, gate, target = _densify_rows(
                    system, tau, times, n_recorded, dense, s, gate, target
                )
                basis = normalized_design(s, centres, widths)
            if replay and n_hold:
                s, gate, target, basis = _replay_forcing_rows(
                    s, gate, target, basis, n_hold, position_hold
                )
            if gcv:
                target, answer = target[:, :n_dof], target[:, n_dof:]
                answers.append(answer)
            designs.append(basis * gate[:, None])
            blocks.append(
                RegressionBlock(
                    s,
                    gate,
                    form.amplitude(goal, start, stiffness),
                    target,
                )
            )
        gcv_terms = None
        if gcv:
            gcv_terms = (
                answers, hold_rows, residual_norms, sum(d.n_samples for d in demos),
                sum(estimated) + len(demos),
            )
        centres, widths, weights, forcing_weight = self._solve(
            blocks, designs, replays, centres, widths, gcv_terms
        )
        self.centres_ = np.array(centres)
        self.widths_ = np.array(widths)
        self.weights_ = weights
        self.start_ = sum(d.y[0] for d in demos) / len(demos)
        self.goal_ = sum(d.y[-1] for d in demos) / len(demos)
        self.start_velocity_ = sum(
            _start_velocity(demo, velocity, weights, block.amplitude)
            for demo, velocity, block in zip(demos, velocities, blocks, strict=True)
        ) / len(demos)
        self.duration_ = sum(d.duration for d in demos) / len(demos)
        self.dof_names_ = dof_names
        self.forcing_weight_ = forcing_weight
        return self

    def _fit_fewer(self, determined: int, demos, names) -> DiscreteDMP:
        """Fit on the kernels the samples determine, and say so.

        With kernels closer than :data:`MIN_KERNEL_SPACING` sample steps the fit leaves the
        forcing term free between the samples: replays at the recording's step and at a finer
        one then differ (up to 4.5 % of the extent on a 47-frame clip with 100 kernels, 3.7 %
        with 40), and the densified rows of a few samples and many kernels need gigabytes (10,000
        kernels on 100 samples: 7.6 GiB). So ``determined`` kernels are fitted instead:
        ``weights_`` has that many columns (and :attr:`n_basis_` says how many), ``n_basis``
        keeps the value asked for.
        """
        n = min(d.n_samples for d in demos)
        warnings.warn(
            f"n_basis={self.n_basis} kernels would be {(n - 1) / (self.n_basis - 1):.2g} sample "
            f"steps apart on a demonstration of {n} samples, closer than the "
            f"{MIN_KERNEL_SPACING:g} steps its samples determine (the forcing term would be free "
            "between the samples, and the replay would depend on its step): fitted with "
            f"{determined} kernels instead; use a finer recording for more",
            UnderdeterminedKernelsWarning,
            stacklevel=4,
        )
        fitted = type(self)(**{**self.get_params(deep=False), "n_basis": determined})
        fitted._fit_demos(demos, names)
        for name, value in vars(fitted).items():
            if name.endswith("_") and not name.startswith("_"):
                setattr(self, name, value)
        return self

    @property
    def n_basis_(self) -> int:
        """The number of kernels fitted, without the hold kernel.

        ``n_basis``, or fewer where the samples determine fewer; RFWR's grown count.
        """
        self.check_fitted()
        held = bool(self.hold_kernel) and self.hold > 0 and self.learner != "rfwr"
        return int(self.weights_.shape[1]) - int(held)

    def _solve(self, blocks, designs, replays, centres, widths, gcv_terms):
        """Return the fit's centres, widths and weights, and each DOF's forcing weight.

        ``gcv_terms``: :func:`replay_gcv_weights`'s further arguments when GCV chooses the
        forcing weight (``answers, hold_rows, residual_norms, n_rows, n_eliminated``).
        """
        amplitudes = np.array([block.amplitude for block in blocks])
        if gcv_terms is not None:
            answers, hold_rows, residual_norms, n_rows, n_eliminated = gcv_terms
            weights, chosen = replay_gcv_weights(
                designs, [block.target for block in blocks], answers, hold_rows, replays,
                residual_norms, amplitudes, self.ridge, n_rows, n_eliminated,
            )
            return centres, widths, weights, chosen
        fixed = np.full(amplitudes.shape[1], float(self.forcing_weight))
        if self.learner == "rfwr":
            centres, widths, weights = fit_forcing_rfwr(
                np.concatenate([b.s for b in blocks]),
                np.concatenate([b.regressor for b in blocks]),
                np.concatenate([b.target for b in blocks]),
                **(self.rfwr_params or {}),
            )
            return centres, widths, weights, fixed
        if self.learner == "lwr":
            return centres, widths, fit_lwr(blocks, centres, widths), fixed
        grams, rhss = gram_blocks(blocks, centres, widths, designs)
        if replays:
            grams, rhss = _replay_objective(grams, rhss, replays, self.forcing_weight)
        return centres, widths, solve_ridge(grams, rhss, amplitudes, self.ridge), fixed

    def _fit_linear(
        self, demo, config, centres, widths, transport, dof_names, position_hold
    ) -> DiscreteDMP:
        """Fit one recording of positions by the grid's linear operator (same weights as fit)."""
        form, system = config["form"], config["system"]
        alpha_z, beta_z = config["alpha_z"], config["beta_z"]
        tau = system.tau_for_duration(demo.duration, config["convergence"])
        start, goal = demo.y[0], demo.y[-1]
        if form.amplitude_scaled:
            _warn_degenerate(goal - start, np.ptp(demo.y, axis=0))
        # On the unit duration (unit_times): one operator serves every duration of this grid.
        factor, design, velocity, slope = replay_fit_operator(
            form, system, alpha_z, beta_z, system.tau_for_duration(1.0, config["convergence"]),
            unit_times(demo.t), centres, widths, transport, self.hold, self.forcing_weight,
            self.ridge, self.differentiation, position_hold,
        )
        amplitude = form.amplitude(goal, start, alpha_z * beta_z)
        self.centres_ = np.array(centres)
        self.widths_ = np.array(widths)
        from scipy.linalg import cho_solve  # here: loading a model file needs no scipy.linalg

        solved = cho_solve((factor, True), design @ demo.y, check_finite=False)
        self.weights_ = per_amplitude(solved.T, amplitude)
        self.start_ = start.copy()
        self.goal_ = goal.copy()
        self.start_velocity_ = (velocity @ demo.y - slope @ solved) / tau
        self.duration_ = demo.duration
        self.dof_names_ = dof_names
        self.forcing_weight_ = np.full(demo.n_dof, float(self.forcing_weight))
        return self

    # ------------------------------------------------------------------ evaluation
    def _resolve(self, start, start_velocity, goal, duration):
        """Rollout arguments with the demonstration's values as defaults."""
        return resolve_movement(self, start, start_velocity, goal, duration)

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
        weights: np.ndarray | None = None,
    ) -> Trajectory | TrajectoryBatch:
        r"""Replay the movement open loop, or a batch of movements at once.

        Parameters
        ----------
        start, goal : arrays (D,) or (N, D), optional
            New start and goal (default: the demonstrations').
        start_velocity : array (D,) or (N, D), optional
            Initial velocity (default: the demonstrations' initial velocity scaled to the new
            duration, so a demo that begins in motion is reproduced).
        duration : float, optional
            Movement time; ``tau`` scales with it (default: the demonstrations'). One number,
            also in a batch (a batch of durations is refused: each has its own responses).
        dt : float
            Sampling step. When ``t_end / dt`` is within ``1e-5`` (relative) of a whole number
            ``n``, e.g. a clip's step stored in single precision, the step is ``t_end / n``
            and the last sample lies at ``t_end`` (:func:`~dmpkit._validation.snapped_step`).
        t_end : float, optional
            Integrate until this time instead of ``duration`` (e.g. to watch convergence).
        weights : array (D, K) or (N, D, K), optional
            Forcing-term weights to replay instead of :attr:`weights_` (the model is not
            changed), e.g. the samples of a policy search.

        Returns
        -------
        Trajectory or TrajectoryBatch
            Samples at ``k dt`` for ``k = 0 .. floor(t_end / dt)`` with ``y``, ``yd``, ``ydd``;
            a :class:`~dmpkit.data.trajectory.TrajectoryBatch` (arrays (N, T, D)) when any of
            ``weights``, ``start``, ``start_velocity`` and ``goal`` has a leading batch axis of
            length ``N``, member ``n`` equal to the single rollout of its arguments.

        Notes
        -----
        With ``weights`` or a batch the replay is its affine form
        (:func:`~dmpkit.primitives.discrete_batch.rollout_responses`): the responses
        ``R`` (T, K + 4) of the grid's kernels, unit start, start velocity, goal and offset,
        computed once, times every member's coefficients,

        .. math::

            y_{nj} = R \, [A_{nj} w_{nj};\ y_{0,nj};\ \tau \dot y_{0,nj};\ g_{nj};\
            g_{nj} - y_{0,nj}],

        one matrix product for all members (and the same for ``yd``, ``ydd``).

        Every path of ``rollout`` (the closed-form propagation, the compiled replay and the
        affine batch) serves the unlimited case: position, velocity and acceleration limits
        and phase stopping act in the stepped runner (:meth:`start` with ``limits=``).
        """
        batched = weights is not None or any(
            np.ndim(v) == 2 for v in (start, start_velocity, goal) if v is not None
        )
        if batched:
            return batch_rollout(
                self, weights, start, start_velocity, goal, duration, dt=dt, t_end=t_end
            )
        start, start_velocity, goal, duration = self._resolve(
            start, start_velocity, goal, duration
        )
        dt, t_end, snapped, n_steps = movement_grid(
            duration, dt, t_end, start.size, 12, "a rollout"
        )
        plan = self._plan()
        tau = plan.tau_for(duration)
        step_ratio(dt, tau)
        if USE_NUMBA:
            # Compiled: the online step's kernel, run for every step in one call.
            runner = DiscreteRunner._from_plan(plan, start, start_velocity, goal, duration)
            return _end_at(runner._replay(dt, n_steps), t_end, snapped)
        states = phase_on_grid(plan.system, n_steps, dt, tau)
        u, du = plan.forcing_on_grid(states, plan.system.rates(states, tau), goal, start)
        _check_forcing(u, du, plan, goal, start)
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
        return _end_at(
            Trajectory(np.arange(n_steps + 1) * dt, yz[:, 0], yd, ydd), t_end, snapped
        )

    # ------------------------------------------------------------------ online execution
    def start(
        self,
        *,
        start: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
        goal: np.ndarray | None = None,
        duration: float | None = None,
        filter_changes: bool = False,
        alpha_filter: float | None = None,
        limits: Limits | None = None,
    ) -> DiscreteRunner:
        """Return a :class:`DiscreteRunner` at ``t = 0``: ``DiscreteRunner(self, ...)``.

        Arguments as for :meth:`rollout`, plus the following.

        Parameters
        ----------
        filter_changes : bool
            Move the goal of :meth:`DiscreteRunner.set_goal` through the goal filter (two
            cascaded first-order stages of gain ``alpha_goal``), so the acceleration stays
            continuous; by default the goal jumps. The rhythmic DMP's
            :meth:`~dmpkit.primitives.rhythmic_dmp.RhythmicDMP.start` has the same keyword for
            its baseline and amplitude.
        alpha_filter : float, optional
            The filter's gain (default the hyperparameter ``alpha_goal``, ``alpha_z / 2``).
        limits : Limits, optional
            Position, velocity and acceleration limits the runner's steps honour
            (:class:`~dmpkit.primitives.limits.Limits`).
        """
        return DiscreteRunner(
            self, start=start, start_velocity=start_velocity, goal=goal, duration=duration,
            filter_changes=filter_changes, alpha_filter=alpha_filter, limits=limits,
        )


def _end_at(trajectory, t_end: float, snapped: bool):
    """Return ``trajectory`` with its last time exactly ``t_end`` when its grid was snapped."""
    if snapped:
        trajectory.t[-1] = t_end
    return trajectory


def _start_velocity(demo, velocity, weights, amplitude) -> np.ndarray:
    """Return a demonstration's start velocity: estimated by the replay fit, or its own."""
    if velocity is None:
        return demo.yd[0]
    offset, slope, tau = velocity
    return (offset - (weights * amplitude[:, None]) @ slope) / tau


def _transport(config: dict, centres: np.ndarray, widths: np.ndarray) -> np.ndarray | None:
    """Return the minimum-jerk transport weights of a ``minjerk`` model, else ``None``.

    On the time-spaced kernels, for RFWR too: its replay carries the transport on the kernels it
    grew (the same minimum-jerk step, fitted on those).
    """
    if not config["form"].transport:
        return None
    return transport_weights(
        config["system"], config["alpha_z"], config["beta_z"], config["convergence"], centres,
        widths,
    )

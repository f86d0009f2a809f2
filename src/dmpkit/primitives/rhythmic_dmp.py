r"""The rhythmic (limit-cycle) DMP model: learn a periodic movement and replay it.

A :class:`RhythmicDMP` is the rhythmic DMP of Ijspeert, Nakanishi and Schaal [1]_ in the
acceleration form of Ijspeert et al. (2013) [2]_, per DOF :math:`j`:

.. math::

    \tau \dot z_j &= \alpha_z (\beta_z (g_j - y_j) - z_j) + f_j, \qquad
    \tau \dot y_j = z_j, \qquad \tau \dot\phi = 1, \qquad
    \tau = \frac{\mathrm{period}}{2\pi}, \\
    f_j &= r_j \frac{\sum_i \psi_i(\phi_j) w_{ji}}{\sum_i \psi_i(\phi_j)}, \qquad
    \phi_j = m_j \phi + \delta_j,

with von Mises kernels ``psi_i`` (:mod:`dmpkit.numerics.periodic`), baseline ``g_j``, amplitude
``r_j``, a fixed phase offset ``delta_j`` and an integer frequency ratio ``m_j`` of each DOF on the
one shared phase. The transformation system is the one every DMP of dmpkit uses
(:mod:`dmpkit.numerics.transformation`), discretised exactly with the forcing held as a cubic
Hermite polynomial whose derivative ``df_j/dt = r_j m_j dPhi/dphi dphi/dt`` is analytic, so
offline :meth:`RhythmicDMP.rollout` and the online steps of a
:class:`~dmpkit.primitives.rhythmic_runner.RhythmicRunner` agree to rounding.

For fixed weights the system is a stable linear filter driven by a periodic input, so its state
converges to one periodic orbit whatever the initial state (the limit cycle). The online
learner of Gams et al. [3]_ (:mod:`dmpkit.primitives.rhythmic_online`) builds this model from
a signal as it arrives.

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Schaal, S. (2003). Learning attractor landscapes for
   learning motor primitives. Advances in Neural Information Processing Systems 15,
   1547-1554. MIT Press.
.. [2] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
.. [3] Gams, A., Ijspeert, A. J., Schaal, S., Lenarcic, J. (2009). On-line learning and
   modulation of periodic movements with nonlinear dynamical systems. Autonomous Robots, 27(1),
   3-23.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dmpkit._estimator import FittedMixin, ParamsMixin, check_dof_names, default_dof_names
from dmpkit._jit import single_thread_blas
from dmpkit._validation import (
    MIN_STEPS_PER_DURATION,
    bounded_float,
    choice,
    demo_duration,
    gain,
    grid_steps,
    n_basis_count,
    positive_float,
    positive_int,
    snapped_step,
    step_ratio,
)
from dmpkit.data.differentiation import differentiate, is_uniform
from dmpkit.data.trajectory import Trajectory, TrajectoryBatch
from dmpkit.numerics.linear import propagate
from dmpkit.numerics.periodic import (
    TWO_PI,
    default_width,
    dof_groups,
    estimate_period,
    grouped_periodic_shape,
    periodic_design,
    periodicity_score,
    von_mises_activations,
    von_mises_centres,
)
from dmpkit.numerics.transformation import (
    GOAL,
    U_Z,
    input_contribution,
    outputs,
    step_matrices,
)
from dmpkit.primitives.rhythmic_runner import (
    RhythmicRunner,
    initial_state,
    resolve_modulation,
)
from dmpkit.primitives.rhythmic_runner import wrapped_phase as _wrapped

LEARNERS = ("ridge", "lwr")
BASELINES = ("mean", "midrange")
AMPLITUDES = ("extent", "one")
WIDTH_SCALE_RANGE = (0.05, 10.0)
"""Accepted ``width_scale`` of a :class:`RhythmicDMP`: below 0.05 of the centre spacing (a width
``h`` above ``10 n_basis^2``) every kernel vanishes between its neighbours' centres; above 10
every kernel covers the whole cycle."""


def kernel_width(n_basis: int, width_scale: float) -> float:
    r"""Return the von Mises width ``h`` of kernels ``width_scale`` centre spacings wide.

    Near its centre a von Mises kernel :math:`\exp(h (\cos(\phi - c) - 1))` is a Gaussian of
    standard deviation :math:`1 / \sqrt{h}`; with the centre spacing :math:`\Delta = 2\pi / N`,
    a standard deviation of :math:`s \Delta` is

    .. math:: h = \left(\frac{N}{2\pi s}\right)^2,

    the meaning ``width_scale`` has for the Gaussian kernels of
    :class:`~dmpkit.primitives.discrete.DiscreteDMP` (Schaal 2006).
    """
    return (n_basis / (TWO_PI * width_scale)) ** 2


def width_scale_of(n_basis: int, width: float) -> float:
    """Return the ``width_scale`` of ``n_basis`` von Mises kernels of width ``h``.

    The inverse of :func:`kernel_width`: ``s = N / (2 pi sqrt(h))``.
    """
    return n_basis / (TWO_PI * float(np.sqrt(width)))


@dataclass(frozen=True, eq=False)
class RhythmicConfig:
    """The validated hyperparameters of a :class:`RhythmicDMP`, with their defaults resolved.

    Returned by :attr:`RhythmicDMP.config`; a snapshot (changing the model's hyperparameters
    afterwards does not change it), with read-only arrays.

    Attributes
    ----------
    n_basis : int
        Number of von Mises kernels per DOF.
    alpha_z, beta_z : float
        Transformation gains (``beta_z`` resolved to ``alpha_z / 4`` when not given).
    width_scale : float
        Kernel standard deviation as a fraction of the centre spacing (resolved from the learner
        when not given).
    width : float
        The von Mises width ``h`` this makes (:func:`kernel_width`).
    centres, widths : arrays (K,)
        The kernels' centres ``2 pi i / K`` and widths.
    frequency_ratios : tuple of int or None
        The requested ratios ``m_j``, or None (all 1).
    """

    n_basis: int
    alpha_z: float
    beta_z: float
    width_scale: float
    width: float
    centres: np.ndarray
    widths: np.ndarray
    frequency_ratios: tuple[int, ...] | None

    def ratios_for(self, n_dof: int) -> np.ndarray:
        """Return the frequency ratios of a model with ``n_dof`` DOF (all 1 when not given).

        Raises
        ------
        ValueError
            The requested ratios are not ``n_dof`` of them.
        """
        if self.frequency_ratios is None:
            return np.ones(n_dof, dtype=int)
        if len(self.frequency_ratios) != n_dof:
            raise ValueError(
                f"frequency_ratios must have {n_dof} entries (one per DOF), got "
                f"({len(self.frequency_ratios)},)"
            )
        return np.array(self.frequency_ratios, dtype=int)


def _read_only(values: np.ndarray) -> np.ndarray:
    out = np.array(values, dtype=float)
    out.flags.writeable = False
    return out


class RhythmicDMP(FittedMixin, ParamsMixin):
    r"""A multi-DOF rhythmic DMP on one shared periodic phase (Ijspeert et al. 2013).

    Per DOF :math:`j`, with baseline :math:`g_j`, amplitude :math:`r_j` and von Mises kernels on
    the DOF's phase :math:`\phi_j = m_j \phi + \delta_j`,

    .. math::

        \tau \dot z_j = \alpha_z (\beta_z (g_j - y_j) - z_j)
        + r_j \frac{\sum_i \psi_i(\phi_j) w_{ji}}{\sum_i \psi_i(\phi_j)}, \qquad
        \tau \dot y_j = z_j, \qquad \tau \dot \phi = 1,

    :math:`\psi_i(\phi) = \exp(h (\cos(\phi - c_i) - 1))`, :math:`\tau = T / (2\pi)` for the
    period :math:`T`.

    Parameters
    ----------
    n_basis : int
        Number of von Mises kernels per DOF, centred at ``c_i = 2 pi i / N``.
    alpha_z, beta_z : float
        Transformation gains (default 25 and ``alpha_z / 4``, critical damping).
    width_scale : float, optional
        Kernel standard deviation as a fraction of the centre spacing ``2 pi / n_basis``, as
        for :class:`~dmpkit.primitives.discrete.DiscreteDMP` (:func:`kernel_width` gives the
        von Mises width ``h``). Default from :func:`dmpkit.numerics.periodic.default_width`: 1
        for the ridge learner, ``h = (n_basis / 2 pi)^2``; for the locally weighted learner
        ``h = 2.5 n_basis``, a scale of ``sqrt(n_basis / 2.5) / (2 pi)`` (0.50 for 25 kernels).
    frequency_ratios : sequence of int, optional
        Integer multiplier ``m_j`` of each DOF's phase on the shared phase (default all 1). A DOF
        with ``m_j = 2`` runs two cycles per period, e.g. the vertical axis of a figure 8; with all
        ratios 1 the same figure 8 is learned into the weights instead (both are exact; ratios
        spend the kernels on one cycle of the faster DOF). Must match the demonstration's DOF.
    baseline_estimate : {"mean", "midrange"}
        How the baseline ``g`` (:attr:`baseline_`) is estimated from the demonstration (over whole
        periods): the mean, or the midpoint of minimum and maximum (pydmps).
    amplitude_estimate : {"extent", "one"}
        How the amplitude ``r`` (:attr:`amplitude_`) is estimated: half the demonstration's
        extent, or 1. With "extent" the weights describe a unit-amplitude shape, so a new ``r`` is
        a new amplitude in the demo's units.
    learner : {"ridge", "lwr"}
        Batch learner on the normalised von Mises basis: global regularised least squares, or
        the per-kernel weighted average ``w_i = sum psi_i f / sum psi_i``.
    ridge : float
        Relative regularisation of the "ridge" learner.
    min_periodicity : float
        The smallest accepted periodicity score of a demonstration (``1 - |y(t+T) - y(t)|^2 /
        (2 var y)``; 1 is exactly periodic); below it ``fit`` raises ``ValueError``.
    differentiation : {"auto", "savgol", "spline", "gradient"}
        How ``fit`` differentiates demonstrations given without velocities.

    Attributes
    ----------
    weights_ : array (D, K)
    centres_, widths_ : arrays (K,)
    period_ : float
        The demonstration's period (given or estimated).
    baseline_, amplitude_ : arrays (D,)
        ``g`` and ``r`` of the demonstration.
    frequency_ratios_ : array (D,) of int
    periodicity_ : float
        The demonstration's periodicity score.
    dof_names_ : list of str
        One name per DOF (``fit``'s ``names``, default ``y0, y1, ...``).

    Notes
    -----
    The default ``ridge`` (1e-8) is larger than the discrete DMP's (1e-10): the von Mises design
    of whole periods is denser (every kernel is active on every cycle) and its default kernels
    are wider, so its Gram matrix is worse conditioned; the figures of both models were measured
    with their own default.
    """

    def __init__(
        self,
        n_basis: int = 25,
        *,
        alpha_z: float = 25.0,
        beta_z: float | None = None,
        width_scale: float | None = None,
        frequency_ratios: Sequence[int] | None = None,
        baseline_estimate: str = "mean",
        amplitude_estimate: str = "extent",
        learner: str = "ridge",
        ridge: float = 1e-8,
        min_periodicity: float = 0.8,
        differentiation: str = "auto",
    ) -> None:
        self.n_basis = n_basis
        self.alpha_z = alpha_z
        self.beta_z = beta_z
        self.width_scale = width_scale
        self.frequency_ratios = frequency_ratios
        self.baseline_estimate = baseline_estimate
        self.amplitude_estimate = amplitude_estimate
        self.learner = learner
        self.ridge = ridge
        self.min_periodicity = min_periodicity
        self.differentiation = differentiation

    # ------------------------------------------------------------------ configuration
    def _gains(self) -> tuple[float, float]:
        alpha_z = gain(self.alpha_z, "alpha_z")
        beta_z = alpha_z / 4.0 if self.beta_z is None else gain(self.beta_z, "beta_z")
        return alpha_z, beta_z

    def _width_scale(self) -> float:
        n = n_basis_count(self.n_basis)
        if self.width_scale is None:
            return width_scale_of(n, default_width(n, local=self.learner == "lwr"))
        low, high = WIDTH_SCALE_RANGE
        return bounded_float(
            self.width_scale, "width_scale", low, high,
            "below 0.05 of the centre spacing every kernel vanishes between its neighbours' "
            "centres; above 10 every kernel covers the whole cycle",
        )

    def _basis(self) -> tuple[np.ndarray, np.ndarray]:
        n = n_basis_count(self.n_basis)
        if self.width_scale is None:
            # The default width itself, not its round trip through a scale.
            return von_mises_centres(n, default_width(n, local=self.learner == "lwr"))
        return von_mises_centres(n, kernel_width(n, self._width_scale()))

    def _requested_ratios(self) -> tuple[int, ...] | None:
        if self.frequency_ratios is None:
            return None
        ratios = np.asarray(self.frequency_ratios)
        if ratios.ndim > 1:
            raise ValueError(
                f"frequency_ratios must be a sequence of integers (one per DOF), got shape "
                f"{ratios.shape}"
            )
        ratios = np.atleast_1d(ratios)
        if not np.issubdtype(ratios.dtype, np.integer) or np.any(ratios < 1):
            raise ValueError(f"frequency_ratios must be positive integers, got {ratios.tolist()}")
        return tuple(int(m) for m in ratios)

    def _ratios(self, n_dof: int) -> np.ndarray:
        return self.config.ratios_for(n_dof)

    @property
    def config(self) -> RhythmicConfig:
        """The validated hyperparameters with their defaults resolved (a frozen snapshot).

        Raises
        ------
        ValueError, TypeError
            A hyperparameter is out of its range or of the wrong type.
        """
        alpha_z, beta_z = self._gains()
        centres, widths = self._basis()
        return RhythmicConfig(
            n_basis=int(centres.size),
            alpha_z=alpha_z,
            beta_z=beta_z,
            width_scale=self._width_scale(),
            width=float(widths[0]),
            centres=_read_only(centres),
            widths=_read_only(widths),
            frequency_ratios=self._requested_ratios(),
        )


    # ------------------------------------------------------------------ learning
    @single_thread_blas
    def fit(
        self,
        t: np.ndarray | Trajectory,
        y: np.ndarray | None = None,
        yd: np.ndarray | None = None,
        ydd: np.ndarray | None = None,
        *,
        period: float | None = None,
        names: Sequence[str] | None = None,
    ) -> RhythmicDMP:
        """Learn the limit cycle from a periodic demonstration.

        Parameters
        ----------
        t : array (T,) or Trajectory
            Sample times, or the demonstration.
        y : array (T, D) or (T,)
            Positions (several periods and DOF at once).
        yd, ydd : arrays (T, D), optional
            Velocities and accelerations; differentiated from ``y`` when missing.
        period : float, optional
            The period in seconds; estimated from ``y`` when missing
            (:func:`dmpkit.numerics.periodic.estimate_period`; needs uniform sampling and at least
            two periods).
        names : sequence of str, optional
            One name per DOF (e.g. a CSV header's), kept as :attr:`dof_names_` and written to
            model files and replay CSVs (default ``y0, y1, ...``), as for
            :meth:`DiscreteDMP.fit <dmpkit.primitives.discrete.DiscreteDMP.fit>`.

        Returns
        -------
        self

        Notes
        -----
        Only whole periods are used. With ``tau = period / 2 pi`` and the phase
        ``phi(t) = (t - t0) / tau``, the target ``f_target = tau^2 ydd - alpha_z (beta_z (g - y) -
        tau yd)`` divided by ``r`` is regressed on the normalised von Mises basis at each DOF's
        phase ``m_j phi``.
        """
        alpha_z, beta_z = self._gains()
        centres, widths = self._basis()
        choice(self.learner, "learner", LEARNERS)
        choice(self.baseline_estimate, "baseline_estimate", BASELINES)
        choice(self.amplitude_estimate, "amplitude_estimate", AMPLITUDES)
        positive_float(self.ridge, "ridge", allow_zero=True)
        if isinstance(t, Trajectory):
            if y is not None or yd is not None or ydd is not None:
                raise ValueError("y, yd and ydd must not be given together with a Trajectory")
            demo = t.checked("t")
        else:
            if y is None:
                raise ValueError("y is required when t is an array of times")
            demo = Trajectory(t, y, yd, ydd)
        ratios = self._ratios(demo.n_dof)
        dof_names = (
            default_dof_names(demo.n_dof) if names is None else check_dof_names(names, demo.n_dof)
        )
        demo_duration(demo.duration)
        times = demo.t - demo.t[0]
        if period is None:
            if not is_uniform(times):
                raise ValueError(
                    "t must be uniformly sampled to estimate the period; pass period= instead"
                )
            period = estimate_period(times, _unit_scale(demo.y))
        period = positive_float(period, "period")
        _check_resolution(period, ratios, float(np.median(np.diff(times))), "the demonstration")
        step = float(np.median(np.diff(times)))
        # A demonstration of one period without its closing sample (t = arange(0, T, dt)) is
        # short of the period by less than a step: the first sample closes it.
        if demo.duration < period * (1.0 - 1e-9) - 1.5 * step:
            raise ValueError(
                f"y: the demonstration ({demo.duration:.4g} s) is shorter than one period "
                f"({period:.4g} s) by more than a sample step ({step:.4g} s)"
            )
        score = _periodicity(times, _unit_scale(demo.y), period)
        one_cycle = demo.duration / period + 1e-9 < 2.0
        if one_cycle:
            # One lag spans the record: the score is the closure of the cycle alone, checked by
            # joint instead.
            _check_closure(times, demo.y, period, step, dof_names)
        elif not score >= self.min_periodicity:  # a NaN score is not periodic either
            raise ValueError(
                f"y does not look periodic with period {period:.4g} s (periodicity score "
                f"{score:.3f} < min_periodicity {self.min_periodicity})"
            )
        if demo.yd is None or demo.ydd is None:
            vel, acc = differentiate(demo.t, demo.y, self.differentiation)
            demo = Trajectory(
                demo.t,
                demo.y,
                vel if demo.yd is None else demo.yd,
                acc if demo.ydd is None else demo.ydd,
            )
        n_periods = max(1, int(np.floor(demo.duration / period + 1e-9)))
        keep = times < n_periods * period - 1e-9 * period
        ys, yds, ydds = demo.y[keep], demo.yd[keep], demo.ydd[keep]
        if self.baseline_estimate == "mean":
            g = ys.mean(axis=0)
        else:
            g = 0.5 * (ys.min(axis=0) + ys.max(axis=0))
        if self.amplitude_estimate == "extent":
            half = 0.5 * np.ptp(ys, axis=0)
            r = np.where(half > 1e-12 * max(1.0, float(np.max(np.abs(ys)))), half, 1.0)
        else:
            r = np.ones(demo.n_dof)
        tau = period / TWO_PI
        target = (tau**2 * ydds - alpha_z * (beta_z * (g - ys) - tau * yds)) / r
        phi = times[keep] / tau
        weights = np.empty((demo.n_dof, centres.size))
        for m in np.unique(ratios):
            cols = np.flatnonzero(ratios == m)
            if self.learner == "ridge":
                design = periodic_design(m * phi, centres, widths)
                weights[cols] = _ridge(design, target[:, cols], self.ridge)
            else:
                psi = von_mises_activations(m * phi, centres, widths)
                weights[cols] = (target[:, cols].T @ psi) / (psi.sum(axis=0) + 1e-10)
        self.centres_, self.widths_ = centres, widths
        self.weights_ = weights
        self.period_ = float(period)
        self.baseline_ = g
        self.amplitude_ = r
        self.frequency_ratios_ = ratios
        self.periodicity_ = score
        self.dof_names_ = dof_names
        return self

    # ------------------------------------------------------------------ evaluation
    def _resolve(self, period, frequency, amplitude, baseline, phase_offsets):
        return resolve_modulation(self, period, frequency, amplitude, baseline, phase_offsets)

    def forcing(
        self,
        phase: np.ndarray,
        amplitude: np.ndarray,
        phase_offsets: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the forcing ``f`` (shape ``phase.shape + (D,)``) at shared phases ``phase``.

        Also its derivative with respect to the shared phase, ``df/dphi = r m dPhi/dphi_j``.
        """
        self.check_fitted()
        shape, dshape = self._shape(np.asarray(phase, float), self._dof_groups(phase_offsets))
        return amplitude * shape, amplitude * dshape

    def _shape(self, phase: np.ndarray, groups) -> tuple[np.ndarray, np.ndarray]:
        """``Phi(m_j phi + delta_j)`` and ``m_j dPhi/dphi_j`` for every DOF."""
        return grouped_periodic_shape(
            phase, groups, self.centres_, self.widths_, self.weights_, self.frequency_ratios_
        )

    def _dof_groups(self, phase_offsets) -> list[tuple[int, float, np.ndarray]]:
        """DOF with the same ratio and offset, which share one evaluation of the kernels."""
        m = self.frequency_ratios_
        offsets = np.broadcast_to(np.asarray(phase_offsets, float), m.shape)
        key = (m.tobytes(), offsets.tobytes())
        cache = self.__dict__.setdefault("_groups_cache", {})
        if key not in cache:
            cache[key] = dof_groups(m, offsets)
        return cache[key]

    @single_thread_blas
    def limit_cycle_state(
        self,
        phase: float = 0.0,
        *,
        period: float | None = None,
        frequency: float | None = None,
        amplitude: np.ndarray | float | None = None,
        baseline: np.ndarray | None = None,
        phase_offsets: np.ndarray | None = None,
        samples: int = 512,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity (D,) on the limit cycle at shared phase ``phase``.

        The periodic orbit ``x0 = Phi^M x0 + c`` of the exact one-period map (``M = samples``
        steps, ``c`` the response to one period of forcing from rest) is
        ``x0 = (I - Phi^M)^{-1} c``.
        """
        tau, r, g, offsets = self._resolve(period, frequency, amplitude, baseline, phase_offsets)
        samples = positive_int(samples, "samples", minimum=4)
        alpha_z, beta_z = self._gains()
        h = TWO_PI * tau / samples
        phi_mat, gamma = step_matrices(alpha_z, beta_z, tau, h)
        grid = _wrapped(phase) + np.arange(samples + 1) * (h / tau)
        f, dfdphi = self.forcing(grid, r, offsets)
        df = dfdphi / tau
        n = r.size
        g_row = np.broadcast_to(g, (samples, n))
        drive = _drive(gamma, (f[:-1], df[:-1], f[1:], df[1:]), (g_row, None, g_row, None))
        response = propagate(phi_mat, np.zeros((2, n)), drive)[-1]
        power = np.linalg.matrix_power(phi_mat, samples)
        yz = np.linalg.solve(np.eye(2) - power, response)
        return yz[0], yz[1] / tau

    @single_thread_blas
    def rollout(
        self,
        *,
        t_end: float | None = None,
        dt: float = 0.001,
        period: float | None = None,
        frequency: float | None = None,
        amplitude: np.ndarray | float | None = None,
        baseline: np.ndarray | None = None,
        phase: float = 0.0,
        phase_offsets: np.ndarray | None = None,
        start: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
        weights: np.ndarray | None = None,
    ) -> Trajectory | TrajectoryBatch:
        """Replay the oscillation open loop with constant parameters, or a batch of them.

        Parameters
        ----------
        t_end : float, optional
            How long to replay, in s (default one period), as ``t_end`` of the discrete
            :meth:`~dmpkit.primitives.discrete.DiscreteDMP.rollout`; the timing itself is
            ``period`` or ``frequency``.
        dt : float
            Sampling step.
        period, frequency : float, optional
            New period (s) or frequency (Hz); default the demonstration's.
        amplitude : array (D,) or float, optional
            New amplitude ``r`` (> 0); default the demonstration's.
        baseline : array (D,), optional
            New baseline ``g``.
        phase : float
            Initial shared phase (rad).
        phase_offsets : array (D,), optional
            Constant offsets ``delta_j`` added to each DOF's phase (e.g. ``[0, pi]`` for arms in
            anti-phase); the demonstrated phase relations are already in the weights.
        start, start_velocity : arrays (D,), optional
            Initial state (default: on the limit cycle at ``phase``).
        weights : array (D, K) or (N, D, K), optional
            Forcing-term weights to replay instead of :attr:`weights_` (the model is not
            changed).

        Returns
        -------
        Trajectory or TrajectoryBatch
            Samples at ``k dt`` with ``y``, ``yd``, ``ydd``; a
            :class:`~dmpkit.data.trajectory.TrajectoryBatch` (arrays (N, T, D)) when any of
            ``weights``, ``amplitude``, ``baseline``, ``start`` and ``start_velocity`` has a
            leading batch axis of length ``N`` (one period for all: a batch of periods is
            refused).

        Notes
        -----
        With ``weights`` or a batch the replay is its affine form
        (:mod:`~dmpkit.primitives.rhythmic_batch`): the responses of the grid to each kernel,
        a unit baseline, start and start velocity, computed once, times every member's
        coefficients in one matrix product; the default start (the limit cycle's state) is
        linear in the weights and baseline too. Both paths serve the unlimited case: limits
        and coupling act in the stepped :class:`~dmpkit.primitives.rhythmic_runner.RhythmicRunner`.
        """
        if weights is not None or any(
            np.ndim(v) == 2 for v in (amplitude, baseline, start, start_velocity)
            if v is not None
        ):
            from dmpkit.primitives.rhythmic_batch import batch_rollout

            return batch_rollout(
                self, weights, amplitude, baseline, start, start_velocity, t_end=t_end, dt=dt,
                period=period, frequency=frequency, phase=phase, phase_offsets=phase_offsets,
            )
        tau, r, g, offsets = self._resolve(period, frequency, amplitude, baseline, phase_offsets)
        dt = positive_float(dt, "dt")
        _check_resolution(TWO_PI * tau, self.frequency_ratios_, dt, "the rollout")
        step_ratio(dt, tau)
        t_end = TWO_PI * tau if t_end is None else positive_float(t_end, "t_end")
        dt, snapped = snapped_step(t_end, dt)
        n_steps = grid_steps(t_end, dt, r.size, 12, "a rollout")
        phase = _wrapped(phase)
        y0, yd0 = initial_state(self, start, start_velocity, phase, tau, r, g, offsets, dt)
        alpha_z, beta_z = self._gains()
        grid = phase + np.arange(n_steps + 1) * (dt / tau)
        f, dfdphi = self.forcing(grid, r, offsets)
        df = dfdphi / tau
        phi_mat, gamma = step_matrices(alpha_z, beta_z, tau, dt)
        g_row = np.broadcast_to(g, (n_steps, g.size))
        drive = _drive(gamma, (f[:-1], df[:-1], f[1:], df[1:]), (g_row, None, g_row, None))
        yz = propagate(phi_mat, np.stack([y0, tau * yd0]), drive)
        zero = np.zeros_like(f)
        yd, ydd = outputs(yz[:, 0], yz[:, 1], zero, zero, f, g, alpha_z, beta_z, tau)
        times = np.arange(n_steps + 1) * dt
        if snapped:
            times[-1] = t_end
        return Trajectory(times, yz[:, 0], yd, ydd)

    # ------------------------------------------------------------------ online execution
    def start(
        self,
        *,
        period: float | None = None,
        frequency: float | None = None,
        amplitude: np.ndarray | float | None = None,
        baseline: np.ndarray | None = None,
        phase: float = 0.0,
        phase_offsets: np.ndarray | None = None,
        start: np.ndarray | None = None,
        start_velocity: np.ndarray | None = None,
        filter_changes: bool = True,
        alpha_filter: float | None = None,
        limits=None,
    ) -> RhythmicRunner:
        """Return a :class:`RhythmicRunner` at ``t = 0``: ``RhythmicRunner(self, ...)``.

        Arguments as for :meth:`rollout`, plus the following.

        Parameters
        ----------
        filter_changes : bool
            New amplitudes and baselines are approached through ``tau dr/dt = alpha (R - r)`` and
            ``tau dg/dt = alpha (G - g)`` (as the goal filter of Ijspeert et al. 2013), which keeps
            the acceleration continuous too; without it they jump. The discrete DMP's
            :meth:`~dmpkit.primitives.discrete.DiscreteDMP.start` has the same keyword for its
            goal.
        alpha_filter : float, optional
            ``alpha`` of that filter (default ``alpha_z / 2``, as the discrete goal filter's).
        limits : Limits, optional
            Position, velocity and acceleration limits the runner's steps honour
            (:class:`~dmpkit.primitives.limits.Limits`; the phase slows while saturated with
            its ``phase_stop``).
        """
        # The runner's set-up (limit cycle, exact step matrices) with BLAS on one thread.
        with single_thread_blas:
            return RhythmicRunner(
                self, period=period, frequency=frequency, amplitude=amplitude,
                baseline=baseline, phase=phase, phase_offsets=phase_offsets, start=start,
                start_velocity=start_velocity,
                filter_changes=filter_changes, alpha_filter=alpha_filter, limits=limits,
            )


# ---------------------------------------------------------------------- helpers


def _drive(gamma: np.ndarray, forcing: tuple, goal: tuple) -> np.ndarray:
    """Return ``Gamma q`` of the transformation system with the forcing in ``tau dz/dt``.

    The baseline is its goal; both are given as Hermite data ``(v0, v0', v1, v1')``.
    """
    return input_contribution(gamma, ((U_Z, forcing), (GOAL, goal)))


def _ridge(design: np.ndarray, target: np.ndarray, ridge: float) -> np.ndarray:
    """Solve the regularised least squares ``min |target - design w|^2 + lambda |w|^2``.

    For every DOF at once (the design is shared), ``lambda = ridge * trace(G) / K`` relative to
    the Gram matrix ``G``, as :func:`dmpkit.learning.lwr.fit_ridge` does for the Gaussian basis.
    """
    gram = design.T @ design
    lam = ridge * np.trace(gram) / gram.shape[0]
    return np.linalg.solve(gram + lam * np.eye(gram.shape[0]), design.T @ target).T


def _unit_scale(y: np.ndarray) -> np.ndarray:
    """``y`` centred and divided by its largest range.

    Period and periodicity do not depend on the scale, and their products of samples then neither
    overflow (y ~ 1e300) nor underflow.
    """
    centred = y - y.mean(axis=0)
    extent = float(np.max(np.ptp(centred, axis=0)))
    return centred / extent if extent > 0 else centred


def _check_resolution(period: float, ratios, step: float, what: str) -> None:
    """Refuse a sampling step that does not resolve the fastest DOF's cycle.

    One period divided by the largest frequency ratio must span :data:`MIN_STEPS_PER_DURATION`
    steps.
    """
    fastest = period / float(np.max(ratios))
    if not fastest >= MIN_STEPS_PER_DURATION * step:
        raise ValueError(
            f"period: {what} samples every {step:.4g} s, {fastest / step:.3g} samples per cycle "
            f"of the fastest DOF (period {period:.4g} s / frequency ratio {int(np.max(ratios))}); "
            f"at least {MIN_STEPS_PER_DURATION} are needed"
        )


CLOSURE_WARN = 0.01
"""Gap of a one-cycle demonstration's joint, as a fraction of its extent, that ``fit`` warns of."""

CLOSURE_REFUSE = 0.5
"""Gap, as a fraction of the joint's extent, beyond which a one-cycle record is no cycle."""


def _check_closure(times, y, period, step, names) -> None:
    """Warn of (or refuse) the joints of a one-cycle record that do not return to their start.

    The position at ``period`` (interpolated, or extrapolated from the last two samples when
    the closing sample is missing) is compared with the first sample, per joint, against the
    joint's extent: above :data:`CLOSURE_REFUSE` the record is refused, above
    :data:`CLOSURE_WARN` the fit warns; the periodic basis then closes the gap.
    """
    if times[-1] >= period:
        end = np.array([np.interp(period, times, col) for col in y.T])
    else:
        end = y[-1] + (period - times[-1]) * (y[-1] - y[-2]) / (times[-1] - times[-2])
    gap = end - y[0]
    extent = np.ptp(y, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(extent > 0, np.abs(gap) / np.where(extent > 0, extent, 1.0), 0.0)
    listed = ", ".join(
        f"{names[j]} by {gap[j]:.4g} ({100 * share[j]:.1f} % of its extent)"
        for j in np.argsort(-share) if share[j] > CLOSURE_WARN
    )
    if np.any(share > CLOSURE_REFUSE):
        raise ValueError(
            f"y: the demonstration of one period ({period:.4g} s) does not return to its start "
            f"({listed}); more than {100 * CLOSURE_REFUSE:.0f} % of a joint's extent is no cycle"
        )
    if listed:
        warnings.warn(
            f"y: the demonstration holds one period ({period:.4g} s) whose joints do not all "
            f"return to their start: {listed}; the learned cycle closes the gap",
            UserWarning,
            stacklevel=3,
        )


def _periodicity(times: np.ndarray, y: np.ndarray, period: float) -> float:
    """Return the periodicity score of ``y`` at ``period``, on a uniform resampling of the record.

    The score is lowered further when the per-period means drift (a trend is not an oscillation).
    """
    n = max(times.size, 8)
    grid = np.linspace(times[0], times[-1], n)
    ys = np.column_stack([np.interp(grid, times, col) for col in y.T])
    dt = grid[1] - grid[0]
    lag = min(max(1, round(period / dt)), n - 1)
    score = periodicity_score(ys, lag)
    n_periods = int(np.floor(times[-1] / period + 1e-9))
    if n_periods >= 2:
        # Per-period means in one pass; a period with no sample of the grid is left out.
        idx = np.minimum(np.floor(grid / period).astype(int), n_periods)
        keep = idx < n_periods
        counts = np.bincount(idx[keep], minlength=n_periods)
        sums = np.stack(
            [np.bincount(idx[keep], col[keep], minlength=n_periods) for col in ys.T], axis=1
        )
        means = sums[counts > 0] / counts[counts > 0, None]
        extent = np.maximum(np.ptp(ys, axis=0), np.finfo(float).tiny)
        drift = float(np.max(np.ptp(means, axis=0) / extent))
        if not (np.isfinite(score) and np.isfinite(drift)):
            return float("nan")
        score = min(score, 1.0 - 2.0 * drift)
    return score

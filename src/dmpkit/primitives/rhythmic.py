r"""Rhythmic (limit-cycle) DMPs: learn a periodic movement, replay it, modulate it online.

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
offline :meth:`RhythmicDMP.rollout` and online :class:`RhythmicRunner` steps agree to rounding.

For fixed weights the system is a stable linear filter driven by a periodic input, so its state
converges to one periodic orbit whatever the initial state (the limit cycle). The online
learner follows Gams et al. [3]_: an adaptive frequency oscillator for the frequency and
per-kernel recursive least squares for the waveform.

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

import copy
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dmpkit._estimator import ParamsMixin
from dmpkit._jit import USE_NUMBA, warm
from dmpkit._validation import (
    MIN_STEPS_PER_DURATION,
    as_float_array,
    bounded_float,
    choice,
    demo_duration,
    gain,
    grid_steps,
    n_basis_count,
    positive_float,
    positive_int,
    step_ratio,
    vector,
)
from dmpkit.data.differentiation import differentiate, is_uniform
from dmpkit.data.trajectory import Trajectory
from dmpkit.learning.adaptive_frequency import AdaptiveFourierOscillator
from dmpkit.learning.online import KernelRLS
from dmpkit.numerics.forcing import periodic_constants, periodic_step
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
    step_map,
    step_matrices,
)

LEARNERS = ("ridge", "lwr")
BASELINES = ("mean", "midrange")
AMPLITUDES = ("extent", "one")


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
    width : float
        Kernel width ``h`` (resolved from the learner when not given).
    centres, widths : arrays (K,)
        The kernels' centres ``2 pi i / K`` and widths.
    frequency_ratios : tuple of int or None
        The requested ratios ``m_j``, or None (all 1).
    """

    n_basis: int
    alpha_z: float
    beta_z: float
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


class RhythmicDMP(ParamsMixin):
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
    width : float, optional
        Kernel width ``h`` (default from :func:`dmpkit.numerics.periodic.default_width`:
        ``(n_basis / 2 pi)^2`` for the ridge learner, each kernel's standard deviation equal to
        the centre spacing; ``2.5 n_basis`` for the locally weighted learner).
    frequency_ratios : sequence of int, optional
        Integer multiplier ``m_j`` of each DOF's phase on the shared phase (default all 1). A DOF
        with ``m_j = 2`` runs two cycles per period, e.g. the vertical axis of a figure 8; with all
        ratios 1 the same figure 8 is learned into the weights instead (both are exact; ratios
        spend the kernels on one cycle of the faster DOF). Must match the demonstration's DOF.
    baseline : {"mean", "midrange"}
        How ``g`` is taken from the demonstration (over whole periods): the mean, or the midpoint
        of minimum and maximum (pydmps).
    amplitude : {"extent", "one"}
        ``r`` of the demonstration: half its extent, or 1. With "extent" the weights describe a
        unit-amplitude shape, so a new ``r`` is a new amplitude in the demo's units.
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
    """

    def __init__(
        self,
        n_basis: int = 25,
        *,
        alpha_z: float = 25.0,
        beta_z: float | None = None,
        width: float | None = None,
        frequency_ratios: Sequence[int] | None = None,
        baseline: str = "mean",
        amplitude: str = "extent",
        learner: str = "ridge",
        ridge: float = 1e-8,
        min_periodicity: float = 0.8,
        differentiation: str = "auto",
    ) -> None:
        self.n_basis = n_basis
        self.alpha_z = alpha_z
        self.beta_z = beta_z
        self.width = width
        self.frequency_ratios = frequency_ratios
        self.baseline = baseline
        self.amplitude = amplitude
        self.learner = learner
        self.ridge = ridge
        self.min_periodicity = min_periodicity
        self.differentiation = differentiation

    # ------------------------------------------------------------------ configuration
    def _gains(self) -> tuple[float, float]:
        alpha_z = gain(self.alpha_z, "alpha_z")
        beta_z = alpha_z / 4.0 if self.beta_z is None else gain(self.beta_z, "beta_z")
        return alpha_z, beta_z

    def _basis(self) -> tuple[np.ndarray, np.ndarray]:
        n = n_basis_count(self.n_basis)
        width = (
            default_width(n, local=self.learner == "lwr")
            if self.width is None
            else bounded_float(
                self.width, "width", 1e-3, 10.0 * n**2,
                "above 10 n_basis^2 every kernel vanishes between its neighbours' centres",
            )
        )
        return von_mises_centres(n, width)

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
            width=float(widths[0]),
            centres=_read_only(centres),
            widths=_read_only(widths),
            frequency_ratios=self._requested_ratios(),
        )

    @property
    def n_dof_(self) -> int:
        """Number of degrees of freedom of the fitted model."""
        self.check_fitted()
        return int(self.weights_.shape[0])

    def check_fitted(self) -> None:
        """Raise ``ValueError`` unless the model has been fitted (or loaded from a file)."""
        if not hasattr(self, "weights_"):
            raise ValueError("this RhythmicDMP is not fitted yet: call fit(t, y) before rollout")

    # ------------------------------------------------------------------ learning
    def fit(
        self,
        t: np.ndarray | Trajectory,
        y: np.ndarray | None = None,
        yd: np.ndarray | None = None,
        ydd: np.ndarray | None = None,
        *,
        period: float | None = None,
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
        choice(self.baseline, "baseline", BASELINES)
        choice(self.amplitude, "amplitude", AMPLITUDES)
        positive_float(self.ridge, "ridge", allow_zero=True)
        if isinstance(t, Trajectory):
            if y is not None or yd is not None or ydd is not None:
                raise ValueError("y, yd and ydd must not be given together with a Trajectory")
            demo = t
        else:
            if y is None:
                raise ValueError("y is required when t is an array of times")
            demo = Trajectory(t, y, yd, ydd)
        ratios = self._ratios(demo.n_dof)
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
        if demo.duration < period * (1.0 - 1e-9):
            raise ValueError(
                f"y: the demonstration ({demo.duration:.4g} s) is shorter than one period "
                f"({period:.4g} s)"
            )
        score = _periodicity(times, _unit_scale(demo.y), period)
        if not score >= self.min_periodicity:  # a NaN score is not periodic either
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
        n_periods = int(np.floor(demo.duration / period + 1e-9))
        keep = times < n_periods * period - 1e-9 * period
        ys, yds, ydds = demo.y[keep], demo.yd[keep], demo.ydd[keep]
        if self.baseline == "mean":
            g = ys.mean(axis=0)
        else:
            g = 0.5 * (ys.min(axis=0) + ys.max(axis=0))
        if self.amplitude == "extent":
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
        return self

    # ------------------------------------------------------------------ evaluation
    def _resolve(self, period, frequency, amplitude, baseline, phase_offsets):
        self.check_fitted()
        n = self.n_dof_
        if period is not None and frequency is not None:
            raise ValueError("give period or frequency, not both")
        if frequency is not None:
            period = 1.0 / positive_float(frequency, "frequency")
        period = self.period_ if period is None else positive_float(period, "period")
        r = self.amplitude_.copy() if amplitude is None else _amplitude(amplitude, n)
        g = self.baseline_.copy() if baseline is None else vector(baseline, "baseline", n)
        offsets = (
            np.zeros(n) if phase_offsets is None else vector(phase_offsets, "phase_offsets", n)
        )
        return period / TWO_PI, r, g, offsets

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
    ) -> Trajectory:
        """Replay the oscillation open loop with constant parameters.

        Parameters
        ----------
        t_end : float, optional
            Duration (default one period).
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

        Returns
        -------
        Trajectory
            Samples at ``k dt`` with ``y``, ``yd``, ``ydd``.
        """
        tau, r, g, offsets = self._resolve(period, frequency, amplitude, baseline, phase_offsets)
        dt = positive_float(dt, "dt")
        _check_resolution(TWO_PI * tau, self.frequency_ratios_, dt, "the rollout")
        step_ratio(dt, tau)
        t_end = TWO_PI * tau if t_end is None else positive_float(t_end, "t_end")
        n_steps = grid_steps(t_end, dt, r.size, 12, "a rollout")
        phase = _wrapped(phase)
        y0, yd0 = self._initial(start, start_velocity, phase, tau, r, g, offsets, dt)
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
        return Trajectory(np.arange(n_steps + 1) * dt, yz[:, 0], yd, ydd)

    def _initial(self, start, start_velocity, phase, tau, r, g, offsets, dt=None):
        """Return the initial state; by default the limit cycle's.

        It is computed on the caller's step when a whole number of steps spans the period (then
        the discrete orbit is exactly periodic).
        """
        n = r.size
        samples = 512
        if dt is not None:
            per = TWO_PI * tau / dt
            if 4 <= round(per) <= 2**17 and abs(per - round(per)) < 1e-9 * per:
                samples = round(per)
        if start is None or start_velocity is None:
            y_lc, yd_lc = self.limit_cycle_state(
                phase,
                period=TWO_PI * tau,
                amplitude=r,
                baseline=g,
                phase_offsets=offsets,
                samples=samples,
            )
        y0 = y_lc if start is None else vector(start, "start", n)
        yd0 = yd_lc if start_velocity is None else vector(start_velocity, "start_velocity", n)
        return y0, yd0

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
        modulation_filter: bool = True,
        alpha_modulation: float | None = None,
    ) -> RhythmicRunner:
        """Return a :class:`RhythmicRunner` at ``t = 0``.

        Arguments as for :meth:`rollout`, plus the following.

        Parameters
        ----------
        modulation_filter : bool
            New amplitudes and baselines are approached through ``tau dr/dt = alpha (R - r)`` and
            ``tau dg/dt = alpha (G - g)`` (as the goal filter of Ijspeert et al. 2013), which keeps
            the acceleration continuous too; without it they jump.
        alpha_modulation : float, optional
            ``alpha`` of that filter (default ``alpha_z / 2``).
        """
        tau, r, g, offsets = self._resolve(period, frequency, amplitude, baseline, phase_offsets)
        phase = _wrapped(phase)
        y0, yd0 = self._initial(start, start_velocity, phase, tau, r, g, offsets)
        alpha_z, _ = self._gains()
        alpha = (
            alpha_z / 2.0
            if alpha_modulation is None
            else positive_float(alpha_modulation, "alpha_modulation")
        )
        return RhythmicRunner(
            self, tau, r, g, offsets, phase, y0, yd0, alpha if modulation_filter else None
        )


class RhythmicRunner:
    """An oscillation of a :class:`RhythmicDMP` in progress, advanced by :meth:`step`.

    Frequency (:attr:`period`, :attr:`frequency`), amplitude (:attr:`amplitude`) and baseline
    (:attr:`baseline`) may be changed between steps. The state ``(y, z)`` is continuous, and a
    frequency change rescales ``z = tau dy/dt`` so that the velocity is continuous too. Amplitude
    and baseline move to their new values through a first-order filter (unless it was switched
    off), so the acceleration stays continuous as well. The new orbit is then reached with the
    transformation system's time constant, ``2 tau / alpha_z``.
    """

    def __init__(
        self,
        dmp: RhythmicDMP,
        tau: float,
        amplitude: np.ndarray,
        baseline: np.ndarray,
        phase_offsets: np.ndarray,
        phase: float,
        y: np.ndarray,
        yd: np.ndarray,
        alpha_modulation: float | None = None,
    ) -> None:
        # A snapshot: refitting or editing the model does not reach a movement in progress.
        dmp = copy.deepcopy(dmp)
        self.dmp = dmp
        config = dmp.config
        self.alpha_z, self.beta_z = config.alpha_z, config.beta_z
        self.alpha_modulation = alpha_modulation
        self._tau = tau
        self._r = amplitude.copy()
        self._r_target = amplitude.copy()
        self._r_moving = False
        self._g = baseline.copy()
        self._g_target = baseline.copy()
        self._g_moving = False
        self.phase_offsets = phase_offsets.copy()
        self._groups = dof_groups(dmp.frequency_ratios_, self.phase_offsets)
        self._kernels = (dmp.centres_, dmp.widths_, dmp.weights_, dmp.frequency_ratios_)
        self._last_shape: tuple[float, np.ndarray, np.ndarray] | None = None
        self.cycles = int(np.floor(phase / TWO_PI))
        self._phase = phase - TWO_PI * self.cycles
        self.t = 0.0
        # Rows y, z, yd, ydd (and y, yd, ydd again: what step hands out). A rows array is never
        # written once built: a step or a change of state makes a new one.
        self._rows = np.zeros((7, y.size))
        self._rows[0] = y
        self._rows[1] = tau * yd
        self._coupling = np.zeros(self.n_dof)
        # The free-running step kernel's constant arrays and its buffer of the shape at the
        # current phase (rows Phi and m dPhi/dphi), which it advances in place.
        self._basis = np.array(
            [dmp.centres_, dmp.widths_, np.cos(dmp.centres_), np.sin(dmp.centres_)]
        )
        self._weights = np.array(dmp.weights_, dtype=float, order="C")
        self._dof_phase = np.array(
            [np.asarray(dmp.frequency_ratios_, dtype=float), self.phase_offsets], order="C"
        )
        self._shapes = np.empty((2, self.n_dof))
        self._shapes_valid = False
        self._zero = np.zeros(self.n_dof)
        self._fast_key = None
        self._refresh()
        # Compile the step kernel now (or load it from the cache), never inside a control tick.
        warm(periodic_step, self._warm_arguments)

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom."""
        return int(self._rows.shape[1])

    def _replace_row(self, index: int, value) -> None:
        rows = self._rows.copy()
        rows[index] = value
        self._rows = rows

    @property
    def y(self) -> np.ndarray:
        """Desired position."""
        return self._rows[0]

    @y.setter
    def y(self, value) -> None:
        self._replace_row(0, value)

    @property
    def z(self) -> np.ndarray:
        """Scaled velocity ``z = tau dy/dt``."""
        return self._rows[1]

    @z.setter
    def z(self, value) -> None:
        self._replace_row(1, value)

    @property
    def yd(self) -> np.ndarray:
        """Desired velocity."""
        return self._rows[2]

    @yd.setter
    def yd(self, value) -> None:
        self._replace_row(2, value)

    @property
    def ydd(self) -> np.ndarray:
        """Desired acceleration."""
        return self._rows[3]

    @ydd.setter
    def ydd(self, value) -> None:
        self._replace_row(3, value)

    @property
    def phase(self) -> float:
        """The shared phase, wrapped to ``[0, 2 pi)``."""
        return self._phase

    @property
    def total_phase(self) -> float:
        """The unwrapped shared phase, ``phase + 2 pi cycles``."""
        return self._phase + TWO_PI * self.cycles

    @property
    def tau(self) -> float:
        """Time constant ``tau = period / (2 pi)``."""
        return self._tau

    @property
    def period(self) -> float:
        """Period in s; setting it keeps position and velocity continuous."""
        return TWO_PI * self._tau

    @period.setter
    def period(self, value: float) -> None:
        tau = positive_float(value, "period") / TWO_PI
        self.z = self.z * (tau / self._tau)
        self._tau = tau
        self._refresh()

    @property
    def frequency(self) -> float:
        """Frequency in Hz; setting it keeps position and velocity continuous."""
        return 1.0 / self.period

    @frequency.setter
    def frequency(self, value: float) -> None:
        self.period = 1.0 / positive_float(value, "frequency")

    @property
    def amplitude(self) -> np.ndarray:
        """Amplitude ``r`` of each DOF (> 0); setting it sets the filter's target."""
        return self._r.copy()

    @amplitude.setter
    def amplitude(self, value) -> None:
        self._r_target = _amplitude(value, self.n_dof)
        self._r_moving = self.alpha_modulation is not None
        if self.alpha_modulation is None:
            self._r = self._r_target.copy()
            self._refresh()

    @property
    def baseline(self) -> np.ndarray:
        """Baseline ``g`` of each DOF; setting it sets the filter's target."""
        return self._g.copy()

    @baseline.setter
    def baseline(self, value) -> None:
        self._g_target = vector(value, "baseline", self.n_dof)
        self._g_moving = self.alpha_modulation is not None
        if self.alpha_modulation is None:
            self._g = self._g_target.copy()
            self._refresh()

    @property
    def amplitude_target(self) -> np.ndarray:
        """Amplitude the filtered modulation is heading for, (D,)."""
        return self._r_target.copy()

    @property
    def baseline_target(self) -> np.ndarray:
        """Baseline the filtered modulation is heading for, (D,)."""
        return self._g_target.copy()

    def set_state(self, y: np.ndarray, yd: np.ndarray | None = None) -> None:
        """Overwrite the position (and velocity), e.g. with a measured state or a push.

        Both are checked before either is set: a rejected call leaves the runner as it was.
        """
        y = vector(y, "y", self.n_dof)
        yd = None if yd is None else vector(yd, "yd", self.n_dof)
        self.y = y
        if yd is not None:
            self.z = self._tau * yd
        self._refresh()

    def _refresh(self) -> None:
        """Recompute the outputs after a change of state or parameters."""
        self._f = self._forcing(self._phase, 1.0 / self._tau, self._r, 0.0)[0]
        self.yd, self.ydd = self._outputs(self._coupling)
        self._fixed = np.array([self._r, self._g])
        self._fast_key = None  # the step kernel's constants hold amplitude and baseline

    def _constants(self, dt: float) -> np.ndarray:
        """Return the free-running step kernel's packed constants (:func:`periodic_constants`).

        Its step map has the layout ``y, z, f: p0, m0, p1, m1, goal: const``.
        """
        step = step_map(self.alpha_z, self.beta_z, self._tau, dt, (*_LAYOUT, (GOAL, "const")))
        return periodic_constants(self._basis, self._weights, self._dof_phase, self._fixed, step)

    def _warm_arguments(self) -> tuple:
        """Arguments of the step kernel of the types a step passes, on a copy of the buffer."""
        return (
            self._phase, 1.0 / self._tau, self._constants(self._tau), self._rows,
            self._shapes.copy(),
        )

    def _free_step(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Take a step without coupling or moving modulation, as one compiled kernel call."""
        key = (dt, self._tau)
        if key != self._fast_key:
            step_ratio(dt, self._tau)
            self._fast = self._constants(dt)
            self._fast_key = key
        shapes = self._shapes
        if not self._shapes_valid:
            # The shape at the current phase, as the last step outside the kernel left it.
            _, shapes[0], shapes[1] = self._last_shape
            self._shapes_valid = True
        rate = 1.0 / self._tau
        new_phase = self._phase + dt * rate
        out = periodic_step(new_phase, rate, self._fast, self._rows, shapes)
        self._rows = out
        if new_phase >= TWO_PI:
            wraps = int(np.floor(new_phase / TWO_PI))
            new_phase -= TWO_PI * wraps
            self.cycles += wraps
        self._phase = new_phase
        self._coupling = self._zero
        self.t += dt
        return out[4], out[5], out[6]

    def _forcing(self, phase: float, rate: float, r: np.ndarray, dr) -> tuple[np.ndarray, ...]:
        """``f = r Phi`` and ``df/dt = dr/dt Phi + r m dPhi/dphi dphi/dt``."""
        last = self._last_shape
        if last is not None and last[0] == phase:
            shape, dshape = last[1], last[2]
        else:
            shape, dshape = grouped_periodic_shape(np.asarray(phase), self._groups, *self._kernels)
            self._last_shape = (phase, shape, dshape)
        rate_term = r * dshape * rate
        return r * shape, rate_term if dr is None else dr * shape + rate_term

    def _filtered(self, value, target, moving, dt):
        """Exact first-order filter over ``dt``: values and rates at both ends."""
        if not moving:
            return value, None, value, None
        rate = self.alpha_modulation / self._tau
        decay = np.exp(-rate * dt)
        d0 = rate * (target - value)
        return value, d0, target + (value - target) * decay, d0 * decay

    def _outputs(self, coupling: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        zero = np.zeros(self.n_dof)
        return outputs(
            self.y,
            self.z,
            zero,
            zero,
            self._f + coupling,
            self._g,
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
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance by ``dt`` and return the new desired ``(y, yd, ydd)``.

        Parameters
        ----------
        dt : float
            Step length (> 0); may change from step to step.
        coupling : array (D,), optional
            Term added to ``tau dz/dt``, held over the step.
        phase_coupling : float
            ``C_c`` of ``tau dphi/dt = 1 + C_c``, held over the step (e.g. for synchronisation).
        """
        if not (type(dt) is float and 0.0 < dt < np.inf):
            dt = positive_float(dt, "dt")
        if (
            USE_NUMBA
            and coupling is None
            and phase_coupling == 0.0
            and not self._r_moving
            and not self._g_moving
        ):
            return self._free_step(dt)
        step_ratio(dt, self._tau)
        n = self.n_dof
        c_t = np.zeros(n) if coupling is None else vector(coupling, "coupling", n)
        c_phase = (
            0.0
            if phase_coupling == 0.0
            else float(as_float_array(phase_coupling, "phase_coupling", ndim=0))
        )
        rate = (1.0 + c_phase) / self._tau
        r0, dr0, r1, dr1 = self._filtered(self._r, self._r_target, self._r_moving, dt)
        g_quad = self._filtered(self._g, self._g_target, self._g_moving, dt)
        f0, df0 = self._forcing(self._phase, rate, r0, dr0)
        new_phase = self._phase + dt * rate
        f1, df1 = self._forcing(new_phase, rate, r1, dr1)
        if coupling is not None:
            f0, f1 = f0 + c_t, f1 + c_t
        # One matrix gives the exact step and the outputs at its end (step_map).
        layout = _LAYOUT
        rows = [self.y, self.z, f0, df0, f1, df1]
        if g_quad[1] is None:
            layout += ((GOAL, "const"),)
            rows.append(g_quad[0])
        else:
            layout += _MOVING_GOAL
            rows += list(g_quad)
        result = step_map(self.alpha_z, self.beta_z, self._tau, dt, layout) @ np.array(rows)
        self._r, self._g = r1, g_quad[2]
        self._fixed = np.array([self._r, self._g])
        self._fast_key = None  # the step kernel's constants hold amplitude and baseline
        self._r_moving = self._r_moving and not np.array_equal(r1, self._r_target)
        self._g_moving = self._g_moving and not np.array_equal(self._g, self._g_target)
        wraps = int(np.floor(new_phase / TWO_PI))
        self._phase = new_phase - TWO_PI * wraps
        if wraps and self._last_shape is not None:
            # The kernels are 2 pi periodic: the shape at the wrapped phase is the same.
            self._last_shape = (self._phase, *self._last_shape[1:])
        self.cycles += wraps
        self.t += dt
        self._f = f1 - c_t if coupling is not None else f1
        self._coupling = c_t
        self._shapes_valid = False
        rows = np.empty((7, n))
        rows[:4] = result
        rows[4:] = result[[0, 2, 3]]
        self._rows = rows
        return rows[4], rows[5], rows[6]


class OnlineRhythmicLearner:
    """Learn a rhythmic DMP from a stream.

    Frequency by an adaptive frequency oscillator, waveform by per-kernel RLS with forgetting (the
    two layers of Gams et al. 2009).

    Parameters
    ----------
    n_dof : int
    n_basis : int
        Kernels per DOF (default 25).
    frequency : float
        Initial frequency guess (Hz), or the known frequency when ``adapt_frequency`` is False.
    adapt_frequency : bool
        Learn the frequency with :class:`~dmpkit.learning.adaptive_frequency.
        AdaptiveFourierOscillator` (default) or keep it fixed.
    alpha_z, beta_z, width : float
        As :class:`RhythmicDMP`.
    forgetting : float
        RLS forgetting factor ``lambda`` (0.995).
    amplitude : float
        ``r`` during learning (1: the weights are in the signal's units).
    coupling, learning_rate, n_harmonics :
        Gains ``K``, ``eta`` and ``M`` of the oscillator.

    Notes
    -----
    Each sample's target is ``f = tau^2 ydd - alpha_z (beta_z (g - y) - tau yd)`` with
    ``tau = 1 / Omega``, the oscillator's phase and its learned mean ``alpha_0`` as baseline ``g``.
    When velocities and accelerations are not supplied they are taken by backward differences.
    """

    def __init__(
        self,
        n_dof: int = 1,
        n_basis: int = 25,
        *,
        frequency: float = 1.0,
        adapt_frequency: bool = True,
        alpha_z: float = 25.0,
        beta_z: float | None = None,
        width: float | None = None,
        forgetting: float = 0.995,
        amplitude: float = 1.0,
        coupling: float = 20.0,
        learning_rate: float = 2.0,
        n_harmonics: int = 10,
    ) -> None:
        # Incremental locally weighted learning: the narrow kernels of local learners.
        self.template = RhythmicDMP(
            n_basis, alpha_z=alpha_z, beta_z=beta_z, width=width, learner="lwr"
        )
        config = self.template.config
        self.alpha_z, self.beta_z = config.alpha_z, config.beta_z
        self.centres, self.widths = np.array(config.centres), np.array(config.widths)
        self.oscillator = AdaptiveFourierOscillator(
            n_dof,
            frequency,
            n_harmonics=n_harmonics,
            coupling=coupling if adapt_frequency else 0.0,
            learning_rate=learning_rate,
        )
        self._fixed_omega = None if adapt_frequency else self.oscillator.omega
        self.rls = KernelRLS(n_dof, self.centres.size, forgetting)
        self.r = np.full(n_dof, positive_float(amplitude, "amplitude"))
        self._history: list[np.ndarray] = []

    @property
    def frequency(self) -> float:
        """Learned frequency (Hz)."""
        return self.oscillator.frequency

    @property
    def phase(self) -> float:
        """The oscillator's current phase (rad)."""
        return self.oscillator.phase

    def update(
        self,
        dt: float,
        y: np.ndarray,
        yd: np.ndarray | None = None,
        ydd: np.ndarray | None = None,
    ) -> None:
        """Absorb one sample of the demonstrated signal and advance by ``dt``."""
        dt = positive_float(dt, "dt")
        n = self.oscillator.n_dof
        y = vector(y, "y", n)
        self._history = [*self._history[-2:], y]
        h = self._history
        if yd is None:
            yd = (h[-1] - h[-2]) / dt if len(h) >= 2 else np.zeros(n)
        if ydd is None:
            ydd = (h[-1] - 2 * h[-2] + h[-3]) / dt**2 if len(h) >= 3 else np.zeros(n)
        yd, ydd = vector(yd, "yd", n), vector(ydd, "ydd", n)
        osc = self.oscillator
        tau = 1.0 / osc.omega
        g = osc.baseline
        target = tau**2 * ydd - self.alpha_z * (self.beta_z * (g - y) - tau * yd)
        psi = von_mises_activations(osc.phase, self.centres, self.widths)
        self.rls.update(psi, target, self.r)
        osc.update(dt, y)
        if self._fixed_omega is not None:
            osc.omega = self._fixed_omega

    def to_dmp(self) -> RhythmicDMP:
        """Return a fitted :class:`RhythmicDMP` with the current frequency, baseline and weights.

        Its phase 0 is the oscillator's phase 0.
        """
        dmp = RhythmicDMP(
            self.template.n_basis,
            alpha_z=self.alpha_z,
            beta_z=self.beta_z,
            width=float(self.widths[0]),
            learner="lwr",
        )
        dmp.centres_, dmp.widths_ = self.centres.copy(), self.widths.copy()
        dmp.weights_ = self.rls.weights.copy()
        dmp.period_ = self.oscillator.period
        dmp.baseline_ = self.oscillator.baseline
        dmp.amplitude_ = self.r.copy()
        dmp.frequency_ratios_ = np.ones(self.r.size, dtype=int)
        dmp.periodicity_ = float("nan")
        return dmp


# ---------------------------------------------------------------------- helpers

_LAYOUT = ("y", "z", (U_Z, "p0"), (U_Z, "m0"), (U_Z, "p1"), (U_Z, "m1"))
_MOVING_GOAL = ((GOAL, "p0"), (GOAL, "m0"), (GOAL, "p1"), (GOAL, "m1"))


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


def _wrapped(phase) -> float:
    """Return a phase (rad) wrapped to ``[0, 2 pi)``.

    The kernels are periodic, and an unwrapped phase of 1e17 has no fraction of a radian left in
    double precision.
    """
    return float(as_float_array(phase, "phase", ndim=0)) % TWO_PI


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


def _amplitude(value, n: int) -> np.ndarray:
    arr = np.array(as_float_array(value, "amplitude", ndim=(0, 1)), dtype=float, ndmin=1)
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.shape != (n,):
        raise ValueError(f"amplitude must have {n} entries (one per DOF), got shape {arr.shape}")
    if np.any(arr <= 0):
        raise ValueError(f"amplitude must be > 0, got {arr.tolist()}")
    return arr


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

r"""Learning a rhythmic DMP while the movement is demonstrated: :class:`OnlineRhythmicLearner`.

Following Gams et al. (2009) [1]_: an adaptive frequency oscillator
(:class:`~dmpkit.learning.adaptive_frequency.AdaptiveFourierOscillator`) tracks the frequency and
phase of the incoming signal, and per-kernel recursive least squares
(:class:`~dmpkit.learning.online.KernelRLS`) learns the waveform on that phase;
:meth:`OnlineRhythmicLearner.to_dmp` returns a fitted
:class:`~dmpkit.primitives.rhythmic_dmp.RhythmicDMP`.

References
----------
.. [1] Gams, A., Ijspeert, A. J., Schaal, S., Lenarcic, J. (2009). On-line learning and
   modulation of periodic movements with nonlinear dynamical systems. Autonomous Robots, 27(1),
   3-23.
"""

from __future__ import annotations

import warnings

import numpy as np

from dmpkit._estimator import default_dof_names
from dmpkit._validation import (
    as_float_array,
    positive_float,
    vector,
)
from dmpkit.learning.adaptive_frequency import AdaptiveFourierOscillator
from dmpkit.learning.online import KernelRLS
from dmpkit.numerics.periodic import (
    von_mises_activations,
)
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP, width_scale_of

LOCKED_POWER = 0.5
"""Least share of a DOF's power the oscillator's series must explain for
:meth:`OnlineRhythmicLearner.to_dmp` not to warn that it has not locked on the signal."""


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
    alpha_z, beta_z, width_scale : float
        As :class:`RhythmicDMP` (``width_scale`` by default that of its locally weighted learner,
        ``h = 2.5 n_basis``).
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
        width_scale: float | None = None,
        forgetting: float = 0.995,
        amplitude: float = 1.0,
        coupling: float = 20.0,
        learning_rate: float = 2.0,
        n_harmonics: int = 10,
    ) -> None:
        # Incremental locally weighted learning: the narrow kernels of local learners.
        self.template = RhythmicDMP(
            n_basis, alpha_z=alpha_z, beta_z=beta_z, width_scale=width_scale, learner="lwr"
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
        self._t_last: float | None = None
        self._n_samples = 0

    @property
    def n_samples_(self) -> int:
        """Samples absorbed so far."""
        return self.__dict__.get("_n_samples", len(self._history))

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
        t: float,
        y: np.ndarray,
        yd: np.ndarray | None = None,
        ydd: np.ndarray | None = None,
    ) -> OnlineRhythmicLearner:
        """Absorb the sample ``(t, y, yd, ydd)`` of the demonstrated signal.

        As :meth:`StreamingDMP.update <dmpkit.primitives.streaming.StreamingDMP.update>`, the
        sample comes with its time: the oscillator is first advanced from the previous sample's
        time to ``t`` (driven by the previous sample), then the sample is learned at the
        oscillator's phase.

        Parameters
        ----------
        t : float
            Sample time (s), increasing from sample to sample.
        y : array (D,)
            Position.
        yd, ydd : arrays (D,), optional
            Velocity and acceleration; by backward differences of the samples when missing.

        Returns
        -------
        self
        """
        t = float(as_float_array(t, "t", ndim=0))
        if self._t_last is None:
            self._absorb(None, y, yd, ydd)
            self._t_last = t
            return self
        if not t > self._t_last:
            raise ValueError(
                f"t must increase from sample to sample, got {t} after {self._t_last} "
                "(update takes the sample's time, not the step since the last sample)"
            )
        self._advance(t - self._t_last, self._history[-1])
        self._absorb(t - self._t_last, y, yd, ydd)
        self._t_last = t
        return self

    def explained_power(self) -> np.ndarray:
        """Return the share of each DOF's power that the oscillator's Fourier series explains.

        ``sum_c (alpha_c^2 + beta_c^2) / A^2`` over the harmonics ``c >= 1``, with ``A`` the
        running amplitude; 1 for a DOF that has not moved.
        """
        osc = self.oscillator
        power = np.sum(osc.alpha[:, 1:] ** 2 + osc.beta[:, 1:] ** 2, axis=1)
        total = osc.amplitude**2
        moving = total > 0
        return np.where(moving, power / np.where(moving, total, 1.0), 1.0)

    def _check_step(self, dt: float) -> None:
        """Raise ValueError if the oscillator cannot take a step ``dt`` (s)."""
        osc = self.oscillator
        stiff = max(osc.omega / (0.2 * np.pi), osc.coupling, osc.learning_rate * (
            2 * osc.n_harmonics + 1
        ))  # fmt: skip
        if dt * stiff >= 1.0:
            raise ValueError(f"at most {1.0 / stiff:.3g} s at {osc.frequency:.4g} Hz")

    def _advance(self, dt: float, y: np.ndarray) -> None:
        """Advance the oscillator by ``dt``, driven by the sample ``y``."""
        osc = self.oscillator
        osc.update(dt, y)
        if self._fixed_omega is not None:
            osc.omega = self._fixed_omega

    def _absorb(self, dt: float | None, y, yd, ydd) -> None:
        """Learn one sample at the oscillator's phase; ``dt`` is its step from the previous one."""
        n = self.oscillator.n_dof
        y = vector(y, "y", n)
        self._history = [*self._history[-2:], y]
        self._n_samples = self.n_samples_ + 1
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

    def to_dmp(self) -> RhythmicDMP:
        r"""Return a fitted :class:`RhythmicDMP` with the current frequency, baseline and weights.

        Its phase 0 is the oscillator's phase 0. Refused below 3 samples, as
        :meth:`RhythmicDMP.fit <dmpkit.primitives.rhythmic_dmp.RhythmicDMP.fit>` refuses them.

        Warns (:class:`RuntimeWarning`) when the oscillator has not locked on the signal: its
        Fourier series explains less than :data:`LOCKED_POWER` of the power of some DOF, or
        its fundamental is less than half the largest harmonic of a DOF (the mark of a lock on a
        subharmonic, or of none):

        .. math::

            \frac{\\sum_{c=1}^{M} (\alpha_c^2 + \beta_c^2)}{A^2} < 0.5
            \\quad \text{or} \\quad
            \\sqrt{\alpha_1^2 + \beta_1^2} < \tfrac12 \\max_c \\sqrt{\alpha_c^2 + \beta_c^2} .

        An adaptive frequency oscillator converges only from an initial frequency near the
        signal's (Righetti, Buchli & Ijspeert 2006, doi:10.1016/j.physd.2006.02.009). Measured
        with the defaults (``K = 20``, ``eta = 2``, 1 ms samples of a unit sine): started at
        1 Hz it locks on 0.5, 2 and 3 Hz within 10 s (its series then explains over 99 % of the
        power), and settles at 1.9 Hz on a 4 Hz sine and 1.4 Hz on an 8 Hz one (35 % and 32 %
        explained), where it warns.
        """
        if self.n_samples_ < 3:
            raise ValueError(
                f"to_dmp needs at least 3 samples, got {self.n_samples_}: call update(t, y) first"
            )
        explained = self.explained_power()
        osc = self.oscillator
        harmonics = np.hypot(osc.alpha[:, 1:], osc.beta[:, 1:])
        if np.any(explained < LOCKED_POWER) or np.any(harmonics[:, 0] < 0.5 * harmonics.max(1)):
            warnings.warn(
                f"the oscillator has not locked on the signal: at {self.frequency:.4g} Hz its "
                f"Fourier series explains {100 * float(np.min(explained)):.0f} % of the "
                "signal's power, its fundamental "
                f"{float(np.min(harmonics[:, 0] / np.maximum(harmonics.max(1), 1e-300))):.2f} "
                "of its largest harmonic; it converges only from an initial frequency near the "
                "signal's (from 1 Hz: 0.5 to 3 Hz): start closer (frequency=) or stream longer",
                RuntimeWarning,
                stacklevel=2,
            )
        n_basis = self.centres.size
        dmp = RhythmicDMP(
            n_basis,
            alpha_z=self.alpha_z,
            beta_z=self.beta_z,
            width_scale=width_scale_of(n_basis, float(self.widths[0])),
            learner="lwr",
        )
        dmp.centres_, dmp.widths_ = self.centres.copy(), self.widths.copy()
        dmp.weights_ = self.rls.weights.copy()
        dmp.period_ = self.oscillator.period
        dmp.baseline_ = self.oscillator.baseline
        dmp.amplitude_ = self.r.copy()
        dmp.frequency_ratios_ = np.ones(self.r.size, dtype=int)
        dmp.periodicity_ = float("nan")
        dmp.dof_names_ = default_dof_names(self.r.size)
        return dmp

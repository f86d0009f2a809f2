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

import numpy as np

from dmpkit._validation import (
    positive_float,
    vector,
)
from dmpkit.learning.adaptive_frequency import AdaptiveFourierOscillator
from dmpkit.learning.online import KernelRLS
from dmpkit.numerics.periodic import (
    von_mises_activations,
)
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP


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

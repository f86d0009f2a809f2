r"""Adaptive frequency oscillators: learning the frequency of a periodic signal online.

The adaptive frequency oscillator of Righetti, Buchli and Ijspeert [1]_ lets a phase oscillator's
frequency follow a periodic input. The adaptive Fourier series of Petric et al. [2]_ is one such
oscillator together with a truncated Fourier series on its phase that learns the input's
waveform; the feedback error drives both:

.. math::

    e &= y(t) - \hat y, \qquad
    \hat y = \sum_{c=0}^{M} \left(\alpha_c \cos(c\phi) + \beta_c \sin(c\phi)\right), \\
    \dot\phi &= \Omega - K e \sin\phi, \qquad \dot\Omega = -K e \sin\phi, \\
    \dot\alpha_c &= \eta\, e \cos(c\phi), \qquad \dot\beta_c = \eta\, e \sin(c\phi) .

Because the series contains every harmonic, the oscillator locks to the fundamental, not to a
harmonic, which avoids choosing the fundamental from a pool of oscillators (Gams et al. [3]_).
Several DOF of one signal share the oscillator: their errors' couplings are summed. ``alpha_0``
estimates each DOF's baseline.

The equations as written are not invariant to the signal's scale: the coupling ``K e`` grows
with the amplitude, so a signal of amplitude 1000 drives the frequency a thousand times harder
than one of amplitude 1 (it then locks to nonsense, or the frequency turns negative). Here the
coupling is normalised by the signal's running amplitude ``A`` (``sqrt 2`` times the RMS of
``y - alpha_0`` over about two periods), ``dOmega/dt = -K (e / A) sin(phi)``, which is the
published law for a signal of unit amplitude and the same law at any scale; the series
coefficients keep the signal's units. ``alpha_0`` starts at the first sample, so a constant
input leaves the error zero and the frequency where it started, instead of drifting with the
transient of a zero-initialised mean.

References
----------
.. [1] Righetti, L., Buchli, J., Ijspeert, A. J. (2006). Dynamic Hebbian learning in adaptive
   frequency oscillators. Physica D, 216(2), 269-281.
.. [2] Petric, T., Gams, A., Ijspeert, A. J., Zlajpah, L. (2011). On-line frequency adaptation
   and movement imitation for rhythmic robotic tasks. The International Journal of Robotics
   Research, 30(14), 1775-1788.
.. [3] Gams, A., Ijspeert, A. J., Schaal, S., Lenarcic, J. (2009). On-line learning and
   modulation of periodic movements with nonlinear dynamical systems. Autonomous Robots, 27(1),
   3-23.
"""

from __future__ import annotations

import numpy as np

from dmpkit._validation import as_float_array, positive_float, positive_int

TWO_PI = 2.0 * np.pi
MAX_INPUT = 1e150
"""Largest input magnitude: the running power squares the input, which overflows near 1e154."""


def afo_rates(
    phase: float,
    omega: float,
    alpha: np.ndarray,
    beta: np.ndarray,
    y: np.ndarray,
    coupling: float,
    learning_rate: float,
    scale: float = 1.0,
) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray]:
    r"""Time derivatives of the adaptive Fourier series (Petric et al. 2011).

    .. math::

        \dot\phi = \Omega - K \frac{\sum_j e_j}{A} \sin\phi, \quad
        \dot\Omega = -K \frac{\sum_j e_j}{A} \sin\phi, \quad
        \dot\alpha_c = \eta e \cos c\phi, \quad \dot\beta_c = \eta e \sin c\phi

    Parameters
    ----------
    phase, omega : float
        Oscillator phase ``phi`` and frequency ``Omega`` (rad/s).
    alpha, beta : arrays (D, M + 1)
        Fourier coefficients of each DOF (``beta[:, 0]`` is unused and stays 0).
    y : array (D,)
        Input sample.
    coupling, learning_rate : float
        ``K`` and ``eta``.
    scale : float
        The signal's amplitude ``A`` that normalises the coupling (1: the published equations).

    Returns
    -------
    dphase, domega, dalpha, dbeta, error

    References
    ----------
    Petric, T., Gams, A., Ijspeert, A. J., Zlajpah, L. (2011). On-line frequency adaptation and
    movement imitation for rhythmic robotic tasks. The International Journal of Robotics
    Research, 30(14), 1775-1788.
    """
    c = np.arange(alpha.shape[1])
    cos_c, sin_c = np.cos(c * phase), np.sin(c * phase)
    error = y - alpha @ cos_c - beta @ sin_c
    drive = coupling * (float(np.sum(error)) / scale) * np.sin(phase)
    dalpha = learning_rate * error[:, None] * cos_c
    dbeta = learning_rate * error[:, None] * sin_c
    return omega - drive, -drive, dalpha, dbeta, error


class AdaptiveFourierOscillator:
    """An adaptive frequency oscillator with a learned Fourier series (Petric et al. 2011).

    Parameters
    ----------
    n_dof : int
        Number of input signals sharing the oscillator.
    frequency : float
        Initial frequency guess in Hz (> 0).
    n_harmonics : int
        ``M``, harmonics of the series (default 10).
    coupling : float
        ``K`` (default 20, the value recalled for Gams et al.).
    learning_rate : float
        ``eta`` of the Fourier coefficients (default 2).

    Notes
    -----
    :meth:`update` integrates the equations by forward Euler with the input held over the step, the
    usual discretisation of these oscillators at a robot's control rate (1 ms steps or shorter).
    A step that Euler cannot resolve (the oscillator turning more than a tenth of a cycle, or
    ``K dt`` or ``eta (2 M + 1) dt`` reaching 1) is refused, and so is an input whose scale
    leaves no precision to learn from (above 1e150 its square overflows).
    """

    def __init__(
        self,
        n_dof: int = 1,
        frequency: float = 1.0,
        *,
        n_harmonics: int = 10,
        coupling: float = 20.0,
        learning_rate: float = 2.0,
    ) -> None:
        self.n_dof = positive_int(n_dof, "n_dof")
        self.omega = 2.0 * np.pi * positive_float(frequency, "frequency")
        self.n_harmonics = positive_int(n_harmonics, "n_harmonics")
        self.coupling = positive_float(coupling, "coupling", allow_zero=True)
        self.learning_rate = positive_float(learning_rate, "learning_rate", allow_zero=True)
        self.phase = 0.0
        self.alpha = np.zeros((self.n_dof, self.n_harmonics + 1))
        self.beta = np.zeros((self.n_dof, self.n_harmonics + 1))
        self.error = np.zeros(self.n_dof)
        self.t = 0.0
        self._power = np.zeros(self.n_dof)
        self._started = False

    @property
    def frequency(self) -> float:
        """Current frequency estimate in Hz."""
        return self.omega / (2.0 * np.pi)

    @property
    def period(self) -> float:
        """Current period estimate in s."""
        return 2.0 * np.pi / self.omega

    @property
    def amplitude(self) -> np.ndarray:
        """The running amplitude ``A`` of each DOF.

        ``sqrt 2`` times the RMS of ``y - alpha_0``; 0 for a signal that has not moved.
        """
        return np.sqrt(2.0 * self._power)

    @property
    def baseline(self) -> np.ndarray:
        """``alpha_0``: the learned mean of each DOF."""
        return self.alpha[:, 0].copy()

    def predict(self, phase: float | np.ndarray | None = None) -> np.ndarray:
        """Return the learned series ``y_hat`` at ``phase`` (default: the current phase)."""
        phase = self.phase if phase is None else np.asarray(phase, float)
        c = np.arange(self.n_harmonics + 1)
        arg = np.multiply.outer(phase, c)
        return np.cos(arg) @ self.alpha.T + np.sin(arg) @ self.beta.T

    def update(self, dt: float, y: np.ndarray) -> float:
        """Absorb the sample ``y`` (D,) and advance by ``dt``; returns the phase after the step."""
        dt = positive_float(dt, "dt")
        y = np.atleast_1d(as_float_array(y, "y", ndim=(0, 1)))
        if y.shape != (self.n_dof,):
            raise ValueError(f"y must have {self.n_dof} entries, got shape {y.shape}")
        if np.max(np.abs(y)) > MAX_INPUT:
            raise ValueError(f"y must be at most {MAX_INPUT:g} in magnitude, got {y.tolist()}")
        stiff = max(self.omega / (0.2 * np.pi), self.coupling, self.learning_rate * (
            2 * self.n_harmonics + 1
        ))
        if dt * stiff >= 1.0:
            raise ValueError(
                f"dt ({dt:g} s) is too long for the oscillator: at most {1.0 / stiff:.3g} s, a "
                f"tenth of a cycle at {self.frequency:.4g} Hz with K = {self.coupling:g} and "
                f"eta = {self.learning_rate:g}"
            )
        if not self._started:
            self.alpha[:, 0] = y
            self._started = True
        # Running power of y - alpha_0 over about two periods (an exponential average).
        rate = min(1.0, dt * self.omega / (4.0 * np.pi))
        self._power += rate * ((y - self.alpha[:, 0]) ** 2 - self._power)
        scale = float(np.sqrt(2.0 * np.mean(self._power)))
        dphase, domega, dalpha, dbeta, error = afo_rates(
            self.phase,
            self.omega,
            self.alpha,
            self.beta,
            y,
            self.coupling if scale > 0 else 0.0,
            self.learning_rate,
            scale if scale > 0 else 1.0,
        )
        omega = self.omega + dt * domega
        if not omega > 0:
            raise ValueError(
                f"the oscillator lost the signal: its frequency turned to {omega / TWO_PI:.4g} Hz "
                "(is the signal periodic, and the coupling K small enough for dt?)"
            )
        self.phase = (self.phase + dt * dphase) % TWO_PI
        self.omega = omega
        self.alpha += dt * dalpha
        self.beta += dt * dbeta
        self.beta[:, 0] = 0.0
        self.error = error
        self.t += dt
        return self.phase

    def run(self, dt: float, y: np.ndarray) -> np.ndarray:
        """Feed a whole record ``y`` (T, D) sampled every ``dt``.

        Returns the frequency estimate (Hz) after each sample, shape (T,).
        """
        y = as_float_array(y, "y", ndim=(1, 2))
        if y.ndim == 1:
            y = y[:, None]
        out = np.empty(y.shape[0])
        for k, sample in enumerate(y):
            self.update(dt, sample)
            out[k] = self.frequency
        return out

"""Adaptive frequency oscillators: learning the frequency of a periodic signal online (SPEC 2.4).

The adaptive Fourier series of Petric et al. (2011, as recalled in SPEC 2.4) is one phase
oscillator whose frequency follows the input and a truncated Fourier series on its phase that
learns the input's waveform; the feedback error drives both:

    e          = y(t) - y_hat,   y_hat = sum_{c=0..M} (alpha_c cos(c phi) + beta_c sin(c phi))
    dphi/dt    = Omega - K e sin(phi)
    dOmega/dt  = -K e sin(phi)
    dalpha_c/dt = eta e cos(c phi),   dbeta_c/dt = eta e sin(c phi)

Because the series contains every harmonic, the oscillator locks to the fundamental, not to a
harmonic, which avoids choosing the fundamental from a pool of oscillators (Gams et al. 2009).
Several DOF of one signal share the oscillator: their errors' couplings are summed. ``alpha_0``
estimates each DOF's baseline.
"""

from __future__ import annotations

import numpy as np

from dmpkit._validation import as_float_array, positive_float, positive_int


def afo_rates(
    phase: float,
    omega: float,
    alpha: np.ndarray,
    beta: np.ndarray,
    y: np.ndarray,
    coupling: float,
    learning_rate: float,
) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray]:
    """Time derivatives of the adaptive Fourier series (SPEC 2.4, Petric form).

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

    Returns
    -------
    dphase, domega, dalpha, dbeta, error
    """
    c = np.arange(alpha.shape[1])
    cos_c, sin_c = np.cos(c * phase), np.sin(c * phase)
    error = y - alpha @ cos_c - beta @ sin_c
    drive = coupling * float(np.sum(error)) * np.sin(phase)
    dalpha = learning_rate * error[:, None] * cos_c
    dbeta = learning_rate * error[:, None] * sin_c
    return omega - drive, -drive, dalpha, dbeta, error


class AdaptiveFourierOscillator:
    """An adaptive frequency oscillator with a learned Fourier series (SPEC 2.4).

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

    @property
    def frequency(self) -> float:
        """Current frequency estimate in Hz."""
        return self.omega / (2.0 * np.pi)

    @property
    def period(self) -> float:
        """Current period estimate in s."""
        return 2.0 * np.pi / self.omega

    @property
    def baseline(self) -> np.ndarray:
        """``alpha_0``: the learned mean of each DOF."""
        return self.alpha[:, 0].copy()

    def predict(self, phase: float | np.ndarray | None = None) -> np.ndarray:
        """The learned series ``y_hat`` at ``phase`` (default: the current phase)."""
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
        dphase, domega, dalpha, dbeta, error = afo_rates(
            self.phase, self.omega, self.alpha, self.beta, y, self.coupling, self.learning_rate
        )
        self.phase += dt * dphase
        self.omega += dt * domega
        self.alpha += dt * dalpha
        self.beta += dt * dbeta
        self.beta[:, 0] = 0.0
        self.error = error
        self.t += dt
        return self.phase

    def run(self, dt: float, y: np.ndarray) -> np.ndarray:
        """Feed a whole record ``y`` (T, D) sampled every ``dt``; returns the frequency estimate
        (Hz) after each sample, shape (T,)."""
        y = as_float_array(y, "y", ndim=(1, 2))
        if y.ndim == 1:
            y = y[:, None]
        out = np.empty(y.shape[0])
        for k, sample in enumerate(y):
            self.update(dt, sample)
            out[k] = self.frequency
        return out

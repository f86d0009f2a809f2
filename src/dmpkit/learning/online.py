r"""Per-kernel recursive least squares with forgetting, the online learner of a rhythmic DMP.

The waveform of a rhythmic DMP is learned online as Gams et al. [1]_ do.

Each kernel ``i`` of each DOF keeps its own weight ``w_i`` and scalar inverse covariance ``P_i``
and regresses the forcing target on the amplitude ``r`` inside its receptive field ``psi_i``,
independently of the other kernels, exactly like the batch locally weighted regression of
:func:`dmpkit.learning.lwr.fit_lwr` but sample by sample and with exponential forgetting
:math:`\lambda`:

.. math::

    P_i \leftarrow \frac{1}{\lambda}\left(P_i - \frac{P_i^2 r^2}{\lambda / \psi_i + P_i r^2}
    \right), \qquad
    w_i \leftarrow w_i + \psi_i P_i r (f_\mathrm{target} - w_i r) .

References
----------
.. [1] Gams, A., Ijspeert, A. J., Schaal, S., Lenarcic, J. (2009). On-line learning and
   modulation of periodic movements with nonlinear dynamical systems. Autonomous Robots, 27(1),
   3-23.
"""

from __future__ import annotations

import numpy as np

from dmpkit._validation import positive_float, positive_int

_TINY = 1e-300


def rls_update(
    weights: np.ndarray,
    precision: np.ndarray,
    psi: np.ndarray,
    target: np.ndarray,
    amplitude: np.ndarray,
    forgetting: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Update the weights with one sample of per-kernel RLS with forgetting.

        P_i <- (1/lambda) (P_i - P_i^2 r^2 / (lambda / psi_i + P_i r^2))
        w_i <- w_i + psi_i P_i r (f_target - w_i r)

    Parameters
    ----------
    weights, precision : arrays (D, K)
        Current ``w`` and ``P`` of every DOF and kernel.
    psi : array (K,)
        Kernel activations at the sample's phase.
    target : array (D,)
        Forcing target ``f_target`` of the sample.
    amplitude : array (D,)
        Amplitude ``r`` of each DOF.
    forgetting : float
        ``lambda`` in (0, 1]; 1 is ordinary RLS.

    Returns
    -------
    weights, precision : new arrays (D, K)
    """
    r = np.asarray(amplitude, float)[:, None]
    psi = np.maximum(np.asarray(psi, float), _TINY)
    p = (precision - precision**2 * r**2 / (forgetting / psi + precision * r**2)) / forgetting
    w = weights + psi * p * r * (np.asarray(target, float)[:, None] - weights * r)
    return w, p


class KernelRLS:
    """Per-kernel RLS state for ``n_dof`` DOF and ``n_basis`` kernels.

    Initialised with ``P_i = 1`` and ``w_i = 0``, as Gams et al. (2009) do.

    Parameters
    ----------
    n_dof, n_basis : int
    forgetting : float
        ``lambda`` (default 0.995, a common choice for online periodic DMPs).
    """

    def __init__(self, n_dof: int, n_basis: int, forgetting: float = 0.995) -> None:
        n_dof = positive_int(n_dof, "n_dof")
        n_basis = positive_int(n_basis, "n_basis")
        self.forgetting = positive_float(forgetting, "forgetting")
        if self.forgetting > 1.0:
            raise ValueError(f"forgetting must be in (0, 1], got {self.forgetting}")
        self.weights = np.zeros((n_dof, n_basis))
        self.precision = np.ones((n_dof, n_basis))

    def update(self, psi: np.ndarray, target: np.ndarray, amplitude: np.ndarray) -> np.ndarray:
        """Absorb one sample (see :func:`rls_update`); returns the new weights."""
        self.weights, self.precision = rls_update(
            self.weights, self.precision, psi, target, amplitude, self.forgetting
        )
        return self.weights

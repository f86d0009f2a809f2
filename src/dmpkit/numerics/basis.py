r"""Gaussian basis functions on the phase and the normalised forcing-term shape.

The forcing term of a discrete DMP (Schaal 2006 [1]_, Eq. 6; Ijspeert et al. 2013 [2]_, Eq. 2.3)
is a normalised weighted average of Gaussian kernels on the phase :math:`s`,

.. math::

    \psi_i(s) = \exp\left(-h_i (s - c_i)^2\right), \qquad
    \Phi(s) = \frac{\sum_i \psi_i(s) w_i}{\sum_i \psi_i(s)} .

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
.. [2] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from dmpkit._jit import USE_NUMBA, jit
from dmpkit.numerics.forcing import MIN_EXPONENT
from dmpkit.numerics.phase import PhaseSystem, phase_at

_FLOOR = float(np.exp(MIN_EXPONENT))


def _offsets_and_activations(s, centres: np.ndarray, widths: np.ndarray):
    d = np.asarray(s, float)[..., None] - centres
    exponent = d * d
    exponent *= -widths
    # exp(max(x, MIN_EXPONENT)), evaluating the exponential only where it is above the floor.
    psi = np.full_like(exponent, _FLOOR)
    np.exp(exponent, out=psi, where=exponent > MIN_EXPONENT)
    return d, psi


def gaussian_activations(s: np.ndarray, centres: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """``psi_i(s) = exp(-h_i (s - c_i)^2)`` (Schaal 2006, equation 6), shape ``s.shape + (K,)``."""
    return _offsets_and_activations(s, centres, widths)[1]


def normalized_shape(
    s, centres: np.ndarray, widths: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Return the weighted average ``Phi(s) = sum_i psi_i w_i / sum_i psi_i`` and ``dPhi/ds``.

    Parameters
    ----------
    s : array (T,) or float
        Phase values.
    centres, widths : arrays (K,)
    weights : array (D, K)

    Returns
    -------
    phi, dphi : arrays (T, D) (or (D,) for a scalar ``s``)
        ``dPhi/ds = (sum psi_i' w_i - Phi sum psi_i') / sum psi_i`` with
        ``psi_i' = -2 h_i (s - c_i) psi_i``.
    """
    d, psi = _offsets_and_activations(s, centres, widths)
    return weighted_average(psi, (-2.0 * widths) * d * psi, weights)


def weighted_average(
    psi: np.ndarray, dpsi: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``Phi = sum_i psi_i w_i / sum_i psi_i`` and its derivative.

    From the kernels' activations ``psi`` (..., K) and their derivatives ``dpsi``, for any kernel
    family (Gaussian, von Mises): ``dPhi = (sum_i psi_i' w_i - Phi sum_i psi_i') / sum_i psi_i``.
    Weights (D, K).
    """
    total = psi.sum(axis=-1, keepdims=True)
    phi = (psi @ weights.T) / total
    dphi = (dpsi @ weights.T - phi * dpsi.sum(axis=-1, keepdims=True)) / total
    return phi, dphi


def normalized_design(
    s: np.ndarray, centres: np.ndarray, widths: np.ndarray, gate: np.ndarray | None = None
) -> np.ndarray:
    """Return the design matrix of ``Phi``: rows ``psi_i(s_t) / sum_j psi_j(s_t)``, shape (T, K).

    Each row is multiplied by ``gate[t]`` when a gate is given.
    """
    if USE_NUMBA and np.ndim(s) == 1:
        s = np.ascontiguousarray(s, dtype=float)
        rows = np.empty((s.size, centres.size))
        scale = np.ones(s.size) if gate is None else np.ascontiguousarray(gate, dtype=float)
        return normalized_rows(s, centres, widths, scale, rows)
    psi = gaussian_activations(s, centres, widths)
    scale = 1.0 / psi.sum(axis=-1)
    if gate is not None:
        scale *= gate
    psi *= scale[..., None]
    return psi


@jit
def normalized_rows(
    s: np.ndarray, centres: np.ndarray, widths: np.ndarray, gate: np.ndarray, out: np.ndarray
) -> np.ndarray:
    r"""Write the rows ``gate_t psi_i(s_t) / sum_j psi_j(s_t)`` of :func:`normalized_design`.

    The compiled pass over the samples (T,) and kernels (K,): each exponent
    ``-h_i (s_t - c_i)^2`` floored at ``MIN_EXPONENT`` as in :func:`gaussian_activations`, the
    exponential evaluated only above the floor (about ten of fifty kernels at a sample), without
    the (T, K) temporaries of the array form. Returns ``out`` (T, K), written in place.
    """
    floor = np.exp(MIN_EXPONENT)
    for t in range(s.size):
        total = 0.0
        for k in range(centres.size):
            d = s[t] - centres[k]
            exponent = -widths[k] * (d * d)
            value = np.exp(exponent) if exponent > MIN_EXPONENT else floor
            out[t, k] = value
            total += value
        scale = gate[t] * (1.0 / total)
        for k in range(centres.size):
            out[t, k] *= scale
    return out


@lru_cache(maxsize=64)
def centres_in_time(
    system: PhaseSystem,
    n_basis: int,
    width_scale: float = 0.55,
    fraction: float = 0.95,
    beyond: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Kernel centres equally spaced in time, mapped through the phase, and widths from spacing.

    The centres are the phase at ``n_basis`` equally spaced times over the nominal movement (until
    the phase has covered ``fraction`` of its way), followed by ``beyond`` more at the same
    spacing after it. As in Schaal's reference implementation, each kernel's standard deviation is
    ``width_scale`` times the distance to the next centre, the last reusing the previous one:
    ``h_i = 1 / (2 (width_scale * |c_{i+1} - c_i|)^2)``.
    """
    tau = 1.0
    duration = _nominal_duration(system, fraction)
    times = np.linspace(0.0, duration, n_basis)
    if beyond:
        step = duration / (n_basis - 1) if n_basis > 1 else duration
        times = np.concatenate([times, duration + step * np.arange(1, beyond + 1)])
    centres = system.phase(phase_at(system, times, tau))
    if centres.size == 1:
        start, end = system.phase(phase_at(system, np.array([0.0, duration]), tau))
        spacing = np.array([abs(end - start)])
    else:
        spacing = np.abs(np.diff(centres))
        spacing = np.append(spacing, spacing[-1])
    widths = 1.0 / (2.0 * (width_scale * spacing) ** 2)
    centres.setflags(write=False)
    widths.setflags(write=False)
    return centres, widths


def _nominal_duration(system: PhaseSystem, fraction: float) -> float:
    """Duration, in units of tau, over which the phase covers ``fraction`` of its way."""
    return 1.0 / system.tau_for_duration(1.0, fraction)

r"""The periodic phase, von Mises kernels and the normalised periodic shape.

The rhythmic DMP's canonical system is ``tau dphi/dt = 1`` with ``tau = period / (2 pi)``, so the
phase is linear in time, ``phi(t) = phi0 + t / tau``, taken modulo ``2 pi`` wherever it enters a
kernel. Its basis functions are von Mises kernels ``psi_i(phi) = exp(h_i (cos(phi - c_i) - 1))``,
the periodic counterpart of the Gaussians of :mod:`dmpkit.numerics.basis`. This module also
estimates the period of a sampled signal, the first step of learning a rhythmic DMP.

.. math::

    \tau \dot\phi = 1, \qquad
    \psi_i(\phi) = \exp\left(h_i (\cos(\phi - c_i) - 1)\right), \qquad
    \Phi(\phi) = \frac{\sum_i \psi_i(\phi) w_i}{\sum_i \psi_i(\phi)}

(Ijspeert, Nakanishi and Schaal [1]_; Ijspeert et al. 2013 [2]_, Section 2.2).

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Schaal, S. (2003). Learning attractor landscapes for
   learning motor primitives. Advances in Neural Information Processing Systems 15,
   1547-1554. MIT Press.
.. [2] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373.
"""

from __future__ import annotations

import numpy as np

from dmpkit.numerics.basis import weighted_average

TWO_PI = 2.0 * np.pi


def periodic_phase(t: np.ndarray, tau: float, phase0: float = 0.0) -> np.ndarray:
    """Return the exact solution of ``tau dphi/dt = 1``: ``phi(t) = phase0 + t / tau``.

    The phase is returned unwrapped; the kernels are 2 pi periodic, so no wrapping is needed.
    """
    return phase0 + np.asarray(t, float) / tau


def default_width(n_basis: int, local: bool = False) -> float:
    r"""Return the default width ``h`` of ``n_basis`` von Mises kernels.

    Near its centre a von Mises kernel :math:`\exp(h (\cos(\phi - c) - 1))` is a Gaussian of
    standard deviation :math:`1 / \sqrt{h}`. For a global least-squares fit of the weights
    (ridge) the default makes that equal to the centre spacing :math:`2\pi / N`,

    .. math:: h = \left(\frac{N}{2\pi}\right)^2,

    wide enough that the normalised kernel average has no ripple between the centres: with the
    narrower ``h = 2.5 N`` a 25-kernel ridge fit of a sine reproduced its position to 0.1 % but
    its acceleration only to 70 % of the amplitude (the ripple at the kernel spacing, amplified
    by its frequency squared), against 0.1 % with this width. Locally weighted learning
    (``local=True``: batch LWR, the online learner), whose local models are constants, is biased
    by wide kernels and keeps ``h = 2.5 N``: there the wide width tripled the online learner's
    reproduction error (1.5 % to 5 % of the extent).
    """
    return 2.5 * n_basis if local else (n_basis / TWO_PI) ** 2


def von_mises_centres(n_basis: int, width: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Return centres ``c_i = 2 pi i / N`` (i = 0..N-1) and a common width ``h``.

    The width defaults to :func:`default_width` for a ridge fit.
    """
    centres = TWO_PI * np.arange(n_basis) / n_basis
    h = default_width(n_basis) if width is None else float(width)
    return centres, np.full(n_basis, h)


def von_mises_activations(
    phi: np.ndarray, centres: np.ndarray, widths: np.ndarray
) -> np.ndarray:
    """Return ``psi_i(phi) = exp(h_i (cos(phi - c_i) - 1))``, shape ``phi.shape + (K,)``."""
    return np.exp(widths * (np.cos(np.asarray(phi, float)[..., None] - centres) - 1.0))


def von_mises_derivative(
    phi: np.ndarray, centres: np.ndarray, widths: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``psi_i(phi)`` and ``dpsi_i/dphi = -h_i sin(phi - c_i) psi_i``."""
    d = np.asarray(phi, float)[..., None] - centres
    psi = np.exp(widths * (np.cos(d) - 1.0))
    return psi, -widths * np.sin(d) * psi


def periodic_shape(
    phi: np.ndarray, centres: np.ndarray, widths: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Return the normalised periodic shape ``Phi(phi)`` and ``dPhi/dphi``.

    ``Phi(phi) = sum psi_i w_i / sum psi_i``, for DOF that share the phase ``phi``.

    Parameters
    ----------
    phi : array (T,) or scalar
        Phase values.
    centres, widths : arrays (K,)
    weights : array (D, K)

    Returns
    -------
    shape, dshape : arrays (T, D) (or (D,) for scalar ``phi``)
        ``dPhi/dphi = (sum psi_i' w_i - Phi sum psi_i') / sum psi_i`` with
        ``psi_i' = -h_i sin(phi - c_i) psi_i``.
    """
    psi, dpsi = von_mises_derivative(phi, centres, widths)
    return weighted_average(psi, dpsi, weights)


def dof_groups(ratios: np.ndarray, offsets) -> list[tuple[int, float, np.ndarray]]:
    r"""Group the DOF that share a frequency ratio and a phase offset.

    DOF :math:`j` runs on the phase :math:`\phi_j = m_j \phi + \delta_j`; DOF with the same
    :math:`(m_j, \delta_j)` share one evaluation of the kernels.

    Parameters
    ----------
    ratios : array (D,) of int
        Frequency ratios :math:`m_j`.
    offsets : array (D,) or scalar
        Phase offsets :math:`\delta_j` (a scalar applies to every DOF).

    Returns
    -------
    list of (ratio, offset, columns)
        One entry per distinct pair, in increasing order; ``columns`` are the DOF indices.
    """
    m = np.asarray(ratios)
    offsets = np.broadcast_to(np.asarray(offsets, float), m.shape)
    pairs = sorted({(int(a), float(b)) for a, b in zip(m, offsets, strict=True)})
    return [
        (ratio, offset, np.flatnonzero((m == ratio) & (offsets == offset)))
        for ratio, offset in pairs
    ]


def grouped_periodic_shape(
    phase: np.ndarray,
    groups: list[tuple[int, float, np.ndarray]],
    centres: np.ndarray,
    widths: np.ndarray,
    weights: np.ndarray,
    ratios: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Return every DOF's shape :math:`\Phi(m_j \phi + \delta_j)` and its phase derivative.

    .. math::

        \frac{d}{d\phi} \Phi(m_j \phi + \delta_j) = m_j \Phi'(m_j \phi + \delta_j).

    Parameters
    ----------
    phase : array (T,) or scalar
        The shared phase :math:`\phi`.
    groups : list
        The DOF groups of :func:`dof_groups`.
    centres, widths : arrays (K,)
    weights : array (D, K)
    ratios : array (D,) of int

    Returns
    -------
    shape, dshape : arrays (T, D) (or (D,) for a scalar phase)
    """
    if len(groups) == 1:
        ratio, offset, _ = groups[0]
        shape, dshape = periodic_shape(ratio * phase + offset, centres, widths, weights)
    else:
        shape = np.empty((*np.shape(phase), len(ratios)))
        dshape = np.empty_like(shape)
        for ratio, offset, cols in groups:
            shape[..., cols], dshape[..., cols] = periodic_shape(
                ratio * phase + offset, centres, widths, weights[cols]
            )
    return shape, ratios * dshape


def periodic_design(phi: np.ndarray, centres: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """Rows ``psi_i(phi_t) / sum_j psi_j(phi_t)``, the design matrix of ``Phi`` (shape (T, K))."""
    psi = von_mises_activations(phi, centres, widths)
    return psi / psi.sum(axis=-1, keepdims=True)


# ---------------------------------------------------------------------- period estimation


def fourier_residual(t: np.ndarray, y: np.ndarray, period: float, n_harmonics: int) -> float:
    """Return the relative residual of a least-squares Fourier series fitted to ``y`` (T, D).

    The series has ``n_harmonics`` harmonics of ``period``; the residual is
    ``|y - y_hat|^2 / |y - mean(y)|^2``.
    """
    omega = TWO_PI / period
    k = np.arange(1, n_harmonics + 1)
    arg = omega * t[:, None] * k
    design = np.concatenate([np.ones((t.size, 1)), np.cos(arg), np.sin(arg)], axis=1)
    # Normal equations: the Fourier columns are nearly orthogonal over the record.
    gram = design.T @ design
    rhs = design.T @ y
    coef = np.linalg.solve(gram + 1e-12 * np.trace(gram) * np.eye(gram.shape[0]), rhs)
    centred = y - y.mean(axis=0)
    total = np.sum(centred**2)
    explained = float(np.sum(coef * rhs)) - t.size * float(np.sum(y.mean(axis=0) ** 2))
    return float(max(total - explained, 0.0) / max(total, np.finfo(float).tiny))


def periodicity_score(y: np.ndarray, lag: int) -> float:
    """``1 - mean |y(t + T) - y(t)|^2 / (2 var y)``.

    1 for a periodic signal of period ``lag`` samples, about 0 for white noise, negative for a
    trend.
    """
    diff = y[lag:] - y[:-lag]
    var = np.sum(np.var(y, axis=0))
    return float(1.0 - np.mean(np.sum(diff**2, axis=1)) / max(2.0 * var, np.finfo(float).tiny))


def estimate_period(
    t: np.ndarray,
    y: np.ndarray,
    *,
    min_period: float | None = None,
    max_period: float | None = None,
    n_harmonics: int = 8,
) -> float:
    """Estimate the fundamental period of a uniformly sampled, (nearly) periodic signal.

    Parameters
    ----------
    t : array (T,)
        Uniform sample times.
    y : array (T, D)
        Signal; the DOF are pooled (they share one period).
    min_period, max_period : float, optional
        Search range (default: 4 samples to half the record).
    n_harmonics : int
        Harmonics in the refining Fourier fit.

    Returns
    -------
    float

    Notes
    -----
    1. Coarse: the biased autocorrelation of the mean-free signal, summed over DOF and computed by
       FFT; the period is its highest peak after the first zero crossing (at the fundamental all
       harmonics align, and the bias ``1 - lag/T`` favours the fundamental over its multiples),
       refined by a parabola through the peak's three samples of the unbiased autocorrelation.
    2. Fine: the period that minimises the residual of a least-squares Fourier series of
       ``n_harmonics`` harmonics, on a 41-point grid within 1 % (at least two samples of lag) of
       the coarse value and
       then by bounded Brent search around the grid's best point. This
       uses every sample, so noise averages out, and is not limited by the sampling step.

    Raises ``ValueError`` (naming ``y``) if the autocorrelation has no peak in the range.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    dt = float(np.mean(np.diff(t)))
    n = t.size
    x = y - y.mean(axis=0)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    spec = np.fft.rfft(x, size, axis=0)
    acf = np.fft.irfft(np.sum(np.abs(spec) ** 2, axis=1), size)[:n]
    if acf[0] <= 0:
        raise ValueError("y is constant: no period can be estimated")
    acf = acf / acf[0]
    lo = 2 if min_period is None else max(2, int(np.floor(min_period / dt)))
    hi = n // 2 if max_period is None else min(n - 2, int(np.ceil(max_period / dt)))
    negative = np.flatnonzero(acf[lo:hi] < 0)
    if negative.size == 0:
        raise ValueError(
            "y does not look periodic: its autocorrelation never turns negative within "
            "the searched periods (record shorter than two periods, or a trend)"
        )
    start = lo + negative[0]
    seg = acf[start:hi]
    interior = np.flatnonzero((seg[1:-1] >= seg[:-2]) & (seg[1:-1] >= seg[2:])) + 1
    if interior.size == 0:
        raise ValueError("y does not look periodic: its autocorrelation has no peak")
    k = start + interior[np.argmax(seg[interior])]
    unbiased = acf[k - 1 : k + 2] / (n - np.arange(k - 1, k + 2))
    a, b, c = unbiased
    denom = a - 2 * b + c
    shift = 0.5 * (a - c) / denom if denom < 0 else 0.0
    coarse = (k + shift) * dt
    tt = t - t[0]

    def cost(p: float) -> float:
        return fourier_residual(tt, y, p, n_harmonics)

    half_width = max(2.0 * dt, 0.01 * coarse)
    grid = coarse + np.linspace(-half_width, half_width, 41)
    best = int(np.argmin([cost(p) for p in grid]))
    step = grid[1] - grid[0]
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(
        cost,
        bounds=(grid[best] - step, grid[best] + step),
        method="bounded",
        options={"xatol": 1e-10 * coarse},
    )
    return float(res.x)

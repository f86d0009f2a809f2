r"""Velocities and accelerations from sampled positions.

The two smoothing methods minimise the same objective, in units where the demonstration lasts 1
and each DOF spans 1,

.. math::

    \sum_i \left(y_i - f(t_i)\right)^2 + \lambda \int f''(t)^2\, dt, \qquad
    \lambda = n b^4 \quad (n \text{ samples}),

so their equivalent kernel has a bandwidth of about ``b`` times the duration whatever the
sampling rate. The default ``b = 0.003`` removes sample-to-sample noise and the recording
glitches at a demo's ends (LASA's first samples jump) while leaving the movement itself
untouched.

* ``method="whittaker"`` (the default, ``"auto"``, any sampling) solves the discretised objective,
  the Whittaker-Henderson smoother [1]_: ``(I + lam D^T W D) f = y`` with ``D`` the second divided
  differences on the sample times and ``W`` their quadrature weights, a pentadiagonal system
  solved for every DOF at once; velocities and accelerations are second-order differences of the
  smoothed ``f``.
* ``method="spline"`` fits scipy's cubic smoothing spline to the same objective and
  differentiates it analytically (about ten times slower).
* ``method="savgol"`` (uniform sampling) differentiates a cubic fitted to a sliding window
  (Savitzky-Golay [2]_).
* ``method="gradient"`` is second-order finite differences, exact for clean data but
  noise-amplifying (what most DMP libraries use).

References
----------
.. [1] Eilers, P. H. C. (2003). A perfect smoother. Analytical Chemistry, 75(14), 3631-3636.
.. [2] Savitzky, A., Golay, M. J. E. (1964). Smoothing and differentiation of data by simplified
   least squares procedures. Analytical Chemistry, 36(8), 1627-1639.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import make_smoothing_spline
from scipy.signal import savgol_filter

from dmpkit._jit import jit
from dmpkit._validation import choice, positive_float, positive_int
from dmpkit.data.trajectory import Trajectory, check_times

METHODS = ("auto", "whittaker", "spline", "savgol", "gradient")


def is_uniform(t: np.ndarray, rtol: float = 1e-6) -> bool:
    """Whether the samples are equally spaced to a relative tolerance."""
    dt = np.diff(t)
    return bool(np.all(np.abs(dt - dt.mean()) <= rtol * dt.mean()))


def whittaker_smooth(u: np.ndarray, z: np.ndarray, lam: float) -> np.ndarray:
    """Minimise ``sum_i (z_i - f_i)^2 + lam sum_i w_i (f''_i)^2`` over the samples ``f``.

    ``f''_i`` is the second divided difference at the interior sample ``i`` and
    ``w_i = (u_{i+1} - u_{i-1}) / 2`` its quadrature weight, so the penalty approximates
    ``lam int f''^2``. The normal equations ``(I + lam D^T W D) f = z`` are pentadiagonal and
    positive definite (banded Cholesky, :func:`pentadiagonal_solve`), solved for every column
    of ``z`` at once.
    """
    n = u.size
    h = np.diff(u)
    left, right = h[:-1], h[1:]
    coef = (2.0 / (left * (left + right)), None, 2.0 / (right * (left + right)))
    coef = (coef[0], -(coef[0] + coef[2]), coef[2])
    weight = lam * (left + right) / 2.0
    # Upper banded storage: band[2 - k, j] holds A[j - k, j].
    band = np.zeros((3, n))
    band[2] = 1.0
    for p in range(3):
        for q in range(p, 3):
            k = q - p
            band[2 - k, q : q + n - 2] += weight * coef[p] * coef[q]
    return pentadiagonal_solve(band, np.ascontiguousarray(z, dtype=float))


@jit
def pentadiagonal_solve(band: np.ndarray, z: np.ndarray) -> np.ndarray:
    r"""Solve ``A f = z`` for a symmetric positive definite pentadiagonal ``A``, every column.

    ``band`` is LAPACK's upper banded storage, ``band[2 - k, j] = A[j - k, j]``. With the
    Cholesky factor ``A = L L^T`` (``L`` lower triangular with two subdiagonals),

    .. math::

        L_{i,i-2} = \frac{A_{i-2,i}}{L_{i-2,i-2}}, \quad
        L_{i,i-1} = \frac{A_{i-1,i} - L_{i,i-2} L_{i-1,i-2}}{L_{i-1,i-1}}, \quad
        L_{ii} = \sqrt{A_{ii} - L_{i,i-1}^2 - L_{i,i-2}^2},

    then one forward and one backward substitution along the rows of ``z`` (T, D), each row's
    DOF contiguous in memory (LAPACK's banded solve goes column by column instead).

    References
    ----------
    Golub, G. H. and Van Loan, C. F. (2013). *Matrix Computations*, 4th ed., Johns Hopkins
    University Press, section 4.3 (banded Cholesky).
    """
    n, m = z.shape
    diag = np.empty(n)
    sub1 = np.zeros(n)
    sub2 = np.zeros(n)
    for i in range(n):
        if i >= 2:
            sub2[i] = band[0, i] / diag[i - 2]
        if i >= 1:
            sub1[i] = (band[1, i] - sub2[i] * sub1[i - 1]) / diag[i - 1]
        diag[i] = np.sqrt(band[2, i] - sub1[i] ** 2 - sub2[i] ** 2)
    out = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            value = z[i, j]
            if i >= 1:
                value -= sub1[i] * out[i - 1, j]
            if i >= 2:
                value -= sub2[i] * out[i - 2, j]
            out[i, j] = value / diag[i]
    for i in range(n - 1, -1, -1):
        for j in range(m):
            value = out[i, j]
            if i + 1 < n:
                value -= sub1[i + 1] * out[i + 1, j]
            if i + 2 < n:
                value -= sub2[i + 2] * out[i + 2, j]
            out[i, j] = value / diag[i]
    return out


def smoothing_weight(n_samples: int, bandwidth: float) -> float:
    """Return ``lambda = n b^4``: the smoothers' penalty weight for a bandwidth ``b``."""
    return n_samples * bandwidth**4


def differentiate(
    t: np.ndarray,
    y: np.ndarray,
    method: str = "auto",
    window: int = 11,
    bandwidth: float = 0.003,
) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives of ``y`` (shape (T, D)) sampled at ``t``.

    Parameters
    ----------
    t : array (T,)
    y : array (T, D)
    method : {"auto", "whittaker", "spline", "savgol", "gradient"}
        ``"auto"`` is ``"whittaker"``.
    window : int
        Savitzky-Golay window length in samples (odd; shrunk for short signals).
    bandwidth : float
        Smoothing bandwidth of ``"whittaker"`` and ``"spline"`` as a fraction of the duration
        (``b`` above).
    """
    t = check_times(t)
    method = choice(method, "method", METHODS)
    y = np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    if method == "auto":
        method = "whittaker"
    if method == "savgol":
        if not is_uniform(t):
            raise ValueError("method 'savgol' needs uniformly sampled times t")
        window = positive_int(window, "window", minimum=5)
        window = min(window | 1, (len(t) - 1) | 1 if len(t) % 2 == 0 else len(t))
        order = min(3, window - 1)
        h = float(np.mean(np.diff(t)))
        yd = savgol_filter(y, window, order, deriv=1, delta=h, axis=0, mode="interp")
        ydd = savgol_filter(y, window, order, deriv=2, delta=h, axis=0, mode="interp")
        return yd, ydd
    if method == "whittaker":
        bandwidth = positive_float(bandwidth, "bandwidth")
        duration = t[-1] - t[0]
        unit_t = (t - t[0]) / duration
        scale = np.ptp(y, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        smooth = whittaker_smooth(unit_t, y / scale, smoothing_weight(len(t), bandwidth))
        spacing = _unit_spacing(t, unit_t)
        yd = np.gradient(smooth, spacing, axis=0, edge_order=2)
        ydd = np.gradient(yd, spacing, axis=0, edge_order=2)
        return yd * (scale / duration), ydd * (scale / duration**2)
    if method == "spline":
        bandwidth = positive_float(bandwidth, "bandwidth")
        duration = t[-1] - t[0]
        unit_t = (t - t[0]) / duration
        scale = np.ptp(y, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        spline = make_smoothing_spline(unit_t, y / scale, lam=smoothing_weight(len(t), bandwidth))
        return (
            spline.derivative(1)(unit_t) * (scale / duration),
            spline.derivative(2)(unit_t) * (scale / duration**2),
        )
    # A scalar spacing takes numpy's uniform-grid formula, which is cheaper than the general one.
    spacing = float(np.mean(np.diff(t))) if is_uniform(t) else t
    yd = np.gradient(y, spacing, axis=0, edge_order=2)
    return yd, np.gradient(yd, spacing, axis=0, edge_order=2)


LINEAR_METHODS = ("auto", "whittaker", "gradient")
"""The methods :func:`transposed_derivatives` has the transposed operators of."""


def _unit_spacing(t: np.ndarray, unit_t: np.ndarray) -> float | np.ndarray:
    """Return the spacing argument of ``np.gradient`` on unit-duration times (scalar if uniform)."""
    return float(np.mean(np.diff(unit_t))) if is_uniform(t) else unit_t


def gradient_bands(spacing: float | np.ndarray, n: int) -> np.ndarray:
    """Return ``np.gradient``'s second-order operator ``G`` on ``n`` samples by its columns' bands.

    ``bands[o + 2, j] = G[j + o, j]`` for ``o = -2 ... 2`` (zero outside the matrix): row ``i``
    of ``G`` combines three neighbours in the interior and the three first or last samples at
    the ends. Read off by applying ``np.gradient`` itself to five interleaved combs, each column
    of ``G`` lying within two rows of its sample, so the operator is the one the
    differentiation uses.
    """
    probes = np.zeros((n, 5))
    probes[np.arange(n), np.arange(n) % 5] = 1.0
    response = np.gradient(probes, spacing, axis=0, edge_order=2)
    bands = np.zeros((5, n))
    for offset in range(-2, 3):
        j = np.arange(max(0, -offset), min(n, n - offset))
        bands[offset + 2, j] = response[j + offset, j % 5]
    return bands


def _transposed_gradient(bands: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Return ``G^T x`` for the banded ``G`` of :func:`gradient_bands`, ``x`` of shape (n, K)."""
    n = x.shape[0]
    out = bands[2][:, None] * x
    for offset in (-2, -1, 1, 2):
        lo, hi = max(0, -offset), min(n, n - offset)
        out[lo:hi] += bands[offset + 2, lo:hi, None] * x[lo + offset : hi + offset]
    return out


def transposed_derivatives(
    t: np.ndarray,
    x: np.ndarray,
    first: float | np.ndarray,
    second: float | np.ndarray,
    method: str = "auto",
    bandwidth: float = 0.003,
) -> np.ndarray:
    r"""Return ``(first * D_1 + second * D_2)^T x`` for the derivative operators of ``method``.

    :func:`differentiate` is linear in the positions for the methods of
    :data:`LINEAR_METHODS`: ``yd = D_1 y`` and ``ydd = D_2 y`` with, on the times
    ``u = (t - t_0) / T`` of a unit duration,

    .. math::

        D_1 = \frac{1}{T} G S, \qquad D_2 = \frac{1}{T^2} G G S,

    ``G`` the second-order gradient (:func:`gradient_bands`) and ``S`` the Whittaker smoother
    [1]_ (symmetric; the identity for ``"gradient"``). A least-squares fit whose targets are
    linear in the derivatives needs ``D^T x`` for its design columns ``x`` (T, K), not the
    derivatives of every DOF.

    Parameters
    ----------
    t : array (T,)
        Sample times.
    x : array (T, K)
        Columns to transform.
    first, second : float or array (K,)
        Coefficients of the velocity and acceleration operators, one for all columns or one
        per column.
    method : {"auto", "whittaker", "gradient"}
    bandwidth : float
        The smoother's bandwidth, as in :func:`differentiate`.

    References
    ----------
    .. [1] Eilers, P. H. C. (2003). A perfect smoother. Analytical Chemistry, 75(14), 3631-3636.
    """
    t = check_times(t)
    method = choice(method, "method", LINEAR_METHODS)
    x = np.asarray(x, float)
    if x.ndim != 2 or x.shape[0] != t.size:
        raise ValueError(f"x must have shape ({t.size}, K), got {x.shape}")
    first, second = (np.broadcast_to(np.asarray(c, float), x.shape[1:]) for c in (first, second))
    duration = t[-1] - t[0]
    unit_t = (t - t[0]) / duration
    bands = gradient_bands(_unit_spacing(t, unit_t), t.size)
    inner = _transposed_gradient(bands, x)
    inner *= second / duration**2
    inner += x * (first / duration)
    out = _transposed_gradient(bands, inner)
    if method == "gradient":
        return out
    bandwidth = positive_float(bandwidth, "bandwidth")
    return whittaker_smooth(unit_t, out, smoothing_weight(t.size, bandwidth))


def with_derivatives(trajectory: Trajectory, method: str = "auto") -> Trajectory:
    """Return ``trajectory`` with missing ``yd``/``ydd`` filled in.

    By :func:`dmpkit.data.differentiation.differentiate`; given ones are kept.
    """
    if not isinstance(trajectory, Trajectory):
        raise TypeError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
    if trajectory.yd is not None and trajectory.ydd is not None:
        return trajectory
    yd, ydd = differentiate(trajectory.t, trajectory.y, method)
    return Trajectory._from_checked(
        trajectory.t,
        trajectory.y,
        yd if trajectory.yd is None else trajectory.yd,
        ydd if trajectory.ydd is None else trajectory.ydd,
    )

r"""Gaussian distributions over primitive weights: estimation, sampling, conditioning, products.

A probabilistic movement primitive (Paraschos et al. 2013 [1]_, 2018 [2]_) treats the weights
:math:`w` of a linear trajectory model :math:`y = H w + b` as a Gaussian,
:math:`w \sim \mathcal N(\mu_w, \Sigma_w)`, estimated from one weight vector per demonstration.
Every operation on it is a Gaussian identity; they are written here once, as pure functions on
arrays, for the ProMP (:mod:`dmpkit.primitives.probabilistic.promp`), whose ``H`` is the basis,
and the ProDMP (:mod:`dmpkit.primitives.probabilistic.prodmp`, Li et al. 2023 [3]_), whose ``H``
is the DMP's exact replay operator.

Weights of ``D`` DOF and ``K`` kernels are flattened DOF by DOF: ``w[d * K + k] = W[d, k]``.

References
----------
.. [1] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement
   primitives. Advances in Neural Information Processing Systems 26 (NIPS 2013), 2616-2624.
.. [2] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2018). Using probabilistic movement
   primitives in robotics. Autonomous Robots, 42(3), 529-551.
   https://doi.org/10.1007/s10514-017-9648-7
.. [3] Li, G., Jin, Z., Volpp, M., Otto, F., Lioutikov, R., Neumann, G. (2023). ProDMP: a
   unified perspective on dynamic and probabilistic movement primitives. IEEE Robotics and
   Automation Letters, 8(4), 2325-2332. https://doi.org/10.1109/LRA.2023.3248443
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmpkit._validation import as_float_array, positive_float


def weight_moments(samples: np.ndarray, covariance_ridge: float = 1e-6) -> tuple[
    np.ndarray, np.ndarray
]:
    r"""Return the mean and regularised covariance of weight vectors, one per demonstration.

    .. math::

        \mu_w = \frac1N \sum_n w_n, \qquad
        \Sigma_w = \frac{1}{N - 1} \sum_n (w_n - \mu_w)(w_n - \mu_w)^T + \lambda I,
        \qquad \lambda = \epsilon\, \frac{\operatorname{tr} S}{P},

    the unbiased sample covariance ``S`` of ``P``-dimensional weights (zero for ``N = 1``) plus a
    ridge of relative size ``epsilon = covariance_ridge`` (absolute ``epsilon`` where ``S`` is
    zero). ``N`` demonstrations give a sample covariance of rank at most ``N - 1``, far below the
    ``D K`` weights of a primitive: without the ridge the distribution gives zero variance to
    every direction the demonstrations did not vary in, and conditioning on a via-point outside
    their span is singular. The ridge is the mean of an isotropic prior (the regularised
    estimate of Paraschos et al. 2018 [1]_ uses an inverse-Wishart prior to the same end).

    Parameters
    ----------
    samples : array (N, P)
        One flattened weight vector per demonstration.
    covariance_ridge : float
        ``epsilon >= 0``.

    Returns
    -------
    mean : array (P,)
    covariance : array (P, P)

    References
    ----------
    .. [1] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2018). Using probabilistic
       movement primitives in robotics. Autonomous Robots, 42(3), 529-551.
       https://doi.org/10.1007/s10514-017-9648-7
    """
    samples = as_float_array(samples, "samples", ndim=2)
    if samples.shape[0] < 1 or samples.shape[1] < 1:
        raise ValueError(f"samples must hold at least one weight vector, got {samples.shape}")
    epsilon = positive_float(covariance_ridge, "covariance_ridge", allow_zero=True)
    mean = samples.mean(axis=0)
    n, size = samples.shape
    centred = samples - mean
    scatter = centred.T @ centred / max(n - 1, 1)
    level = np.trace(scatter) / size
    covariance = scatter + (epsilon * (level if level > 0 else 1.0)) * np.eye(size)
    return mean, 0.5 * (covariance + covariance.T)


def sample_weights(
    mean: np.ndarray, covariance: np.ndarray, n_samples: int, rng=None
) -> np.ndarray:
    r"""Draw ``n_samples`` weight vectors from :math:`\mathcal N(\mu_w, \Sigma_w)`, (N, P).

    Through the symmetric square root :math:`\Sigma_w^{1/2} = V \Lambda^{1/2} V^T` (eigenvalues
    below zero from rounding clipped), so a singular covariance samples as well as a regular one.
    """
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)):
        raise TypeError(f"n_samples must be an integer, got {type(n_samples).__name__}")
    if n_samples < 1:
        raise ValueError(f"n_samples must be >= 1, got {n_samples}")
    rng = np.random.default_rng(rng)
    from scipy.linalg import eigh  # imported where used: loading a model file needs none
    values, vectors = eigh(covariance)
    root = vectors * np.sqrt(np.clip(values, 0.0, None))
    return mean + rng.standard_normal((int(n_samples), mean.size)) @ root.T


def marginal(
    operator: np.ndarray, offset: np.ndarray, mean: np.ndarray, covariance: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    r"""Return the distribution of ``y = H w + b``: :math:`(H \mu_w + b,\ H \Sigma_w H^T)`."""
    return operator @ mean + offset, operator @ covariance @ operator.T


def condition(
    mean: np.ndarray,
    covariance: np.ndarray,
    operator: np.ndarray,
    offset: np.ndarray,
    target: np.ndarray,
    noise: np.ndarray | float,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Condition the weights on observing ``y* = H w + b + eps``, ``eps ~ N(0, R)``.

    .. math::

        L = \Sigma_w H^T (H \Sigma_w H^T + R)^{-1}, \qquad
        \mu_w' = \mu_w + L (y^* - H \mu_w - b), \qquad \Sigma_w' = \Sigma_w - L H \Sigma_w

    (Paraschos et al. 2013 [1]_, equation 5). The posterior mean's prediction misses the target
    by :math:`R (H \Sigma_w H^T + R)^{-1} (y^* - H\mu_w - b)`: a noise far below the prior's
    variance at the observation makes it pass through.

    Parameters
    ----------
    mean, covariance : arrays (P,), (P, P)
    operator : array (M, P)
        ``H``: one row per observed scalar.
    offset, target : arrays (M,)
        ``b`` and ``y*``.
    noise : float or array (M,)
        Variance of each observation, ``R = diag(noise)``, > 0.

    References
    ----------
    .. [1] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement
       primitives. Advances in Neural Information Processing Systems 26, 2616-2624.
    """
    noise = np.broadcast_to(np.asarray(noise, float), target.shape)
    if not np.all(np.isfinite(noise)) or np.any(noise <= 0):
        raise ValueError("noise must be a positive, finite variance")
    projected = operator @ covariance
    innovation = projected @ operator.T + np.diag(noise)
    from scipy.linalg import cho_factor, cho_solve
    factor = cho_factor(0.5 * (innovation + innovation.T), lower=True, check_finite=False)
    gain = cho_solve(factor, projected, check_finite=False).T
    new_mean = mean + gain @ (target - operator @ mean - offset)
    new_cov = covariance - gain @ projected
    return new_mean, 0.5 * (new_cov + new_cov.T)


def log_likelihood(
    operator: np.ndarray,
    offset: np.ndarray,
    mean: np.ndarray,
    covariance: np.ndarray,
    observed: np.ndarray,
    noise: float,
) -> float:
    r"""Return the log density of ``observed`` under ``N(H mu_w + b, H Sigma_w H^T + noise I)``."""
    centre, cov = marginal(operator, offset, mean, covariance)
    cov = cov + noise * np.eye(centre.size)
    from scipy.linalg import cho_factor, cho_solve
    factor = cho_factor(0.5 * (cov + cov.T), lower=True, check_finite=False)
    residual = observed - centre
    quad = residual @ cho_solve(factor, residual, check_finite=False)
    logdet = 2.0 * np.sum(np.log(np.diag(factor[0])))
    return float(-0.5 * (quad + logdet + centre.size * np.log(2.0 * np.pi)))


def product_of_gaussians(
    means: np.ndarray, covariances: np.ndarray, activations: np.ndarray, jitter: float = 1e-12
) -> tuple[np.ndarray, np.ndarray]:
    r"""Blend or co-activate trajectory distributions at each time by a weighted product.

    .. math::

        \Sigma^* = \Big(\sum_i \alpha_i \Sigma_i^{-1}\Big)^{-1}, \qquad
        \mu^* = \Sigma^* \sum_i \alpha_i \Sigma_i^{-1} \mu_i

    (Paraschos et al. 2013 [1]_, equations 9-10): co-activation with constant activations
    :math:`\alpha_i`, blending with activations that change over time. Each primitive pulls
    most where it is most certain.

    Parameters
    ----------
    means : array (I, T, D)
    covariances : array (I, T, D, D)
    activations : array (I, T) or (I,)
        ``alpha_i(t) >= 0``, not all zero at any time.
    jitter : float
        Added to each covariance's diagonal (relative to its mean variance) before inverting.

    Returns
    -------
    mean : array (T, D)
    covariance : array (T, D, D)

    References
    ----------
    .. [1] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement
       primitives. Advances in Neural Information Processing Systems 26, 2616-2624.
    """
    means = as_float_array(means, "means", ndim=3)
    covariances = as_float_array(covariances, "covariances", ndim=4)
    n, n_times, n_dof = means.shape
    if covariances.shape != (n, n_times, n_dof, n_dof):
        raise ValueError(
            f"covariances must have shape {(n, n_times, n_dof, n_dof)}, got {covariances.shape}"
        )
    alpha = as_float_array(activations, "activations", ndim=(1, 2))
    alpha = np.broadcast_to(alpha[:, None] if alpha.ndim == 1 else alpha, (n, n_times))
    if np.any(alpha < 0) or np.any(alpha.sum(axis=0) <= 0):
        raise ValueError("activations must be >= 0 and not all zero at any time")
    eye = np.eye(n_dof)
    level = np.trace(covariances, axis1=-2, axis2=-1)[..., None, None] / n_dof
    precisions = np.linalg.inv(covariances + jitter * np.maximum(level, 1e-300) * eye)
    weighted = alpha[..., None, None] * precisions
    precision = weighted.sum(axis=0)
    info = np.einsum("itde,ite->td", weighted, means)
    covariance = np.linalg.inv(precision)
    mean = np.einsum("tde,te->td", covariance, info)
    return mean, 0.5 * (covariance + np.swapaxes(covariance, -1, -2))


@dataclass(frozen=True)
class ConditioningReport:
    """What conditioning did: how well the via-points are met and how far the mean moved.

    Attributes
    ----------
    residuals : array (M,)
        The conditioned mean's prediction minus each observed value (position or velocity).
    bound : array (M,)
        ``R (H Sigma H^T + R)^{-1}`` times the prior's miss, the residual the equations predict.
    times : array (T,)
        The grid on which the mean's change is reported.
    shift : array (T, D)
        The conditioned mean trajectory minus the prior's on ``times``.
    max_shift : float
        ``max |shift|`` over the grid.
    max_shift_away : float
        ``max |shift|`` over the grid's times farther than ``window`` from every via-point
        (NaN when none is).
    window : float
        The neighbourhood of the via-points left out of ``max_shift_away``, in seconds.
    """

    residuals: np.ndarray
    bound: np.ndarray
    times: np.ndarray
    shift: np.ndarray
    max_shift: float
    max_shift_away: float
    window: float

    @property
    def max_residual(self) -> float:
        """The largest absolute residual at a via-point."""
        return float(np.max(np.abs(self.residuals)))


def conditioning_report(
    residuals, bound, times, shift, via_times, window: float
) -> ConditioningReport:
    """Summarise a conditioning (:class:`ConditioningReport`) from its arrays."""
    away = np.all(np.abs(times[:, None] - np.asarray(via_times)[None, :]) > window, axis=1)
    far = float(np.max(np.abs(shift[away]))) if np.any(away) else float("nan")
    return ConditioningReport(
        np.asarray(residuals), np.asarray(bound), times, shift, float(np.max(np.abs(shift))),
        far, float(window),
    )


def miss_bound(
    covariance: np.ndarray, operator: np.ndarray, miss: np.ndarray, noise: np.ndarray
) -> np.ndarray:
    r"""Return :math:`R (H\Sigma_w H^T + R)^{-1} m`, the residual :func:`condition` leaves."""
    noise = np.broadcast_to(np.asarray(noise, float), miss.shape)
    innovation = operator @ covariance @ operator.T + np.diag(noise)
    return noise * np.linalg.solve(innovation, miss)

r"""PI^BB: black-box policy improvement by reward-weighted averaging [1]_, [2]_.

Each update draws ``N`` parameter vectors from a Gaussian search distribution
:math:`\mathcal{N}(\mu, \Sigma)`, rolls each out, and turns the costs :math:`J_k` into
weights that favour the cheap ones,

.. math::

    P_k = \frac{\exp\left(-h \frac{J_k - \min_j J_j}{\max_j J_j - \min_j J_j}\right)}
               {\sum_l \exp\left(-h \frac{J_l - \min_j J_j}{\max_j J_j - \min_j J_j}\right)},

with the eliteness :math:`h` (all weights equal when every cost is the same). The new mean is
the weighted average :math:`\mu' = \sum_k P_k \theta_k`. The covariance either decays,
:math:`\Sigma' = \lambda \Sigma`, or is adapted by the same weights,

.. math::

    \Sigma' = (1 - \eta) \Sigma + \eta \sum_k P_k (\theta_k - \mu)(\theta_k - \mu)^T,

with a learning rate :math:`\eta` and a floor on the standard deviations that keeps the search
from collapsing early (PI^BB with covariance matrix adaptation).

References
----------
.. [1] F. Stulp and O. Sigaud, "Path integral policy improvement with covariance matrix
   adaptation," in *Proceedings of the 29th International Conference on Machine Learning*
   (ICML), 2012.
.. [2] F. Stulp and O. Sigaud, "Robot skill learning: from reinforcement learning to evolution
   strategies," *Paladyn, Journal of Behavioral Robotics* 4(1), 2013, pp. 49-61.
"""

from __future__ import annotations

import numpy as np

COVARIANCE_UPDATES = ("none", "decay", "adapt")
"""How PI^BB changes the covariance after each update."""


def cost_weights(costs: np.ndarray, eliteness: float) -> np.ndarray:
    """Reward-weighted averaging weights of PI^BB, normalised to sum to one.

    Parameters
    ----------
    costs : array (N,)
        Finite costs of the rollouts.
    eliteness : float
        ``h`` of the exponential weighting; larger values concentrate the weight on the best.

    Returns
    -------
    array (N,)
        The weights :math:`P_k` of the module docstring.

    Raises
    ------
    ValueError
        If a cost is not finite or ``eliteness`` is not positive.
    """
    costs = np.asarray(costs, dtype=float)
    if costs.ndim != 1 or costs.size == 0:
        raise ValueError(f"costs must be a non-empty vector, got shape {costs.shape}")
    if not np.all(np.isfinite(costs)):
        raise ValueError("costs must be finite")
    if not (np.isfinite(eliteness) and eliteness > 0):
        raise ValueError(f"eliteness must be a positive number, got {eliteness}")
    span = float(np.max(costs) - np.min(costs))
    if span == 0.0:
        return np.full(costs.size, 1.0 / costs.size)
    weights = np.exp(-eliteness * (costs - np.min(costs)) / span)
    return weights / np.sum(weights)


def pibb_update(
    mean: np.ndarray,
    covariance: np.ndarray,
    samples: np.ndarray,
    costs: np.ndarray,
    *,
    eliteness: float = 10.0,
    covariance_update: str = "decay",
    decay: float = 0.9,
    learning_rate: float = 0.5,
    min_std: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""One PI^BB update of a Gaussian search distribution.

    Parameters
    ----------
    mean : array (P,)
        Current mean :math:`\mu`.
    covariance : array (P, P)
        Current covariance :math:`\Sigma`.
    samples : array (N, P)
        The rolled-out parameter vectors :math:`\theta_k`.
    costs : array (N,)
        Their costs.
    eliteness : float
        ``h`` of :func:`cost_weights`.
    covariance_update : {"none", "decay", "adapt"}
        Keep, decay by ``decay``, or adapt by the weights with ``learning_rate``.
    decay : float
        :math:`\lambda` in (0, 1] for ``"decay"``.
    learning_rate : float
        :math:`\eta` in (0, 1] for ``"adapt"``.
    min_std : float
        For ``"adapt"``: the standard deviation of each coordinate is kept at or above this.

    Returns
    -------
    mean, covariance, weights
        The updated distribution and the weights given to the samples.
    """
    weights = cost_weights(costs, eliteness)
    new_mean = weights @ samples
    if covariance_update == "none":
        new_cov = covariance.copy()
    elif covariance_update == "decay":
        new_cov = decay * covariance
    elif covariance_update == "adapt":
        eps = samples - mean
        new_cov = (1.0 - learning_rate) * covariance + learning_rate * (eps.T * weights) @ eps
        new_cov = 0.5 * (new_cov + new_cov.T)
        if min_std > 0.0:
            floor = min_std**2
            diag = np.diag(new_cov).copy()
            low = diag < floor
            if np.any(low):
                # Raise the low variances while keeping the correlations.
                scale = np.ones_like(diag)
                scale[low] = np.sqrt(floor / np.maximum(diag[low], np.finfo(float).tiny))
                new_cov = new_cov * np.outer(scale, scale)
    else:
        raise ValueError(
            f"covariance_update must be one of {', '.join(COVARIANCE_UPDATES)}, got "
            f"{covariance_update!r}"
        )
    return new_mean, new_cov, weights

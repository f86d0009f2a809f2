r"""Regularised least squares whose regularisation weight is chosen by generalised cross-validation.

The problems solved here have a data term, one regulariser whose weight is to be chosen, and
terms of fixed weight, all given by their normal equations,

.. math::

    J(w) = \|A w - e\|^2 + \lambda \|F w - c\|^2 + \|H w - h\|^2,

and :math:`\lambda` is the minimiser of the generalised cross-validation score of Craven and Wahba
(1979) [1]_ over a logarithmic grid,

.. math::

    V(\lambda) = \frac{n \, \|A w_\lambda - e\|^2}{\left(n - \operatorname{tr}\,
    A (B + \lambda C)^{-1} A^T - n_0\right)^2}, \qquad B = A^T A + H^T H, \; C = F^T F,

an estimate of the prediction error on data left out that needs no refit: ``n`` data rows,
``n_0`` further parameters eliminated before (a free start velocity). One generalised
eigendecomposition of ``(B, B + C)`` serves every grid value and every column of ``e`` (Golub,
Heath and Wahba, 1979 [2]_).

References
----------
.. [1] Craven, P., Wahba, G. (1979). Smoothing noisy data with spline functions: estimating the
   correct degree of smoothing by the method of generalized cross-validation. Numerische
   Mathematik, 31(4), 377-403.
.. [2] Golub, G. H., Heath, M., Wahba, G. (1979). Generalized cross-validation as a method for
   choosing a good ridge parameter. Technometrics, 21(2), 215-223.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh

GCV_GRID = np.logspace(-10.0, 4.0, 57)
r"""The weights :math:`\lambda` compared, four per decade from 1e-10 to 1e4."""


@dataclass(frozen=True)
class GcvSystem:
    r"""The normal equations of :math:`J` for one or several right-hand sides (columns).

    Attributes
    ----------
    data_gram, data_rhs, data_norm : arrays (K, K), (K, C), (C,)
        :math:`A^T A`, :math:`A^T e` and :math:`\|e\|^2` of the data term, one column per
        right-hand side.
    fixed_gram, fixed_rhs : arrays (K, K), (K, C)
        :math:`A^T A + H^T H` and :math:`A^T e + H^T h` plus any ridge of fixed weight.
    chosen_gram, chosen_rhs : arrays (K, K), (K, C)
        :math:`F^T F` and :math:`F^T c` of the regulariser whose weight is chosen, plus any ridge
        that scales with it (``fixed_gram + chosen_gram`` positive definite).
    n_rows : int
        ``n``, the data term's rows.
    n_eliminated : int
        ``n_0``.
    fixed_response, chosen_response : arrays (K, K) or None
        :math:`\partial (\cdot)_{rhs} / \partial e \; A`: how the fixed and the chosen
        right-hand sides answer the data along the design, where they depend on it (a
        regulariser whose target is computed from the data); the effective parameters are
        :math:`\operatorname{tr} (B + \lambda C)^{-1} (R_B + \lambda R_C)`. ``None``:
        :math:`A^T A` and zero, a fixed term and a regulariser independent of the data.
    """

    data_gram: np.ndarray
    data_rhs: np.ndarray
    data_norm: np.ndarray
    fixed_gram: np.ndarray
    fixed_rhs: np.ndarray
    chosen_gram: np.ndarray
    chosen_rhs: np.ndarray
    n_rows: int
    n_eliminated: int = 0
    fixed_response: np.ndarray | None = None
    chosen_response: np.ndarray | None = None


def gcv_scores(system: GcvSystem, grid: np.ndarray = GCV_GRID) -> tuple[np.ndarray, np.ndarray]:
    r"""Return the score :math:`V(\lambda)` (L, C) and the effective parameters (L,) per weight.

    A weight that leaves no residual degree of freedom (``n - tr - n_0 <= 1``) scores ``inf``.
    """
    return _scores(system, _eigenbasis(system), grid)


def _scores(system: GcvSystem, basis: tuple, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    beta, _, data_gram, data_rhs, fixed, chosen, fixed_diag, chosen_diag = basis
    scores = np.empty((grid.size, system.data_rhs.shape[1]))
    dof = np.empty(grid.size)
    for k, lam in enumerate(grid):
        denominator = beta + lam * (1.0 - beta)
        z = (fixed + lam * chosen) / denominator[:, None]
        rss = system.data_norm - 2.0 * np.sum(z * data_rhs, axis=0)
        rss += np.sum(z * (data_gram @ z), axis=0)
        dof[k] = float(np.sum((fixed_diag + lam * chosen_diag) / denominator))
        dof[k] += system.n_eliminated
        left = system.n_rows - dof[k]
        scores[k] = system.n_rows * np.maximum(rss, 0.0) / left**2 if left > 1.0 else np.inf
    return scores, dof


def solve_gcv(
    system: GcvSystem, grid: np.ndarray = GCV_GRID
) -> tuple[np.ndarray, np.ndarray]:
    """Return the minimisers of :math:`J` (K, C), each column's at its chosen weight, and those.

    Each column takes the grid weight of lowest score; where every weight scores ``inf`` (fewer
    data rows than parameters) the largest.
    """
    basis = _eigenbasis(system)
    scores, _ = _scores(system, basis, grid)
    lam = grid[best_weights(scores)]
    return _solve(basis, lam), lam


def best_weights(scores: np.ndarray) -> np.ndarray:
    """Return each column's index of lowest score (L, C); the last where every score is ``inf``."""
    last = scores.shape[0] - 1
    return np.where(np.isfinite(scores).any(axis=0), np.argmin(scores, axis=0), last)


def solve_at(system: GcvSystem, weights: np.ndarray) -> np.ndarray:
    """Return the minimisers of :math:`J` (K, C), column ``j`` at the weight ``weights[j]``."""
    return _solve(_eigenbasis(system), np.asarray(weights, float))


def _solve(basis: tuple, lam: np.ndarray) -> np.ndarray:
    beta, modes, _, _, fixed, chosen, _, _ = basis
    z = (fixed + lam * chosen) / (beta[:, None] + lam * (1.0 - beta[:, None]))
    return modes @ z


def _eigenbasis(system: GcvSystem):
    r"""Return :math:`\beta`, :math:`V` and the system's terms in the basis :math:`V`.

    :math:`V^T (B + C) V = I` and :math:`V^T B V = \operatorname{diag}\beta` (so
    :math:`V^T C V = I - \operatorname{diag}\beta`, :math:`0 \le \beta \le 1`), whence
    :math:`(B + \lambda C)^{-1} = V \operatorname{diag}(1 / (\beta + \lambda (1 - \beta)))
    V^T`. ``B + C`` is positive definite where either term constrains every direction: the data
    term of a coarse recording, or a regulariser that vanishes somewhere, alone need not.
    """
    beta, modes = eigh(
        system.fixed_gram, system.fixed_gram + system.chosen_gram, check_finite=False
    )
    data_gram = modes.T @ system.data_gram @ modes
    return (
        np.clip(beta, 0.0, 1.0),
        modes,
        data_gram,
        modes.T @ system.data_rhs,
        modes.T @ system.fixed_rhs,
        modes.T @ system.chosen_rhs,
        np.diag(data_gram)
        if system.fixed_response is None
        else _diagonal(modes, system.fixed_response),
        np.zeros(beta.size)
        if system.chosen_response is None
        else _diagonal(modes, system.chosen_response),
    )


def _diagonal(modes: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """Return the diagonal of ``V^T R V``."""
    return np.einsum("ki,kl,li->i", modes, matrix, modes)

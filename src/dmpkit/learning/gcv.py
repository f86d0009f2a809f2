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
``n_0`` parameters outside ``w`` (a DMP's start, a free start velocity). Where the targets ``c``
and ``h`` are themselves computed from the data (a forcing target from the positions' own
derivatives), the trace counts what they take from it too:
:math:`\operatorname{tr} (B + \lambda C)^{-1} (R_B + \lambda R_C)`, ``R`` the right-hand
sides' derivatives along the design (:class:`GcvSystem`). One generalised eigendecomposition of
``(B, B + C)`` serves every grid value and every column of ``e`` (Golub, Heath and Wahba, 1979
[2]_).

References
----------
.. [1] Craven, P., Wahba, G. (1979). Smoothing noisy data with spline functions: estimating the
   correct degree of smoothing by the method of generalized cross-validation. Numerische
   Mathematik, 31(4), 377-403.
.. [2] Golub, G. H., Heath, M., Wahba, G. (1979). Generalized cross-validation as a method for
   choosing a good ridge parameter. Technometrics, 21(2), 215-223.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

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

    @functools.cached_property
    def basis(self) -> _Basis:
        """The system in the eigenbasis that serves every weight (computed once)."""
        return _eigenbasis(self)


def gcv_scores(system: GcvSystem, grid: np.ndarray = GCV_GRID) -> tuple[np.ndarray, np.ndarray]:
    r"""Return the score :math:`V(\lambda)` (L, C) and the effective parameters (L,) per weight.

    A weight that leaves no residual degree of freedom (``n - tr - n_0 <= 1``) scores ``inf``.
    """
    basis = system.basis
    lam = np.asarray(grid, float)[:, None]
    z, denominator = _coefficients(basis, lam)  # (L, K, C), (L, K, 1)
    rss = system.data_norm - 2.0 * np.sum(z * basis.data_rhs, axis=1)
    rss += np.sum(z * (basis.data_gram @ z), axis=1)
    dof = np.sum((basis.fixed_diag + lam * basis.chosen_diag) / denominator[:, :, 0], axis=1)
    dof += system.n_eliminated
    left = (system.n_rows - dof)[:, None]
    scores = np.full(rss.shape, np.inf)
    np.divide(system.n_rows * np.maximum(rss, 0.0), left**2, out=scores, where=left > 1.0)
    return scores, dof


def solve_gcv(
    system: GcvSystem, grid: np.ndarray = GCV_GRID
) -> tuple[np.ndarray, np.ndarray]:
    """Return the minimisers of :math:`J` (K, C), each column's at its chosen weight, and those.

    Each column takes the grid weight of lowest score; where every weight scores ``inf`` (fewer
    data rows than parameters) the largest.
    """
    scores, _ = gcv_scores(system, grid)
    lam = np.asarray(grid, float)[best_weights(scores)]
    return solve_at(system, lam), lam


def best_weights(scores: np.ndarray) -> np.ndarray:
    """Return each column's index of lowest score (L, C); the last where every score is ``inf``."""
    last = scores.shape[0] - 1
    return np.where(np.isfinite(scores).any(axis=0), np.argmin(scores, axis=0), last)


def solve_at(system: GcvSystem, weights: np.ndarray) -> np.ndarray:
    """Return the minimisers of :math:`J` (K, C), column ``j`` at the weight ``weights[j]`` > 0."""
    basis = system.basis
    z, _ = _coefficients(basis, np.asarray(weights, float)[None, :])
    return basis.modes @ z[0]


@dataclass(frozen=True)
class _Basis:
    beta: np.ndarray
    modes: np.ndarray
    data_gram: np.ndarray
    data_rhs: np.ndarray
    fixed_rhs: np.ndarray
    chosen_rhs: np.ndarray
    fixed_diag: np.ndarray
    chosen_diag: np.ndarray


def _coefficients(basis: _Basis, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the solutions in the basis ``V`` (L, K, C) and ``beta + lam (1 - beta)``.

    ``lam`` (L, 1) or (L, C): one weight per row, or per row and column; the second result is
    (L, K, 1) or (L, K, C) accordingly.
    """
    lam = lam[:, None, :]
    beta = basis.beta[:, None]
    denominator = beta + lam * (1.0 - beta)
    return (basis.fixed_rhs + lam * basis.chosen_rhs) / denominator, denominator


def _eigenbasis(system: GcvSystem) -> _Basis:
    r"""Return the system in the basis :math:`V` of the generalised eigenproblem.

    :math:`V^T (B + C) V = I` and :math:`V^T B V = \operatorname{diag}\beta` (so
    :math:`V^T C V = I - \operatorname{diag}\beta`, :math:`0 \le \beta \le 1`), whence
    :math:`(B + \lambda C)^{-1} = V \operatorname{diag}(1 / (\beta + \lambda (1 - \beta)))
    V^T`. ``B + C`` is positive definite even where neither term alone is: the data term of a
    coarse recording constrains few directions, a regulariser whose rows vanish somewhere others.
    """
    from scipy.linalg import LinAlgError, eigh  # here: importing dmpkit needs no scipy.linalg

    try:
        beta, modes = eigh(
            system.fixed_gram, system.fixed_gram + system.chosen_gram, check_finite=False
        )
    except LinAlgError:
        raise ValueError(
            "the data and the regulariser together leave some direction of w unconstrained "
            "(fixed_gram + chosen_gram is not positive definite); add a ridge to either"
        ) from None
    data_gram = modes.T @ system.data_gram @ modes
    fixed = system.data_gram if system.fixed_response is None else system.fixed_response
    basis = _Basis(
        np.clip(beta, 0.0, 1.0),
        modes,
        data_gram,
        modes.T @ system.data_rhs,
        modes.T @ system.fixed_rhs,
        modes.T @ system.chosen_rhs,
        np.sum(modes * (fixed @ modes), axis=0),
        np.zeros(beta.size)
        if system.chosen_response is None
        else np.sum(modes * (system.chosen_response @ modes), axis=0),
    )
    return basis

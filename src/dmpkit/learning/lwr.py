"""Batch learners for a normalised-basis forcing term ``u = xi * sum_i psi_i w_i / sum_i psi_i``.

Both solve, per DOF ``j``, for the weights of ``target[t, j] ~ xi[t, j] * B[t] @ w[j]`` where
``B[t, i] = psi_i(s_t) / sum_k psi_k(s_t)`` and ``xi`` is the regressor of the formulation (gate
times amplitude). Rows from several demonstrations are simply stacked.
"""

from __future__ import annotations

import numpy as np

LEARNERS = ("ridge", "lwr")


def fit_ridge(
    design: np.ndarray, regressor: np.ndarray, target: np.ndarray, ridge: float = 1e-10
) -> np.ndarray:
    """Global regularised least squares on the normalised basis.

    Minimises ``sum_t (target_tj - xi_tj B_t w_j)^2 + lambda_j |w_j|^2`` for each DOF, with
    ``lambda_j = ridge * trace(G_j) / K`` relative to the Gram matrix ``G_j``, so ``ridge`` is
    dimensionless.

    Parameters
    ----------
    design : array (T, K)
        Normalised basis rows ``B``.
    regressor : array (T, D)
        ``xi``.
    target : array (T, D)

    Returns
    -------
    weights : array (D, K)
    """
    n_basis = design.shape[1]
    gram = np.einsum("tj,tk,tl->jkl", regressor**2, design, design)
    rhs = np.einsum("tj,tk->jk", regressor * target, design)
    scale = np.trace(gram, axis1=1, axis2=2) / n_basis
    scale = np.where(scale > 0, scale, 1.0)
    gram = gram + (ridge * scale)[:, None, None] * np.eye(n_basis)
    return np.linalg.solve(gram, rhs[..., None])[..., 0]


def fit_lwr(
    activations: np.ndarray, regressor: np.ndarray, target: np.ndarray, eps: float = 1e-10
) -> np.ndarray:
    """Locally weighted regression, one regression through the origin per kernel (SPEC 1.2).

    ``w_ij = sum_t psi_i(t) xi_tj target_tj / (sum_t psi_i(t) xi_tj^2 + eps)``: each kernel fits
    the slope of the target against the regressor inside its receptive field, independently of
    the others, as DCP07 and the paper's locally weighted learning do.

    Parameters
    ----------
    activations : array (T, K)
        Unnormalised kernel activations ``psi``.
    regressor, target : arrays (T, D)

    Returns
    -------
    weights : array (D, K)
    """
    num = (regressor * target).T @ activations
    den = (regressor**2).T @ activations
    return num / (den + eps)

"""Batch learners for a normalised-basis forcing term (Schaal 2006 [1]_, equation 6).

Per DOF ``j`` the forcing input is modelled as ``u_j(t) = a_j * gate(t) * B(s_t) @ w_j`` with
``B_i(s) = psi_i(s) / sum_k psi_k(s)``, ``psi_i(s) = exp(-h_i (s - c_i)^2)``, ``gate`` the
formulation's gating term and ``a_j`` its per-demonstration amplitude factor. The data arrive as
one :class:`RegressionBlock` per demonstration; sharing ``s`` and ``gate`` across DOF inside a
block makes the normal equations cost ``O(T K^2)`` once per demonstration, not once per DOF.
Locally weighted regression fits each kernel alone, as in Ijspeert et al. (2013) [2]_.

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

from dataclasses import dataclass

import numpy as np

from dmpkit.numerics.basis import gaussian_activations, normalized_design

LEARNERS = ("ridge", "lwr", "rfwr")


@dataclass(frozen=True)
class RegressionBlock:
    """The regression rows of one demonstration.

    Attributes
    ----------
    s : array (T,)
        Phase at each sample.
    gate : array (T,)
        Gating term at each sample.
    amplitude : array (D,)
        Per-DOF amplitude factor ``a_j`` of the demonstration.
    target : array (T, D)
        Forcing target minus the formulation's weight-independent offset.
    """

    s: np.ndarray
    gate: np.ndarray
    amplitude: np.ndarray
    target: np.ndarray

    @property
    def regressor(self) -> np.ndarray:
        """``xi_tj = a_j gate_t``, shape (T, D)."""
        return self.gate[:, None] * self.amplitude


def fit_ridge(
    blocks: list[RegressionBlock], centres: np.ndarray, widths: np.ndarray, ridge: float = 1e-10
) -> np.ndarray:
    r"""Fit by global regularised least squares on the normalised basis.

    For every DOF :math:`j`, with the normalised basis row :math:`B_t` and the Gram matrix
    :math:`G_j` of the design,

    .. math::

        w_j = \arg\min_w \sum_t \left(f_{tj} - a_j\, \mathrm{gate}_t\, B_t w\right)^2
        + \lambda_j \lVert w \rVert^2, \qquad
        \lambda_j = \mathrm{ridge}\, \frac{\operatorname{tr} G_j}{K},

    so ``ridge`` is dimensionless. Returns the weights, shape (D, K).
    """
    grams, rhss = gram_blocks(blocks, centres, widths)
    return solve_ridge(grams, rhss, np.array([b.amplitude for b in blocks]), ridge)


def gram_blocks(
    blocks: list[RegressionBlock],
    centres: np.ndarray,
    widths: np.ndarray,
    designs: list[np.ndarray] | None = None,
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Return, per demonstration, the gated Gram matrix and right-hand side.

    ``X^T X`` (K, K) and ``X^T target`` (K, D) of the design ``X_ti = gate_t B_i(s_t)``;
    ``designs`` may give each block's ``X`` when the caller has computed it already.
    """
    grams, rhss = [], []
    for k, block in enumerate(blocks):
        if designs is None:
            gated = normalized_design(block.s, centres, widths, block.gate)
        else:
            gated = designs[k]
        grams.append(gated.T @ gated)
        rhss.append(gated.T @ block.target)
    return grams, rhss


def solve_ridge(
    grams: list[np.ndarray], rhss: list[np.ndarray], amplitude: np.ndarray, ridge: float
) -> np.ndarray:
    """Weights (D, K) of the stacked least-squares problems ``target_dj ~ a_dj X_d w_j``.

    Parameters
    ----------
    grams, rhss : lists of arrays (K, K) and (K, D)
        ``X_d^T X_d`` and ``X_d^T target_d`` of each demonstration ``d``, for any design ``X_d``
        shared by the DOF (the gated basis, or the replay's response to each kernel).
    amplitude : array (n_demos, D)
        ``a_dj``.
    ridge : float
        Relative regularisation: ``lambda_j = ridge * trace(G_j) / K``.

    Notes
    -----
    The normal equations of DOF ``j`` are ``(G_j + lambda_j I) w_j = sum_d a_dj X_d^T
    target_dj`` with ``G_j = sum_d a_dj^2 X_d^T X_d``. When the amplitudes factor as
    ``a_dj = alpha_d beta_j`` (one demonstration, or a formulation whose amplitude is a constant)
    every DOF shares one normalised system, solved once for all DOF.
    """
    n_basis = grams[0].shape[0]
    alpha, beta, shared = amplitude_factors(amplitude)
    if shared:
        gram, rhs = amplitude_sums(grams, rhss, alpha[:, 0])
        scale = np.trace(gram) / n_basis
        gram = gram + ridge * (scale if scale > 0 else 1.0) * np.eye(n_basis)
        return per_amplitude(np.linalg.solve(gram, rhs).T, beta)
    gram = sum(amp[:, None, None] ** 2 * g for amp, g in zip(amplitude, grams, strict=True))
    rhs = sum(r.T * amp[:, None] for amp, r in zip(amplitude, rhss, strict=True))
    scale = np.trace(gram, axis1=1, axis2=2) / n_basis
    scale = np.where(scale > 0, scale, 1.0)
    gram = gram + (ridge * scale)[:, None, None] * np.eye(n_basis)
    return np.linalg.solve(gram, rhs[..., None])[..., 0]


def amplitude_factors(amplitude: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """Return ``alpha`` (n_demos, D) and ``beta`` (D,), ``a_dj = alpha_dj beta_j``, and if shared.

    ``beta_j`` is DOF ``j``'s amplitude of largest magnitude (``alpha`` is zero where it is
    zero); the factors are shared when ``alpha_dj = alpha_d`` for every DOF, to 1e-12.
    """
    beta = amplitude[np.argmax(np.abs(amplitude), axis=0), np.arange(amplitude.shape[1])]
    alpha = np.divide(amplitude, beta, out=np.zeros_like(amplitude), where=beta != 0)
    return alpha, beta, bool(np.allclose(alpha, alpha[:, :1], rtol=1e-12, atol=0.0))


def amplitude_sums(
    grams: list[np.ndarray], rhss: list[np.ndarray], a: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``sum_d a_d^2 G_d`` and ``sum_d a_d r_d`` over the demonstrations ``d``.

    The normal equations of demonstrations whose amplitudes share one factor ``a`` (n_demos,)
    (:func:`amplitude_factors`).
    """
    gram = sum(ad**2 * g for ad, g in zip(a, grams, strict=True))
    rhs = sum(ad * r for ad, r in zip(a, rhss, strict=True))
    return gram, rhs


def per_amplitude(solved: np.ndarray, amplitude: np.ndarray) -> np.ndarray:
    """Return the weights (D, K) ``solved / a`` per DOF, zero where the amplitude ``a`` is zero."""
    return np.divide(
        solved, amplitude[:, None], out=np.zeros_like(solved), where=amplitude[:, None] != 0
    )


def fit_lwr(
    blocks: list[RegressionBlock], centres: np.ndarray, widths: np.ndarray, eps: float = 1e-10
) -> np.ndarray:
    r"""Fit by locally weighted regression, one regression through the origin per kernel.

    .. math::

        w_{ij} = \frac{\sum_t \psi_i(t)\, \xi_{tj}\, f_{tj}}{\sum_t \psi_i(t)\, \xi_{tj}^2
        + \epsilon}, \qquad \xi_{tj} = a_j\, \mathrm{gate}_t,

    with :math:`f` the forcing target: each kernel fits the slope of the target against the
    regressor inside its receptive field, independently of the others, as in Ijspeert et al.
    (2013).

    Returns (D, K).
    """
    num = 0.0
    den = 0.0
    for block in blocks:
        psi = gaussian_activations(block.s, centres, widths)
        num = num + (block.target.T @ (psi * block.gate[:, None])) * block.amplitude[:, None]
        den = den + np.outer(block.amplitude**2, block.gate**2 @ psi)
    return num / (den + eps)

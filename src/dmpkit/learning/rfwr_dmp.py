r"""RFWR as a DMP learner: :func:`fit_forcing_rfwr`.

Learns a DMP's forcing term with Receptive Field Weighted Regression (Schaal & Atkeson 1998
[1]_), input the phase and regressor the gate times the amplitude, the form of Schaal (2006) [2]_
Eq. 6; the result has the output form of :func:`dmpkit.learning.lwr.fit_lwr`.

References
----------
.. [1] Schaal, S., Atkeson, C. G. (1998). Constructive incremental learning from only local
   information. Neural Computation, 10(8), 2047-2084.
.. [2] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
"""

from __future__ import annotations

import numpy as np

from dmpkit._validation import as_float_array
from dmpkit.learning.rfwr_estimator import RFWR

# ---------------------------------------------------------------------------- DMP learner


def fit_forcing_rfwr(
    s: np.ndarray,
    xi: np.ndarray,
    target: np.ndarray,
    *,
    epochs: int = 2,
    random_state: int | np.random.Generator | None = 0,
    **rfwr_params,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Learn a DMP forcing term with RFWR; return it as a normalised Gaussian basis.

    One RFWR model with input the phase ``s`` learns all DOF at once: the receptive fields are
    shared, and each field's local model of DOF ``j`` is ``target_j ~ b_kj xi_j`` (slope times
    the regressor, no offset). The learned model is exactly the forcing term of Schaal (2006),
    Eq. 6, in the form :class:`~dmpkit.primitives.discrete.DiscreteDMP` evaluates,

        forcing_j(s) = xi_j * sum_k psi_k(s) w_jk / sum_k psi_k(s),
        psi_k(s) = exp(-h_k (s - c_k)^2),   h_k = D_k / 2,   w_jk = b_kj,

    over the trustworthy fields (RFWR's own prediction, without its activation cutoff).

    Parameters
    ----------
    s : array (T,)
        Phase of every regression row (rows of several demonstrations stacked).
    xi : array (T, D)
        Regressor: gate times amplitude of the formulation.
    target : array (T, D)
        Forcing target minus the formulation's offset.
    epochs : int
        Passes over the rows, each in a fresh random order (2).
    random_state : int or Generator, optional
        Seed of the orders (0: reproducible).
    **rfwr_params
        Hyperparameters of :class:`RFWR`. Defaults here differ from the general ones where the phase
        needs it: ``init_D=3e5`` (initial fields of standard deviation 0.0018 in ``s``, as narrow as
        50 time-equidistant kernels near the end of the movement), ``w_gen=0.3`` (more overlap),
        ``init_alpha=1`` and ``norm_out`` the targets' standard deviations. On recorded
        demonstrations (LASA) the leave-one-out cost, fed by noisy accelerations, widens the fields
        and costs reproduction accuracy, so the metric is adapted slowly; the penalty stays at the
        small test value of the reference implementation (a larger one widens the fields further).

    Returns
    -------
    centres : array (K,)
    widths : array (K,)
        ``h_k``.
    weights : array (D, K)
    """
    s = as_float_array(s, "s", ndim=1)
    xi = as_float_array(xi, "xi", ndim=(1, 2))
    target = as_float_array(target, "target", ndim=(1, 2))
    if xi.ndim == 1:
        xi = xi[:, None]
    if target.ndim == 1:
        target = target[:, None]
    if s.size == 0:
        raise ValueError("s must hold at least one row, got an empty array")
    if xi.shape[0] != s.size or target.shape != xi.shape:
        raise ValueError(
            f"xi and target must both have shape (len(s), D) = ({s.size}, D), got {xi.shape} "
            f"and {target.shape}"
        )
    params = {"init_D": 3e5, "init_alpha": 1.0, "w_gen": 0.3}
    scale = np.std(target, axis=0)
    params["norm_out"] = np.where(scale > 0, scale, 1.0)
    params.update(rfwr_params)
    model = RFWR(**params).fit(s[:, None], target, xi, epochs=epochs, random_state=random_state)
    keep = model.trustworthy_
    if not np.any(keep):
        raise ValueError(
            "RFWR found no trustworthy receptive field: give more rows, more epochs or a wider "
            "init_D"
        )
    centres = model.centres_[keep, 0]
    widths = 0.5 * model.distance_metrics_[keep, 0, 0]
    weights = model.slopes_[keep, :, 0].T
    order = np.argsort(centres)
    return centres[order], widths[order], weights[:, order]

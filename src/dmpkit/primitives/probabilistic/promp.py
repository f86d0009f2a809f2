r"""Probabilistic movement primitives (ProMP): a Gaussian over the weights of a basis on a phase.

A ProMP (Paraschos et al. 2013 [1]_, 2018 [2]_) models the positions of ``D`` DOF on a phase
:math:`z \in [0, 1]` as a linear function of weights, jointly for all DOF,

.. math::

    y_t = \Psi_t^T w + \epsilon_y, \qquad \dot y_t = \dot z\, \Psi'^T_t w, \qquad
    w \sim \mathcal N(\mu_w, \Sigma_w),

with ``Psi_t`` block-diagonal, one normalised Gaussian basis row
:math:`\psi_k(z) / \sum_j \psi_j(z)` per DOF (the kernels of
:func:`dmpkit.numerics.basis.normalized_shape`). Each demonstration gives one weight vector by
ridge regression on its own phase, the distribution is their mean and regularised covariance
(:func:`~dmpkit.primitives.probabilistic.weights.weight_moments`). The time of the movement enters
only through the phase, :math:`z = t / T`: a new duration ``T`` modulates the speed.

References
----------
.. [1] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement
   primitives. Advances in Neural Information Processing Systems 26 (NIPS 2013), 2616-2624.
.. [2] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2018). Using probabilistic movement
   primitives in robotics. Autonomous Robots, 42(3), 529-551.
   https://doi.org/10.1007/s10514-017-9648-7
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np

from dmpkit._estimator import FittedMixin, ParamsMixin, check_dof_names, default_dof_names
from dmpkit._validation import as_float_array, n_basis_count, positive_float
from dmpkit.data.trajectory import Trajectory
from dmpkit.numerics.basis import normalized_shape
from dmpkit.primitives.probabilistic import weights as gauss
from dmpkit.primitives.probabilistic.feedback import FeedbackController, feedback_gains

DEFAULT_WIDTH_SCALE = 1.0
"""A kernel's standard deviation over the centre spacing: broader than a DMP's (0.55), so the
normalised basis of a ProMP, which carries the whole position rather than a forcing term, gives
smooth trajectories from few kernels."""


def phase_centres(n_basis: int, width_scale: float = DEFAULT_WIDTH_SCALE):
    r"""Return ``n_basis`` kernel centres equally spaced on ``[0, 1]`` and their widths.

    .. math::

        c_k = \frac{k}{K - 1}, \qquad h_k = \frac{1}{2 (\sigma\, \Delta c)^2},

    ``sigma = width_scale`` (one kernel: centre 0.5, spacing 1).
    """
    n_basis = n_basis_count(n_basis)
    width_scale = positive_float(width_scale, "width_scale")
    centres = np.linspace(0.0, 1.0, n_basis) if n_basis > 1 else np.array([0.5])
    spacing = 1.0 / (n_basis - 1) if n_basis > 1 else 1.0
    return centres, np.full(n_basis, 1.0 / (2.0 * (width_scale * spacing) ** 2))


def phase_basis(z: np.ndarray, centres: np.ndarray, widths: np.ndarray):
    r"""Return the normalised basis rows ``Psi(z)`` (T, K) and their phase derivative (T, K).

    :math:`\Psi_k(z) = \psi_k(z) / \sum_j \psi_j(z)`, ``psi_k = exp(-h_k (z - c_k)^2)``, from
    :func:`dmpkit.numerics.basis.normalized_shape` with unit weights.
    """
    eye = np.eye(centres.size)
    return normalized_shape(np.asarray(z, float), centres, widths, eye)


def ridge_weights(rows: np.ndarray, y: np.ndarray, ridge: float) -> np.ndarray:
    r"""Return one demonstration's weights ``W`` (D, K) by ridge regression on the basis.

    .. math::

        W^T = (\Psi^T \Psi + \lambda \bar\lambda I)^{-1} \Psi^T Y, \qquad
        \bar\lambda = \operatorname{tr}(\Psi^T \Psi) / K,

    a relative ridge ``lambda`` (Paraschos et al. 2018 [1]_, the weights of one demonstration).

    References
    ----------
    .. [1] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2018). Using probabilistic
       movement primitives in robotics. Autonomous Robots, 42(3), 529-551.
       https://doi.org/10.1007/s10514-017-9648-7
    """
    gram = rows.T @ rows
    gram[np.diag_indices_from(gram)] += ridge * np.trace(gram) / gram.shape[0]
    from scipy.linalg import cho_factor, cho_solve  # here: loading a model file needs none
    return cho_solve(cho_factor(gram, check_finite=False), rows.T @ y, check_finite=False).T


def block_operator(rows: np.ndarray, n_dof: int) -> np.ndarray:
    r"""Return the operator (T D, D K) of all DOF at each row's time: ``y.ravel() = H w``.

    Row ``t D + d`` holds ``rows[t]`` in the columns of DOF ``d`` (weights flattened DOF by DOF).
    """
    n_rows, n_basis = rows.shape
    out = np.zeros((n_rows, n_dof, n_dof, n_basis))
    for d in range(n_dof):
        out[:, d, d, :] = rows
    return out.reshape(n_rows * n_dof, n_dof * n_basis)


def trajectory_moments(
    rows: np.ndarray, mean: np.ndarray, covariance: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    r"""Return the mean (T, D) and covariance (T, D, D) of ``y_t = Psi_t^T w`` at each row.

    .. math::

        \mu_t = \Psi_t^T \mu_w, \qquad \Sigma_t = \Psi_t^T \Sigma_w \Psi_t .
    """
    n_basis = rows.shape[1]
    n_dof = mean.size // n_basis
    blocks = covariance.reshape(n_dof, n_basis, n_dof, n_basis)
    centre = rows @ mean.reshape(n_dof, n_basis).T
    cov = np.einsum("tk,dkel,tl->tde", rows, blocks, rows, optimize=True)
    return centre, cov


def _as_demo_list(demos) -> list[Trajectory]:
    if isinstance(demos, Trajectory):
        demos = [demos]
    if not isinstance(demos, (list, tuple)) or not demos:
        raise TypeError("demos must be a non-empty sequence of Trajectory")
    for k, demo in enumerate(demos):
        if not isinstance(demo, Trajectory):
            raise TypeError(f"demos[{k}] must be a Trajectory, got {type(demo).__name__}")
    n_dof = {d.n_dof for d in demos}
    if len(n_dof) > 1:
        raise ValueError(f"demos must all have the same number of DOF, got {sorted(n_dof)}")
    return list(demos)


class ProMP(FittedMixin, ParamsMixin):
    r"""A probabilistic movement primitive of ``D`` DOF learned from several demonstrations.

    The weights of each demonstration are a ridge regression on the normalised Gaussian basis
    of its phase ``z = (t - t_0) / (t_end - t_0)``; their mean and covariance (all DOF jointly,
    so correlations between DOF are kept) are the distribution (Paraschos et al. 2013 [1]_):

    .. math::

        p(y_t) = \mathcal N\big(\Psi_t^T \mu_w,\ \Psi_t^T \Sigma_w \Psi_t\big).

    Parameters
    ----------
    n_basis : int
        Kernels per DOF on the phase ``[0, 1]``.
    width_scale : float
        A kernel's standard deviation over the centre spacing.
    ridge : float
        Relative ridge of each demonstration's weights (:func:`ridge_weights`).
    covariance_ridge : float
        Relative ridge added to the weight covariance
        (:func:`~dmpkit.primitives.probabilistic.weights.weight_moments`): what regularises the
        rank-deficient covariance of few demonstrations.

    Attributes
    ----------
    weights_ : array (D, K)
        The mean weights ``mu_w``.
    weight_covariance_ : array (D K, D K)
        ``Sigma_w``, weights flattened DOF by DOF.
    centres_, widths_ : arrays (K,)
    duration_ : float
        The demonstrations' mean duration.
    n_demos_ : int
    dof_names_ : list of str

    References
    ----------
    .. [1] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement
       primitives. Advances in Neural Information Processing Systems 26, 2616-2624.
    """

    _fit_hint = "call fit(demos) first"

    def __init__(
        self,
        n_basis: int = 25,
        *,
        width_scale: float = DEFAULT_WIDTH_SCALE,
        ridge: float = 1e-8,
        covariance_ridge: float = 1e-6,
    ) -> None:
        self.n_basis = n_basis
        self.width_scale = width_scale
        self.ridge = ridge
        self.covariance_ridge = covariance_ridge

    # ------------------------------------------------------------------ learning
    def fit(self, demos: Sequence[Trajectory], names: Sequence[str] | None = None) -> ProMP:
        """Learn the weight distribution from demonstrations (a sequence of ``Trajectory``)."""
        demos = _as_demo_list(demos)
        ridge = positive_float(self.ridge, "ridge", allow_zero=True)
        centres, widths = phase_centres(self.n_basis, self.width_scale)
        samples = []
        for demo in demos:
            z = (demo.t - demo.t[0]) / demo.duration
            rows, _ = phase_basis(z, centres, widths)
            samples.append(ridge_weights(rows, demo.y, ridge).ravel())
        mean, cov = gauss.weight_moments(np.array(samples), self.covariance_ridge)
        n_dof = demos[0].n_dof
        self.centres_, self.widths_ = centres.copy(), widths.copy()
        self.weights_ = mean.reshape(n_dof, centres.size)
        self.weight_covariance_ = cov
        self.duration_ = float(np.mean([d.duration for d in demos]))
        self.n_demos_ = len(demos)
        self.dof_names_ = (
            default_dof_names(n_dof) if names is None else check_dof_names(names, n_dof)
        )
        return self

    # ------------------------------------------------------------------ evaluation
    def _duration(self, duration) -> float:
        self.check_fitted()
        return self.duration_ if duration is None else positive_float(duration, "duration")

    def _rows(self, t, duration):
        """Basis rows of positions and of velocities (per second) at times ``t``."""
        duration = self._duration(duration)
        t = as_float_array(t, "t", ndim=1)
        rows, slopes = phase_basis(t / duration, self.centres_, self.widths_)
        return rows, slopes / duration

    def _grid(self, dt, duration, t_end=None) -> np.ndarray:
        duration = self._duration(duration)
        dt = positive_float(dt, "dt")
        end = duration if t_end is None else positive_float(t_end, "t_end")
        return np.arange(int(np.floor(end / dt + 1e-9)) + 1) * dt

    @property
    def mean_(self) -> np.ndarray:
        """The flattened mean weights ``mu_w`` (D K,)."""
        self.check_fitted()
        return self.weights_.ravel()

    @property
    def goal_(self) -> np.ndarray:
        """The mean position at the end of the movement (phase 1), (D,)."""
        if not hasattr(self, "weights_"):
            raise AttributeError("goal_: this ProMP is not fitted yet")
        rows, _ = phase_basis(np.array([1.0]), self.centres_, self.widths_)
        return (rows @ self.weights_.T)[0]

    def distribution(self, t, *, duration: float | None = None, velocities: bool = False):
        """Return the mean (T, D) and covariance (T, D, D) of the positions at times ``t``.

        With ``velocities=True`` those of the velocities follow: ``(mean, cov, vmean, vcov)``.
        """
        rows, slopes = self._rows(t, duration)
        out = trajectory_moments(rows, self.mean_, self.weight_covariance_)
        if velocities:
            out = out + trajectory_moments(slopes, self.mean_, self.weight_covariance_)
        return out

    def rollout(
        self, *, goal=None, duration: float | None = None, dt: float = 0.001,
        t_end: float | None = None,
    ) -> Trajectory:
        """Return the mean trajectory (positions and velocities) at ``k dt`` up to the duration.

        With a ``goal`` (D,), the mean of the ProMP conditioned on reaching it at the end
        (:meth:`condition_goal`, noise 1e-12).
        """
        if goal is not None:
            return self.condition_goal(goal, duration=duration)[0].rollout(
                duration=duration, dt=dt, t_end=t_end
            )
        t = self._grid(dt, duration, t_end)
        rows, slopes = self._rows(t, duration)
        w = self.weights_.T
        yd = slopes @ w
        return Trajectory(t, rows @ w, yd, np.gradient(yd, t, axis=0))

    def sample_weights(self, n_samples: int, rng=None) -> np.ndarray:
        """Draw ``n_samples`` weight matrices (N, D, K) from the distribution."""
        self.check_fitted()
        flat = gauss.sample_weights(self.mean_, self.weight_covariance_, n_samples, rng)
        return flat.reshape(-1, *self.weights_.shape)

    def sample(
        self, n_samples: int, *, duration: float | None = None, dt: float = 0.001, rng=None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Draw ``n_samples`` trajectories: the times (T,) and the positions (N, T, D)."""
        t = self._grid(dt, duration)
        rows, _ = self._rows(t, duration)
        w = self.sample_weights(n_samples, rng)
        return t, np.einsum("tk,ndk->ntd", rows, w, optimize=True)

    # ------------------------------------------------------------------ conditioning
    def _observation(self, t, y, yd, duration):
        """Return the operator, targets and via times of positions (and velocities) at ``t``."""
        t = as_float_array(t, "t", ndim=1)
        n_dof = self.n_dof_
        y = as_float_array(y, "y", ndim=2)
        if y.shape != (t.size, n_dof):
            raise ValueError(f"y must have shape ({t.size}, {n_dof}), got {y.shape}")
        rows, slopes = self._rows(t, duration)
        parts, targets = [block_operator(rows, n_dof)], [y.ravel()]
        if yd is not None:
            yd = as_float_array(yd, "yd", ndim=2)
            if yd.shape != y.shape:
                raise ValueError(f"yd must have the shape of y {y.shape}, got {yd.shape}")
            parts.append(block_operator(slopes, n_dof))
            targets.append(yd.ravel())
        return np.vstack(parts), np.concatenate(targets), t

    def condition(
        self,
        t,
        y,
        *,
        yd=None,
        noise: float = 1e-12,
        duration: float | None = None,
        window: float | None = None,
        dt: float | None = None,
    ):
        r"""Return the ProMP conditioned on via-points and a report of what it changed.

        Observing the positions ``y`` (V, D) (and velocities ``yd``) at times ``t`` (V,) with
        observation variance ``noise`` gives the posterior of
        :func:`~dmpkit.primitives.probabilistic.weights.condition`. The report
        (:class:`~dmpkit.primitives.probabilistic.weights.ConditioningReport`) gives the
        posterior mean's residual at every observation, the residual the equations predict, and
        how far the mean trajectory moved on the grid of ``dt`` (default 1/500 of the duration),
        everywhere and farther than ``window`` (default 1/10 of the duration) from the via-points.

        Returns
        -------
        ProMP, ConditioningReport
        """
        noise = positive_float(noise, "noise")
        operator, target, t = self._observation(t, y, yd, duration)
        zero = np.zeros(target.size)
        miss = target - operator @ self.mean_
        mean, cov = gauss.condition(
            self.mean_, self.weight_covariance_, operator, zero, target, noise
        )
        out = copy.deepcopy(self)
        out.weights_ = mean.reshape(self.weights_.shape)
        out.weight_covariance_ = cov
        span = self._duration(duration)
        grid = self._grid(span / 500.0 if dt is None else dt, duration)
        window = 0.1 * span if window is None else positive_float(window, "window")
        before = self.distribution(grid, duration=duration)[0]
        after = out.distribution(grid, duration=duration)[0]
        report = gauss.conditioning_report(
            operator @ mean - target,
            gauss.miss_bound(self.weight_covariance_, operator, miss, noise),
            grid, after - before, t, window,
        )
        return out, report

    def condition_goal(self, goal, *, noise: float = 1e-12, duration: float | None = None,
                       at_rest: bool = False):
        """Condition on reaching ``goal`` (D,) at the end of the movement (at rest if asked)."""
        end = self._duration(duration)
        goal = as_float_array(goal, "goal", ndim=1)[None]
        yd = np.zeros_like(goal) if at_rest else None
        return self.condition([end], goal, yd=yd, noise=noise, duration=duration)

    # ------------------------------------------------------------------ control
    def feedback_controller(
        self, *, dt: float | None = None, duration: float | None = None
    ) -> FeedbackController:
        """Return the stochastic feedback controller that reproduces this ProMP.

        For a double integrator of the positions driven by accelerations held over ``dt``
        (default 1/500 of the duration); see :mod:`dmpkit.primitives.probabilistic.feedback`
        (Paraschos et al. 2013). ``controller.simulate(initial)`` runs it.
        """
        span = self._duration(duration)
        dt = span / 500.0 if dt is None else positive_float(dt, "dt")
        t = self._grid(dt, duration)
        rows, slopes = self._rows(t, duration)
        n_dof = self.n_dof_
        operators = np.concatenate(
            [block_operator(rows, n_dof).reshape(t.size, n_dof, -1),
             block_operator(slopes, n_dof).reshape(t.size, n_dof, -1)], axis=1
        )
        gains, offsets, noise = feedback_gains(operators, self.mean_, self.weight_covariance_, dt)
        return FeedbackController(t, gains, offsets, noise, dt)

    # ------------------------------------------------------------------ phase
    def log_likelihood(self, t, y, *, noise: float = 1e-4, duration: float | None = None):
        """Log density of observed positions ``y`` (T, D) at ``t`` (noise variance ``noise``)."""
        noise = positive_float(noise, "noise")
        operator, target, _ = self._observation(t, y, None, duration)
        return gauss.log_likelihood(
            operator, np.zeros(target.size), self.mean_, self.weight_covariance_, target, noise
        )

    def estimate_duration(
        self, t, y, *, speeds=None, noise: float = 1e-4
    ) -> tuple[float, np.ndarray, np.ndarray]:
        r"""Estimate the movement's speed from a partial observation by maximum likelihood.

        For each phase speed ``a`` of a grid (default 0.5 to 2 in 151 steps) the observation
        ``y`` (T, D) at times ``t`` since the movement began is scored under the ProMP of
        duration ``T / a``,

        .. math::

            \hat a = \arg\max_a \log \mathcal N\big(y;\ \Psi(t a / T)^T \mu_w,\
            \Psi^T \Sigma_w \Psi + \sigma^2 I\big),

        the phase estimation of Maeda et al. (2017) [1]_ reduced to a constant speed.

        Returns
        -------
        duration : float
            ``T / a`` of the best speed.
        speeds, scores : arrays (S,)

        References
        ----------
        .. [1] Maeda, G., Ewerton, M., Neumann, G., Lioutikov, R., Peters, J. (2017). Phase
           estimation for fast action recognition and trajectory generation in human-robot
           collaboration. The International Journal of Robotics Research, 36(13-14),
           1579-1594. https://doi.org/10.1177/0278364917693927
        """
        self.check_fitted()
        speeds = np.linspace(0.5, 2.0, 151) if speeds is None else as_float_array(
            speeds, "speeds", ndim=1
        )
        if speeds.size == 0 or np.any(speeds <= 0):
            raise ValueError("speeds must be a non-empty array of positive values")
        scores = np.array([
            self.log_likelihood(t, y, noise=noise, duration=self.duration_ / a) for a in speeds
        ])
        return float(self.duration_ / speeds[int(np.argmax(scores))]), speeds, scores


def coactivate(
    promps: Sequence[ProMP], t, activations, *, durations: Sequence[float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    r"""Blend or co-activate ProMPs of the same DOF at times ``t``: mean (T, D), cov (T, D, D).

    Constant ``activations`` (I,) co-activate them, activations over time (I, T) blend from
    one to the next (Paraschos et al. 2013 [1]_, equations 9-10, by
    :func:`~dmpkit.primitives.probabilistic.weights.product_of_gaussians`).

    References
    ----------
    .. [1] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement
       primitives. Advances in Neural Information Processing Systems 26, 2616-2624.
    """
    if not promps or not all(isinstance(p, ProMP) for p in promps):
        raise TypeError("promps must be a non-empty sequence of ProMP")
    if len({p.n_dof_ for p in promps}) > 1:
        raise ValueError("promps must all have the same number of DOF")
    durations = [None] * len(promps) if durations is None else list(durations)
    if len(durations) != len(promps):
        raise ValueError("durations must hold one duration per ProMP")
    moments = [p.distribution(t, duration=d) for p, d in zip(promps, durations, strict=True)]
    means = np.array([m for m, _ in moments])
    covs = np.array([c for _, c in moments])
    return gauss.product_of_gaussians(means, covs, activations)

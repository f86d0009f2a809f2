r"""ProDMP: a DMP's trajectory in closed form, linear in its weights, with a distribution over them.

For a fixed duration the transformation system of a discrete DMP is linear, so its trajectory
from any state is an affine function of the weights, the goal and the boundary conditions
(Li et al. 2023 [1]_). Our exact replay operator already is that function
(:func:`~dmpkit.primitives.discrete_replay.replay_design`): per DOF ``d``,

.. math::

    y_d(t) = A\, M(t)\, w_d + \big(r_g(t) + r_O(t)\big)\, g_d
    + y_{b,d}\, r_y(t) + \tau \dot y_{b,d}\, r_z(t) - y_{0,d}\, r_O(t),

with ``M`` the responses to each gated kernel, ``r_y``, ``r_z``, ``r_g``, ``r_O`` those to a unit
position and velocity at the boundary time ``t_b``, a unit goal and the unit offset
``(g - y_0)`` of the formulation, and ``A`` its amplitude. A Gaussian over
``theta = (w, g)`` (:mod:`~dmpkit.primitives.probabilistic.weights`) is then a Gaussian over
trajectories that starts from any position and velocity, at time 0 or later: replanning from
the current state keeps the position and velocity continuous, because they are the new
segment's initial condition. The formulation's amplitude must not depend on the goal
(``"minjerk"``, ``"hoffmann2009"``), else the trajectory is not linear in ``g``.

References
----------
.. [1] Li, G., Jin, Z., Volpp, M., Otto, F., Lioutikov, R., Neumann, G. (2023). ProDMP: a
   unified perspective on dynamic and probabilistic movement primitives. IEEE Robotics and
   Automation Letters, 8(4), 2325-2332. https://doi.org/10.1109/LRA.2023.3248443
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np

from dmpkit._estimator import FittedMixin, ParamsMixin, check_dof_names, default_dof_names
from dmpkit._validation import as_float_array, positive_float, vector
from dmpkit.data.trajectory import Trajectory
from dmpkit.primitives.discrete import DEFAULT_FORMULATION, DiscreteDMP
from dmpkit.primitives.discrete_replay import _unit_responses
from dmpkit.primitives.formulations import get_formulation
from dmpkit.primitives.probabilistic import weights as gauss
from dmpkit.primitives.probabilistic.promp import _as_demo_list

LINEAR_FORMULATIONS = ("minjerk", "hoffmann2009")
"""The formulations whose trajectory is linear in the goal (amplitude independent of it)."""


def replay_operator(plan, tau: float, times: np.ndarray, boundary, boundary_velocity, origin):
    r"""Return the ProDMP's operator ``H`` (T D, D K + D) and offset ``b`` (T D,) on ``times``.

    ``y(times).ravel() = H theta + b`` with ``theta = (W.ravel(), g)`` (see the module
    docstring): ``times[0]`` is the boundary time where the state is ``boundary`` and
    ``boundary_velocity`` (D,), ``origin`` the movement's start ``y_0`` (D,), which the offset
    term keeps. The columns come from one pass of the replay's exact linear filter.
    """
    n_basis = plan.centres.size
    n_dof = boundary.size
    responses = _unit_responses(
        plan.form, plan.system, plan.alpha_z, plan.beta_z, tau, times, plan.centres,
        plan.widths, plan.transport, None, None,
    )
    design = responses[:, :n_basis]
    r_y, r_z, r_g, r_o = responses[:, n_basis:].T
    amplitude = plan.form.amplitude(np.ones(n_dof), np.zeros(n_dof), plan.stiffness)
    n_times = times.size
    operator = np.zeros((n_times, n_dof, n_dof * n_basis + n_dof))
    for d in range(n_dof):
        operator[:, d, d * n_basis : (d + 1) * n_basis] = amplitude[d] * design
        operator[:, d, n_dof * n_basis + d] = r_g + r_o
    offset = (
        np.outer(r_y, boundary) + np.outer(r_z, tau * boundary_velocity) - np.outer(r_o, origin)
    )
    return operator.reshape(n_times * n_dof, -1), offset.ravel()


def _with_times(grid: np.ndarray, extra: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the sorted union of a grid and further times, and where each further time lies."""
    merged = np.union1d(grid, extra)
    return merged, np.searchsorted(merged, extra)


class ProDMP(FittedMixin, ParamsMixin):
    r"""A distribution over a discrete DMP's weights and goal, and the trajectories it gives.

    ``fit`` fits one :class:`~dmpkit.primitives.discrete.DiscreteDMP` per demonstration (the
    same hyperparameters), and takes the mean and regularised covariance of their weights and
    goals, ``theta_n = (W_n.ravel(), g_n)``
    (:func:`~dmpkit.primitives.probabilistic.weights.weight_moments`). The trajectory of any
    ``theta`` from any state is the replay operator's affine map (:func:`replay_operator`),
    so the positions' mean and covariance are exact (Li et al. 2023 [1]_):

    .. math::

        \mu_y = H \mu_\theta + b, \qquad \Sigma_y = H \Sigma_\theta H^T .

    Parameters
    ----------
    n_basis : int
        Kernels per DOF.
    formulation : {"minjerk", "hoffmann2009"}
        One whose amplitude does not depend on the goal.
    alpha_z, width_scale, ridge, hold :
        As for :class:`~dmpkit.primitives.discrete.DiscreteDMP`.
    covariance_ridge : float
        Relative ridge of the covariance of few demonstrations.

    Attributes
    ----------
    weights_ : array (D, K)
        The mean weights.
    goal_, start_, start_velocity_ : arrays (D,)
        The mean goal (part of the distribution), the demonstrations' mean start and initial
        velocity (the default boundary).
    covariance_ : array (D K + D, D K + D)
        Covariance of ``theta``.
    centres_, widths_ : arrays (K,)
    duration_ : float
    n_demos_ : int
    dof_names_ : list of str

    References
    ----------
    .. [1] Li, G., Jin, Z., Volpp, M., Otto, F., Lioutikov, R., Neumann, G. (2023). ProDMP: a
       unified perspective on dynamic and probabilistic movement primitives. IEEE Robotics and
       Automation Letters, 8(4), 2325-2332. https://doi.org/10.1109/LRA.2023.3248443
    """

    _fit_hint = "call fit(demos) first"

    def __init__(
        self,
        n_basis: int = 25,
        formulation: str = DEFAULT_FORMULATION,
        *,
        alpha_z: float = 25.0,
        width_scale: float = 0.55,
        ridge: float = 1e-10,
        hold: float = 0.3,
        covariance_ridge: float = 1e-6,
    ) -> None:
        self.n_basis = n_basis
        self.formulation = formulation
        self.alpha_z = alpha_z
        self.width_scale = width_scale
        self.ridge = ridge
        self.hold = hold
        self.covariance_ridge = covariance_ridge

    # ------------------------------------------------------------------ the DMP
    def _dmp_template(self) -> DiscreteDMP:
        form = get_formulation(self.formulation)
        if form.amplitude_scaled:
            raise ValueError(
                f"formulation must be one of {', '.join(LINEAR_FORMULATIONS)} (an amplitude "
                f"independent of the goal, so the trajectory is linear in it), got "
                f"{self.formulation!r}"
            )
        return DiscreteDMP(
            self.n_basis, self.formulation, alpha_z=self.alpha_z, width_scale=self.width_scale,
            ridge=self.ridge, hold=self.hold,
        )

    def as_dmp(self, weights=None, goal=None) -> DiscreteDMP:
        """Return the :class:`DiscreteDMP` of the mean (or of given ``weights`` and ``goal``)."""
        self.check_fitted()
        dmp = self._dmp_template()
        dmp.weights_ = np.array(self.weights_ if weights is None else weights, float)
        if dmp.weights_.shape != self.weights_.shape:
            raise ValueError(f"weights must have shape {self.weights_.shape}")
        dmp.centres_, dmp.widths_ = self.centres_.copy(), self.widths_.copy()
        dmp.start_ = self.start_.copy()
        dmp.goal_ = self.goal_.copy() if goal is None else vector(goal, "goal", self.n_dof_)
        dmp.start_velocity_ = self.start_velocity_.copy()
        dmp.duration_ = self.duration_
        dmp.dof_names_ = list(getattr(self, "dof_names_", default_dof_names(self.n_dof_)))
        dmp.forcing_weight_ = np.full(self.n_dof_, 1e-6)
        return dmp

    def fit(self, demos: Sequence[Trajectory], names: Sequence[str] | None = None) -> ProDMP:
        """Fit one DMP per demonstration and the distribution of their weights and goals."""
        demos = _as_demo_list(demos)
        fitted = [self._dmp_template().fit(demo) for demo in demos]
        samples = np.array([np.concatenate([m.weights_.ravel(), m.goal_]) for m in fitted])
        mean, cov = gauss.weight_moments(samples, self.covariance_ridge)
        first = fitted[0]
        n_dof, n_basis = first.weights_.shape
        self.centres_, self.widths_ = first.centres_.copy(), first.widths_.copy()
        self.weights_ = mean[: n_dof * n_basis].reshape(n_dof, n_basis)
        self.goal_ = mean[n_dof * n_basis :].copy()
        self.covariance_ = cov
        self.start_ = np.mean([m.start_ for m in fitted], axis=0)
        self.start_velocity_ = np.mean([m.start_velocity_ for m in fitted], axis=0)
        self.duration_ = float(np.mean([m.duration_ for m in fitted]))
        self.n_demos_ = len(demos)
        self.dof_names_ = (
            default_dof_names(n_dof) if names is None else check_dof_names(names, n_dof)
        )
        return self

    @property
    def mean_(self) -> np.ndarray:
        """The flattened mean ``theta = (W.ravel(), g)``."""
        self.check_fitted()
        return np.concatenate([self.weights_.ravel(), self.goal_])

    # ------------------------------------------------------------------ the operator
    def _boundary(self, start, start_velocity, duration):
        self.check_fitted()
        duration = self.duration_ if duration is None else positive_float(duration, "duration")
        start = self.start_.copy() if start is None else vector(start, "start", self.n_dof_)
        if start_velocity is None:
            start_velocity = self.start_velocity_ * (self.duration_ / duration)
        else:
            start_velocity = vector(start_velocity, "start_velocity", self.n_dof_)
        return start, start_velocity, duration

    def operator(
        self, times, *, start=None, start_velocity=None, duration=None, origin=None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(H, b)`` of the positions at ``times`` (increasing; ``times[0]`` the boundary).

        ``start`` and ``start_velocity`` are the state at ``times[0]``, ``origin`` the
        movement's start kept by the offset term (default ``start``).
        """
        self.check_fitted()
        times = as_float_array(times, "times", ndim=1)
        if times.size < 2 or np.any(np.diff(times) <= 0) or times[0] < 0:
            raise ValueError("times must be at least two increasing times >= 0")
        start, start_velocity, duration = self._boundary(start, start_velocity, duration)
        origin = start if origin is None else vector(origin, "origin", self.n_dof_)
        dmp = self.as_dmp()
        plan = dmp._plan()
        return replay_operator(
            plan, plan.tau_for(duration), times, start, start_velocity, origin
        )

    def _grid(self, dt, duration, t0=0.0, t_end=None) -> np.ndarray:
        self.check_fitted()
        duration = self.duration_ if duration is None else positive_float(duration, "duration")
        dt = positive_float(dt, "dt")
        end = duration if t_end is None else positive_float(t_end, "t_end")
        n = int(np.floor((end - t0) / dt + 1e-9))
        if n < 1:
            raise ValueError(f"the grid from {t0:g} s to {end:g} s holds no step of dt {dt:g} s")
        return t0 + np.arange(n + 1) * dt

    def distribution(
        self, *, dt: float = 0.001, start=None, start_velocity=None, duration=None,
        t_end=None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the times (T,), mean (T, D) and covariance (T, D, D) of the positions."""
        t = self._grid(dt, duration, t_end=t_end)
        operator, offset = self.operator(
            t, start=start, start_velocity=start_velocity, duration=duration
        )
        return (t, *self._moments(operator, offset, t.size, self.mean_, self.covariance_))

    def _moments(self, operator, offset, n_times, mean, cov):
        n_dof = self.n_dof_
        centre = (operator @ mean + offset).reshape(n_times, n_dof)
        rows = operator.reshape(n_times, n_dof, -1)
        covariance = np.einsum("tdp,pq,teq->tde", rows, cov, rows, optimize=True)
        return centre, covariance

    def sample(
        self, n_samples: int, *, dt: float = 0.001, start=None, start_velocity=None,
        duration=None, rng=None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Draw trajectories through the replay operator: times (T,), positions (N, T, D)."""
        t = self._grid(dt, duration)
        operator, offset = self.operator(
            t, start=start, start_velocity=start_velocity, duration=duration
        )
        theta = gauss.sample_weights(self.mean_, self.covariance_, n_samples, rng)
        return t, (theta @ operator.T + offset).reshape(-1, t.size, self.n_dof_)

    def sample_weights(self, n_samples: int, rng=None) -> tuple[np.ndarray, np.ndarray]:
        """Draw ``n_samples`` weights (N, D, K) and goals (N, D) from the distribution."""
        self.check_fitted()
        theta = gauss.sample_weights(self.mean_, self.covariance_, n_samples, rng)
        split = self.weights_.size
        return theta[:, :split].reshape(-1, *self.weights_.shape), theta[:, split:]

    # ------------------------------------------------------------------ conditioning
    def condition(
        self, t, y, *, noise: float = 1e-12, start=None, start_velocity=None, duration=None,
        dt: float = 0.001, window: float | None = None,
    ):
        """Return the ProDMP conditioned on positions ``y`` (V, D) at times ``t`` (V,), a report.

        The via times join the grid of ``dt`` (the operator is exact on any grid); the report
        (:class:`~dmpkit.primitives.probabilistic.weights.ConditioningReport`) gives the
        residuals at the via-points and how far the mean moved on that grid.
        """
        noise = positive_float(noise, "noise")
        t = as_float_array(t, "t", ndim=1)
        y = as_float_array(y, "y", ndim=2)
        n_dof = self.n_dof_
        if y.shape != (t.size, n_dof):
            raise ValueError(f"y must have shape ({t.size}, {n_dof}), got {y.shape}")
        if np.any(t <= 0):
            raise ValueError("t must be after the start (> 0)")
        grid = self._grid(dt, duration, t_end=max(float(t.max()), self._boundary(
            None, None, duration)[2]))
        times, where = _with_times(grid, t)
        operator, offset = self.operator(
            times, start=start, start_velocity=start_velocity, duration=duration
        )
        picks = (where[:, None] * n_dof + np.arange(n_dof)).ravel()
        rows, base = operator[picks], offset[picks]
        target = y.ravel()
        miss = target - rows @ self.mean_ - base
        mean, cov = gauss.condition(self.mean_, self.covariance_, rows, base, target, noise)
        out = copy.deepcopy(self)
        split = self.weights_.size
        out.weights_ = mean[:split].reshape(self.weights_.shape)
        out.goal_ = mean[split:]
        out.covariance_ = cov
        span = self._boundary(None, None, duration)[2]
        window = 0.1 * span if window is None else positive_float(window, "window")
        shift = ((operator @ (mean - self.mean_)).reshape(times.size, n_dof))
        report = gauss.conditioning_report(
            rows @ mean + base - target, gauss.miss_bound(self.covariance_, rows, miss, noise),
            times, shift, t, window,
        )
        return out, report

    def condition_goal(self, goal, *, noise: float = 1e-12):
        """Condition the distribution's goal on ``goal`` (D,) (observed with variance ``noise``)."""
        noise = positive_float(noise, "noise")
        goal = vector(goal, "goal", self.n_dof_)
        split = self.weights_.size
        rows = np.zeros((goal.size, self.mean_.size))
        rows[:, split:] = np.eye(goal.size)
        mean, cov = gauss.condition(
            self.mean_, self.covariance_, rows, np.zeros(goal.size), goal, noise
        )
        out = copy.deepcopy(self)
        out.weights_ = mean[:split].reshape(self.weights_.shape)
        out.goal_, out.covariance_ = mean[split:], cov
        return out

    def replan(
        self, t_now: float, position, velocity, *, dt: float = 0.001, duration=None,
        t_end=None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return times, mean and covariance from the current state at ``t_now`` onwards.

        The segment starts at ``t_now`` with the given ``position`` and ``velocity`` (D,), so
        position and velocity are continuous where it joins the movement so far; the phase and
        the offset term go on from the movement's start.
        """
        t_now = positive_float(t_now, "t_now", allow_zero=True)
        _, _, span = self._boundary(None, None, duration)
        t = self._grid(dt, duration, t0=t_now, t_end=t_end if t_end is not None else span)
        operator, offset = self.operator(
            t, start=position, start_velocity=velocity, duration=duration, origin=self.start_
        )
        return (t, *self._moments(operator, offset, t.size, self.mean_, self.covariance_))

    def rollout(
        self, *, start=None, start_velocity=None, goal=None, dt: float = 0.001, duration=None,
        t_end=None,
    ) -> Trajectory:
        """Return the mean trajectory: the mean DMP's replay, with velocities.

        With a ``goal`` (D,), that of the distribution conditioned on it (:meth:`condition_goal`).
        """
        model = self if goal is None else self.condition_goal(goal)
        start, start_velocity, duration = self._boundary(start, start_velocity, duration)
        return model.as_dmp().rollout(
            start=start, start_velocity=start_velocity, dt=dt, duration=duration, t_end=t_end
        )

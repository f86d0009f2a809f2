r"""Cost functions to improve a primitive on: the via-point task.

The via-point task is the classic benchmark of black-box optimisation of DMPs [1]_: the movement
must pass through a point it was not taught, with as little acceleration as possible. The cost
of a rollout ``y(t)`` sampled at ``N`` instants in ``D`` dimensions is

.. math::

    J = w_v \max(0, \lVert y(t_v) - v \rVert - r)
        + \frac{w_a}{N D} \sum_{n, d} \ddot y_d(t_n)^2
        + w_g \operatorname{mean}_{t_n \ge t_g} \lVert y(t_n) - g \rVert,

where ``t_v`` is the given via-point time or, without one, the instant closest to the via-point
``v``; ``r`` a radius inside which passing counts as exact; and the last term penalises being
away from the goal ``g`` after the time ``t_g``. The terms are returned as the cost's
components.

References
----------
.. [1] F. Stulp and O. Sigaud, "Robot skill learning: from reinforcement learning to evolution
   strategies," *Paladyn, Journal of Behavioral Robotics* 4(1), 2013, pp. 49-61.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dmpkit._validation import positive_float


@dataclass(frozen=True)
class ViapointTask:
    """Pass through a via-point, smoothly, and be at the goal in time.

    Parameters
    ----------
    viapoint : array (D,)
        The point to pass through.
    viapoint_time : float, optional
        When to be there; ``None`` takes the rollout's closest approach.
    viapoint_radius : float
        Distance from the via-point that counts as passing through it.
    viapoint_weight, acceleration_weight, goal_weight : float
        ``w_v``, ``w_a`` and ``w_g`` of the module docstring.
    goal : array (D,), optional
        The goal of the goal term (default: the primitive's own goal).
    goal_time : float, optional
        ``t_g``: from then on the goal term applies (default: the primitive's duration).
    duration_factor : float
        The rollout lasts this multiple of the primitive's duration.
    dt : float
        Sampling step of the rollout.

    Notes
    -----
    An instance is called as ``task(model)`` with a :class:`~dmpkit.DiscreteDMP` and returns
    the vector ``[J, via-point term, acceleration term, goal term]``; it is picklable, so it
    runs on every backend.
    """

    viapoint: tuple[float, ...]
    viapoint_time: float | None = None
    viapoint_radius: float = 0.0
    viapoint_weight: float = 1.0
    acceleration_weight: float = 1e-4
    goal_weight: float = 0.0
    goal: tuple[float, ...] | None = None
    goal_time: float | None = None
    duration_factor: float = 1.5
    dt: float = 0.005

    def __post_init__(self) -> None:
        """Check the via-point, its time and the cost weights."""
        point = np.asarray(self.viapoint, dtype=float)
        if point.ndim != 1 or point.size == 0 or not np.all(np.isfinite(point)):
            raise ValueError("viapoint must be a finite vector")
        object.__setattr__(self, "viapoint", tuple(point.tolist()))
        if self.goal is not None:
            goal = np.asarray(self.goal, dtype=float)
            if goal.shape != point.shape or not np.all(np.isfinite(goal)):
                raise ValueError(f"goal must be a finite vector of length {point.size}")
            object.__setattr__(self, "goal", tuple(goal.tolist()))
        if self.viapoint_time is not None:
            positive_float(self.viapoint_time, "viapoint_time", allow_zero=True)
        if self.goal_time is not None:
            positive_float(self.goal_time, "goal_time", allow_zero=True)
        for name in ("viapoint_radius", "viapoint_weight", "acceleration_weight", "goal_weight"):
            positive_float(getattr(self, name), name, allow_zero=True)
        positive_float(self.duration_factor, "duration_factor")
        positive_float(self.dt, "dt")

    def rollout(self, model):
        """Return the rollout the cost is computed on (``duration_factor`` times the duration)."""
        return model.rollout(dt=self.dt, t_end=self.duration_factor * model.duration_)

    def __call__(self, model) -> np.ndarray:
        """Return the cost of ``model``'s rollout: total, via-point, acceleration and goal terms."""
        traj = self.rollout(model)
        return self.cost_of(traj.t, traj.y, traj.ydd, goal=model.goal_, duration=model.duration_)

    def batch_costs(self, model, arguments: dict) -> np.ndarray:
        """Return the costs (N, 4) of N variants of ``model`` from one batched rollout.

        ``arguments`` are batched keywords of :meth:`DiscreteDMP.rollout
        <dmpkit.primitives.discrete.DiscreteDMP.rollout>` (``weights``, ``goal``, ``start``,
        each with a leading axis N, :meth:`PolicyParameters.batch_arguments
        <dmpkit.policy.parameters.PolicyParameters.batch_arguments>`); row ``n`` equals
        ``self(variant_n)`` to rounding.
        """
        batch = model.rollout(
            dt=self.dt, t_end=self.duration_factor * model.duration_, **arguments
        )
        goals = arguments.get("goal")
        return np.array([
            self.cost_of(
                batch.t, batch.y[n], batch.ydd[n],
                goal=model.goal_ if goals is None else goals[n], duration=model.duration_,
            )
            for n in range(len(batch))
        ])

    def cost_of(
        self,
        t: np.ndarray,
        y: np.ndarray,
        ydd: np.ndarray,
        *,
        goal: np.ndarray | None = None,
        duration: float | None = None,
    ) -> np.ndarray:
        """Return the cost of a sampled trajectory (times, positions, accelerations).

        Raises
        ------
        ValueError
            If the trajectory's dimension differs from the via-point's.
        """
        y = np.atleast_2d(np.asarray(y, dtype=float).T).T
        ydd = np.atleast_2d(np.asarray(ydd, dtype=float).T).T
        point = np.asarray(self.viapoint)
        if y.shape[1] != point.size:
            raise ValueError(
                f"the trajectory has {y.shape[1]} dimensions, the via-point {point.size}"
            )
        if self.viapoint_time is None:
            dist = float(np.min(np.linalg.norm(y - point, axis=1)))
        else:
            k = int(np.clip(np.searchsorted(t, self.viapoint_time), 0, len(t) - 1))
            dist = float(np.linalg.norm(y[k] - point))
        via = self.viapoint_weight * max(0.0, dist - self.viapoint_radius)
        acc = self.acceleration_weight * float(np.sum(ydd**2)) / (ydd.shape[1] * len(t))
        goal_term = 0.0
        if self.goal_weight > 0.0:
            g = np.asarray(self.goal if self.goal is not None else goal, dtype=float)
            t_g = self.goal_time if self.goal_time is not None else duration
            late = t >= (t_g if t_g is not None else t[-1])
            if np.any(late):
                goal_term = self.goal_weight * float(
                    np.mean(np.linalg.norm(y[late] - g, axis=1))
                )
        return np.array([via + acc + goal_term, via, acc, goal_term])

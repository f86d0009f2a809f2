r"""Obstacle avoidance as coupling terms of discrete and Cartesian DMPs.

A coupling term is a callable ``term(t, y, yd, tau) -> C`` of the time, the position and velocity
of the DMP (2 or 3 DOF, or the position of a pose) and its temporal scaling; ``C`` is added to
``tau dz/dt`` of the transformation system, i.e. to ``tau^2`` times the acceleration:

.. math::

    \tau \dot z = \alpha_z(\beta_z(g - y) - z) + f(s) + C(t, y, \dot y), \qquad
    \tau \dot y = z.

Both terms below use the scaled velocity ``v = tau dy/dt - tau v_o`` relative to the obstacle
(``v_o`` its velocity, zero for a static one), so they behave the same at every replay speed, and
both vanish with ``v``: at the goal the DMP's convergence is untouched.

* :class:`SteeringAngle`, Hoffmann et al. (2009) [1]_ (also Pastor et al. 2009 [2]_):
  ``C = gamma R v phi exp(-beta phi)`` with ``phi`` the angle between ``v`` and the direction
  ``o - y`` to the obstacle and ``R`` the rotation by 90 deg about ``(o - y) x v``, which turns the
  velocity away from the obstacle, the harder the more directly it points at it.
* :class:`PotentialField`, the dynamic potential field of Park et al. (2008) [3]_:
  ``U = lambda (-cos theta)^beta |v| / p`` while moving towards the obstacle (``theta`` the angle
  between ``v`` and ``y - o``, ``p`` the distance to the obstacle's surface), ``C = -grad_y U``.

Obstacles are points or spheres (:class:`Obstacle`), static or moving at a constant velocity.
:func:`rollout` replays a :class:`~dmpkit.primitives.discrete.DiscreteDMP` with terms, stepping
its runner; :meth:`CartesianDMP.rollout <dmpkit.primitives.cartesian_discrete.CartesianDMP.rollout>`
and :meth:`CartesianRunner.step <dmpkit.primitives.cartesian_runner.CartesianRunner.step>` take the
same
terms for the position of a pose. Neither term guarantees that the path stays outside the
obstacle; the benchmark (``benchmarks/bench_cartesian.py``) measures how often it does.

References
----------
.. [1] Hoffmann, H., Pastor, P., Park, D.-H., Schaal, S. (2009). Biologically-inspired dynamical
   systems for movement generation: automatic real-time goal adaptation and obstacle avoidance.
   IEEE International Conference on Robotics and Automation, 2587-2592.
.. [2] Pastor, P., Hoffmann, H., Asfour, T., Schaal, S. (2009). Learning and generalization of
   motor skills by learning from demonstration. IEEE International Conference on Robotics and
   Automation, 763-768.
.. [3] Park, D.-H., Hoffmann, H., Pastor, P., Schaal, S. (2008). Movement reproduction and
   obstacle avoidance with dynamic movement primitives and potential fields. IEEE-RAS
   International Conference on Humanoid Robots, 91-98.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dmpkit._validation import as_float_array, grid_steps, positive_float, python_steps, vector
from dmpkit.data.trajectory import Trajectory
from dmpkit.numerics.quaternion import cross

_TINY = 1e-12


@dataclass(frozen=True)
class Obstacle:
    """A point (``radius = 0``) or sphere, at ``center + velocity t``.

    Parameters
    ----------
    center : array (D,)
        Position at ``t = 0`` (D = 2 or 3).
    radius : float
    velocity : array (D,), optional
        Constant velocity (default: static).
    """

    center: np.ndarray
    radius: float = 0.0
    velocity: np.ndarray | None = None

    def __post_init__(self) -> None:
        """Check and store the centre, radius and velocity."""
        c = as_float_array(self.center, "center", ndim=1)
        if c.size not in (2, 3):
            raise ValueError(f"center must have 2 or 3 entries, got {c.size}")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "radius", positive_float(self.radius, "radius",
                                                          allow_zero=True))
        v = np.zeros(c.size) if self.velocity is None else vector(self.velocity, "velocity",
                                                                   c.size)
        object.__setattr__(self, "velocity", v)

    @property
    def n_dim(self) -> int:
        """Number of dimensions (2 or 3)."""
        return int(self.center.size)

    def center_at(self, t: float) -> np.ndarray:
        """Return the centre at time ``t`` (it moves with constant velocity)."""
        return self.center + self.velocity * t

    def distance(self, y: np.ndarray, t: float | np.ndarray = 0.0) -> np.ndarray:
        """Signed distance of the points ``y`` (..., D) from the surface (negative inside)."""
        t = np.asarray(t, float)[..., None]
        return np.linalg.norm(np.asarray(y, float) - (self.center + self.velocity * t),
                              axis=-1) - self.radius


def _as_obstacles(obstacles) -> tuple[Obstacle, ...]:
    if isinstance(obstacles, Obstacle):
        obstacles = (obstacles,)
    obstacles = tuple(obstacles)
    if not obstacles:
        raise ValueError("obstacles must hold at least one Obstacle")
    for k, o in enumerate(obstacles):
        if not isinstance(o, Obstacle):
            raise TypeError(f"obstacles[{k}] must be an Obstacle, got {type(o).__name__}")
        if o.n_dim != obstacles[0].n_dim:
            raise ValueError("obstacles must all have the same number of dimensions")
    return obstacles


class _ObstacleTerm:
    """Shared checks of the obstacle terms."""

    obstacles: tuple[Obstacle, ...]

    def _check_dimension(self, value, name: str) -> None:
        """Refuse a point of another dimension than the obstacles', naming the obstacles."""
        n = self.obstacles[0].n_dim
        size = np.size(value)
        if size != n:
            raise ValueError(
                f"obstacles are {n}-D (their center has {n} entries) but the movement's {name} "
                f"has {size} entries: use obstacles of {size} dimensions (a CartesianDMP's "
                "position is 3-D)"
            )

    def _check_state(self, y, yd):
        n = self.obstacles[0].n_dim
        self._check_dimension(y, "position y")
        return vector(y, "y", n), vector(yd, "yd", n)

    def check_goal(self, goal: np.ndarray, t: float = 0.0) -> None:
        """``ValueError`` when ``goal`` lies inside (or on) an obstacle at time ``t``."""
        self._check_dimension(goal, "goal")
        goal = vector(goal, "goal", self.obstacles[0].n_dim)
        for k, o in enumerate(self.obstacles):
            if o.distance(goal, t) <= 0.0:
                raise ValueError(
                    f"goal {goal.tolist()} lies inside obstacle {k} (centre "
                    f"{o.center_at(t).tolist()}, radius {o.radius}): it cannot be reached "
                    "while avoiding the obstacle"
                )

    def check_start(self, start: np.ndarray, t: float = 0.0) -> None:
        """``ValueError`` when ``start`` lies inside an obstacle."""
        self._check_dimension(start, "start")
        start = vector(start, "start", self.obstacles[0].n_dim)
        for k, o in enumerate(self.obstacles):
            if o.distance(start, t) < 0.0:
                raise ValueError(f"start {start.tolist()} lies inside obstacle {k}")


def _pad(v: np.ndarray) -> np.ndarray:
    return v if v.size == 3 else np.array([v[0], v[1], 0.0])


class SteeringAngle(_ObstacleTerm):
    r"""The steering-angle obstacle term of Hoffmann et al. (2009).

    .. math::

        C = \gamma\, R v\, \varphi \exp(-\beta \varphi)\, e^{-\kappa p}, \qquad
        R v = \hat a \times v, \quad \hat a = \frac{(o - y) \times v}{|(o - y) \times v|},

    with ``phi`` the angle between ``v`` and ``o - y`` and ``p`` the distance to the surface.
    Summed over the obstacles; in 2-D the rotation is in the plane.

    Parameters
    ----------
    obstacles : Obstacle or sequence of Obstacle
    gamma : float
        Gain (1000 in Hoffmann et al. 2009).
    beta : float
        Angular decay (20 / pi in Hoffmann et al. 2009).
    decay : float
        ``kappa`` (1/m): the original term (``kappa = 0``) acts at any distance; a positive
        ``kappa`` confines it to the obstacle's neighbourhood, as needed with several obstacles.
    """

    def __init__(self, obstacles, gamma: float = 1000.0, beta: float = 20.0 / np.pi,
                 decay: float = 0.0) -> None:
        self.obstacles = _as_obstacles(obstacles)
        self.gamma = positive_float(gamma, "gamma", allow_zero=True)
        self.beta = positive_float(beta, "beta", allow_zero=True)
        self.decay = positive_float(decay, "decay", allow_zero=True)

    def __call__(self, t: float, y: np.ndarray, yd: np.ndarray, tau: float = 1.0) -> np.ndarray:
        """Return the coupling term ``C`` at the state ``(y, yd)`` and time ``t``."""
        y, yd = self._check_state(y, yd)
        out = np.zeros(3)
        for o in self.obstacles:
            v = _pad(tau * (yd - o.velocity))
            to_obstacle = _pad(o.center_at(t) - y)
            axis = cross(to_obstacle, v)
            norm_axis = np.linalg.norm(axis)
            speed = np.linalg.norm(v)
            dist = np.linalg.norm(to_obstacle)
            if norm_axis <= _TINY * max(speed * dist, _TINY):
                # At rest, or moving straight at (phi = 0) or away from (phi = pi) the obstacle:
                # phi exp(-beta phi) is 0 (or e^-20 small) and the turning direction undefined.
                continue
            phi = np.arccos(np.clip(np.dot(to_obstacle, v) / (dist * speed), -1.0, 1.0))
            gain = self.gamma * phi * np.exp(-self.beta * phi)
            if self.decay:
                gain *= np.exp(-self.decay * max(dist - o.radius, 0.0))
            out += gain * cross(axis / norm_axis, v)
        return out[: self.obstacles[0].n_dim]


class PotentialField(_ObstacleTerm):
    r"""The dynamic potential field of Park et al. (2008).

    .. math::

        U = \lambda (-\cos\theta)^\beta \frac{|v|}{p} \quad (\cos\theta < 0,
        \text{ else } 0), \qquad
        C = -\nabla_y U = \lambda |v| (-\cos\theta)^{\beta - 1}
        \Big(\beta \frac{\hat v - \cos\theta\, \hat d}{|d|\, p}
        - \cos\theta \frac{\hat d}{p^2}\Big),

    with ``d = y - o``, ``cos theta = v . d / (|v| |d|)`` and ``p = |d| - radius`` the distance to
    the surface. The potential grows without bound as the surface is approached head on, and is
    zero when moving away; summed over the obstacles.

    Parameters
    ----------
    obstacles : Obstacle or sequence of Obstacle
    strength : float
        ``lambda`` (m^2 / s^2 per unit of ``tau``-scaled speed: ``C`` is in the units of
        ``tau^2`` times an acceleration).
    beta : float
        Angular exponent (> 1 keeps ``C`` continuous where ``cos theta`` crosses 0).
    """

    def __init__(self, obstacles, strength: float = 1.0, beta: float = 2.0) -> None:
        self.obstacles = _as_obstacles(obstacles)
        self.strength = positive_float(strength, "strength", allow_zero=True)
        self.beta = positive_float(beta, "beta")
        if self.beta < 1.0:
            raise ValueError(f"beta must be >= 1, got {self.beta}")

    def __call__(self, t: float, y: np.ndarray, yd: np.ndarray, tau: float = 1.0) -> np.ndarray:
        """Return the coupling term ``C`` at the state ``(y, yd)`` and time ``t``."""
        y, yd = self._check_state(y, yd)
        out = np.zeros(y.size)
        for o in self.obstacles:
            v = tau * (yd - o.velocity)
            d = y - o.center_at(t)
            speed, dist = np.linalg.norm(v), np.linalg.norm(d)
            if speed == 0.0 or dist == 0.0:
                continue
            cos = float(np.dot(v, d) / (speed * dist))
            if cos >= 0.0:
                continue
            p = max(dist - o.radius, 1e-9)
            v_hat, d_hat = v / speed, d / dist
            out += self.strength * speed * (-cos) ** (self.beta - 1.0) * (
                self.beta * (v_hat - cos * d_hat) / (dist * p) - cos * d_hat / p**2
            )
        return out


def coupling(terms: Sequence, t: float, y: np.ndarray, yd: np.ndarray, tau: float) -> np.ndarray:
    """Return the sum of the coupling ``terms`` at one state."""
    total = np.zeros(np.shape(y))
    for term in terms:
        total += term(t, y, yd, tau)
    return total


def rollout(
    dmp,
    terms: Sequence,
    *,
    start: np.ndarray | None = None,
    start_velocity: np.ndarray | None = None,
    goal: np.ndarray | None = None,
    duration: float | None = None,
    dt: float = 0.001,
    t_end: float | None = None,
) -> Trajectory:
    """Replay a fitted :class:`~dmpkit.primitives.discrete.DiscreteDMP` with coupling terms.

    The runner of :meth:`DiscreteDMP.start` is stepped by ``dt`` with the terms evaluated on the
    state at the start of each step (held over the step). Obstacle terms check first that the goal
    is outside every obstacle (``ValueError`` otherwise). ``dt`` must be at most a twentieth of
    the movement's duration (as :meth:`DiscreteDMP.rollout` requires), and the rollout at most
    :data:`~dmpkit._validation.MAX_PYTHON_STEPS` steps that fit in memory (it is stepped in
    Python); both are checked before any step is taken.

    Returns
    -------
    Trajectory
        Samples at ``k dt`` with ``y``, ``yd``, ``ydd``.
    """
    terms = tuple(terms)
    runner = dmp.start(start=start, start_velocity=start_velocity, goal=goal, duration=duration)
    for term in terms:
        if hasattr(term, "check_goal"):
            term.check_goal(runner.goal_target)
    dt = positive_float(dt, "dt")
    runner._check_step(dt)
    t_end = runner.duration if t_end is None else positive_float(t_end, "t_end")
    n_steps = grid_steps(t_end, dt, runner.n_dof, 3, "an obstacle rollout")
    python_steps(t_end / dt, f"an obstacle rollout of {t_end:g} s every {dt:g} s",
                 "use a larger dt or a shorter t_end")
    y = np.empty((n_steps + 1, runner.n_dof))
    yd, ydd = np.empty_like(y), np.empty_like(y)
    y[0], yd[0], ydd[0] = runner.y, runner.yd, runner.ydd
    for k in range(n_steps):
        c = coupling(terms, runner.t, y[k], yd[k], runner.tau) if terms else None
        y[k + 1], yd[k + 1], ydd[k + 1] = runner.step(dt, coupling=c)
    return Trajectory(np.arange(n_steps + 1) * dt, y, yd, ydd)

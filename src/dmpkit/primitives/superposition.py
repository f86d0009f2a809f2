r"""Superposition of discrete and rhythmic movement per DOF.

.. math::

    \theta = \theta_o + \theta_r

(Schaal 2006 [1]_, Section 2.1 and Fig. 1).

A discrete DMP moves the rest position ``theta_o`` while a rhythmic DMP oscillates around it; the
rhythmic part runs with baseline 0, so ``theta_r`` is the oscillation relative to the rest
position. Both run on one clock: :meth:`SuperposedRunner.step` advances each by the same ``dt``.
The rest position may be planned in an external (e.g. Cartesian) space ``x`` and mapped to joint
space by an inverse-kinematics callable ``ik(x) -> q`` supplied by the caller; the rhythmic
movement is always in joint space. Joint velocities and accelerations of the rest position are
the chain rule ``dq/dt = J dx/dt`` and ``d2q/dt2 = J d2x/dt2 + dx/dt' H dx/dt``, with the
directional derivatives of ``ik`` taken by central differences of step ``ik_step``.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dmpkit._validation import as_float_array, finite_output, positive_float, vector
from dmpkit.data.trajectory import Trajectory
from dmpkit.primitives.discrete import DiscreteDMP, DiscreteRunner
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP
from dmpkit.primitives.rhythmic_runner import RhythmicRunner


def point_to_point_dmp(n_dof: int, n_basis: int = 20) -> DiscreteDMP:
    """Return a discrete DMP for rest-position shifts.

    Fitted to a 1 s minimum-jerk movement from 0 to 1 in every DOF with the ``ijspeert2013``
    formulation, whose forcing scales with ``g - y0``, so any start and goal give a scaled
    minimum-jerk-like shift.
    """
    t = np.linspace(0.0, 1.0, 501)
    s = t
    y = 10 * s**3 - 15 * s**4 + 6 * s**5
    yd = 30 * s**2 - 60 * s**3 + 30 * s**4
    ydd = 60 * s - 180 * s**2 + 120 * s**3
    rep = np.ones(n_dof)
    dmp = DiscreteDMP(n_basis, formulation="ijspeert2013")
    return dmp.fit(t, np.outer(y, rep), np.outer(yd, rep), np.outer(ydd, rep))


def ik_derivatives(
    ik: Callable[[np.ndarray], np.ndarray],
    x: np.ndarray,
    xd: np.ndarray,
    xdd: np.ndarray,
    step: float = 1e-4,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q = ik(x)``, ``dq/dt = J xd`` and ``d2q/dt2 = J xdd + xd' H xd`` by central differences.

    The directional derivatives along ``u = xd / |xd|`` are
    ``(ik(x + h u) - ik(x - h u)) / 2h`` and ``(ik(x + h u) - 2 ik(x) + ik(x - h u)) / h^2``,
    scaled by ``|xd|`` and ``|xd|^2``; likewise along ``xdd``.

    Every value ``ik`` returns is checked: a non-finite value or a change of shape raises
    ``ValueError`` naming the rest-space point, instead of passing NaN on to a robot.
    """

    def solve(point: np.ndarray) -> np.ndarray:
        out = finite_output(ik(point), "joint position", f"ik(x) at x = {point.tolist()}")
        if out.ndim != 1 or (shape is not None and out.shape != shape):
            raise ValueError(
                f"ik(x) must return a 1-D array of the same length for every x, got shape "
                f"{out.shape} at x = {point.tolist()}"
            )
        return out

    shape = None
    q = solve(x)
    shape = q.shape
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    speed = float(np.linalg.norm(xd))
    if speed > 0:
        u = xd / speed * step
        plus, minus = solve(x + u), solve(x - u)
        qd = (plus - minus) / (2 * step) * speed
        qdd = (plus - 2 * q + minus) / step**2 * speed**2
    acc = float(np.linalg.norm(xdd))
    if acc > 0:
        u = xdd / acc * step
        qdd = qdd + (solve(x + u) - solve(x - u)) / (2 * step) * acc
    return q, qd, qdd


class Superposition:
    """A rhythmic DMP around a rest position moved by a discrete DMP.

    Per DOF ``theta = theta_o + theta_r`` (Schaal 2006, Section 2.1).

    Parameters
    ----------
    rhythmic : RhythmicDMP
        Fitted; it runs with baseline 0 (its learned baseline is the default rest position).
    discrete : DiscreteDMP, optional
        Fitted, with as many DOF as the rest space; moves the rest position. Default
        :func:`point_to_point_dmp`.
    ik : callable, optional
        ``ik(x) -> q``: rest positions given in an external space are mapped to the rhythmic DMP's
        joint space. Without it the rest position is in joint space.
    ik_step : float
        Finite-difference step of the IK derivatives (units of ``x``).
    """

    def __init__(
        self,
        rhythmic: RhythmicDMP,
        discrete: DiscreteDMP | None = None,
        *,
        ik: Callable[[np.ndarray], np.ndarray] | None = None,
        ik_step: float = 1e-4,
    ) -> None:
        if not isinstance(rhythmic, RhythmicDMP):
            raise TypeError(f"rhythmic must be a RhythmicDMP, got {type(rhythmic).__name__}")
        rhythmic.check_fitted()
        if discrete is not None and not isinstance(discrete, DiscreteDMP):
            raise TypeError(f"discrete must be a DiscreteDMP, got {type(discrete).__name__}")
        if ik is not None and not callable(ik):
            raise TypeError("ik must be callable, ik(x) -> q")
        self.rhythmic = rhythmic
        self.discrete = discrete
        self.ik = ik
        self.ik_step = positive_float(ik_step, "ik_step")

    @property
    def n_dof(self) -> int:
        """Joint-space DOF (those of the rhythmic DMP)."""
        return self.rhythmic.n_dof_

    def _discrete_for(self, n_rest: int) -> DiscreteDMP:
        if self.discrete is None:
            self.discrete = point_to_point_dmp(n_rest)
        if self.discrete.n_dof_ != n_rest:
            raise ValueError(
                f"discrete has {self.discrete.n_dof_} DOF but the rest position has {n_rest}"
            )
        return self.discrete

    def _rest(self, rest) -> np.ndarray:
        if rest is None:
            if self.ik is not None:
                raise ValueError("rest is required when an ik function is given")
            return self.rhythmic.baseline_.copy()
        arr = np.atleast_1d(as_float_array(rest, "rest", ndim=(0, 1)))
        return vector(arr, "rest", self.n_dof if self.ik is None else arr.size).copy()

    def joint_rest(self, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray):
        """Joint-space rest position, velocity and acceleration of a rest-space state."""
        if self.ik is None:
            return x.copy(), xd.copy(), xdd.copy()
        q, qd, qdd = ik_derivatives(self.ik, x, xd, xdd, self.ik_step)
        if q.shape != (self.n_dof,):
            raise ValueError(f"ik must return {self.n_dof} joint values, got shape {q.shape}")
        return q, qd, qdd

    def start(self, rest: np.ndarray | None = None, **rhythmic_args) -> SuperposedRunner:
        """Return a :class:`SuperposedRunner` at rest position ``rest`` (rest space), oscillating.

        ``rhythmic_args`` go to :meth:`RhythmicDMP.start` (period, frequency, amplitude, phase,
        phase_offsets); the oscillation starts on its limit cycle around baseline 0.
        """
        if "baseline" in rhythmic_args:
            raise ValueError("baseline is the rest position in a Superposition; pass rest")
        rest = self._rest(rest)
        runner = self.rhythmic.start(baseline=np.zeros(self.n_dof), **rhythmic_args)
        return SuperposedRunner(self, runner, rest)

    def rollout(
        self,
        rest: np.ndarray | None = None,
        *,
        rest_goal: np.ndarray | None = None,
        shift_time: float = 0.0,
        shift_duration: float | None = None,
        t_end: float | None = None,
        dt: float = 0.001,
        **rhythmic_args,
    ) -> Trajectory:
        """Oscillate around ``rest`` and shift the rest position to ``rest_goal``.

        The shift starts at ``shift_time`` and lasts ``shift_duration`` (default the discrete DMP's
        duration). Equal, to rounding, to stepping :meth:`start`'s runner and calling ``shift_rest``
        at the step nearest ``shift_time``; computed with the vectorised rollouts of both
        primitives.
        """
        if "baseline" in rhythmic_args:
            raise ValueError("baseline is the rest position in a Superposition; pass rest")
        rest = self._rest(rest)
        dt = positive_float(dt, "dt")
        osc = self.rhythmic.rollout(
            baseline=np.zeros(self.n_dof), t_end=t_end, dt=dt, **rhythmic_args
        )
        n = osc.n_samples
        x = np.tile(rest, (n, 1))
        xd = np.zeros_like(x)
        xdd = np.zeros_like(x)
        if rest_goal is not None:
            goal = vector(rest_goal, "rest_goal", rest.size)
            shift_time = positive_float(shift_time, "shift_time", allow_zero=True)
            k0 = round(shift_time / dt)
            if k0 < n - 1:
                disc = self._discrete_for(rest.size)
                move = disc.rollout(
                    start=rest,
                    start_velocity=np.zeros(rest.size),
                    goal=goal,
                    duration=shift_duration,
                    dt=dt,
                    t_end=(n - 1 - k0) * dt,
                )
                m = min(move.n_samples, n - k0)
                x[k0 : k0 + m], xd[k0 : k0 + m], xdd[k0 : k0 + m] = (
                    move.y[:m],
                    move.yd[:m],
                    move.ydd[:m],
                )
        q = np.empty((n, self.n_dof))
        qd = np.empty_like(q)
        qdd = np.empty_like(q)
        for k in range(n):
            q[k], qd[k], qdd[k] = self.joint_rest(x[k], xd[k], xdd[k])
        return Trajectory(osc.t, q + osc.y, qd + osc.yd, qdd + osc.ydd)


class SuperposedRunner:
    """A superposed movement in progress.

    The rhythmic runner and the rest position's discrete runner advanced on one clock by
    :meth:`step`.

    Accepted ranges: those of both runners (a step that suits the rhythmic one and the rest's
    discrete one, see :meth:`step`; states and coupling terms of magnitude at most ``1e100``);
    anything outside is refused with a ``ValueError`` before either runner steps, and within,
    every returned value is finite. The arrays returned are copies.

    Attributes
    ----------
    rhythmic : RhythmicRunner
        Modulate the oscillation through it (frequency, amplitude; its baseline stays 0).
    discrete : DiscreteRunner or None
        The current rest-position movement, if any.
    t, y, yd, ydd, phase
        Time, the superposed joint-space plan (read-only) and the rhythmic phase, as other
        runners have.
    """

    def __init__(self, model: Superposition, rhythmic: RhythmicRunner, rest: np.ndarray) -> None:
        self.model = model
        self.rhythmic = rhythmic
        self.discrete: DiscreteRunner | None = None
        self.rest = rest.copy()
        self.rest_velocity = np.zeros_like(rest)
        self.rest_acceleration = np.zeros_like(rest)
        self.t = 0.0
        self._combine()

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom."""
        return self.model.n_dof

    @property
    def y(self) -> np.ndarray:
        """The superposed desired position ``theta_o + theta_r`` (read-only, a copy)."""
        return self._y.copy()

    @property
    def yd(self) -> np.ndarray:
        """The superposed desired velocity (read-only, a copy)."""
        return self._yd.copy()

    @property
    def ydd(self) -> np.ndarray:
        """The superposed desired acceleration (read-only, a copy)."""
        return self._ydd.copy()

    @property
    def phase(self) -> float:
        """The rhythmic phase, wrapped to ``[0, 2 pi)``."""
        return self.rhythmic.phase

    @property
    def total_phase(self) -> float:
        """The unwrapped rhythmic phase."""
        return self.rhythmic.total_phase

    def _combine(self) -> None:
        q, qd, qdd = self.model.joint_rest(self.rest, self.rest_velocity, self.rest_acceleration)
        self.rest_joint = q
        self._y = q + self.rhythmic.y
        self._yd = qd + self.rhythmic.yd
        self._ydd = qdd + self.rhythmic.ydd

    def shift_rest(self, goal: np.ndarray, duration: float | None = None) -> DiscreteRunner:
        """Start moving the rest position to ``goal`` (rest space).

        The move starts from the rest position's current position and velocity, so the plan's
        position and velocity stay continuous (also mid-shift).
        """
        goal = vector(goal, "goal", self.rest.size)
        disc = self.model._discrete_for(self.rest.size)
        self.discrete = disc.start(
            start=self.rest, start_velocity=self.rest_velocity, goal=goal, duration=duration
        )
        return self.discrete

    def step(
        self, dt: float, *, coupling: np.ndarray | None = None, phase_coupling: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance both primitives by ``dt``; returns the superposed ``(y, yd, ydd)``.

        ``coupling`` and ``phase_coupling`` go to the rhythmic runner. ``dt`` must suit both
        runners (:class:`~dmpkit.primitives.rhythmic_runner.RhythmicRunner` and, while the rest
        moves, :class:`~dmpkit.primitives.discrete.DiscreteRunner`); it is checked against both
        before
        either steps.
        """
        dt = positive_float(dt, "dt")
        self.rhythmic._check_step(dt)
        if self.discrete is not None:
            self.discrete._check_step(dt)
        self.rhythmic.step(dt, coupling=coupling, phase_coupling=phase_coupling)
        if self.discrete is not None:
            self.rest, self.rest_velocity, self.rest_acceleration = self.discrete.step(dt)
        self.t += dt
        self._combine()
        return self.y.copy(), self.yd.copy(), self.ydd.copy()

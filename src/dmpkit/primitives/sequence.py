r"""Sequencing of point-to-point movements: discrete DMPs run one after another.

Schaal (2006) [1]_ builds the robot's skills from point-to-point movements run in sequence. A
:class:`Sequence` is a list of :class:`Segment` (a fitted :class:`~dmpkit.DiscreteDMP`, a goal and a
duration), e.g. reaches through several targets or the legs of a pick-and-place. Each primitive
starts (as a DMP may, from any state [2]_) from the *current state* of the sequence (position and
velocity) at its start time, so the movement never jumps, and it starts either when the previous one
ends (``overlap = 0``: the target is reached, then left) or ``overlap`` seconds before (the previous
target becomes a via-point).

The acceleration of a freshly started DMP is fixed by its own dynamics, not by the previous
movement, so a plain switch is continuous in position and velocity only. To make the
acceleration continuous too, the mismatch ``Delta a = ydd_old(t_j) - ydd_new(0)`` at the join
``t_j`` is added to the new primitive's output as a transient that dies out over ``blend``
seconds:

.. math::

    e(t) = \tfrac12 \Delta a\, \delta^2 (1 - u)^3, \qquad
    \delta = t - t_j, \quad u = \delta / \mathrm{blend},

    \ddot e = \Delta a \left[(1 - u)^3 - 6 u (1 - u)^2 + 3 u^2 (1 - u)\right].

At ``u = 0``, ``e = de/dt = 0`` and ``d^2e/dt^2 = Delta a``, so position, velocity and
acceleration continue those of the old movement; at ``u = 1`` the transient and its first two
derivatives vanish, so the sequence joins the new primitive smoothly. The transient is at most
about ``Delta a blend^2 / 58`` in position, and the new DMP itself is untouched (it has started from
the sequence's position and velocity and runs to its goal).

The :class:`SequenceRunner` has the shape of every other runner (``step(dt) -> (y, yd, ydd)``
and ``y``, ``yd``, ``ydd`` attributes), so it drives a robot through
:class:`dmpkit.robot.ExecutionLoop` like a single primitive.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280 (sequencing of point-to-point movements among the robot's skills).
.. [2] A. J. Ijspeert, J. Nakanishi, H. Hoffmann, P. Pastor and S. Schaal, "Dynamical movement
   primitives: learning attractor models for motor behaviors," *Neural Computation* 25, 2013,
   pp. 328-373 (starting a DMP from an arbitrary state).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from dmpkit._validation import (
    MIN_STEPS_PER_DURATION,
    grid_steps,
    positive_float,
    python_steps,
    state_vector,
)
from dmpkit.data.trajectory import Trajectory
from dmpkit.primitives.discrete import DiscreteDMP, DiscreteRunner


@dataclass(frozen=True)
class Segment:
    """One primitive of a sequence.

    Attributes
    ----------
    dmp : DiscreteDMP
        A fitted discrete DMP (several segments may share one).
    goal : array (D,)
        Where this movement goes.
    duration : float, optional
        Its duration (default the DMP's demonstrated duration).
    """

    dmp: DiscreteDMP
    goal: np.ndarray
    duration: float | None = None


def acceleration_transient(
    delta: np.ndarray, elapsed: float, blend: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Return the transient that carries an acceleration mismatch over a join.

    ``e(t) = Delta a delta^2 (1 - u)^3 / 2`` with its first two time derivatives (zero for
    ``u = elapsed / blend >= 1``).

    .. math::

        \dot e = \Delta a\, \delta (1 - u)^2 \left(1 - \tfrac52 u\right), \qquad
        \ddot e = \Delta a \left[(1 - u)^3 - 6 u (1 - u)^2 + 3 u^2 (1 - u)\right]
    """
    zero = np.zeros_like(delta)
    if blend <= 0.0 or elapsed >= blend:
        return zero, zero.copy(), zero.copy()
    u = elapsed / blend
    v = 1.0 - u
    return (
        0.5 * delta * elapsed**2 * v**3,
        delta * elapsed * v**2 * (1.0 - 2.5 * u),
        delta * (v**3 - 6.0 * u * v**2 + 3.0 * u**2 * v),
    )


class Sequence:
    """Discrete DMPs executed one after another, each from the state the last one left.

    Parameters
    ----------
    segments : iterable of Segment
        The movements, in order (at least one).
    overlap : float
        Seconds before the end of each movement at which the next one starts (0: when it ends;
        the target is reached first).
    blend : float
        Length (s) of the transient that carries the acceleration over each join. With
        ``blend = 0`` the primitives are switched: position and velocity stay continuous, the
        acceleration jumps to the new primitive's initial value.

    Notes
    -----
    Movement ``i + 1`` starts at ``t_{i+1} = t_i + T_i - overlap`` (``t_0 = 0``), so the
    sequence lasts ``sum T_i - (n - 1) overlap``; afterwards the last primitive holds its goal.
    Each transient must end before the following movement starts.
    """

    def __init__(
        self, segments: Iterable[Segment], *, overlap: float = 0.0, blend: float = 0.1
    ) -> None:
        self.segments = list(segments)
        self.overlap = overlap
        self.blend = blend

    def _plan(self) -> tuple[list[Segment], np.ndarray, float, float]:
        """Return the validated segments, their start times, overlap and blend."""
        if not self.segments:
            raise ValueError("segments must hold at least one Segment")
        overlap = positive_float(self.overlap, "overlap", allow_zero=True)
        blend = positive_float(self.blend, "blend", allow_zero=True)
        resolved = []
        n_dof = None
        for i, seg in enumerate(self.segments):
            if not isinstance(seg, Segment):
                raise TypeError(f"segments[{i}] must be a Segment, got {type(seg).__name__}")
            if not isinstance(seg.dmp, DiscreteDMP):
                raise TypeError(f"segments[{i}].dmp must be a DiscreteDMP")
            if not hasattr(seg.dmp, "weights_"):
                raise ValueError(f"segments[{i}].dmp is not fitted: call fit first")
            n_dof = seg.dmp.n_dof_ if n_dof is None else n_dof
            if seg.dmp.n_dof_ != n_dof:
                raise ValueError(
                    f"segments[{i}].dmp has {seg.dmp.n_dof_} DOF, the first segment {n_dof}"
                )
            goal = state_vector(seg.goal, f"segments[{i}].goal", n_dof)
            duration = (
                seg.dmp.duration_
                if seg.duration is None
                else positive_float(seg.duration, f"segments[{i}].duration")
            )
            resolved.append(Segment(seg.dmp, goal, duration))
        durations = np.array([s.duration for s in resolved])
        if len(resolved) > 1 and overlap >= durations[:-1].min():
            raise ValueError(
                f"overlap ({overlap} s) must be shorter than every movement but the last "
                f"(shortest {durations[:-1].min():g} s)"
            )
        starts = np.concatenate([[0.0], np.cumsum(durations[:-1] - overlap)])
        if len(resolved) > 2 and blend > np.min(np.diff(starts[1:])):
            raise ValueError(
                f"blend ({blend} s) must end before the next movement starts (at most "
                f"{np.min(np.diff(starts[1:])):g} s here)"
            )
        return resolved, starts, overlap, blend

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom."""
        return self._plan()[0][0].dmp.n_dof_

    @property
    def start_times(self) -> np.ndarray:
        """When each movement starts (s from the sequence's start)."""
        return self._plan()[1]

    @property
    def duration(self) -> float:
        """Nominal end of the last movement."""
        segments, starts, _, _ = self._plan()
        return float(starts[-1] + segments[-1].duration)

    def start(
        self, start: np.ndarray, start_velocity: np.ndarray | None = None
    ) -> SequenceRunner:
        """Return a :class:`SequenceRunner` at ``t = 0`` from ``start`` (and ``start_velocity``)."""
        segments, starts, _, blend = self._plan()
        n = segments[0].dmp.n_dof_
        y0 = state_vector(start, "start", n)
        yd0 = (
            np.zeros(n)
            if start_velocity is None
            else state_vector(start_velocity, "start_velocity", n)
        )
        return SequenceRunner(segments, starts, blend, y0, yd0)

    def rollout(
        self,
        start: np.ndarray,
        start_velocity: np.ndarray | None = None,
        *,
        dt: float = 0.001,
        t_end: float | None = None,
    ) -> Trajectory:
        """Step a runner from ``start`` to ``t_end`` (default: the nominal end) by ``dt``.

        ``dt`` must be at most a twentieth of every movement's duration (as
        :meth:`DiscreteDMP.rollout` requires), and the rollout at most
        :data:`~dmpkit._validation.MAX_PYTHON_STEPS` steps (it is stepped in Python, about 20
        microseconds a step) that fit in memory; both are checked before any step is taken.
        """
        dt = positive_float(dt, "dt")
        segments, _, _, _ = self._plan()
        shortest = min(seg.duration for seg in segments)
        if shortest < MIN_STEPS_PER_DURATION * dt:
            raise ValueError(
                f"dt ({dt:g} s) must be at most a twentieth of every movement's duration "
                f"(the shortest is {shortest:g} s): at most {shortest / MIN_STEPS_PER_DURATION:g}"
            )
        t_end = self.duration if t_end is None else positive_float(t_end, "t_end")
        # Each sample is held as three small arrays in a list: about 40 floats' worth of memory.
        n_steps = grid_steps(t_end, dt, segments[0].dmp.n_dof_, 40, "a sequence rollout")
        python_steps(t_end / dt, f"a sequence rollout of {t_end:g} s every {dt:g} s",
                     "use a larger dt or a shorter t_end")
        if n_steps < 2:
            raise ValueError(
                f"t_end ({t_end:g} s) must span at least two steps of dt ({dt:g} s)"
            )
        runner = self.start(start, start_velocity)
        rows = [(runner.y, runner.yd, runner.ydd)]
        rows += [runner.step(dt) for _ in range(n_steps)]
        y, yd, ydd = (np.array(col) for col in zip(*rows, strict=True))
        return Trajectory(np.arange(n_steps + 1) * dt, y, yd, ydd)


class SequenceRunner:
    """A :class:`Sequence` in progress, advanced by :meth:`step`.

    Accepted ranges: those of the :class:`~dmpkit.primitives.discrete.DiscreteRunner` that runs
    (a step of at most a twentieth of its movement's duration; a start, goals and velocities of
    magnitude at most ``1e100``); anything outside is refused with a ``ValueError``, and within,
    every returned value is finite. The arrays returned are copies.

    Attributes
    ----------
    t : float
        Time since the start (s).
    index : int
        The movement that runs.
    join_times : list of float
        When each movement after the first actually started (the first step at or after its
        nominal start time).
    acceleration_mismatch : list of arrays (D,)
        ``Delta a`` at each join: the acceleration the transient carried over.
    y, yd, ydd : arrays (D,)
        Current desired state (read-only).
    """

    def __init__(
        self,
        segments: list[Segment],
        starts: np.ndarray,
        blend: float,
        y: np.ndarray,
        yd: np.ndarray,
    ) -> None:
        self._segments = segments
        self._starts = starts
        self._blend = blend
        self.t = 0.0
        self.index = 0
        self.join_times: list[float] = []
        self.acceleration_mismatch: list[np.ndarray] = []
        self._current = self._launch(0, y, yd)
        self._delta: np.ndarray | None = None
        self._y, self._yd = y.copy(), self._current.yd.copy()
        self._ydd = self._current.ydd.copy()

    @property
    def y(self) -> np.ndarray:
        """Current desired position (D,), a copy."""
        return self._y.copy()

    @property
    def yd(self) -> np.ndarray:
        """Current desired velocity (D,), a copy."""
        return self._yd.copy()

    @property
    def ydd(self) -> np.ndarray:
        """Current desired acceleration (D,), a copy."""
        return self._ydd.copy()

    def _launch(self, i: int, y: np.ndarray, yd: np.ndarray) -> DiscreteRunner:
        seg = self._segments[i]
        return seg.dmp.start(start=y, start_velocity=yd, goal=seg.goal, duration=seg.duration)

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom."""
        return int(self._y.size)

    @property
    def goal(self) -> np.ndarray:
        """Goal of the movement that runs."""
        return self._segments[self.index].goal.copy()

    @property
    def blending(self) -> bool:
        """Whether an acceleration transient is under way."""
        return self._delta is not None

    def step(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance by ``dt`` and return the desired ``(y, yd, ydd)``.

        A movement whose start time has come is started first, from the current ``(y, yd)``.
        ``dt`` must suit the movement that runs (at most a twentieth of its duration, see
        :class:`~dmpkit.primitives.discrete.DiscreteRunner`); a refused step leaves the runner
        as it was.
        """
        dt = positive_float(dt, "dt")
        nxt = self.index + 1
        current = self._current
        joined = None
        if nxt < len(self._segments) and self.t >= self._starts[nxt] - 1e-9 * max(dt, 1.0):
            if self._delta is not None:
                raise RuntimeError("a transient outlasted the movement after it")
            current = self._launch(nxt, self._y, self._yd)
            joined = self._ydd - current.ydd
        y, yd, ydd = (np.array(v, dtype=float) for v in current.step(dt))
        if joined is not None:
            # The step was taken: the join is committed.
            self.index = nxt
            self.join_times.append(self.t)
            self.acceleration_mismatch.append(joined)
            if self._blend > 0.0:
                self._delta = joined
            self._current = current
        self.t += dt
        if self._delta is not None:
            elapsed = self.t - self.join_times[-1]
            e, ed, edd = acceleration_transient(self._delta, elapsed, self._blend)
            y, yd, ydd = y + e, yd + ed, ydd + edd
            if elapsed >= self._blend:
                self._delta = None
        self._y, self._yd, self._ydd = y, yd, ydd
        return y.copy(), yd.copy(), ydd.copy()

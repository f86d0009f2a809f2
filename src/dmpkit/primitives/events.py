"""Events: act on a running primitive when a condition on its state holds.

The drumming robot of Schaal (2006) [1]_, Section 2.2, starts the discrete movement of the left arm
towards the cymbal at the velocity zero crossing of the left drumstick at impact. Here a
condition is a callable ``condition(before, after) -> bool`` on two :class:`Snapshot` of a
runner, taken before and after one step, so crossings are detected within the step in which they
happen; an :class:`EventRunner` wraps any runner (anything with ``step(dt, ...)``, ``t``, ``y``,
``yd``, and optionally ``phase`` / ``total_phase``) and calls the action, ``action(runner)``, right
after that step. The action therefore takes effect from the next step on, a latency of at most
one step, as on a robot. Actions that start movements from the current state (e.g.
:meth:`~dmpkit.primitives.superposition.SuperposedRunner.shift_rest`) keep position and velocity
continuous.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dmpkit._validation import choice, positive_float

TWO_PI = 2.0 * np.pi
DIRECTIONS = ("any", "rising", "falling")


@dataclass(frozen=True)
class Snapshot:
    """The state of a runner at one instant."""

    t: float
    y: np.ndarray
    yd: np.ndarray
    phase: float | None

    @classmethod
    def of(cls, runner: Any) -> Snapshot:
        """Take the snapshot of ``runner`` now (with its total phase, else its phase, if any)."""
        phase = getattr(runner, "total_phase", getattr(runner, "phase", None))
        return cls(
            float(runner.t),
            np.array(runner.y, float),
            np.array(runner.yd, float),
            None if phase is None else float(phase),
        )


@dataclass(frozen=True)
class VelocityZeroCrossing:
    """The velocity of DOF ``dof`` changes sign during the step.

    ``direction``: ``"rising"`` (from negative to non-negative: the bottom of a stroke, a drum
    impact), ``"falling"`` (from positive to non-positive: the top), or ``"any"``.
    """

    dof: int
    direction: str = "any"

    def __post_init__(self) -> None:
        """Check the DOF index and the direction."""
        if isinstance(self.dof, bool) or not isinstance(self.dof, (int, np.integer)):
            raise TypeError(f"dof must be an integer, got {type(self.dof).__name__}")
        if self.dof < 0:
            raise ValueError(f"dof must be >= 0, got {self.dof}")
        choice(self.direction, "direction", DIRECTIONS)

    def check_dof(self, n_dof: int) -> None:
        """Refuse a DOF index that a runner of ``n_dof`` DOF does not have."""
        if self.dof >= n_dof:
            raise ValueError(
                f"dof ({self.dof}) must be less than the runner's number of DOF ({n_dof})"
            )

    def __call__(self, before: Snapshot, after: Snapshot) -> bool:
        """Return whether the velocity of the DOF crossed zero in the given direction."""
        self.check_dof(after.yd.size)
        v0, v1 = before.yd[self.dof], after.yd[self.dof]
        rising = v0 < 0 <= v1
        falling = v0 > 0 >= v1
        if self.direction == "rising":
            return bool(rising)
        if self.direction == "falling":
            return bool(falling)
        return bool(rising or falling)


def _finite(value, name: str) -> float:
    """Return a finite real threshold: a NaN or infinite one would never be reached, silently."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    out = float(value)
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite (the event would never fire), got {out}")
    return out


@dataclass(frozen=True)
class PhaseReached:
    """The (unwrapped) phase passes ``phase + 2 pi k`` for some integer ``k`` during the step."""

    phase: float

    def __post_init__(self) -> None:
        """Check that the phase is finite."""
        object.__setattr__(self, "phase", _finite(self.phase, "phase"))

    def __call__(self, before: Snapshot, after: Snapshot) -> bool:
        """Return whether the unwrapped phase passed ``phase + 2 pi k`` during the step."""
        if before.phase is None or after.phase is None:
            raise ValueError("PhaseReached needs a runner with a phase")
        k0 = np.floor((before.phase - self.phase) / TWO_PI)
        k1 = np.floor((after.phase - self.phase) / TWO_PI)
        return bool(k1 > k0)


@dataclass(frozen=True)
class TimeReached:
    """The runner's time passes ``time`` during the step."""

    time: float

    def __post_init__(self) -> None:
        """Check that the time is finite."""
        object.__setattr__(self, "time", _finite(self.time, "time"))

    def __call__(self, before: Snapshot, after: Snapshot) -> bool:
        """Return whether the step passed ``time``."""
        return before.t < self.time <= after.t


@dataclass
class Event:
    """A condition, the action it triggers and a record of when it fired."""

    condition: Callable[[Snapshot, Snapshot], bool]
    action: Callable[[Any], Any]
    once: bool = False
    name: str = ""
    times: list[float] = field(default_factory=list)

    @property
    def active(self) -> bool:
        """Whether the event may still fire (not a ``once`` event that has fired)."""
        return not (self.once and self.times)


_RUNNER_STATE = frozenset({"y", "yd", "ydd", "z"})
"""Names of a runner's state, which an :class:`EventRunner` forwards but never shadows."""


class EventRunner:
    """Wrap a runner and fire events after each step.

    Parameters
    ----------
    runner
        Any runner of dmpkit (``step(dt, ...) -> (y, yd, ydd)`` with ``t``, ``y``, ``yd``).

    Attributes of the wrapped runner (``t``, ``y``, ``phase``, setters ...) are reachable through
    this object. It accepts the steps, states and parameters the wrapped runner accepts (and
    refuses the others with the runner's ``ValueError``). A wrapper is copied and pickled with
    its runner and events (an event's action must be picklable for ``pickle``).
    """

    def __init__(self, runner: Any) -> None:
        self.runner = runner
        self.events: list[Event] = []
        self.log: list[tuple[float, str]] = []

    def __getattr__(self, name: str) -> Any:
        """Reach the wrapped runner's attributes.

        Never for special names or before the wrapper holds its runner (as while ``pickle`` and
        ``copy`` rebuild one): those are the wrapper's own, and missing.
        """
        runner = self.__dict__.get("runner")
        if runner is None or (name.startswith("__") and name.endswith("__")):
            raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")
        return getattr(runner, name)

    def __setattr__(self, name: str, value: Any) -> None:
        """Keep the wrapper's own attributes; the runner's state is the runner's to set.

        Assigning the state (``y``, ``yd``, ``ydd``, ``z``) would only shadow the runner's on
        this wrapper, so it is refused with the method that changes it.
        """
        if name in _RUNNER_STATE:
            raise AttributeError(
                f"EventRunner.{name} is the wrapped runner's read-only state; "
                "use set_state(y, yd) to change it"
            )
        object.__setattr__(self, name, value)

    def on(
        self,
        condition: Callable[[Snapshot, Snapshot], bool],
        action: Callable[[Any], Any],
        *,
        once: bool = False,
        name: str = "",
    ) -> Event:
        """Register ``action(runner)`` to run after every step in which ``condition`` holds.

        With ``once``, only the first time.
        """
        if not callable(condition):
            raise TypeError("condition must be callable, condition(before, after) -> bool")
        if not callable(action):
            raise TypeError("action must be callable, action(runner)")
        if isinstance(condition, VelocityZeroCrossing):
            n_dof = getattr(self.runner, "n_dof", None)
            if n_dof is None:
                n_dof = np.asarray(self.runner.yd).size
            condition.check_dof(int(n_dof))
        event = Event(condition, action, bool(once), name or type(condition).__name__)
        self.events.append(event)
        return event

    def step(self, dt: float, **kwargs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Step the runner by ``dt`` (keyword arguments are passed on), then fire events."""
        positive_float(dt, "dt")
        before = Snapshot.of(self.runner)
        out = self.runner.step(dt, **kwargs)
        after = Snapshot.of(self.runner)
        for event in self.events:
            if event.active and event.condition(before, after):
                event.times.append(after.t)
                self.log.append((after.t, event.name))
                event.action(self.runner)
        return out

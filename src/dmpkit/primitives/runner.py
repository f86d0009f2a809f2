"""The shape every runner has: the protocols the robot loop and user code bind to.

A *runner* is a movement primitive in progress (``DiscreteDMP(...).fit(...).start()`` gives
one): :meth:`Runner.step` advances it by ``dt`` seconds and returns its new desired position,
velocity and acceleration, which it also keeps as the read-only state ``y``, ``yd``, ``ydd`` at
time ``t``. The discrete and rhythmic runners, their superposition (Schaal 2006 [1]_, Section
2.1), sequences and runners with events all have this shape, and so has any user object with
these members: :class:`Runner` is a :class:`typing.Protocol`, checked structurally, and
``isinstance(obj, Runner)`` tells whether an object has the members (not their signatures).

The Cartesian runners step a pose, not joint positions: they satisfy :class:`PoseRunner`.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["PoseRunner", "Runner"]


@runtime_checkable
class Runner(Protocol):
    """A primitive in progress in joint (or any vector) space, advanced by :meth:`step`.

    Attributes
    ----------
    t : float
        Time (s) since the runner started.
    y, yd, ydd : arrays (D,)
        Desired position, velocity and acceleration at ``t``.
    """

    @property
    def t(self) -> float:
        """Time (s) since the runner started."""
        ...

    @property
    def y(self) -> np.ndarray:
        """Desired position (D,) at :attr:`t`."""
        ...

    @property
    def yd(self) -> np.ndarray:
        """Desired velocity (D,) at :attr:`t`."""
        ...

    @property
    def ydd(self) -> np.ndarray:
        """Desired acceleration (D,) at :attr:`t`."""
        ...

    def step(
        self, dt: float, *args: Any, **kwargs: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance by ``dt`` seconds and return ``(y, yd, ydd)`` there.

        Keyword arguments (coupling terms, a new goal's filter, ...) are the runner's own.
        """
        ...


@runtime_checkable
class PoseRunner(Protocol):
    """A primitive in progress in Cartesian space (a position and an orientation).

    Attributes
    ----------
    state : CartesianState
        The desired pose and its rates now.
    """

    @property
    def state(self) -> Any:
        """The desired pose and its rates (a ``CartesianState``)."""
        ...

    def step(self, dt: float, *args: Any, **kwargs: Any) -> Any:
        """Advance by ``dt`` seconds and return the new :attr:`state`."""
        ...

r"""Which runner drives which joints: the bindings of an execution loop and their desired state.

A *runner* (the protocol :class:`~dmpkit.primitives.runner.Runner`) is bound to a set of the
controller's joints. At every controller tick each binding steps its runner by the controller
period, and the outputs of all runners bound to a joint are added: the superposition

.. math::

    \theta_d = \theta_o + \theta_r

of a discrete and a rhythmic primitive (Schaal 2006 [1]_, Section 2.1). A joint no runner drives
holds the posture it last had. :class:`Bindings` keeps the bindings, the held posture and the
desired state; :class:`TrajectoryRunner` replays a recorded trajectory as a runner.

References
----------
.. [1] Schaal, S. (2006). Dynamic movement primitives - a framework for motor control in humans
   and humanoid robotics. In H. Kimura, K. Tsuchiya, A. Ishiguro, H. Witte (Eds.), Adaptive
   Motion of Animals and Machines (pp. 261-280). Springer, Tokyo.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dmpkit._validation import positive_float
from dmpkit.data.trajectory import Trajectory
from dmpkit.primitives.runner import Runner
from dmpkit.robot.control import JointMap

__all__ = ["Binding", "Bindings", "NonFiniteCommandError", "TrajectoryRunner", "joint_selection"]


class NonFiniteCommandError(FloatingPointError):
    """A bound runner commanded a NaN or infinite position, velocity or acceleration."""


@dataclass
class Binding:
    """A runner driving some joints of the loop's controller.

    Attributes
    ----------
    runner : Runner
    joints : tuple of str
        The joints it drives, in the order of its output.
    index : int array
        Their positions in the controller's joint vector.
    kwargs : callable or None
        ``kwargs(loop) -> dict``: the keyword arguments of each step.
    fresh : bool
        True until the first tick after binding (whose output is the runner's current state).
    unchecked : int
        Outputs still to be checked for one value per joint (the first two: the runner's state
        when bound and its first step).
    """

    runner: Runner
    joints: tuple[str, ...]
    index: np.ndarray
    kwargs: Callable[[Any], dict] | None = None
    fresh: bool = True
    unchecked: int = 2


def joint_selection(joints: JointMap, names: Sequence[str]) -> np.ndarray:
    """Return the positions of joint ``names`` in ``joints`` (``ValueError``/``TypeError``).

    A string (a single name, not a sequence of names) is a ``TypeError``; an unknown or repeated
    name or an empty sequence a ``ValueError``.
    """
    if isinstance(names, str):
        raise TypeError("joints must be a sequence of joint names, got a string")
    names = tuple(names)
    if not names:
        raise ValueError("joints: no joint named")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ValueError(f"joints: {', '.join(map(repr, repeated))} named more than once")
    return joints.subset(names)


def _size_error(binding: Binding, name: str, value) -> str | None:
    """Return a message when a runner's ``name`` has not one value per joint, else None."""
    size = np.size(value)
    if size == binding.index.size:
        return None
    return (
        f"{name} has {size} values for the {binding.index.size} joints "
        f"{', '.join(binding.joints)}"
    )


class Bindings:
    """The runners bound to a controller's joints, the held posture and the desired state.

    Parameters
    ----------
    joints : JointMap
        The controller's joints.
    hold : array (n,)
        The posture joints hold while no runner drives them (the desired state starts there, at
        rest).

    Attributes
    ----------
    items : list of Binding
        The bindings, in the order they step.
    hold : array (n,)
        Held posture of the joints no runner drives.
    q_des, qd_des, qdd_des : arrays (n,)
        Desired state of the last tick. Each tick replaces the arrays (earlier ones stay valid).
    """

    def __init__(self, joints: JointMap, hold: np.ndarray) -> None:
        if not isinstance(joints, JointMap):
            raise TypeError(f"joints must be a JointMap, got {type(joints).__name__}")
        hold = np.array(hold, dtype=float).reshape(-1)
        if hold.shape != (joints.size,):
            raise ValueError(f"hold must have {joints.size} values, got {hold.size}")
        self.joints = joints
        self.items: list[Binding] = []
        self.hold = hold
        self.q_des = hold.copy()
        self.qd_des = np.zeros(joints.size)
        self.qdd_des = np.zeros(joints.size)

    def bind(
        self,
        runner: Runner,
        joints: Sequence[str],
        kwargs: Callable[[Any], dict] | None = None,
    ) -> Binding:
        """Bind ``runner`` to ``joints``; returns the :class:`Binding`.

        A runner must have a ``step`` method; a runner whose current position ``y`` is known
        must have one value per joint; ``kwargs`` must be callable or None.
        """
        if not callable(getattr(runner, "step", None)):
            raise TypeError("runner must have a step(dt, ...) method")
        if kwargs is not None and not callable(kwargs):
            raise TypeError(f"kwargs must be callable, kwargs(loop) -> dict, got {kwargs!r}")
        index = joint_selection(self.joints, joints)
        binding = Binding(runner, tuple(joints), index, kwargs)
        y = getattr(runner, "y", None)
        message = None if y is None else _size_error(binding, "its y", y)
        if message is not None:
            raise ValueError(f"runner: {message}")
        self.items.append(binding)
        return binding

    def unbind(self, binding: Binding) -> None:
        """Remove a binding.

        Its joints hold their last desired posture if nothing else drives them.
        """
        where = [i for i, b in enumerate(self.items) if b is binding]
        if not where:
            raise ValueError("binding: not bound (already unbound, or bound to another loop)")
        del self.items[where[0]]
        driven = set()
        for b in self.items:
            driven.update(b.index.tolist())
        free = np.setdiff1d(binding.index, np.fromiter(driven, int, len(driven)))
        self.hold[free] = self.q_des[free]

    def place(self, index: np.ndarray, q: np.ndarray, qd: np.ndarray) -> None:
        """Make the held posture and the desired state of joints ``index`` the state ``q, qd``.

        Placing the robot there at the same time means nothing jumps at the next tick.
        """
        self.hold[index] = q
        self.q_des = self.q_des.copy()
        self.qd_des = self.qd_des.copy()
        self.qdd_des = self.qdd_des.copy()
        self.q_des[index], self.qd_des[index], self.qdd_des[index] = q, qd, 0.0

    def step(
        self,
        period: float,
        context: Any,
        measured: Callable[[np.ndarray], np.ndarray],
        tick: int = 0,
        t: float = 0.0,
    ) -> None:
        """Step every binding by ``period`` and superimpose their outputs into the desired state.

        Parameters
        ----------
        period : float
            Controller period (s).
        context : object
            What each binding's ``kwargs`` function is called with (the loop).
        measured : callable
            ``measured(index)``: measured positions of joints ``index``, the first output of a
            runner that has no ``y``.
        tick, t : int, float
            The tick's number and time (s), for the messages of errors.

        Raises
        ------
        NonFiniteCommandError
            When a runner's output is not finite (the desired state is left as it was).
        ValueError
            When a runner's output has the wrong number of values (checked at the first two
            ticks of a binding, when a runner of the wrong size shows).
        """
        n = self.joints.size
        q = np.zeros(n)
        qd = np.zeros(n)
        qdd = np.zeros(n)
        driven = np.zeros(n, dtype=bool)
        for b in self.items:
            if b.fresh:
                b.fresh = False
                out = _first_output(b, measured)
            else:
                out = _step_output(b, period, context)
            if not math.isfinite(float(np.sum(out[0]) + np.sum(out[1]) + np.sum(out[2]))):
                raise NonFiniteCommandError(
                    f"tick {tick} (t = {t:.6g} s): the {type(b.runner).__name__} bound to "
                    f"{', '.join(b.joints)} commanded a non-finite state (y = "
                    f"{np.asarray(out[0]).tolist()})"
                )
            if b.unchecked:
                b.unchecked -= 1
                _check_sizes(b, out, tick, t)
            q[b.index] += out[0]
            qd[b.index] += out[1]
            qdd[b.index] += out[2]
            driven[b.index] = True
        q[~driven] = self.hold[~driven]
        self.q_des, self.qd_des, self.qdd_des = q, qd, qdd


def _check_sizes(b: Binding, out, tick: int, t: float) -> None:
    """Raise a ``ValueError`` unless a runner's output has one value per joint."""
    for name, value in zip(("y", "yd", "ydd"), out, strict=True):
        message = _size_error(b, name, value)
        if message is not None:
            raise ValueError(
                f"runner: the {type(b.runner).__name__} returned {message} at tick {tick} "
                f"(t = {t:.6g} s)"
            )


def _first_output(b: Binding, measured: Callable[[np.ndarray], np.ndarray]):
    """Return a binding's output at the tick it is bound: its runner's current state."""
    runner = b.runner
    y = getattr(runner, "y", None)
    if y is None:
        y = measured(b.index)
    yd = getattr(runner, "yd", None)
    ydd = getattr(runner, "ydd", None)
    return (
        np.asarray(y, float),
        np.zeros(b.index.size) if yd is None else np.asarray(yd, float),
        np.zeros(b.index.size) if ydd is None else np.asarray(ydd, float),
    )


def _step_output(b: Binding, period: float, context: Any):
    """Step a binding's runner by ``period`` with the keyword arguments of this tick."""
    extra = {} if b.kwargs is None else b.kwargs(context)
    return b.runner.step(period, **extra)


class TrajectoryRunner:
    """A recorded trajectory replayed as a runner.

    ``step(dt)`` returns the sample at ``t + dt``, linearly interpolated, and holds the last sample
    (at rest) after the end.

    Parameters
    ----------
    trajectory : Trajectory
        With velocities and accelerations.
    """

    def __init__(self, trajectory: Trajectory) -> None:
        if not isinstance(trajectory, Trajectory):
            raise TypeError(f"trajectory must be a Trajectory, got {type(trajectory).__name__}")
        if trajectory.yd is None or trajectory.ydd is None:
            raise ValueError("trajectory must carry velocities and accelerations")
        self.trajectory = trajectory
        self.t = float(trajectory.t[0])
        self.y, self.yd, self.ydd = self._at(self.t)

    def _at(self, t: float):
        tr = self.trajectory
        if t >= tr.t[-1]:
            return tr.y[-1].copy(), np.zeros(tr.n_dof), np.zeros(tr.n_dof)
        return tuple(
            np.array([np.interp(t, tr.t, col) for col in arr.T]) for arr in (tr.y, tr.yd, tr.ydd)
        )

    def step(self, dt: float):
        """Advance by ``dt`` and return the sample ``(y, yd, ydd)`` there."""
        self.t += positive_float(dt, "dt")
        self.y, self.yd, self.ydd = self._at(self.t)
        return self.y.copy(), self.yd.copy(), self.ydd.copy()

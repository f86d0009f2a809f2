"""Which parameters of a primitive a policy search changes: a flat vector and back.

A DMP is a parameterised policy ``pi(x, alpha, t)`` (Schaal 2006 [1]_): imitation gives the
parameters ``alpha`` a first value and trial and error improves them. :class:`PolicyParameters`
picks a subset of a fitted primitive's learned parameters (the forcing-term weights, the goal or
baseline, the duration or period, the amplitude) and maps it to a flat search vector ``theta`` and
back.

Quantities that must stay positive (duration, period, amplitude) are searched in log space,
``theta = log(duration)``, so every sample of an unbounded Gaussian gives a valid primitive; the
search covariance of those entries is then in units of relative change.

References
----------
.. [1] S. Schaal, "Dynamic movement primitives - a framework for motor control in humans and
   humanoid robotics," in *Adaptive Motion of Animals and Machines*, Springer, 2006,
   pp. 261-280.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

POSITIVE = frozenset({"duration", "period", "amplitude"})
"""Parameter names searched as the logarithm of the learned value."""

SEARCHABLE: dict[str, tuple[str, ...]] = {
    "DiscreteDMP": ("weights", "goal", "start", "duration"),
    "RhythmicDMP": ("weights", "baseline", "amplitude", "period"),
    "ProMP": ("weights", "duration"),
    "ProDMP": ("weights", "goal", "start", "duration"),
}
"""The parameters each primitive class offers to a search (learned attribute ``name + '_'``).

A ProMP's and a ProDMP's ``weights`` are the mean weights of their distribution: a search moves
the mean (its covariance unchanged) and its rollouts replay that mean."""


@dataclass(frozen=True)
class Block:
    """One searched parameter: its name, the shape of the learned value, its slice of theta."""

    name: str
    shape: tuple[int, ...]
    start: int
    stop: int
    log: bool


class PolicyParameters:
    """A fitted primitive and the subset of its parameters a search changes.

    Parameters
    ----------
    model : DiscreteDMP, RhythmicDMP, ProMP or ProDMP
        A fitted primitive; it is copied, never changed.
    names : sequence of str
        The parameters to search, e.g. ``("weights",)`` or ``("weights", "goal", "duration")``
        (see :data:`SEARCHABLE`). ``duration``, ``period`` and ``amplitude`` are searched as
        their logarithm.

    Examples
    --------
    >>> params = PolicyParameters(dmp, ["weights", "goal"])   # doctest: +SKIP
    >>> theta = params.initial                                 # doctest: +SKIP
    >>> replay = params.model(theta + 0.1).rollout()           # doctest: +SKIP
    """

    def __init__(self, model: Any, names: Sequence[str]) -> None:
        kind = type(model).__name__
        if kind not in SEARCHABLE:
            raise TypeError(
                f"model must be one of {', '.join(SEARCHABLE)}, got {kind}"
            )
        if not hasattr(model, "weights_"):
            raise ValueError(f"model: this {kind} is not fitted yet; fit it before the search")
        if isinstance(names, str):
            names = [names]
        names = list(names)
        if not names:
            raise ValueError("names: choose at least one parameter to search")
        offered = SEARCHABLE[kind]
        unknown = [n for n in names if n not in offered]
        if unknown:
            raise ValueError(
                f"names: {kind} has no searchable parameter {unknown}; choose from "
                f"{', '.join(offered)}"
            )
        if len(set(names)) != len(names):
            raise ValueError(f"names: each parameter may appear once, got {names}")
        self._model = copy.deepcopy(model)
        blocks, values, at = [], [], 0
        for name in names:
            value = np.asarray(getattr(self._model, name + "_"), dtype=float)
            log = name in POSITIVE
            if log and np.any(value <= 0):
                raise ValueError(f"model: {name} must be positive to search its logarithm")
            flat = np.log(value).ravel() if log else value.ravel()
            blocks.append(Block(name, value.shape, at, at + flat.size, log))
            values.append(flat)
            at += flat.size
        self.blocks = tuple(blocks)
        self.initial = np.concatenate(values)
        self.initial.setflags(write=False)

    @property
    def names(self) -> tuple[str, ...]:
        """The searched parameters, in the order of the vector."""
        return tuple(b.name for b in self.blocks)

    @property
    def size(self) -> int:
        """Length of the search vector theta."""
        return int(self.initial.size)

    @property
    def base_model(self) -> Any:
        """A copy of the primitive the search started from."""
        return copy.deepcopy(self._model)

    def model(self, theta: np.ndarray) -> Any:
        """Return the primitive with the searched parameters set from ``theta`` (a new object).

        Raises
        ------
        ValueError
            If ``theta`` has the wrong length or is not finite.
        """
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.size,):
            raise ValueError(f"theta must have shape ({self.size},), got {theta.shape}")
        if not np.all(np.isfinite(theta)):
            raise ValueError("theta must be finite")
        out = copy.copy(self._model)
        for b in self.blocks:
            part = theta[b.start : b.stop].reshape(b.shape)
            value = np.exp(part) if b.log else part.copy()
            if b.shape == ():
                value = float(value)
            setattr(out, b.name + "_", value)
        return out

    def batch_arguments(self, thetas: np.ndarray) -> dict[str, np.ndarray] | None:
        """Return the keywords of one batched rollout of the base model for many ``theta``.

        ``{"weights": (N, D, K), "goal": (N, D), "start": (N, D)}`` (a rhythmic primitive:
        ``weights``, ``baseline``, ``amplitude``) for the searched ones, to pass to the
        ``rollout`` of :attr:`base_model`; ``None`` where the search changes what a batch
        cannot hold (the duration or the period), or for a primitive without batched rollouts
        (ProMP, ProDMP): then each ``theta`` has its own rollout (:meth:`model`).

        Raises
        ------
        ValueError
            If ``thetas`` is not (N, size) or not finite.
        """
        batched = {"DiscreteDMP": ("weights", "goal", "start"),
                   "RhythmicDMP": ("weights", "baseline", "amplitude")}
        offered = batched.get(type(self._model).__name__, ())
        if any(b.name not in offered for b in self.blocks):
            return None
        thetas = np.asarray(thetas, dtype=float)
        if thetas.ndim != 2 or thetas.shape[1] != self.size:
            raise ValueError(f"thetas must have shape (N, {self.size}), got {thetas.shape}")
        if not np.all(np.isfinite(thetas)):
            raise ValueError("thetas must be finite")
        arguments = {}
        for b in self.blocks:
            part = thetas[:, b.start : b.stop].reshape(thetas.shape[0], *b.shape)
            arguments[b.name] = np.exp(part) if b.log else part
        return arguments

    def describe(self) -> dict[str, Any]:
        """JSON data naming the searched parameters and their layout in theta."""
        return {
            "names": list(self.names),
            "blocks": [
                {"name": b.name, "shape": list(b.shape), "start": b.start, "stop": b.stop,
                 "log": b.log}
                for b in self.blocks
            ],
        }

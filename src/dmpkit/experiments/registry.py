"""The experiments of ``dmpkit reproduce``, by name, in the order of the report.

The table is fixed in code: a name selects one of these classes and nothing else is imported.
Each module is imported only when its experiment is made, so running one experiment does not
load the others' dependencies.
"""

from __future__ import annotations

import importlib

from dmpkit.experiments.base import Experiment

EXPERIMENTS: dict[str, tuple[str, str]] = {
    "drumming": ("dmpkit.experiments.drumming", "DrummingExperiment"),
    "tennis": ("dmpkit.experiments.tennis", "TennisExperiment"),
    "bouncing": ("dmpkit.experiments.bouncing", "BouncingExperiment"),
    "drawing": ("dmpkit.experiments.drawing", "DrawingExperiment"),
    "coupling": ("dmpkit.experiments.coupling", "CouplingExperiment"),
    "poses": ("dmpkit.experiments.poses", "PosesExperiment"),
    "policy": ("dmpkit.experiments.policy_search", "PolicySearchExperiment"),
}
"""Experiment name -> (module, class)."""


def experiment_names() -> tuple[str, ...]:
    """Return the names ``dmpkit reproduce`` accepts, in report order."""
    return tuple(EXPERIMENTS)


def experiment_class(name: str) -> type:
    """Return the class of the experiment called ``name``.

    Raises
    ------
    ValueError
        If ``name`` is not one of :func:`experiment_names`.
    """
    if not isinstance(name, str) or name not in EXPERIMENTS:
        raise ValueError(
            f"experiment: unknown name {name!r}; choose from {', '.join(EXPERIMENTS)}"
        )
    module, cls = EXPERIMENTS[name]
    return getattr(importlib.import_module(module), cls)


def make_experiment(name: str, *, quick: bool = False, **params) -> Experiment:
    """Configure the experiment ``name`` (``quick`` for the short version used in CI)."""
    return experiment_class(name)(quick=quick, **params)

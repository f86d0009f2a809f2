"""Policy layer: improve primitives by trial and error (PI^BB, CMA-ES) on any backend.

A DMP is a parameterised policy; imitation gives its parameters a first value and black-box
policy search improves them on a cost the user writes. The layer sits above the primitives and
their model files; the robot tasks that use it live in :mod:`dmpkit.experiments`.
"""

from dmpkit.policy.backends import (
    Evaluator,
    LocalBackend,
    RayBackend,
    RolloutError,
    SerialBackend,
)
from dmpkit.policy.parameters import PolicyParameters
from dmpkit.policy.pibb import cost_weights, pibb_update
from dmpkit.policy.search import CMAES, PIBB, PolicySearch, UpdateRecord, load_search
from dmpkit.policy.tasks import ViapointTask

__all__ = [
    "CMAES",
    "PIBB",
    "Evaluator",
    "LocalBackend",
    "PolicyParameters",
    "PolicySearch",
    "RayBackend",
    "RolloutError",
    "SerialBackend",
    "UpdateRecord",
    "ViapointTask",
    "cost_weights",
    "load_search",
    "pibb_update",
]

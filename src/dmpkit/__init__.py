"""dmpkit: Dynamic Movement Primitives learned from demonstration.

The core (this package's numerics, learning, primitives and data layers) needs only numpy and
scipy (numba, when installed, compiles its hot kernels); MuJoCo, matplotlib and the LASA data are
imported only by the modules that use them (:mod:`dmpkit.robot`, :mod:`dmpkit.interface`,
:mod:`dmpkit.experiments`, :mod:`dmpkit.data.lasa`).

Importing :mod:`dmpkit` is quick: each name below is imported from its module when it is first
used (``dmpkit.DiscreteDMP``, ``from dmpkit import DiscreteDMP``), so numpy, scipy and numba load
with the first class or function that needs them.
"""

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from dmpkit._version import __version__
    from dmpkit.data.io import read_trajectory, write_trajectory
    from dmpkit.data.modelfile import load_model, save_model
    from dmpkit.data.trajectory import Trajectory
    from dmpkit.learning.rfwr import RFWR
    from dmpkit.primitives.cartesian_coupling import CoupledRunner
    from dmpkit.primitives.cartesian_discrete import CartesianDMP
    from dmpkit.primitives.cartesian_periodic import PeriodicCartesianDMP
    from dmpkit.primitives.cartesian_pose import PoseTrajectory
    from dmpkit.primitives.cartesian_runner import CartesianRunner
    from dmpkit.primitives.discrete import DegenerateAmplitudeWarning, DiscreteDMP
    from dmpkit.primitives.discrete_runner import DiscreteRunner
    from dmpkit.primitives.events import EventRunner
    from dmpkit.primitives.probabilistic import ProDMP, ProMP
    from dmpkit.primitives.rhythmic_dmp import RhythmicDMP
    from dmpkit.primitives.rhythmic_runner import RhythmicRunner
    from dmpkit.primitives.streaming import StreamingDMP
    from dmpkit.primitives.superposition import SuperposedRunner, Superposition

__all__ = [
    "RFWR",
    "CartesianDMP",
    "CartesianRunner",
    "CoupledRunner",
    "DegenerateAmplitudeWarning",
    "DiscreteDMP",
    "DiscreteRunner",
    "EventRunner",
    "PeriodicCartesianDMP",
    "PoseTrajectory",
    "ProDMP",
    "ProMP",
    "RhythmicDMP",
    "RhythmicRunner",
    "StreamingDMP",
    "SuperposedRunner",
    "Superposition",
    "Trajectory",
    "__version__",
    "load_model",
    "read_trajectory",
    "save_model",
    "write_trajectory",
]

#: Where each public name lives, read by :func:`__getattr__` on first use.
_HOMES = {
    "RFWR": "dmpkit.learning.rfwr",
    "CartesianDMP": "dmpkit.primitives.cartesian_discrete",
    "CartesianRunner": "dmpkit.primitives.cartesian_runner",
    "CoupledRunner": "dmpkit.primitives.cartesian_coupling",
    "DegenerateAmplitudeWarning": "dmpkit.primitives.discrete",
    "DiscreteDMP": "dmpkit.primitives.discrete",
    "DiscreteRunner": "dmpkit.primitives.discrete_runner",
    "EventRunner": "dmpkit.primitives.events",
    "PeriodicCartesianDMP": "dmpkit.primitives.cartesian_periodic",
    "PoseTrajectory": "dmpkit.primitives.cartesian_pose",
    "ProDMP": "dmpkit.primitives.probabilistic",
    "ProMP": "dmpkit.primitives.probabilistic",
    "RhythmicDMP": "dmpkit.primitives.rhythmic_dmp",
    "RhythmicRunner": "dmpkit.primitives.rhythmic_runner",
    "StreamingDMP": "dmpkit.primitives.streaming",
    "SuperposedRunner": "dmpkit.primitives.superposition",
    "Superposition": "dmpkit.primitives.superposition",
    "Trajectory": "dmpkit.data.trajectory",
    "__version__": "dmpkit._version",
    "load_model": "dmpkit.data.modelfile",
    "read_trajectory": "dmpkit.data.io",
    "save_model": "dmpkit.data.modelfile",
    "write_trajectory": "dmpkit.data.io",
}


def __getattr__(name: str):
    """Import a public name from its module on first use, and keep it here."""
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'dmpkit' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

"""dmpkit: Dynamic Movement Primitives learned from demonstration.

The core (this package's numerics, learning, primitives and data layers) needs only numpy and
scipy (numba, when installed, compiles its hot kernels); MuJoCo, matplotlib and the LASA data are
imported only by the modules that use them (:mod:`dmpkit.robot`, :mod:`dmpkit.interface`,
:mod:`dmpkit.experiments`, :mod:`dmpkit.data.lasa`).
"""

from dmpkit._version import __version__
from dmpkit.data.io import read_trajectory, write_trajectory
from dmpkit.data.modelfile import load_model, save_model
from dmpkit.data.trajectory import Trajectory
from dmpkit.learning.rfwr import RFWR
from dmpkit.primitives.cartesian import (
    CartesianDMP,
    CartesianRunner,
    CoupledRunner,
    PeriodicCartesianDMP,
    PoseTrajectory,
)
from dmpkit.primitives.discrete import DegenerateAmplitudeWarning, DiscreteDMP, DiscreteRunner
from dmpkit.primitives.events import EventRunner
from dmpkit.primitives.probabilistic import ProDMP, ProMP
from dmpkit.primitives.rhythmic import RhythmicDMP, RhythmicRunner
from dmpkit.primitives.sequence import Segment, Sequence, SequenceRunner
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
    "Segment",
    "Sequence",
    "SequenceRunner",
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

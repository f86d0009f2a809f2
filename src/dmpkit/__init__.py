"""dmpkit: Dynamic Movement Primitives learned from demonstration.

The core (this package's numerics, learning, primitives and data layers) needs only numpy and
scipy; MuJoCo, matplotlib and the LASA data are imported only by the modules that use them.
"""

from dmpkit.data.trajectory import Trajectory
from dmpkit.primitives.discrete import DegenerateAmplitudeWarning, DiscreteDMP, DiscreteRunner

__version__ = "0.1.0"

__all__ = [
    "DegenerateAmplitudeWarning",
    "DiscreteDMP",
    "DiscreteRunner",
    "Trajectory",
    "__version__",
]

"""Probabilistic movement primitives: ProMP, ProDMP and distributions over DMP weights.

:class:`~dmpkit.primitives.probabilistic.promp.ProMP` (Paraschos et al. 2013) is a Gaussian over
the weights of a basis on a phase; :class:`~dmpkit.primitives.probabilistic.prodmp.ProDMP`
(Li et al. 2023) a Gaussian over a discrete DMP's weights and goal, whose trajectories are the
DMP's exact replay operator applied to them. :mod:`~dmpkit.primitives.probabilistic.weights`
holds the Gaussian operations both use.
"""

from dmpkit.primitives.probabilistic.prodmp import ProDMP
from dmpkit.primitives.probabilistic.promp import ProMP, coactivate

__all__ = ["ProDMP", "ProMP", "coactivate"]

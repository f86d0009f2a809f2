"""Helpers shared by the test modules: minimum-jerk demonstrations.

Test modules import them directly (``from conftest import minimum_jerk``); pytest puts this
folder on the import path.
"""

from __future__ import annotations

import numpy as np


def minimum_jerk(s):
    """The minimum-jerk profile ``10 s^3 - 15 s^4 + 6 s^5`` of a phase ``s``, clipped to [0, 1].

    It starts and ends at rest with zero acceleration (Flash and Hogan, 1985).
    """
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def minimum_jerk_reach(t, start, goal):
    """A minimum-jerk reach from ``start`` to ``goal`` over the times ``t`` (shape (N, D))."""
    t = np.asarray(t, dtype=float)
    start = np.atleast_1d(np.asarray(start, dtype=float))
    goal = np.atleast_1d(np.asarray(goal, dtype=float))
    blend = minimum_jerk((t - t[0]) / (t[-1] - t[0]))
    return start + (goal - start) * blend[:, None]

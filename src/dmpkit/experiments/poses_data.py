"""Synthetic demonstrations of the poses experiment: reaches that turn, wiping, obstacles.

The data the experiment of :mod:`dmpkit.experiments.poses` makes itself (no recordings): pose
reaches whose tool turns by more than 180 deg, through the double-cover boundary of the
quaternions (:func:`pose_demo`), the orientation of Ude et al. (2014) [1]_; a periodic wiping
stroke (:func:`wiping_demo`), the periodic orientation of Abu-Dakka et al. (2021) [2]_; and
random start, goal and sphere layouts (:func:`obstacle_layouts`) for the obstacle terms of
Hoffmann et al. (2009) [3]_. The library's benchmark of these primitives builds the same kinds of
data.

References
----------
.. [1] Ude, A., Nemec, B., Petric, T., Morimoto, J. (2014). Orientation in Cartesian space dynamic
   movement primitives. IEEE International Conference on Robotics and Automation, 2997-3004.
.. [2] Abu-Dakka, F. J., Saveriano, M., Peternel, L. (2021). Periodic DMP formulation for
   quaternion trajectories. IEEE International Conference on Advanced Robotics.
.. [3] Hoffmann, H., Pastor, P., Park, D.-H., Schaal, S. (2009). Biologically-inspired dynamical
   systems for movement generation: automatic real-time goal adaptation and obstacle avoidance.
   IEEE International Conference on Robotics and Automation, 2587-2592.
"""

from __future__ import annotations

import numpy as np

from dmpkit._validation import positive_int
from dmpkit.numerics import quaternion as Q


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """Return the minimum-jerk profile ``10 s^3 - 15 s^4 + 6 s^5`` on ``s`` in [0, 1]."""
    s = np.asarray(s, float)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def pose_demo(turn_deg: float, n: int = 500, duration: float = 1.0, seed: int = 0):
    """Return a synthetic pose demonstration: a curved reach, the tool turning about a moving axis.

    The rotation vector grows along a minimum-jerk profile to ``turn_deg`` about z plus a smaller
    tilt, applied to a random initial orientation; the quaternions are returned with ``w >= 0``,
    so their sign flips where the turn passes 180 deg (the double-cover boundary).

    Returns
    -------
    t : array (n,)
    positions : array (n, 3)
    quaternions : array (n, 4)
    """
    n = positive_int(n, "n", minimum=10)
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, float(duration), n)
    m = minimum_jerk(t / t[-1])
    a, b = rng.uniform(0.1, 0.3, 2)
    p = np.c_[0.4 * m, a * np.sin(np.pi * m) + 0.1 * m, 0.1 * m - 0.2 * b * np.sin(2 * np.pi * m)]
    r = np.c_[0.3 * np.sin(np.pi * m) + 0.2 * m, 0.2 * m, np.radians(turn_deg) * m]
    q = Q.product(Q.exp(r), Q.exp(rng.normal(0.0, 0.3, 3)))
    return t, p, q * np.where(q[:, :1] < 0.0, -1.0, 1.0)


def wiping_demo(n_periods: int = 3, period: float = 1.0, n: int = 200):
    """Return a synthetic wiping stroke: a figure 8, the tool tilting +-25 deg, twisting +-40 deg.

    Around a downward-pointing rest orientation (a half turn about x); ``n`` samples per period,
    quaternions with ``w >= 0``.
    """
    t = np.linspace(0.0, n_periods * period, n_periods * n, endpoint=False)
    ph = 2 * np.pi * t / period
    p = np.c_[0.5 + 0.15 * np.sin(ph), 0.08 * np.sin(2 * ph), 0.3 + 0.01 * np.cos(ph)]
    r = np.c_[np.radians(25) * np.sin(ph), np.radians(10) * np.cos(ph),
              np.radians(40) * np.sin(ph + 0.5)]
    q = Q.product(Q.exp(r), Q.exp(np.array([np.pi, 0.0, 0.0])))
    return t, p, q * np.where(q[:, :1] < 0.0, -1.0, 1.0)


def obstacle_layouts(n: int, seed: int = 1):
    """Random ``(start, goal, centre, radius)`` layouts with a free path around a sphere.

    Start and goal uniform in a 1 m cube, at least 0.4 m apart; a sphere of radius 3-10 cm centred
    near the middle of the straight line between them (so the unmodified movement runs into it);
    start and goal at least 2.5 radii outside it.
    """
    n = positive_int(n, "n")
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        start, goal = rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3)
        if np.linalg.norm(goal - start) < 0.4:
            continue
        radius = rng.uniform(0.03, 0.1)
        centre = start + rng.uniform(0.35, 0.65) * (goal - start) + rng.normal(0, 0.3 * radius, 3)
        if min(np.linalg.norm(start - centre), np.linalg.norm(goal - centre)) < 2.5 * radius:
            continue
        out.append((start, goal, centre, radius))
    return out

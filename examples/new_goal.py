"""Replay a learned movement to new goals, from a new start, and faster.

A DMP is a point attractor: whatever goal it is given, it converges there, with the shape of the
demonstration bent to fit.
"""

import numpy as np

from dmpkit import DiscreteDMP

# A demonstration: a 2-D stroke of 1 s that bulges sideways on its way from (0, 0) to (1, 0).
t = np.linspace(0.0, 1.0, 501)
reach = 10 * t**3 - 15 * t**4 + 6 * t**5
dmp = DiscreteDMP().fit(t, np.c_[reach, 0.3 * np.sin(np.pi * reach)])

for goal in ([1.0, 0.0], [1.2, 0.5], [0.6, -0.4]):
    # It arrives at the demonstrated duration (1 s) and stays there (0.1 % of the way at 2 s).
    replay = dmp.rollout(goal=goal, t_end=2.0)
    print(f"goal {goal}: at t = 1 s {replay.y[1000].round(3)}, at t = 2 s {replay.y[-1].round(3)}")

fast = dmp.rollout(start=[0.2, 0.1], duration=0.5)
print(
    f"from (0.2, 0.1) in 0.5 s: peak speed {np.linalg.norm(fast.yd, axis=1).max():.2f} "
    f"(the demo's: {np.linalg.norm(dmp.rollout().yd, axis=1).max():.2f})"
)

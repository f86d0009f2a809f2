"""Learn a movement from a demonstration stored in a CSV file.

The CSV has a header ``t,<dof names>`` and one row per sample; velocity columns (``yd_<name>``)
and acceleration columns (``ydd_<name>``) are optional: missing ones are estimated by a
smoothing differentiator. This script first writes a noisy recording to ``demo.csv`` so it runs
as it is; point ``read_csv`` at your own file instead.
"""

import numpy as np

from dmpkit import DiscreteDMP, Trajectory
from dmpkit.data.io import read_csv, write_csv

# A recording: a reach of 2 s with a bump, sampled at 100 Hz, with 0.2 mm of sensor noise.
rng = np.random.default_rng(0)
t = np.linspace(0.0, 2.0, 201)
s = t / 2.0
reach = 10 * s**3 - 15 * s**4 + 6 * s**5
y = np.c_[0.40 * reach, 0.25 * reach + 0.05 * np.sin(np.pi * s) ** 2]
write_csv("demo.csv", Trajectory(t, y + rng.normal(0, 2e-4, y.shape)), names=["x", "z"])

demo, names = read_csv("demo.csv", return_names=True)
dmp = DiscreteDMP(n_basis=30).fit(demo)
replay = dmp.rollout(dt=demo.t[1] - demo.t[0])

error = np.sqrt(np.mean(np.sum((replay.y - demo.y) ** 2, axis=1))) / demo.extent
print(f"learned {names} from {demo.n_samples} samples over {demo.duration:.1f} s")
print(f"RMS reproduction error: {100 * error:.2f} % of the movement's extent")
print(f"end point {replay.y[-1].round(4)}, demo's goal {demo.y[-1].round(4)}")

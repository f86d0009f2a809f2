"""Learn from joint angles with encoder noise: let cross-validation weigh the smoothed derivatives.

A fast stroke sampled at 200 Hz carries encoder noise on every sample. Its velocities and
accelerations are smoothed apart from the angles and given to ``fit``. With the default forcing
weight the replay follows the noise of the angles; ``forcing_weight="gcv"`` chooses, per joint,
how much the smoothed accelerations count, and the replay comes closer to the clean movement
with accelerations of its size.
"""

import numpy as np

from dmpkit import DiscreteDMP
from dmpkit.data.differentiation import differentiate

rng = np.random.default_rng(0)
t = np.linspace(0.0, 0.45, 91)
u = t / t[-1]
reach = 10 * u**3 - 15 * u**4 + 6 * u**5
shoulder = 1.2 * reach + 0.3 * np.sin(np.pi * u) ** 2
elbow = -0.8 * reach + 0.2 * np.sin(2 * np.pi * u)
clean = np.c_[shoulder, elbow]
angles = clean + 0.002 * rng.normal(size=clean.shape)  # 2 mrad of encoder noise
velocities, accelerations = differentiate(t, angles, "whittaker", bandwidth=0.03)
clean_peak = np.abs(np.gradient(np.gradient(clean, t, axis=0), t, axis=0)).max()

for weight in (1e-6, "gcv"):
    dmp = DiscreteDMP(50, forcing_weight=weight).fit(t, angles, velocities, accelerations)
    replay = dmp.rollout(dt=0.001, t_end=t[-1])
    at_samples = np.stack([np.interp(t, replay.t, q) for q in replay.y.T], axis=1)
    error = np.sqrt(np.mean((at_samples - clean) ** 2))
    peak = np.abs(replay.ydd[replay.t > 0.02]).max()
    print(
        f"forcing_weight={weight!r:6}: {1e3 * error:.2f} mrad from the clean movement, "
        f"peak acceleration {peak / clean_peak:.1f} times the clean one's, "
        f"weights used {', '.join(f'{w:.1e}' for w in dmp.forcing_weight_)}"
    )

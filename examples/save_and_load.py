"""Save a learned model to a JSON file and load it back: the replay is identical, bit for bit.

Model files are plain JSON (schema version, formulation, gains, kernels, weights, the demo's
start, goal and duration); loading checks every key and never executes anything from the file.
"""

import json

import numpy as np

from dmpkit import DiscreteDMP
from dmpkit.data.modelfile import load_model, save_model

t = np.linspace(0.0, 1.5, 301)
s = t / 1.5
y = np.c_[np.sin(np.pi * s) * s, s**2, 0.2 * (1 - np.cos(2 * np.pi * s))]
dmp = DiscreteDMP(n_basis=40).fit(t, y)

path = save_model(dmp, "reach.json")
print(f"saved {path} ({path.stat().st_size} bytes)")
print("top-level keys:", ", ".join(json.loads(path.read_text())))

loaded = load_model("reach.json")
a = dmp.rollout(goal=[1.0, 1.2, 0.1])
b = loaded.rollout(goal=[1.0, 1.2, 0.1])
print("identical replay:", a == b)
assert a == b and np.array_equal(loaded.weights_, dmp.weights_)

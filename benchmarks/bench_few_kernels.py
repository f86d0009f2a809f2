"""Few kernels: the overshoot after the duration, and the end point under perturbed weights.

`.venv/bin/python benchmarks/bench_few_kernels.py` prints, per setting (10 kernels):

- **overshoot after T**: the largest distance from the goal of a replay to twice the duration,
  after the duration, over the extent: median / worst;
- **end point under perturbed weights**: every weight multiplied by an independent N(1, 0.2)
  draw, the distance of the position at ``T`` from the unperturbed replay's, over the
  displacement ``|g - y0|``; 20 draws per demonstration, median / 95th percentile over all;
- **reproduction**: RMS error over the extent, median / worst.

Two sets of synthetic demonstrations at rest at both ends (made here): ``smooth``, 2-D
minimum-jerk transfers with one broad bump (:func:`smooth_reaches`, which 10 kernels can
represent), and ``bumpy``, the three-bump reaches of :func:`bench_fit_accuracy.rest_to_rest`
(which they cannot: their reproduction error is several per cent).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_fit_accuracy import relative_rms, rest_to_rest

from dmpkit.primitives.discrete import FAST_ATTRACTOR_TIME, DiscreteDMP

SETTINGS = (
    ("minjerk (default)", {}),
    (f"minjerk, attractor_time={FAST_ATTRACTOR_TIME:g}", {"attractor_time": FAST_ATTRACTOR_TIME}),
    ("minjerk, attractor_time=0.5", {"attractor_time": 0.5}),
    ("minjerk, hold_kernel=True", {"hold_kernel": True}),
    ("ijspeert2013", {"formulation": "ijspeert2013"}),
    (f"ijspeert2013, attractor_time={FAST_ATTRACTOR_TIME:g}",
     {"formulation": "ijspeert2013", "attractor_time": FAST_ATTRACTOR_TIME}),
    ("schaal2003", {"formulation": "schaal2003"}),
)


def smooth_reaches(n: int, seed: int = 4) -> list[tuple[np.ndarray, np.ndarray]]:
    """Synthetic 2-D minimum-jerk transfers with one broad bump, 500 samples over 1-2 s."""
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(n):
        duration = rng.uniform(1.0, 2.0)
        t = np.linspace(0.0, duration, 500)
        u = t / duration
        m = u**3 * (10.0 - 15.0 * u + 6.0 * u**2)
        y = m[:, None] * rng.normal(size=2) + (np.sin(np.pi * u) ** 2)[:, None] * rng.normal(
            size=2
        ) * 0.3
        demos.append((t, y))
    return demos


def measure(demos, n_basis: int, options: dict, draws: int, seed: int = 3):
    """Overshoot after T, end-point moves under perturbed weights, reproduction errors."""
    rng = np.random.default_rng(seed)
    overshoot, moves, repro = [], [], []
    for t, y in demos:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            dmp = DiscreteDMP(n_basis, **options).fit(t, y)
        dt = float(t[1] - t[0])
        n = len(t)
        replay = dmp.rollout(dt=dt, t_end=2 * t[-1])
        extent = np.max(np.ptp(y, axis=0))
        overshoot.append(np.linalg.norm(replay.y[n:] - y[-1], axis=1).max() / extent)
        repro.append(relative_rms(replay.y[:n], y))
        end = replay.y[n - 1]
        weights = dmp.weights_.copy()
        displacement = np.linalg.norm(y[-1] - y[0])
        for _ in range(draws):
            dmp.weights_ = weights * rng.normal(1.0, 0.2, weights.shape)
            moved = dmp.rollout(dt=dt).y[n - 1]
            moves.append(np.linalg.norm(moved - end) / displacement)
        dmp.weights_ = weights
    return 100 * np.array(overshoot), 100 * np.array(moves), 100 * np.array(repro)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=20)
    parser.add_argument("--draws", type=int, default=20)
    parser.add_argument("--n-basis", type=int, default=10)
    args = parser.parse_args()
    sets = (("smooth", smooth_reaches(args.demos)), ("bumpy", rest_to_rest(args.demos)))
    print(f"{args.n_basis} kernels, {args.demos} synthetic demonstrations per set\n")
    print("| set | setting | overshoot after T: median / worst | end point at T moved: median "
          "/ 95 % | reproduction: median / worst |")
    print("|---|---|---|---|---|")
    for name, demos in sets:
        for label, options in SETTINGS:
            o, m, r = measure(demos, args.n_basis, options, args.draws)
            print(f"| {name} | {label} | {np.median(o):.2f} % / {o.max():.2f} % | "
                  f"{np.median(m):.2f} % / {np.percentile(m, 95):.2f} % | "
                  f"{np.median(r):.3f} % / {r.max():.3f} % |", flush=True)


if __name__ == "__main__":
    main()

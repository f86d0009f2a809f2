"""Batched rollouts: N parameter sets of one DMP at once, beside a loop of single rollouts.

1000 rollouts of a 7-DOF, 50-kernel DMP over 1000 steps (``dt = 1 ms``, positions, velocities
and accelerations), each with its own weights (the samples of a policy search: the fitted weights
plus Gaussian noise), timed three ways in one run:

* ``DiscreteDMP.rollout(weights=W)`` with ``W`` of shape (1000, 7, 50): one product of the grid's
  shared response matrix with every member's coefficients (the responses computed once per grid
  and kept; the first call, which computes them, is timed too);
* our own loop: 1000 single ``rollout()`` calls of a copy of the model with each weight set (as
  :class:`~dmpkit.policy.parameters.PolicyParameters` makes them);
* movement_primitives 0.9.1's ``DMP.open_loop`` (positions only, its default ``rk4-cython``) in
  a loop, ``set_weights`` before each: timed on ``--peer`` rollouts (default 100) and scaled to
  1000 (it is linear in the count).

The default environment: no thread variables, no pinning (numpy's BLAS uses the threads it
chooses). The movement is synthetic (a minimum-jerk reach plus sines). Run:
``.venv/bin/python benchmarks/bench_batch.py``.
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np
from _machine import cpu_description

from dmpkit import DiscreteDMP

N_DOF, N_BASIS, N_SAMPLES, N_ROLLOUTS = 7, 50, 1001, 1000


def demo() -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 1.0, N_SAMPLES)
    u = t[:, None]
    j = np.arange(N_DOF)[None, :]
    blend = 10 * u**3 - 15 * u**4 + 6 * u**5
    return t, (0.2 + 0.05 * j) * blend + 0.1 * np.sin(np.pi * u) ** 2 * np.sin((1 + j) * np.pi * u)


def best_of(func, repeat: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        out = func()
        best = min(best, time.perf_counter() - start)
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--peer", type=int, default=100, help="movement_primitives rollouts")
    parser.add_argument("--repeat", type=int, default=3, help="tries per measurement (best)")
    args = parser.parse_args()
    from movement_primitives.dmp import DMP

    t, y = demo()
    model = DiscreteDMP(N_BASIS).fit(t, y)
    rng = np.random.default_rng(0)
    weights = model.weights_ + 0.1 * np.abs(model.weights_).max() * rng.standard_normal(
        (N_ROLLOUTS, N_DOF, N_BASIS)
    )
    first_start = time.perf_counter()
    model.rollout(weights=weights[:2], dt=0.001)  # computes and keeps the grid's responses
    first = time.perf_counter() - first_start
    batch_s, batch = best_of(lambda: model.rollout(weights=weights, dt=0.001), args.repeat)

    variants = []
    for w in weights:
        variant = copy.copy(model)
        variant.weights_ = w
        variants.append(variant)
    variants[0].rollout(dt=0.001)
    loop_s, looped = best_of(lambda: [v.rollout(dt=0.001) for v in variants], args.repeat)
    worst = max(
        float(np.abs(getattr(batch, key)[n] - getattr(looped[n], key)).max()
              / max(1.0, np.abs(getattr(looped[n], key)).max()))
        for n in range(0, N_ROLLOUTS, 50) for key in ("y", "yd", "ydd")
    )

    peer = DMP(n_dims=N_DOF, execution_time=1.0, dt=0.001, n_weights_per_dim=N_BASIS)
    peer.imitate(t, y)
    peer.configure(start_y=y[0], goal_y=y[-1])
    peer_weights = peer.get_weights() + 0.1 * rng.standard_normal((args.peer, peer.n_weights))

    def peer_loop():
        for w in peer_weights:
            peer.set_weights(w)
            peer.open_loop()

    peer_loop_s, _ = best_of(peer_loop, 1)
    peer_s = peer_loop_s * N_ROLLOUTS / args.peer

    print(f"machine: {cpu_description()}, numpy {np.__version__}, default environment")
    print(f"{N_ROLLOUTS} rollouts, {N_DOF} DOF, {N_BASIS} kernels, {N_SAMPLES - 1} steps "
          "(positions, velocities, accelerations)")
    print(f"  rollout(weights=W), one product     {batch_s * 1e3:8.1f} ms  "
          f"({batch_s / N_ROLLOUTS * 1e6:.1f} us per rollout; first call on a new grid "
          f"{first * 1e3:.1f} ms for 2)")
    print(f"  our loop of single rollouts         {loop_s * 1e3:8.1f} ms  -> batch "
          f"{loop_s / batch_s:.1f}x faster")
    print(f"  movement_primitives open_loop loop  {peer_s * 1e3:8.1f} ms  (positions only; "
          f"{args.peer} timed, scaled) -> batch {peer_s / batch_s:.0f}x faster")
    print(f"  batch vs loop: largest difference {worst:.1e} (relative to max(1, |x|))")


if __name__ == "__main__":
    main()

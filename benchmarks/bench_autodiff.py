"""Batched, differentiable rollouts (dmpkit.differentiable, JAX) beside loops of numpy rollouts.

Work: N = 1000 parameter sets of a 7-DOF, 50-kernel ``minjerk`` DMP (weights, goals, starts and
durations perturbed around a fitted model), 1000 steps each. Timed: the jit-compiled batched
recursion (:func:`dmp_rollout`), the closed form (:func:`prodmp_rollout`), a gradient of a
scalar of all the positions with respect to every parameter, against ``DiscreteDMP.rollout``
called once per parameter set and movement_primitives' ``DMP.open_loop`` (its own formulation
and integrator, so only its speed is comparable, not its trajectories).

Set-up: ``.venv/bin/pip install -e '.[autodiff,bench]'``; run in the default environment (JAX
and BLAS choose their threads). Wall-clock time (JAX computes on several threads), the minimum
over repeats; the loops are timed on ``--loop`` parameter sets and scaled to N, as printed.
"""

from __future__ import annotations

import argparse
import functools
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np
from _machine import cpu_description

import dmpkit.differentiable as ad
from dmpkit import DiscreteDMP

N, N_DOF, N_BASIS, N_STEPS = 1000, 7, 50, 1000


def best_of(fn, repeats: int) -> float:
    """Minimum wall time of ``fn()`` over ``repeats`` calls (s)."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def parameters(dmp: DiscreteDMP, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    scale = np.abs(dmp.weights_).max()
    weights = dmp.weights_ + 0.1 * scale * rng.standard_normal((n, *dmp.weights_.shape))
    goals = dmp.goal_ + 0.2 * rng.standard_normal((n, N_DOF))
    starts = dmp.start_ + 0.1 * rng.standard_normal((n, N_DOF))
    durations = rng.uniform(0.8, 1.2, n)
    return weights, goals, starts, durations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--loop", type=int, default=50, help="parameter sets timed in the loops")
    args = parser.parse_args()
    print(f"machine: {cpu_description()}; Python {platform.python_version()}, "
          f"jax {jax.__version__} on {jax.devices()[0].platform}")
    t = np.linspace(0.0, 1.0, 1000)
    r = 10 * t**3 - 15 * t**4 + 6 * t**5
    j = np.arange(N_DOF)[None, :]
    y = (0.2 + 0.05 * j) * r[:, None] + 0.1 * np.sin(np.pi * t[:, None]) ** 2 * np.sin(
        (1 + j % 4) * np.pi * t[:, None]
    )
    dmp = DiscreteDMP(N_BASIS).fit(t, y)
    weights, goals, starts, durations = parameters(dmp, N)
    grid = ad.dmp_grid(dmp, n_steps=N_STEPS)
    batched = [jnp.asarray(a) for a in (weights, goals, starts, durations)]
    rows = []
    for name, fn in (("dmp_rollout (recursion)", ad.dmp_rollout),
                     ("prodmp_rollout (closed form)", ad.prodmp_rollout)):
        compiled = jax.jit(functools.partial(fn, grid))
        t0 = time.perf_counter()
        jax.block_until_ready(compiled(*batched))
        first = time.perf_counter() - t0
        rows.append((name, best_of(lambda c=compiled: jax.block_until_ready(c(*batched)),
                                   args.repeats), first))

    def loss(w, g, y0, T):
        return jnp.sum(ad.dmp_rollout(grid, w, g, y0, T).y ** 2)

    gradient = jax.jit(jax.grad(loss, argnums=(0, 1, 2, 3)))
    t0 = time.perf_counter()
    jax.block_until_ready(gradient(*batched))
    first = time.perf_counter() - t0
    rows.append(("gradient of sum(y^2), all parameters",
                 best_of(lambda: jax.block_until_ready(gradient(*batched)), args.repeats), first))

    model = DiscreteDMP(N_BASIS).fit(t, y)
    n_loop = min(args.loop, N)

    def numpy_loop():
        for i in range(n_loop):
            model.weights_ = weights[i]
            model.rollout(start=starts[i], goal=goals[i], duration=durations[i],
                          dt=durations[i] / N_STEPS)

    numpy_time = best_of(numpy_loop, args.repeats) * N / n_loop
    rows.append((f"DiscreteDMP.rollout in a loop ({n_loop} timed, x{N / n_loop:g})",
                 numpy_time, None))
    try:
        from movement_primitives.dmp import DMP
    except ImportError:
        DMP = None
    if DMP is not None:
        peer = DMP(n_dims=N_DOF, execution_time=1.0, dt=0.001, n_weights_per_dim=N_BASIS)
        peer.imitate(t, y)

        def peer_loop():
            for i in range(n_loop):
                peer.configure(start_y=starts[i], goal_y=goals[i])
                peer.execution_time_ = durations[i]
                peer.open_loop()

        rows.append((f"movement_primitives DMP.open_loop in a loop ({n_loop} timed)",
                     best_of(peer_loop, args.repeats) * N / n_loop, None))
    print(f"N = {N} rollouts, {N_DOF} DOF, {N_BASIS} kernels, {N_STEPS} steps, float64, CPU")
    print(f"{'':56s} {'time (s)':>9s} {'first call':>11s} {'vs numpy loop':>14s}")
    for name, value, first in rows:
        first_text = f"{first:11.2f}" if first is not None else f"{'':11s}"
        print(f"{name:56s} {value:9.3f} {first_text} {numpy_time / value:13.1f}x")


if __name__ == "__main__":
    main()

"""Discrete DMPs beside movement_primitives and pydmps on the same work (issue 2).

Work: 30 DOF, 50 kernels, a 1000-sample demonstration; a 1000-step rollout; one online step;
and the LASA reproduction error of all three libraries with 50 kernels.

Set-up (the benchmark environment; the peers are not dmpkit dependencies)::

    .venv/bin/pip install numpy scipy cython pytransform3d wheel
    .venv/bin/pip install --no-build-isolation movement-primitives==0.9.1
    .venv/bin/pip install pydmps==0.2
    .venv/bin/python benchmarks/bench_discrete.py

Runs in the environment it is started in (no thread variables, no pinning): the user's default.
``run_all.py`` adds a pinned single-thread column and a column under a background load.
Timings are the minimum over repeats of process CPU time.
"""

from __future__ import annotations

import argparse
import itertools
import platform
import time
import warnings

import numpy as np
from _machine import cpu_description

from dmpkit import DiscreteDMP
from dmpkit.data.lasa import load_shape, shape_names

N_DOF, N_BASIS, N_SAMPLES = 30, 50, 1000


def paired_best(ours, peer, repeats: int, number: int = 1, peer_number: int = 1):
    """Minimum process time per call of ``ours`` and ``peer`` (s), their tries alternating.

    ``number`` (``peer_number``) calls per try, over ``repeats`` tries.

    Both see the same phases of a shared machine (a virtual machine's speed drifts by tens of
    per cent within a run), so their ratio is a same-moment ratio. Each try starts with one
    untimed call, so that both are timed with their data in the CPU's caches, as when each is
    timed alone (the other's work in between would otherwise evict it).
    """
    best = [np.inf, np.inf]
    for _ in range(repeats):
        for i, (fn, n) in enumerate(((ours, number), (peer, peer_number))):
            fn()
            t0 = time.process_time()
            for _ in range(n):
                fn()
            best[i] = min(best[i], (time.process_time() - t0) / n)
    return best[0], best[1]


def demo_30dof():
    t = np.linspace(0.0, 1.0, N_SAMPLES)
    u = t[:, None]
    j = np.arange(N_DOF)[None, :]
    blend = 10 * u**3 - 15 * u**4 + 6 * u**5
    y = (0.2 + 0.05 * j) * blend + 0.1 * np.sin(np.pi * u) ** 2 * np.sin((1 + j % 4) * np.pi * u)
    return t, y


def resampled(t: np.ndarray, y: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The movement ``(t, y)`` on ``n`` equally spaced samples (linear interpolation)."""
    grid = np.linspace(t[0], t[-1], n)
    return grid, np.stack([np.interp(grid, t, column) for column in y.T], axis=1)


def speed(repeats: int) -> list[tuple[str, float, float, str]]:
    from movement_primitives.dmp import DMP

    t, y = demo_30dof()
    rows = []
    ours = DiscreteDMP(N_BASIS, differentiation="gradient")
    ours_default = DiscreteDMP(N_BASIS)
    peer = DMP(n_dims=N_DOF, execution_time=1.0, dt=0.001, n_weights_per_dim=N_BASIS)
    fit_ours, fit_peer = paired_best(
        lambda: ours.fit(t, y), lambda: peer.imitate(t, y), repeats, 3, 3
    )
    fit_default, fit_peer_again = paired_best(
        lambda: ours_default.fit(t, y), lambda: peer.imitate(t, y), repeats, 3, 3
    )
    # The fit keeps its arrays for the last few grids, per sample count (any duration): the
    # rows above refit a grid fitted before. A first fit needs a sample count not seen before:
    # 1001, 1002, ... samples of the same movement, one per call, both libraries on the same.
    fresh = [resampled(t, y, N_SAMPLES + 1 + k) for k in range(3 * repeats + 2)]
    ours_next, peer_next = itertools.cycle(fresh), itertools.cycle(fresh)
    fit_first, fit_first_peer = paired_best(
        lambda: ours_default.fit(*next(ours_next)), lambda: peer.imitate(*next(peer_next)),
        repeats, 3, 3,
    )
    rows.append(("fit, finite differences (as the peer)", fit_ours, fit_peer, "imitate"))
    rows.append(("fit, default smoothed derivatives", fit_default, fit_peer_again, "imitate"))
    rows.append(
        ("fit, default, a sample count not fitted before", fit_first, fit_first_peer, "imitate")
    )
    peer.configure(start_y=y[0], goal_y=y[-1])
    roll_ours, roll_peer = paired_best(
        lambda: ours.rollout(dt=0.001), peer.open_loop, repeats, 3, 1
    )
    rows.append(("rollout, 1000 steps", roll_ours, roll_peer, "open_loop (rk4-cython)"))

    def peer_start():
        peer.reset()
        peer.configure(start_y=y[0], goal_y=y[-1])
        return y[0].copy(), np.zeros(N_DOF)

    # Steps: two movements of each in turn per try, the faster counting (the first warms up).
    best = np.full(3, np.inf)
    for _ in range(repeats):
        best = np.minimum(best, [
            per_step(ours.start, lambda r: (r.step(0.001), r)[1], 2),
            per_step(peer_start, lambda s: peer.step(*s), 2),
            per_step(peer_start, lambda s: peer.step(*s, step_function="euler-cython"), 2),
        ])
    step_ours, step_rk4, step_euler = best
    rows.append(("online step", step_ours, step_rk4, "step (rk4-cython, default)"))
    rows.append(("online step", step_ours, step_euler, "step (euler-cython)"))
    return rows


def per_step(start, step, repeats: int, n_steps: int = 1000) -> float:
    """Minimum over ``repeats`` fresh movements of the process time per ``step`` (s), each run
    over ``n_steps`` steps from ``start()`` (not timed): steps along the movement itself, where
    the kernels are active, not long after its end."""
    best = np.inf
    for _ in range(repeats):
        state = start()
        t0 = time.process_time()
        for _ in range(n_steps):
            state = step(state)
        best = min(best, (time.process_time() - t0) / n_steps)
    return best


def changing_dt_step(repeats: int, n_steps: int = 950) -> tuple[float, float]:
    """``DiscreteRunner.step`` with a ``dt`` jittered by +-5 % at every tick, and at a fixed one.

    A 2-DOF, 50-kernel model; the minimum over ``repeats`` runs of ``n_steps`` steps of the
    per-step time (s), jittered and fixed. There is no peer figure: the peer's step takes any
    ``dt`` at the cost of its fixed one (its integrator has no per-step constants to make).
    """
    t = np.linspace(0.0, 1.0, 500)
    dmp = DiscreteDMP(N_BASIS).fit(t, np.c_[np.sin(2.0 * t), t**2])
    dts = 0.001 * (1.0 + np.random.default_rng(0).uniform(-0.05, 0.05, n_steps))
    best = [np.inf, np.inf]
    for _ in range(repeats):
        for k, steps in enumerate((dts, np.full(n_steps, 0.001))):
            runner = dmp.start()
            for dt in steps[:20]:
                runner.step(float(dt))
            times = []
            for dt in steps[20:]:
                t0 = time.perf_counter()
                runner.step(float(dt))
                times.append(time.perf_counter() - t0)
            best[k] = min(best[k], float(np.min(times)))
    return best[0], best[1]


def relative_rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))) / np.max(np.ptp(b, axis=0)))


def lasa_errors(limit: int | None) -> dict[str, np.ndarray]:
    """Reproduction error of each library on every LASA demo (50 kernels, from positions)."""
    from movement_primitives.dmp import DMP
    from pydmps.dmp_discrete import DMPs_discrete

    errors: dict[str, list[float]] = {"dmpkit": [], "movement_primitives": [], "pydmps": []}
    for name in shape_names()[:limit]:
        for demo in load_shape(name):
            t, y = demo.t - demo.t[0], demo.y
            dt = float(np.mean(np.diff(t)))
            traj = DiscreteDMP(N_BASIS).fit(t, y).rollout(dt=dt)
            errors["dmpkit"].append(relative_rms(traj.y[: len(y)], y))
            peer = DMP(n_dims=2, execution_time=t[-1], dt=dt, n_weights_per_dim=N_BASIS)
            peer.imitate(t, y)
            peer.configure(start_y=y[0], goal_y=y[-1])
            _, y_peer = peer.open_loop()
            errors["movement_primitives"].append(relative_rms(y_peer[: len(y)], y))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                pd = DMPs_discrete(n_dmps=2, n_bfs=N_BASIS, dt=1.0 / len(y))
                pd.imitate_path(y_des=y.T)
                y_pd, _, _ = pd.rollout(timesteps=len(y))
            errors["pydmps"].append(relative_rms(y_pd, y))
    return {k: np.array(v) for k, v in errors.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--lasa-shapes", type=int, default=None, help="first N shapes only")
    args = parser.parse_args()
    print(f"machine: {cpu_description()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}")
    print(f"{'work':44s} {'dmpkit':>10s} {'peer':>10s} {'ratio':>7s}  peer call")
    for work, ours, peer, call in speed(args.repeats):
        print(f"{work:44s} {ours * 1e3:8.3f}ms {peer * 1e3:8.3f}ms {peer / ours:6.1f}x  "
              f"movement_primitives {call}")
    jittered, fixed = changing_dt_step(max(1, args.repeats // 5))
    print(f"DiscreteRunner.step, dt jittered by +-5 % every tick: {jittered * 1e6:.1f} us "
          f"(fixed dt: {fixed * 1e6:.2f} us; 2 DOF, 50 kernels, fastest step)")
    errors = lasa_errors(args.lasa_shapes)
    print("LASA reproduction error (RMS / extent), 50 kernels:")
    for name, e in errors.items():
        print(f"  {name:20s} median {100 * np.median(e):6.3f} %   worst {100 * e.max():6.3f} %"
              f"   ({e.size} demos)")


if __name__ == "__main__":
    main()

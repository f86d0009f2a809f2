"""ProMP figures for BENCHMARKS.md: dmpkit's ProMP and ProDMP beside movement_primitives' ProMP.

Run ``.venv/bin/python benchmarks/bench_promp.py [--quick] [--shapes NAME ...]``. On each LASA
shape (its 7 recorded demonstrations, 1000 samples each) it fits

- dmpkit's :class:`~dmpkit.ProMP` (25 kernels per DOF, ridge weights per demonstration),
- dmpkit's :class:`~dmpkit.ProDMP` (25 kernels, the ``minjerk`` DMP fitted per demonstration),
- movement_primitives' ``ProMP`` (0.9.1, 25 weights per DOF, its ``imitate``: EM over the
  weight distribution, at most 1000 iterations),

all on the phase ``t / duration`` of each demonstration, and prints per model

1. the reproduction of the mean: the RMS distance of the model's mean trajectory from the
   demonstrations' mean (on 200 phases), in % of the shape's extent;
2. the via-point conditioning error: conditioned with observation variance 1e-12 on the midpoint
   of demonstrations 2 and 5 at phase 0.5 (a point the demonstrations span), the distance of the
   conditioned mean from it there, in mm, and how far the mean moved elsewhere (at phases more
   than 0.1 from it), in mm;
3. the fit time, the time to draw 1000 sampled trajectories of 1000 steps, and the time of one
   mean rollout of 1000 steps (best of 5 each).

MP_PyTorch (the ``mp-pytorch`` package, 0.1.4, on PyPI) needs PyTorch, which the default
environment does not install: it is not measured here.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _machine import cpu_description

from dmpkit import ProDMP, ProMP
from dmpkit.data.lasa import load_shape, shape_names

N_BASIS = 25
N_STEPS = 1000
N_SAMPLES = 1000
VIA_PHASE = 0.5
NOISE = 1e-12


def _best(fn, repeats=5):
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def _on_phase(demos, z):
    out = []
    for d in demos:
        zd = (d.t - d.t[0]) / d.duration
        out.append(np.stack([np.interp(z, zd, d.y[:, j]) for j in range(d.n_dof)], axis=1))
    return np.array(out)


def _dmpkit_promp(demos, target, z):
    model = ProMP(N_BASIS)
    fit = _best(lambda: model.fit(demos), 1)
    t = z * model.duration_
    mean = model.distribution(t)[0]
    t_via = np.array([VIA_PHASE * model.duration_])
    conditioned, report = model.condition(t_via, target[None], noise=NOISE)
    via = float(np.abs(conditioned.distribution(t_via)[0][0] - target).max())
    sample = _best(lambda: model.sample(N_SAMPLES, dt=model.duration_ / (N_STEPS - 1), rng=0))
    rollout = _best(lambda: model.rollout(dt=model.duration_ / (N_STEPS - 1)), 5)
    return mean, via, report.max_shift_away, fit, sample, rollout


def _dmpkit_prodmp(demos, target, z):
    model = ProDMP(N_BASIS)
    fit = _best(lambda: model.fit(demos), 1)
    dt = model.duration_ / (N_STEPS - 1)
    t, mean, _ = model.distribution(dt=dt)
    mean = np.stack([np.interp(z * model.duration_, t, mean[:, j]) for j in range(2)], axis=1)
    t_via = np.array([VIA_PHASE * model.duration_])
    conditioned, report = model.condition(t_via, target[None], noise=NOISE, dt=dt)
    grid = np.union1d(np.arange(N_STEPS) * dt, t_via)
    operator, offset = conditioned.operator(grid)
    k = int(np.searchsorted(grid, t_via[0]))
    reached = (operator @ conditioned.mean_ + offset).reshape(grid.size, 2)[k]
    via = float(np.abs(reached - target).max())
    sample = _best(lambda: model.sample(N_SAMPLES, dt=dt, rng=0))
    rollout = _best(lambda: model.rollout(dt=dt), 5)
    return mean, via, report.max_shift_away, fit, sample, rollout


def _movement_primitives(demos, target, z):
    from movement_primitives.promp import ProMP as MPProMP

    n = min(d.t.size for d in demos)
    phases = np.array([np.linspace(0.0, 1.0, n) for _ in demos])
    ys = _on_phase(demos, phases[0])
    model = MPProMP(2, N_BASIS)
    fit = _best(lambda: model.imitate(phases, ys), 1)
    mean = model.mean_trajectory(z)
    conditioned = model.condition_position(target, NOISE * np.eye(2), VIA_PHASE, 1.0)
    # Its mean_trajectory divides the times by their largest (a sequence always ends at phase
    # 1): the via phase is read off the full grid, which holds it.
    at = int(np.argmin(np.abs(z - VIA_PHASE)))
    via = float(np.abs(conditioned.mean_trajectory(z)[at] - target).max())
    away = np.abs(z - VIA_PHASE) > 0.1
    shift = np.abs(conditioned.mean_trajectory(z) - mean)[away].max()
    grid = np.linspace(0.0, 1.0, N_STEPS)
    rng = np.random.RandomState(0)
    sample = _best(lambda: model.sample_trajectories(grid, N_SAMPLES, rng))
    rollout = _best(lambda: model.mean_trajectory(grid), 5)
    return mean, via, float(shift), fit, sample, rollout


MODELS = {
    "dmpkit ProMP": _dmpkit_promp,
    "dmpkit ProDMP": _dmpkit_prodmp,
    "movement_primitives ProMP": _movement_primitives,
}


def run(shapes) -> dict:
    z = np.linspace(0.0, 1.0, 201)  # holds the via phase 0.5
    rows = {name: [] for name in MODELS}
    for shape in shapes:
        demos = load_shape(shape)
        on_phase = _on_phase(demos, z)
        demo_mean = on_phase.mean(axis=0)
        extent = float(np.ptp(on_phase.reshape(-1, 2), axis=0).max())
        target = 0.5 * (_on_phase(demos, np.array([VIA_PHASE]))[1, 0]
                        + _on_phase(demos, np.array([VIA_PHASE]))[4, 0])
        for name, fn in MODELS.items():
            mean, via, shift, fit, sample, rollout = fn(demos, target, z)
            rms = float(np.sqrt(np.mean(np.sum((mean - demo_mean) ** 2, axis=1))))
            rows[name].append((100.0 * rms / extent, via, shift, fit, sample, rollout))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three shapes")
    parser.add_argument("--shapes", nargs="+", help="LASA shapes (default: all 30)")
    args = parser.parse_args()
    shapes = args.shapes or (["Angle", "CShape", "Sshape"] if args.quick else shape_names())
    print(f"machine: {cpu_description()}")
    print(f"LASA shapes: {len(shapes)}, 7 demonstrations each; {N_BASIS} kernels per DOF")
    rows = run(shapes)
    print(
        f"{'model':<27}{'mean err % (median, max)':>26}{'via err mm (max)':>18}"
        f"{'moved mm (median)':>19}{'fit ms':>9}{'1000 samples ms':>17}{'rollout ms':>12}"
    )
    for name, values in rows.items():
        a = np.array(values)
        print(
            f"{name:<27}{np.median(a[:, 0]):>13.3f}, {a[:, 0].max():>10.3f}"
            f"{a[:, 1].max():>18.2e}{np.median(a[:, 2]):>19.3f}"
            f"{1e3 * np.median(a[:, 3]):>9.1f}{1e3 * np.median(a[:, 4]):>17.1f}"
            f"{1e3 * np.median(a[:, 5]):>12.3f}"
        )


if __name__ == "__main__":
    main()

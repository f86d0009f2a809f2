"""ProMP figures for BENCHMARKS.md: dmpkit's ProMP and ProDMP, movement_primitives, MP_PyTorch.

Run ``.venv/bin/python benchmarks/bench_promp.py [--quick] [--shapes NAME ...]``. On each LASA
shape (its 7 recorded demonstrations, 1000 samples each) it fits

- dmpkit's :class:`~dmpkit.ProMP` (25 kernels per DOF, ridge weights per demonstration),
- dmpkit's :class:`~dmpkit.ProDMP` (25 kernels, the ``minjerk`` DMP fitted per demonstration),
- movement_primitives' ``ProMP`` (0.9.1, 25 weights per DOF, its ``imitate``: EM over the
  weight distribution, at most 1000 iterations),
- MP_PyTorch's ``ProMP`` and ``ProDMP`` (``mp-pytorch`` 0.1.4, 25 kernels per DOF, its
  ``learn_mp_params_from_trajs`` per demonstration, then the weights' sample mean and covariance
  plus a ridge of 1e-6) when ``--mp-pytorch PYTHON`` (or the environment variable
  ``MP_PYTORCH_PYTHON``) names an interpreter that has it,

all on the phase ``t / duration`` of each demonstration, and prints per model

1. the reproduction of the mean: the RMS distance of the model's mean trajectory from the
   demonstrations' mean (on 200 phases), in % of the shape's extent;
2. the via-point conditioning error: conditioned with observation variance 1e-12 on the midpoint
   of demonstrations 2 and 5 at phase 0.5 (a point the demonstrations span), the distance of the
   conditioned mean from it there, in mm, and how far the mean moved elsewhere (at phases more
   than 0.1 from it), in mm;
3. the fit time, the time to draw 1000 sampled trajectories of 1000 steps, and the time of one
   mean rollout of 1000 steps (best of 5 each).

MP_PyTorch needs PyTorch, which the project's environments do not install (and which its extras
do not name). Give it a virtual environment of its own::

    python3 -m venv /tmp/mpvenv
    /tmp/mpvenv/bin/pip install numpy scipy mp-pytorch torch matplotlib addict
    .venv/bin/python benchmarks/bench_promp.py --mp-pytorch /tmp/mpvenv/bin/python

The demonstrations, resampled to 1001 equally spaced phases, go to that interpreter in an
``.npz`` file; ``benchmarks/mp_pytorch_runner.py`` (which imports no dmpkit) fits and times the
models there and hands back JSON. MP_PyTorch has no conditioning of its own: the runner
conditions the Gaussian over its weights on its basis matrix and rolls the result out with
MP_PyTorch. Without an interpreter the MP_PyTorch rows are left out, and the output says why.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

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


MP_PYTORCH_PHASES = np.linspace(0.0, 1.0, 1001)  # holds the phases of the evaluation grid


def _mp_pytorch(python, shapes, z):
    """MP_PyTorch's rows, from benchmarks/mp_pytorch_runner.py run by ``python``."""
    with tempfile.TemporaryDirectory() as tmp:
        demos_path, out_path = Path(tmp) / "demos.npz", Path(tmp) / "out.json"
        arrays = {}
        for i, shape in enumerate(shapes):
            demos = load_shape(shape)
            mid = _on_phase(demos, np.array([VIA_PHASE]))
            arrays[f"ys_{i}"] = _on_phase(demos, MP_PYTORCH_PHASES)
            arrays[f"target_{i}"] = 0.5 * (mid[1, 0] + mid[4, 0])
        np.savez(
            demos_path, times=MP_PYTORCH_PHASES, z=z, grid=np.linspace(0.0, 1.0, N_STEPS),
            via_phase=VIA_PHASE, noise=NOISE, n_basis=N_BASIS, n_samples=N_SAMPLES,
            shapes=np.array(shapes), **arrays,
        )
        runner = Path(__file__).with_name("mp_pytorch_runner.py")
        subprocess.run([python, str(runner), str(demos_path), str(out_path)], check=True)
        out = json.loads(out_path.read_text())
    print(f"MP_PyTorch: torch {out['torch']}, {out['threads']} threads, CPU, float64")
    return {
        name: [(np.array(r[0]), *r[1:]) for r in values]
        for name, values in out["models"].items()
    }


def run(shapes, mp_pytorch=None) -> dict:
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
    if mp_pytorch is None:
        return rows
    for name, values in _mp_pytorch(mp_pytorch, shapes, z).items():
        rows[name] = []
        for shape, (mean, via, shift, fit, sample, rollout) in zip(shapes, values, strict=True):
            on_phase = _on_phase(load_shape(shape), z)
            extent = float(np.ptp(on_phase.reshape(-1, 2), axis=0).max())
            rms = float(np.sqrt(np.mean(np.sum((mean - on_phase.mean(axis=0)) ** 2, axis=1))))
            rows[name].append((100.0 * rms / extent, via, shift, fit, sample, rollout))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three shapes")
    parser.add_argument("--shapes", nargs="+", help="LASA shapes (default: all 30)")
    parser.add_argument(
        "--mp-pytorch", metavar="PYTHON", default=os.environ.get("MP_PYTORCH_PYTHON"),
        help="an interpreter with mp-pytorch and torch (default: $MP_PYTORCH_PYTHON)",
    )
    args = parser.parse_args()
    shapes = args.shapes or (["Angle", "CShape", "Sshape"] if args.quick else shape_names())
    print(f"machine: {cpu_description()}")
    print(f"LASA shapes: {len(shapes)}, 7 demonstrations each; {N_BASIS} kernels per DOF")
    if args.mp_pytorch is None:
        print("MP_PyTorch not measured: no interpreter given (--mp-pytorch PYTHON or "
              "MP_PYTORCH_PYTHON); it needs PyTorch, which this environment does not install")
    rows = run(shapes, args.mp_pytorch)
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

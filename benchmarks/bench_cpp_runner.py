"""Time per online step of the C++ runner (cpp/) beside the Python runner, same model files.

Work: 7 DOF, 50 kernels (DiscreteDMP, minjerk, and RhythmicDMP), a pose DMP (6 DOF, 50 kernels)
and a periodic pose DMP, fitted to synthesised movements; steps of 1 ms. The C++ figure is the
minimum over 7 runs of 20,000 steps (a fresh runner each) of the process CPU time; the Python
one the minimum over 3 runs of 20,000 ``runner.step(0.001)`` of the process CPU time, numba
compiled. CPU time, not wall time: on a shared machine the wall clock also counts the other
processes' turns.

    .venv/bin/python benchmarks/bench_cpp_runner.py

Needs cmake and a C++17 compiler; builds cpp/ with -O2 (``DMPKIT_BUILD_BENCHMARKS=ON``) into a
temporary folder.
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from _machine import cpu_description

from dmpkit import DiscreteDMP
from dmpkit.data.modelfile import load_model, save_model
from dmpkit.numerics import quaternion as quat
from dmpkit.primitives.cartesian_discrete import CartesianDMP
from dmpkit.primitives.cartesian_periodic import PeriodicCartesianDMP
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP

ROOT = Path(__file__).resolve().parents[1]
N_STEPS = 20_000
DT = 0.001


def models():
    """Synthesised demonstrations (sums of sinusoids and minimum-jerk profiles)."""
    t = np.linspace(0.0, 2.0, 1001)
    s = t / 2.0
    mj = s**3 * (10.0 + s * (-15.0 + 6.0 * s))
    y = np.stack([0.1 * j + (0.5 + 0.1 * j) * mj + 0.05 * np.sin(2 * np.pi * (j + 1) * s)
                  for j in range(7)], axis=1)
    tp = np.linspace(0.0, 4.0, 2001)
    yr = np.stack([np.sin(2 * np.pi * tp + j) + 0.2 * np.cos(4 * np.pi * tp) for j in range(7)],
                  axis=1)
    pos = np.c_[0.3 + 0.2 * mj, 0.1 * mj, 0.5 - 0.1 * mj]
    q = quat.exp(np.c_[0.4 * mj, -0.3 * mj, 0.2 * mj + 0.1])
    posp = np.c_[0.3 + 0.1 * np.sin(2 * np.pi * tp), 0.1 * np.cos(2 * np.pi * tp), 0.5 + 0 * tp]
    rp = np.c_[0.2 * np.sin(2 * np.pi * tp), 0.1 * np.cos(2 * np.pi * tp), 0.05 + 0 * tp]
    return {
        "DiscreteDMP (7 DOF, 50 kernels)": DiscreteDMP(50).fit(t, y),
        "RhythmicDMP (7 DOF, 50 kernels)": RhythmicDMP(50).fit(tp, yr),
        "CartesianDMP (50 kernels)": CartesianDMP(50).fit(t, pos, q),
        "PeriodicCartesianDMP (50 kernels)": PeriodicCartesianDMP(50).fit(tp, posp, quat.exp(rp)),
    }


def python_step_ns(model) -> float:
    best = np.inf
    for _ in range(3):
        runner = model.start()
        t0 = time.process_time()
        for _ in range(N_STEPS):
            runner.step(DT)
        best = min(best, (time.process_time() - t0) / N_STEPS)
    return best * 1e9


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        build = Path(folder) / "build"
        subprocess.run(["cmake", "-S", str(ROOT / "cpp"), "-B", str(build),
                        "-DCMAKE_BUILD_TYPE=Release", "-DDMPKIT_BUILD_BENCHMARKS=ON",
                        "-DDMPKIT_BUILD_TESTS=OFF"], check=True, capture_output=True)
        subprocess.run(["cmake", "--build", str(build)], check=True, capture_output=True)
        print(cpu_description())
        print(f"{'model':36s} {'C++ ns/step':>12s} {'Python ns/step':>15s}")
        for name, model in models().items():
            path = save_model(model, Path(folder) / "m.json")
            out = subprocess.run([str(build / "dmpkit_step_time"), str(path), repr(DT),
                                  str(N_STEPS)], check=True, capture_output=True, text=True)
            cpp = float(out.stdout.split()[1])
            print(f"{name:36s} {cpp:12.0f} {python_step_ns(load_model(path)):15.0f}")


if __name__ == "__main__":
    main()

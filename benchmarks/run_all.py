"""Every speed ratio of the discrete and rhythmic benchmarks, with its target, in one run.

Run on any machine: ``.venv/bin/python benchmarks/run_all.py`` (``--repeats N`` for more or fewer
repeats). Each line is a same-run ratio (the peer's time over dmpkit's, above 1: dmpkit is faster;
for "rhythmic / discrete" the quotient of dmpkit's own two steps) and whether it meets its target.
The peers (movement_primitives 0.9.1 with its compiled Cython steps, pydmps 0.2) come with the
``bench`` extra; movement_primitives compiles its steps only when Cython is already installed
where it is built, hence two commands::

    .venv/bin/pip install cython pytransform3d wheel
    .venv/bin/pip install --no-build-isolation -e '.[bench]'

``movement_primitives.dmp._dmp.DMP_STEP_FUNCTIONS`` then lists ``rk4-cython``.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402

import numpy as np  # noqa: E402
from _machine import cpu_description  # noqa: E402
from bench_discrete import speed  # noqa: E402
from bench_rhythmic import step_times  # noqa: E402

TARGETS = {
    "fit, finite differences (as the peer)": None,
    "fit, default smoothed derivatives": 5.0,
    "fit, default, a sample count not fitted before": 5.0,
    "rollout, 1000 steps": 30.0,
    "online step/step (rk4-cython, default)": 10.0,
    "online step/step (euler-cython)": 5.0,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    print(f"machine: {cpu_description()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}")
    lines = []
    for work, ours, peer, call in speed(args.repeats):
        key = work if work in TARGETS else f"{work}/{call}"
        times = f"dmpkit {ours * 1e6:.1f} us, peer {peer * 1e6:.1f} us"
        lines.append((f"{work} vs movement_primitives {call}", times, peer / ours,
                      TARGETS.get(key), ">="))
    rhythmic, discrete = step_times(args.repeats)
    times = f"rhythmic {rhythmic * 1e6:.2f} us, discrete {discrete * 1e6:.2f} us"
    lines.append(("RhythmicRunner.step / DiscreteRunner.step, 30 DOF, 25 kernels", times,
                  rhythmic / discrete, 2.0, "<="))
    for name, times, ratio, target, sense in lines:
        if target is None:
            verdict = ""
        else:
            met = ratio >= target if sense == ">=" else ratio <= target
            verdict = f"target {sense} {target:g}x: {'met' if met else 'NOT met'}"
        print(f"ratio {ratio:6.2f}x  {name} ({times})  {verdict}")


if __name__ == "__main__":
    main()

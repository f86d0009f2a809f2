"""Speed and memory of reading trajectory files and of learning from a stream (issue 15).

Measures, in one run:

* ``read_csv`` of a synthetic 2,000,000-row CSV (time and 3 DOF, written by ``write_csv``):
  wall time (best of 3) and peak memory traced by ``tracemalloc`` (numpy's arrays included);
  beside it the row-by-row parser that the reader falls back on to name a bad line (the reader's
  algorithm before the vectorised pass), on the first 200,000 rows;
* ``StreamingDMP`` fed 100,000 samples one ``update`` at a time (2 DOF, 50 kernels, LWR): time
  per update, the size of the stream's state (``pickle``) after 1,000, 10,000 and 100,000
  samples, and the largest difference of its weights from ``DiscreteDMP(learner="lwr").fit``
  on the same recording, relative to the largest weight.

The data are synthetic (a minimum-jerk reach plus a sine, uniformly sampled). Run:
``.venv/bin/python benchmarks/bench_io.py`` (``--quick`` for sizes ten times smaller).
"""

from __future__ import annotations

import argparse
import pickle
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
from _machine import cpu_description

from dmpkit import DiscreteDMP, Trajectory
from dmpkit.data.io import _checked_rows, _find_header, read_csv, write_csv
from dmpkit.primitives.streaming import StreamingDMP


def synthetic(n: int, n_dof: int) -> Trajectory:
    t = np.linspace(0.0, 1.0, n)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    y = np.column_stack([s * (j + 1) + 0.1 * np.sin(2 * np.pi * (j + 1) * t) for j in range(n_dof)])
    return Trajectory(t, y)


def best_of(func, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)


def peak_memory(func) -> float:
    tracemalloc.start()
    func()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak


def bench_csv(n_rows: int, n_slow: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.csv"
        traj = synthetic(n_rows, 3)
        write_s = best_of(lambda: write_csv(path, traj), 1)
        size = path.stat().st_size
        read_s = best_of(lambda: read_csv(path), 3)
        peak = peak_memory(lambda: read_csv(path))
        assert read_csv(path) == traj
        small = Path(tmp) / "small.csv"
        write_csv(small, synthetic(n_slow, 3))
        line, header, _ = _find_header(small)
        slow_s = best_of(lambda: _checked_rows(small, line, header), 1)
    print(f"CSV: {n_rows} rows x 4 columns, {size / 1e6:.0f} MB; write_csv {write_s:.2f} s")
    print(f"  read_csv (vectorised) {read_s:.2f} s = {n_rows / read_s / 1e6:.2f} M rows/s, peak "
          f"traced memory {peak / 2**20:.0f} MiB ({peak / size:.2f} x the file)")
    print(f"  row-by-row parser on {n_slow} rows {slow_s:.2f} s = {n_slow / slow_s / 1e6:.3f} M "
          f"rows/s; vectorised / row-by-row speed {n_rows / read_s / (n_slow / slow_s):.0f}x")


def bench_stream(n: int) -> None:
    demo = synthetic(n, 2)
    dmp = DiscreteDMP(50)
    stream = StreamingDMP(dmp, demo.duration)
    checkpoints = {n // 100: None, n // 10: None, n: None}
    start = time.perf_counter()
    for k in range(n):
        stream.update(demo.t[k], demo.y[k])
        if k + 1 in checkpoints:
            checkpoints[k + 1] = len(pickle.dumps(stream))
    per_update = (time.perf_counter() - start) / n
    learned = stream.to_dmp()
    # The batch fit on the stream's own derivative estimates (backward differences).
    times = demo.t
    from dmpkit.primitives.streaming import backward_derivative

    yd = backward_derivative(times[:0], demo.y[:0], times, demo.y)
    ydd = backward_derivative(times[:0], yd[:0], times, yd)
    batch = DiscreteDMP(50, learner="lwr").fit(times, demo.y, yd, ydd)
    diff = np.abs(learned.weights_ - batch.weights_).max() / np.abs(batch.weights_).max()
    sizes = ", ".join(f"{size / 1024:.1f} KiB after {m}" for m, size in checkpoints.items())
    print(f"StreamingDMP (2 DOF, 50 kernels, lwr): {n} updates, {per_update * 1e6:.0f} us per "
          f"update; state {sizes}")
    print(f"  weights vs the batch LWR fit: largest difference {diff:.2e} of the largest weight")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="sizes ten times smaller")
    args = parser.parse_args()
    scale = 10 if args.quick else 1
    print(f"machine: {cpu_description()}, numpy {np.__version__}")
    bench_csv(2_000_000 // scale, 200_000 // scale)
    bench_stream(100_000 // scale)


if __name__ == "__main__":
    main()

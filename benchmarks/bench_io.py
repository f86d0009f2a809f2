"""Speed and memory of reading trajectory files and of learning from a stream (issue 15).

Measures, in one run:

* ``write_csv`` of a synthetic 2,000,000-row CSV (time and 3 DOF): wall and CPU time, beside
  the ``repr``-per-cell writer it replaced (the text is the same) on the first 200,000 rows;
* ``read_csv`` of that file: wall time (best of 3) and peak memory traced by ``tracemalloc``
  (numpy's arrays included); and of the same file with a bad cell (``1_0``) in its last row:
  the time until it is refused, naming the line, and the peak memory meanwhile;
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
from dmpkit.data.io import FileFormatError, read_csv, write_csv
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
        write_csv(Path(tmp) / "warm.csv", synthetic(10, 3))  # compiles the formatter (once)
        cpu = time.process_time()
        write_s = best_of(lambda: write_csv(path, traj), 1)
        write_cpu = time.process_time() - cpu
        size = path.stat().st_size
        table = np.column_stack([traj.t, traj.y])[:n_slow].tolist()
        cpu = time.process_time()
        repr_s = best_of(
            lambda: "".join(",".join(map(repr, row)) + "\n" for row in table).encode(), 1
        )
        repr_cpu = time.process_time() - cpu
        read_s = best_of(lambda: read_csv(path), 3)
        peak = peak_memory(lambda: read_csv(path))
        assert read_csv(path) == traj
        text = path.read_bytes()
        cut = text.rstrip(b"\n").rfind(b"\n") + 1
        cells = text[cut:].split(b",")
        cells[2] = b"1_0"
        path.write_bytes(text[:cut] + b",".join(cells))
        del text

        def refused():
            try:
                read_csv(path)
            except FileFormatError as exc:
                assert f"line {n_rows + 1}:" in str(exc)
                return
            raise AssertionError("the bad cell was read")

        bad_s = best_of(refused, 3)
        bad_peak = peak_memory(refused)
    print(f"CSV: {n_rows} rows x 4 columns, {size / 1e6:.0f} MB")
    print(f"  write_csv {write_s:.2f} s wall, {write_cpu:.2f} s CPU; the repr-per-cell writer on "
          f"{n_slow} rows {repr_s:.2f} s wall, {repr_cpu:.2f} s CPU "
          f"(x {n_rows / n_slow:.0f}: {repr_s * n_rows / n_slow:.1f} s, "
          f"{repr_cpu * n_rows / n_slow:.1f} s CPU)")
    print(f"  read_csv {read_s:.2f} s = {n_rows / read_s / 1e6:.2f} M rows/s, peak "
          f"traced memory {peak / 2**20:.0f} MiB ({peak / size:.2f} x the file)")
    print(f"  bad cell in the last row refused in {bad_s:.2f} s ({bad_s / read_s:.2f} x the read), "
          f"peak traced memory {bad_peak / 2**20:.0f} MiB")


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

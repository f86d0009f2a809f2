"""Every speed ratio of the discrete and rhythmic benchmarks, with its target, in three settings.

Run on any machine: ``.venv/bin/python benchmarks/run_all.py`` (``--repeats N`` for more or fewer
repeats, ``--no-start`` to leave out the start-up figures). Each line is a same-run ratio (the
peer's time over dmpkit's, above 1: dmpkit is faster; for "rhythmic / discrete" the quotient of
dmpkit's own two steps) and whether it meets its target, in three columns, each measured in a
fresh child process of this script:

- **default**: the environment the script was started in, unchanged (no thread variables, no
  pinning): what a user gets;
- **pinned 1-thread**: the child re-executed with ``OPENBLAS_NUM_THREADS=1``,
  ``OMP_NUM_THREADS=1``, ``MKL_NUM_THREADS=1`` and pinned to one core (``sched_setaffinity``, as
  ``taskset -c`` does); only this column sets them;
- **background load**: the default environment while a busy-loop process keeps one core busy
  (pinned to that core; started before and stopped after the measurement).

Then, in fresh processes of the default environment (median of several): the first fit of a
process (kernels loaded from the compile cache) beside the peer's, ``import dmpkit``,
``dmpkit --help``, ``dmpkit info`` and a runner's ``start()`` with an empty compile cache.
The first line printed is the CPU model and the load average.

The peers (movement_primitives 0.9.1 with its compiled Cython steps, pydmps 0.2) come with the
``bench`` extra; movement_primitives compiles its steps only when Cython is already installed
where it is built, hence two commands::

    .venv/bin/pip install cython pytransform3d wheel
    .venv/bin/pip install --no-build-isolation -e '.[bench]'

``movement_primitives.dmp._dmp.DMP_STEP_FUNCTIONS`` then lists ``rk4-cython``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

TARGETS = {
    "fit, finite differences (as the peer)": None,
    "fit, default smoothed derivatives": 20.0,
    "fit, default smoothed derivatives, 7 DOF": 20.0,
    "fit, default, a sample count not fitted before": 5.0,
    "rollout, 1000 steps": 30.0,
    "online step/step (rk4-cython, default)": 10.0,
    "online step/step (euler-cython)": 5.0,
}
#: Targets of the background-load column where they differ from the others.
LOADED_TARGETS = {
    "fit, default smoothed derivatives": 10.0,
    "fit, default smoothed derivatives, 7 DOF": 10.0,
}
COLUMNS = ("default", "pinned 1-thread", "background load")
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def fit_7dof(repeats: int) -> tuple[float, float]:
    """Best per-fit times (s) of dmpkit and the peer on the first 7 DOF of the 30-DOF movement."""
    from bench_discrete import N_BASIS, demo_30dof, paired_best
    from movement_primitives.dmp import DMP

    from dmpkit import DiscreteDMP

    t, y = demo_30dof()
    y7 = y[:, :7].copy()
    ours = DiscreteDMP(N_BASIS)
    peer = DMP(n_dims=7, execution_time=1.0, dt=0.001, n_weights_per_dim=N_BASIS)
    return paired_best(lambda: ours.fit(t, y7), lambda: peer.imitate(t, y7), repeats, 3, 3)


def measure(repeats: int) -> list[dict]:
    """The ratios of this process (one column), as dicts: work, ours (s), peer (s), sense."""
    from bench_discrete import speed
    from bench_rhythmic import step_times

    rows = []
    for work, ours, peer, call in speed(repeats):
        key = work if work in TARGETS else f"{work}/{call}"
        rows.append({"work": key, "label": f"{work} vs movement_primitives {call}",
                     "ours": ours, "peer": peer, "sense": ">="})
        if work == "fit, default smoothed derivatives":
            a, b = fit_7dof(repeats)
            rows.append({"work": f"{work}, 7 DOF",
                         "label": f"{work}, 7 DOF vs movement_primitives imitate",
                         "ours": a, "peer": b, "sense": ">="})
    rhythmic, discrete = step_times(repeats)
    rows.append({"work": "rhythmic/discrete", "label": "RhythmicRunner.step / "
                 "DiscreteRunner.step, 30 DOF, 25 kernels", "ours": discrete, "peer": rhythmic,
                 "sense": "<="})
    return rows


def child(column: str, repeats: int) -> list[dict]:
    """Run one column in a fresh process of this script and return its rows."""
    env = dict(os.environ)
    preexec = None
    busy = None
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    if column == "pinned 1-thread":
        env.update({name: "1" for name in THREAD_VARIABLES})
        if cores:
            core = cores[-1]
            preexec = lambda: os.sched_setaffinity(0, {core})  # noqa: E731
    if column == "background load":
        pin = (lambda: os.sched_setaffinity(0, {cores[0]})) if cores else None
        busy = subprocess.Popen([sys.executable, "-c", "while True: pass"], preexec_fn=pin)
        time.sleep(0.5)
    try:
        out = subprocess.run(
            [sys.executable, str(Path(__file__).resolve()), "--child", "--repeats",
             str(repeats)], env=env, preexec_fn=preexec, capture_output=True, text=True,
            check=True,
        ).stdout
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()
    return json.loads(out.strip().splitlines()[-1])


def fresh_seconds(code: str, runs: int, env: dict | None = None, line: int = -1) -> float:
    """Median over ``runs`` fresh processes of the seconds ``code`` prints on its line ``line``."""
    values = []
    for _ in range(runs):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, env=env, cwd=HERE).stdout
        values.append(float(out.strip().splitlines()[line]))
    return sorted(values)[len(values) // 2]


def process_seconds(argv: list[str], runs: int) -> float:
    """Median over ``runs`` of the wall-clock seconds of a whole process running ``argv``."""
    values = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(argv, capture_output=True, check=True)
        values.append(time.perf_counter() - t0)
    return sorted(values)[len(values) // 2]


_DATA = "from bench_discrete import demo_30dof; t, y = demo_30dof(); "
_FIRST_OURS = (
    "import time; " + _DATA + "t0 = time.perf_counter(); from dmpkit import DiscreteDMP; "
    "t1 = time.perf_counter(); DiscreteDMP(50).fit(t, y); t2 = time.perf_counter(); "
    "print(t2 - t1); print(t2 - t0)"
)
_FIRST_PEER = (
    "import time; " + _DATA + "t0 = time.perf_counter(); from movement_primitives.dmp import DMP; "
    "p = DMP(n_dims=30, execution_time=1.0, dt=0.001, n_weights_per_dim=50); "
    "t1 = time.perf_counter(); p.imitate(t, y); t2 = time.perf_counter(); "
    "print(t2 - t1); print(t2 - t0)"
)
_IMPORT = "import time; t0 = time.perf_counter(); import dmpkit; print(time.perf_counter() - t0)"
_START = (
    _DATA + "import time; from dmpkit import DiscreteDMP; d = DiscreteDMP(50).fit(t, y); "
    "t0 = time.perf_counter(); d.start(); print(time.perf_counter() - t0)"
)


def start_figures(runs: int) -> list[tuple[str, float, float | None]]:
    """First fits, imports and starts in fresh processes: (what, seconds, target seconds)."""
    figures = [
        ("first fit of a process, dmpkit (30 DOF, compile cache warm)",
         fresh_seconds(_FIRST_OURS, runs, line=-2), None),
        ("first fit of a process, movement_primitives imitate",
         fresh_seconds(_FIRST_PEER, runs, line=-2), None),
        ("import and first fit of a process, dmpkit", fresh_seconds(_FIRST_OURS, runs), None),
        ("import and first fit of a process, movement_primitives",
         fresh_seconds(_FIRST_PEER, runs), None),
        ("import dmpkit", fresh_seconds(_IMPORT, runs), 0.3),
        ("dmpkit --help (whole process)",
         process_seconds([sys.executable, "-m", "dmpkit.cli", "--help"], runs), 0.5),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp) / "m.json"
        subprocess.run([sys.executable, "-c", _DATA + "from dmpkit import DiscreteDMP, "
                        f"save_model; save_model(DiscreteDMP(50).fit(t, y), {str(model)!r})"],
                       check=True, cwd=HERE)
        figures.append(("dmpkit info m.json (whole process)", process_seconds(
            [sys.executable, "-m", "dmpkit.cli", "info", str(model)], runs), 0.5))
        starts = []
        for k in range(max(1, runs // 3)):
            env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / f"cache{k}"))
            starts.append(fresh_seconds(_START, 1, env))
        figures.append(("DiscreteRunner start(), empty compile cache (after a fit)",
                        sorted(starts)[len(starts) // 2], None))
    figures.append(("DiscreteRunner start(), compile cache warm", fresh_seconds(_START, runs),
                    None))
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-start", action="store_true", help="leave out start-up figures")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(measure(args.repeats)))
        return
    import numpy as np
    from _machine import cpu_description

    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"machine: {cpu_description()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}; load average {load} (1, 5, 15 min) at the start")
    set_here = [name for name in THREAD_VARIABLES if name in os.environ]
    print("default column: " + (f"the caller's {', '.join(set_here)}" if set_here else
                                "no thread variables set, not pinned"))
    print("pinned column: the same script re-executed with OPENBLAS/OMP/MKL_NUM_THREADS=1, "
          "pinned to one core; background column: a busy loop pinned to one core")
    t0 = time.perf_counter()
    columns = {name: child(name, args.repeats) for name in COLUMNS}
    print(f"{'ratio (times dmpkit / peer)':60s} " + " | ".join(f"{c:>28s}" for c in COLUMNS))
    for k, row in enumerate(columns["default"]):
        cells = []
        for name in COLUMNS:
            r = columns[name][k]
            ratio = r["peer"] / r["ours"]
            target = (LOADED_TARGETS if name == "background load" else {}).get(
                row["work"], TARGETS.get(row["work"], 2.0 if row["sense"] == "<=" else None))
            met = "" if target is None else (
                " ok" if (ratio >= target if row["sense"] == ">=" else ratio <= target)
                else " NOT")
            unit, scale = ("us", 1e6) if r["ours"] < 1e-4 else ("ms", 1e3)
            cells.append(f"{ratio:6.2f}x{met:4s} ({r['ours'] * scale:.3g}/"
                         f"{r['peer'] * scale:.3g} {unit})")
        print(f"{row['label'][:60]:60s} " + " | ".join(f"{c:>28s}" for c in cells))
    print("targets: fits >= 20x (>= 10x under the background load), a new sample count >= 5x, "
          "rollout >= 30x, steps >= 10x / 5x, rhythmic/discrete <= 2x "
          "(ok: met, NOT: not met)")
    print(f"three columns in {time.perf_counter() - t0:.0f} s")
    if not args.no_start:
        for what, seconds, target in start_figures(3):
            verdict = "" if target is None else (
                f"  target <= {target:g} s: {'met' if seconds <= target else 'NOT met'}")
            print(f"{what:62s} {seconds * 1e3:9.1f} ms (median of fresh processes){verdict}")
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"load average {load} at the end")


if __name__ == "__main__":
    main()

"""RFWR figures for BENCHMARKS.md: update rate, time to learn a LASA demo, accuracy, classification.

Run ``.venv/bin/python benchmarks/bench_rfwr.py [--quick]``. Prints the machine, then

1. RFWR updates per second on the 2-D "cross" data of Schaal & Atkeson (1998) and on a 1-D DMP
   phase stream;
2. the time to learn one 1000-sample 2-D LASA demonstration (rows + RFWR, and the LWR/ridge
   batch fits for comparison);
3. reproduction RMS error relative to the demo's extent, RFWR vs 50-kernel LWR and ridge, over
   the LASA shapes (first demonstration of each), with the number of fields RFWR grew;
4. leave-one-demonstration-out nearest-neighbour classification of the 30 LASA shapes by weight
   profile, for LWR with 20/50/100 kernels and for RFWR (skipped with ``--quick``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _machine import cpu_description

from dmpkit import DiscreteDMP
from dmpkit._jit import USE_NUMBA
from dmpkit.experiments.classification import (
    classification_study,
    fit_dmp,
    lasa_shapes,
    regression_rows,
)
from dmpkit.learning.rfwr import RFWR, fit_forcing_rfwr


def machine() -> str:
    return f"{cpu_description()}, numba {'on' if USE_NUMBA else 'off'}"


def best_of(func, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)


def cross_data(n: int = 500, seed: int = 0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 2))
    y = np.maximum.reduce(
        [np.exp(-10 * X[:, 0] ** 2), np.exp(-50 * X[:, 1] ** 2), 1.25 * np.exp(-5 * (X**2).sum(1))]
    )
    return X, y + 0.1 * rng.standard_normal(n)


def bench_updates() -> None:
    X, y = cross_data()
    RFWR(init_D=100.0).fit(X[:20], y[:20], epochs=1)  # compile once
    model = RFWR(init_D=100.0).fit(X, y, epochs=20, random_state=0)
    order = np.random.default_rng(1).permutation(500)
    dt = best_of(lambda: model.partial_fit(X[order], y[order]))
    print(
        f"cross 2-D, {model.n_receptive_fields_} RFs: {500 / dt:,.0f} updates/s "
        f"({1e6 * dt / 500:.1f} us/update)"
    )
    meta = RFWR(init_D=100.0, meta=True).fit(X, y, epochs=20, random_state=0)
    dt = best_of(lambda: meta.partial_fit(X[order], y[order]))
    print(f"cross 2-D, meta learning, {meta.n_receptive_fields_} RFs: {500 / dt:,.0f} updates/s")


def bench_lasa_demo() -> None:
    demo = lasa_shapes(["Sshape"], 1)["Sshape"][0]
    s, xi, target = regression_rows(demo)
    fit_forcing_rfwr(s[:50], xi[:50], target[:50])  # compile once
    t_rows = best_of(lambda: regression_rows(demo))
    t_rfwr = best_of(lambda: fit_forcing_rfwr(s, xi, target))
    t_lwr = best_of(lambda: DiscreteDMP(50, learner="lwr").fit(demo))
    t_ridge = best_of(lambda: DiscreteDMP(50).fit(demo))
    centres, _, _ = fit_forcing_rfwr(s, xi, target)
    model = RFWR(init_D=3e5, init_alpha=1.0, w_gen=0.3, norm_out=target.std(axis=0))
    model.fit(s[:, None], target, xi, epochs=2, random_state=0)
    dt = best_of(lambda: model.partial_fit(s[:, None], target, xi))
    print(
        f"LASA Sshape demo ({demo.n_samples} samples, {demo.n_dof} DOF): "
        f"rows {1e3 * t_rows:.1f} ms, "
        f"RFWR (2 epochs, {centres.size} fields) {1e3 * t_rfwr:.0f} ms, "
        f"LWR-50 fit {1e3 * t_lwr:.1f} ms, ridge-50 fit {1e3 * t_ridge:.1f} ms"
    )
    print(
        f"DMP phase stream, {model.n_receptive_fields_} RFs: {s.size / dt:,.0f} updates/s "
        f"({1e6 * dt / s.size:.1f} us/update)"
    )


def reproduction_error(dmp: DiscreteDMP, demo) -> float:
    out = dmp.rollout(dt=float(np.mean(np.diff(demo.t))))
    n = min(out.n_samples, demo.n_samples)
    err = out.y[:n] - demo.y[:n]
    return float(np.sqrt(np.mean(err**2)) / np.max(np.ptp(demo.y, axis=0)))


def bench_accuracy(shapes: dict) -> None:
    rows = []
    for demos in shapes.values():
        demo = demos[0]
        rf = fit_dmp(demo, "rfwr")
        rows.append(
            (
                reproduction_error(fit_dmp(demo, "lwr", 50), demo),
                reproduction_error(fit_dmp(demo, "ridge", 50), demo),
                reproduction_error(rf, demo),
                rf.centres_.size,
            )
        )
    r = np.array(rows)
    print(
        f"LASA reproduction (RMS / extent, first demo of {len(rows)} shapes): "
        f"LWR-50 mean {r[:, 0].mean():.4f} median {np.median(r[:, 0]):.4f}; "
        f"ridge-50 mean {r[:, 1].mean():.4f} median {np.median(r[:, 1]):.4f}; "
        f"RFWR mean {r[:, 2].mean():.4f} median {np.median(r[:, 2]):.4f}, "
        f"better than LWR-50 on {int(np.sum(r[:, 2] <= r[:, 0]))}/{len(rows)}; "
        f"fields {r[:, 3].min():.0f}-{r[:, 3].max():.0f} (mean {r[:, 3].mean():.0f})"
    )


def bench_classification(shapes: dict) -> None:
    start = time.perf_counter()
    result = classification_study(shapes)
    elapsed = time.perf_counter() - start
    acc = ", ".join(f"{k} {100 * v:.1f} %" for k, v in result.accuracy.items())
    print(f"LASA classification, {result.n_demos} demos, 1-NN leave one out: {acc}")
    agree = ", ".join(f"{a}~{b} {v:.3f}" for (a, b), v in result.agreement.items())
    print(f"profile correlation (median over demos): {agree}")
    fields = ", ".join(f"{k} {v:.0f}" for k, v in result.n_fields.items())
    print(f"kernels/fields per DMP: {fields}; study took {elapsed:.0f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the classification study")
    args = parser.parse_args()
    print(f"machine: {machine()}")
    bench_updates()
    bench_lasa_demo()
    shapes = lasa_shapes()
    bench_accuracy(shapes)
    if not args.quick:
        bench_classification(shapes)


if __name__ == "__main__":
    main()

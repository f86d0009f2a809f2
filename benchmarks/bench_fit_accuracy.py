"""Reproduction error of the two fit objectives of DiscreteDMP, and what the replay fit costs.

`.venv/bin/python benchmarks/bench_fit_accuracy.py` prints one table: RMS position error of the
replay on each demonstration's own samples, divided by the demonstration's largest range (its
extent), median and worst over

1. LASA: all 210 demonstrations (30 shapes x 7), 1000 samples each, learned from positions;
2. noisy human-like recordings (synthetic, made here): 100 Hz, 150 samples, at rest for 0.2 s at
   both ends, a 2-D out-and-back stroke whose goal is within 2 % of the extent from its start,
   plus hand noise of 1-2 % of the extent (white noise low-passed at 8 Hz, as tremor and drift),
   the error measured against the noisy recording itself;
3. rest-to-rest synthetic demonstrations (made here): 2-D, 500 samples over 1-2 s, a
   minimum-jerk transfer plus smooth bumps, starting and ending at rest;

each with 50 kernels and otherwise default settings, for the former defaults (formulation
``hoffmann2009``, ``objective="forcing"``, the acceleration-level fit), the new default
formulation ``minjerk`` with the forcing fit, the new defaults (``minjerk`` with
``objective="replay"``), the defaults with ``hold_kernel=True`` (a 51st kernel after the
duration, the goal held by position rows) and with ``forcing_weight="gcv"`` (the forcing
weight chosen per DOF by generalised cross-validation). A second table gives each one's drift
from the goal after the duration. A table before them fits sensor-noise strokes (synthetic,
made here: 91 samples at 200 Hz, white noise of 0.1 % of the extent, the derivatives smoothed
and given) and compares the replays with the clean movement. The last rows give the fit times
(minimum process CPU time of one fit, the configurations interleaved on 6 LASA demonstrations),
on a sample count not fitted before and on a grid fitted before, and their ratio to the former
default's (``--no-timing`` leaves them out). Timings depend on the machine (measured in the
environment the script is started in: no thread variables, no pinning); the accuracy figures do not.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _machine import cpu_description
from scipy.signal import butter, sosfiltfilt

from dmpkit.primitives.discrete import DiscreteDMP

N_BASIS = 50


def relative_rms(replay: np.ndarray, demo: np.ndarray) -> float:
    """RMS distance between replay and demonstration over the demonstration's extent."""
    error = np.sqrt(np.mean(np.sum((replay - demo) ** 2, axis=1)))
    return float(error / np.max(np.ptp(demo, axis=0)))


def minimum_jerk(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def lasa_demos() -> list[tuple[np.ndarray, np.ndarray]]:
    from dmpkit.data.lasa import load_shape, shape_names

    return [(d.t - d.t[0], d.y) for name in shape_names() for d in load_shape(name)]


def noisy_recordings(n: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Synthetic hand recordings: out-and-back 2-D strokes at 100 Hz with 1-2 % hand noise."""
    rng = np.random.default_rng(seed)
    rate, samples, rest = 100.0, 150, 0.2
    t = np.arange(samples) / rate
    moving = (t - rest) / (t[-1] - 2 * rest)
    sos = butter(2, 8.0, fs=rate, output="sos")
    demos = []
    for _ in range(n):
        via = rng.normal(size=2) * [1.0, 0.6]
        bump = rng.normal(size=2) * 0.3
        out_back = np.sin(np.pi * minimum_jerk(moving))[:, None] * via
        side = np.sin(2 * np.pi * minimum_jerk(moving))[:, None] * bump
        drift = minimum_jerk(moving)[:, None] * rng.uniform(-0.02, 0.02, 2) * np.linalg.norm(via)
        clean = out_back + side + drift
        extent = np.max(np.ptp(clean, axis=0))
        noise = sosfiltfilt(sos, rng.normal(size=(samples, 2)), axis=0)
        noise *= rng.uniform(0.01, 0.02) * extent / np.std(noise)
        demos.append((t, clean + noise))
    return demos


def rest_to_rest(n: int, seed: int = 1) -> list[tuple[np.ndarray, np.ndarray]]:
    """Synthetic rest-to-rest demonstrations: a minimum-jerk transfer plus smooth bumps."""
    rng = np.random.default_rng(seed)
    demos = []
    for _ in range(n):
        duration = rng.uniform(1.0, 2.0)
        t = np.linspace(0.0, duration, 500)
        u = t / duration
        y = minimum_jerk(u)[:, None] * rng.normal(size=2)
        for _ in range(3):
            centre, width = rng.uniform(0.2, 0.8), rng.uniform(0.1, 0.3)
            window = np.clip((u - centre) / width + 0.5, 0.0, 1.0)
            y += (np.sin(np.pi * window) ** 4)[:, None] * rng.normal(size=2) * 0.3
        demos.append((t, y))
    return demos


CONFIGS = (
    ("before: hoffmann2009, forcing fit", {"formulation": "hoffmann2009", "objective": "forcing"}),
    ("minjerk, forcing fit", {"formulation": "minjerk", "objective": "forcing"}),
    ("now: minjerk, replay fit (defaults)", {"formulation": "minjerk", "objective": "replay"}),
    ("defaults with hold_kernel=True", {"hold_kernel": True}),
    ("defaults with forcing_weight='gcv'", {"forcing_weight": "gcv"}),
)


def sensor_strokes(n: int, seed: int = 2) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Synthetic sensor recordings: (t, clean, recorded), a fast 3-DOF stroke with white noise.

    91 samples over 0.45 s (200 Hz), a minimum-jerk transfer plus a bump per DOF, moving on at
    its end; white Gaussian noise of 0.1 % of the extent on every sample (joint encoders).
    """
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 0.45, 91)
    u = t / t[-1]
    strokes = []
    for _ in range(n):
        clean = minimum_jerk(u)[:, None] * rng.normal(size=3)
        clean += np.sin(np.pi * u)[:, None] ** 2 * rng.normal(size=3) * 0.3
        clean += u[:, None] * rng.normal(size=3) * 0.2
        extent = np.max(np.ptp(clean, axis=0))
        strokes.append((t, clean, clean + 0.001 * extent * rng.normal(size=clean.shape)))
    return strokes


def sensor_table(strokes) -> None:
    """Print each configuration's replay against the clean stroke, the derivatives smoothed.

    The derivatives are the Whittaker smoother's (bandwidth 3 % of the duration) of the noisy
    positions, given to ``fit`` as a user with encoder data would; the error is the replay's
    RMS distance from the clean movement over the extent, the peak the largest acceleration
    after the first 5 % of the duration (the start is the noisy first sample) over the clean
    movement's largest.
    """
    from dmpkit.data.differentiation import differentiate

    print(f"sensor-noise strokes (synthetic), {len(strokes)}, derivatives smoothed and given; "
          "error against the clean movement | peak acceleration / the clean one's:")
    print("| configuration | error: median | worst | peak ratio: median | worst |")
    print("|---|---|---|---|---|")
    for label, options in CONFIGS:
        errs, peaks = [], []
        for t, clean, y in strokes:
            yd, ydd = differentiate(t, y, "whittaker", bandwidth=0.03)
            dmp = DiscreteDMP(N_BASIS, **options).fit(t, y, yd, ydd)
            replay = dmp.rollout(dt=(t[1] - t[0]) / 4, t_end=t[-1])
            at = np.stack([np.interp(t, replay.t, c) for c in replay.y.T], axis=1)
            errs.append(relative_rms(at, clean))
            clean_acc = np.gradient(np.gradient(clean, t, axis=0), t, axis=0)
            late = replay.t > 0.05 * t[-1]
            peaks.append(np.abs(replay.ydd[late]).max() / np.abs(clean_acc).max())
        e, p = 100 * np.array(errs), np.array(peaks)
        print(f"| {label} | {np.median(e):.4f} % | {e.max():.4f} % | {np.median(p):.2f} | "
              f"{p.max():.2f} |")
    print()


def errors(demos, options: dict) -> tuple[np.ndarray, np.ndarray]:
    """Reproduction error and drift from the goal after the duration, over the extent.

    The drift is the largest distance from the goal of a replay to twice the duration, after the
    duration.
    """
    out, drifts = [], []
    for t, y in demos:
        dmp = DiscreteDMP(N_BASIS, **options).fit(t, y)
        replay = dmp.rollout(dt=float(np.mean(np.diff(t))), t_end=2 * (t[-1] - t[0]))
        n = len(y)
        out.append(relative_rms(replay.y[:n], y))
        gap = np.linalg.norm(replay.y[n:] - y[-1], axis=1).max()
        drifts.append(gap / np.max(np.ptp(y, axis=0)))
    return np.array(out), np.array(drifts)


def fit_times(demos, repeats: int) -> dict[tuple[str, bool], float]:
    """Minimum process CPU time of one fit per configuration, interleaved over the demos.

    Each configuration is timed twice: refitting a grid fitted before (the replay fit keeps its
    design per sample count, whatever the duration), and on a sample count not fitted before
    (the demonstration resampled to one more sample than any earlier call): the first fit of a
    recording.
    """
    best = {(label, new): np.inf for label, _ in CONFIGS for new in (False, True)}
    extra = 0
    for _ in range(repeats):
        for t, y in demos:
            for label, options in CONFIGS:
                for new in (False, True):
                    times, positions = t, y
                    if new:
                        extra += 1
                        times = np.linspace(t[0], t[-1], t.size + extra)
                        positions = np.stack([np.interp(times, t, c) for c in y.T], axis=1)
                    else:
                        # Fitted just before: the grid's arrays are kept (the last 8 grids).
                        DiscreteDMP(N_BASIS, **options).fit(times, y)
                    start = time.process_time()
                    DiscreteDMP(N_BASIS, **options).fit(times, positions)
                    key = (label, new)
                    best[key] = min(best[key], time.process_time() - start)
    return best


def hold_sweep(demos, weights) -> None:
    """Print LASA's reproduction error and the drift after the duration per hold-row weight.

    The drift is the largest distance from the goal of a replay to twice the duration, after the
    duration, over the extent. The weight is the module constant the fit reads
    (``HOLD_FORCING_WEIGHT``), set here for the sweep and restored after it.
    """
    from dmpkit.primitives import discrete_replay

    saved = discrete_replay.HOLD_FORCING_WEIGHT
    print("| hold rows' weight | LASA median | worst | drift after T: median | worst |")
    print("|---|---|---|---|---|")
    try:
        for weight in weights:
            discrete_replay.HOLD_FORCING_WEIGHT = weight
            errs, drifts = [], []
            # The kept fit operators were built with the former weight.
            discrete_replay._FIT_OPERATORS._store.clear()
            for t, y in demos:
                dmp = DiscreteDMP(N_BASIS).fit(t, y)
                replay = dmp.rollout(dt=float(np.mean(np.diff(t))), t_end=2 * (t[-1] - t[0]))
                n = len(y)
                errs.append(relative_rms(replay.y[:n], y))
                gap = np.linalg.norm(replay.y[n:] - y[-1], axis=1).max()
                drifts.append(gap / np.max(np.ptp(y, axis=0)))
            e, d = 100 * np.array(errs), 100 * np.array(drifts)
            print(f"| {weight:g} | {np.median(e):.4f} % | {e.max():.4f} % | "
                  f"{np.median(d):.2f} % | {d.max():.2f} % |")
    finally:
        discrete_replay.HOLD_FORCING_WEIGHT = saved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--noisy", type=int, default=100, help="number of noisy recordings")
    parser.add_argument("--synthetic", type=int, default=50, help="number of rest-to-rest demos")
    parser.add_argument("--sensor", type=int, default=50, help="number of sensor-noise strokes")
    parser.add_argument("--repeats", type=int, default=10, help="timing rounds")
    parser.add_argument("--no-timing", action="store_true", help="accuracy figures only")
    parser.add_argument(
        "--hold-weights", type=float, nargs="*", default=[],
        help="also sweep the weight of the hold rows on LASA: reproduction and drift after T",
    )
    args = parser.parse_args()
    print(f"machine: {cpu_description()}")
    if args.hold_weights:
        hold_sweep(lasa_demos(), args.hold_weights)
    if args.sensor:
        sensor_table(sensor_strokes(args.sensor))
    sets = {
        "LASA, 210 demonstrations": lasa_demos(),
        f"noisy human-like recordings (synthetic), {args.noisy}": noisy_recordings(args.noisy),
        f"rest-to-rest (synthetic), {args.synthetic}": rest_to_rest(args.synthetic),
    }
    print("reproduction error (RMS over the extent), then the drift from the goal after the "
          "duration (largest distance over the extent):")
    print("| data | " + " | ".join(f"{label}: median | worst" for label, _ in CONFIGS) + " |")
    print("|---|" + "---|---|" * len(CONFIGS))
    drift_rows = []
    for name, demos in sets.items():
        row, drift_row = [name], [name]
        for _, options in CONFIGS:
            err, drift = errors(demos, options)
            row += [f"{100 * np.median(err):.4f} %", f"{100 * np.max(err):.4f} %"]
            drift_row += [f"{100 * np.median(drift):.2f} %", f"{100 * np.max(drift):.2f} %"]
        print("| " + " | ".join(row) + " |")
        drift_rows.append(drift_row)
    print()
    for drift_row in drift_rows:
        print("| " + " | ".join(drift_row) + " |")
    if args.no_timing:
        return
    lasa = sets["LASA, 210 demonstrations"]
    times = fit_times(lasa[::35], args.repeats)
    print("fit time, one LASA demo (1000 samples, 2 DOF), minimum process CPU time, interleaved:")
    for new, what in (
        (True, "a sample count not fitted before (first fit)"),
        (False, "a grid fitted before"),
    ):
        before = times[(CONFIGS[0][0], new)]
        print(f" {what}:")
        for label, _ in CONFIGS:
            value = times[(label, new)]
            print(f"  {label}: {1e3 * value:.2f} ms ({value / before:.2f}x)")


if __name__ == "__main__":
    main()

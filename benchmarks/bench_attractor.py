"""How fast a discrete DMP's attractor pulls a pushed movement back, and what it costs.

`.venv/bin/python benchmarks/bench_attractor.py` prints, per formulation and attractor setting:

- **push left**: the runner's position is pushed by 10 % of the extent (every DOF, velocity
  kept) at ``T / 2``; the figure is the distance from the unpushed replay at ``T / 2 + 0.3 T``
  over the push (worst over the cases);
- **reproduction**: RMS error of the replay on the demonstration's samples over its extent,
  median / worst (:func:`bench_fit_accuracy.errors`);
- **moved goals**: the worst error at ``T`` of replays to moved goals over their displacement
  (:func:`bench_moved_goals.measure`, the 1-D reach and the 2-D curve, synthetic).

Cases for the push: 1-D minimum-jerk reaches (synthetic, 1 s and 3 s) and the first
demonstration of 4 LASA shapes. 50 kernels, defaults otherwise.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_fit_accuracy import errors, lasa_demos, rest_to_rest
from bench_moved_goals import curve_case, measure, reach_case

from dmpkit.primitives.discrete import DiscreteDMP, minimum_jerk_step
from dmpkit.primitives.formulations import FORMULATIONS

N_BASIS = 50
PUSH = 0.1
AFTER = 0.3


def push_left(dmp: DiscreteDMP, steps: int = 1000, push: float = PUSH, after: float = AFTER):
    """Fraction of a push left ``after`` durations after it, pushed at half the duration.

    The runner's position is moved by ``push`` times the demonstration's extent in every DOF at
    ``T / 2`` (its velocity kept); the result is the largest deviation from the unpushed replay
    at ``T / 2 + after T`` over the push's size.
    """
    duration = dmp.duration_
    dt = duration / steps
    extent = float(np.max(np.abs(dmp.goal_ - dmp.start_)))
    extent = max(extent, float(np.max(np.ptp(dmp.rollout(dt=dt).y, axis=0))))
    offset = push * extent
    half, later = steps // 2, steps // 2 + round(after * steps)
    free, pushed = dmp.start(), dmp.start()
    for k in range(later):
        if k == half:
            pushed.set_state(pushed.y + offset, pushed.yd)
        free.step(dt)
        pushed.step(dt)
    return float(np.max(np.abs(pushed.y - free.y)) / offset)


def push_cases():
    cases = []
    for duration in (1.0, 3.0):
        t = np.linspace(0.0, duration, 1001)
        y = minimum_jerk_step(t / duration)[0][:, None]
        cases.append((f"min-jerk reach {duration:g} s", t, y))
    from dmpkit.data.lasa import load_shape, shape_names

    for name in shape_names()[:4]:
        d = load_shape(name)[0]
        cases.append((f"LASA {name}", d.t - d.t[0], d.y))
    return cases


def settings(formulation: str, times) -> list[tuple[str, dict]]:
    out = [(f"{formulation}", {"formulation": formulation})]
    for a in times:
        out.append((f"{formulation}, attractor_time={a:g}",
                    {"formulation": formulation, "attractor_time": a}))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--formulations", nargs="*", default=list(FORMULATIONS))
    parser.add_argument("--attractor-times", nargs="*", type=float, default=[])
    parser.add_argument("--push-only", action="store_true", help="only the push figure")
    parser.add_argument("--rest", type=int, default=20, help="rest-to-rest demos to reproduce")
    args = parser.parse_args()
    cases = push_cases()
    lasa = lasa_demos()[::7] if not args.push_only else []
    rest = rest_to_rest(args.rest) if not args.push_only else []
    goal_cases = reach_case() + curve_case()
    print("| setting | push left after 0.3 T: worst (cases) | LASA (every 7th) median / worst "
          "| rest to rest median / worst | moved goals: error at T, worst (reach, curve) |")
    print("|---|---|---|---|---|")
    for formulation in args.formulations:
        for label, options in settings(formulation, args.attractor_times):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                left = [push_left(DiscreteDMP(N_BASIS, **options).fit(t, y)) for _, t, y in cases]
                each = ", ".join(f"{100 * v:.1f}" for v in left)
                row = f"| {label} | {100 * max(left):.1f} % ({each}) |"
                if not args.push_only:
                    e_l, _ = errors(lasa, options)
                    e_r, _ = errors(rest, options)
                    moved = [
                        measure(formulation, case, **{k: v for k, v in options.items()
                                                      if k != "formulation"})[1]
                        for case in goal_cases
                    ]
                    e_l, e_r = 100 * e_l, 100 * e_r
                    row += (f" {np.median(e_l):.4f} % / {e_l.max():.4f} % |"
                            f" {np.median(e_r):.4f} % / {e_r.max():.4f} % |"
                            f" {', '.join(f'{100 * m:.3g} %' for m in moved)} |")
            print(row, flush=True)


if __name__ == "__main__":
    main()

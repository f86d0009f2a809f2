"""Replays to moved goals under every discrete formulation: on time, unmirrored, gently.

`.venv/bin/python benchmarks/bench_moved_goals.py` prints, per formulation and per case, over
every replay of the case:

- **own replay at T**: the distance of the reproduction (demonstration's start and goal) from
  its goal at ``T``, over the extent: what every replay inherits;
- **error at T**: ``|y(T) - g'|`` at the demonstration's duration ``T`` itself, divided by the
  replay's displacement ``|g' - y0'|`` (worst case, per cent);
- **orientation**: the smallest correlation between the replay's and the demonstration's
  deviation from their minimum-jerk chords ``y0 + (g - y0) m(t / T)`` (above 0.9: the shape is
  kept; below -0.5: mirrored; between: changed, e.g. by a late arrival);
- **peak acceleration**: the replay's largest ``|ydd|`` over ``[0, 1.5 T]`` divided by the
  reproduction's (worst case).

Cases (50 kernels, default settings otherwise; every replay starts from a new start point):

1. ``reach``: a 1-D minimum-jerk reach 0 -> 1 in 1 s, replayed with displacements
   2, 0.5, -1 and -2 (the last two across the start);
2. ``curve``: a synthetic 2-D reach with a bump, at rest at both ends, replayed to 8 goals whose
   displacement from the new start has length 0.25-2 times its extent, in directions around the
   circle (so some lie across the start);
3. ``LASA``: the first demonstration of 6 LASA shapes, each replayed to 8 goals whose
   displacement from the new start has length 0.25-2 times the shape's extent, in directions
   around the circle (so some lie across the start);
4. ``start = goal``: two synthetic demonstrations that return to their start (a 2-D loop and a
   1-D there-and-back), replayed to goals moved by 0.5, 1 and 2 times their extent in 8
   directions (4 for the 1-D one).

LASA recordings stop abruptly (the last sample is reached from full speed), so their own replay
is already some way from the goal at ``T``; the other demonstrations end at rest.

The targets of the issue: error at T <= 0.05 %, orientation kept, peak acceleration < 10x.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from dmpkit.primitives.discrete import DiscreteDMP, minimum_jerk_step
from dmpkit.primitives.formulations import FORMULATIONS

N_BASIS = 50


def reach_case():
    t = np.linspace(0.0, 1.0, 1001)
    y = minimum_jerk_step(t)[0][:, None]
    moves = [np.array([d]) for d in (2.0, 0.5, -1.0, -2.0)]
    return [("reach", t, y, [np.array([0.3])] * len(moves), moves)]


def curve_case():
    """A synthetic 2-D reach with a bump, at rest at both ends."""
    t = np.linspace(0.0, 1.0, 1001)
    m = minimum_jerk_step(t)[0]
    bump = np.sin(np.pi * t) ** 3 * np.sin(3 * np.pi * t)
    y = np.column_stack([m, 0.5 * m]) + 0.3 * bump[:, None] * np.array([-0.5, 1.0])
    extent = np.max(np.ptp(y, axis=0))
    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    lengths = np.linspace(0.25, 2.0, 8) * extent
    moves = [r * np.array([np.cos(a), np.sin(a)]) for r, a in zip(lengths, angles, strict=True)]
    return [("curve (2-D, rest to rest)", t, y, [y[0] + 0.1] * len(moves), moves)]


def lasa_case(n_shapes: int):
    from dmpkit.data.lasa import load_shape, shape_names

    cases = []
    for name in shape_names()[:: max(1, len(shape_names()) // n_shapes)][:n_shapes]:
        demo = load_shape(name)[0]
        extent = np.max(np.ptp(demo.y, axis=0))
        angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
        lengths = np.linspace(0.25, 2.0, 8) * extent
        moves = [r * np.array([np.cos(a), np.sin(a)]) for r, a in zip(lengths, angles, strict=True)]
        starts = [demo.y[0] + 0.1 * extent] * len(moves)
        cases.append((f"LASA {name}", demo.t - demo.t[0], demo.y, starts, moves))
    return cases


def returning_case():
    t = np.linspace(0.0, 1.5, 1501)
    m = minimum_jerk_step(t / 1.5)[0]
    loop = np.column_stack([np.sin(2 * np.pi * m), 0.6 * (1 - np.cos(2 * np.pi * m))])
    back = (np.sin(np.pi * m) ** 2)[:, None]
    cases = []
    for name, y, n_dir in (("loop (2-D)", loop, 8), ("there-and-back (1-D)", back, 4)):
        extent = np.max(np.ptp(y, axis=0))
        moves = []
        for r in (0.5, 1.0, 2.0):
            for a in np.linspace(0.0, 2 * np.pi, n_dir, endpoint=False):
                direction = np.array([np.cos(a), np.sin(a)])[: y.shape[1]]
                if y.shape[1] == 1:
                    direction = np.array([1.0 if a < np.pi else -1.0])
                moves.append(r * extent * direction)
        starts = [y[0] + 0.2 * extent] * len(moves)
        cases.append((f"start = goal: {name}", t, y, starts, moves))
    return cases


def deviation(traj_y, t, start, goal, duration):
    m = minimum_jerk_step(t / duration)[0][:, None]
    return traj_y - start - (goal - start) * m


def measure(formulation: str, case, **options) -> tuple[float, float, float | None, float]:
    """Own error at T, worst moved-goal error at T, orientation and peak acceleration."""
    _, t, y, starts, moves = case
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dmp = DiscreteDMP(N_BASIS, formulation, **options).fit(t, y)
    duration = dmp.duration_
    dt = duration / 1000
    own = dmp.rollout(dt=dt, t_end=1.5 * duration)
    k_end = 1000
    own_dev = deviation(own.y[: k_end + 1], own.t[: k_end + 1], y[0], y[-1], duration)
    own_peak = np.max(np.linalg.norm(own.ydd, axis=1))
    extent = np.max(np.ptp(y, axis=0))
    own_error = np.linalg.norm(own.y[k_end] - y[-1]) / extent
    shaped = np.sqrt(np.mean(np.sum(own_dev**2, axis=1))) > 1e-3 * extent
    worst_error, worst_corr, worst_acc = 0.0, 1.0, 0.0
    for start, move in zip(starts, moves, strict=True):
        goal = start + move
        replay = dmp.rollout(start=start, goal=goal, dt=dt, t_end=1.5 * duration)
        error = np.linalg.norm(replay.y[k_end] - goal) / np.linalg.norm(move)
        dev = deviation(replay.y[: k_end + 1], replay.t[: k_end + 1], start, goal, duration)
        norm = np.linalg.norm(dev) * np.linalg.norm(own_dev)
        corr = float(np.sum(dev * own_dev) / norm) if norm > 0 else 1.0
        peak = np.max(np.linalg.norm(replay.ydd, axis=1)) / own_peak
        worst_error = max(worst_error, float(error))
        worst_corr = min(worst_corr, corr)
        worst_acc = max(worst_acc, float(peak))
    return float(own_error), worst_error, (worst_corr if shaped else None), worst_acc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lasa-shapes", type=int, default=6)
    args = parser.parse_args()
    cases = reach_case() + curve_case() + returning_case() + lasa_case(args.lasa_shapes)
    print(
        "| formulation | case | own replay at T (of extent) | moved goals: error at T (worst) "
        "| orientation (min corr.) | peak acc. (worst) |"
    )
    print("|---|---|---|---|---|---|")
    for formulation in FORMULATIONS:
        for case in cases:
            own, error, corr, acc = measure(formulation, case)
            if corr is None:
                shape = "no shape to keep"
            else:
                flag = "kept" if corr > 0.9 else ("mirrored" if corr < -0.5 else "changed")
                shape = f"{corr:.3f} ({flag})"
            print(
                f"| {formulation} | {case[0]} | {100 * own:.2g} % | {100 * error:.3g} % | {shape} "
                f"| {acc:.3g}x |"
            )


if __name__ == "__main__":
    main()

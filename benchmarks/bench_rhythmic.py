"""Speed of the rhythmic DMP for 30 DOF (issue 5), beside the discrete DMP and pydmps.

Measures, on the same work in the same run:

* one online step (``RhythmicRunner.step``, ``DiscreteRunner.step``, pydmps
  ``DMPs_rhythmic.step``), 30 DOF, 25 kernels per DOF;
* a 1000-step rollout (``RhythmicDMP.rollout``, ``DiscreteDMP.rollout``, pydmps
  ``DMPs_rhythmic.rollout``);
* learning from a 3-period, 30-DOF demonstration (``RhythmicDMP.fit`` with the period given,
  pydmps ``imitate_path``).

pydmps is 0.2 (the version installed); its rhythmic DMP integrates by explicit Euler, so it does
less work per step than dmpkit's exact Hermite step. Prints medians and the ratios
pydmps / dmpkit (above 1: dmpkit is faster).

Runs in the environment it is started in (no thread variables, no pinning). Run:
``.venv/bin/python benchmarks/bench_rhythmic.py`` (``--quick`` for fewer repeats).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _machine import cpu_description
from pydmps.dmp_rhythmic import DMPs_rhythmic

from dmpkit import DiscreteDMP
from dmpkit.primitives.rhythmic_dmp import RhythmicDMP

N_DOF = 30
N_BASIS = 25
STEPS = 1000
PERIOD = 1.0
DT = PERIOD / STEPS


def _median_us(fn, repeats: int, inner: int = 1) -> float:
    times = np.empty(repeats)
    for k in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        times[k] = (time.perf_counter() - t0) / inner
    return float(np.median(times) * 1e6)


def _demo():
    """Three periods of a two-harmonic oscillation per DOF, each with its own phase."""
    t = np.arange(0.0, 3 * PERIOD, DT)
    w = 2 * np.pi / PERIOD
    lag = np.linspace(0, np.pi, N_DOF)
    y = np.sin(w * t[:, None] + lag) + 0.3 * np.cos(2 * w * t[:, None] + 2 * lag)
    return t, y


def _models():
    t, y = _demo()
    rhythmic = RhythmicDMP(N_BASIS).fit(t, y, period=PERIOD)
    td = np.linspace(0.0, 1.0, 201)
    s = 10 * td**3 - 15 * td**4 + 6 * td**5
    discrete = DiscreteDMP(N_BASIS).fit(td, s[:, None] * np.linspace(0.5, 1.5, N_DOF))
    return t, y, rhythmic, discrete


def _per_step(model, repeats: int) -> float:
    """Minimum over fresh runners of the process time per step (s) over one 1 s movement (one
    period) from ``start()``, which is not timed."""
    best = np.inf
    for _ in range(repeats):
        runner = model.start()
        t0 = time.process_time()
        for _ in range(STEPS):
            runner.step(DT)
        best = min(best, (time.process_time() - t0) / STEPS)
    return best


def step_times(repeats: int) -> tuple[float, float]:
    """Per-step times (s) of ``RhythmicRunner.step`` and ``DiscreteRunner.step`` on the same
    30 DOF and 25 kernels, measured alternately so that both see the same machine load."""
    _, _, rhythmic, discrete = _models()
    r_best = d_best = np.inf
    for _ in range(repeats):
        r_best = min(r_best, _per_step(rhythmic, 1))
        d_best = min(d_best, _per_step(discrete, 1))
    return r_best, d_best


def main(quick: bool = False) -> dict[str, float]:
    repeats = 5 if quick else 21
    t, y, rhythmic, discrete = _models()
    one_period = y[: STEPS].T
    peer = DMPs_rhythmic(n_dmps=N_DOF, n_bfs=N_BASIS, dt=2 * np.pi / STEPS)
    peer.imitate_path(one_period)

    peer.reset_state()
    r_step, d_step = step_times(repeats)
    results = {
        "step rhythmic (dmpkit)": r_step * 1e6,
        "step discrete (dmpkit)": d_step * 1e6,
        "step rhythmic (pydmps)": _median_us(peer.step, repeats, 200),
        "rollout rhythmic (dmpkit)": _median_us(
            lambda: rhythmic.rollout(t_end=STEPS * DT, dt=DT), repeats
        ),
        "rollout discrete (dmpkit)": _median_us(
            lambda: discrete.rollout(dt=DT, t_end=STEPS * DT), repeats
        ),
        "rollout rhythmic (pydmps)": _median_us(
            lambda: peer.rollout(timesteps=STEPS), max(3, repeats // 4)
        ),
        "fit rhythmic (dmpkit)": _median_us(
            lambda: RhythmicDMP(N_BASIS).fit(t, y, period=PERIOD), max(3, repeats // 4)
        ),
        "fit rhythmic (pydmps)": _median_us(
            lambda: peer.imitate_path(one_period), max(3, repeats // 4)
        ),
    }
    print(f"machine: {cpu_description()}; {N_DOF} DOF, {N_BASIS} kernels, {STEPS}-step rollouts")
    width = max(map(len, results))
    for name, us in results.items():
        print(f"  {name:<{width}}  {us:12.1f} us")
    ratios = {
        "step: pydmps / dmpkit rhythmic": results["step rhythmic (pydmps)"]
        / results["step rhythmic (dmpkit)"],
        "step: dmpkit rhythmic / discrete": results["step rhythmic (dmpkit)"]
        / results["step discrete (dmpkit)"],
        "rollout: pydmps / dmpkit rhythmic": results["rollout rhythmic (pydmps)"]
        / results["rollout rhythmic (dmpkit)"],
        "rollout: dmpkit rhythmic / discrete": results["rollout rhythmic (dmpkit)"]
        / results["rollout discrete (dmpkit)"],
        "fit: pydmps / dmpkit rhythmic": results["fit rhythmic (pydmps)"]
        / results["fit rhythmic (dmpkit)"],
    }
    for name, value in ratios.items():
        print(f"  {name:<{width + 4}}  {value:8.2f}x")
    return {**results, **ratios}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    main(parser.parse_args().quick)

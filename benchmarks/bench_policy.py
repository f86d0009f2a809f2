"""Policy-search figures for BENCHMARKS.md: the via-point task against dmpbbo, and throughput.

Run ``.venv/bin/python benchmarks/bench_policy.py [--quick] [--dmpbbo PATH]``. Prints the machine,
then

1. the via-point task of dmpbbo's ``demo_bbo_of_dmps.py`` (2-D minimum-jerk reach from
   (1.8, 2.0) to (4, 3) in 0.5 s, via-point (3, 3) with radius 0.1, acceleration weight 5e-5,
   10 basis functions, 10 rollouts per update, 40 updates, PI^BB with eliteness 10 and
   covariance adaptation at learning rate 0.5): the cost of the mean after 0, 10, 20 and 40
   updates for dmpbbo's own PI^BB (its code from a checkout given by ``--dmpbbo`` or the
   ``DMPBBO_PATH`` environment variable; skipped when there is none) and for dmpkit's PI^BB and
   CMA-ES on the same cost (dmpkit's ``ViapointTask`` computes dmpbbo's formula);
2. rollouts per second and the per-rollout overhead of each backend (serial, local processes
   with 1 and 2 workers, Ray with 2 CPUs) on a trivial cost and on the via-point rollout;
3. the killed-worker check: a rollout whose worker process dies is rerun, and the learning
   curve equals the uninterrupted one.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _machine import cpu_description

from dmpkit import DiscreteDMP
from dmpkit.policy import (
    CMAES,
    PIBB,
    LocalBackend,
    PolicyParameters,
    SerialBackend,
    ViapointTask,
)

TAU, Y0, GOAL, VIA = 0.5, np.array([1.8, 2.0]), np.array([4.0, 3.0]), np.array([3.0, 3.0])
CHECKPOINTS = (0, 10, 20, 40)


def trivial_cost(model) -> float:
    """A cost that does no work: measures a backend's own overhead."""
    return float(model.goal_[0])


class DyingOnce:
    """Kills its worker process the first time it runs."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __call__(self, model):
        if not os.path.exists(self.marker):
            Path(self.marker).write_text("x")
            os._exit(3)
        return TASK(model)


TASK = ViapointTask(
    tuple(VIA), viapoint_radius=0.1, acceleration_weight=5e-5, goal=tuple(GOAL),
    goal_time=1.1 * TAU, duration_factor=1.5, dt=0.01,
)


def demo_dmp() -> DiscreteDMP:
    t = np.linspace(0.0, TAU, int(TAU / 0.005) + 1)
    s = t / TAU
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    return DiscreteDMP(10).fit(t, Y0 + (GOAL - Y0) * mj[:, None])


def dmpkit_curves(n_updates: int, seeds) -> dict[str, np.ndarray]:
    params = PolicyParameters(demo_dmp(), ["weights"])
    out = {}
    # dmpkit's weights are forcing-term values normalised by the movement's amplitude, dmpbbo's
    # are not: the variances differ (1 here, 1000 there); the "spread" column compares what
    # they do to the paths.
    setups = {
        "dmpkit PI^BB (adapt)": lambda s: PIBB(
            params, covariance=1.0, n_samples=10, eliteness=10, covariance_update="adapt",
            learning_rate=0.5, min_std=0.03, seed=s,
        ),
        "dmpkit PI^BB (decay 0.9)": lambda s: PIBB(
            params, covariance=1.0, n_samples=10, eliteness=10, covariance_update="decay",
            decay=0.9, seed=s,
        ),
        "dmpkit CMA-ES": lambda s: CMAES(params, covariance=1.0, n_samples=10, seed=s),
    }
    for name, make in setups.items():
        out[name] = np.array([make(s).run(TASK, n_updates).learning_curve[:, 0] for s in seeds])
    return out


def dmpbbo_curves(
    path: str, n_updates: int, seeds, from_imitation: bool
) -> tuple[np.ndarray, float] | None:
    """dmpbbo's own PI^BB on its demo's via-point task (its Dmp, distribution and updater).

    Its demo starts the search at zero weights; ``from_imitation`` starts it at the weights
    learned from the demonstration instead, as dmpkit's searches do. Returns the curves and
    the initial exploration (see :func:`exploration`).
    """
    sys.path.insert(0, str(Path(path)))
    sys.path.insert(0, str(Path(path) / "demos" / "python" / "bbo_of_dmps"))
    try:
        from dmpbbo.bbo.DistributionGaussian import DistributionGaussian
        from dmpbbo.bbo.updaters import UpdaterCovarAdaptation
        from dmpbbo.bbo_of_dmps.TaskSolverDmp import TaskSolverDmp
        from dmpbbo.dmps.Dmp import Dmp
        from dmpbbo.dmps.Trajectory import Trajectory
        from dmpbbo.functionapproximators.FunctionApproximatorRBFN import (
            FunctionApproximatorRBFN,
        )
        from TaskViapoint import TaskViapoint
    except ImportError as exc:
        print(f"  dmpbbo not importable from {path}: {exc}")
        return None
    curves = []
    for seed in seeds:
        np.random.seed(seed)  # noqa: NPY002 (dmpbbo samples from the global generator)
        ts = np.linspace(0.0, TAU, int(TAU / 0.005) + 1)
        traj = Trajectory.from_min_jerk(ts, Y0, GOAL)
        dmp = Dmp.from_traj(traj, [FunctionApproximatorRBFN(10, 0.9) for _ in range(2)])
        dmp.set_selected_param_names("weights")
        task = TaskViapoint(
            VIA, viapoint_time=None, viapoint_radius=0.1, goal=dmp.y_attr,
            goal_time=1.1 * dmp.tau, viapoint_weight=1.0, acceleration_weight=0.00005,
            goal_weight=0.0,
        )
        solver = TaskSolverDmp(dmp, 0.01, 1.5)
        n = dmp.get_param_vector_size()
        start = dmp.get_param_vector() if from_imitation else np.zeros(n)
        distribution = DistributionGaussian(start, 1000.0 * np.eye(n))
        spread = np.std([
            task.evaluate_rollout(solver.perform_rollout(x), x)[1]
            for x in distribution.generate_samples(100)
        ])
        updater = UpdaterCovarAdaptation(
            eliteness=10, weighting_method="PI-BB", max_level=None, min_level=1.0,
            diag_only=False, learning_rate=0.5,
        )
        curve = []
        for _ in range(n_updates):
            curve.append(task.evaluate_rollout(solver.perform_rollout(distribution.mean),
                                               distribution.mean)[0])
            samples = distribution.generate_samples(10)
            costs = [task.evaluate_rollout(solver.perform_rollout(s), s)[0] for s in samples]
            distribution, _ = updater.update_distribution(distribution, samples, costs)
        curve.append(task.evaluate_rollout(solver.perform_rollout(distribution.mean),
                                           distribution.mean)[0])
        curves.append(curve)
    return np.array(curves), float(spread)


def exploration(params: PolicyParameters, covariance: float) -> float:
    """SD of the via-point term over 100 samples of the initial distribution: how far the
    first samples' paths spread, comparable across libraries whose weights differ in scale."""
    rng = np.random.default_rng(0)
    samples = params.initial + np.sqrt(covariance) * rng.standard_normal((100, params.size))
    return float(np.std([TASK(params.model(x))[1] for x in samples]))


def viapoint_table(path: str | None, quick: bool) -> None:
    seeds = range(3 if quick else 10)
    print(f"\n1. Via-point task (dmpbbo's demo), cost of the mean, median over {len(seeds)} seeds")
    spread = exploration(PolicyParameters(demo_dmp(), ["weights"]), 1.0)
    rows = {name: (c, spread) for name, c in dmpkit_curves(40, seeds).items()}
    if path:
        theirs = {
            "dmpbbo PI^BB, its demo (zero weights)": dmpbbo_curves(path, 40, seeds, False),
            "dmpbbo PI^BB from the imitation": dmpbbo_curves(path, 40, seeds, True),
        }
        rows = {**{k: v for k, v in theirs.items() if v is not None}, **rows}
    else:
        print("  dmpbbo: no checkout given (--dmpbbo PATH or DMPBBO_PATH); its rows are skipped")
    head = "".join(f"{f'after {c}':>10}" for c in CHECKPOINTS)
    print(f"  {'method':38s}{head}{'spread':>9}")
    for name, (curves, spread) in rows.items():
        med = np.median(curves, axis=0)
        print(f"  {name:38s}" + "".join(f"{med[c]:10.4f}" for c in CHECKPOINTS) + f"{spread:9.3f}")
    print("  spread: SD of the via-point term over 100 samples of the initial distribution")


def per_rollout(backend, cost, n_rollouts: int) -> float:
    params = PolicyParameters(demo_dmp(), ["weights"])
    n_updates = max(1, n_rollouts // 10)
    search = PIBB(params, covariance=1.0, n_samples=10, seed=0)
    search.run(cost, 1, backend=backend)  # warm the workers
    start = time.perf_counter()
    search.run(cost, n_updates, backend=backend)
    done = n_updates * 11 + 1  # samples, the mean's evaluations and the final one
    return (time.perf_counter() - start) / done


def throughput(quick: bool) -> None:
    n = 100 if quick else 400
    print(f"\n2. Rollouts per second ({n} rollouts after a warm-up update)")
    backends = {
        "serial (this process)": SerialBackend,
        "local, 1 worker": lambda: LocalBackend(1),
        "local, 2 workers": lambda: LocalBackend(2),
    }
    try:
        import ray  # noqa: F401

        from dmpkit.policy import RayBackend

        bench = str(Path(__file__).parent)
        env = {"env_vars": {"PYTHONPATH": bench}}
        backends["Ray, 2 CPUs"] = lambda: RayBackend(num_cpus=2, init_kwargs={"runtime_env": env})
    except ImportError:
        print("  Ray not installed: its row is skipped")
    print(f"  {'backend':24s}{'trivial/s':>11}{'overhead':>12}{'via-point/s':>13}")
    base = None
    for name, make in backends.items():
        backend = make()
        try:
            t_trivial = per_rollout(backend, trivial_cost, n)
            t_task = per_rollout(backend, TASK, n)
        finally:
            backend.close()
        base = t_trivial if base is None else base
        print(
            f"  {name:24s}{1 / t_trivial:11.0f}{1e6 * (t_trivial - base):10.0f} us"
            f"{1 / t_task:13.0f}"
        )


def killed_worker() -> None:
    print("\n3. A worker killed during an update")
    params = PolicyParameters(demo_dmp(), ["weights"])
    reference = PIBB(params, covariance=1.0, seed=1).run(TASK, 3).learning_curve
    with tempfile.TemporaryDirectory() as tmp, LocalBackend(2) as backend:
        dying = DyingOnce(str(Path(tmp) / "marker"))
        curve = PIBB(params, covariance=1.0, seed=1).run(dying, 3, backend=backend).learning_curve
        print(
            f"  local: {backend.restarts} pool restart(s); learning curve identical to the "
            f"uninterrupted run: {np.array_equal(curve, reference)}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer seeds and rollouts")
    parser.add_argument("--dmpbbo", default=os.environ.get("DMPBBO_PATH"), metavar="PATH")
    args = parser.parse_args()
    print(f"machine: {cpu_description()}")
    viapoint_table(args.dmpbbo, args.quick)
    throughput(args.quick)
    killed_worker()


if __name__ == "__main__":
    main()

"""PI^BB and CMA-ES learning curves on Reacher and Pusher: dmpkit's wrapper and fancy_gym's.

Run, from the repository root,

``.venv/bin/python benchmarks/bench_gym.py`` (dmpkit's :class:`EpisodicPrimitiveEnv` on
Reacher-v5 and Pusher-v5, gymnasium 1.x), then, in a separate environment with fancy_gym 0.3.0
(it needs gymnasium 0.29 and mujoco 2.3.3, so Reacher-v4 and Pusher-v4: Reacher's model is
v5's, Pusher-v5's object is heavier, so ``--wrapper dmpkit-v4`` runs dmpkit's wrapper on the v4
envs in that same environment),
``/tmp/fancyvenv/bin/python benchmarks/bench_gym.py --wrapper fancy_gym`` (with ``PYTHONPATH=src``
and scipy and cma installed there: the same dmpkit PI^BB and CMA-ES drive fancy_gym's black-box
environment), and ``... bench_gym.py --plot`` to draw the figure from both CSV files.

Every run searches one fixed context (the episode reset with the run's seed: one target), for
``--updates`` updates of ``--samples`` episodes each, starting at the primitive at rest (zero
weights: hold the initial joint positions), with the same PD gains and the same number of
basis functions in both wrappers. The learning curve is the return of the search
distribution's mean against the episodes spent on samples.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

from dmpkit.policy import CMAES, PIBB, PolicyParameters

OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "gym"
ENVS = {  # name: (v5 id, v4 id, DOF, p gain, d gain)
    "Reacher": ("Reacher-v5", "Reacher-v4", 2, 1.0, 0.05),
    "Pusher": ("Pusher-v5", "Pusher-v4", 7, 1.0, 0.1),
}
N_BASIS = 5
VARIANCE = 0.5


def dmpkit_envs(name: str, kind: str, v4: bool = False):
    """DMPkit's episodic env and its cost (on the v4 env with ``v4``)."""
    import gymnasium

    from dmpkit.policy.gym import EpisodeCost, EpisodicPrimitiveEnv, rest_primitive

    v5, v4_id, n_dof, kp, kd = ENVS[name]
    inner = gymnasium.make(v4_id if v4 else v5)
    duration = 0.8 * inner.unwrapped.dt * inner.spec.max_episode_steps
    names = ("weights", "goal") if kind == "dmp" else ("weights",)
    env = EpisodicPrimitiveEnv(
        inner, rest_primitive(kind, n_dof, n_basis=N_BASIS, duration=duration), names,
        p_gain=kp, d_gain=kd,
    )
    return env.parameters, lambda seed: EpisodeCost(env, context_seed=seed)


def fancy_envs(name: str):
    """Fancy_gym's ProMP black-box env on the v4 env, as a cost over a parameter vector."""
    import gymnasium
    from fancy_gym.black_box.raw_interface_wrapper import RawInterfaceWrapper
    from fancy_gym.envs.registry import upgrade

    from dmpkit.policy.gym import rest_primitive

    _, v4, n_dof, kp, kd = ENVS[name]

    class Interface(RawInterfaceWrapper):
        mp_config = {  # noqa: RUF012
            "ProMP": {
                "trajectory_generator_kwargs": {"trajectory_generator_type": "promp"},
                "phase_generator_kwargs": {"phase_generator_type": "linear"},
                "controller_kwargs": {"controller_type": "motor", "p_gains": kp, "d_gains": kd},
                "basis_generator_kwargs": {
                    "basis_generator_type": "zero_rbf", "num_basis": N_BASIS,
                    "num_basis_zero_start": 1,
                },
            },
            "DMP": {},
            "ProDMP": {},
        }

        @property
        def context_mask(self):
            return np.ones(self.env.observation_space.shape, bool)

        @property
        def current_pos(self):
            return self.unwrapped.data.qpos[:n_dof].copy()

        @property
        def current_vel(self):
            return self.unwrapped.data.qvel[:n_dof].copy()

    fancy_id = f"gym_ProMP/{v4}"
    if fancy_id not in gymnasium.registry:
        upgrade(v4, mp_wrapper=Interface, add_mp_types=["ProMP"])
    env = gymnasium.make(fancy_id)
    # a parameter carrier of the same size as fancy_gym's action (the ProMP's weights)
    params = PolicyParameters(rest_primitive("promp", n_dof, n_basis=N_BASIS), ("weights",))
    assert params.size == env.action_space.shape[0], (params.size, env.action_space)

    def cost_for(seed):
        def cost(model, rollout_seed):
            env.reset(seed=seed)
            action = np.asarray(model.weights_, dtype=np.float32).ravel()
            return -float(env.step(action)[1])
        return cost

    return params, cost_for


def run(wrapper: str, updates: int, samples: int, seeds: list[int], envs: list[str]) -> Path:
    rows = []
    configs = [("promp", "ProMP")] if wrapper != "dmpkit" else [
        ("promp", "ProMP"), ("dmp", "DMP")]
    for name in envs:
        for kind, label in configs:
            if wrapper == "fancy_gym":
                params, cost_for = fancy_envs(name)
            else:
                params, cost_for = dmpkit_envs(name, kind, v4=wrapper == "dmpkit-v4")
            for algo in ("PIBB", "CMAES"):
                for seed in seeds:
                    cls = PIBB if algo == "PIBB" else CMAES
                    search = cls(params, covariance=VARIANCE, n_samples=samples, seed=seed)
                    t0 = time.perf_counter()
                    search.run(cost_for(seed), updates)
                    wall = time.perf_counter() - t0
                    curve = -search.learning_curve[:, 0]
                    for episodes, ret in zip(search.rollouts, curve, strict=True):
                        rows.append([wrapper, name, label, algo, seed, int(episodes), ret])
                    print(f"{wrapper:9s} {name:8s} {label:5s} {algo:5s} seed {seed}: return "
                          f"{curve[0]:8.3f} -> {curve[-1]:8.3f}  ({wall:.1f} s)", flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / f"gym_{wrapper}.csv"
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["wrapper", "env", "primitive", "algorithm", "seed", "episodes", "return"])
        writer.writerows(rows)
    print(f"wrote {path}")
    return path


def timing(wrapper: str, envs: list[str], n: int = 40) -> None:
    """Milliseconds per episode of a random ProMP action (the median of ``n``, one process)."""
    rng = np.random.default_rng(0)
    for name in envs:
        fancy = wrapper == "fancy_gym"
        params, cost_for = (
            fancy_envs(name) if fancy else dmpkit_envs(name, "promp", v4=wrapper == "dmpkit-v4")
        )
        cost = cost_for(0)
        times = []
        for _ in range(n):
            model = params.model(rng.normal(0, 0.7, params.size))
            t0 = time.perf_counter()
            cost(model, 0)
            times.append(time.perf_counter() - t0)
        print(f"{wrapper:9s} {name:8s} ProMP: {1e3 * np.median(times):.1f} ms per episode "
              f"(median of {n}, reset included)")


def plot() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data: dict = {}
    for path in sorted(OUT.glob("gym_*.csv")):
        with path.open() as f:
            for r in csv.DictReader(f):
                key = (r["env"], r["wrapper"], r["primitive"], r["algorithm"])
                data.setdefault(key, {}).setdefault(int(r["seed"]), []).append(
                    (int(r["episodes"]), float(r["return"])))
    fig, axes = plt.subplots(1, len(ENVS), figsize=(11, 4))
    styles = {"PIBB": "-", "CMAES": "--"}
    colours = {("dmpkit", "ProMP"): "C0", ("dmpkit", "DMP"): "C2", ("fancy_gym", "ProMP"): "C3",
               ("dmpkit-v4", "ProMP"): "C1"}
    print("\n| env | wrapper | primitive | algorithm | return at 0 | final return (mean ± sd "
          "over seeds) |\n|---|---|---|---|---|---|")
    for ax, name in zip(axes, ENVS, strict=True):
        for (env, wrapper, prim, algo), runs in sorted(data.items()):
            if env != name:
                continue
            curves = np.array([[v for _, v in sorted(c)] for c in runs.values()])
            x = [e for e, _ in sorted(next(iter(runs.values())))]
            mean, sd = curves.mean(axis=0), curves.std(axis=0)
            ax.plot(x, mean, styles[algo], color=colours[wrapper, prim],
                    label=f"{wrapper} {prim} {algo}")
            ax.fill_between(x, mean - sd, mean + sd, color=colours[wrapper, prim], alpha=0.12)
            print(f"| {name} | {wrapper} | {prim} | {algo} | {mean[0]:.2f} | "
                  f"{mean[-1]:.2f} ± {sd[-1]:.2f} |")
        ax.set_title(f"{name}: dmpkit on v5 (and v4), fancy_gym on v4")
        ax.set_xlabel("episodes")
        ax.set_ylabel("return of the mean")
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = OUT / "gym_learning_curves.png"
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--wrapper", choices=["dmpkit", "dmpkit-v4", "fancy_gym"],
                        default="dmpkit", help="dmpkit-v4: dmpkit's wrapper on fancy_gym's v4 envs")
    parser.add_argument("--updates", type=int, default=20)
    parser.add_argument("--samples", type=int, default=8)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--envs", nargs="+", default=list(ENVS), choices=list(ENVS))
    parser.add_argument("--plot", action="store_true", help="only draw the figure from the CSVs")
    parser.add_argument("--timing", action="store_true", help="only time episodes")
    args = parser.parse_args(argv)
    if args.timing:
        timing(args.wrapper, args.envs)
        return 0
    if args.plot:
        plot()
        return 0
    print(f"python {sys.version.split()[0]}, {args.updates} updates x {args.samples} episodes, "
          f"seeds 0..{args.seeds - 1}")
    run(args.wrapper, args.updates, args.samples, list(range(args.seeds)), args.envs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

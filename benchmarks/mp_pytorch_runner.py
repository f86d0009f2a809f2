"""MP_PyTorch's ProMP and ProDMP on the demonstrations bench_promp.py exports (own venv).

Run ``PYTHON benchmarks/mp_pytorch_runner.py DEMOS.npz OUT.json`` with an interpreter that has
``mp-pytorch`` (0.1.4) and ``torch`` installed (mp-pytorch also imports ``matplotlib`` and
``addict`` without declaring them); ``bench_promp.py --mp-pytorch PYTHON`` does this
for you. This script imports neither dmpkit nor anything of the benchmark: it reads the
demonstrations (resampled by bench_promp.py to a common phase grid), fits MP_PyTorch's models
with its ``learn_mp_params_from_trajs`` (per-demonstration weights, batched), forms the Gaussian
over the weights (sample mean and covariance plus a ridge), and writes per shape the mean
trajectory on the evaluation phases, the via-point error, how far the mean moved elsewhere and
the times, as JSON.

MP_PyTorch 0.1.4 has no conditioning: the via-point is conditioned here by the Gaussian
conditioning formula on MP_PyTorch's own basis matrix (ProMP: ``basis_gn.basis_multi_dofs``;
ProDMP: its ``pos_H_multi`` and ``pos_init``), then the conditioned weights are rolled out by
MP_PyTorch. Everything is float64 on the CPU.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import torch
from mp_pytorch.mp import MPFactory

RIDGE = 1e-6  # added to the weight covariance, as for the other rows


def _best(fn, repeats=5):
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def _t(a):
    return torch.as_tensor(np.asarray(a), dtype=torch.float64)


def _gaussian(params):
    w = params.detach().numpy()
    mu = w.mean(axis=0)
    cov = np.cov(w, rowvar=False) + RIDGE * np.eye(w.shape[1])
    return mu, cov


def _condition(mu, cov, h, offset, target, noise):
    """Gaussian conditioning of N(mu, cov) on h @ w + offset = target with variance noise."""
    s = h @ cov @ h.T + noise * np.eye(h.shape[0])
    gain = np.linalg.solve(s, h @ cov).T
    return mu + gain @ (target - offset - h @ mu)


def _promp(times, ys, z, via_phase, target, noise, grid, n_basis, n_samples):
    n_dof = ys.shape[-1]
    args = {"num_basis": n_basis, "basis_bandwidth_factor": 2, "num_basis_outside": 0}
    mp = MPFactory.init_mp("promp", args, num_dof=n_dof, tau=1.0, dtype=torch.float64)
    tt = _t(np.broadcast_to(times, ys.shape[:2]).copy())
    state = {}

    def fit():
        params = mp.learn_mp_params_from_trajs(tt, _t(ys))["params"]
        state["mu"], state["cov"] = _gaussian(params)

    fit_s = _best(fit, 1)
    mu, cov = state["mu"], state["cov"]
    chol = np.linalg.cholesky(cov)

    def pos(weights, at):
        mp.reset()
        return mp.get_traj_pos(times=_t(at), params=_t(weights)).detach().numpy()

    mean = pos(mu, z)
    h = mp.basis_gn.basis_multi_dofs(_t([via_phase]), n_dof).detach().numpy()
    mu_c = _condition(mu, cov, h, 0.0, target, noise)
    mean_c = pos(mu_c, z)
    at = int(np.argmin(np.abs(z - via_phase)))
    via = float(np.abs(mean_c[at] - target).max())
    away = np.abs(z - via_phase) > 0.1
    shift = float(np.abs(mean_c - mean)[away].max())

    def sample():
        mp.reset()
        mp.sample_trajectories(times=_t(grid), params=_t(mu), params_L=_t(chol),
                               num_smp=n_samples)

    sample_s = _best(sample)
    rollout_s = _best(lambda: pos(mu, grid), 5)
    return mean, via, shift, fit_s, sample_s, rollout_s


def _prodmp(times, ys, z, via_phase, target, noise, grid, n_basis, n_samples, dt):
    n_dof = ys.shape[-1]
    args = {"num_basis": n_basis, "basis_bandwidth_factor": 2, "num_basis_outside": 0,
            "alpha": 25, "alpha_phase": 2, "dt": dt}
    mp = MPFactory.init_mp("prodmp", args, num_dof=n_dof, tau=1.0, dtype=torch.float64)
    tt = _t(np.broadcast_to(times, ys.shape[:2]).copy())
    state = {}

    def fit():
        out = mp.learn_mp_params_from_trajs(tt, _t(ys))
        state["mu"], state["cov"] = _gaussian(out["params"])
        state["pos0"] = out["init_pos"].detach().numpy().mean(axis=0)
        state["vel0"] = out["init_vel"].detach().numpy().mean(axis=0)

    fit_s = _best(fit, 1)
    mu, cov = state["mu"], state["cov"]
    chol = np.linalg.cholesky(cov)
    init = {"init_time": _t(0.0), "init_pos": _t(state["pos0"]),
            "init_vel": _t(state["vel0"])}

    def pos(weights, at):
        mp.reset()
        return mp.get_traj_pos(times=_t(at), params=_t(weights), **init).detach().numpy()

    mean = pos(mu, z)
    # Its trajectory is pos_init + pos_H_multi @ (weights * scale), laid out DOF-major.
    mp.compute_intermediate_terms_multi_dof()
    scale = mp.weights_goal_scale.repeat(n_dof).detach().numpy()
    big_h = mp.pos_H_multi.detach().numpy() * scale
    offset = mp.pos_init.detach().numpy()
    at = int(np.argmin(np.abs(z - via_phase)))
    rows = [j * z.size + at for j in range(n_dof)]
    mu_c = _condition(mu, cov, big_h[rows], offset[rows], target, noise)
    mean_c = pos(mu_c, z)
    via = float(np.abs(mean_c[at] - target).max())
    away = np.abs(z - via_phase) > 0.1
    shift = float(np.abs(mean_c - mean)[away].max())

    def sample():
        mp.reset()
        mp.sample_trajectories(times=_t(grid), params=_t(mu), params_L=_t(chol),
                               num_smp=n_samples, **init)

    sample_s = _best(sample)
    rollout_s = _best(lambda: pos(mu, grid), 5)
    return mean, via, shift, fit_s, sample_s, rollout_s


def main() -> None:
    demos_path, out_path = sys.argv[1], sys.argv[2]
    torch.set_grad_enabled(False)
    data = np.load(demos_path)
    times, z, grid = data["times"], data["z"], data["grid"]
    via_phase, noise = float(data["via_phase"]), float(data["noise"])
    n_basis, n_samples = int(data["n_basis"]), int(data["n_samples"])
    dt = float(times[1] - times[0])
    shapes = [str(s) for s in data["shapes"]]
    out = {"torch": torch.__version__, "threads": torch.get_num_threads(),
           "models": {"MP_PyTorch ProMP": [], "MP_PyTorch ProDMP": []}}
    for i, _shape in enumerate(shapes):
        ys, target = data[f"ys_{i}"], data[f"target_{i}"]
        res = _promp(times, ys, z, via_phase, target, noise, grid, n_basis, n_samples)
        out["models"]["MP_PyTorch ProMP"].append([res[0].tolist(), *res[1:]])
        res = _prodmp(times, ys, z, via_phase, target, noise, grid, n_basis, n_samples, dt)
        out["models"]["MP_PyTorch ProDMP"].append([res[0].tolist(), *res[1:]])
    with open(out_path, "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()

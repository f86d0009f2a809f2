"""Policy search: PI^BB and CMA-ES over DMP parameters, on every backend."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from conftest import minimum_jerk_reach
from dmpkit import DiscreteDMP, RhythmicDMP
from dmpkit.policy import (
    CMAES,
    PIBB,
    LocalBackend,
    PolicyParameters,
    RolloutError,
    SerialBackend,
    ViapointTask,
    cost_weights,
    load_search,
    pibb_update,
)

TARGET = np.array([0.7, -0.4])


def reach(goal=(1.0, 0.5), n_basis=10) -> DiscreteDMP:
    t = np.linspace(0.0, 0.5, 101)
    return DiscreteDMP(n_basis).fit(t, minimum_jerk_reach(t, np.zeros(2), goal))


def goal_cost(model) -> float:
    """A quadratic in the goal: the optimum is TARGET."""
    return float(np.sum((model.goal_ - TARGET) ** 2))


def seeded_cost(model, seed):
    """A noisy cost: depends on the rollout's seed."""
    return goal_cost(model) + 1e-3 * np.random.default_rng(seed).standard_normal()


def nan_cost(model) -> float:
    return float("nan") if model.goal_[0] > 1.0 else goal_cost(model)


@dataclass(frozen=True)
class DyingOnce:
    """Kills its worker process the first time it runs (a marker file remembers)."""

    marker: str

    def __call__(self, model) -> float:
        if not os.path.exists(self.marker):
            Path(self.marker).write_text("died once")
            os._exit(3)
        return goal_cost(model)


@dataclass(frozen=True)
class AlwaysDying:
    def __call__(self, model) -> float:
        os._exit(4)


VIA = ViapointTask((0.5, 0.6), viapoint_radius=0.02, acceleration_weight=5e-5)


# ------------------------------------------------------------------ the update itself


def test_cost_weights_favour_low_costs_and_sum_to_one():
    w = cost_weights(np.array([3.0, 1.0, 2.0]), eliteness=10.0)
    assert w.sum() == pytest.approx(1.0)
    assert np.argmax(w) == 1 and w[1] > w[2] > w[0]
    # Invariant to shifting and scaling the costs.
    np.testing.assert_allclose(cost_weights(np.array([30.0, 10.0, 20.0]) + 5, 10.0), w)
    np.testing.assert_allclose(cost_weights(np.full(4, 2.0), 10.0), 0.25)
    expected = np.exp(-10 * np.array([1.0, 0.0, 0.5]))
    np.testing.assert_allclose(w, expected / expected.sum())
    with pytest.raises(ValueError, match="finite"):
        cost_weights(np.array([1.0, np.nan]), 10.0)
    with pytest.raises(ValueError, match="eliteness"):
        cost_weights(np.array([1.0, 2.0]), 0.0)


def test_pibb_update_moves_the_mean_to_the_weighted_average():
    rng = np.random.default_rng(0)
    samples = rng.standard_normal((8, 3))
    costs = np.sum(samples**2, axis=1)
    mean, cov, w = pibb_update(np.zeros(3), np.eye(3), samples, costs, covariance_update="decay")
    np.testing.assert_allclose(mean, w @ samples)
    np.testing.assert_allclose(cov, 0.9 * np.eye(3))
    mean, cov, w = pibb_update(
        np.zeros(3), np.eye(3), samples, costs, covariance_update="adapt", learning_rate=1.0
    )
    np.testing.assert_allclose(cov, (samples.T * w) @ samples)
    _, cov, _ = pibb_update(
        np.zeros(3), np.eye(3), samples, costs, covariance_update="adapt", min_std=2.0
    )
    assert np.all(np.sqrt(np.diag(cov)) >= 2.0 - 1e-12)
    with pytest.raises(ValueError, match="covariance_update"):
        pibb_update(np.zeros(3), np.eye(3), samples, costs, covariance_update="grow")


# ------------------------------------------------------------------ parameters


def test_parameters_map_to_a_vector_and_back():
    dmp = reach()
    params = PolicyParameters(dmp, ["weights", "goal", "duration"])
    assert params.names == ("weights", "goal", "duration")
    assert params.size == dmp.weights_.size + 2 + 1
    same = params.model(params.initial)
    np.testing.assert_array_equal(same.weights_, dmp.weights_)
    assert same.duration_ == pytest.approx(dmp.duration_)
    theta = params.initial.copy()
    theta[-1] += np.log(2.0)  # the duration is searched in log space
    slow = params.model(theta)
    assert slow.duration_ == pytest.approx(2 * dmp.duration_)
    assert dmp.duration_ == pytest.approx(0.5)  # the original is never changed
    assert slow.rollout().t[-1] == pytest.approx(1.0)


def test_parameters_of_a_rhythmic_dmp():
    t = np.arange(0, 2.0, 0.005)
    dmp = RhythmicDMP(20).fit(t, np.sin(2 * np.pi * t)[:, None], period=1.0)
    params = PolicyParameters(dmp, ["amplitude", "period"])
    theta = params.initial + np.log(1.5)
    model = params.model(theta)
    assert model.period_ == pytest.approx(1.5 * dmp.period_)
    np.testing.assert_allclose(model.amplitude_, 1.5 * dmp.amplitude_)


@pytest.mark.parametrize(
    ("names", "error", "match"),
    [
        ([], ValueError, "at least one"),
        (["wieghts"], ValueError, "no searchable parameter"),
        (["goal", "goal"], ValueError, "once"),
    ],
)
def test_parameters_bad_names(names, error, match):
    with pytest.raises(error, match=match):
        PolicyParameters(reach(), names)


def test_parameters_bad_models_and_vectors():
    with pytest.raises(ValueError, match="not fitted"):
        PolicyParameters(DiscreteDMP(), ["weights"])
    with pytest.raises(TypeError, match="model must be"):
        PolicyParameters(object(), ["weights"])
    params = PolicyParameters(reach(), ["goal"])
    with pytest.raises(ValueError, match="shape"):
        params.model(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        params.model(np.array([np.nan, 0.0]))


# ------------------------------------------------------------------ searches


@pytest.mark.parametrize("method", ["pibb-decay", "pibb-adapt", "cmaes"])
def test_search_converges_to_the_optimum_of_a_quadratic(method):
    params = PolicyParameters(reach(), ["goal"])
    if method == "cmaes":
        search = CMAES(params, covariance=0.1, n_samples=10, seed=3)
    else:
        update = method.split("-")[1]
        search = PIBB(params, covariance=0.1, n_samples=10, seed=3, covariance_update=update,
                      min_std=1e-4)
    search.run(goal_cost, 60)
    curve = search.learning_curve[:, 0]
    assert curve.shape == (61,)
    assert curve[0] == pytest.approx(goal_cost(reach()))
    assert curve[-1] < 1e-4 * curve[0]
    np.testing.assert_allclose(search.mean, TARGET, atol=0.01)
    np.testing.assert_allclose(search.model().goal_, TARGET, atol=0.01)
    assert search.rollouts[-1] == 600


def test_pibb_improves_the_viapoint_task():
    params = PolicyParameters(reach(), ["weights"])
    search = PIBB(params, covariance=1.0, n_samples=10, seed=0).run(VIA, 30)
    curve = search.learning_curve
    assert curve.shape == (31, 4)  # total and three components
    np.testing.assert_allclose(curve[:, 0], curve[:, 1:].sum(axis=1))
    assert curve[-1, 0] < 0.25 * curve[0, 0]
    assert curve[-1, 1] < 0.01  # passes (nearly) through the via-point
    record = search.history[5]
    assert record.samples.shape == (10, params.size)
    assert record.covariance.shape == (params.size, params.size)
    np.testing.assert_allclose(record.covariance, 0.9**5 * np.eye(params.size))


def test_the_same_seed_gives_the_same_curve_and_another_seed_another():
    params = PolicyParameters(reach(), ["goal"])
    a = PIBB(params, covariance=0.1, seed=5).run(seeded_cost, 8).learning_curve
    b = PIBB(params, covariance=0.1, seed=5).run(seeded_cost, 8).learning_curve
    c = PIBB(params, covariance=0.1, seed=6).run(seeded_cost, 8).learning_curve
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_a_nan_cost_never_enters_an_update():
    params = PolicyParameters(reach(goal=(0.9, 0.5)), ["goal"])
    search = PIBB(params, covariance=0.5, seed=0)
    with pytest.raises(ValueError, match=r"rollout \d+: cost returned a non-finite value"):
        search.run(nan_cost, 20)
    assert search.n_updates < 20
    for record in search.history:
        assert np.all(np.isfinite(record.costs))
    np.testing.assert_array_equal(search.mean, search.mean)  # still finite
    assert np.all(np.isfinite(search.mean))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"covariance": np.array([[1.0, 2.0], [2.0, 1.0]])}, "positive definite"),
        ({"covariance": np.array([[1.0, 0.5], [0.0, 1.0]])}, "symmetric"),
        ({"covariance": np.ones(3)}, "2 variances"),
        ({"covariance": -1.0}, "positive definite"),
        ({"n_samples": 0}, "n_samples"),
        ({"n_samples": 1}, "n_samples"),
        ({"decay": 1.5}, "decay"),
        ({"covariance_update": "shrink"}, "covariance_update"),
    ],
)
def test_bad_search_settings(kwargs, match):
    params = PolicyParameters(reach(), ["goal"])
    with pytest.raises(ValueError, match=match):
        PIBB(params, **kwargs)


def test_bad_cost_functions():
    params = PolicyParameters(reach(), ["goal"])
    with pytest.raises(TypeError, match="callable"):
        PIBB(params).run("cost", 1)
    with pytest.raises(ValueError, match="a number"):
        PIBB(params).run(lambda m: "cheap", 1)
    with pytest.raises(ValueError, match="components"):
        PIBB(params, seed=1).run(lambda m: [1.0] * (1 + (m.goal_[0] > 1.0)), 3)
    with pytest.raises(ValueError, match="CMAES itself"):
        CMAES(params, options={"popsize": 4})


# ------------------------------------------------------------------ saving and resuming


@pytest.mark.parametrize("method", [PIBB, CMAES])
def test_a_resumed_search_continues_exactly(tmp_path, method):
    params = PolicyParameters(reach(), ["weights", "goal"])
    full = method(params, covariance=0.5, n_samples=6, seed=2).run(VIA, 8)
    part = method(params, covariance=0.5, n_samples=6, seed=2).run(VIA, 4)
    path = part.save(tmp_path / "state.json")
    resumed = load_search(path)
    assert type(resumed) is method and resumed.n_updates == 4
    resumed.run(VIA, 4)
    np.testing.assert_array_equal(resumed.learning_curve, full.learning_curve)
    np.testing.assert_array_equal(resumed.mean, full.mean)
    np.testing.assert_allclose(resumed.covariance, full.covariance, rtol=1e-12)


def test_state_files_are_strict(tmp_path):
    params = PolicyParameters(reach(), ["goal"])
    path = PIBB(params, covariance=0.1).run(goal_cost, 2).save(tmp_path / "s.json")
    data = json.loads(path.read_text())
    cases = {
        "foreign": {"format": "something-else"},
        "schema": {**data, "schema_version": 99},
        "extra": {**data, "surprise": 1},
        "method": {**data, "method": "SGD"},
        "nan": {**data, "mean": [float("nan"), 0.0]},
        "settings": {**data, "settings": {"eliteness": 10.0, "bogus": 1}},
    }
    for name, bad in cases.items():
        p = tmp_path / f"{name}.json"
        p.write_text(json.dumps(bad))
        with pytest.raises(ValueError, match=str(p)):
            load_search(p)
    (tmp_path / "latin1.json").write_bytes("{\"format\": \"caf\xe9\"}".encode("latin-1"))
    with pytest.raises(ValueError, match="not UTF-8"):
        load_search(tmp_path / "latin1.json")
    (tmp_path / "text.json").write_text("not json")
    with pytest.raises(ValueError, match="not a JSON document"):
        load_search(tmp_path / "text.json")


# ------------------------------------------------------------------ backends


@pytest.mark.slow
def test_local_workers_give_the_serial_learning_curve():
    params = PolicyParameters(reach(), ["goal"])
    serial = PIBB(params, covariance=0.1, seed=4).run(seeded_cost, 5)
    with LocalBackend(2) as backend:
        local = PIBB(params, covariance=0.1, seed=4).run(seeded_cost, 5, backend=backend)
    np.testing.assert_array_equal(local.learning_curve, serial.learning_curve)


@pytest.mark.slow
def test_a_killed_local_worker_is_replaced_and_the_update_is_not_corrupted(tmp_path):
    params = PolicyParameters(reach(), ["goal"])
    reference = PIBB(params, covariance=0.1, seed=4).run(goal_cost, 3)
    dying = DyingOnce(str(tmp_path / "marker"))
    with LocalBackend(2) as backend:
        search = PIBB(params, covariance=0.1, seed=4).run(dying, 3, backend=backend)
        assert backend.restarts == 1
    assert (tmp_path / "marker").exists()
    np.testing.assert_array_equal(search.learning_curve, reference.learning_curve)


@pytest.mark.slow
def test_a_rollout_that_always_kills_its_worker_is_reported():
    params = PolicyParameters(reach(), ["goal"])
    with LocalBackend(1, max_retries=1) as backend, pytest.raises(RolloutError, match="died"):
        PIBB(params, covariance=0.1).run(AlwaysDying(), 1, backend=backend)


def test_local_backend_refuses_an_unpicklable_cost():
    params = PolicyParameters(reach(), ["goal"])
    with LocalBackend(1) as backend, pytest.raises(TypeError, match="picklable"):
        PIBB(params).run(lambda m: 1.0, 1, backend=backend)


def test_serial_backend_names_the_rollout():
    params = PolicyParameters(reach(goal=(0.9, 0.5)), ["goal"])
    with pytest.raises(ValueError, match="rollout"):
        PIBB(params, covariance=0.5).run(nan_cost, 10, backend=SerialBackend())


@pytest.fixture(scope="module")
def ray_backend():
    ray = pytest.importorskip("ray", reason="Ray is not installed: pip install 'dmpkit[ray]'")
    from dmpkit.policy import RayBackend

    # Ray's workers import the cost functions of this test module: put it on their path, as a
    # user would with a runtime_env's working_dir or py_modules on a cluster.
    here = str(Path(__file__).parent)
    path = os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p)
    env = {"env_vars": {"PYTHONPATH": path}}
    backend = RayBackend(num_cpus=2, init_kwargs={"runtime_env": env})
    yield backend
    backend.close()
    assert not ray.is_initialized()


@pytest.mark.slow
def test_ray_gives_the_local_learning_curve(ray_backend):
    params = PolicyParameters(reach(), ["goal"])
    serial = PIBB(params, covariance=0.1, seed=4).run(seeded_cost, 4)
    remote = PIBB(params, covariance=0.1, seed=4).run(seeded_cost, 4, backend=ray_backend)
    np.testing.assert_array_equal(remote.learning_curve, serial.learning_curve)
    cmaes_serial = CMAES(params, covariance=0.1, seed=4).run(seeded_cost, 3)
    cmaes_ray = CMAES(params, covariance=0.1, seed=4).run(seeded_cost, 3, backend=ray_backend)
    np.testing.assert_array_equal(cmaes_ray.learning_curve, cmaes_serial.learning_curve)


@pytest.mark.slow
def test_ray_survives_a_killed_worker(ray_backend, tmp_path):
    params = PolicyParameters(reach(), ["goal"])
    reference = PIBB(params, covariance=0.1, seed=4).run(goal_cost, 2)
    dying = DyingOnce(str(tmp_path / "marker"))
    search = PIBB(params, covariance=0.1, seed=4).run(dying, 2, backend=ray_backend)
    assert (tmp_path / "marker").exists()
    np.testing.assert_array_equal(search.learning_curve, reference.learning_curve)


@pytest.mark.slow
def test_ray_reports_a_nan_cost(ray_backend):
    params = PolicyParameters(reach(goal=(0.9, 0.5)), ["goal"])
    with pytest.raises(ValueError, match="non-finite"):
        PIBB(params, covariance=0.5).run(nan_cost, 10, backend=ray_backend)

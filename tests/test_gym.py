"""The episodic gymnasium wrapper: spaces, unforced DMP, seeds, bad actions, vector envs, PI^BB."""

from __future__ import annotations

import importlib
import sys

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("mujoco")

from dmpkit.policy import PIBB, PolicyParameters  # noqa: E402
from dmpkit.policy.gym import (  # noqa: E402
    EpisodeCost,
    EpisodicPrimitiveEnv,
    rest_primitive,
)

KP, KD = 1.0, 0.05


def make(kind="dmp", names=("weights", "goal"), env_id="Reacher-v5", **kwargs):
    inner = gymnasium.make(env_id)
    n_dof = inner.action_space.shape[0]
    prim = rest_primitive(kind, n_dof, n_basis=5, duration=0.8)
    return EpisodicPrimitiveEnv(inner, prim, names, p_gain=KP, d_gain=KD, **kwargs)


def test_spaces():
    env = make()
    inner = gymnasium.make("Reacher-v5")
    assert env.action_space.shape == (2 * 5 + 2,)
    assert env.observation_space == inner.observation_space
    obs, _ = env.reset(seed=3)
    inner_obs, _ = inner.reset(seed=3)
    np.testing.assert_array_equal(obs, inner_obs)
    assert make("promp", ("weights",)).action_space.shape == (2 * 5,)
    pusher = make(env_id="Pusher-v5")
    assert pusher.action_space.shape == (7 * 5 + 7,)
    assert pusher.n_steps == 100


def test_zero_weights_track_the_unforced_dmp():
    # The wrapper's return against an episode run here by hand: the DMP with zero weights to a
    # goal 0.4 rad from the start, rolled out directly and tracked by the same PD law.
    env = make()
    action = np.zeros(env.action_space.shape)
    action[-2:] = [0.4, -0.3]
    env.reset(seed=7)
    _, ret, terminated, truncated, info = env.step(action)
    assert terminated and not truncated and info["steps"] == 50

    inner = gymnasium.make("Reacher-v5")
    inner.reset(seed=7)
    data = inner.unwrapped.data
    q0 = data.qpos[:2].copy()
    goal = q0 + np.array([0.4, -0.3])
    dmp = rest_primitive("dmp", 2, n_basis=5, duration=0.8)
    dt = inner.unwrapped.dt
    traj = dmp.rollout(start=q0, goal=goal, dt=dt / 10, t_end=50 * dt)
    total = 0.0
    for k in range(50):
        u = KP * (traj.y[10 * k] - data.qpos[:2]) + KD * (traj.yd[10 * k] - data.qvel[:2])
        total += inner.step(np.clip(u, -1, 1).astype(np.float32))[1]
    assert ret == pytest.approx(total, rel=1e-12, abs=1e-12)
    # the arm got near the unforced DMP's goal, and some weights change the return
    assert np.linalg.norm(info["actual"][-1] - goal) < 0.05
    env.reset(seed=7)
    action[:10] = 20.0
    assert env.step(action)[1] != pytest.approx(ret, rel=1e-6)


def test_zero_action_holds_still_for_dmp_and_promp():
    returns = []
    for kind, names in (("dmp", ("weights", "goal")), ("promp", ("weights",))):
        env = make(kind, names)
        env.reset(seed=1)
        _, ret, *_, info = env.step(np.zeros(env.action_space.shape))
        # (Reacher starts with a small random velocity, which the PD law damps out)
        assert np.abs(info["actual"] - info["actual"][0]).max() < 1e-3
        returns.append(ret)
    assert returns[0] == pytest.approx(returns[1], rel=1e-9)


def test_duration_in_the_action_changes_the_movement():
    env = make(names=("weights", "goal", "duration"))
    assert env.action_space.shape == (13,)
    action = np.zeros(13)
    action[10:12] = [0.4, -0.3]
    paths = []
    for log_duration in (np.log(0.8), np.log(0.3)):
        action[12] = log_duration
        env.reset(seed=2)
        paths.append(env.step(action)[4]["desired"])
    # the shorter movement is further along at a quarter of the episode
    q0 = paths[0][0]
    assert np.linalg.norm(paths[1][12] - q0) > np.linalg.norm(paths[0][12] - q0) + 0.05


def test_determinism_under_a_seed():
    env = make()
    action = np.random.default_rng(0).normal(0, 5, env.action_space.shape)
    runs = []
    for seed in (11, 11, 12):
        env.reset(seed=seed)
        runs.append(env.step(action)[1])
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


def test_wrong_action_is_refused():
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(12,\)"):
        env.step(np.zeros(10))
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.full(12, np.nan))
    fresh = make()
    with pytest.raises(RuntimeError, match="reset"):
        fresh.step(np.zeros(12))


def test_bad_arguments_are_refused():
    inner = gymnasium.make("Reacher-v5")
    with pytest.raises(ValueError, match="3 DOF"):
        EpisodicPrimitiveEnv(inner, rest_primitive("dmp", 3), ("weights",))
    with pytest.raises(ValueError, match="controller"):
        EpisodicPrimitiveEnv(inner, rest_primitive("dmp", 2), controller="torque")
    with pytest.raises(ValueError, match="p_gain"):
        EpisodicPrimitiveEnv(inner, rest_primitive("dmp", 2), p_gain=[1, 2, 3])
    with pytest.raises(ValueError, match="start"):
        EpisodicPrimitiveEnv(inner, rest_primitive("dmp", 2), ("weights", "start"))
    with pytest.raises(ValueError, match="qpos address"):
        EpisodicPrimitiveEnv(inner, rest_primitive("dmp", 2), joints=[0, 9])
    explicit = EpisodicPrimitiveEnv(inner, rest_primitive("dmp", 2), joints=[0, 1])
    assert explicit.parameters.size == 2 * 10
    with pytest.raises(TypeError, match=r"gymnasium\.Env"):
        EpisodicPrimitiveEnv("Reacher-v5", rest_primitive("dmp", 2))


@pytest.mark.parametrize("vector", ["sync", "async"])
def test_vector_env(vector):
    kinds = {"sync": gymnasium.vector.SyncVectorEnv, "async": gymnasium.vector.AsyncVectorEnv}
    venv = kinds[vector](
        [make, make, make], autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP
    )
    try:
        assert venv.single_action_space.shape == (12,)
        obs, _ = venv.reset(seed=[0, 1, 2])
        assert obs.shape == (3, 10)
        actions = np.random.default_rng(1).normal(0, 5, (3, 12))
        _, rewards, terminated, _, _ = venv.step(actions)
        assert terminated.all()
        single = make()
        for i in range(3):
            single.reset(seed=i)
            assert rewards[i] == pytest.approx(single.step(actions[i])[1], rel=1e-12)
        # same-step autoreset: the next step is another episode, not a reset
        _, again, terminated, _, _ = venv.step(actions)
        assert terminated.all() and np.all(again != 0.0)
    finally:
        venv.close()


def test_pibb_improves_reacher():
    env = make()
    cost = EpisodeCost(env, context_seed=0)
    search = PIBB(env.parameters, covariance=4.0, n_samples=8, decay=0.9, seed=0)
    search.run(cost, 6)
    curve = search.learning_curve[:, 0]
    assert curve[-1] < curve[0] - 1.0
    assert isinstance(env.parameters, PolicyParameters)


def test_import_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.delitem(sys.modules, "dmpkit.policy.gym")
    with pytest.raises(ImportError, match=r"dmpkit\[gym\]"):
        importlib.import_module("dmpkit.policy.gym")

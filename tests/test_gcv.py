"""forcing_weight='gcv': the replay objective's forcing weight chosen by cross-validation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dmpkit import DiscreteDMP, Trajectory
from dmpkit.data.differentiation import differentiate
from dmpkit.data.modelfile import FileFormatError, load_model, save_model
from dmpkit.learning.gcv import GCV_GRID, GcvSystem, gcv_scores, solve_gcv


def random_system(rng, n=40, k=6, columns=3, strength=1.0):
    """Explicit rows of a data term, a regulariser and a fixed term, and their normal equations."""
    a, h = rng.normal(size=(n, k)), rng.normal(size=(5, k))
    f = strength * rng.normal(size=(2 * n, k))
    e, c, g = rng.normal(size=(n, columns)), rng.normal(size=(2 * n, columns)), rng.normal(
        size=(5, columns)
    )
    system = GcvSystem(
        a.T @ a, a.T @ e, np.sum(e**2, axis=0),
        a.T @ a + h.T @ h, a.T @ e + h.T @ g,
        f.T @ f, f.T @ c,
        n_rows=n, n_eliminated=1,
    )
    return system, (a, e, f, c, h, g)


def test_the_eigenbasis_gives_the_direct_solutions_residuals_and_traces():
    rng = np.random.default_rng(0)
    system, (a, e, f, c, h, g) = random_system(rng)
    scores, dof = gcv_scores(system)
    for k in (0, 20, 40, 56):
        lam = GCV_GRID[k]
        m = a.T @ a + h.T @ h + lam * f.T @ f
        w = np.linalg.solve(m, a.T @ e + h.T @ g + lam * f.T @ c)
        rss = np.sum((a @ w - e) ** 2, axis=0)
        trace = np.trace(a @ np.linalg.solve(m, a.T)) + 1
        np.testing.assert_allclose(dof[k], trace, rtol=1e-9)
        np.testing.assert_allclose(scores[k], 40 * rss / (40 - trace) ** 2, rtol=1e-7)
    solved, chosen = solve_gcv(system)
    for j in range(3):
        m = a.T @ a + h.T @ h + chosen[j] * f.T @ f
        direct = np.linalg.solve(m, a.T @ e[:, j] + h.T @ g[:, j] + chosen[j] * f.T @ c[:, j])
        np.testing.assert_allclose(solved[:, j], direct, rtol=1e-8, atol=1e-10)
        assert chosen[j] == GCV_GRID[np.argmin(scores[:, j])]


def test_a_weight_that_leaves_no_degree_of_freedom_scores_inf_and_the_largest_is_taken():
    rng = np.random.default_rng(1)
    system, _ = random_system(rng, n=6, k=6, columns=1, strength=1e-6)
    scores, dof = gcv_scores(system)
    assert np.isinf(scores[dof > 5.0]).all()
    # Six rows, six weights and a start, a negligible regulariser: no weight leaves a residual
    # to cross-validate.
    _, chosen = solve_gcv(system)
    assert chosen[0] == GCV_GRID[-1]


def test_an_unconstrained_direction_is_a_clear_error():
    a = np.random.default_rng(4).normal(size=(3, 6))  # 3 rows for 6 weights, no regulariser
    gram, rhs = a.T @ a, a.T @ np.ones((3, 1))
    system = GcvSystem(gram, rhs, np.ones(1), gram, rhs, np.zeros((6, 6)), np.zeros((6, 1)), 3)
    with pytest.raises(ValueError, match=r"not positive definite\); add a ridge"):
        gcv_scores(system)


def stroke(n=120, seed=1, noise=0.002):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.2, n)
    u = t / t[-1]
    clean = (10 * u**3 - 15 * u**4 + 6 * u**5) + 0.3 * np.sin(3 * np.pi * u)
    return t, clean[:, None], (clean + noise * rng.normal(size=n))[:, None]


@pytest.mark.parametrize("formulation", ["minjerk", "ijspeert2013", "schaal2003"])
@pytest.mark.parametrize("given", [False, True])
def test_the_effective_parameters_are_the_trace_of_the_fit_as_a_map_of_the_positions(
    formulation, given, monkeypatch
):
    """GCV's count of parameters against the finite-difference trace of the replay's map.

    With a fixed forcing weight (and no hold, so that the fixed-weight objective is GCV's at that
    weight) the replay on the recorded samples is linear in the recorded positions, the
    derivatives computed from them or given; the trace of that map is what GCV divides by. The
    goal's own share (the last sample moves the goal) is left out of GCV's count: 0.003 of a
    parameter in the velocity form here, under 5e-4 in the others.
    """
    import dmpkit.primitives.discrete_replay as replay

    t, clean, y = stroke(n=50)
    args = (np.gradient(clean, t, axis=0), None) if given else (None, None)
    if given:
        args = (args[0], np.gradient(args[0], t, axis=0))
    seen = {}

    def spy(system, grid=GCV_GRID):
        scores, dof = gcv_scores(system, grid)
        seen.update(zip(grid.tolist(), dof, strict=True))
        return scores, dof

    monkeypatch.setattr(replay, "gcv_scores", spy)
    options = {"formulation": formulation, "hold": 0.0}
    DiscreteDMP(8, forcing_weight="gcv", **options).fit(t, y, *args)
    for k in (8, 40):

        def replayed(positions, k=k):
            dmp = DiscreteDMP(8, forcing_weight=float(GCV_GRID[k]), **options)
            dmp.fit(t, positions, *args)
            return dmp.rollout(dt=t[1] - t[0], t_end=t[-1]).y[: t.size, 0]

        base, trace, eps = replayed(y), 0.0, 1e-5
        for i in range(t.size):
            moved = y.copy()
            moved[i, 0] += eps
            trace += (replayed(moved)[i] - base[i]) / eps
        assert seen[float(GCV_GRID[k])] == pytest.approx(trace, abs=0.01)


@pytest.mark.parametrize(
    "options, demos",
    [
        ({}, 1),
        ({"formulation": "ijspeert2013"}, 2),
        ({"formulation": "schaal2003"}, 1),
        ({"hold_kernel": True}, 1),
    ],
)
def test_the_weights_are_the_fixed_weight_fit_at_the_chosen_weight(options, demos):
    """Without a hold GCV's objective at its chosen weight is the fixed-weight objective."""
    t = np.linspace(0.0, 1.0, 300)
    rng = np.random.default_rng(2)
    base = np.c_[np.sin(2 * t) + 0.2 * t, t**2 - 0.5 * np.cos(3 * t)]
    recordings = [
        Trajectory(t, base * [1.0, 1.0 + 0.3 * d] + 0.002 * rng.normal(size=base.shape))
        for d in range(demos)
    ]
    options = {"hold": 0.0, **options}
    dmp = DiscreteDMP(20, forcing_weight="gcv", **options).fit(recordings)
    assert dmp.forcing_weight_.shape == (2,) and np.all(np.isin(dmp.forcing_weight_, GCV_GRID))
    for j, weight in enumerate(dmp.forcing_weight_):
        fixed = DiscreteDMP(20, forcing_weight=float(weight), **options).fit(recordings)
        ours, theirs = dmp.rollout(t_end=1.0).y[:, j], fixed.rollout(t_end=1.0).y[:, j]
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9 * np.ptp(theirs))


def test_gcv_recovers_the_movement_under_sensor_noise_better_than_the_fixed_weight():
    """A coarse recording with white sensor noise, its derivatives smoothed (as a tennis stroke).

    The fixed weight lets the 50 kernels follow the noise of the 91 positions; GCV weighs the
    smoothed accelerations in and comes closer to the clean movement, with smaller accelerations.
    """
    for seed in range(4):
        rng = np.random.default_rng(seed)
        t = np.linspace(0.0, 0.45, 91)
        u = t / t[-1]
        jerk = 10 * u**3 - 15 * u**4 + 6 * u**5
        clean = np.c_[1.2 * jerk + 0.3 * np.sin(np.pi * u) ** 2, -0.8 * jerk + 0.2 * np.sin(
            2 * np.pi * u
        )]
        y = clean + 0.002 * rng.normal(size=clean.shape)
        yd, ydd = differentiate(t, y, "whittaker", bandwidth=0.05)
        errors, peaks = [], []
        for weight in (1e-6, "gcv"):
            dmp = DiscreteDMP(50, forcing_weight=weight).fit(t, y, yd, ydd)
            replay = dmp.rollout(dt=(t[1] - t[0]) / 4, t_end=t[-1])
            at = np.stack([np.interp(t, replay.t, c) for c in replay.y.T], axis=1)
            errors.append(np.sqrt(np.mean((at - clean) ** 2)))
            peaks.append(np.abs(replay.ydd[replay.t > 0.1 * t[-1]]).max())
        assert errors[1] < 0.9 * errors[0]
        assert peaks[1] < peaks[0]


def test_above_the_default_weight_the_fit_is_the_fixed_weight_fit_with_its_hold():
    """Above 1e-6 the hold weighs 100 times the recording's forcing rows, as a fixed weight's."""
    rng = np.random.default_rng(5)
    t = np.linspace(0.0, 0.45, 91)
    u = t / t[-1]
    y = np.c_[u**2 * (3 - 2 * u), np.sin(np.pi * u)] + 0.002 * rng.normal(size=(91, 2))
    yd, ydd = differentiate(t, y, "whittaker", bandwidth=0.03)
    dmp = DiscreteDMP(30, forcing_weight="gcv").fit(t, y, yd, ydd)
    assert np.all(dmp.forcing_weight_ > 1e-6)
    for j, weight in enumerate(dmp.forcing_weight_):
        fixed = DiscreteDMP(30, forcing_weight=float(weight)).fit(t, y, yd, ydd)
        ours, theirs = dmp.rollout(t_end=0.9).y[:, j], fixed.rollout(t_end=0.9).y[:, j]
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9 * np.ptp(theirs))


def test_on_clean_positions_gcv_keeps_the_default_reproduction():
    t = np.linspace(0.0, 2.0, 1000)
    u = t / 2.0
    y = np.c_[np.sin(2.5 * u), u**2 - 0.4 * np.sin(4.0 * u)]
    errors = []
    for weight in (1e-6, "gcv"):
        replay = DiscreteDMP(50, forcing_weight=weight).fit(t, y).rollout(dt=t[1] - t[0])
        errors.append(np.sqrt(np.mean((replay.y[: t.size] - y) ** 2)) / np.ptp(y, axis=0).max())
    assert errors[1] <= 1.05 * errors[0]


@pytest.mark.filterwarnings("ignore::dmpkit.primitives.discrete_plan.DegenerateAmplitudeWarning")
@pytest.mark.parametrize("formulation", ["minjerk", "ijspeert2013", "schaal2003", "hoffmann2009"])
def test_a_dof_that_does_not_move_is_fitted_without_error(formulation):
    """Its goal at its start: amplitude-scaled formulations have no forcing term to fit there."""
    t = np.linspace(0.0, 1.0, 200)
    y = np.c_[t**2, np.zeros_like(t), np.sin(3 * t)]
    dmp = DiscreteDMP(20, formulation, forcing_weight="gcv").fit(t, y)
    replay = dmp.rollout()
    assert np.all(np.isfinite(dmp.weights_)) and np.all(np.isfinite(replay.y))
    np.testing.assert_allclose(replay.y[:, 1], 0.0, atol=1e-12)


def test_forcing_weight_is_reported_per_dof():
    t = np.linspace(0.0, 1.0, 200)
    y = np.c_[t**2, np.sin(t)]
    np.testing.assert_array_equal(DiscreteDMP(10).fit(t, y).forcing_weight_, [1e-6, 1e-6])
    np.testing.assert_array_equal(
        DiscreteDMP(10, forcing_weight=0.01).fit(t, y).forcing_weight_, [0.01, 0.01]
    )


@pytest.mark.parametrize(
    "options, message",
    [
        ({"forcing_weight": "GCV"}, "forcing_weight must be a number >= 0 or 'gcv'"),
        ({"forcing_weight": "auto"}, "forcing_weight must be a number >= 0 or 'gcv'"),
        ({"forcing_weight": "gcv", "objective": "forcing"}, "forcing_weight='gcv' chooses"),
        ({"forcing_weight": "gcv", "learner": "lwr"}, "forcing_weight='gcv' chooses"),
        ({"forcing_weight": -1.0}, "forcing_weight"),
    ],
)
def test_bad_forcing_weights_are_refused(options, message):
    t = np.linspace(0.0, 1.0, 100)
    with pytest.raises(ValueError, match=message):
        DiscreteDMP(10, **options).fit(t, t[:, None] ** 2)


def test_a_gcv_model_file_is_read_back_exactly(tmp_path):
    t = np.linspace(0.0, 1.0, 200)
    rng = np.random.default_rng(3)
    y = np.c_[t**2, np.sin(t)] + 0.001 * rng.normal(size=(200, 2))
    dmp = DiscreteDMP(20, forcing_weight="gcv").fit(t, y, np.gradient(y, t, axis=0))
    back = load_model(save_model(dmp, tmp_path / "m.json"))
    assert back.forcing_weight == "gcv"
    np.testing.assert_array_equal(back.forcing_weight_, dmp.forcing_weight_)
    np.testing.assert_array_equal(back.weights_, dmp.weights_)
    np.testing.assert_array_equal(back.rollout().y, dmp.rollout().y)
    # A negative weight is refused; a file without the entry (older) loads without it.
    data = json.loads((tmp_path / "m.json").read_text())
    data["learned"]["forcing_weight"] = [-1.0, 0.0]
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(FileFormatError, match="forcing_weight must be >= 0"):
        load_model(tmp_path / "bad.json")
    del data["learned"]["forcing_weight"]
    (tmp_path / "old.json").write_text(json.dumps(data))
    assert not hasattr(load_model(tmp_path / "old.json"), "forcing_weight_")


def test_the_kept_target_responses_give_the_fit_of_a_new_grid():
    """A refit reads the responses' forcing target kept for its grid; a fresh one computes it."""
    import dmpkit.primitives.discrete_replay as replay

    t = np.linspace(0.0, 1.0, 300)
    rng = np.random.default_rng(6)
    y = np.c_[np.sin(2 * t), t**2] + 0.002 * rng.normal(size=(300, 2))
    first = DiscreteDMP(20, forcing_weight="gcv").fit(t, y)
    again = DiscreteDMP(20, forcing_weight="gcv").fit(t, y)
    # The same positions over twice the duration: one kept unit grid serves both.
    slower = DiscreteDMP(20, forcing_weight="gcv").fit(2.0 * t, y)
    replay._ANSWERS._store.clear()
    fresh = DiscreteDMP(20, forcing_weight="gcv").fit(2.0 * t, y)
    np.testing.assert_array_equal(again.weights_, first.weights_)
    np.testing.assert_array_equal(slower.forcing_weight_, first.forcing_weight_)
    np.testing.assert_allclose(fresh.weights_, slower.weights_, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(fresh.forcing_weight_, slower.forcing_weight_)


def test_a_pose_dmp_chooses_its_six_weights_and_keeps_them(tmp_path):
    from dmpkit.primitives.cartesian_discrete import CartesianDMP

    t = np.linspace(0.0, 1.0, 200)
    rng = np.random.default_rng(7)
    p = np.c_[t, t**2, np.sin(t)] + 0.001 * rng.normal(size=(200, 3))
    angle = 0.5 * t
    q = np.c_[np.cos(angle / 2), np.sin(angle / 2), 0 * t, 0 * t]
    dmp = CartesianDMP(20, forcing_weight="gcv").fit(t, p, q)
    assert dmp.dmp_.forcing_weight_.shape == (6,)
    back = load_model(save_model(dmp, tmp_path / "pose.json"))
    np.testing.assert_array_equal(back.dmp_.forcing_weight_, dmp.dmp_.forcing_weight_)
    np.testing.assert_array_equal(back.rollout().positions, dmp.rollout().positions)

"""The discrete and rhythmic primitives share one API shape, and each name has one spelling.

The spellings of before 0.1.0 (never released) are gone: passing or setting one fails.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit import DiscreteDMP, RhythmicDMP
from dmpkit.data.modelfile import load_model, save_model
from dmpkit.numerics.periodic import TWO_PI, default_width
from dmpkit.primitives.cartesian_discrete import CartesianDMP
from dmpkit.primitives.discrete import DiscreteRunner
from dmpkit.primitives.rhythmic_dmp import kernel_width, width_scale_of
from dmpkit.primitives.rhythmic_online import OnlineRhythmicLearner
from dmpkit.primitives.rhythmic_runner import RhythmicRunner
from dmpkit.primitives.runner import PoseRunner, Runner
from dmpkit.primitives.streaming import StreamingDMP

T = np.linspace(0.0, 1.0, 201)
S = minimum_jerk(T)
REACH = np.c_[S, 0.5 - 0.3 * S]
TP = np.arange(0.0, 3.0, 0.004)
WAVE = np.c_[np.sin(TWO_PI * TP / 0.75), 0.4 + 0.5 * np.cos(TWO_PI * TP / 0.75)]


@pytest.fixture(scope="module")
def discrete():
    return DiscreteDMP(20).fit(T, REACH)


@pytest.fixture(scope="module")
def rhythmic():
    return RhythmicDMP(15).fit(TP, WAVE, period=0.75)


def _steps(runner, n=200, dt=0.002, change=None):
    out = []
    for k in range(n):
        if change is not None and k == n // 4:
            change(runner)
        out.append(np.concatenate(runner.step(dt)))
    return np.array(out)


# ---------------------------------------------------------------------- kernel width


def test_width_scale_means_the_same_on_both_primitives():
    """A kernel's standard deviation over the centre spacing is ``width_scale`` on both."""
    for scale in (0.3, 0.55, 1.0, 2.0):
        disc = DiscreteDMP(30, width_scale=scale).fit(T, REACH)
        sigma = np.sqrt(1.0 / (2.0 * disc.widths_[:-1]))
        np.testing.assert_allclose(sigma / np.abs(np.diff(disc.centres_)), scale, rtol=1e-12)
        rhy = RhythmicDMP(30, width_scale=scale).fit(TP, WAVE, period=0.75)
        # Near its centre exp(h (cos x - 1)) is a Gaussian of standard deviation 1 / sqrt(h).
        sigma = 1.0 / np.sqrt(rhy.widths_)
        np.testing.assert_allclose(sigma / np.diff(rhy.centres_).mean(), scale, rtol=1e-12)
        x = np.linspace(-0.02, 0.02, 5) * sigma[0]  # the Gaussian limit, numerically
        np.testing.assert_allclose(
            np.exp(rhy.widths_[0] * (np.cos(x) - 1.0)), np.exp(-(x**2) / (2 * sigma[0] ** 2)),
            rtol=1e-8,
        )


def test_default_rhythmic_widths_are_unchanged():
    for n in (8, 25, 60):
        assert RhythmicDMP(n).config.width == default_width(n)
        assert RhythmicDMP(n, learner="lwr").config.width == default_width(n, local=True)
        assert RhythmicDMP(n).config.width_scale == pytest.approx(1.0, rel=1e-12)
        np.testing.assert_allclose(kernel_width(n, width_scale_of(n, 37.0)), 37.0, rtol=1e-12)
    assert RhythmicDMP(25, learner="lwr").config.width_scale == pytest.approx(
        np.sqrt(25 / 2.5) / TWO_PI
    )


def test_the_old_spellings_are_gone(discrete, rhythmic):
    for old in ({"width": 40.0}, {"baseline": "mean"}, {"amplitude": "one"}):
        with pytest.raises(TypeError):
            RhythmicDMP(15, **old)
        with pytest.raises(ValueError, match="has no parameter"):
            RhythmicDMP(15).set_params(**old)
    with pytest.raises(TypeError):
        OnlineRhythmicLearner(1, 10, width=30.0)
    with pytest.raises(TypeError):
        discrete.start(goal_filter=True)
    with pytest.raises(TypeError):
        rhythmic.start(modulation_filter=False)
    with pytest.raises(TypeError):
        rhythmic.start(alpha_modulation=8.0)
    for runner, names in (
        (discrete.start(), ("goal", "duration", "yd", "ydd")),
        (rhythmic.start(), ("period", "frequency", "amplitude", "baseline", "y", "yd", "ydd")),
    ):
        for name in names:
            with pytest.raises(AttributeError):
                setattr(runner, name, 1.0)
    for runner, name in ((discrete.start(), "target_goal"), (discrete.start(), "goal_filter"),
                         (rhythmic.start(), "alpha_modulation")):
        assert not hasattr(runner, name)
    for name in ("width", "baseline", "amplitude"):
        assert not hasattr(rhythmic, name)


def test_sklearn_clone_keeps_the_new_names():
    base = pytest.importorskip("sklearn.base")
    model = RhythmicDMP(12, width_scale=0.7, baseline_estimate="midrange")
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        twin = base.clone(model)
    assert twin.get_params() == model.get_params()


# ---------------------------------------------------------------------- names


def test_rhythmic_fit_keeps_dof_names_in_the_model_file(tmp_path):
    dmp = RhythmicDMP(15).fit(TP, WAVE, period=0.75, names=["hip", "knee"])
    assert dmp.dof_names_ == ["hip", "knee"]
    assert RhythmicDMP(15).fit(TP, WAVE, period=0.75).dof_names_ == ["y0", "y1"]
    loaded = load_model(save_model(dmp, tmp_path / "beat.json"))
    assert loaded.dof_names_ == ["hip", "knee"]
    np.testing.assert_array_equal(loaded.rollout(dt=0.004).y, dmp.rollout(dt=0.004).y)
    with pytest.raises(ValueError, match="names must hold one name per DOF"):
        RhythmicDMP(15).fit(TP, WAVE, period=0.75, names=["hip"])
    with pytest.raises(ValueError, match="names must be distinct"):
        RhythmicDMP(15).fit(TP, WAVE, period=0.75, names=["a", "a"])


# ---------------------------------------------------------------------- filters


def test_filter_changes_is_one_keyword_and_the_old_ones_agree(discrete, rhythmic):
    def move_goal(r):
        r.set_goal([1.3, 0.1])

    new = _steps(discrete.start(filter_changes=True), change=move_goal)
    jump = _steps(discrete.start(), change=move_goal)
    # Filtered, the acceleration does not jump at the goal change; unfiltered it does.
    assert np.max(np.abs(np.diff(new[:, 4:], axis=0))) < 0.2 * np.max(
        np.abs(np.diff(jump[:, 4:], axis=0))
    )

    def modulate(r):
        r.set_amplitude([1.5, 0.5])
        r.set_baseline([0.2, 0.0])

    filtered, jumped = (
        _steps(rhythmic.start(filter_changes=flag, alpha_filter=8.0), change=modulate)
        for flag in (True, False)
    )
    assert np.max(np.abs(np.diff(filtered[:, 4:], axis=0))) < np.max(
        np.abs(np.diff(jumped[:, 4:], axis=0))
    )
    runner = rhythmic.start(alpha_filter=8.0)
    assert runner.filter_changes and runner.alpha_filter == 8.0
    assert rhythmic.start(filter_changes=False).alpha_filter is None
    assert discrete.start(filter_changes=True).alpha_filter == discrete.config.alpha_goal
    assert discrete.start(filter_changes=True, alpha_filter=3.0).alpha_filter == 3.0
    assert discrete.start().alpha_filter is None


def test_alpha_filter_sets_the_goal_filter_rate(discrete):
    """The first stage of the cascade decays as exp(-alpha_g t / tau)."""
    slow, fast = (discrete.start(filter_changes=True, alpha_filter=a) for a in (4.0, 16.0))
    lags = []
    for runner in (slow, fast):
        runner.set_goal([1.3, 0.1])
        runner.step(0.01)
        lags.append(np.abs(runner.goal - runner.goal_target).max())
    assert lags[1] < lags[0]


# ---------------------------------------------------------------------- runner state


def test_runner_state_is_read_only_with_setters(discrete, rhythmic):
    runner = discrete.start()
    for name in ("y", "z"):
        with pytest.raises(AttributeError):
            setattr(runner, name, np.zeros(2))
    for name in ("tau", "phase", "amplitude_target", "baseline_target", "filter_changes"):
        with pytest.raises(AttributeError):
            setattr(rhythmic.start(), name, 1.0)
    for name in ("tau", "phase", "goal_target", "filter_changes"):
        with pytest.raises(AttributeError):
            setattr(runner, name, 1.0)
    runner.set_duration(2.0)
    assert runner.duration == 2.0 and runner.tau == pytest.approx(discrete.tau_for(2.0))
    beat = rhythmic.start()
    beat.set_period(0.5)
    assert beat.period == pytest.approx(0.5) and beat.frequency == pytest.approx(2.0)
    beat.set_frequency(1.0)
    assert beat.period == pytest.approx(1.0)
    beat.set_amplitude(2.0)
    np.testing.assert_array_equal(beat.amplitude_target, [2.0, 2.0])
    beat.set_baseline([0.1, 0.2])
    np.testing.assert_array_equal(beat.baseline_target, [0.1, 0.2])
    runner.set_goal([1.0, 1.0])
    np.testing.assert_array_equal(runner.goal_target, [1.0, 1.0])


# ---------------------------------------------------------------------- runner constructors


def test_runners_are_built_from_the_model_with_starts_keywords(discrete, rhythmic):
    kwargs = {"goal": [0.8, 0.2], "duration": 1.3, "filter_changes": True}
    a, b = DiscreteRunner(discrete, **kwargs), discrete.start(**kwargs)
    np.testing.assert_array_equal(_steps(a), _steps(b))
    kwargs = {"period": 0.6, "amplitude": [1.2, 0.8], "phase": 1.0, "phase_offsets": [0.0, 0.5]}
    a, b = RhythmicRunner(rhythmic, **kwargs), rhythmic.start(**kwargs)
    np.testing.assert_array_equal(_steps(a), _steps(b))
    with pytest.raises(ValueError, match="not fitted"):
        DiscreteRunner(DiscreteDMP(10))
    with pytest.raises(ValueError, match="not fitted"):
        RhythmicRunner(RhythmicDMP(10))
    with pytest.raises(TypeError, match="positional"):
        DiscreteRunner(discrete, [0.0, 0.0])
    with pytest.raises(TypeError, match="positional"):
        RhythmicRunner(rhythmic, 0.1)


def test_both_runners_satisfy_the_protocol_with_the_same_members(discrete, rhythmic):
    shared = ("t", "y", "yd", "ydd", "z", "tau", "phase", "n_dof", "filter_changes",
              "alpha_filter", "step", "set_state")
    runners = (discrete.start(), rhythmic.start())
    for runner in runners:
        assert isinstance(runner, Runner)
        for name in shared:
            assert hasattr(runner, name), f"{type(runner).__name__} lacks {name}"
    assert hasattr(runners[0], "set_goal") and hasattr(runners[0], "set_duration")
    assert hasattr(runners[1], "set_baseline") and hasattr(runners[1], "set_period")
    p = np.c_[0.2 * S, 0.1 * S, 0.3 + 0.0 * S]
    q = np.tile([1.0, 0.0, 0.0, 0.0], (S.size, 1))
    pose = CartesianDMP(10).fit(T, p, q).start(filter_changes=True)
    assert isinstance(pose, PoseRunner)
    pose.set_duration(1.5)
    assert pose.duration == 1.5
    pose.set_goal(position=[0.5, 0.0, 0.3], orientation=[0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(pose.goal_position_target, [0.5, 0.0, 0.3])
    assert abs(abs(pose.goal_orientation_target @ [0.0, 0.0, 0.0, 1.0]) - 1.0) < 1e-12
    assert not hasattr(pose, "target_goal_position") and not hasattr(pose, "goal_orientation")
    with pytest.raises(TypeError):
        CartesianDMP(10).fit(T, p, q).start(goal_filter=True)


# ---------------------------------------------------------------------- online learners


def _online_signal(dt=0.004, seconds=6.0):
    t = np.arange(0.0, seconds, dt)
    return t, np.sin(TWO_PI * 1.2 * t) + 0.3 * np.sin(TWO_PI * 2.4 * t)


def test_online_learners_take_the_samples_time():
    t, y = _online_signal()
    new = OnlineRhythmicLearner(1, 15, frequency=1.0)
    for k in range(t.size):
        new.update(t[k], [y[k]])
    # A constant step in place of the time (the old step form) is refused on the second call.
    old = OnlineRhythmicLearner(1, 15, frequency=1.0)
    old.update(t[1] - t[0], [y[0]])
    with pytest.raises(ValueError, match="t must increase"):
        old.update(t[1] - t[0], [y[1]])
    assert abs(new.frequency - 1.2) < 0.05 * 1.2
    stream = StreamingDMP(DiscreteDMP(10), 1.0)
    for k in range(T.size):
        stream.update(T[k], REACH[k])
    assert stream.n_samples_ == T.size
    with pytest.raises(ValueError, match="t must increase"):
        new.update(t[-1], [0.0])


def test_package_uses_no_deprecated_name(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        for model in (DiscreteDMP(15).fit(T, REACH), RhythmicDMP(15).fit(TP, WAVE)):
            model.rollout(dt=0.005)
            runner = model.start(filter_changes=True)
            _steps(runner, 20)
            runner.set_state(runner.y, runner.yd)
            load_model(save_model(model, tmp_path / "m.json")).start().step(0.002)
        learner = OnlineRhythmicLearner(1, 10)
        for k in range(50):
            learner.update(0.01 * k, [np.sin(k / 10)])
        learner.to_dmp().start().step(0.002)

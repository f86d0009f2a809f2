"""DiscreteDMP(hold_kernel=True): a kernel after the duration that carries the hold at the goal."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dmpkit import DiscreteDMP, Trajectory
from dmpkit.data.modelfile import load_model, model_to_dict, save_model
from dmpkit.numerics.basis import centres_in_time
from dmpkit.numerics.phase import phase_at
from dmpkit.primitives.cartesian_discrete import CartesianDMP
from dmpkit.primitives.streaming import StreamingDMP


def ends_in_motion(n: int = 1000):
    """A 2-D stroke whose speed rises over its last 2 % (as LASA's Multi_Models_2 #5 does)."""
    t = np.linspace(0.0, 2.0, n)
    u = t / 2.0
    spurt = np.clip((u - 0.98) / 0.02, 0.0, 1.0) ** 2
    y = np.c_[np.sin(2.5 * u) + 0.05 * spurt, u**2 - 0.4 * np.sin(4.0 * u) + 0.04 * spurt]
    return t, y


def relative_rms(replay, demo):
    return np.sqrt(np.mean(np.sum((replay - demo) ** 2, axis=1))) / np.ptp(demo, axis=0).max()


def test_the_hold_kernel_is_one_centre_spacing_after_the_duration():
    t, y = ends_in_motion()
    dmp = DiscreteDMP(20, hold_kernel=True).fit(t, y)
    assert dmp.weights_.shape == (2, 21) and dmp.centres_.shape == dmp.widths_.shape == (21,)
    plain = DiscreteDMP(20).fit(t, y)
    np.testing.assert_array_equal(dmp.centres_[:20], plain.centres_)
    # The phase one kernel spacing (a 19th of the duration) after the duration.
    system = dmp.phase_system
    after = system.phase(phase_at(system, np.array([2.0 * 20 / 19]), dmp.tau_for(2.0)))
    np.testing.assert_allclose(dmp.centres_[-1], after[0], rtol=1e-12)
    # Widths from the spacing to the next centre; the kernel at the duration now has a next one.
    np.testing.assert_array_equal(dmp.widths_[:19], plain.widths_[:19])
    spacing = abs(dmp.centres_[20] - dmp.centres_[19])
    np.testing.assert_allclose(dmp.widths_[19], 1.0 / (2.0 * (0.55 * spacing) ** 2), rtol=1e-12)


@pytest.mark.parametrize(
    "options",
    [{"hold": 0.0}, {"learner": "rfwr"}],
    ids=["no hold", "rfwr"],
)
def test_no_hold_kernel_without_a_hold_or_with_a_grown_basis(options):
    t, y = ends_in_motion(300)
    dmp = DiscreteDMP(20, hold_kernel=True, **options).fit(t, y)
    reference = DiscreteDMP(20, **options).fit(t, y)
    np.testing.assert_array_equal(dmp.centres_, reference.centres_)
    np.testing.assert_array_equal(dmp.weights_, reference.weights_)


def test_a_recording_that_ends_in_motion_is_reproduced_better_and_held_closer():
    """The last kernel of the movement no longer has to hold the goal as well."""
    t, y = ends_in_motion()
    figures = {}
    for hold_kernel in (False, True):
        dmp = DiscreteDMP(50, hold_kernel=hold_kernel).fit(t, y)
        replay = dmp.rollout(dt=t[1], t_end=4.0)
        n = t.size
        drift = np.linalg.norm(replay.y[n:] - y[-1], axis=1).max() / np.ptp(y, axis=0).max()
        figures[hold_kernel] = (relative_rms(replay.y[:n], y), drift)
    assert figures[True][0] < 0.9 * figures[False][0]
    assert figures[True][1] < figures[False][1]


@pytest.mark.parametrize("formulation", ["minjerk", "hoffmann2009", "ijspeert2013", "schaal2003"])
def test_joint_demonstrations_with_given_derivatives_every_formulation(formulation):
    """The general path (two demonstrations, derivatives given): the goal is held after T."""
    t = np.linspace(0.0, 1.0, 401)
    y = np.c_[np.sin(np.pi * t) ** 2 * 0.3 + t, t**3]
    yd, ydd = np.gradient(y, t, axis=0), np.gradient(np.gradient(y, t, axis=0), t, axis=0)
    demos = [Trajectory(t, y, yd, ydd), Trajectory(1.2 * t, y + 0.1, yd / 1.2, ydd / 1.44)]
    dmp = DiscreteDMP(30, formulation, hold_kernel=True).fit(demos)
    assert dmp.weights_.shape == (2, 31)
    for demo in demos:
        replay = dmp.rollout(
            start=demo.y[0], goal=demo.y[-1], duration=demo.duration, dt=demo.t[1],
            start_velocity=demo.yd[0],
        )
        assert relative_rms(replay.y[: demo.n_samples], demo.y) < 5e-3
    # These demonstrations end in motion (yd = 1): the replay overshoots after the duration and
    # comes back, no further than without the hold kernel.
    drift = {}
    for hold_kernel in (False, True):
        model = DiscreteDMP(30, formulation, hold_kernel=hold_kernel).fit(demos)
        replay = model.rollout(t_end=5.0)
        drift[hold_kernel] = np.linalg.norm(replay.y[replay.t > 1.1] - model.goal_, axis=1).max()
        np.testing.assert_allclose(replay.y[-1], model.goal_, atol=1e-4 * np.ptp(y))
    assert drift[True] <= drift[False]


def test_streamed_lwr_is_the_batch_lwr_with_a_hold_kernel():
    from dmpkit.data.differentiation import with_derivatives

    t, y = ends_in_motion(400)
    demo = with_derivatives(Trajectory(t, y), "auto")
    stream = StreamingDMP(DiscreteDMP(30, hold_kernel=True), demo.duration)
    for k in range(demo.n_samples):
        stream.update(demo.t[k], demo.y[k], demo.yd[k], demo.ydd[k])
    streamed = stream.to_dmp()
    batch = DiscreteDMP(30, learner="lwr", hold_kernel=True).fit(demo)
    assert streamed.weights_.shape == batch.weights_.shape == (2, 31)
    scale = np.abs(batch.weights_).max()
    np.testing.assert_allclose(streamed.weights_, batch.weights_, atol=1e-9 * scale)


def test_model_files_keep_the_option_and_older_files_read_without_it(tmp_path):
    t, y = ends_in_motion(300)
    dmp = DiscreteDMP(20, hold_kernel=True).fit(t, y)
    path = save_model(dmp, tmp_path / "m.json")
    back = load_model(path)
    assert back.hold_kernel is True and back.weights_.shape == (2, 21)
    np.testing.assert_array_equal(back.rollout().y, dmp.rollout().y)
    # A file written before the option: its model was fitted without a hold kernel.
    data = model_to_dict(DiscreteDMP(20).fit(t, y))
    del data["hyperparameters"]["hold_kernel"]
    (tmp_path / "old.json").write_text(json.dumps(data))
    old = load_model(tmp_path / "old.json")
    assert old.hold_kernel is False
    assert old.fit(t, y).weights_.shape == (2, 20)


def test_a_model_file_with_a_non_boolean_hold_kernel_is_refused(tmp_path):
    t, y = ends_in_motion(300)
    data = model_to_dict(DiscreteDMP(20).fit(t, y))
    data["hyperparameters"]["hold_kernel"] = 1
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(ValueError, match="hold_kernel must be true or false"):
        load_model(tmp_path / "bad.json")


def test_bad_hold_kernel_is_a_type_error():
    t, y = ends_in_motion(300)
    with pytest.raises(TypeError, match="hold_kernel must be a bool, got str"):
        DiscreteDMP(20, hold_kernel="yes").fit(t, y)


def test_the_pose_dmp_passes_the_option_on():
    t = np.linspace(0.0, 1.0, 300)
    positions = np.c_[t, t**2, np.sin(t)]
    angle = 0.5 * t
    quaternions = np.c_[np.cos(angle / 2), np.sin(angle / 2), np.zeros_like(t), np.zeros_like(t)]
    dmp = CartesianDMP(20, hold_kernel=True).fit(t, positions, quaternions)
    assert dmp.dmp_.weights_.shape == (6, 21)
    assert dmp.get_params()["hold_kernel"] is True


def test_centres_in_time_beyond():
    from dmpkit.primitives.discrete import DiscreteDMP as D

    system = D().phase_system
    inside, _ = centres_in_time(system, 10, 0.55, 0.95)
    more, widths = centres_in_time(system, 10, 0.55, 0.95, 2)
    np.testing.assert_array_equal(more[:10], inside)
    assert more.size == widths.size == 12 and np.all(np.diff(more) < 0)
    single, _ = centres_in_time(system, 1, 0.55, 0.95, 1)
    assert single.size == 2 and single[1] < single[0]

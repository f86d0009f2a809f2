"""The policy-search section of `dmpkit reproduce`: via-point searches and the robot task."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dmpkit.experiments.base import ExperimentReport
from dmpkit.experiments.policy_search import PolicySearchExperiment, viapoint_setup
from dmpkit.experiments.registry import make_experiment


def test_viapoint_setup_misses_the_viapoint_before_the_search():
    dmp, task = viapoint_setup()
    cost = task(dmp)
    assert cost[1] > 0.2  # the straight reach passes far from (3, 3)
    np.testing.assert_allclose(dmp.rollout().y[-1], [4.0, 3.0], atol=0.05)


@pytest.mark.slow
def test_quick_experiment_without_the_robot(tmp_path):
    report = PolicySearchExperiment(quick=True, n_seeds=1, n_updates=8, robot=False).run(tmp_path)
    assert isinstance(report, ExperimentReport)
    assert report.name == "policy"
    assert [c.holds for c in report.claims] == [True, True]
    for fig in report.figures:
        assert fig.path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads(json.dumps(report.to_json()))
    via = data["numbers"]["viapoint"]
    assert via["n_updates"] == 8
    for curve in via["learning_curves_median"].values():
        assert len(curve) == 9
        assert curve[-1] < curve[0]


def test_bad_settings():
    with pytest.raises(ValueError, match="n_seeds"):
        PolicySearchExperiment(n_seeds=0)
    with pytest.raises(TypeError, match="n_updates"):
        PolicySearchExperiment(n_updates=2.5)


@pytest.mark.slow
def test_robot_trial_costs_and_the_quick_robot_search(tmp_path):
    pytest.importorskip("mujoco")
    from dmpkit.experiments.policy_robot import LIMIT_PENALTY, ForehandTrial, scene_for

    scene = scene_for()
    trial = ForehandTrial(-0.25, -0.15, 6.0)
    imitation = trial(scene.swing.dmp)
    assert imitation.shape == (4,)
    assert imitation[2] == 0.0  # the teacher's swing misses this ball
    assert imitation[0] > 0.1
    # A goal far outside the joint limits is refused before it runs.
    wild = scene.swing.dmp.__class__.__new__(scene.swing.dmp.__class__)
    wild.__dict__.update(scene.swing.dmp.__dict__)
    wild.goal_ = scene.swing.dmp.goal_ + 3.0
    refused = trial(wild)
    assert refused[0] == LIMIT_PENALTY and refused[3] == 1.0
    report = make_experiment("policy", quick=True).run(tmp_path)
    robot = report.numbers["robot"]
    assert robot["contact_error_after_m"][0] < 0.5 * robot["contact_error_before_m"][0]
    assert report.claims[-1].holds

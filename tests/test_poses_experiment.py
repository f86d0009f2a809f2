"""The ``poses`` experiment of ``dmpkit reproduce``: pose DMPs, periodic orientation, obstacles,
a pose on the 7-DOF arm."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dmpkit.experiments import poses as P
from dmpkit.experiments.base import Experiment
from dmpkit.experiments.registry import experiment_names, make_experiment
from dmpkit.numerics import quaternion as Q

# Every test here runs a simulation or a subprocess: the quick subset (-m "not slow") skips them.
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    pytest.importorskip("mujoco")
    out = tmp_path_factory.mktemp("poses")
    notes = []
    report = make_experiment("poses", quick=True).run(out, progress=notes.append)
    return out, report, notes


def claim(report, start):
    found = [c for c in report.claims if c.statement.startswith(start)]
    assert len(found) == 1, start
    return found[0]


def test_registered_after_coupling():
    names = experiment_names()
    assert names.index("poses") == names.index("coupling") + 1
    assert isinstance(P.PosesExperiment(quick=True), Experiment)


def test_quick_run_builds_a_report_with_claims_figures_and_a_video(quick_report):
    out, report, notes = quick_report
    assert report.name == "poses"
    assert notes[0] == "pose reproduction" and "figures" in notes
    assert len(report.figures) == 4
    for artifact in report.figures + report.videos:
        assert artifact.path.exists() and artifact.path.stat().st_size > 2000
        assert artifact.path.parent == out
    assert [v.path.suffix for v in report.videos] in ([".mp4"], [".gif"])
    assert "synthetic" in report.synthetic_data.lower()
    data = report.to_json()
    json.dumps(data, allow_nan=False)
    assert len(data["claims"]) == len(report.claims) == 10


def test_pose_claims_meet_the_issue_targets(quick_report):
    _, report, _ = quick_report
    assert claim(report, "The orientation stays on the unit sphere").holds is True
    assert claim(report, "A new goal pose is reached").holds is True
    n = report.numbers
    assert n["norm_error"]["max_abs"] <= 1e-12
    assert n["new_goal"]["position_error_mm"] <= 1.0
    assert n["new_goal"]["orientation_error_deg"] <= 0.1
    assert n["new_goal"]["goal_turn_deg"] > 30
    for row in n["reproduction"]:
        assert row["turn_deg"] > 180 and row["sign_flips_in_demo"] >= 1
        assert row["position_error_pct"] < 1.0 and row["orientation_error_deg"] < 1.0
    # a quick run has fewer than the target's 1,000 cycles: measured, not judged
    assert claim(report, "A periodic orientation repeats").holds is None
    assert n["periodic"]["drift_deg"] <= 0.1
    assert n["moving_rest"]["carried_error_deg"] < 1e-6
    assert n["moving_rest"]["rest_turn_deg"] == pytest.approx(90.0, abs=1.0)


def test_obstacle_terms_beat_the_unmodified_replay(quick_report):
    _, report, _ = quick_report
    obst = report.numbers["obstacles"]
    assert obst["none"]["entered_pct"] > 90
    for name in ("steering angle", "potential field"):
        assert obst[name]["success_pct"] > 60
        assert obst[name]["entered_pct"] < 20
        assert obst[name]["median_overhead_pct"] > 0
        c = claim(report, f"Obstacle avoidance ({name})")
        assert c.holds is (obst[name]["success_pct"] == 100.0)


def test_the_arm_follows_the_pose_to_the_new_goal(quick_report):
    _, report, _ = quick_report
    arm = report.numbers["arm"]
    assert arm["rate_hz"] == pytest.approx(420.0)
    assert arm["ik_position_error_mm"] < 0.1 and arm["ik_orientation_error_deg"] < 0.6
    assert arm["max_position_error_mm"] < 5.0 and arm["max_orientation_error_deg"] < 1.0
    assert arm["final_position_error_mm"] < 5.0 and arm["final_orientation_error_deg"] < 1.0
    assert arm["goal_shift_mm"] > 40 and arm["goal_turn_deg"] == pytest.approx(20.0)
    from dmpkit.robot.realtime import RULE, real_time_holds

    # One rule judges both real-time claims, on every tick of the run (1.8 s at 420 Hz).
    for start, key in (("The arm's computations", "tick_times"),
                       ("Beside a busy-loop process", "tick_times_loaded")):
        ticks = arm[key]
        assert ticks["ticks"] == arm["ticks"]
        assert ticks["budget_ms"] == pytest.approx(1000 / 420)
        assert ticks["load"]["cpu_count"] >= 1
        c = claim(report, start)
        assert c.holds is real_time_holds(ticks) and c.note.startswith(RULE)


def test_pose_demo_crosses_the_double_cover_boundary():
    t, p, q = P.pose_demo(320.0, n=200)
    assert t.shape == (200,) and p.shape == (200, 3) and q.shape == (200, 4)
    assert np.all(q[:, 0] >= 0.0)
    assert np.any(np.sum(q[1:] * q[:-1], axis=1) < 0.0)
    # the demonstration's turn from its goal reaches beyond 180 deg on one continuous branch
    r = Q.unwrap(Q.log(Q.product(Q.continuous(q), Q.conjugate(Q.continuous(q)[-1]))),
                 reverse=True)
    assert np.degrees(np.max(np.linalg.norm(r, axis=1))) > 180.0


def test_obstacle_layouts_have_a_blocked_but_free_path():
    for start, goal, centre, radius in P.obstacle_layouts(30, seed=3):
        assert np.linalg.norm(goal - start) >= 0.4
        assert 0.03 <= radius <= 0.1
        assert min(np.linalg.norm(start - centre), np.linalg.norm(goal - centre)) >= 2.5 * radius
        # the sphere lies close to the straight line between start and goal
        d = goal - start
        s = np.clip(np.dot(centre - start, d) / np.dot(d, d), 0, 1)
        assert np.linalg.norm(start + s * d - centre) < 1.5 * radius


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="n_layouts"):
        P.PosesExperiment(n_layouts=0)
    with pytest.raises(ValueError, match="cycles"):
        P.PosesExperiment(cycles=1)
    with pytest.raises(TypeError, match="arm and video"):
        P.PosesExperiment(arm="yes")
    with pytest.raises(TypeError, match="seed"):
        P.PosesExperiment(seed=1.5)
    with pytest.raises(ValueError, match="n"):
        P.pose_demo(200.0, n=3)


@pytest.mark.slow
def test_full_run_judges_the_periodic_drift_over_1000_cycles(tmp_path):
    report = P.PosesExperiment(arm=False, n_layouts=20).run(tmp_path)
    drift = claim(report, "A periodic orientation repeats")
    assert report.numbers["periodic"]["cycles"] == 1000
    assert drift.holds is True
    assert claim(report, "The orientation stays on the unit sphere").holds is True
    assert report.numbers["norm_error"]["steps"] == 10_000
    assert len(report.figures) == 3 and not report.videos

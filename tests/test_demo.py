"""``dmpkit demo --quick``: the report holds every section, and what it shows is true."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest

from dmpkit.cli import main
from dmpkit.data.lasa import load_shape, shape_names
from dmpkit.data.modelfile import load_model
from dmpkit.interface import demo

# Every test here runs a simulation or a subprocess: the quick subset (-m "not slow") skips them.
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    assert main(["demo", "--quick", "--no-progress", "-o", str(out)]) == 0
    return out


def test_report_has_every_section_and_embedded_figures(report, capsys):
    html = (report / "index.html").read_text(encoding="utf-8")
    for key, title in demo.SECTIONS:
        assert f'<section id="{key}">' in html
        assert title in html
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(images) == 8
    for data in images:
        assert base64.b64decode(data)[:8] == b"\x89PNG\r\n\x1a\n"
    # Self-contained: no external resources.
    assert not re.search(r'(src|href)="(https?:|//|[^#d])', html)
    # The error table has a row per shape.
    for name in demo.QUICK_SHAPES:
        assert f"<tr><td>{name}</td>" in html


def test_report_files_beside_it(report):
    rows = (report / "errors.csv").read_text().splitlines()
    assert rows[0] == "shape,demo,relative_rms_error"
    assert len(rows) == 1 + 7 * len(demo.QUICK_SHAPES)
    errors = np.array([float(r.split(",")[2]) for r in rows[1:]])
    assert np.all(errors > 0) and np.all(errors < 0.02)
    for name in demo.QUICK_SHAPES:
        model = load_model(report / "models" / f"{name}.json")
        assert model.weights_.shape == (2, demo.N_BASIS)


def test_lasa_loader():
    names = shape_names()
    assert len(names) == 30 and "GShape" in names
    demos = load_shape("Angle")
    assert len(demos) == 7
    for d in demos:
        assert d.y.shape == (1000, 2) and d.yd.shape == d.ydd.shape == (1000, 2)
        np.testing.assert_allclose(d.y[-1], 0.0, atol=1e-6)
    with pytest.raises(ValueError, match="name must be one of the LASA shapes"):
        load_shape("Circle")


def test_reproduction_error_is_measured_on_the_recorded_samples():
    res = demo.learn_shape("Angle")
    d, replay = res.demos[0], res.replays[0]
    assert replay.n_samples == d.n_samples
    np.testing.assert_array_equal(replay.t, d.t)
    e = demo.relative_rms_error(replay.y, d)
    assert e == res.errors[0]
    assert e < 0.005
    # The metric is RMS distance over the extent: a shift by 1 % of the extent reads 1 %.
    assert demo.relative_rms_error(d.y + np.array([0.01 * d.extent, 0.0]), d) == pytest.approx(0.01)


def test_push_and_goal_jump_scenarios_converge():
    res = demo.learn_shape("Angle")
    model, d = res.models[0], res.demos[0]
    pushed, p_from, p_to, _ = demo.run_push(model, d)
    assert np.linalg.norm(p_to - p_from) == pytest.approx(0.2 * d.extent)
    assert np.linalg.norm(pushed[-1] - model.goal_) < 0.02 * d.extent
    new_goal = model.goal_ + np.array([10.0, -5.0])
    _, _, ydd_nominal = demo.run_goal_jump(model, None, False)
    for goal_filter in (False, True):
        _, y, ydd = demo.run_goal_jump(model, new_goal, goal_filter)
        assert np.linalg.norm(y[-1] - new_goal) < 0.02 * d.extent
        effect = np.linalg.norm(ydd - ydd_nominal, axis=1)
        assert np.all(effect[:201] == 0.0)
        # The raw goal changes the acceleration at once, by |K dg + du| / tau^2 with du the
        # forcing term's change with the goal (-K s dg for hoffmann2009, the minimum-jerk
        # transport's for the default); the filtered goal starts changing it from zero.
        tau = model.tau_for(model.duration_)
        stiffness = model.alpha_z * model.alpha_z / 4.0  # K = alpha_z beta_z, beta_z = alpha_z / 4
        when = np.array([201 * model.duration_ / 500])
        du = model.forcing_term(when, goal=new_goal)[1] - model.forcing_term(when)[1]
        immediate = np.linalg.norm(stiffness * (new_goal - model.goal_) + du[0]) / tau**2
        if goal_filter:
            assert effect[201] < 0.05 * immediate
        else:
            assert effect[201] == pytest.approx(immediate, rel=0.05)

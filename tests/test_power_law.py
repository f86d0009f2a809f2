"""The power-law and planarity analysis: exact on harmonic ellipses, against analytic curvature,
planar and twisted figure 8s, and clear errors for bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmpkit.data.io import read_trajectory, write_trajectory
from dmpkit.data.trajectory import Trajectory
from dmpkit.experiments.power_law import (
    curvature,
    curve_kinematics,
    fit_plane,
    fit_power_law,
    lobe_planarity,
    normal_angle,
    power_law,
)

RATE = 420.0


def ellipse(a, b, freq=1.0, cycles=3, rotation=None, centre=(0.0, 0.0, 0.0)):
    t = np.arange(int(cycles * RATE / freq) + 1) / RATE
    w = 2 * np.pi * freq
    local = np.column_stack([a * np.cos(w * t), b * np.sin(w * t), np.zeros_like(t)])
    rot = np.eye(3) if rotation is None else rotation
    return t, local @ rot.T + np.asarray(centre)


def rotation(ax, ay):
    cx, sx, cy, sy = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    return ry @ rx


def test_harmonic_ellipse_gives_exactly_one_third():
    a, b, f = 0.10, 0.04, 1.5
    t, y = ellipse(a, b, f, cycles=4, rotation=rotation(0.4, 0.9), centre=(0.4, -0.1, 1.0))
    res = power_law(t, y, period=1.0 / f)
    assert len(res.cycles) == 3  # 4 cycles minus the trimmed ends: three whole ones
    np.testing.assert_allclose(res.beta, 1.0 / 3.0, atol=1e-6)
    np.testing.assert_allclose(res.r2, 1.0, atol=1e-8)
    np.testing.assert_allclose(res.k, 2 * np.pi * f * (a * b) ** (1 / 3), rtol=1e-3)
    assert res.pooled.r2_origin == pytest.approx(1.0, abs=1e-8)


@settings(max_examples=25, deadline=None)
@given(
    a=st.floats(0.02, 0.5),
    aspect=st.floats(0.2, 0.9),
    freq=st.floats(0.5, 3.0),
    ax=st.floats(-1.5, 1.5),
    ay=st.floats(-1.5, 1.5),
)
def test_power_law_holds_for_every_harmonic_ellipse(a, aspect, freq, ax, ay):
    t, y = ellipse(a, aspect * a, freq, cycles=2, rotation=rotation(ax, ay))
    res = power_law(t, y, period=1.0 / freq)
    assert abs(res.pooled.beta - 1.0 / 3.0) < 1e-4


def test_non_harmonic_timing_breaks_the_law():
    # The same ellipse traversed with a non-uniform phase: the geometry is unchanged, the
    # speed profile is not, and the exponent moves away from 1/3.
    t = np.arange(3 * 420 + 1) / RATE
    phase = 2 * np.pi * t + 0.3 * np.sin(2 * np.pi * t)
    y = np.column_stack([0.1 * np.cos(phase), 0.05 * np.sin(phase), 0 * t])
    res = power_law(t, y, period=1.0)
    assert np.all(np.abs(res.beta - 1.0 / 3.0) > 0.02)
    assert np.all(res.r2 < 0.95)


def test_curvature_matches_analytic_ellipse_and_helix():
    a, b = 0.2, 0.05
    t, y = ellipse(a, b, cycles=2)
    kin = curve_kinematics(t, y)
    w = 2 * np.pi
    exact = a * b / (a**2 * np.sin(w * t) ** 2 + b**2 * np.cos(w * t) ** 2) ** 1.5
    inner = slice(20, -20)
    np.testing.assert_allclose(kin.curvature[inner], exact[inner], rtol=2e-3)
    speed = w * np.hypot(a * np.sin(w * t), b * np.cos(w * t))
    np.testing.assert_allclose(kin.speed[inner], speed[inner], rtol=1e-4)
    # A helix of radius r and pitch c has the constant curvature r / (r^2 + c^2).
    s = np.linspace(0, 6 * np.pi, 2000)
    r, c = 0.3, 0.1
    vel = np.column_stack([-r * np.sin(s), r * np.cos(s), c + 0 * s])
    acc = np.column_stack([-r * np.cos(s), -r * np.sin(s), 0 * s])
    np.testing.assert_allclose(curvature(vel, acc), r / (r**2 + c**2), rtol=1e-12)


def test_inflection_points_are_left_out():
    # A figure 8 has two inflections per cycle, where R diverges: they must not enter the fit.
    t = np.arange(3 * 420 + 1) / RATE
    w = 2 * np.pi
    y = np.column_stack([0.1 * np.sin(2 * w * t), 0.15 * np.sin(w * t), 0 * t])
    res = power_law(t, y, period=1.0)
    kin = res.kinematics
    assert np.all(np.isfinite(kin.radius[res.used]))
    # The inflections lie at the node, t = k / 2: samples within 5 ms of one are dropped.
    near_node = np.abs(t - np.round(2 * t) / 2) < 0.005
    assert not np.any(res.used & near_node)
    assert kin.curvature[res.used].min() > 0.03 * np.median(kin.curvature[20:-20])
    assert len(res.cycles) == 2
    assert 0.9 < res.used.sum() / (2 * 420) < 1.0


def test_planar_figure8_has_coplanar_lobes():
    t = np.arange(3 * 420 + 1) / RATE
    w = 2 * np.pi
    local = np.column_stack([0.1 * np.sin(2 * w * t), 0.15 * np.sin(w * t), 0 * t])
    y = local @ rotation(0.7, -0.3).T
    cycles = lobe_planarity(t, y, period=1.0)
    assert len(cycles) == 2
    for c in cycles:
        assert c.angle_deg < 1e-3
        assert max(c.lobes[0].flatness, c.lobes[1].flatness, c.whole.flatness) < 1e-9


@pytest.mark.parametrize("tilt_deg", [10.0, 20.0, 35.0])
def test_twisted_figure8_has_lobes_at_the_built_angle(tilt_deg):
    # Lobe y > 0 lies in the plane z = m x, lobe y < 0 in z = -m x: normals 2 atan(m) apart.
    m = np.tan(np.radians(tilt_deg))
    t = np.arange(2 * 840 + 1) / RATE
    x = np.sin(2 * np.pi * t)
    yy = np.sin(np.pi * t)
    y = np.column_stack([x, yy, m * x * np.sign(yy)])
    (c,) = lobe_planarity(t, y, period=2.0)
    assert c.angle_deg == pytest.approx(2 * tilt_deg, abs=0.05)
    assert max(c.lobes[0].flatness, c.lobes[1].flatness) < 1e-6
    assert c.whole.flatness > 0.02


def test_fit_plane_and_normal_angle():
    rng = np.random.default_rng(0)
    uv = rng.uniform(-1, 1, size=(200, 2))
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    e1 = np.cross(n, [0, 0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    pts = uv[:, :1] * e1 + uv[:, 1:] * e2 + 0.01 * rng.standard_normal((200, 1)) * n
    plane = fit_plane(pts)
    assert normal_angle(plane.normal, n) < 1.0
    assert plane.rms == pytest.approx(0.01, rel=0.15)
    assert normal_angle(np.array([0, 0, 1.0]), np.array([0, 1.0, 1.0])) == pytest.approx(45.0)
    assert normal_angle(np.array([0, 0, 1.0]), np.array([0, 0, -1.0])) == pytest.approx(0.0)


def test_recording_from_csv_and_low_pass_filter(tmp_path):
    t, y = ellipse(0.1, 0.05, cycles=3)
    path = write_trajectory(tmp_path / "tip.csv", Trajectory(t, y))
    res = power_law(read_trajectory(path), period=1.0)
    assert res.pooled.beta == pytest.approx(1.0 / 3.0, abs=1e-5)
    rng = np.random.default_rng(1)
    noisy = y + 1e-5 * rng.standard_normal(y.shape)
    filtered = power_law(t, noisy, period=1.0, cutoff=8.0)
    assert filtered.pooled.beta == pytest.approx(1.0 / 3.0, abs=0.01)


def test_two_dimensional_input_is_embedded_in_a_plane():
    t, y = ellipse(0.1, 0.05)
    res2 = power_law(t, y[:, :2], period=1.0)
    res3 = power_law(t, y, period=1.0)
    np.testing.assert_allclose(res2.beta, res3.beta)


def test_straight_line_is_rejected():
    t = np.linspace(0, 2, 500)
    y = np.outer(np.sin(t), [1.0, 2.0, -0.5])
    with pytest.raises(ValueError, match="straight line"):
        power_law(t, y)
    with pytest.raises(ValueError, match="straight line"):
        lobe_planarity(t, y)


def test_nan_is_rejected():
    t, y = ellipse(0.1, 0.05)
    y[100, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        power_law(t, y, period=1.0)


def test_fewer_samples_than_a_cycle_is_rejected():
    t, y = ellipse(0.1, 0.05, cycles=0.8)
    with pytest.raises(ValueError, match="fewer than one cycle"):
        power_law(t, y, period=1.0)
    with pytest.raises(ValueError, match="fewer than one cycle"):
        lobe_planarity(t, y, period=1.0)


def test_other_bad_input():
    t, y = ellipse(0.1, 0.1)  # a circle: R is constant, the exponent undefined
    with pytest.raises(ValueError, match="constant"):
        power_law(t, y, period=1.0)
    t, y = ellipse(0.1, 0.05)
    with pytest.raises(ValueError, match="2 or 3 columns"):
        power_law(t, np.column_stack([y, y]))
    with pytest.raises(ValueError, match="one row per time"):
        power_law(t[:-1], y)
    with pytest.raises(ValueError, match="period"):
        power_law(t, y, period=-1.0)
    with pytest.raises(ValueError, match="inflection_threshold"):
        power_law(t, y, inflection_threshold=1.5)
    with pytest.raises(ValueError, match="no two lobes"):
        lobe_planarity(t, y, period=1.0)
    with pytest.raises(TypeError, match="y is required"):
        power_law(t)
    with pytest.raises(ValueError, match="positive"):
        fit_power_law(np.array([1.0, 0.0, 2.0]), np.array([1.0, 2.0, 3.0]))

"""Obstacle avoidance coupling terms for discrete and Cartesian DMPs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import minimum_jerk
from dmpkit import CartesianDMP
from dmpkit.numerics import quaternion as Q
from dmpkit.primitives.obstacles import (
    Obstacle,
    PotentialField,
    SteeringAngle,
    coupling,
    rollout,
)
from dmpkit.primitives.superposition import point_to_point_dmp


@pytest.fixture(scope="module")
def reach3():
    return point_to_point_dmp(3, 30)


def layouts(n, seed=3):
    """Random start, goal and sphere near the middle of the straight path (synthetic)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        start, goal = rng.uniform(-0.5, 0.5, (2, 3))
        if np.linalg.norm(goal - start) < 0.4:
            continue
        radius = rng.uniform(0.03, 0.1)
        centre = start + rng.uniform(0.35, 0.65) * (goal - start) + rng.normal(0, 0.3 * radius, 3)
        if min(np.linalg.norm(start - centre), np.linalg.norm(goal - centre)) < 2.5 * radius:
            continue
        out.append((start, goal, centre, radius))
    return out


vectors = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array)


@settings(max_examples=60, deadline=None)
@given(vectors, vectors, vectors)
def test_steering_term_turns_the_velocity_away_from_the_obstacle(y, yd, centre):
    term = SteeringAngle(Obstacle(centre))
    c = term(0.0, y, yd, 2.0)
    v = 2.0 * yd
    if np.linalg.norm(np.cross(centre - y, v)) < 1e-6:
        return
    assert abs(np.dot(c, v)) <= 1e-9 * (1 + np.linalg.norm(c) * np.linalg.norm(v))
    # perpendicular to v, pointing away from the obstacle's side of the velocity
    to_o = centre - y
    side = to_o - np.dot(to_o, v) / np.dot(v, v) * v
    assert np.dot(c, side) <= 1e-9
    phi = np.arccos(np.clip(np.dot(to_o, v) / np.linalg.norm(to_o) / np.linalg.norm(v), -1, 1))
    expected = 1000 * np.linalg.norm(v) * phi * np.exp(-20 / np.pi * phi)
    assert np.isclose(np.linalg.norm(c), expected, rtol=1e-9, atol=1e-12)


def test_steering_term_matches_movement_primitives():
    mp = pytest.importorskip("movement_primitives.dmp")
    rng = np.random.default_rng(0)
    for _ in range(20):
        y, yd, o = rng.normal(size=(3, 3))
        ours = SteeringAngle(Obstacle(o))(0.0, y, yd, 1.0)
        theirs = mp.obstacle_avoidance_acceleration_3d(y, yd, o)
        assert np.allclose(ours, theirs, rtol=1e-6, atol=1e-9)


def test_steering_term_in_2d_is_the_planar_rotation():
    term = SteeringAngle(Obstacle([1.0, 0.1]))
    c = term(0.0, np.zeros(2), np.array([1.0, 0.0]))
    assert c.shape == (2,) and c[1] < 0 and abs(c[0]) < 1e-12


@settings(max_examples=60, deadline=None)
@given(vectors, vectors, vectors)
def test_potential_field_is_minus_the_gradient_of_its_potential(y, yd, centre):
    sphere = Obstacle(centre, 0.05)
    term = PotentialField(sphere, strength=2.0, beta=2.0)
    d0 = y - centre
    if sphere.distance(y) < 0.05 or np.linalg.norm(yd) < 1e-3:
        return
    if abs(np.dot(yd, d0)) < 1e-3 * np.linalg.norm(yd) * np.linalg.norm(d0):
        return  # the potential's kink at cos theta = 0 (C is continuous, beta > 1)

    def potential(x):
        v = 1.5 * yd
        d = x - centre
        cos = np.dot(v, d) / (np.linalg.norm(v) * np.linalg.norm(d))
        if cos >= 0:
            return 0.0
        return 2.0 * (-cos) ** 2 * np.linalg.norm(v) / (np.linalg.norm(d) - 0.05)

    h = 1e-6
    grad = np.array([(potential(y + h * e) - potential(y - h * e)) / (2 * h) for e in np.eye(3)])
    scale = 1 + np.abs(grad).max()
    assert np.allclose(term(0.0, y, yd, 1.5), -grad, rtol=1e-4, atol=1e-6 * scale)


def test_terms_vanish_at_rest_and_moving_away():
    sphere = Obstacle([1.0, 0.0, 0.0], 0.2)
    away = np.array([-1.0, 0.2, 0.0])
    for term in (SteeringAngle(sphere), PotentialField(sphere)):
        assert np.all(term(0.0, np.zeros(3), np.zeros(3)) == 0)
    assert np.all(PotentialField(sphere)(0.0, np.zeros(3), away) == 0)
    # the steering term decays as exp(-beta phi): phi is near pi when moving away
    towards = SteeringAngle(sphere)(0.0, np.zeros(3), -away)
    assert np.linalg.norm(SteeringAngle(sphere)(0.0, np.zeros(3), away)) < 1e-6 * np.linalg.norm(
        towards)


@pytest.mark.slow
@pytest.mark.parametrize("make", [lambda o: SteeringAngle(o), lambda o: PotentialField(o)])
def test_random_layouts_avoid_the_sphere_and_reach_the_goal(reach3, make):
    hits_free = successes = 0
    cases = layouts(25)
    for start, goal, centre, radius in cases:
        free = rollout(reach3, [], start=start, goal=goal, duration=1.0, dt=0.002, t_end=2.0)
        hits_free += np.any(np.linalg.norm(free.y - centre, axis=1) < radius)
        out = rollout(reach3, [make(Obstacle(centre, radius))], start=start, goal=goal,
                      duration=1.0, dt=0.002, t_end=2.0)
        clear = np.all(np.linalg.norm(out.y - centre, axis=1) >= radius)
        reached = np.linalg.norm(out.y[-1] - goal) <= 0.01 * np.linalg.norm(goal - start)
        successes += bool(clear and reached)
    assert hits_free == len(cases)  # every layout blocks the plain replay
    assert successes >= 0.8 * len(cases)


def test_moving_obstacle_is_avoided(reach3):
    start, goal = np.zeros(3), np.array([1.0, 0.0, 0.0])
    # a ball crossing the path: at the path's middle when the movement gets there
    ball = Obstacle([0.5, -0.25, 0.0], 0.06, velocity=[0.0, 0.5, 0.0])
    free = rollout(reach3, [], start=start, goal=goal, duration=1.0, dt=0.002, t_end=2.0)
    gap_free = np.min(ball.distance(free.y, free.t))
    out = rollout(reach3, [PotentialField(ball, strength=0.5)], start=start, goal=goal,
                  duration=1.0, dt=0.002, t_end=2.0)
    assert gap_free < 0
    assert np.min(ball.distance(out.y, out.t)) > 0
    assert np.linalg.norm(out.y[-1] - goal) < 0.01


def test_cartesian_dmp_avoids_a_sphere_in_rollout_and_in_step():
    t = np.linspace(0.0, 1.0, 201)
    m = minimum_jerk(t)
    p = np.outer(m, [0.6, 0.0, 0.0])
    q = Q.product(Q.exp(np.outer(m, [0.0, 0.0, 2.0])), Q.exp([0.1, 0.2, 0.3]))
    dmp = CartesianDMP(30).fit(t, p, q)
    sphere = Obstacle([0.3, 0.01, 0.0], 0.05)
    term = SteeringAngle(sphere)
    free = dmp.rollout(dt=0.002, t_end=2.0)
    assert np.min(sphere.distance(free.positions)) < 0
    out = dmp.rollout(dt=0.002, t_end=2.0, terms=[term])
    assert np.min(sphere.distance(out.positions)) > 0
    assert np.linalg.norm(out.positions[-1] - p[-1]) < 0.006
    # the orientation is untouched by a position term
    assert np.max(Q.angle_between(out.quaternions, free.quaternions)) < 1e-9
    runner = dmp.start()
    for _ in range(1000):
        state = runner.step(0.002, terms=[term])
    assert np.allclose(state.position, out.positions[-1], atol=1e-12)


def test_goal_inside_an_obstacle_raises(reach3):
    sphere = Obstacle([1.0, 0.0, 0.0], 0.1)
    with pytest.raises(ValueError, match=r"goal .* lies inside obstacle 0"):
        rollout(reach3, [SteeringAngle(sphere)], start=np.zeros(3), goal=[1.05, 0.0, 0.0])
    with pytest.raises(ValueError, match="inside obstacle"):
        PotentialField(sphere).check_goal([1.0, 0.0, 0.0])
    dmp = CartesianDMP(10).fit(np.linspace(0, 1, 50), np.outer(np.linspace(0, 1, 50), [1, 0, 0]),
                               np.tile([1.0, 0, 0, 0], (50, 1)))
    with pytest.raises(ValueError, match="inside obstacle"):
        dmp.rollout(terms=[PotentialField(sphere)])


def test_bad_obstacle_input():
    with pytest.raises(ValueError, match="center must have 2 or 3"):
        Obstacle([1.0])
    with pytest.raises(ValueError, match="radius must be >= 0"):
        Obstacle([0.0, 0.0], -1.0)
    with pytest.raises(ValueError, match="velocity must have 2"):
        Obstacle([0.0, 0.0], velocity=[1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="NaN"):
        Obstacle([np.nan, 0.0])
    with pytest.raises(ValueError, match="same number of dimensions"):
        SteeringAngle([Obstacle([0.0, 0.0]), Obstacle([0.0, 0.0, 0.0])])
    with pytest.raises(ValueError, match=r"obstacles are 3-D .* position y has 2 entries"):
        SteeringAngle(Obstacle([0.0, 0.0, 0.0]))(0.0, np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="beta must be >= 1"):
        PotentialField(Obstacle([0.0, 0.0]), beta=0.5)


def test_coupling_sums_terms():
    a, b = Obstacle([1.0, 0.0]), Obstacle([0.0, 1.0])
    y, yd = np.array([0.1, 0.0]), np.array([1.0, 1.0])
    total = coupling([SteeringAngle(a), PotentialField(b)], 0.0, y, yd, 1.0)
    assert np.allclose(total, SteeringAngle(a)(0.0, y, yd) + PotentialField(b)(0.0, y, yd))

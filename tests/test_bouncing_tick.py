"""The arm's control tick in the bouncing experiment: fixed work, no growing allocation."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from dmpkit.experiments.bouncing_rest import rest_velocity


def _reference(jac, task, q, q_home, null_gain, damping2):
    pinv = jac.T @ np.linalg.inv(jac @ jac.T + damping2 * np.eye(jac.shape[0]))
    return pinv @ task + (np.eye(jac.shape[1]) - pinv @ jac) @ (null_gain * (q_home - q))


@pytest.mark.parametrize("seed", range(5))
def test_rest_velocity_is_the_damped_pseudo_inverse_with_null_space_term(seed):
    rng = np.random.default_rng(seed)
    jac = rng.standard_normal((6, 7))
    task, q, q_home = rng.standard_normal(6), rng.standard_normal(7), rng.standard_normal(7)
    got = rest_velocity(jac, task, q, q_home, 2.0, 1e-6)
    np.testing.assert_allclose(got, _reference(jac, task, q, q_home, 2.0, 1e-6), rtol=1e-9,
                               atol=1e-12)
    # The task velocity is met (J qd = v up to the damping), whatever the null-space pull.
    np.testing.assert_allclose(jac @ got, task, atol=1e-3)


def test_rest_velocity_near_a_singular_jacobian_stays_bounded():
    jac = np.zeros((6, 7))
    jac[:5, :5] = np.eye(5)  # rank 5: the sixth task direction is unreachable
    task = np.ones(6)
    got = rest_velocity(jac, task, np.zeros(7), np.zeros(7), 0.0, 1e-6)
    np.testing.assert_allclose(got[:5], np.ones(5), rtol=1e-6)
    assert np.all(np.isfinite(got)) and np.abs(got).max() < 2.0


@pytest.mark.slow
def test_arm_tick_allocates_nothing_that_grows_with_the_run():
    import mujoco

    from dmpkit.experiments import bouncing_arm as ba
    from dmpkit.experiments.impact_map import design_sine
    from dmpkit.robot.control import ComputedTorqueController
    from dmpkit.robot.loop import ExecutionLoop

    design = design_sine(0.35, -4.9, g=9.81, alpha=0.46)
    model, data = ba._arm_scene(0.5, 0.0005, design.g)
    q_home = data.qpos[:7].copy()
    rest = ba.CartesianRestRunner(model, q_home)
    centre = rest.pose[:2].copy()
    tracker = ba.BallTracker(model, rest, design=design, impact_height=rest.pose[2] - 0.05,
                             alpha=0.46, centre=centre, capacity=3000)
    ba._place_ball(model, data, [centre[0], centre[1], rest.pose[2] + 0.3])
    mujoco.mj_forward(model, data)
    controller = ComputedTorqueController(model, joints=ba.ARM_JOINTS)
    loop = ExecutionLoop(model, controller, data=data, callbacks=[tracker])
    loop.bind(rest, ba.ARM_JOINTS)
    # The tick's own code, without the loop's recorder: call the parts as the loop does.
    period = controller.period

    def tick():
        tracker(loop)
        rest_out = loop.bindings[0].runner.step(period)
        controller.apply(data, *rest_out)
        mujoco.mj_step(model, data)

    for _ in range(200):
        tick()
    tracemalloc.start()
    for _ in range(200):
        tick()
    first = tracemalloc.take_snapshot()
    for _ in range(1500):
        tick()
    second = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in second.compare_to(first, "filename")
                if s.traceback[0].filename.endswith("bouncing_arm.py"))
    # 1500 more ticks: a per-tick list of rows or timings would add tens of kilobytes.
    assert grown < 2048, grown
    assert tracker.n_ticks == 1900


@pytest.mark.slow
def test_mujoco_own_orbit_is_a_fixed_point_with_the_predicted_modulus():
    import math

    from dmpkit.experiments.bouncing_vertical import (
        VerticalSetup,
        drop_test,
        return_map,
        simulated_orbit,
    )
    from dmpkit.experiments.impact_map import design_sine, spectral_radius

    setup, g, height = VerticalSetup(), 9.81, 0.2
    alpha = drop_test(setup, g, 2 * math.sqrt(2 * g * height) / 1.5)
    design = design_sine(height, -0.5 * g, g=g, alpha=alpha)
    orbit = simulated_orbit(setup, design, (design.impact_time - 0.15 / design.omega,
                                            -design.v_star))
    assert orbit is not None
    state, _ = return_map(setup, design, orbit.t_onset, orbit.v_in)
    assert abs(state[0] - orbit.t_onset) < 1e-5 and abs(state[1] - orbit.v_in) < 1e-4
    assert orbit.a_mid < orbit.a_onset < 0  # the racket decelerates through the contact
    predicted = spectral_radius(orbit.a_mid, g=g, alpha=alpha)
    assert abs(orbit.spectral_radius / predicted - 1) < 0.1
    # Far past the upper bound the simulator has no period-1 orbit near the guess.
    past = design_sine(height, 0.3 * g, g=g, alpha=alpha)
    assert simulated_orbit(setup, past, (past.impact_time, -past.v_star)) is None

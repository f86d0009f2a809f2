"""Ball bouncing: the exact impact map, its orbits and stability, the strategies and the arm."""

import math

import numpy as np
import pytest

from dmpkit.experiments.impact_map import (
    BallLost,
    SineRacket,
    design_sine,
    identify_rate,
    iterate_map,
    maximal_stability_band,
    next_impact,
    numerical_jacobian,
    orbit_eigenvalues,
    orbit_jacobian,
    orbit_residuals,
    period_one_orbits,
    sine_orbit_at_amplitude,
    spectral_radius,
    stable_band,
)

G, ALPHA = 9.81, 0.5


def test_impact_map_hand_computed_case():
    # Racket at rest at height 0: the ball leaves at v = 3 m/s, lands after 2 v / g with -3 m/s
    # and leaves again at alpha * 3 m/s.
    still = SineRacket(0.0, 1.0)
    t1, v1 = next_impact(still, 0.0, 3.0, g=G, alpha=ALPHA)
    assert t1 == pytest.approx(6.0 / G, rel=1e-12)
    assert v1 == pytest.approx(1.5, rel=1e-12)


def test_impact_map_hand_computed_moving_racket():
    # Racket moving up at constant speed u from 0: x_P = u t. The ball (v0 at t = 0) meets it
    # when v0 t - g t^2 / 2 = u t, i.e. t = 2 (v0 - u) / g, arriving at v0 - g t; the new
    # velocity is (1 + alpha) u - alpha (v0 - g t).
    u, v0 = 0.4, 2.5

    def racket(t):
        t = np.asarray(t, float)
        return u * t, u + 0.0 * t, 0.0 * t

    t1, v1 = next_impact(racket, 0.0, v0, g=G, alpha=ALPHA)
    t_hand = 2.0 * (v0 - u) / G
    assert t1 == pytest.approx(t_hand, rel=1e-12)
    assert v1 == pytest.approx((1 + ALPHA) * u - ALPHA * (v0 - G * t_hand), rel=1e-12)


def test_stable_bands_formulas():
    lo, hi = stable_band(G, ALPHA)
    assert lo == pytest.approx(-2 * G * (1 + ALPHA**2) / (1 + ALPHA) ** 2)
    assert hi == 0.0
    mlo, mhi = maximal_stability_band(G, ALPHA)
    assert (mlo, mhi) == pytest.approx((-G, -G * (1 - ALPHA) ** 2 / (1 + ALPHA) ** 2))
    # Inside the maximal band both eigenvalues have modulus alpha; at the bounds one is -1 / +1.
    assert np.abs(orbit_eigenvalues(0.5 * (mlo + mhi), g=G, alpha=ALPHA)) == pytest.approx(
        [ALPHA, ALPHA]
    )
    assert spectral_radius(lo, g=G, alpha=ALPHA) == pytest.approx(1.0)
    assert spectral_radius(-1e-9, g=G, alpha=ALPHA) == pytest.approx(1.0)
    assert np.linalg.det(orbit_jacobian(-3.0, g=G, alpha=ALPHA)) == pytest.approx(ALPHA**2)


@pytest.mark.parametrize("a_star", [-10.0, -5.0, -1.0, 2.0])
def test_design_orbit_and_jacobian_against_finite_differences(a_star):
    d = design_sine(0.3, a_star, g=G, alpha=ALPHA)
    racket = d.racket()
    orbits = period_one_orbits(racket, d.period, g=G, alpha=ALPHA)
    orbit = min(orbits, key=lambda o: abs(o.a - a_star))
    # The design recipe's orbit: impact where the racket has xd* and acceleration a*.
    assert orbit.a == pytest.approx(a_star, abs=1e-7)
    assert orbit.v == pytest.approx(G * d.period / 2)
    assert orbit.xd == pytest.approx(orbit.v * (1 - ALPHA) / (1 + ALPHA))
    assert orbit.t == pytest.approx(d.impact_time, abs=1e-9)
    # The orbit is a fixed point of the map.
    t1, v1 = next_impact(racket, orbit.t, orbit.v, g=G, alpha=ALPHA)
    assert t1 - orbit.t == pytest.approx(d.period, rel=1e-10)
    assert v1 == pytest.approx(orbit.v, rel=1e-10)
    fd = numerical_jacobian(racket, orbit, g=G, alpha=ALPHA)
    np.testing.assert_allclose(fd, orbit_jacobian(a_star, g=G, alpha=ALPHA), atol=1e-6)
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(fd)),
        np.sort_complex(orbit_eigenvalues(a_star, g=G, alpha=ALPHA)),
        atol=1e-5,
    )


@pytest.mark.parametrize("a_star", [-8.0, -3.0, -0.6])
def test_identified_rate_matches_eigenvalue_modulus(a_star):
    d = design_sine(0.2, a_star, g=G, alpha=ALPHA)
    runs = []
    for kick in (0.01, -0.01):
        seq = iterate_map(d.racket(), d.impact_time, d.v_star * (1 + kick), 40, g=G, alpha=ALPHA)
        runs.append(orbit_residuals(seq.t, seq.v, d.period, G))
    assert identify_rate(runs, floor=1e-9) == pytest.approx(
        spectral_radius(a_star, g=G, alpha=ALPHA), rel=0.03
    )


def _deviation_ratio(a_star, g=G, n=100):
    d = design_sine(0.2, a_star, g=g, alpha=ALPHA)
    seq = iterate_map(d.racket(), d.impact_time, d.v_star * 1.01, n, g=g, alpha=ALPHA)
    res = np.linalg.norm(orbit_residuals(seq.t, seq.v, d.period, g), axis=1)
    return res[-10:].max() / res[:10].max()


@pytest.mark.parametrize("g", [G, 0.6 * G])
def test_short_simulation_stable_in_band_and_not_outside(g):
    lo, _ = stable_band(g, ALPHA)
    assert _deviation_ratio(0.5 * lo, g) < 1e-6  # inside: the kick decays
    assert _deviation_ratio(1.15 * lo, g) > 0.5  # below the band: period doubling
    # Above 0 the designed orbit is a saddle: the ball moves to the other orbit of the sine.
    d = design_sine(0.2, -0.3 * lo, g=g, alpha=ALPHA)
    seq = iterate_map(d.racket(), d.impact_time, d.v_star * 1.01, 100, g=g, alpha=ALPHA)
    phase = ((seq.t[-1] - d.impact_time) / d.period) % 1.0
    assert min(phase, 1 - phase) * 2 * math.pi > 0.05


@pytest.mark.slow
def test_mujoco_vertical_stable_in_band_fails_below():
    from dmpkit.experiments.bouncing import classify
    from dmpkit.experiments.bouncing_vertical import VerticalSetup, drop_test, simulate_sine

    setup = VerticalSetup()
    alpha = drop_test(setup, G, 2.6)
    assert 0.45 < alpha < 0.56
    lo, _ = stable_band(G, alpha)
    inside = design_sine(0.2, 0.5 * lo, g=G, alpha=alpha)
    seq = simulate_sine(setup, inside, 40, 0.05)
    assert classify(seq, inside, 40, phase_offset=-0.2, phase_tolerance=0.3) == "stable"
    below = design_sine(0.2, 1.4 * lo, g=G, alpha=alpha)
    seq = simulate_sine(setup, below, 40, 0.05)
    assert classify(seq, below, 40, phase_offset=-0.2, phase_tolerance=0.3) != "stable"


def test_amplitude_reparameterisation_prediction():
    d = design_sine(0.3, -4.9, g=G, alpha=ALPHA)
    new = sine_orbit_at_amplitude(d, 1.2 * d.amplitude)
    orbits = period_one_orbits(new.racket(), d.period, g=G, alpha=ALPHA)
    orbit = min(orbits, key=lambda o: o.a)
    assert orbit.a == pytest.approx(new.a_star, abs=1e-7)
    assert orbit.x + orbit.v**2 / (2 * G) == pytest.approx(new.apex, abs=1e-9)
    with pytest.raises(ValueError, match="amplitude"):
        sine_orbit_at_amplitude(d, 0.5 * d.racket_velocity / d.omega)


def test_strategies_accelerations_at_impact():
    from dmpkit.experiments.racket_strategies import (
        ConstantVelocityController,
        MirrorLawController,
        OscillatorController,
        simulate_strategy,
    )

    d = design_sine(0.3, -4.9, g=G, alpha=ALPHA)
    osc = simulate_strategy(OscillatorController(d.racket()), d.impact_time, d.impact_height,
                            d.v_star * 1.05, 30, g=G, alpha=ALPHA)
    cv = simulate_strategy(ConstantVelocityController(d.v_star, g=G, alpha_hat=ALPHA), 0.0,
                           0.0, d.v_star * 1.05, 30, g=G, alpha=ALPHA)
    mirror = simulate_strategy(MirrorLawController(d.v_star, g=G, alpha_hat=ALPHA), 0.0, 0.0,
                               d.v_star * 1.05, 30, g=G, alpha=ALPHA)
    for seq in (osc, cv, mirror):
        assert not seq.lost
        assert seq.apex[-1] - seq.x[-1] == pytest.approx(0.3, rel=1e-3)
    assert np.all(osc.xdd[5:] < 0)
    np.testing.assert_allclose(cv.xdd[1:], 0.0, atol=1e-9)
    assert np.all(mirror.xdd[1:] > 0)
    # Constant velocity with a correct restitution is deadbeat: one impact restores v*.
    assert cv.v[1] == pytest.approx(d.v_star, rel=1e-9)


def test_bad_input_is_a_clear_value_error():
    racket = SineRacket(0.05, 10.0)
    for alpha in (0.0, 1.0, 1.5, -0.2):
        with pytest.raises(ValueError, match="alpha"):
            next_impact(racket, 0.0, 2.0, g=G, alpha=alpha)
    for g in (0.0, -9.81):
        with pytest.raises(ValueError, match="g"):
            next_impact(racket, 0.0, 2.0, g=g, alpha=ALPHA)
        with pytest.raises(ValueError, match="g"):
            stable_band(g, ALPHA)
    with pytest.raises(ValueError, match="alpha"):
        design_sine(0.3, -5.0, alpha=1.0)

    def falling(t):  # the racket falls away faster than the ball: they never meet
        t = np.asarray(t, float)
        return -10.0 * t**2, -20.0 * t, -20.0 + 0.0 * t

    with pytest.raises(ValueError, match="never meets the ball"):
        next_impact(falling, 0.0, 1.0, g=G, alpha=ALPHA, horizon=5.0)
    with pytest.raises(BallLost):
        next_impact(racket, 0.0, 0.1, g=G, alpha=ALPHA)  # slower than the racket: no flight
    with pytest.raises(TypeError, match="racket"):
        next_impact("sine", 0.0, 2.0)


@pytest.mark.slow
def test_arm_rest_runner_follows_cartesian_pose():
    import mujoco

    from dmpkit.experiments.bouncing_rest import ARM_JOINTS, CartesianRestRunner
    from dmpkit.robot.bouncing_models import ball_bouncing_model

    model = ball_bouncing_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    q = data.qpos[[model.joint(n).qposadr[0] for n in ARM_JOINTS]].copy()
    rest = CartesianRestRunner(model, q)
    goal = rest.pose + np.array([0.05, -0.04, 0.0, 0.01, -0.01])
    rest.shift(goal)
    for _ in range(420):
        rest.step(1 / 420)
    p, rot = rest._fk(rest.y)
    np.testing.assert_allclose(p, goal[:3], atol=1e-4)
    normal = rot[:, 0]  # the racket face's normal is the hand's x axis
    home_normal = rest.home_rotation[:, 0]
    np.testing.assert_allclose(normal[:2] - home_normal[:2], goal[3:], atol=2e-3)


@pytest.mark.slow
def test_arm_bounces_with_tracking_short():
    from dmpkit.experiments.bouncing_arm import run_arm

    d = design_sine(0.35, -4.9, g=G, alpha=0.46)
    run = run_arm(d, 3.0, tracking=True, alpha=0.46)
    assert run.n_bounces >= 5
    assert math.isnan(run.lost_at)
    assert run.tick_cpu.size > 1000

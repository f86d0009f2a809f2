"""Discrete DMPs: the mathematics of issue 2 (convergence, invariances, accuracy, online use)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from conftest import minimum_jerk, minimum_jerk_reach
from dmpkit import DegenerateAmplitudeWarning, DiscreteDMP, Trajectory
from dmpkit.numerics.phase import critical_convergence_u
from dmpkit.primitives.discrete import minimum_jerk_step, transport_weights

FORMULATIONS = ("schaal2003", "ijspeert2013", "hoffmann2009", "minjerk")


def curved_demo(n_dof: int = 2, n: int = 1001, duration: float = 1.0):
    """A minimum-jerk reach with a bump per DOF: starts and ends at rest."""
    t = np.linspace(0.0, duration, n)
    start = np.linspace(-1.0, 0.5, n_dof)
    goal = start + np.linspace(1.0, 2.0, n_dof)
    u = t / duration
    bump = np.sin(np.pi * u) ** 3 * np.sin(3 * np.pi * u)
    y = minimum_jerk_reach(t, start, goal) + 0.4 * bump[:, None] * np.linspace(1.0, -1.0, n_dof)
    return t, y


def rms_relative(a: np.ndarray, b: np.ndarray) -> float:
    extent = np.max(np.ptp(b, axis=0))
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))) / extent)


# --------------------------------------------------------------------------- phase and tau


def test_u95_constant_and_tau_rule():
    u95 = critical_convergence_u(0.95)
    assert (1 + u95) * np.exp(-u95) == pytest.approx(0.05, abs=1e-12)
    assert u95 == pytest.approx(4.743865, abs=1e-6)
    dmp = DiscreteDMP(formulation="schaal2003")
    assert dmp.tau_for(1.0) == pytest.approx(25.0 / (2 * u95))


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_phase_reaches_95_percent_at_duration(formulation):
    t, y = curved_demo()
    dmp = DiscreteDMP(20, formulation).fit(t, y)
    s, _ = dmp.forcing_term(np.array([0.0, 1.0]))
    if formulation == "schaal2003":
        assert s[0] == 0.0 and s[1] == pytest.approx(0.95, abs=1e-12)
    else:
        assert s[0] == 1.0 and s[1] == pytest.approx(0.05, abs=1e-12)


# --------------------------------------------------------------------------- convergence


@pytest.mark.slow
@settings(max_examples=25, deadline=None)
@given(
    formulation=st.sampled_from(FORMULATIONS),
    seed=st.integers(0, 2**31 - 1),
    scale=st.floats(0.1, 1000.0),
    shift=st.floats(-5.0, 5.0),
)
def test_converges_to_goal_for_random_bounded_weights(formulation, seed, scale, shift):
    t, y = curved_demo(3, n=201)
    dmp = DiscreteDMP(15, formulation).fit(t, y)
    rng = np.random.default_rng(seed)
    dmp.weights_ = rng.uniform(-scale, scale, size=dmp.weights_.shape)
    goal = dmp.goal_ + shift
    traj = dmp.rollout(goal=goal, t_end=12.0, dt=0.002)
    assert np.all(np.isfinite(traj.y))
    peak = np.max(np.abs(traj.y - goal))
    assert np.max(np.abs(traj.y[-1] - goal)) <= 1e-4 * (1.0 + peak)
    assert np.max(np.abs(traj.yd[-1])) <= 1e-3 * (1.0 + peak)


# --------------------------------------------------------------------------- invariances


@pytest.mark.slow
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_temporal_scaling_same_path_slower(formulation):
    t, y = curved_demo()
    dmp = DiscreteDMP(30, formulation).fit(t, y)
    base = dmp.rollout(dt=0.002)
    k = 2.5
    slow = dmp.rollout(duration=k * dmp.duration_, dt=k * 0.002)
    np.testing.assert_allclose(slow.t, k * base.t)
    np.testing.assert_allclose(slow.y, base.y, atol=1e-9)
    np.testing.assert_allclose(slow.yd, base.yd / k, atol=1e-8)
    np.testing.assert_allclose(slow.ydd, base.ydd / k**2, atol=1e-7)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_translation_invariance(formulation):
    t, y = curved_demo()
    dmp = DiscreteDMP(30, formulation).fit(t, y)
    base = dmp.rollout()
    delta = np.array([3.0, -7.5])
    moved = dmp.rollout(start=dmp.start_ + delta, goal=dmp.goal_ + delta)
    np.testing.assert_allclose(moved.y, base.y + delta, atol=1e-9)
    np.testing.assert_allclose(moved.yd, base.yd, atol=1e-8)


@pytest.mark.parametrize("formulation", ["schaal2003", "ijspeert2013"])
def test_amplitude_scaled_formulations_scale_the_path(formulation):
    t, y = curved_demo()
    dmp = DiscreteDMP(30, formulation).fit(t, y)
    base = dmp.rollout()
    c = np.array([2.0, -0.5])
    goal = dmp.start_ + c * (dmp.goal_ - dmp.start_)
    scaled = dmp.rollout(goal=goal, start_velocity=c * dmp.start_velocity_)
    np.testing.assert_allclose(scaled.y - dmp.start_, c * (base.y - dmp.start_), atol=1e-9)


def test_goal_across_start_mirrors_only_the_amplitude_scaled_forms():
    """Sending the goal to the other side of the start: the (g - y0) factor mirrors the learned
    forcing term, the hoffmann2009 form keeps it (and still converges to the new goal)."""
    t, y = curved_demo(1)
    for formulation, sign in (("ijspeert2013", -1.0), ("hoffmann2009", 1.0)):
        dmp = DiscreteDMP(30, formulation).fit(t, y)
        across = dmp.start_ - (dmp.goal_ - dmp.start_)
        grid = np.linspace(0, 1, 50)
        _, u_demo = dmp.forcing_term(grid)
        _, u_across = dmp.forcing_term(grid, goal=across)
        if formulation == "hoffmann2009":
            # Only the weight-independent spring-cancelling offset changes.
            offset = dmp.alpha_z**2 / 4 * 2 * (dmp.goal_ - dmp.start_)
            s, _ = dmp.forcing_term(grid)
            u_across = u_across - offset * s[:, None]
        np.testing.assert_allclose(u_across, sign * u_demo, atol=1e-9 * np.abs(u_demo).max())
        traj = dmp.rollout(goal=across, t_end=6.0)
        assert np.all(np.isfinite(traj.y))
        assert abs(traj.y[-1, 0] - across[0]) < 1e-3


# --------------------------------------------------------------------------- accuracy


def _reference(dmp: DiscreteDMP, duration: float, t_eval: np.ndarray):
    """The continuous equations of each formulation, written out here independently of the
    library's discretisation, integrated with solve_ivp (rtol 1e-10)."""
    name = dmp.formulation
    alpha_z = dmp.alpha_z
    beta_z = alpha_z / 4
    k = alpha_z * beta_z
    c, h, w = dmp.centres_, dmp.widths_, dmp.weights_
    y0, g = dmp.start_, dmp.goal_
    n = y0.size

    def phi(s):
        psi = np.exp(-h * (s - c) ** 2)
        return w @ psi / psi.sum()

    transport = transport_weights(dmp.phase_system, alpha_z, beta_z, 0.95, c, h)

    def carried(s):
        psi = np.exp(-h * (s - c) ** 2)
        return transport @ psi / psi.sum()

    if name == "schaal2003":
        alpha_v = alpha_z
        tau = alpha_v * duration / (2 * critical_convergence_u(0.95))

        def rhs(_, state):
            x, v, y, z = state[0], state[1], state[2 : 2 + n], state[2 + n :]
            f = (g - y0) * v * phi(x)
            return np.concatenate(
                [
                    [v / tau, alpha_v * (alpha_v / 4 * (1 - x) - v) / tau],
                    (z + f) / tau,
                    alpha_z * (beta_z * (g - y) - z) / tau,
                ]
            )

        z0 = tau * dmp.start_velocity_
        state0 = np.concatenate([[0.0, 0.0], y0, z0])
    else:
        alpha_x = alpha_z / 3
        tau = alpha_x * duration / np.log(20.0)

        def rhs(_, state):
            x, y, z = state[0], state[1 : 1 + n], state[1 + n :]
            if name == "ijspeert2013":
                f = phi(x) * x * (g - y0)
            elif name == "minjerk":
                f = k * x * phi(x) + (g - y0) * x * carried(x)
            else:
                f = k * (x * phi(x) - (g - y0) * x)
            return np.concatenate(
                [[-alpha_x * x / tau], z / tau, (alpha_z * (beta_z * (g - y) - z) + f) / tau]
            )

        state0 = np.concatenate([[1.0], y0, tau * dmp.start_velocity_])
    sol = solve_ivp(
        rhs, (0.0, t_eval[-1]), state0, t_eval=t_eval, rtol=1e-10, atol=1e-12, method="DOP853"
    )
    offset = 2 if name == "schaal2003" else 1
    return sol.y[offset : offset + n].T


@pytest.mark.slow
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_rollout_matches_reference_integration(formulation):
    t, y = curved_demo(2)
    y = y + 0.05 * np.sin(9 * t)[:, None]  # starts in motion
    dmp = DiscreteDMP(50, formulation).fit(t, y)
    traj = dmp.rollout(dt=0.001)
    ref = _reference(dmp, dmp.duration_, traj.t)
    extent = np.max(np.ptp(traj.y, axis=0))
    assert np.max(np.abs(traj.y - ref)) < 1e-6 * extent


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("learner", ["ridge", "lwr"])
def test_reproduces_its_demonstration(formulation, learner):
    t, y = curved_demo(2)
    dmp = DiscreteDMP(50, formulation, learner=learner).fit(t, y)
    error = rms_relative(dmp.rollout(dt=0.001).y, y)
    assert error < (1e-4 if learner == "ridge" else 5e-3)


def test_error_decreases_with_kernels_lwr():
    t, y = curved_demo(1)
    errors = [
        rms_relative(DiscreteDMP(n, learner="lwr").fit(t, y).rollout().y, y) for n in (10, 20, 40)
    ]
    assert errors[0] > errors[1] > errors[2]
    assert errors[1] < 0.03


@pytest.mark.slow
def test_non_uniform_times_and_given_derivatives():
    rng = np.random.default_rng(3)
    t = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 600)]))
    t_dense, y_dense = curved_demo(2, n=2001)
    y = np.column_stack([np.interp(t, t_dense, y_dense[:, j]) for j in range(2)])
    for formulation in FORMULATIONS:
        dmp = DiscreteDMP(40, formulation).fit(t, y)
        ref = dmp.rollout(dt=0.0005)
        yi = np.column_stack([np.interp(t, ref.t, ref.y[:, j]) for j in range(2)])
        assert rms_relative(yi, y) < 2e-3
    yd = np.gradient(y, t, axis=0)
    ydd = np.gradient(yd, t, axis=0)
    fitted = DiscreteDMP(40).fit(Trajectory(t, y, yd, ydd))
    assert fitted.start_velocity_ == pytest.approx(yd[0])


def test_coarsely_sampled_demo_is_fitted_between_its_samples():
    """30 samples for 50 kernels: the rows are interpolated onto a finer grid, so the forcing
    term cannot oscillate between the samples (fitted at the samples alone, the replay misses
    them by about 7 % of the extent)."""
    t = np.linspace(0, 1, 30)
    y = minimum_jerk(t) + 0.2 * np.sin(np.pi * t) ** 2
    for formulation in FORMULATIONS:
        traj = DiscreteDMP(50, formulation).fit(t, y).rollout(dt=0.001)
        at_samples = np.interp(t, traj.t, traj.y[:, 0])
        assert np.max(np.abs(at_samples - y)) < 0.01
        assert np.max(np.abs(np.diff(traj.ydd[:, 0]))) < 0.5


def test_several_demonstrations_are_fitted_jointly():
    t, y = curved_demo(2)
    demos = [Trajectory(t, y), Trajectory(t * 1.5, y + 1.0)]
    dmp = DiscreteDMP(50).fit(demos)
    assert dmp.duration_ == pytest.approx(1.25)
    np.testing.assert_allclose(dmp.start_, y[0] + 0.5)
    for demo in demos:
        traj = dmp.rollout(start=demo.y[0], goal=demo.y[-1], duration=demo.duration)
        yi = np.column_stack([np.interp(demo.t, traj.t, traj.y[:, j]) for j in range(2)])
        assert rms_relative(yi, demo.y) < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_stays_at_goal_after_the_demonstrated_duration(formulation):
    """Learning the hold at rest keeps the forcing term from pushing the plan off its goal once
    the phase has passed the last kernel."""
    t = np.linspace(0, 1, 1001)
    u = t
    blend = minimum_jerk(u)
    y = np.column_stack([blend, 0.5 * blend + 0.3 * np.sin(np.pi * u) ** 2])
    drift = {}
    for hold in (0.0, 0.3):
        traj = DiscreteDMP(50, formulation, hold=hold).fit(t, y).rollout(t_end=3.0)
        drift[hold] = np.max(np.abs(traj.y[1000:] - y[-1])) / np.max(np.ptp(y, axis=0))
        assert rms_relative(traj.y[:1001], y) < 1e-4
    assert drift[0.3] < 0.003
    assert drift[0.3] < drift[0.0]


# --------------------------------------------------------------------------- start == goal


def out_and_back(n: int = 1001):
    t = np.linspace(0, 1.2, n)
    u = t / t[-1]
    y = np.column_stack([np.sin(np.pi * u) ** 2, 0.5 * np.sin(2 * np.pi * u) * np.sin(np.pi * u)])
    return t, y + np.array([0.3, -0.2])


def test_out_and_back_is_learned_and_replayed_to_shifted_goals():
    t, y = out_and_back()
    dmp = DiscreteDMP(50).fit(t, y)
    traj = dmp.rollout(dt=t[1] - t[0])
    assert rms_relative(traj.y, y) < 0.01
    demo_peak = np.max(np.abs(np.gradient(np.gradient(y, t, axis=0), t, axis=0)))
    extent = np.max(np.ptp(y, axis=0))
    for shift in (0.5, -0.5):  # a goal beside the start, then on the other side
        shifted = dmp.rollout(goal=dmp.goal_ + shift * extent, dt=0.001, t_end=3.0)
        assert np.all(np.isfinite(shifted.ydd))
        assert np.max(np.abs(shifted.ydd)) < 10 * demo_peak
        assert np.max(np.abs(shifted.y[-1] - (dmp.goal_ + shift * extent))) < 0.01 * extent


@pytest.mark.parametrize("formulation", ["schaal2003", "ijspeert2013"])
def test_amplitude_scaled_forms_warn_on_start_equal_goal(formulation):
    t, y = out_and_back()
    with pytest.warns(DegenerateAmplitudeWarning, match="hoffmann2009"):
        DiscreteDMP(20, formulation).fit(t, y)


# --------------------------------------------------------------------------- LASA


@pytest.mark.slow
def test_lasa_reproduction_accuracy_with_defaults():
    """Learned from positions: LASA's stored velocities, integrated, drift from its positions by
    up to 0.4 % of the extent, so they are not used."""
    from dmpkit.data.lasa import load_shape, shape_names

    errors = []
    for name in shape_names():
        for demo in load_shape(name):
            traj = DiscreteDMP(50).fit(demo.t, demo.y).rollout(dt=float(np.mean(np.diff(demo.t))))
            errors.append(rms_relative(traj.y[: demo.n_samples], demo.y))
    assert len(errors) == 210
    assert np.median(errors) <= 0.001
    assert np.max(errors) <= 0.01


# --------------------------------------------------------------------------- online stepping


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_stepping_agrees_with_rollout(formulation):
    t, y = curved_demo(3)
    y = y + 0.1 * np.sin(5 * t)[:, None]
    dmp = DiscreteDMP(50, formulation).fit(t, y)
    ref = dmp.rollout(dt=0.001)
    runner = dmp.start()
    ys, yds, ydds = [runner.y], [runner.yd], [runner.ydd]
    for _ in range(ref.n_samples - 1):
        a, b, c = runner.step(0.001)
        ys.append(a), yds.append(b), ydds.append(c)
    np.testing.assert_allclose(np.array(ys), ref.y, atol=1e-9)
    np.testing.assert_allclose(np.array(yds), ref.yd, atol=1e-9 * np.abs(ref.yd).max())
    np.testing.assert_allclose(np.array(ydds), ref.ydd, atol=1e-8 * np.abs(ref.ydd).max())


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_a_step_length_that_changes_every_tick_steps_as_the_general_path(formulation):
    """A measured tick length: the compiled step patches only the step's parts of its
    constants, and agrees with the general (uncompiled) step given the same dts, and with
    constants built afresh for every step."""
    t, y = curved_demo(2)
    dmp = DiscreteDMP(30, formulation).fit(t, y)
    dts = 0.001 * (1.0 + np.random.default_rng(3).uniform(-0.05, 0.05, 400))
    patched, fresh, general = dmp.start(), dmp.start(), dmp.start()
    for dt in dts:
        fresh._fast_key = None  # the constants of this step built from nothing
        a = patched.step(float(dt))
        b = fresh.step(float(dt))
        # A zero coupling term takes the general step: step_map with the coupling's column.
        c = general.step(float(dt), coupling=np.zeros(2))
        for x, z in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, z)
        scale = np.abs(c[2]).max() + 1.0
        # Two arrangements of one exact step, rounding only (measured over 400 steps: positions
        # 7e-16, accelerations 1.3e-13 of their scale); the tolerances leave room for another
        # CPU's rounding, as test_stepping_agrees_with_rollout's.
        np.testing.assert_allclose(a[0], c[0], rtol=0, atol=1e-10)
        np.testing.assert_allclose(a[2], c[2], rtol=0, atol=1e-9 * scale)


def test_start_away_from_rest_and_mid_course_state():
    t, y = curved_demo(2)
    dmp = DiscreteDMP(40).fit(t, y)
    v0 = np.array([2.0, -1.0])
    runner = dmp.start(start_velocity=v0)
    np.testing.assert_allclose(runner.yd, v0)
    ref = dmp.rollout(start_velocity=v0)
    for _ in range(ref.n_samples - 1):
        runner.step(0.001)
    np.testing.assert_allclose(runner.y, ref.y[-1], atol=1e-9)
    # A push: the plan restarts from the pushed state and still converges.
    runner = dmp.start()
    for _ in range(400):
        runner.step(0.001)
    runner.set_state(runner.y + 0.3, runner.yd - 1.0)
    for _ in range(4000):
        runner.step(0.001)
    np.testing.assert_allclose(runner.y, dmp.goal_, atol=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_goal_jump_with_filter_is_smooth_and_converges(formulation):
    t, y = curved_demo(2)
    dmp = DiscreteDMP(40, formulation).fit(t, y)
    new_goal = dmp.goal_ + np.array([0.8, -0.6])
    jumps = {}
    for filtered in (False, True):
        runner = dmp.start(filter_changes=filtered)
        accs = []
        for k in range(5000):
            if k == 400:
                runner.set_goal(new_goal)
            accs.append(runner.step(0.001)[2])
        np.testing.assert_allclose(runner.y, new_goal, atol=1e-3)
        accs = np.array(accs)
        jumps[filtered] = np.max(np.abs(accs[400] - accs[399]))
        typical = np.max(np.abs(np.diff(accs[:399], axis=0)))
        if filtered:
            assert jumps[filtered] < 2 * typical
        else:
            assert jumps[filtered] > 5 * typical


def test_coupling_terms_and_phase_stopping():
    t, y = curved_demo(2)
    dmp = DiscreteDMP(40).fit(t, y)
    free = dmp.start()
    pushed = dmp.start()
    for _ in range(300):
        free.step(0.001)
        pushed.step(0.001, coupling=np.array([50.0, 0.0]))
    assert pushed.y[0] > free.y[0] and pushed.y[1] == pytest.approx(free.y[1])
    # A held robot: the phase nearly stops while the tracking error is large.
    held = dmp.start()
    robot = held.y.copy()
    for _ in range(300):
        held.step(0.001, measured=robot, alpha_phase_stop=1e4, alpha_pull=0.0)
    # The default phase decays from 1: a held robot keeps it near 1.
    assert 1.0 - held.phase < 0.5 * (1.0 - free.phase)
    # Phase coupling advances the phase faster.
    fast = dmp.start()
    for _ in range(300):
        fast.step(0.001, phase_coupling=-1.0)
    assert fast.phase < free.phase


@pytest.mark.parametrize("n_dof", [1, 2, 7, 30, 100])
def test_any_number_of_dof(n_dof):
    t, y = curved_demo(n_dof, n=301)
    dmp = DiscreteDMP(30).fit(t, y)
    traj = dmp.rollout(dt=0.002)
    assert traj.y.shape[1] == n_dof
    ref = DiscreteDMP(30).fit(t, y[:, :1]).rollout(dt=0.002)
    np.testing.assert_allclose(traj.y[:, 0], ref.y[:, 0], atol=1e-12)
    runner = dmp.start()
    for _ in range(10):
        runner.step(0.002)
    np.testing.assert_allclose(runner.y, traj.y[10], atol=1e-10)


def test_duration_change_mid_movement_keeps_velocity():
    t, y = curved_demo(2)
    dmp = DiscreteDMP(30).fit(t, y)
    runner = dmp.start()
    for _ in range(300):
        runner.step(0.001)
    before = runner.yd.copy()
    runner.set_duration(2.0)
    np.testing.assert_allclose(runner.yd, before)
    for _ in range(6000):
        runner.step(0.001)
    np.testing.assert_allclose(runner.y, dmp.goal_, atol=1e-3)


# --------------------------------------------------------------------------- bad input


def test_bad_input_is_refused_with_named_argument():
    t, y = curved_demo(2, n=101)
    with pytest.raises(ValueError, match="not fitted"):
        DiscreteDMP().rollout()
    with pytest.raises(ValueError, match="n_basis"):
        DiscreteDMP(0).fit(t, y)
    with pytest.raises(TypeError, match="n_basis"):
        DiscreteDMP(2.5).fit(t, y)
    with pytest.raises(ValueError, match="formulation"):
        DiscreteDMP(formulation="pastor").fit(t, y)
    with pytest.raises(ValueError, match="learner"):
        DiscreteDMP(learner="gp").fit(t, y)
    bad = y.copy()
    bad[5, 1] = np.nan
    with pytest.raises(ValueError, match="y contains NaN or inf"):
        DiscreteDMP().fit(t, bad)
    bad[5, 1] = np.inf
    with pytest.raises(ValueError, match="y contains NaN or inf"):
        DiscreteDMP().fit(t, bad)
    with pytest.raises(ValueError, match="t contains NaN"):
        DiscreteDMP().fit(np.where(t > 0.5, np.nan, t), y)
    with pytest.raises(ValueError, match="y must have one row per time sample"):
        DiscreteDMP().fit(t, y[:-1])
    with pytest.raises(ValueError, match="t must have 1 dimension"):
        DiscreteDMP().fit(t[:, None], y)
    with pytest.raises(ValueError, match="at least 3 samples"):
        DiscreteDMP().fit(t[:2], y[:2])
    with pytest.raises(ValueError, match="strictly increasing"):
        DiscreteDMP().fit(t[::-1], y)
    with pytest.raises(ValueError, match="yd must have 2 columns"):
        DiscreteDMP().fit(t, y, yd=np.zeros((len(t), 3)))
    dmp = DiscreteDMP(10).fit(t, y)
    for dt in (0.0, -0.001, np.nan):
        with pytest.raises(ValueError, match="dt"):
            dmp.rollout(dt=dt)
        with pytest.raises(ValueError, match="dt"):
            dmp.start().step(dt)
    with pytest.raises(TypeError, match="dt"):
        dmp.start().step("0.01")
    for duration in (0.0, -1.0):
        with pytest.raises(ValueError, match="duration"):
            dmp.rollout(duration=duration)
    with pytest.raises(ValueError, match="goal must have 2 entries"):
        dmp.rollout(goal=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="start contains NaN"):
        dmp.rollout(start=[np.nan, 0.0])
    with pytest.raises(ValueError, match="coupling must have 2 entries"):
        dmp.start().step(0.001, coupling=np.zeros(3))
    with pytest.raises(ValueError, match="demo 1 has 3"):
        DiscreteDMP().fit([Trajectory(t, y), Trajectory(t, np.zeros((len(t), 3)))])
    with pytest.raises(ValueError, match="empty"):
        DiscreteDMP().fit([])


@pytest.mark.slow
def test_no_warning_for_regular_demo():
    t, y = curved_demo(2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        DiscreteDMP(20, "schaal2003").fit(t, y)


# ---------------------------------------------------------------------- replay objective


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_replay_design_is_the_rollout_affine_in_the_weights(formulation):
    """The design columns are the replay's response to each weight: any weights' rollout equals
    free + A * design @ w on the grid, to rounding."""
    from dmpkit.primitives.discrete import replay_design

    t, y = curved_demo(2, 401)
    dmp = DiscreteDMP(15, formulation).fit(t, y)
    plan = dmp._plan()
    start, goal = np.array([0.3, -0.2]), np.array([1.7, 1.1])
    velocity = np.array([0.5, -0.4])
    tau = plan.tau_for(dmp.duration_)
    weights = np.random.default_rng(3).normal(size=dmp.weights_.shape) * 50
    dmp.weights_ = weights
    grid = np.arange(401) * 0.0025
    design, free = replay_design(
        plan.form, plan.system, plan.alpha_z, plan.beta_z, tau, grid, plan.centres, plan.widths,
        start, velocity, goal, plan.transport,
    )
    replay = dmp.rollout(start=start, goal=goal, start_velocity=velocity, dt=0.0025)
    amplitude = plan.amplitude(goal, start)
    predicted = free + (design @ weights.T) * amplitude
    scale = np.max(np.abs(replay.y))
    np.testing.assert_allclose(predicted, replay.y, rtol=0, atol=1e-10 * scale)


def test_replay_objective_minimises_the_replay_error():
    """Its replay error is below the forcing fit's, and no weight perturbation lowers it."""
    t, y = curved_demo(2, 301)
    rng = np.random.default_rng(0)
    y = y + 0.01 * rng.normal(size=y.shape)
    errors = {}
    for objective in ("forcing", "replay"):
        dmp = DiscreteDMP(30, objective=objective).fit(t, y)
        errors[objective] = rms_relative(dmp.rollout(dt=t[1]).y, y)
    assert errors["replay"] < 0.7 * errors["forcing"]
    dmp = DiscreteDMP(30, objective="replay", forcing_weight=0.0).fit(t, y)
    best = rms_relative(dmp.rollout(dt=t[1]).y, y)
    for _ in range(5):
        trial = DiscreteDMP(30, objective="replay", forcing_weight=0.0).fit(t, y)
        trial.weights_ = trial.weights_ + 1e-3 * rng.normal(size=trial.weights_.shape)
        assert rms_relative(trial.rollout(dt=t[1]).y, y) >= best * (1 - 1e-9)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_replay_objective_every_formulation_and_joint_demos(formulation):
    """Two demonstrations of one shape, translated and slower: one set of weights fits both."""
    t, y = curved_demo(2, 501)
    second = y + 0.1
    joint = DiscreteDMP(30, formulation, objective="replay").fit(
        [Trajectory(t, y), Trajectory(t * 1.3, second)]
    )
    for times, demo in ((t, y), (t * 1.3, second)):
        replay = joint.rollout(
            start=demo[0], goal=demo[-1], duration=times[-1], dt=times[1], start_velocity=[0, 0]
        )
        assert rms_relative(replay.y[: len(demo)], demo) < 5e-3
    after = joint.rollout(t_end=2.0).y[-1]
    np.testing.assert_allclose(after, joint.goal_, atol=2e-3 * np.ptp(y))


def test_objective_auto_and_bad_values():
    t, y = curved_demo(1, 201)
    auto = DiscreteDMP(10).fit(t, y)
    replay = DiscreteDMP(10, objective="replay").fit(t, y)
    np.testing.assert_array_equal(auto.weights_, replay.weights_)
    lwr = DiscreteDMP(10, learner="lwr").fit(t, y)
    lwr_forcing = DiscreteDMP(10, learner="lwr", objective="forcing").fit(t, y)
    np.testing.assert_array_equal(lwr.weights_, lwr_forcing.weights_)
    with pytest.raises(ValueError, match="objective must be one of"):
        DiscreteDMP(objective="position").fit(t, y)
    with pytest.raises(ValueError, match="objective='replay' needs learner='ridge'"):
        DiscreteDMP(learner="lwr", objective="replay").fit(t, y)
    with pytest.raises(ValueError, match="forcing_weight"):
        DiscreteDMP(forcing_weight=-1.0).fit(t, y)


# ---------------------------------------------------------------------- moved goals on time


def _chord_deviation(y, t, start, goal, duration):
    return y - start - (goal - start) * minimum_jerk_step(t / duration)[0][:, None]


def test_default_reaches_moved_goals_at_the_duration_unmirrored_and_gently():
    """A 1-D reach, a 2-D curve and a loop (start = goal), replayed from new starts to goals
    moved up to twice the extent, across the start too: within 0.05 % of the displacement at T,
    the shape's deviation from its chord kept, peak acceleration below 10x the reproduction's."""
    t = np.linspace(0.0, 1.0, 1001)
    m = minimum_jerk_step(t)[0]
    bump = np.sin(np.pi * t) ** 3 * np.sin(3 * np.pi * t)
    curve = np.column_stack([m, 0.5 * m]) + 0.3 * bump[:, None] * np.array([-0.5, 1.0])
    loop = np.column_stack([np.sin(2 * np.pi * m), 0.6 * (1 - np.cos(2 * np.pi * m))])
    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    circle = [np.array([np.cos(a), np.sin(a)]) for a in angles]
    cases = [
        (m[:, None], [np.array([d]) for d in (2.0, 0.5, -1.0, -2.0)]),
        (curve, [r * d for r, d in zip(np.linspace(0.25, 2.0, 8), circle, strict=True)]),
        (loop, [2.0 * d for d in circle]),
    ]
    assert DiscreteDMP().formulation == "minjerk"
    for y, moves in cases:
        extent = np.max(np.ptp(y, axis=0))
        dmp = DiscreteDMP().fit(t, y)
        own = dmp.rollout(dt=0.001, t_end=1.5)
        own_dev = _chord_deviation(own.y[:1001], own.t[:1001], y[0], y[-1], 1.0)
        own_peak = np.max(np.linalg.norm(own.ydd, axis=1))
        for move in moves:
            start = y[0] + 0.1
            goal = start + move * extent
            replay = dmp.rollout(start=start, goal=goal, dt=0.001, t_end=1.5)
            assert np.linalg.norm(replay.y[1000] - goal) <= 5e-4 * np.linalg.norm(goal - start)
            dev = _chord_deviation(replay.y[:1001], replay.t[:1001], start, goal, 1.0)
            np.testing.assert_allclose(dev, own_dev, atol=1e-3 * extent)
            assert np.max(np.linalg.norm(replay.ydd, axis=1)) < 10 * own_peak


def test_hoffmann2009_by_name_keeps_the_late_arrival():
    t = np.linspace(0.0, 1.0, 1001)
    y = minimum_jerk_step(t)[0][:, None]
    late = DiscreteDMP(formulation="hoffmann2009").fit(t, y).rollout(goal=[2.0], dt=0.001)
    on_time = DiscreteDMP().fit(t, y).rollout(goal=[2.0], dt=0.001)
    assert 1.6 < late.y[-1, 0] < 1.9
    assert abs(on_time.y[-1, 0] - 2.0) < 1e-3


def test_minjerk_transport_is_the_minimum_jerk_step():
    """The transport weights alone replay the unit minimum-jerk step (an ijspeert2013 DMP with
    them as its weights), whatever the duration."""
    dmp = DiscreteDMP(50, "ijspeert2013").fit(np.linspace(0, 1, 101), np.linspace(0, 1, 101))
    plan = DiscreteDMP(50).fit(np.linspace(0, 1, 101), np.zeros(101))._plan()
    dmp.weights_ = plan.transport[None, :].copy()
    for duration in (0.5, 1.0, 3.0):
        replay = dmp.rollout(
            start=[0.0], goal=[1.0], start_velocity=[0.0], duration=duration, dt=duration / 1000
        )
        expected = minimum_jerk_step(replay.t / duration)[0]
        assert np.max(np.abs(replay.y[:, 0] - expected)) < 2e-4


def test_runner_follows_the_rollout_to_a_moved_goal():
    t, y = curved_demo(2, 501)
    dmp = DiscreteDMP(30).fit(t, y)
    goal, start = np.array([-1.5, 0.2]), np.array([0.4, 0.4])
    replay = dmp.rollout(start=start, goal=goal, dt=0.002)
    runner = dmp.start(start=start, goal=goal)
    for _ in range(replay.n_samples - 1):
        position, _, _ = runner.step(0.002)
    np.testing.assert_allclose(position, replay.y[-1], atol=1e-9)


def test_streaming_fit_of_the_default_formulation_equals_the_batch_fit():
    """StreamingDMP subtracts the minimum-jerk transport as the batch fit does."""
    from dmpkit.data.differentiation import with_derivatives
    from dmpkit.primitives.streaming import StreamingDMP

    t, y = curved_demo(2, 400)
    demo = with_derivatives(Trajectory(t, y), "auto")
    stream = StreamingDMP(DiscreteDMP(30), demo.duration)
    for k in range(demo.n_samples):
        stream.update(demo.t[k], demo.y[k], demo.yd[k], demo.ydd[k])
    batch = DiscreteDMP(30, learner="lwr").fit(demo)
    dmp = stream.to_dmp()
    scale = np.abs(batch.weights_).max()
    np.testing.assert_allclose(dmp.weights_, batch.weights_, atol=1e-9 * scale)
    np.testing.assert_allclose(dmp.rollout().y, batch.rollout().y, atol=1e-8)


def test_a_rollout_of_one_step_is_refused_and_two_steps_give_three_samples():
    t = np.linspace(0.0, 1.0, 200)
    dmp = DiscreteDMP(10).fit(t, np.c_[t**2, np.sin(t)])
    with pytest.raises(ValueError, match="at least 3 samples"):
        dmp.rollout(dt=0.01, t_end=0.01)
    replay = dmp.rollout(dt=0.01, t_end=0.02)
    assert replay.n_samples == 3 and np.all(np.isfinite(replay.ydd))

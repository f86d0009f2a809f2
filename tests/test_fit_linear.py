"""The fit of one recording by the grid's linear operator against the fit with derivatives."""

import warnings

import numpy as np
import pytest

from dmpkit import DiscreteDMP, Trajectory
from dmpkit.data.differentiation import differentiate, gradient_bands, transposed_derivatives
from dmpkit.primitives import discrete


def recording(uniform: bool, seed: int = 0):
    rng = np.random.default_rng(seed)
    if uniform:
        t = np.linspace(0.0, 1.7, 700)
    else:
        # A recorder's jittered clock: steps from 0.6 to 1.4 times the mean.
        t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.6, 1.4, 699))])
        t *= 1.7 / t[-1]
    u = t / 1.7
    y = np.c_[np.sin(3 * u) + 0.2 * u, u**2 + 0.01 * rng.normal(size=u.size), 0.3 * u**3]
    return t, y


@pytest.mark.parametrize("uniform", [True, False])
@pytest.mark.parametrize("method", ["auto", "gradient"])
def test_transposed_derivatives_are_the_adjoint_of_differentiate(uniform, method):
    t, y = recording(uniform)
    x = np.random.default_rng(1).normal(size=(t.size, 4))
    yd, ydd = differentiate(t, y, method)
    direct = x.T @ (0.7 * yd + 0.2 * ydd)
    adjoint = transposed_derivatives(t, x, 0.7, 0.2, method).T @ y
    # The same sums in another order: rounding of the pentadiagonal solve and differences only
    # (measured: 4e-13 at worst).
    assert np.abs(adjoint - direct).max() <= 1e-11 * np.abs(direct).max()


@pytest.mark.parametrize("spacing", [0.01, None])
def test_gradient_bands_are_numpy_gradient(spacing):
    n = 40
    t = np.cumsum(np.random.default_rng(2).uniform(0.5, 1.5, n))
    spacing = t if spacing is None else spacing
    bands = gradient_bands(spacing, n)
    dense = np.zeros((n, n))
    for offset in range(-2, 3):
        for j in range(n):
            if 0 <= j + offset < n:
                dense[j + offset, j] = bands[offset + 2, j]
    f = np.random.default_rng(3).normal(size=(n, 3))
    np.testing.assert_allclose(dense @ f, np.gradient(f, spacing, axis=0, edge_order=2),
                               rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("formulation", ["minjerk", "hoffmann2009", "ijspeert2013"])
@pytest.mark.parametrize("hold", [0.3, 0.0])
@pytest.mark.parametrize("uniform", [True, False])
@pytest.mark.parametrize("method", ["auto", "gradient"])
@pytest.mark.parametrize("hold_kernel", [False, True])
def test_linear_fit_replays_as_the_general_fit(
    formulation, hold, uniform, method, hold_kernel, monkeypatch
):
    t, y = recording(uniform)
    options = {"hold": hold, "differentiation": method, "hold_kernel": hold_kernel}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        linear = DiscreteDMP(30, formulation, **options).fit(t, y)
        # The general path: derivatives estimated per demonstration, then the normal equations.
        monkeypatch.setattr(discrete, "LINEAR_METHODS", ())
        general = DiscreteDMP(30, formulation, **options).fit(t, y)
    assert linear.weights_.shape == general.weights_.shape == (3, 30 + (hold > 0 and hold_kernel))
    extent = np.ptp(y, axis=0).max()
    scale = np.abs(general.start_velocity_).max()
    np.testing.assert_allclose(linear.start_velocity_, general.start_velocity_, rtol=0,
                               atol=1e-7 * scale)
    a, b = linear.rollout(dt=0.002).y, general.rollout(dt=0.002).y
    # The two compute the same normal equations in another order; with the relative ridge
    # 1e-10 the weights may differ by up to ~1e-6 of their size in the flattest directions,
    # which the replay barely sees (measured: 1.1e-12 of the extent, start velocity 9e-11).
    assert np.abs(a - b).max() <= 1e-7 * extent
    np.testing.assert_array_equal(linear.goal_, y[-1])
    np.testing.assert_array_equal(linear.start_, y[0])


@pytest.mark.parametrize("formulation", ["minjerk", "schaal2003"])
def test_fitted_start_velocity_reproduces_a_moving_start(formulation):
    """A recording that starts in motion: the fit finds its start velocity from the replay."""
    t = np.linspace(0.0, 1.0, 600)
    y = np.c_[0.8 * t + 0.5 * np.sin(2.0 * t), np.sin(3.0 * t)]
    exact = np.array([0.8 + 1.0, 3.0])
    dmp = DiscreteDMP(40, formulation).fit(t, y)
    assert np.abs(dmp.start_velocity_ - exact).max() <= 0.02 * np.abs(exact).max()
    replay = dmp.rollout(dt=t[1]).y[: t.size]
    assert np.sqrt(np.mean((replay - y) ** 2)) <= 1e-3 * np.ptp(y, axis=0).max()


def test_given_velocities_fix_the_start_velocity():
    t, y = recording(True)
    yd, ydd = differentiate(t, y)
    yd[0] = [0.5, -0.25, 1.0]
    dmp = DiscreteDMP(30).fit(t, y, yd, ydd)
    np.testing.assert_array_equal(dmp.start_velocity_, yd[0])


def test_linear_fit_is_used_and_refits_on_one_grid_alike():
    t, y = recording(True)
    first = DiscreteDMP(30).fit(t, y).weights_
    again = DiscreteDMP(30).fit(t, 2.0 * y).weights_
    # Linear in the recording: twice the positions give twice the weights.
    np.testing.assert_allclose(again, 2.0 * first, rtol=1e-12, atol=1e-12 * np.abs(first).max())


def test_transposed_derivatives_bad_input():
    t = np.linspace(0.0, 1.0, 20)
    with pytest.raises(ValueError, match="x must have shape"):
        transposed_derivatives(t, np.zeros((19, 2)), 1.0, 0.0)
    with pytest.raises(ValueError, match="method"):
        transposed_derivatives(t, np.zeros((20, 2)), 1.0, 0.0, "savgol")


def test_compiled_gated_basis_filter_is_the_polynomial_filter():
    """The compiled pass (inputs formed per sample) against propagate on the numpy inputs."""
    from dmpkit.numerics.basis import normalized_design
    from dmpkit.numerics.linear import gated_basis_filter, kernel_slope_mean, propagate
    from dmpkit.numerics.transformation import U_Z, step_matrices
    from dmpkit.primitives.discrete_replay import _gated_inputs

    phi, gamma = step_matrices(25.0, 6.25, 0.4, 0.002)
    weights = np.ascontiguousarray(gamma[:, 4 * U_Z : 4 * U_Z + 4])
    rng = np.random.default_rng(4)
    centres = np.exp(-3.0 * np.linspace(0.0, 1.0, 7))
    widths = 1.0 / (2.0 * (0.55 * np.abs(np.gradient(centres))) ** 2)

    def inputs(t):
        s, ds = np.exp(-3.0 * t), -3.0 * np.exp(-3.0 * t)
        gate, dgate = s * (1.0 + 0.1 * t), ds * (1.0 + 0.1 * t) + 0.1 * s
        basis = normalized_design(s, centres, widths)
        mean = kernel_slope_mean(s, basis, centres, widths)
        return (s, ds, gate, dgate, basis, mean), _gated_inputs(
            s, ds, gate, dgate, basis, centres, widths, mean
        )

    t = np.linspace(0.0, 1.0, 500)
    (s, ds, gate, dgate, basis, mean), gated = inputs(t)
    # The rate formed from the kernels' slopes is the derivative of the input.
    step = 1e-6
    numeric = (inputs(t + step)[1][:, 0] - inputs(t - step)[1][:, 0]) / (2.0 * step)
    np.testing.assert_allclose(gated[:, 1], numeric, rtol=0, atol=1e-7 * np.abs(numeric).max())
    extra = rng.normal(size=(500, 2, 3))
    constant = rng.normal(size=(2, 10))
    x0 = rng.normal(size=(2, 10))
    # The last column also receives gate sum_i v_i B_i, with its rate from the kernels' slopes.
    carried = rng.normal(size=7)
    average = basis @ carried
    average_slope = kernel_slope_mean(s, basis, centres, widths * carried) - mean * average
    expected_extra = extra.copy()
    expected_extra[:, 0, -1] += gate * average
    expected_extra[:, 1, -1] += dgate * average + gate * ds * average_slope
    hermite = np.concatenate([gated, expected_extra], axis=2)
    pairs = np.concatenate([hermite[:-1], hermite[1:]], axis=1)
    drive = weights @ pairs + constant
    expected = propagate(phi, x0, drive)
    state = x0.copy()
    positions = gated_basis_filter(
        phi[None], weights[None], constant[None], state, s, ds, gate, dgate, basis, centres,
        widths, carried, extra,
    )
    # Two summation orders of one stable recursion (|eigenvalues| < 1): rounding only, which
    # does not grow with the steps (measured: 3.5e-14 of the scale after 500 steps).
    scale = np.abs(expected).max()
    np.testing.assert_allclose(positions, expected[1:, 0], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(state, expected[-1], rtol=0, atol=1e-12 * scale)


def test_joint_fit_estimates_each_demonstrations_start_velocity():
    """Two recordings fitted together: each gets its start velocity, the model their mean."""
    t = np.linspace(0.0, 1.0, 600)
    demos = []
    exact = []
    for speed in (0.6, 1.4):
        y = np.c_[speed * t + 0.5 * np.sin(2.0 * t), np.sin(3.0 * t) + 0.2 * speed * t]
        demos.append(Trajectory(t, y))
        exact.append([speed + 1.0, 3.0 + 0.2 * speed])
    dmp = DiscreteDMP(40).fit(demos)
    expected = np.mean(exact, axis=0)
    assert np.abs(dmp.start_velocity_ - expected).max() <= 0.03 * np.abs(expected).max()


@pytest.mark.parametrize("formulation", ["minjerk", "schaal2003"])
def test_a_matrix_per_step_of_an_uneven_grid_is_the_run_by_run_design(formulation, monkeypatch):
    """A recorder's jittered timestamps: the batched per-step matrices give the design that one
    run per step gives, and the compiled pass the plain recursion's."""
    from dmpkit.primitives import discrete_replay

    rng = np.random.default_rng(8)
    t = np.cumsum(np.r_[0.0, rng.uniform(0.9, 1.1, 299)]) * 4e-3
    y = np.c_[np.sin(3.0 * t), t**2]
    dmp = DiscreteDMP(20, formulation).fit(t, y)
    args = (
        dmp.phase_system, dmp.alpha_z, dmp.alpha_z / 4.0, dmp.tau_for(t[-1]), t - t[0],
        dmp.centres_, dmp.widths_, y[0], np.zeros(2), y[-1],
    )
    from dmpkit.primitives.formulations import get_formulation

    form = get_formulation(formulation)
    transport = None
    if form.transport:
        from dmpkit.primitives.discrete import _transport

        transport = _transport(dmp._config(), dmp.centres_, dmp.widths_)
    assert len(discrete_replay._uniform_runs(t)) > discrete_replay.MAX_RUNS
    batched, free = discrete_replay.replay_design(form, *args, transport)
    discrete_replay._RESPONSES._store.clear()
    monkeypatch.setattr(discrete_replay, "MAX_RUNS", 10**9)
    by_run, free_by_run = discrete_replay.replay_design(form, *args, transport)
    discrete_replay._RESPONSES._store.clear()
    scale = np.abs(by_run).max()
    # One set of matrices per step either way (batched or one by one): rounding only.
    np.testing.assert_allclose(batched, by_run, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(free, free_by_run, rtol=0, atol=1e-12 * np.abs(free).max())


def test_the_spring_integral_of_an_uneven_grid_is_the_step_by_step_one():
    """schaal2003's z along a jittered recording: the batched step maps equal one map per step."""
    from dmpkit.numerics.linear import cached_hermite_step
    from dmpkit.numerics.transformation import input_contribution
    from dmpkit.primitives.discrete_replay import _integrate_spring

    rng = np.random.default_rng(9)
    t = np.cumsum(np.r_[0.0, rng.uniform(0.9, 1.1, 199)]) * 5e-3
    demo = Trajectory(t, np.c_[np.sin(3.0 * t), t**2], np.c_[3.0 * np.cos(3.0 * t), 2.0 * t])
    goal, alpha_z, beta_z, tau = demo.y[-1], 25.0, 6.25, 0.4
    z = _integrate_spring(demo, t, goal, alpha_z, beta_z, tau)
    k = alpha_z * beta_z
    a, b = np.array([[-alpha_z / tau]]), np.array([[-k / tau, k / tau]])
    expected = [tau * demo.yd[0]]
    for i, h in enumerate(np.diff(t)):
        phi, gamma = cached_hermite_step(a, b, float(h))
        quad = (demo.y[i], demo.yd[i], demo.y[i + 1], demo.yd[i + 1])
        drive = input_contribution(gamma, [(0, quad), (1, (goal, None, goal, None))])
        expected.append(phi[0, 0] * expected[-1] + drive[0])
    expected = np.array(expected)
    np.testing.assert_allclose(z, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_fits_run_their_blas_on_one_thread_and_restore_the_users_threads():
    threadpoolctl = pytest.importorskip("threadpoolctl")
    from dmpkit._jit import _blas_controllers, single_thread_blas

    libraries = _blas_controllers()
    if not libraries:
        pytest.skip("no BLAS with thread controls loaded")
    seen = []
    original = discrete.replay_fit_operator

    def recording(*args, **kwargs):
        seen.append([lib.get_num_threads() for lib in libraries])
        return original(*args, **kwargs)

    t = np.linspace(0.0, 1.0, 400)
    y = np.c_[np.sin(2.0 * t), t**2]
    with threadpoolctl.threadpool_limits(limits=2, user_api="blas"):
        users = [lib.get_num_threads() for lib in libraries]
        discrete.replay_fit_operator = recording
        try:
            DiscreteDMP(20).fit(t, y)
        finally:
            discrete.replay_fit_operator = original
        assert seen == [[1] * len(libraries)]
        assert [lib.get_num_threads() for lib in libraries] == users
        # Nested holders: the outer exit restores, the inner leaves the limit in place.
        with single_thread_blas:
            with single_thread_blas:
                pass
            assert all(lib.get_num_threads() == 1 for lib in libraries)
        assert [lib.get_num_threads() for lib in libraries] == users

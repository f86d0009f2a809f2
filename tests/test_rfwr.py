"""RFWR (Schaal & Atkeson 1998): each rule on its own, the "cross" test, known answers, bad
input."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dmpkit._jit import USE_NUMBA
from dmpkit.learning.rfwr import (
    RFWR,
    FieldStore,
    anneal_forgetting,
    metric_gradient,
    new_field,
    rf_activations,
    rfwr_step,
)
from dmpkit.learning.rfwr_fields import _FIELD_ARRAYS


def cross(X: np.ndarray) -> np.ndarray:
    """The "cross" test function of Schaal & Atkeson (1998), used by every RFWR/LWPR script."""
    return np.maximum.reduce(
        [
            np.exp(-10 * X[:, 0] ** 2),
            np.exp(-50 * X[:, 1] ** 2),
            1.25 * np.exp(-5 * (X**2).sum(axis=1)),
        ]
    )


def _params(model: RFWR, n_in: int = 1, n_out: int = 1, regressor: bool = False):
    return model._make_params(n_in, n_out, regressor)


# ---------------------------------------------------------------------------- rules


def test_forgetting_factor_anneals_as_specified():
    model = RFWR(update_D=False)
    n = 200
    model.partial_fit(np.zeros((n, 1)), np.ones(n))
    lam0, lamf, tau = model.lambda_init, model.lambda_final, model.tau_lambda
    # The single RF was created by sample 1 and updated by the n - 1 others.
    expected = lam0
    for _ in range(n - 1):
        expected = tau * expected + lamf * (1 - tau)
    assert model.n_receptive_fields_ == 1
    assert model.forgetting_factors_[0] == pytest.approx(expected, rel=1e-14)
    closed = lamf + (lam0 - lamf) * tau ** (n - 1)
    assert model.forgetting_factors_[0] == pytest.approx(closed, rel=1e-12)
    assert anneal_forgetting(np.array([lamf]), tau, lamf)[0] == pytest.approx(lamf)


def test_field_created_only_when_max_activation_at_most_w_gen():
    model = RFWR(update_D=False, init_D=25.0, w_gen=0.1)
    model.partial_fit([0.0], [0.0])
    # Distance at which the activation exp(-D d^2 / 2) equals w_gen.
    d_gen = np.sqrt(2 * np.log(1 / 0.1) / 25.0)
    model.partial_fit([0.98 * d_gen], [0.0])  # activation just above w_gen
    assert model.n_receptive_fields_ == 1
    model.partial_fit([-1.02 * d_gen], [0.0])  # just below: a new RF at this input
    assert model.n_receptive_fields_ == 2
    assert model.centres_[1, 0] == pytest.approx(-1.02 * d_gen)
    w = rf_activations(np.array([-1.02 * d_gen]), model.store_.centres[:1], model.store_.M[:1])
    assert w[0] <= 0.1


def test_new_field_copies_a_trustworthy_template():
    model = RFWR(init_D=4.0)
    prm = _params(model)
    store = FieldStore(1, 1, 1)
    template = new_field(np.array([0.0]), np.array([0.0]), prm, None)
    template.update(M=np.array([[3.0]]), D=np.array([[9.0]]), alpha=np.array([[7.0]]), trust=True)
    store.add(template)
    # An input with activation in (0.1 w_gen, w_gen] copies the template's metric and rates.
    x = np.array([np.sqrt(2 * np.log(1 / 0.05) / 9.0)])
    event, w_max = rfwr_step(store, x, np.array([1.0]), None, prm)
    assert event == "add" and 0.01 < w_max <= 0.1
    assert store.size == 2
    assert store.D[1, 0, 0] == pytest.approx(store.D[0, 0, 0])
    assert store.alpha[1, 0, 0] == store.alpha[0, 0, 0]
    assert store.P[1, 0, 0, 0] == prm.init_P and store.B[1, 0, 0] == 0.0
    assert store.b0[1, 0] == 1.0 and not store.trust[1]
    # Far away, the initial metric is used.
    rfwr_step(store, np.array([10.0]), np.array([1.0]), None, prm)
    assert store.size == 3 and store.D[2, 0, 0] == pytest.approx(4.0)


def test_prune_removes_the_narrower_of_two_overlapping_fields():
    model = RFWR(update_D=False)
    prm = _params(model)
    store = FieldStore(1, 1, 1)
    wide = new_field(np.array([0.0]), np.array([0.0]), prm, None)
    wide.update(M=np.array([[0.1]]), D=np.array([[0.01]]))
    narrow = new_field(np.array([0.05]), np.array([0.0]), prm, None)
    narrow.update(M=np.array([[1.0]]), D=np.array([[1.0]]))
    store.add(wide)
    store.add(narrow)
    # Both activations above w_prune = 0.9: the narrower (larger D) goes.
    event, _ = rfwr_step(store, np.array([0.02]), np.array([0.0]), None, prm)
    assert event == "prune"
    assert store.size == 1 and store.D[0, 0, 0] == pytest.approx(0.01)
    # Only one activation above w_prune: nothing is pruned.
    third = new_field(np.array([3.0]), np.array([0.0]), prm, None)
    third.update(M=np.array([[0.3]]), D=np.array([[0.09]]))
    store.add(third)
    event, _ = rfwr_step(store, np.array([0.0]), np.array([0.0]), None, prm)
    assert event is None and store.size == 2


def test_field_trustworthy_only_after_enough_data():
    model = RFWR(update_D=False, init_D=1.0)
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.3, 0.3, 30)
    model.partial_fit(x[:1, None], x[:1])
    flags, n_data = [], []
    for xi in x[1:]:
        n_data.append(model.n_data_[0])
        model.partial_fit([xi], [2 * xi])
        flags.append(bool(model.trustworthy_[0]))
    n_data = np.array(n_data)
    flags = np.array(flags)
    # n_data > 2 n_in (here 2) is necessary: never trustworthy before that.
    assert not np.any(flags & (n_data <= 2))
    assert not flags[0] and flags[-1]
    first = np.argmax(flags)
    assert n_data[first] > 2 and n_data[first] < 4.5
    assert np.all(flags[first:])
    with pytest.raises(ValueError, match="no data"):
        RFWR().predict([0.0])


def test_prediction_zero_until_a_field_is_trustworthy():
    model = RFWR().partial_fit([0.2], [5.0])
    assert model.predict([0.2]) == pytest.approx([0.0])
    _, conf = model.predict([[0.2]], return_confidence=True)
    assert np.isinf(conf).all()


def test_metric_gradient_matches_finite_differences_of_activation():
    """With dJ1/dw = 1 and no penalty, dJ/dM is dw/dM / n_out and d2J/dM2 is d2w/dM2 / n_out."""
    rng = np.random.default_rng(3)
    M = np.triu(rng.uniform(0.5, 2.0, (3, 3)))
    D = M.T @ M
    c = rng.normal(size=(1, 3))
    x = rng.normal(size=3) * 0.3
    mask = np.triu(np.ones((3, 3), bool))

    def act(m):
        return rf_activations(x, c, m[None])[0]

    w = act(M)
    grad, second = metric_gradient(w, x - c[0], M, D, 1.0, 0.0, 1.0, 0.0, 1, mask, True)
    num, num2 = np.zeros((3, 3)), np.zeros((3, 3))
    h = 1e-4
    for i in range(3):
        for j in range(i, 3):
            dM = np.zeros_like(M)
            dM[i, j] = h
            num[i, j] = (act(M + dM) - act(M - dM)) / (2 * h)
            num2[i, j] = (act(M + dM) - 2 * w + act(M - dM)) / h**2
    np.testing.assert_allclose(grad, num, rtol=1e-6, atol=1e-10)
    np.testing.assert_allclose(second, num2, rtol=1e-4, atol=1e-8)
    assert np.all(grad[np.tril_indices(3, -1)] == 0.0)


def test_penalty_gradient_is_that_of_the_squared_metric():
    """d/dM and d2/dM2 of the metric penalty (gamma/n) sum D_ij^2 over the upper triangle."""
    rng = np.random.default_rng(4)
    M = np.triu(rng.uniform(0.5, 2.0, (2, 2)))
    D = M.T @ M
    gamma = 0.3
    mask = np.triu(np.ones((2, 2), bool))
    grad, second = metric_gradient(1.0, np.zeros(2), M, D, 0.0, 0.0, 1.0, gamma, 1, mask, True)

    def j2(m):
        return gamma / 2 * np.sum((m.T @ m) ** 2)

    num, num2 = np.zeros((2, 2)), np.zeros((2, 2))
    h = 1e-4
    for i in range(2):
        for j in range(i, 2):
            dM = np.zeros((2, 2))
            dM[i, j] = h
            num[i, j] = (j2(M + dM) - j2(M - dM)) / (2 * h)
            num2[i, j] = (j2(M + dM) - 2 * j2(M) + j2(M - dM)) / h**2
    np.testing.assert_allclose(grad, num, rtol=1e-6)
    # RFWR02's second derivative drops the cross terms of the off-diagonal entries; it is exact
    # on the diagonal.
    np.testing.assert_allclose(np.diag(second), np.diag(num2), rtol=1e-4)


_KERNELS = ("_update_all", "_update_field", "metric_gradient", "_anneal", "_update_until_event")


@contextlib.contextmanager
def _plain_kernels():
    """Run RFWR's update kernels as the plain Python they are written in."""
    from dmpkit.learning import rfwr_kernels as mod

    saved = {name: getattr(mod, name) for name in _KERNELS}
    try:
        for name in _KERNELS:
            setattr(mod, name, saved[name].py_func)
        yield mod
    finally:
        for name, func in saved.items():
            setattr(mod, name, func)


def _cross_data():
    rng = np.random.default_rng(8)
    X = rng.uniform(-1, 1, (60, 2))
    return X, np.sin(3 * X[:, 0]) * X[:, 1]


@pytest.mark.skipif(not USE_NUMBA, reason="not compiled: everything already runs as plain Python")
def test_one_update_compiled_equals_plain_source():
    """One sample's update of every field (meta learning on), compiled and as plain Python, from
    the same state: a few hundred operations, so they agree to rounding (1e-13 of each array's
    largest entry; measured: 3e-17)."""
    from dmpkit.learning import rfwr_kernels as mod

    X, y = _cross_data()
    model = RFWR(init_D=10.0, meta=True).partial_fit(X, y)
    st, prm = model.store_, model.params_
    x = np.ascontiguousarray(X[7] / prm.norm_in)
    target = np.array([y[7] / prm.norm_out[0]])

    def updated(kernels):
        copy = FieldStore(st.n_in, st.n_out, st.n_reg, st.capacity)
        for name in _FIELD_ARRAYS:
            getattr(copy, name)[:] = getattr(st, name)
        copy.size = st.size
        kernels._update_all(
            x, target, target, False, copy.size, copy.centres, copy.M, copy.D, copy.alpha,
            copy.log_alpha, copy.meta_h, copy.mean_x, copy.var_z, copy.b0, copy.B, copy.P,
            copy.H, copy.R, copy.sum_w, copy.sum_e_cv2, copy.sum_e2, copy.n_data, copy.lam,
            copy.trust, copy.n_updates, prm.metric_mask, prm.hyper, prm.update_threshold,
        )  # fmt: skip
        return copy

    fast = updated(mod)
    with _plain_kernels() as plain:
        slow = updated(plain)
    moved = 0
    for name in _FIELD_ARRAYS:
        a, b = getattr(fast, name)[: fast.size], getattr(slow, name)[: slow.size]
        moved += not np.array_equal(a, getattr(st, name)[: st.size])
        if a.dtype.kind in "bi":
            np.testing.assert_array_equal(a, b)
        else:
            scale = max(float(np.max(np.abs(b))), 1e-300)
            np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-13 * scale, err_msg=name)
    assert moved >= 10  # the sample did update the fields (metric, model, traces, statistics)


@pytest.mark.skipif(not USE_NUMBA, reason="not compiled: everything already runs as plain Python")
def test_pure_python_source_learns_what_the_compiled_kernel_learns():
    """A whole learning run (60 samples, meta learning) compiled and as plain Python.

    The run is a long recursion whose distance-metric updates amplify rounding: perturbing one
    coordinate of every input by one ulp moved ``distance_metrics_`` by up to 1e-7 (relative) and
    the predictions by up to 1.1e-9 of max |y| (20 random perturbations, measured on an Intel
    Xeon). Compiled and plain code differ by rounding only, so the comparison is on what the run
    is for, its predictions, at 1e-7 of max |y|: a hundred times that sensitivity.
    """
    X, y = _cross_data()
    fast = RFWR(init_D=10.0, meta=True).partial_fit(X, y)
    with _plain_kernels():
        slow = RFWR(init_D=10.0, meta=True).partial_fit(X, y)
    assert slow.n_receptive_fields_ == fast.n_receptive_fields_
    grid = np.random.default_rng(9).uniform(-1, 1, (200, 2))
    for points in (X, grid):
        np.testing.assert_allclose(
            slow.predict(points), fast.predict(points), rtol=0.0, atol=1e-7 * np.max(np.abs(y))
        )


# ---------------------------------------------------------------------------- known answers


def test_linear_function_is_learned_exactly():
    """Affine local models reproduce an affine function exactly, wherever a field is trusted."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (400, 1))
    y = np.column_stack([2.0 * X[:, 0] + 1.0, -X[:, 0]])
    model = RFWR().fit(X, y, epochs=2, random_state=0)
    grid = np.linspace(-0.9, 0.9, 50)[:, None]
    np.testing.assert_allclose(
        model.predict(grid), np.column_stack([2 * grid + 1, -grid]), atol=1e-6
    )
    assert model.n_outputs_ == 2 and model.n_features_in_ == 1


def test_one_dimensional_sine():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (300, 1))
    y = np.sin(2 * np.pi * X[:, 0]) + 0.05 * rng.standard_normal(300)
    model = RFWR(init_D=50.0).fit(X, y, epochs=10, random_state=1)
    grid = np.linspace(-0.95, 0.95, 101)[:, None]
    truth = np.sin(2 * np.pi * grid[:, 0])
    pred, conf = model.predict(grid, return_confidence=True)
    nmse = np.mean((pred[:, 0] - truth) ** 2) / np.var(truth)
    assert nmse < 0.02
    assert 3 <= model.n_receptive_fields_ <= 40
    assert np.all(np.isfinite(conf)) and np.all(conf >= 0)
    # Far outside the data no field is active: prediction 0, infinite confidence band.
    far, far_conf = model.predict([[5.0]], return_confidence=True)
    assert far[0, 0] == 0.0 and np.isinf(far_conf[0, 0])


def test_regressor_model_learns_slopes_through_the_origin():
    """``y = g(x) r`` with the slope-times-regressor local model (the DMP's forcing-term fit)."""
    rng = np.random.default_rng(2)
    n = 600
    X = rng.uniform(0, 1, (n, 1))
    r = rng.uniform(-2, 2, (n, 2))
    slopes = np.column_stack([1 + 0.5 * np.sin(3 * X[:, 0]), 2 * X[:, 0] - 1])
    y = slopes * r
    model = RFWR(init_D=400.0).fit(X, y, regressor=r, epochs=3, random_state=0)
    assert model.uses_regressor_
    grid = np.linspace(0.05, 0.95, 30)[:, None]
    rg = np.ones((30, 2))
    truth = np.column_stack([1 + 0.5 * np.sin(3 * grid[:, 0]), 2 * grid[:, 0] - 1])
    # Constant local slopes (no linear term in x): a piecewise-smooth approximation.
    np.testing.assert_allclose(model.predict(grid, regressor=rg), truth, atol=0.1)
    np.testing.assert_allclose(model.predict(grid, regressor=3 * rg), 3 * truth, atol=0.3)
    # A regression through the origin: zero regressor, zero prediction.
    np.testing.assert_allclose(model.predict(grid, regressor=np.zeros((30, 2))), 0.0)
    with pytest.raises(ValueError, match="regressor"):
        model.predict(grid)
    with pytest.raises(ValueError, match="regressor"):
        model.partial_fit(grid, np.zeros((30, 2)))


@pytest.mark.parametrize("diag_only", [False, True])
def test_cross_function(diag_only):
    """The "cross" benchmark: 500 noisy samples in [-1, 1]^2, 20 epochs in random order, 41 x 41
    test grid."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (500, 2))
    y = cross(X) + 0.1 * rng.standard_normal(500)
    model = RFWR(init_D=100.0, diag_only=diag_only).fit(X, y, epochs=20, random_state=0)
    g = np.linspace(-1, 1, 41)
    grid = np.array([[a, b] for a in g for b in g])
    truth = cross(grid)
    nmse = np.mean((model.predict(grid)[:, 0] - truth) ** 2) / np.var(truth)
    print(f"cross diag_only={diag_only}: nMSE={nmse:.4f}, #RF={model.n_receptive_fields_}")
    assert nmse <= 0.05
    assert 10 <= model.n_receptive_fields_ <= 150
    if diag_only:
        off = model.distance_metrics_[:, 0, 1]
        assert np.all(off == 0.0)


@settings(max_examples=15, deadline=None)
@given(
    shift=st.floats(-5, 5),
    scale=st.floats(0.2, 5.0),
    seed=st.integers(0, 2**16),
)
def test_invariance_to_input_shift_and_to_normalisation(shift, scale, seed):
    """Every rule depends on x - c and x - xbar only: shifting the inputs shifts the model.
    Scaling inputs by s with norm_in = s learns the same model in the same normalised units."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (80, 2))
    y = np.sin(2 * X[:, 0]) + X[:, 1] ** 2
    base = RFWR(init_D=10.0).partial_fit(X, y)
    moved = RFWR(init_D=10.0).partial_fit(X + shift, y)
    scaled = RFWR(init_D=10.0, norm_in=scale).partial_fit(X * scale, y)
    grid = rng.uniform(-0.8, 0.8, (20, 2))
    assert moved.n_receptive_fields_ == base.n_receptive_fields_ == scaled.n_receptive_fields_
    np.testing.assert_allclose(moved.predict(grid + shift), base.predict(grid), atol=1e-6)
    np.testing.assert_allclose(scaled.predict(grid * scale), base.predict(grid), atol=1e-6)
    np.testing.assert_allclose(scaled.centres_, base.centres_ * scale, rtol=1e-9, atol=1e-12)


# ---------------------------------------------------------------------------- bad input


def test_bad_input_is_rejected_with_named_errors():
    model = RFWR()
    with pytest.raises(ValueError, match="no data"):
        model.predict([[0.0, 0.0]])
    with pytest.raises(ValueError, match="X contains NaN"):
        model.partial_fit([[np.nan, 0.0]], [1.0])
    with pytest.raises(ValueError, match="y contains NaN"):
        model.partial_fit([[0.0, 0.0]], [np.nan])
    with pytest.raises(ValueError, match="empty"):
        model.partial_fit(np.zeros((0, 2)), np.zeros(0))
    with pytest.raises(ValueError, match="y must have one row"):
        model.partial_fit(np.zeros((3, 2)), np.zeros(2))
    with pytest.raises(ValueError, match="X must have"):
        model.partial_fit(np.zeros((2, 2, 2)), np.zeros(2))
    model.partial_fit(np.zeros((3, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="X must have 2 feature"):
        model.partial_fit(np.zeros((3, 3)), np.zeros(3))
    with pytest.raises(ValueError, match="X must have 2 feature"):
        model.predict(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="empty"):
        model.predict(np.zeros((0, 2)))
    with pytest.raises(ValueError, match="y must have 1 output"):
        model.partial_fit(np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="regressor must be None"):
        model.predict(np.zeros((1, 2)), regressor=np.ones(1))
    with pytest.raises(TypeError, match="X must be numeric"):
        RFWR().partial_fit("abc", [1.0])
    with pytest.raises(ValueError, match="w_gen"):
        RFWR(w_gen=0.95).partial_fit([0.0], [0.0])
    with pytest.raises(ValueError, match="kernel"):
        RFWR(kernel="box").partial_fit([0.0], [0.0])
    with pytest.raises(ValueError, match="init_D"):
        RFWR(init_D=np.array([[1.0, 2.0], [2.0, 1.0]])).partial_fit([0.0, 0.0], [0.0])
    with pytest.raises(ValueError, match="epochs"):
        RFWR().fit([[0.0]], [0.0], epochs=0)


def test_fit_restarts_and_is_reproducible():
    rng = np.random.default_rng(5)
    X = rng.uniform(-1, 1, (100, 1))
    y = X[:, 0] ** 2
    a = RFWR().fit(X, y, epochs=2, random_state=7)
    b = RFWR().fit(X, y, epochs=2, random_state=7)
    np.testing.assert_array_equal(a.centres_, b.centres_)
    a.fit(X, y, epochs=2, random_state=7)
    np.testing.assert_array_equal(a.centres_, b.centres_)
    assert a.n_samples_seen_ == 200


def test_bisquare_kernel_has_compact_support():
    rng = np.random.default_rng(6)
    X = rng.uniform(-1, 1, (200, 1))
    model = RFWR(kernel="bisquare", init_D=7.0).fit(
        X, np.cos(2 * X[:, 0]), epochs=5, random_state=0
    )
    grid = np.linspace(-0.9, 0.9, 30)[:, None]
    assert np.max(np.abs(model.predict(grid)[:, 0] - np.cos(2 * grid[:, 0]))) < 0.15
    w = rf_activations(
        np.array([[100.0]]), model.store_.centres[:1], model.store_.M[:1], "bisquare"
    )
    assert w[0, 0] == 0.0

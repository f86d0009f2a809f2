"""The compiled differentiation kernels and the kept grid operators against dense references.

The fast paths of :mod:`dmpkit.data.differentiation` (closed-form gradient bands, the compiled
transposed gradient and banded Cholesky, the operators kept per time grid) must compute the
operators they replace: ``np.gradient(..., edge_order=2)``, the dense Whittaker smoother, and the
same answers whichever grids were used before.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

from dmpkit.data import differentiation as diff


def _grid(n: int, uniform: bool, seed: int = 0, duration: float = 1.3) -> np.ndarray:
    if uniform:
        return np.linspace(0.2, 0.2 + duration, n)
    steps = np.random.default_rng(seed).uniform(0.5, 1.5, n - 1)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    return 0.2 + duration * t / t[-1]


def _dense_gradient(spacing, n: int) -> np.ndarray:
    """``np.gradient``'s operator, column by column from the identity."""
    return np.gradient(np.eye(n), spacing, axis=0, edge_order=2)


def _dense_whittaker(u: np.ndarray, lam: float) -> np.ndarray:
    """``(I + lam D^T W D)^{-1}`` from dense second divided differences."""
    n = u.size
    d = np.zeros((n - 2, n))
    w = np.zeros(n - 2)
    for k in range(n - 2):
        left, right = u[k + 1] - u[k], u[k + 2] - u[k + 1]
        d[k, k : k + 3] = 2.0 * np.array(
            [1.0 / (left * (left + right)), -1.0 / (left * right), 1.0 / (right * (left + right))]
        )
        w[k] = (left + right) / 2.0
    return np.linalg.inv(np.eye(n) + lam * d.T @ (w[:, None] * d))


def _dense_bands(bands: np.ndarray) -> np.ndarray:
    n = bands.shape[1]
    dense = np.zeros((n, n))
    for offset in range(-2, 3):
        for j in range(max(0, -offset), min(n, n - offset)):
            dense[j + offset, j] = bands[offset + 2, j]
    return dense


@pytest.mark.parametrize("n", [3, 4, 5, 7, 8, 60])
@pytest.mark.parametrize("uniform", [True, False])
def test_gradient_bands_are_numpy_gradient_at_every_length(n, uniform):
    t = _grid(n, uniform, seed=n)
    spacing = t[1] - t[0] if uniform else t
    dense = _dense_bands(diff.gradient_bands(spacing, n))
    reference = _dense_gradient(spacing, n)
    np.testing.assert_allclose(dense, reference, rtol=1e-12, atol=1e-12 * np.abs(reference).max())


@pytest.mark.parametrize("n", [3, 6, 7, 50])
@pytest.mark.parametrize("uniform", [True, False])
def test_compiled_gradients_are_the_dense_operator(n, uniform):
    """``G f`` and ``scale G^T x + shift x`` against the dense ``np.gradient`` matrix."""
    t = _grid(n, uniform, seed=n)
    spacing = t[1] - t[0] if uniform else t
    bands = diff.gradient_bands(spacing, n)
    dense = _dense_gradient(spacing, n)
    rng = np.random.default_rng(n)
    f = rng.normal(size=(n, 4))
    scale, shift = rng.normal(size=4), rng.normal(size=4)
    size = np.abs(dense).max() * np.abs(f).max()
    np.testing.assert_allclose(diff.apply_gradient(bands, f), dense @ f, rtol=0, atol=1e-13 * size)
    np.testing.assert_allclose(
        diff.transposed_gradient(bands, f, scale, shift),
        scale * (dense.T @ f) + shift * f,
        rtol=0,
        atol=1e-13 * size * np.abs(scale).max(),
    )


def test_gradient_bands_bad_input():
    with pytest.raises(ValueError, match="n"):
        diff.gradient_bands(0.1, 2)
    with pytest.raises(ValueError, match="spacing"):
        diff.gradient_bands(np.linspace(0.0, 1.0, 5), 6)
    with pytest.raises(ValueError, match="spacing"):
        diff.gradient_bands(-0.1, 6)


@pytest.mark.parametrize("uniform", [True, False])
def test_whittaker_smoother_is_the_dense_solve(uniform):
    u = (_grid(120, uniform, seed=3) - 0.2) / 1.3
    lam = diff.smoothing_weight(u.size, 0.02)
    z = np.random.default_rng(4).normal(size=(u.size, 3))
    expected = _dense_whittaker(u, lam) @ z
    smooth = diff.whittaker_smooth(u, z, lam)
    np.testing.assert_allclose(smooth, expected, rtol=0, atol=1e-10 * np.abs(expected).max())
    # The solve works on a copy: the right-hand side is left as it was.
    np.testing.assert_array_equal(z, np.random.default_rng(4).normal(size=(u.size, 3)))


def test_column_ranges_are_numpy_ptp():
    y = np.random.default_rng(5).normal(size=(300, 4))
    y[:, 2] = 0.7
    np.testing.assert_array_equal(diff.column_ranges(y), np.ptp(y, axis=0))


def test_is_uniform_is_the_mean_deviation_test():
    """The max/min form decides as ``all(|dt - mean| <= rtol mean)``, at the threshold too."""
    rng = np.random.default_rng(6)
    for jitter in (0.0, 1e-9, 5e-7, 1e-6, 2e-6, 1e-3):
        for _ in range(20):
            t = np.cumsum(1.0 + jitter * rng.uniform(-1.0, 1.0, 200))
            dt = np.diff(t)
            expected = bool(np.all(np.abs(dt - dt.mean()) <= 1e-6 * dt.mean()))
            assert diff.is_uniform(t) is expected
    assert diff.is_uniform(np.array([0.0, 1.0])) is True


def _dense_transposed(t: np.ndarray, first, second, method: str) -> np.ndarray:
    """``(first D_1 + second D_2)^T`` from ``np.gradient`` and the dense smoother."""
    duration = t[-1] - t[0]
    u = (t - t[0]) / duration
    spacing = float(np.mean(np.diff(u))) if diff.is_uniform(t) else u
    g = _dense_gradient(spacing, t.size)
    s = np.eye(t.size)
    if method != "gradient":
        s = _dense_whittaker(u, diff.smoothing_weight(t.size, 0.003))
    d1, d2 = g @ s / duration, g @ g @ s / duration**2
    return lambda x: d1.T @ (x * first) + d2.T @ (x * second)


@pytest.mark.parametrize("method", ["auto", "gradient"])
def test_kept_grid_operators_give_each_grid_its_own_answer(method, monkeypatch):
    """Grids of other lengths and spacings in turn, then again: each call is the dense operator.

    The last one is longer than the kept grids: computed afresh, the same answer.
    """
    diff._kept_grid_operators.cache_clear()
    grids = [_grid(90, True), _grid(90, False, seed=1), _grid(61, True, duration=4.0),
             _grid(90, True), _grid(61, False, seed=2), _grid(90, False, seed=1)]
    rng = np.random.default_rng(7)
    first, second = rng.uniform(0.5, 2.0, 3), 0.04
    monkeypatch.setattr(diff, "KEPT_GRID_SAMPLES", 80)
    for t in grids:
        x = rng.normal(size=(t.size, 3))
        expected = _dense_transposed(t, first, second, method)(x)
        got = diff.transposed_derivatives(t, x, first, second, method)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10 * np.abs(expected).max())
    monkeypatch.undo()
    for t in grids:
        bands, factor = diff._grid_operators(t, diff.smoothing_weight(t.size, 0.003))
        again, _ = diff._grid_operators(t, None)
        assert all(not a.flags.writeable for a in (bands, *factor, again))
        with pytest.raises(ValueError, match="read-only"):
            bands[0, 0] = 1.0
        np.testing.assert_array_equal(again, bands)
    assert diff._kept_grid_operators.cache_info().currsize <= 8


def test_kept_grid_operators_are_shared_safely_between_threads():
    """Threads fitting different grids at once get what one thread alone gets."""
    diff._kept_grid_operators.cache_clear()
    grids = [_grid(200 + 10 * k, k % 2 == 0, seed=k) for k in range(12)]
    xs = [np.random.default_rng(k).normal(size=(t.size, 5)) for k, t in enumerate(grids)]
    serial = [diff.transposed_derivatives(t, x, 1.5, 0.1) for t, x in zip(grids, xs, strict=True)]
    diff._kept_grid_operators.cache_clear()
    results: dict[tuple[int, int], np.ndarray] = {}

    def work(worker: int) -> None:
        for k in range(len(grids)):
            index = (k + 5 * worker) % len(grids)
            results[worker, index] = diff.transposed_derivatives(grids[index], xs[index], 1.5, 0.1)

    threads = [threading.Thread(target=work, args=(w,)) for w in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for (_, index), value in results.items():
        np.testing.assert_array_equal(value, serial[index])
    assert len(results) == 4 * len(grids)


def test_per_column_coefficients_are_the_columns_alone():
    t = _grid(150, False, seed=8)
    x = np.random.default_rng(9).normal(size=(t.size, 3))
    first, second = np.array([0.5, 1.0, 2.0]), np.array([0.1, 0.0, 0.3])
    joint = diff.transposed_derivatives(t, x, first, second)
    for j in range(3):
        alone = diff.transposed_derivatives(t, x[:, j : j + 1], first[j], second[j])
        np.testing.assert_allclose(joint[:, j], alone[:, 0], rtol=1e-14, atol=0)


def test_differentiate_is_the_dense_smoother_and_gradient():
    t = _grid(140, False, seed=10)
    u = (t - t[0]) / (t[-1] - t[0])
    y = np.c_[np.sin(3 * u), u**2, 0.5 * u]
    yd, ydd = diff.differentiate(t, y)
    scale = np.ptp(y, axis=0)
    g = _dense_gradient(u, t.size) / (t[-1] - t[0])
    smooth = _dense_whittaker(u, diff.smoothing_weight(t.size, 0.003)) @ (y / scale) * scale
    np.testing.assert_allclose(yd, g @ smooth, rtol=0, atol=1e-10 * np.abs(g @ smooth).max())
    np.testing.assert_allclose(ydd, g @ g @ smooth, rtol=0,
                               atol=1e-10 * np.abs(g @ g @ smooth).max())


@pytest.mark.parametrize("uniform", [True, False])
def test_whole_row_and_lapack_forms_are_the_loop_kernels(uniform):
    """The plain path's forms (numpy rows, LAPACK's banded Cholesky) against the loop kernels.

    Per call, one operator each: only the order of a few sums differs.
    """
    from scipy.linalg import cho_solve_banded, cholesky_banded

    t = _grid(300, uniform, seed=3)
    u = (t - t[0]) / (t[-1] - t[0])
    bands = diff.gradient_step_bands(np.diff(u))
    rng = np.random.default_rng(6)
    f = rng.normal(size=(300, 4))
    scale, shift = rng.normal(size=4), rng.normal(size=4)
    g = diff.apply_gradient(bands, f)
    np.testing.assert_allclose(
        diff.banded_gradient_rows(bands, f), g, rtol=0, atol=1e-13 * np.abs(g).max()
    )
    gt = diff.transposed_gradient(bands, f, scale, shift)
    np.testing.assert_allclose(
        diff.banded_transposed_gradient_rows(bands, f, scale, shift), gt, rtol=0,
        atol=1e-13 * np.abs(gt).max(),
    )
    band = diff.whittaker_band(u, diff.smoothing_weight(u.size, 0.003))
    ours = diff.cholesky_solve(*diff.banded_cholesky(band), f.copy())
    lapack = cho_solve_banded((cholesky_banded(band), False), f)
    np.testing.assert_allclose(lapack, ours, rtol=0, atol=1e-12 * np.abs(ours).max())

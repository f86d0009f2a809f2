"""Batched, differentiable rollouts (dmpkit.differentiable) against the numpy rollouts.

Tolerances: the JAX recursion runs the same exact step as ``DiscreteDMP.rollout`` in another
order of operations (propagators in ``t / tau`` instead of ``t``, the recursion as a scan instead
of an IIR filter), so the two differ by rounding error; measured at 3e-14 of the movement's
extent for positions and 7e-11 of the peak acceleration (``schaal2003``, whose second-order phase
is stepped separately; 1e-13 for the others), against the issue's 1e-9.
"""

from __future__ import annotations

import copy
import functools
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import minimum_jerk
from dmpkit import DiscreteDMP
from dmpkit.numerics.basis import normalized_design

jax = pytest.importorskip("jax")

import jax.numpy as jnp  # noqa: E402

from dmpkit.differentiable import (  # noqa: E402
    dmp_grid,
    dmp_rollout,
    prodmp_rollout,
    promp_grid,
    promp_rollout,
)

FORMULATIONS = ("minjerk", "ijspeert2013", "hoffmann2009", "schaal2003")


@functools.lru_cache(maxsize=8)
def fitted(formulation: str, n_basis: int = 25) -> DiscreteDMP:
    """A DMP fitted to a 3-DOF reach in which every DOF moves (synthetic demonstration)."""
    t = np.linspace(0.0, 1.0, 401)
    r = minimum_jerk(t)
    y = np.c_[r, 0.5 * r + 0.3 * np.sin(np.pi * r), -(r**2)]
    return DiscreteDMP(n_basis=n_basis, formulation=formulation).fit(t, y)


def batch(dmp: DiscreteDMP, n: int, seed: int = 0):
    """N parameter sets around the fitted model's: weights, goals, starts, durations, velocities."""
    rng = np.random.default_rng(seed)
    d, k = dmp.weights_.shape
    scale = np.abs(dmp.weights_).max()
    weights = dmp.weights_ + 0.1 * scale * rng.standard_normal((n, d, k))
    goals = dmp.goal_ + 0.3 * rng.standard_normal((n, d))
    starts = dmp.start_ + 0.2 * rng.standard_normal((n, d))
    durations = rng.uniform(0.5, 2.0, n)
    velocities = 0.3 * rng.standard_normal((n, d))
    return weights, goals, starts, durations, velocities


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("horizon", [1.0, 1.6])
@pytest.mark.parametrize("rollout", [dmp_rollout, prodmp_rollout], ids=["dmp", "prodmp"])
def test_batched_rollout_equals_the_numpy_rollout(formulation, horizon, rollout):
    dmp = fitted(formulation)
    n_steps = 600
    grid = dmp_grid(dmp, n_steps=n_steps, horizon=horizon)
    weights, goals, starts, durations, velocities = batch(dmp, 3)
    out = rollout(grid, weights, goals, starts, durations, velocities)
    for i in range(3):
        model = copy.deepcopy(dmp)
        model.weights_ = weights[i]
        ref = model.rollout(
            start=starts[i], goal=goals[i], start_velocity=velocities[i],
            duration=durations[i], dt=horizon * durations[i] / n_steps,
            t_end=horizon * durations[i],
        )
        assert ref.y.shape == out.y[i].shape
        np.testing.assert_allclose(out.t[i], ref.t, rtol=0, atol=1e-12)
        extent = np.abs(ref.y).max()
        assert np.abs(np.asarray(out.y[i]) - ref.y).max() <= 1e-9 * extent
        assert np.abs(np.asarray(out.yd[i]) - ref.yd).max() <= 1e-9 * np.abs(ref.yd).max()
        assert np.abs(np.asarray(out.ydd[i]) - ref.ydd).max() <= 1e-9 * np.abs(ref.ydd).max()


@pytest.mark.slow
def test_prodmp_equals_the_recursion_and_jit_changes_nothing():
    dmp = fitted("minjerk")
    grid = dmp_grid(dmp, n_steps=400)
    args = batch(dmp, 5, seed=3)
    recursion = dmp_rollout(grid, *args)
    closed = jax.jit(functools.partial(prodmp_rollout, grid))(*args)
    compiled = jax.jit(functools.partial(dmp_rollout, grid))(*args)
    for a, b, c in zip(recursion, closed, compiled, strict=True):
        scale = float(jnp.abs(a).max())
        assert float(jnp.abs(a - b).max()) <= 1e-12 * scale
        assert float(jnp.abs(a - c).max()) <= 1e-12 * scale


def test_default_grid_is_the_default_model():
    grid = dmp_grid(n_steps=100)
    assert grid.formulation == "minjerk" and grid.n_basis == 50
    assert grid.transport is not None and grid.operator.shape == (101, 2, 54)


def directional(f, x, direction, step):
    """Central finite difference of ``f`` at ``x`` along ``direction``."""
    return (f(x + step * direction) - f(x - step * direction)) / (2.0 * step)


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["minjerk", "ijspeert2013"])
@pytest.mark.parametrize("rollout", [dmp_rollout, prodmp_rollout], ids=["dmp", "prodmp"])
def test_gradients_equal_central_differences(formulation, rollout):
    # A scalar of positions, velocities and accelerations, differentiated in each argument along
    # a random direction. Central differences at step h err by h^2 |f'''| / 6 (truncation) plus
    # about eps |f| / h (rounding); h = 1e-5 of the argument's scale makes both near 1e-10 of
    # the derivative, so 1e-6 leaves three orders of margin and still fails on a wrong gradient.
    dmp = fitted(formulation)
    grid = dmp_grid(dmp, n_steps=300)
    weights, goals, starts, durations, velocities = (jnp.asarray(a) for a in batch(dmp, 2, 5))
    rng = np.random.default_rng(11)
    probe = [jnp.asarray(rng.standard_normal((2, 301, 3))) for _ in range(3)]

    def loss(w, g, y0, T):
        out = rollout(grid, w, g, y0, T, velocities)
        return (
            jnp.sum(out.y * probe[0]) + 0.1 * jnp.sum(out.yd * probe[1])
            + 0.01 * jnp.sum(out.ydd * probe[2])
        )

    args = [weights, goals, starts, durations]
    grads = jax.jit(jax.grad(loss, argnums=(0, 1, 2, 3)))(*args)
    loss = jax.jit(loss)
    for i, (value, grad) in enumerate(zip(args, grads, strict=True)):
        direction = jnp.asarray(rng.standard_normal(value.shape))
        scale = float(jnp.abs(value).max())

        def along(x, i=i):
            return loss(*[x if j == i else a for j, a in enumerate(args)])

        expected = directional(along, value, direction, 1e-5 * scale)
        got = float(jnp.sum(grad * direction))
        assert abs(got - expected) <= 1e-6 * abs(expected), (i, got, expected)


@pytest.mark.slow
def test_duration_gradient_of_the_velocity_is_its_time_scaling():
    # With zero start velocity the positions on the normalised grid do not depend on T and the
    # velocity scales as 1 / T: d yd / dT = -yd / T, an independent check of the duration path.
    dmp = fitted("minjerk")
    grid = dmp_grid(dmp, n_steps=200)
    w, g, y0 = dmp.weights_[None], dmp.goal_[None], dmp.start_[None]
    T = jnp.array([1.3])
    out, (dy, dyd) = jax.jit(
        lambda T: jax.jvp(lambda T: dmp_rollout(grid, w, g, y0, T)[1:3], (T,), (jnp.ones(1),))
    )(T)
    yd = out[1]
    np.testing.assert_allclose(dyd, -yd / 1.3, rtol=0, atol=1e-12 * float(jnp.abs(yd).max()))
    assert float(jnp.abs(dy).max()) <= 1e-12


def test_promp_basis_is_dmpkits_normalised_basis_and_its_derivatives():
    grid = promp_grid(12, n_steps=2000)
    np.testing.assert_allclose(
        grid.basis, normalized_design(grid.fraction, grid.centres, grid.widths), rtol=0,
        atol=1e-15,
    )
    # Phase derivatives against central differences of the basis (step 5e-4: error ~ h^2 B''').
    h = grid.fraction[1]
    fd = (grid.basis[2:] - grid.basis[:-2]) / (2 * h)
    np.testing.assert_allclose(grid.dbasis[1:-1], fd, rtol=0, atol=1e-4 * np.abs(fd).max())
    fd2 = (grid.dbasis[2:] - grid.dbasis[:-2]) / (2 * h)
    np.testing.assert_allclose(grid.ddbasis[1:-1], fd2, rtol=0, atol=1e-4 * np.abs(fd2).max())


@pytest.mark.slow
def test_promp_rollout_and_its_gradients():
    grid = promp_grid(8, n_steps=100)
    rng = np.random.default_rng(2)
    w = rng.standard_normal((4, 2, 8))
    T = rng.uniform(0.5, 2.0, 4)
    out = promp_rollout(grid, w, T)
    np.testing.assert_allclose(out.y, np.einsum("tk,ndk->ntd", grid.basis, w), atol=1e-14)
    np.testing.assert_allclose(
        out.ydd, np.einsum("tk,ndk->ntd", grid.ddbasis, w) / T[:, None, None] ** 2, rtol=1e-14
    )

    def loss(T):
        return jnp.sum(promp_rollout(grid, w, T).yd ** 2)

    direction = jnp.asarray(rng.standard_normal(4))
    expected = directional(loss, jnp.asarray(T), direction, 1e-5)
    assert abs(float(jax.grad(loss)(jnp.asarray(T)) @ direction) - expected) <= 1e-6 * abs(
        expected
    )


@pytest.mark.slow
def test_float32_parameters_stay_float32():
    dmp = fitted("minjerk")
    grid = dmp_grid(dmp, n_steps=200)
    args = [np.asarray(a, np.float32) for a in batch(dmp, 2)]
    out = dmp_rollout(grid, *args)
    assert out.y.dtype == jnp.float32
    ref = dmp_rollout(grid, *[a.astype(float) for a in args])
    assert float(jnp.abs(out.y - ref.y).max()) < 1e-4 * float(jnp.abs(ref.y).max())


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"weights": np.zeros((2, 3))}, "weights must have shape"),
        ({"weights": np.zeros((2, 3, 7))}, "25 columns"),
        ({"goals": np.zeros((2, 2))}, "goals must have shape"),
        ({"starts": np.zeros((3, 3))}, "starts must have shape"),
        ({"durations": np.array([1.0, -1.0])}, "durations must be positive and finite"),
        ({"durations": np.ones(3)}, "durations must have shape"),
        ({"goals": np.full((2, 3), np.nan)}, "goals must be finite"),
        ({"goals": None}, "goals must be given"),
    ],
)
def test_bad_input_is_refused(change, message):
    dmp = fitted("minjerk")
    grid = dmp_grid(dmp, n_steps=50)
    weights, goals, starts, durations, _ = batch(dmp, 2)
    args = {"weights": weights, "goals": goals, "starts": starts, "durations": durations}
    args.update(change)
    for rollout in (dmp_rollout, prodmp_rollout):
        with pytest.raises(ValueError, match=message):
            rollout(grid, **args)


def test_bad_grids_are_refused():
    with pytest.raises(TypeError, match="dmp must be a DiscreteDMP"):
        dmp_grid("minjerk")
    with pytest.raises(ValueError, match="n_steps"):
        dmp_grid(n_steps=0)
    with pytest.raises(ValueError, match="horizon"):
        dmp_grid(n_steps=10, horizon=-1.0)
    with pytest.raises(ValueError, match="centres and widths"):
        promp_grid(centres=np.linspace(0, 1, 5))


def _python(code: str, **env) -> subprocess.CompletedProcess:
    environment = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    environment.update(env)
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=environment, timeout=120
    )


@pytest.mark.slow
def test_without_jax_the_core_imports_and_the_package_names_the_extra():
    code = (
        "import sys; sys.modules['jax'] = None\n"
        "import dmpkit\n"
        "try:\n    import dmpkit.differentiable\n"
        "except ImportError as e:\n    print('refused:', e)\n"
    )
    done = _python(code)
    assert done.returncode == 0, done.stderr
    assert "refused:" in done.stdout and "dmpkit[autodiff]" in done.stdout


@pytest.mark.slow
def test_x64_is_switched_on_unless_the_environment_chose():
    code = "import dmpkit.differentiable, jax; print(jax.config.jax_enable_x64)"
    assert _python(code).stdout.strip() == "True"
    assert _python(code, JAX_ENABLE_X64="0").stdout.strip() == "False"

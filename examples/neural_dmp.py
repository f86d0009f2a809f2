"""Train a small network to output DMP parameters from a context, through a differentiable rollout.

In the manner of Neural Dynamic Policies (Bahl, Mukadam, Gupta & Pathak, NeurIPS 2020): a
multilayer perceptron maps a 2-D context, here the start position, to the goal and kernel
weights of a DMP; the DMP is rolled out by ``dmpkit.differentiable.dmp_rollout`` and the loss
is the squared distance of the rollout from the demonstration of that context, so the gradient
flows through the DMP's integration into the network. Plain JAX, with a hand-written Adam.

The demonstrations are a SYNTHETIC family (not recorded data): reaches from a start in
[-1, 1]^2 to the origin along a minimum-jerk path bent sideways by an amount that depends on
where the start lies. The script prints the loss on training and held-out contexts and writes
its learning curve to ``neural_dmp_learning_curve.png``. Needs
``pip install 'dmpkit[autodiff,plot]'``.
"""

import time

import jax
import jax.numpy as jnp
import matplotlib
import numpy as np

import dmpkit.differentiable as ad
from dmpkit import DiscreteDMP

matplotlib.use("Agg")
import matplotlib.pyplot as plt

N_BASIS, N_STEPS, DURATION = 10, 100, 1.0
rng = np.random.default_rng(0)


def demonstrations(starts):
    """Return the synthetic family: a reach from each start to the origin, bent by sin(3 angle)."""
    u = np.linspace(0.0, 1.0, N_STEPS + 1)
    m = 10 * u**3 - 15 * u**4 + 6 * u**5
    normal = np.c_[-starts[:, 1], starts[:, 0]]
    bend = 0.4 * np.sin(3.0 * np.arctan2(starts[:, 1], starts[:, 0]))
    return (
        starts[:, None, :] * (1.0 - m)[None, :, None]
        + (bend[:, None] * np.sin(np.pi * m)[None, :])[..., None] * normal[:, None, :]
    )


train_starts = rng.uniform(-1.0, 1.0, (64, 2))
test_starts = rng.uniform(-1.0, 1.0, (32, 2))
train_demos, test_demos = demonstrations(train_starts), demonstrations(test_starts)

grid = ad.dmp_grid(DiscreteDMP(n_basis=N_BASIS), n_steps=N_STEPS)
n_out = 2 + 2 * N_BASIS  # goal (2) and weights (2, K)


def init(sizes):
    """Return the layers' weights and biases, scaled by 1 / sqrt(fan-in)."""
    keys = jax.random.split(jax.random.PRNGKey(0), len(sizes) - 1)
    return [
        (jax.random.normal(k, (a, b)) * np.sqrt(1.0 / a), jnp.zeros(b))
        for k, a, b in zip(keys, sizes[:-1], sizes[1:], strict=True)
    ]


def network(params, context):
    """Map contexts (N, 2) to goals (N, 2) and weights (N, 2, K)."""
    x = context
    for w, b in params[:-1]:
        x = jnp.tanh(x @ w + b)
    w, b = params[-1]
    out = 0.1 * (x @ w + b)
    return out[:, :2], out[:, 2:].reshape(-1, 2, N_BASIS)


def loss(params, starts, demos):
    """Return the mean squared distance of the DMPs' rollouts from the demonstrations."""
    goals, weights = network(params, starts)
    durations = jnp.full(starts.shape[0], DURATION)
    y = ad.dmp_rollout(grid, weights, goals, starts, durations).y
    return jnp.mean(jnp.sum((y - demos) ** 2, axis=-1))


@jax.jit
def adam_step(params, m, v, step, starts, demos, rate=3e-3, b1=0.9, b2=0.999):
    """One Adam step (Kingma and Ba, 2015) on the loss; also return the loss."""
    value, grads = jax.value_and_grad(loss)(params, starts, demos)
    m = jax.tree.map(lambda a, g: b1 * a + (1 - b1) * g, m, grads)
    v = jax.tree.map(lambda a, g: b2 * a + (1 - b2) * g * g, v, grads)
    scale = rate * jnp.sqrt(1 - b2**step) / (1 - b1**step)
    params = jax.tree.map(lambda p, a, b: p - scale * a / (jnp.sqrt(b) + 1e-8), params, m, v)
    return params, m, v, value


params = init([2, 64, 64, n_out])
m = jax.tree.map(jnp.zeros_like, params)
v = jax.tree.map(jnp.zeros_like, params)
evaluate = jax.jit(loss)
start = time.perf_counter()
curve, held_out = [], []
for step in range(1, 1501):
    params, m, v, value = adam_step(params, m, v, step, train_starts, train_demos)
    curve.append(float(value))
    if step % 50 == 0:
        held_out.append((step, float(evaluate(params, test_starts, test_demos))))
elapsed = time.perf_counter() - start

plt.figure(figsize=(5, 3.2))
plt.semilogy(np.arange(1, len(curve) + 1), curve, label="training contexts")
plt.semilogy(*zip(*held_out, strict=True), "o-", ms=3, label="held-out contexts")
plt.xlabel("Adam step")
plt.ylabel("mean squared position error")
plt.title("Network -> DMP parameters (synthetic reaches)")
plt.legend()
plt.tight_layout()
plt.savefig("neural_dmp_learning_curve.png", dpi=120)

print(f"initial loss: {curve[0]:.3e}")
print(f"final loss: {curve[-1]:.3e} (training), {held_out[-1][1]:.3e} (held-out)")
print(f"{len(curve)} steps in {elapsed:.1f} s; learning curve: neural_dmp_learning_curve.png")

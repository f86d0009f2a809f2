r"""Batched, differentiable rollouts of DMPs, ProDMPs and ProMPs in JAX (the ``autodiff`` extra).

Pure functions of arrays, so ``jax.jit``, ``jax.grad`` and ``jax.vmap`` apply to them: a
discrete DMP (Ijspeert et al. 2013 [1]_) rolled out for N parameter sets at once
(:func:`dmp_rollout`), the same DMP in closed form as a linear function of its weights and
boundary conditions, the ProDMP of Li et al. (2023) [2]_ (:func:`prodmp_rollout`), and the
ProMP trajectory :math:`y(z) = \Phi(z) w` of Paraschos et al. (2013) [3]_
(:func:`promp_rollout`). Every rollout is sampled on a grid normalised to the movement's
duration, so the trajectory is a differentiable function of the weights, the goal, the start
and the duration.

The DMP rollouts reproduce :meth:`dmpkit.DiscreteDMP.rollout` (the same exact discretisation,
forcing term and formulation) to rounding error in float64. JAX computes in float32 unless its
64-bit mode is on: importing this package turns it on (``jax_enable_x64``) unless the
environment variable ``JAX_ENABLE_X64`` is set, in which case the user's choice stands. The
mode changes only JAX's default dtype; arrays passed in float32 are computed in float32.

References
----------
.. [1] Ijspeert, A. J., Nakanishi, J., Hoffmann, H., Pastor, P., Schaal, S. (2013). Dynamical
   movement primitives: learning attractor models for motor behaviors. Neural Computation,
   25(2), 328-373. https://doi.org/10.1162/NECO_a_00393
.. [2] Li, G., Jin, Z., Volpp, M., Otto, F., Lioutikov, R., Neumann, G. (2023). ProDMP: a
   unified perspective on dynamic and probabilistic movement primitives. IEEE Robotics and
   Automation Letters, 8(4), 2325-2332. https://doi.org/10.1109/LRA.2023.3248443
.. [3] Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement
   primitives. Advances in Neural Information Processing Systems 26, 2616-2624.
"""

from __future__ import annotations

import os

try:
    import jax
except ImportError as error:  # pragma: no cover - exercised where jax is missing
    raise ImportError(
        "dmpkit.differentiable needs JAX, which is not installed: "
        "pip install 'dmpkit[autodiff]'"
    ) from error

if "JAX_ENABLE_X64" not in os.environ:
    jax.config.update("jax_enable_x64", True)

from dmpkit.differentiable.rollouts import (
    DMPGrid,
    ProMPGrid,
    Rollout,
    dmp_grid,
    dmp_rollout,
    prodmp_rollout,
    promp_grid,
    promp_rollout,
)

__all__ = [
    "DMPGrid",
    "ProMPGrid",
    "Rollout",
    "dmp_grid",
    "dmp_rollout",
    "prodmp_rollout",
    "promp_grid",
    "promp_rollout",
]

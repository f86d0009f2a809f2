"""Batch learners against direct least-squares solutions."""

import numpy as np
import pytest

from dmpkit.learning.lwr import RegressionBlock, fit_lwr, fit_ridge
from dmpkit.numerics.basis import gaussian_activations, normalized_design


def _blocks(amplitudes, rng):
    blocks = []
    for amp in amplitudes:
        s = np.sort(rng.uniform(0, 1, 300))
        gate = 0.1 + rng.uniform(0, 1, 300)
        target = rng.normal(size=(300, len(amp)))
        blocks.append(RegressionBlock(s, gate, np.asarray(amp, float), target))
    return blocks


def _direct(blocks, centres, widths, ridge):
    """Per-DOF ridge normal equations built from stacked rows."""
    n_dof = blocks[0].amplitude.size
    out = []
    for j in range(n_dof):
        rows = np.vstack(
            [normalized_design(b.s, centres, widths) * (b.gate * b.amplitude[j])[:, None]
             for b in blocks]
        )
        target = np.concatenate([b.target[:, j] for b in blocks])
        gram = rows.T @ rows
        lam = ridge * np.trace(gram) / centres.size
        out.append(np.linalg.solve(gram + lam * np.eye(centres.size), rows.T @ target))
    return np.array(out)


@pytest.mark.parametrize(
    "amplitudes",
    [
        [[1.0, -2.0, 0.5]],  # one demonstration: factorised
        [[156.25] * 3, [156.25] * 3],  # constant amplitude: factorised
        [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0]],  # proportional: factorised
        [[1.0, 2.0, 3.0], [-1.0, 0.5, 2.0]],  # general: one system per DOF
    ],
)
def test_ridge_matches_direct_normal_equations(amplitudes):
    rng = np.random.default_rng(0)
    blocks = _blocks(amplitudes, rng)
    centres = np.linspace(0, 1, 12)
    widths = np.full(12, 60.0)
    np.testing.assert_allclose(
        fit_ridge(blocks, centres, widths, 1e-6), _direct(blocks, centres, widths, 1e-6),
        rtol=1e-8, atol=1e-10,
    )


def test_lwr_is_per_kernel_weighted_regression():
    rng = np.random.default_rng(1)
    blocks = _blocks([[2.0, -1.0]], rng)
    centres = np.linspace(0, 1, 8)
    widths = np.full(8, 40.0)
    weights = fit_lwr(blocks, centres, widths)
    b = blocks[0]
    psi = gaussian_activations(b.s, centres, widths)
    for j in range(2):
        xi = b.gate * b.amplitude[j]
        for i in range(8):
            expected = np.sum(psi[:, i] * xi * b.target[:, j]) / (np.sum(psi[:, i] * xi**2) + 1e-10)
            assert weights[j, i] == pytest.approx(expected, rel=1e-10)

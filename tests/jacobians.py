"""A Jacobian held to central differences of an independent model (the EKF variants'
tests)."""

import numpy as np


def assert_matches_central_differences(F, model, x, modelled=5, relative=1e-4):
    """``F`` (n x n) equals the Jacobian of ``model`` at ``x`` by central differences.

    ``model(x)`` gives the prediction of the first ``modelled`` states; the states after
    them are random walks (their rows the identity). Each entry within ``relative`` of
    the larger of itself and 1e-3 of its row's largest entry (or 1e-8)."""
    x = np.asarray(x, dtype=float)
    n = x.size
    J = np.eye(n)
    for j in range(n):
        h = 1e-5 * max(1.0, abs(x[j]))
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        J[:modelled, j] = (model(up) - model(down)) / (2 * h)
    scale = np.maximum(np.abs(F), 1e-3 * np.abs(F).max(axis=1, keepdims=True))
    np.testing.assert_array_less(np.abs(J - F), relative * scale + 1e-8)

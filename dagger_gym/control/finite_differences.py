"""Batched central finite differences: the derivatives iLQR needs when the user gives none.

Each function evaluates all its perturbed points in one call of ``func`` (``(B, d) -> (B, ...)``),
so that a vectorized model costs one call per trajectory step.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["central_jacobian", "gradient_hessian"]


def central_jacobian(
    func: Callable[[np.ndarray], np.ndarray], z: np.ndarray, step: float
) -> np.ndarray:
    """``d func / d z`` at ``z`` (d,) by central differences, in one batched call of ``func``."""
    h = step * np.maximum(1.0, np.abs(z))
    shifts = np.diag(h)
    values = func(np.concatenate([z + shifts, z - shifts]))
    d = z.shape[0]
    return ((values[:d] - values[d:]) / (2 * h[:, None])).T


def gradient_hessian(
    func: Callable[[np.ndarray], np.ndarray], z: np.ndarray, step: float
) -> tuple[np.ndarray, np.ndarray]:
    """Gradient and Hessian of a scalar ``func`` at ``z`` (d,) by central differences, batched.

    ``H_ij = [f(z+a+b) - f(z+a-b) - f(z-a+b) + f(z-a-b)] / (4 h_i h_j)`` with ``a = h_i e_i``,
    ``b = h_j e_j``, over the upper triangle; a step near the fourth root of the machine
    precision balances truncation against rounding.
    """
    d = z.shape[0]
    h = step * np.maximum(1.0, np.abs(z))
    rows, cols = np.triu_indices(d)
    a = np.zeros((rows.size, d))
    b = np.zeros((rows.size, d))
    a[np.arange(rows.size), rows] = h[rows]
    b[np.arange(rows.size), cols] = h[cols]
    shifts = np.diag(h)
    points = np.concatenate([z + a + b, z + a - b, z - a + b, z - a - b, z + shifts, z - shifts])
    values = func(points)
    p = rows.size
    upper = (values[:p] - values[p : 2 * p] - values[2 * p : 3 * p] + values[3 * p : 4 * p]) / (
        4 * h[rows] * h[cols]
    )
    hessian = np.zeros((d, d))
    hessian[rows, cols] = upper
    hessian[cols, rows] = upper
    gradient = (values[4 * p : 4 * p + d] - values[4 * p + d :]) / (2 * h)
    return gradient, hessian

"""Matrix products summed in index order, so that a trajectory has the same bits on every CPU.

``numpy.matmul`` and ``numpy.einsum`` hand their sums to the BLAS, which picks its kernel, and so its order of
summation, by the CPU at run time: results then differ in the last bits from one machine to the next. Products and
sums of two numbers are exactly rounded IEEE operations, so adding the products in index order gives the same bits
on every machine, with or without the JIT. The matrices here are small (at most 9 x 18 per vehicle), so the loop
costs nothing that shows.
"""

from __future__ import annotations

import numpy as np


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` (numpy's broadcasting and 1-D rules) with the shared axis summed in index order."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.ndim == 0 or b.ndim == 0:
        raise ValueError(f"matmul needs arrays of at least one axis, got shapes {a.shape} and {b.shape}")
    if a.ndim == 1:
        return matmul(a[None, :], b)[..., 0, :]
    if b.ndim == 1:
        return matmul(a, b[:, None])[..., 0]
    if a.shape[-1] != b.shape[-2]:
        raise ValueError(f"matmul: shapes {a.shape} and {b.shape} do not share their inner axis")
    total = a[..., :, :1] * b[..., :1, :]
    for j in range(1, a.shape[-1]):
        total = total + a[..., :, j : j + 1] * b[..., j : j + 1, :]
    return total

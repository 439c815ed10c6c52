"""
Last-axis helpers that serve one vector and a batch of them with the same float operations.

The cores take a vector as an array of shape ``(n,)`` or a batch of N of them as ``(N, n)``
(any leading axes): components run along the last axis. Written with these helpers, one
expression serves both, and row i of a batch result is bit for bit the result of the same
call on row i alone, because every operation is an element-wise IEEE operation (no BLAS
kernel, whose summation order and fused multiply-adds depend on the CPU it picks at run
time). A single vector is split into Python floats (cheap for the 1 kHz single-mission
plant), a batch into arrays of the leading shape; floats and float64 arrays round alike.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


def split_last(a: np.ndarray | Sequence[float]) -> tuple:
    """
    Components of ``a`` along its last axis: floats for one vector, (...)-arrays for a batch.

    A tuple or list of numbers comes back as a tuple unchanged. For a batch stored
    column-major (``np.asfortranarray``) the components are contiguous views.
    """
    if isinstance(a, np.ndarray):
        if a.ndim == 1:
            return tuple(a.tolist())
        return tuple(a.T if a.ndim == 2 else np.moveaxis(a, -1, 0))
    return tuple(a)


def stack_last(parts: Sequence) -> np.ndarray:
    """
    Inverse of :func:`split_last`: components (floats or arrays) -> ``(..., n)``.

    Scalars among arrays are broadcast. A batch result has the component axis slowest in
    memory (each component contiguous, column-major for ``(N, n)``).
    """
    try:
        out = np.array(parts, dtype=float)
    except ValueError:  # scalars among arrays, or arrays of different shapes
        out = np.array(np.broadcast_arrays(*parts), dtype=float)
    if out.ndim <= 2:
        return out.T
    return np.moveaxis(out, 0, -1)


def is_batch(a: np.ndarray) -> bool:
    """Whether ``a`` has leading (batch) axes in front of its component axis."""
    return np.ndim(a) > 1


def dot_last(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``sum_i a_i b_i`` over the last axis, added in index order: ``((a0 b0 + a1 b1) + ...)``."""
    a_parts, b_parts = split_last(a), split_last(b)
    total = a_parts[0] * b_parts[0]
    for x, y in zip(a_parts[1:], b_parts[1:]):
        total = total + x * y
    return np.asarray(total, dtype=float)


def norm_last(v: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis: ``sqrt((v0^2 + v1^2) + ...)``, shape ``v.shape[:-1]``."""
    return np.sqrt(dot_last(v, v))


def matvec_last(matrix: np.ndarray, v: np.ndarray) -> np.ndarray:
    """
    ``matrix @ v`` for ``v`` of shape ``(..., n)``: ``(..., m)``, each row added in index order.

    The same sum for one vector and for every row of a batch (``np.matmul`` would hand a
    vector and a stack to different BLAS kernels).
    """
    rows = np.asarray(matrix, dtype=float).tolist()
    parts = split_last(np.asarray(v, dtype=float))
    out = []
    for row in rows:
        total = row[0] * parts[0]
        for coefficient, x in zip(row[1:], parts[1:]):
            total = total + coefficient * x
        out.append(total)
    return stack_last(out)

"""The gradient-sampling kernel: the face-interpolated velocity at points (numba)."""

from __future__ import annotations

import math

from numba import njit

__all__ = ["sample"]


@njit(cache=True, nogil=True)
def sample(points, faces, shape, strides, periodic, spacing, out):
    """Face-interpolated descent velocity (physical units) at continuous points
    (``faces``: :attr:`Faces.values`)."""
    nd = shape.shape[0]
    for p in range(points.shape[0]):
        flat = 0
        for a in range(nd):
            ci = math.floor(points[p, a] + 0.5)
            if periodic[a]:
                ci %= shape[a]
            flat += ci * strides[a]
        for a in range(nd):
            s = points[p, a] - math.floor(points[p, a] + 0.5)
            lo = faces[flat, a]
            hi = faces[flat, nd + a]
            out[p, a] = (lo + (hi - lo) * (s + 0.5)) / spacing[a]

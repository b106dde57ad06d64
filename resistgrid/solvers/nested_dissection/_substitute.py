"""Forward and back substitution through the factored fronts, level by
level (the compiled kernels are in ``_frontal``), and the chunks of a
level's nodes per thread."""

from __future__ import annotations

import numpy as np

from ._frontal import backward_chunk, backward_par, forward_chunk, forward_par, scatter

__all__ = ["back_substitute", "balanced_chunks", "boundary_offsets", "forward_substitute",
           "level_chunks"]


def balanced_chunks(weights, workers):
    """Bounds of at most ``workers`` runs of consecutive items with about
    equal total ``weights``."""
    n = len(weights)
    ntask = max(1, min(n, workers))
    if ntask == 1:
        return np.array([0, n], dtype=np.int64)
    work = np.cumsum(np.asarray(weights, dtype=np.float64))
    cuts = np.searchsorted(work, work[-1] * np.arange(1, ntask) / ntask)
    return np.concatenate([[0], cuts, [n]]).astype(np.int64)


def level_chunks(nodes, fsize, workers):
    """Chunk bounds of a level's nodes: about equal work (front size cubed)
    per thread."""
    return balanced_chunks(fsize[nodes].astype(np.float64) ** 3, workers)


def boundary_offsets(nodes, nb):
    """Offsets of each node's boundary contributions in a level's buffer."""
    dptr = np.zeros(nodes.size + 1, np.int64)
    np.cumsum(nb[nodes], out=dptr[1:])
    return dptr


def forward_substitute(levels, ptr, cells, nint, r_store, r_ptr, b, nt):
    """Forward substitution over the levels, leaves first: ``z`` over cells
    (each level's boundary contributions are added to ``b`` on the way)."""
    fsize = np.diff(ptr)
    nb = fsize - nint
    z = np.zeros_like(b)
    for nodes in levels:
        dptr = boundary_offsets(nodes, nb)
        delta = np.empty(dptr[-1])
        fmax = int(fsize[nodes].max())
        chunks = level_chunks(nodes, fsize, nt)
        if chunks.size > 2:
            forward_par(nodes, chunks, ptr, cells, nint, r_store, r_ptr, b, z, delta, dptr,
                        fmax)
        else:
            forward_chunk(nodes, 0, nodes.size, ptr, cells, nint, r_store, r_ptr, b, z, delta,
                          dptr, fmax)
        scatter(nodes, ptr, cells, nint, delta, dptr, b)
    return z


def back_substitute(levels, ptr, cells, nint, r_store, r_ptr, z, nt, *, chol=False):
    """Back substitution over the levels, root first: the solution over cells
    (``chol``: after the fused solve, whose large fronts keep Cholesky factors)."""
    fsize = np.diff(ptr)
    x = np.zeros_like(z)
    for nodes in reversed(levels):
        chunks = level_chunks(nodes, fsize, nt)
        if chunks.size > 2:
            backward_par(nodes, chunks, ptr, cells, nint, r_store, r_ptr, z, x, chol)
        else:
            backward_chunk(nodes, 0, nodes.size, ptr, cells, nint, r_store, r_ptr, z, x, chol)
    return x

"""The grid level: matrix-free on the cell array seen as 3-D, and its
coarsening by 2 x 2 x 2 blocks (into a grid, or by connectivity into a graph)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ...connectivity._kernels import grid3
from ...connectivity._pairs import axis_slice
from ...network import Network
from . import _kernels as K
from ._diagonal import add_walls
from ._graph_level import GraphLevel, red_first

__all__ = ["PAR_MIN", "GridLevel", "crop_box", "row_spans", "runs_threaded"]

#: Grid levels with fewer cells than this are swept on one thread: below it
#: the threads' start-up costs more than half a sweep saves.
PAR_MIN = 32_768


def runs_threaded(workers: int, n: int) -> bool:
    """Whether a level of ``n`` cells runs its kernels on ``workers`` threads
    (at least ``PAR_MIN`` cells)."""
    return workers > 1 and n >= PAR_MIN


def block_sum(arr: np.ndarray, axes) -> np.ndarray:
    """Sums over pairs of neighbouring entries (2-blocks) along ``axes`` (3-D)."""
    axes = set(axes)
    return K.block_sum(np.ascontiguousarray(arr), 0 in axes, 1 in axes, 2 in axes)


def row_spans(unknown: np.ndarray) -> np.ndarray:
    """``[i, j] = lo, hi``: the first unknown of row ``(i, j)`` of a 3-D mask
    along its last axis and one past the last; ``0, 0`` where it has none.

    Examples
    --------
    >>> m = np.zeros((1, 2, 6), bool)
    >>> m[0, 0, 2] = m[0, 0, 4] = True
    >>> row_spans(m).tolist()
    [[[2, 5], [0, 0]]]
    """
    n2 = unknown.shape[2]
    some = unknown.any(axis=2)
    span = np.zeros(unknown.shape[:2] + (2,), dtype=np.int64)
    span[..., 0] = np.where(some, np.argmax(unknown, axis=2), 0)
    span[..., 1] = np.where(some, n2 - np.argmax(unknown[:, :, ::-1], axis=2), 0)
    return span


def crop_box(unknown: np.ndarray, per, offset=(0, 0, 0), shape=None) -> tuple:
    """The box of :meth:`GridLevel.cropped`: the smallest one that holds every
    unknown and its neighbours (periodic axes whole), or every cell where
    that is not at least 10 % smaller.  ``unknown`` may be a box of a grid
    of ``shape`` starting at ``offset`` (and holding all its unknowns)."""
    shape = unknown.shape if shape is None else shape
    box = []
    for a3, (n, p) in enumerate(zip(shape, per)):
        hit = np.flatnonzero(unknown.any(axis=tuple(b for b in range(3) if b != a3)))
        if p or hit.size == 0:
            box.append(slice(0, n))
        else:
            o = offset[a3]
            box.append(slice(max(int(hit[0]) + o - 1, 0), min(int(hit[-1]) + o + 2, n)))
    if np.prod([s.stop - s.start for s in box]) > 0.9 * np.prod(shape):
        return tuple(slice(0, n) for n in shape)
    return tuple(box)


class GridLevel:
    """A level on the cell array viewed as 3-D, matrix-free.

    ``g`` are the per-axis pair conductances (on the finest level the
    network's own, which include the pairs to fixed nodes: those cells are
    not unknowns and stay 0), ``d`` the diagonal, ``leak`` each unknown's
    conductance to the fixed nodes, ``unknown`` the cells solved for.
    """

    def __init__(self, g, per, unknown, d, leak, w=None):
        self.g = tuple(g)
        self.per = tuple(per)
        self.unknown = unknown
        self.shape3 = unknown.shape
        self.d = d
        self.leak = leak
        if w is None:
            w = np.zeros(self.shape3)
            np.divide(1.0, d, out=w, where=d > 0)
        self.w = w
        # red-black is a proper colouring unless a periodic axis has odd length
        self.colour = -1 if any(p and n % 2 for p, n in zip(self.per, self.shape3)) else 0
        self._agg = None
        self._span = None
        #: ``(v_fixed, shift, b)``: the right-hand side of the unknowns
        #: ``phi - shift`` last computed on this level, for the network whose
        #: fixed voltages are that very array (read only).
        self.rhs = None
        self.n = int(np.prod(self.shape3))
        self.n_unknowns = int(np.count_nonzero(unknown))
        self._cuts: dict[int, np.ndarray | None] = {}
        #: Where this level's cells sit in the network's cell array seen as
        #: 3-D (a box of it for a cropped finest level).
        self.box = tuple(slice(0, n) for n in self.shape3)

    @property
    def span(self) -> np.ndarray:
        """Per row of the box (``[i, j]``): the first unknown along the last
        axis and one past the last (``0, 0`` for a row without one), which
        bound the sweeps' visits."""
        if self._span is None:
            self._span = row_spans(self.unknown)
        return self._span

    @property
    def agg(self) -> np.ndarray:
        """Each cell's aggregate on the next level (-1: none), written when
        that level is built."""
        if self._agg is None:
            self._agg = np.full(self.shape3, -1, dtype=np.int32)
        return self._agg

    def cuts(self, workers: int) -> np.ndarray | None:
        """Chunk bounds of the slabs for ``workers`` threads, or None where the
        level is swept on one: a single worker, a small level, too few slabs,
        or red-black not a proper colouring."""
        if not runs_threaded(workers, self.n):
            return None
        if workers not in self._cuts:
            planes = self.shape3[0] > 1
            m = self.shape3[0] if planes else self.shape3[1]
            nt = min(workers, m // 8)
            cuts = None
            if nt > 1 and self.colour == 0:
                cuts = np.array([(m * c // nt) // 2 * 2 for c in range(nt)] + [m],
                                dtype=np.int64)
            self._cuts[workers] = cuts
        return self._cuts[workers]

    @classmethod
    def from_network(cls, net: Network) -> GridLevel:
        shape3, per, gs = grid3(net.shape, net.periodic, net.g)
        unknown = np.ascontiguousarray(net.unknown).reshape(shape3)
        d = np.empty(shape3)
        leak = np.empty(shape3)
        K.grid_setup(unknown, *gs, *per, d, leak)
        add_walls(net, d.reshape(net.shape), leak.reshape(net.shape))
        return cls(gs, per, unknown, d, leak)

    def cropped(self) -> GridLevel:
        """This level on the smallest box that holds every unknown and its
        neighbours (whole periodic axes), or itself where that box is not
        at least 10 % smaller.  The cells cut away are not unknowns and hold
        no conductance to any: a map's margins of unknown space, say."""
        box = crop_box(self.unknown, self.per)
        if box == tuple(slice(0, n) for n in self.shape3):
            return self
        g = []
        for a3, ga in enumerate(self.g):
            cut = list(box)
            if not self.per[a3]:  # pairs i <-> i + 1 of the box's cells
                cut[a3] = slice(box[a3].start, max(box[a3].stop - 1, box[a3].start))
            g.append(np.ascontiguousarray(ga[tuple(cut)]))
        level = GridLevel(g, self.per, np.ascontiguousarray(self.unknown[box]),
                          np.ascontiguousarray(self.d[box]), np.ascontiguousarray(self.leak[box]))
        level.box = box
        return level

    def _unknown_pairs(self, a3: int) -> np.ndarray:
        """Pair conductances along axis ``a3`` where both cells are unknowns."""
        unk = self.unknown
        n = self.shape3[a3]
        if self.per[a3]:
            both = unk & np.roll(unk, -1, axis=a3)
        else:
            both = unk[axis_slice(3, a3, slice(0, n - 1))] & unk[axis_slice(3, a3, slice(1, n))]
        return np.where(both, self.g[a3], 0.0)

    def open_edges(self) -> bool:
        """Whether some unknown has an open (0) edge to a neighbour: an obstacle
        under Neumann walls, or a cut in custom conductances."""
        return bool(K.grid_open_edges(self.unknown, *self.g, *self.per))

    def coarsen_blocks(self) -> GridLevel:
        """The Galerkin coarse grid of aggregation by 2 x 2 x 2 blocks (every
        unknown of a block in one aggregate): block sums of the conductances
        crossing block faces and of the leaks."""
        mshape = tuple((n + 1) // 2 for n in self.shape3)
        per_c = [p and m > 1 for p, m in zip(self.per, mshape)]
        g_c = []
        for a3 in range(3):
            ps = list(mshape)
            m = mshape[a3]
            ps[a3] = 0 if m < 2 else (m if per_c[a3] else m - 1)
            g_c.append(np.zeros(ps))
        unknown_c = np.zeros(mshape, dtype=bool)
        leak_c = np.zeros(mshape)
        K.coarsen_blocks(self.unknown, *self.g, *self.per, self.leak, self.agg, *g_c,
                         unknown_c, leak_c)
        d_c = np.empty(mshape)
        inner = np.empty(mshape)
        K.grid_setup(unknown_c, *g_c, *per_c, d_c, inner)
        d_c += leak_c
        d_c[~unknown_c] = 0.0
        return GridLevel(g_c, per_c, unknown_c, d_c, leak_c)

    def coarsen(self) -> GraphLevel | None:
        """Aggregate by 2 x 2 x 2 blocks *and connectivity*; the Galerkin coarse
        graph.  None when no block splits (then :meth:`coarsen_blocks` is the
        same partition, and faster)."""
        nc, blocks = K.block_aggregate(self.unknown, *self.g, *self.per, self.agg,
                                       self.n_unknowns)
        if nc == int(np.count_nonzero(block_sum(self.unknown.view(np.uint8), range(3)))):
            return None
        mshape = tuple((n + 1) // 2 for n in self.shape3)
        coords = np.stack(np.unravel_index(blocks, mshape), axis=1).astype(np.int64)
        perm = red_first(coords)
        inv = np.empty_like(perm)
        inv[perm] = np.arange(nc, dtype=np.int32)
        coords = coords[inv]
        flat = self.agg.reshape(-1)
        m = flat >= 0
        flat[m] = perm[flat[m]]
        # conducting pairs between two aggregates are exactly those crossing a block face
        ea, eb, eg = [], [], []
        for a3, ga in enumerate(self.g):
            n = self.shape3[a3]
            if n < 2 or (n == 2 and self.per[a3]):
                continue
            lo = axis_slice(3, a3, slice(1, n - 1, 2))
            hi = axis_slice(3, a3, slice(2, n, 2))
            pairs = [(self.agg[lo], self.agg[hi], ga[lo])]
            if self.per[a3]:  # the wrap pair, from the last cell to the first
                last = axis_slice(3, a3, slice(n - 1, n))
                first = axis_slice(3, a3, slice(0, 1))
                pairs.append((self.agg[last], self.agg[first], ga[last]))
            for al, ah, gp in pairs:
                m = (gp > 0) & (al >= 0) & (ah >= 0) & (al != ah)
                ea.append(al[m])
                eb.append(ah[m])
                eg.append(gp[m])
        indptr, indices, data = K.edges_to_csr(np.concatenate(ea), np.concatenate(eb),
                                               np.concatenate(eg), nc)
        leak_c = K.aggregate_sum(self.agg.reshape(-1), self.leak.reshape(-1), nc)
        return GraphLevel(indptr, indices, data, leak_c, coords)

    def matrix(self) -> sp.csr_matrix:
        """The level's matrix on its unknowns (small levels only)."""
        idx = np.full(self.shape3, -1, dtype=np.int64)
        idx[self.unknown] = np.arange(self.n_unknowns)
        rows, cols, vals = [], [], []
        for a3 in range(3):
            n = self.shape3[a3]
            if n < 2:
                continue
            c = self._unknown_pairs(a3)
            if self.per[a3]:
                lo, hi = idx, np.roll(idx, -1, axis=a3)
            else:
                lo = idx[axis_slice(3, a3, slice(0, n - 1))]
                hi = idx[axis_slice(3, a3, slice(1, n))]
            m = c > 0
            rows += [lo[m], hi[m]]
            cols += [hi[m], lo[m]]
            vals += [-c[m], -c[m]]
        rows.append(np.arange(self.n_unknowns))
        cols.append(np.arange(self.n_unknowns))
        vals.append(self.d[self.unknown])
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(self.n_unknowns,) * 2)

    def vec(self) -> np.ndarray:
        return np.zeros(self.shape3)

    def apply(self, p, q, workers: int = 1) -> float:
        if runs_threaded(workers, self.n):
            return K.grid_apply_par(p, q, self.d, *self.g, *self.per, self.span, workers)
        return K.grid_apply(p, q, self.d, *self.g, *self.per, self.span)

    def sweep(self, x, b, forward: bool) -> None:
        """One forward sweep, or its reverse (the fused kernels without transfers)."""
        if forward:
            self.sweep_restrict(x, b, np.zeros(max(self.n, 1)))
        else:
            self.prolong_sweep(x, b, np.zeros(max(self.n, 1)), 0.0)

    def sweep_restrict(self, x, b, rc, zero=False, workers: int = 1) -> None:
        """A forward sweep (from ``x = 0`` if ``zero``), then ``rc = P^T (b - A x)``."""
        cuts = self.cuts(workers)
        if cuts is not None:
            K.grid_sweep_restrict_par(x, b, self.w, self.d, *self.g, *self.per, self.span, self.agg,
                                      rc.reshape(-1), zero, cuts)
            return
        K.grid_sweep_restrict(x, b, self.w, self.d, *self.g, *self.per, self.span, self.agg,
                              rc.reshape(-1), self.colour, zero)

    def prolong_sweep(self, x, b, ec, alpha, workers: int = 1) -> float:
        """``x += alpha P ec`` and a backward sweep; returns ``b . x``."""
        cuts = self.cuts(workers)
        if cuts is not None:
            return K.grid_prolong_sweep_par(x, b, self.w, *self.g, *self.per, self.span, self.agg,
                                            ec.reshape(-1), alpha, cuts)
        return K.grid_prolong_sweep(x, b, self.w, *self.g, *self.per, self.span, self.agg,
                                    ec.reshape(-1), alpha, self.colour)


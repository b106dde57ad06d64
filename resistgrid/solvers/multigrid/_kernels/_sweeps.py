"""The grid level's smoothing sweeps (numba): red-black Gauss-Seidel with the
residual's restriction and the coarse correction's prolongation fused in, on
one thread and on several.

The sweep is *fused*: it updates the red cells of plane (or row) ``s`` and
then the black cells of plane ``s - 1``, so each array streams through the
cache once per sweep; the residual and its restriction ride along two
planes behind, and the prolongation two planes ahead of the backward sweep.
The stencil is written out inside each loop (numba would otherwise pay a
call with reference counting per cell), the end cells of a row included:
one inlined helper for those made the 1024^2 solve about 10 % slower.

Each row is visited only over its span of unknowns (``span[i, j]``: the
first unknown and one past the last), so a level whose unknowns fill part
of its box -- the cells a level of ``solve_robust`` leaves, a shell far from
the goal -- sweeps about its unknowns, not its box; the iterate is the same.

The ``*_par`` kernels run the same updates on several threads (numba
``prange`` over chunks of slabs), for the grid levels large enough to pay
for starting them.

The slabs (planes, or rows of a 2-D grid) are cut into chunks at even
indices, so that no 2 x 2 x 2 aggregate straddles two chunks.  Red-black is a
proper colouring here (the callers check), so a forward sweep is "every red
cell from the old black values, then every black cell from the new red
ones" whatever the order inside a colour: the threaded sweeps give the same
iterate as the single-threaded ones.  The cells next to a cut are done
before the chunks start (the red cells of the two slabs beside it, for the
forward sweep; the black ones for the backward sweep) and their residuals
after the chunks end, so no chunk reads a value that another is writing.
A periodic slab axis (``wrap``) has one more cut, between the last slab and
the first.

The row kernels and the passes that call them live in this one file: numba's
cache (``cache=True``) is invalidated by a change of a kernel's own source
file only, not of the files of the kernels it calls.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..._jit import JIT, PARALLEL

__all__ = [
    "grid_prolong_sweep",
    "grid_prolong_sweep_par",
    "grid_sweep_restrict",
    "grid_sweep_restrict_par",
    "prolong_rows",
    "relax_rows",
    "residual_rows",
    "slab",
    "zero_rows",
]


@njit(**JIT)
def relax_rows(x, b, w, g0, g1, g2, p0, p1, p2, span, i, j_lo, j_hi, c, rev):
    """Gauss-Seidel update of the colour-``c`` cells ((i + j + k) % 2 == c) of
    rows ``j_lo .. j_hi - 1`` of plane ``i``, in order or in exact reverse order;
    returns the sum of ``b x`` over the updated cells.  Only the cells of a
    row's span (``span[i, j] = lo, hi``: ``lo <= k < hi``) are visited; the
    level has no unknown outside it, and there an update would write 0 again.

    The two ends of a row take every boundary case (periodic wrap); the cells
    between them run a branch-free loop.  Those are two apart, so none reads
    another's update and their loop runs forward in both directions.
    """
    n0, n1, n2 = x.shape
    dot = 0.0
    for t in range(j_hi - j_lo):
        j = j_hi - 1 - t if rev else j_lo + t
        ip = i + 1 if i + 1 < n0 else (0 if p0 else -1)
        im = i - 1 if i > 0 else (n0 - 1 if p0 else -1)
        jp = j + 1 if j + 1 < n1 else (0 if p1 else -1)
        jm = j - 1 if j > 0 else (n1 - 1 if p1 else -1)
        kind = 2
        if jp >= 0 and jm >= 0:
            kind = 0 if ip < 0 and im < 0 else (1 if ip >= 0 and im >= 0 else 2)
        # the colour's first and last cells in the row's span of unknowns
        # (clamped: an index the compiler knows is >= 0 needs no wrap-around
        # check, and the loops below run at the speed of constant bounds)
        k0 = max(span[i, j, 0], 0)
        k0 += (i + j + c + k0) & 1
        klast = min(span[i, j, 1], n2) - 1
        klast -= (i + j + c + klast) & 1
        if klast < k0:
            continue
        first = k0 == 0
        last = klast == n2 - 1 and klast > 0
        k_first = k0 + 2 if first else k0
        k_end = klast - 2 if last else klast
        cnt = (k_end - k_first) // 2 + 1 if k_end >= k_first else 0
        pre = -1
        post = -1
        if rev:
            pre = klast if last else -1
            post = 0 if first else -1
        else:
            pre = 0 if first else -1
            post = klast if last else -1
        if pre >= 0:
            k = pre
            s = b[i, j, k]
            if k + 1 < n2:
                s += g2[i, j, k] * x[i, j, k + 1]
            elif p2:
                s += g2[i, j, k] * x[i, j, 0]
            if k > 0:
                s += g2[i, j, k - 1] * x[i, j, k - 1]
            elif p2:
                s += g2[i, j, n2 - 1] * x[i, j, n2 - 1]
            if jp >= 0:
                s += g1[i, j, k] * x[i, jp, k]
            if jm >= 0:
                s += g1[i, jm, k] * x[i, jm, k]
            if ip >= 0:
                s += g0[i, j, k] * x[ip, j, k]
            if im >= 0:
                s += g0[im, j, k] * x[im, j, k]
            v = w[i, j, k] * s
            x[i, j, k] = v
            dot += b[i, j, k] * v
        if kind == 0:
            for u in range(cnt):
                k = k_first + 2 * u
                v = w[i, j, k] * (
                    b[i, j, k] + g2[i, j, k] * x[i, j, k + 1] + g2[i, j, k - 1] * x[i, j, k - 1]
                    + g1[i, j, k] * x[i, jp, k] + g1[i, jm, k] * x[i, jm, k])
                x[i, j, k] = v
                dot += b[i, j, k] * v
        elif kind == 1:
            for u in range(cnt):
                k = k_first + 2 * u
                v = w[i, j, k] * (
                    b[i, j, k] + g2[i, j, k] * x[i, j, k + 1] + g2[i, j, k - 1] * x[i, j, k - 1]
                    + g1[i, j, k] * x[i, jp, k] + g1[i, jm, k] * x[i, jm, k]
                    + g0[i, j, k] * x[ip, j, k] + g0[im, j, k] * x[im, j, k])
                x[i, j, k] = v
                dot += b[i, j, k] * v
        else:
            for u in range(cnt):
                k = k_first + 2 * u
                s = b[i, j, k]
                s += g2[i, j, k] * x[i, j, k + 1]
                s += g2[i, j, k - 1] * x[i, j, k - 1]
                if jp >= 0:
                    s += g1[i, j, k] * x[i, jp, k]
                if jm >= 0:
                    s += g1[i, jm, k] * x[i, jm, k]
                if ip >= 0:
                    s += g0[i, j, k] * x[ip, j, k]
                if im >= 0:
                    s += g0[im, j, k] * x[im, j, k]
                v = w[i, j, k] * s
                x[i, j, k] = v
                dot += b[i, j, k] * v
        if post >= 0:
            k = post
            s = b[i, j, k]
            if k + 1 < n2:
                s += g2[i, j, k] * x[i, j, k + 1]
            elif p2:
                s += g2[i, j, k] * x[i, j, 0]
            if k > 0:
                s += g2[i, j, k - 1] * x[i, j, k - 1]
            elif p2:
                s += g2[i, j, n2 - 1] * x[i, j, n2 - 1]
            if jp >= 0:
                s += g1[i, j, k] * x[i, jp, k]
            if jm >= 0:
                s += g1[i, jm, k] * x[i, jm, k]
            if ip >= 0:
                s += g0[i, j, k] * x[ip, j, k]
            if im >= 0:
                s += g0[im, j, k] * x[im, j, k]
            v = w[i, j, k] * s
            x[i, j, k] = v
            dot += b[i, j, k] * v
    return dot


@njit(**JIT)
def residual_rows(x, b, d, g0, g1, g2, p0, p1, p2, span, i, j_lo, j_hi, colour, agg, rc):
    """``rc[agg] += b - A x`` over the colour-``colour`` cells of rows
    ``j_lo .. j_hi - 1`` of plane ``i`` (in each row's span)."""
    n0, n1, n2 = x.shape
    for j in range(j_lo, j_hi):
        ip = i + 1 if i + 1 < n0 else (0 if p0 else -1)
        im = i - 1 if i > 0 else (n0 - 1 if p0 else -1)
        jp = j + 1 if j + 1 < n1 else (0 if p1 else -1)
        jm = j - 1 if j > 0 else (n1 - 1 if p1 else -1)
        kind = 2
        if jp >= 0 and jm >= 0:
            kind = 0 if ip < 0 and im < 0 else (1 if ip >= 0 and im >= 0 else 2)
        k0 = max(span[i, j, 0], 0)  # clamped, as in relax_rows
        k0 += (i + j + colour + k0) & 1
        klast = min(span[i, j, 1], n2) - 1
        klast -= (i + j + colour + klast) & 1
        if klast < k0:
            continue
        first = k0 == 0
        last = klast == n2 - 1 and klast > 0
        k_first = k0 + 2 if first else k0
        k_end = klast - 2 if last else klast
        cnt = (k_end - k_first) // 2 + 1 if k_end >= k_first else 0
        pre = 0 if first else -1
        post = klast if last else -1
        if pre >= 0:
            k = pre
            s = float(b[i, j, k]) - float(d[i, j, k]) * float(x[i, j, k])
            if k + 1 < n2:
                s += float(g2[i, j, k]) * float(x[i, j, k + 1])
            elif p2:
                s += float(g2[i, j, k]) * float(x[i, j, 0])
            if k > 0:
                s += float(g2[i, j, k - 1]) * float(x[i, j, k - 1])
            elif p2:
                s += float(g2[i, j, n2 - 1]) * float(x[i, j, n2 - 1])
            if jp >= 0:
                s += float(g1[i, j, k]) * float(x[i, jp, k])
            if jm >= 0:
                s += float(g1[i, jm, k]) * float(x[i, jm, k])
            if ip >= 0:
                s += float(g0[i, j, k]) * float(x[ip, j, k])
            if im >= 0:
                s += float(g0[im, j, k]) * float(x[im, j, k])
            a = agg[i, j, k]
            if a >= 0:
                rc[a] += s
        if kind == 0:
            for u in range(cnt):
                k = k_first + 2 * u
                s = float(b[i, j, k]) - float(d[i, j, k]) * float(x[i, j, k])
                s += (float(g2[i, j, k]) * float(x[i, j, k + 1])
                    + float(g2[i, j, k - 1]) * float(x[i, j, k - 1])
                    + float(g1[i, j, k]) * float(x[i, jp, k])
                    + float(g1[i, jm, k]) * float(x[i, jm, k]))
                a = agg[i, j, k]
                if a >= 0:
                    rc[a] += s
        elif kind == 1:
            for u in range(cnt):
                k = k_first + 2 * u
                s = float(b[i, j, k]) - float(d[i, j, k]) * float(x[i, j, k])
                s += (float(g2[i, j, k]) * float(x[i, j, k + 1])
                    + float(g2[i, j, k - 1]) * float(x[i, j, k - 1])
                    + float(g1[i, j, k]) * float(x[i, jp, k])
                    + float(g1[i, jm, k]) * float(x[i, jm, k])
                    + float(g0[i, j, k]) * float(x[ip, j, k])
                    + float(g0[im, j, k]) * float(x[im, j, k]))
                a = agg[i, j, k]
                if a >= 0:
                    rc[a] += s
        else:
            for u in range(cnt):
                k = k_first + 2 * u
                s = float(b[i, j, k]) - float(d[i, j, k]) * float(x[i, j, k])
                s += float(g2[i, j, k]) * float(x[i, j, k + 1])
                s += float(g2[i, j, k - 1]) * float(x[i, j, k - 1])
                if jp >= 0:
                    s += float(g1[i, j, k]) * float(x[i, jp, k])
                if jm >= 0:
                    s += float(g1[i, jm, k]) * float(x[i, jm, k])
                if ip >= 0:
                    s += float(g0[i, j, k]) * float(x[ip, j, k])
                if im >= 0:
                    s += float(g0[im, j, k]) * float(x[im, j, k])
                a = agg[i, j, k]
                if a >= 0:
                    rc[a] += s
        if post >= 0:
            k = post
            s = float(b[i, j, k]) - float(d[i, j, k]) * float(x[i, j, k])
            if k + 1 < n2:
                s += float(g2[i, j, k]) * float(x[i, j, k + 1])
            elif p2:
                s += float(g2[i, j, k]) * float(x[i, j, 0])
            if k > 0:
                s += float(g2[i, j, k - 1]) * float(x[i, j, k - 1])
            elif p2:
                s += float(g2[i, j, n2 - 1]) * float(x[i, j, n2 - 1])
            if jp >= 0:
                s += float(g1[i, j, k]) * float(x[i, jp, k])
            if jm >= 0:
                s += float(g1[i, jm, k]) * float(x[i, jm, k])
            if ip >= 0:
                s += float(g0[i, j, k]) * float(x[ip, j, k])
            if im >= 0:
                s += float(g0[im, j, k]) * float(x[im, j, k])
            a = agg[i, j, k]
            if a >= 0:
                rc[a] += s


@njit(**JIT)
def prolong_rows(x, agg, ec, alpha, span, i, j_lo, j_hi, colour):
    """``x += alpha ec[agg]`` over the rows where ``agg >= 0`` (branch-free): every
    cell (``colour < 0``) or the cells of one colour, in each row's span."""
    step = 1 if colour < 0 else 2
    for j in range(j_lo, j_hi):
        k0 = max(span[i, j, 0], 0)  # clamped, as in relax_rows
        if colour >= 0:
            k0 += (i + j + colour + k0) & 1
        for u in range((min(span[i, j, 1], x.shape[2]) - k0 + step - 1) // step):
            k = k0 + step * u
            a = agg[i, j, k]
            x[i, j, k] += (alpha * (a >= 0)) * ec[max(a, 0)]


@njit(**JIT)
def zero_rows(x, i, j_lo, j_hi):
    for j in range(j_lo, j_hi):
        for k in range(x.shape[2]):
            x[i, j, k] = 0.0


@njit(inline="always", **JIT)
def slab(t, planes, n1):
    """Plane ``t`` (when lagging along axis 0) or row ``t`` of plane 0."""
    if planes:
        return t, 0, n1
    return 0, t, t + 1


@njit(**JIT)
def grid_sweep_restrict(x, b, w, d, g0, g1, g2, p0, p1, p2, span, agg, rc, colour, zero):
    """A forward sweep, then ``rc = P^T (b - A x)``, in one pass.

    The residual of plane (row) ``t`` is taken once planes ``t - 1 .. t + 1``
    are final: two steps behind the sweep, and at the end for plane 0 of a
    periodic axis (whose neighbour is the last plane).  With ``colour=0``
    only the red cells' residuals are summed: when red-black is a proper
    colouring the black cells, updated last from final red values, have
    none.  ``colour=-1`` sums every cell.  ``zero``: start from ``x = 0``,
    clearing each plane just before the sweep first reads it.

    With ``colour=0`` and a periodic slab axis the red cells of the last
    plane go first, so that the black cells of plane 0 read their new
    values: every red cell is updated before any black neighbour, as
    without the wrap (and as in :func:`grid_sweep_restrict_par`).
    """
    n0, n1 = x.shape[0], x.shape[1]
    planes = n0 > 1
    m = n0 if planes else n1
    wrap = p0 if planes else p1
    first = wrap and colour == 0  # the last plane's red cells first
    rc[:] = 0.0
    if zero:
        for t in (0, 1, m - 2, m - 1):
            if 0 <= t < m:
                i, jl, jh = slab(t, planes, n1)
                zero_rows(x, i, jl, jh)
    if first:
        i, jl, jh = slab(m - 1, planes, n1)
        relax_rows(x, b, w, g0, g1, g2, p0, p1, p2, span, i, jl, jh, 0, False)
    for s in range(m + 3):
        if zero and 2 <= s + 1 < m - 2:
            i, jl, jh = slab(s + 1, planes, n1)
            zero_rows(x, i, jl, jh)
        for c in range(2):
            t = s - c
            if s <= m and 0 <= t < m and not (first and c == 0 and t == m - 1):
                i, jl, jh = slab(t, planes, n1)
                relax_rows(x, b, w, g0, g1, g2, p0, p1, p2, span, i, jl, jh, c, False)
        # which plane's residual is due now
        if s <= m:
            t = s - 2 if s >= 2 and not (wrap and s == 2) else -1
        elif s == m + 1:
            t = m - 1
        else:
            t = 0 if wrap and m > 1 else -1
        if t < 0:
            continue
        i, jl, jh = slab(t, planes, n1)
        for col in range(2 if colour < 0 else 1):
            residual_rows(x, b, d, g0, g1, g2, p0, p1, p2, span, i, jl, jh, col, agg, rc)


@njit(**JIT)
def grid_prolong_sweep(x, b, w, g0, g1, g2, p0, p1, p2, span, agg, ec, alpha, colour):
    """``x += alpha P ec``, then a backward sweep, in one pass; returns ``b . x``.

    The prolongation runs two planes ahead of the sweep (plane 0 of a
    periodic axis first).  With ``colour=0`` (red-black a proper colouring)
    only the red cells are corrected: the backward sweep overwrites every
    black cell before any red update reads it.  ``b . x`` is summed as each
    cell takes its final value.  The sweep is the exact reverse of
    :func:`grid_sweep_restrict`'s (the last plane's red cells last, on a
    periodic slab axis with ``colour=0``).
    """
    n0, n1 = x.shape[0], x.shape[1]
    planes = n0 > 1
    m = n0 if planes else n1
    wrap = p0 if planes else p1
    last = wrap and colour == 0
    for t in range(m - 1, max(m - 3, -1), -1):
        i, jl, jh = slab(t, planes, n1)
        prolong_rows(x, agg, ec, alpha, span, i, jl, jh, colour)
    if wrap and m > 2:
        i, jl, jh = slab(0, planes, n1)
        prolong_rows(x, agg, ec, alpha, span, i, jl, jh, colour)
    dot = 0.0
    for s in range(m, -1, -1):
        t = s - 2
        if 0 <= t < m - 2 and not (wrap and t == 0):
            i, jl, jh = slab(t, planes, n1)
            prolong_rows(x, agg, ec, alpha, span, i, jl, jh, colour)
        for c in range(1, -1, -1):
            t = s - c
            if 0 <= t < m and not (last and c == 0 and t == m - 1):
                i, jl, jh = slab(t, planes, n1)
                dot += relax_rows(x, b, w, g0, g1, g2, p0, p1, p2, span, i, jl, jh, c, True)
    if last:
        i, jl, jh = slab(m - 1, planes, n1)
        dot += relax_rows(x, b, w, g0, g1, g2, p0, p1, p2, span, i, jl, jh, 0, True)
    return dot


@njit(**JIT)
def _fwd_chunk(x, b, w, d, g0, g1, g2, p0, p1, p2, span, agg, rc, zero, planes, lo, hi, m, wrap):
    """The forward sweep and red residuals of slabs ``lo .. hi - 1``, less
    what :func:`grid_sweep_restrict_par` does at the cuts."""
    n1 = x.shape[1]
    cut_lo = lo > 0 or wrap
    cut_hi = hi < m or wrap
    if zero and not cut_lo:
        i, jl, jh = slab(lo, planes, n1)
        zero_rows(x, i, jl, jh)
    for s in range(lo, hi + 2):
        t = s + 1
        if zero and t < hi and not (cut_lo and t < lo + 2) and not (cut_hi and t >= hi - 2):
            i, jl, jh = slab(t, planes, n1)
            zero_rows(x, i, jl, jh)
        if s < hi and not (cut_lo and s == lo) and not (cut_hi and s == hi - 1):
            i, jl, jh = slab(s, planes, n1)
            relax_rows(x, b, w, g0, g1, g2, p0, p1, p2, span, i, jl, jh, 0, False)
        t = s - 1
        if lo <= t < hi:
            i, jl, jh = slab(t, planes, n1)
            relax_rows(x, b, w, g0, g1, g2, p0, p1, p2, span, i, jl, jh, 1, False)
        t = s - 2
        if lo <= t < hi and not (cut_lo and t == lo) and not (cut_hi and t == hi - 1):
            i, jl, jh = slab(t, planes, n1)
            residual_rows(x, b, d, g0, g1, g2, p0, p1, p2, span, i, jl, jh, 0, agg, rc)


@njit(**PARALLEL)
def grid_sweep_restrict_par(x, b, w, d, g0, g1, g2, p0, p1, p2, span, agg, rc, zero, cuts):
    """:func:`grid_sweep_restrict` (``colour=0``) on ``cuts.size - 1``
    threads; ``cuts`` are the chunk bounds (even,
    ``0 = cuts[0] < ... < cuts[-1] = m``, at least 4 slabs apart)."""
    n1 = x.shape[1]
    planes = x.shape[0] > 1
    m = x.shape[0] if planes else n1
    wrap = p0 if planes else p1
    nt = cuts.size - 1
    for n in range(rc.size):
        rc[n] = 0.0
    for c in range(0 if wrap else 1, nt):
        cut = cuts[c]
        if zero:
            for t in range(cut - 2, cut + 2):
                i, jl, jh = slab(t % m, planes, n1)
                zero_rows(x, i, jl, jh)
        for t in range(cut - 1, cut + 1):
            i, jl, jh = slab(t % m, planes, n1)
            relax_rows(x, b, w, g0, g1, g2, p0, p1, p2, span, i, jl, jh, 0, False)
    for c in prange(nt):
        _fwd_chunk(x, b, w, d, g0, g1, g2, p0, p1, p2, span, agg, rc, zero, planes,
                   cuts[c], cuts[c + 1], m, wrap)
    for c in range(0 if wrap else 1, nt):
        cut = cuts[c]
        for t in range(cut - 1, cut + 1):
            i, jl, jh = slab(t % m, planes, n1)
            residual_rows(x, b, d, g0, g1, g2, p0, p1, p2, span, i, jl, jh, 0, agg, rc)


@njit(**JIT)
def _bwd_chunk(x, b, w, g0, g1, g2, p0, p1, p2, span, agg, ec, alpha, planes, lo, hi, m, wrap):
    """The prolongation and backward sweep of slabs ``lo .. hi - 1``, less
    what :func:`grid_prolong_sweep_par` does at the cuts; returns ``b . x``
    over the cells it updates."""
    n1 = x.shape[1]
    cut_lo = lo > 0 or wrap
    cut_hi = hi < m or wrap
    if not cut_hi:
        for t in range(hi - 1, hi - 3, -1):
            i, jl, jh = slab(t, planes, n1)
            prolong_rows(x, agg, ec, alpha, span, i, jl, jh, 0)
    dot = 0.0
    for s in range(hi, lo - 1, -1):
        t = s - 2
        if lo <= t < hi - 2 and not (cut_lo and t < lo + 2):
            i, jl, jh = slab(t, planes, n1)
            prolong_rows(x, agg, ec, alpha, span, i, jl, jh, 0)
        t = s - 1
        if lo <= t < hi and not (cut_lo and t == lo) and not (cut_hi and t == hi - 1):
            i, jl, jh = slab(t, planes, n1)
            dot += relax_rows(x, b, w, g0, g1, g2, p0, p1, p2, span, i, jl, jh, 1, True)
        if s < hi:
            i, jl, jh = slab(s, planes, n1)
            dot += relax_rows(x, b, w, g0, g1, g2, p0, p1, p2, span, i, jl, jh, 0, True)
    return dot


@njit(**PARALLEL)
def grid_prolong_sweep_par(x, b, w, g0, g1, g2, p0, p1, p2, span, agg, ec, alpha, cuts):
    """:func:`grid_prolong_sweep` (``colour=0``) on ``cuts.size - 1`` threads
    (``cuts`` as for :func:`grid_sweep_restrict_par`); returns ``b . x``."""
    n1 = x.shape[1]
    planes = x.shape[0] > 1
    m = x.shape[0] if planes else n1
    wrap = p0 if planes else p1
    nt = cuts.size - 1
    dot = 0.0
    for c in range(0 if wrap else 1, nt):
        cut = cuts[c]
        for t in range(cut - 2, cut + 2):
            i, jl, jh = slab(t % m, planes, n1)
            prolong_rows(x, agg, ec, alpha, span, i, jl, jh, 0)
        for t in range(cut, cut - 2, -1):
            i, jl, jh = slab(t % m, planes, n1)
            dot += relax_rows(x, b, w, g0, g1, g2, p0, p1, p2, span, i, jl, jh, 1, True)
    part = np.zeros(nt)
    for c in prange(nt):
        part[c] = _bwd_chunk(x, b, w, g0, g1, g2, p0, p1, p2, span, agg, ec, alpha, planes,
                             cuts[c], cuts[c + 1], m, wrap)
    return dot + part.sum()

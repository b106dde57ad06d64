"""Nested dissection of a 2-D grid Laplacian with dense Schur complements (numba).

The box of unknowns is cut in half, recursively, along its longer side by a
one-cell-wide line (the separator) until the pieces are small.  Each piece's
*front* holds its interior cells (a leaf's cells, or a separator's) followed
by the unknowns just outside it (its boundary, on the separators of its
ancestors).  Bottom-up, a front adds its Kirchhoff couplings and its
children's Schur complements (extend-add), inverts its interior block and
passes the Schur complement on its boundary to its parent: the multifrontal
factorisation of the reduced system in a geometric order, every step a dense
block.  The nodes of one level of the tree are independent, so a level is
factored (and back-substituted) in chunks on several threads.

For the M-matrices of resistor networks every off-diagonal entry of every
front, inverse and Schur complement keeps its sign, so both substitutions
add non-negative terms only: each entry of the solution keeps its relative
precision however small it is (see :func:`resistgrid.solve_robust`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["NDFactor", "factor_network", "goal_depth", "nd_factor", "nd_solve",
           "solve_network_nd"]

_opts = dict(cache=True, nogil=True, boundscheck=False, error_model="numpy")
_popts = dict(_opts, parallel=True)

#: Fronts larger than this use LAPACK and BLAS; smaller ones compiled loops.
_BLAS_FRONT = 64


@njit(inline="always", **_opts)
def _fewest(csum, a, b, p, q):
    """The offset ``m`` of the column ``b + m`` of the box (rows ``a`` to
    ``a + p``, ``q`` columns) with the fewest unknowns, within an eighth of
    ``q`` from the middle (nearest the middle on ties); ``csum[i, j]``
    counts the unknowns of column ``j`` in rows ``< i``."""
    r = q // 8
    mid = (q - 1) // 2
    best, best_n = mid, csum[a + p, b + mid] - csum[a, b + mid]
    for m in range(max(1, mid - r), min(q - 2, mid + r) + 1):
        c = csum[a + p, b + m] - csum[a, b + m]
        if c < best_n or (c == best_n and abs(m - mid) < abs(best - mid)):
            best, best_n = m, c
    return best


@njit(**_opts)
def _tree(h, w, leaf, colsum, rowsum_t):
    """Recursive bisection of an ``h`` x ``w`` box; returns node arrays in
    pre-order (a parent before its children).

    A box is cut across its longer side by the line, within an eighth of
    the side from the middle, that holds the fewest unknowns, so walls
    become separators (``colsum``: the column counts of :func:`_fewest`;
    ``rowsum_t``: the same for the transposed mask)."""
    cap = h * w + 1  # every node owns at least one cell
    y0 = np.empty(cap, np.int64)
    x0 = np.empty(cap, np.int64)
    hy = np.empty(cap, np.int64)
    hx = np.empty(cap, np.int64)
    axis = np.empty(cap, np.int64)   # -1 leaf, 0 a row separator, 1 a column separator
    cut = np.empty(cap, np.int64)    # separator offset inside the box
    kids = np.full((cap, 2), -1, np.int64)
    depth = np.empty(cap, np.int64)
    y0[0], x0[0], hy[0], hx[0], depth[0] = 0, 0, h, w, 0
    n = 1
    stack = np.empty(cap, np.int64)
    stack[0] = 0
    top = 1
    while top:
        top -= 1
        k = stack[top]
        a, b, p, q = y0[k], x0[k], hy[k], hx[k]
        if p * q <= leaf or (p < 3 and q < 3):
            axis[k] = -1
            cut[k] = -1
            continue
        if q >= p:
            m = _fewest(colsum, a, b, p, q)
            axis[k], cut[k] = 1, m
            boxes = ((a, b, p, m), (a, b + m + 1, p, q - m - 1))
        else:
            m = _fewest(rowsum_t, b, a, q, p)
            axis[k], cut[k] = 0, m
            boxes = ((a, b, m, q), (a + m + 1, b, p - m - 1, q))
        for s in range(2):
            by, bx, bh, bw = boxes[s]
            if bh <= 0 or bw <= 0:
                continue
            y0[n], x0[n], hy[n], hx[n], depth[n] = by, bx, bh, bw, depth[k] + 1
            kids[k, s] = n
            stack[top] = n
            top += 1
            n += 1
    return y0[:n], x0[:n], hy[:n], hx[:n], axis[:n], cut[:n], kids[:n], depth[:n]


@njit(**_opts)
def _front_of(unk, a, b, p, q, axis, cut, out, start, write):
    """Count (and with ``write`` store at ``out[start:]``) a node's front
    cells: its interior, then the unknowns on the row above, the row below,
    the column to the left and the column to the right of its box."""
    h, w = unk.shape
    # the interior: the whole box of a leaf, the separator's column or row
    ia, ja, ip, iq = a, b, p, q
    if axis == 1:
        ja, iq = b + cut, 1
    elif axis == 0:
        ia, ip = a + cut, 1
    c = 0
    for i in range(ia, ia + ip):
        for j in range(ja, ja + iq):
            if unk[i, j]:
                if write:
                    out[start + c] = i * w + j
                c += 1
    ni = c
    for side in range(4):
        if side == 0:
            ok, fix, lo, hi, col = a > 0, a - 1, b, b + q, False
        elif side == 1:
            ok, fix, lo, hi, col = a + p < h, a + p, b, b + q, False
        elif side == 2:
            ok, fix, lo, hi, col = b > 0, b - 1, a, a + p, True
        else:
            ok, fix, lo, hi, col = b + q < w, b + q, a, a + p, True
        if not ok:
            continue
        for t in range(lo, hi):
            yy = t if col else fix
            xx = fix if col else t
            if unk[yy, xx]:
                if write:
                    out[start + c] = yy * w + xx
                c += 1
    return ni, c


@njit(**_opts)
def _fronts(unk, y0, x0, hy, hx, axis, cut):
    """Front cells of every node (flat cell indices, interior first) and the
    interior sizes."""
    n = y0.size
    ptr = np.zeros(n + 1, np.int64)
    nint = np.zeros(n, np.int64)
    dummy = np.empty(0, np.int64)
    for k in range(n):
        ni, c = _front_of(unk, y0[k], x0[k], hy[k], hx[k], axis[k], cut[k], dummy, 0, False)
        nint[k] = ni
        ptr[k + 1] = ptr[k] + c
    cells = np.empty(ptr[n], np.int64)
    for k in range(n):
        _front_of(unk, y0[k], x0[k], hy[k], hx[k], axis[k], cut[k], cells, ptr[k], True)
    return ptr, cells, nint


@njit(**_opts)
def _links(unk, diag, gx, gy, ptr, cells, nint, kids):
    """Per node: its Kirchhoff entries (front positions and values) and the
    positions of each child's boundary cells in its front."""
    h, w = unk.shape
    n = nint.size
    pos = np.full(h * w, -1, np.int64)
    # entry counts: diagonal + up to 4 neighbours per interior cell
    eptr = np.zeros(n + 1, np.int64)
    for k in range(n):
        eptr[k + 1] = eptr[k] + 5 * nint[k]
    er = np.empty(eptr[n], np.int64)
    ec = np.empty(eptr[n], np.int64)
    ev = np.empty(eptr[n])
    ecount = np.zeros(n, np.int64)
    mptr = np.zeros(n + 1, np.int64)
    for k in range(n):
        m = 0
        for s in range(2):
            c = kids[k, s]
            if c >= 0:
                m += ptr[c + 1] - ptr[c] - nint[c]
        mptr[k + 1] = mptr[k] + m
    maps = np.empty(mptr[n], np.int64)
    for k in range(n):
        f0 = ptr[k]
        f = ptr[k + 1] - f0
        for t in range(f):
            pos[cells[f0 + t]] = t
        e = eptr[k]
        for t in range(nint[k]):
            cell = cells[f0 + t]
            i, j = cell // w, cell % w
            er[e], ec[e], ev[e] = t, t, diag[i, j]
            e += 1
            for d in range(4):
                if d == 0 and i + 1 < h:
                    ii, jj, g = i + 1, j, gy[i, j]
                elif d == 1 and i > 0:
                    ii, jj, g = i - 1, j, gy[i - 1, j]
                elif d == 2 and j + 1 < w:
                    ii, jj, g = i, j + 1, gx[i, j]
                elif d == 3 and j > 0:
                    ii, jj, g = i, j - 1, gx[i, j - 1]
                else:
                    continue
                if g <= 0 or not unk[ii, jj]:
                    continue
                p = pos[ii * w + jj]
                if p < 0 or (p < nint[k] and p < t):
                    continue  # eliminated below, or an interior pair already taken
                er[e], ec[e], ev[e] = t, p, -g
                e += 1
        ecount[k] = e - eptr[k]
        m = mptr[k]
        for s in range(2):
            c = kids[k, s]
            if c < 0:
                continue
            for t in range(ptr[c] + nint[c], ptr[c + 1]):
                maps[m] = pos[cells[t]]
                m += 1
        for t in range(f):
            pos[cells[f0 + t]] = -1
    return eptr, ecount, er, ec, ev, mptr, maps


@njit(inline="always", **_opts)
def _assemble(F, k, ptr, nint, kids, eptr, ecount, er, ec, ev, mptr, maps, child_u, child_uptr):
    """Zero the front ``F[:f, :f]``, add node ``k``'s Kirchhoff entries and
    its children's Schur complements (both triangles)."""
    f = ptr[k + 1] - ptr[k]
    for a in range(f):
        for b in range(f):
            F[a, b] = 0.0
    for e in range(eptr[k], eptr[k] + ecount[k]):
        r, c, v = er[e], ec[e], ev[e]
        F[r, c] += v
        if r != c:
            F[c, r] += v
    m = mptr[k]
    for s in range(2):
        c = kids[k, s]
        if c < 0:
            continue
        nbc = ptr[c + 1] - ptr[c] - nint[c]
        u0 = child_uptr[c]
        for a in range(nbc):
            pa = maps[m + a]
            row = u0 + a * nbc
            for b in range(nbc):
                F[pa, maps[m + b]] += child_u[row + b]
        m += nbc


@njit(inline="always", **_opts)
def _axpy_tail(F, i, lik, row, f):
    Fi = F[i]
    for j in range(i, f):
        Fi[j] -= lik * row[j]


@njit(inline="always", **_opts)
def _eliminate_small(F, f, ni, R, U):
    """Symmetric elimination of the first ``ni`` unknowns of ``F[:f, :f]``
    (upper triangle): the pivot rows go to ``R`` (``ni x f``), the Schur
    complement to ``U`` (full)."""
    row = np.empty(f)
    for k in range(ni):
        for j in range(k):
            R[k, j] = 0.0
        for j in range(k, f):
            v = F[k, j]
            row[j] = v
            R[k, j] = v
        piv = row[k]
        for i in range(k + 1, f):
            lik = row[i] / piv
            if lik != 0.0:
                _axpy_tail(F, i, lik, row, f)
    nb = f - ni
    for a in range(nb):
        for b in range(a, nb):
            v = F[ni + a, ni + b]
            U[a, b] = v
            U[b, a] = v


@njit(**_opts)
def _schur_update(U, F, ft, Y, ni, pbuf, ybuf):
    """``U = F_BB - F_IB^T Y`` (symmetric; ``ft`` is ``F_IB^T``): the blocks
    on and above the diagonal by BLAS, those below mirrored."""
    nb = U.shape[0]
    nblk = max(1, min(4, nb // 96))
    edges = np.empty(nblk + 1, np.int64)
    for t in range(nblk + 1):
        edges[t] = (nb * t) // nblk
    for a in range(nblk):
        a0, a1 = edges[a], edges[a + 1]
        for b in range(a, nblk):
            b0, b1 = edges[b], edges[b + 1]
            m, n = a1 - a0, b1 - b0
            Yb = ybuf[:ni * n].reshape((ni, n))
            for q in range(ni):
                for j in range(n):
                    Yb[q, j] = Y[q, b0 + j]
            P = pbuf[:m * n].reshape((m, n))
            np.dot(ft[a0:a1], Yb, P)
            for i in range(m):
                for j in range(n):
                    v = F[ni + a0 + i, ni + b0 + j] - P[i, j]
                    U[a0 + i, b0 + j] = v
                    if b > a:
                        U[b0 + j, a0 + i] = v


@njit(**_opts)
def _factor_chunk(nodes, lo, hi, ptr, nint, kids, eptr, ecount, er, ec, ev, mptr, maps,
                  child_u, child_uptr, u_out, u_ptr, r_store, r_ptr, fmax,
                  fused, cells, b, z, delta, dptr):
    """Factor ``nodes[lo:hi]``: their pivot rows (or inverse and ``Y``) go
    to ``r_store``, their Schur complements to ``u_out``.

    ``fused``: also run the forward substitution of ``b`` (``z`` at the
    interior cells, the boundary contributions in ``delta``), and for large
    fronts solve for ``[Y | z]`` at once instead of forming the inverse
    (which is then not stored: the factor serves this one right-hand side)."""
    # one workspace for the chunk (no fresh pages per front): the front,
    # F_II, F_IB, Y, F_IB^T and two blocks of the Schur product
    fm2 = fmax * fmax
    work = np.empty(7 * fm2)
    buf, fii, fib_b = work[:fm2], work[fm2:2 * fm2], work[2 * fm2:3 * fm2]
    y_b, ft_b = work[3 * fm2:4 * fm2], work[4 * fm2:5 * fm2]
    pbuf, ybuf = work[5 * fm2:6 * fm2], work[6 * fm2:]
    for q in range(lo, hi):
        k = nodes[q]
        f = ptr[k + 1] - ptr[k]
        ni = nint[k]
        nb = f - ni
        R = r_store[r_ptr[k]:r_ptr[k] + ni * f].reshape((ni, f))
        U = u_out[u_ptr[k]:u_ptr[k] + nb * nb].reshape((nb, nb))
        F = buf[:f * f].reshape((f, f))
        _assemble(F, k, ptr, nint, kids, eptr, ecount, er, ec, ev, mptr, maps,
                  child_u, child_uptr)
        if f <= _BLAS_FRONT:
            _eliminate_small(F, f, ni, R, U)
            if fused:
                _forward_chunk(nodes, q, q + 1, ptr, cells, nint, r_store, r_ptr, b, z, delta,
                               dptr, fmax)
            continue
        # R = [inv(F_II) | inv(F_II) F_IB], U = F_BB - F_BI inv(F_II) F_IB
        if ni == 0:  # a separator of walls only
            U[:, :] = F
            if fused:
                for j in range(nb):
                    delta[dptr[q] + j] = 0.0
            continue
        A = fii[:ni * ni].reshape((ni, ni))
        for i in range(ni):
            for j in range(ni):
                A[i, j] = F[i, j]
        ft = ft_b[:nb * ni].reshape((nb, ni))
        Y = y_b[:ni * nb].reshape((ni, nb))
        f0 = ptr[k]
        if fused:
            # [Y | z] = F_II^-1 [F_IB | b_I]
            M = fib_b[:ni * (nb + 1)].reshape((ni, nb + 1))
            for i in range(ni):
                for j in range(nb):
                    v = F[i, ni + j]
                    M[i, j] = v
                    ft[j, i] = v
                M[i, nb] = b[cells[f0 + i]]
            sol = np.linalg.solve(A, M)
            for i in range(ni):
                for j in range(nb):
                    Y[i, j] = sol[i, j]
                z[cells[f0 + i]] = sol[i, nb]
            d0 = dptr[q]
            for j in range(nb):
                s_ = 0.0
                for i in range(ni):
                    s_ -= Y[i, j] * M[i, nb]
                delta[d0 + j] = s_
        else:
            inv = np.linalg.inv(A)
            R[:, :ni] = inv
            if nb == 0:
                continue
            fib = fib_b[:ni * nb].reshape((ni, nb))
            for i in range(ni):
                for j in range(nb):
                    v = F[i, ni + j]
                    fib[i, j] = v
                    ft[j, i] = v
            np.dot(inv, fib, Y)
        if nb == 0:
            continue
        R[:, ni:] = Y
        _schur_update(U, F, ft, Y, ni, pbuf, ybuf)


@njit(**_popts)
def _factor_par(nodes, chunks, ptr, nint, kids, eptr, ecount, er, ec, ev, mptr, maps,
                child_u, child_uptr, u_out, u_ptr, r_store, r_ptr, fmax,
                fused, cells, b, z, delta, dptr):
    for t in prange(chunks.size - 1):
        _factor_chunk(nodes, chunks[t], chunks[t + 1], ptr, nint, kids, eptr, ecount, er, ec,
                      ev, mptr, maps, child_u, child_uptr, u_out, u_ptr, r_store, r_ptr, fmax,
                      fused, cells, b, z, delta, dptr)


@njit(**_opts)
def _forward_chunk(nodes, lo, hi, ptr, cells, nint, r_store, r_ptr, b, z, delta, dptr, fmax):
    """Forward substitution at ``nodes[lo:hi]``: ``z`` at their interior
    cells, and what each adds to its boundary cells in ``delta``."""
    loc = np.empty(fmax)
    for q in range(lo, hi):
        k = nodes[q]
        f0 = ptr[k]
        f = ptr[k + 1] - f0
        ni = nint[k]
        d0 = dptr[q]
        for a in range(f):
            loc[a] = b[cells[f0 + a]] if a < ni else 0.0
        r0 = r_ptr[k]
        if f > _BLAS_FRONT:
            for i in range(ni):
                s = 0.0
                row = r0 + i * f
                for j in range(ni):
                    s += r_store[row + j] * loc[j]
                z[cells[f0 + i]] = s
            for i in range(ni):
                bi = loc[i]
                row = r0 + i * f
                for j in range(ni, f):
                    loc[j] -= r_store[row + j] * bi
        else:
            for p in range(ni):
                row = r0 + p * f
                zp = loc[p]
                z[cells[f0 + p]] = zp
                c = zp / r_store[row + p]
                for j in range(p + 1, f):
                    loc[j] -= r_store[row + j] * c
        for j in range(ni, f):
            delta[d0 + j - ni] = loc[j]


@njit(**_popts)
def _forward_par(nodes, chunks, ptr, cells, nint, r_store, r_ptr, b, z, delta, dptr, fmax):
    for t in prange(chunks.size - 1):
        _forward_chunk(nodes, chunks[t], chunks[t + 1], ptr, cells, nint, r_store, r_ptr, b, z,
                       delta, dptr, fmax)


@njit(**_opts)
def _scatter(nodes, ptr, cells, nint, delta, dptr, b):
    """Add each node's boundary contributions, in node order."""
    for q in range(nodes.size):
        k = nodes[q]
        f0 = ptr[k] + nint[k]
        for j in range(ptr[k + 1] - f0):
            b[cells[f0 + j]] += delta[dptr[q] + j]


@njit(**_opts)
def _backward_chunk(nodes, lo, hi, ptr, cells, nint, r_store, r_ptr, z, x):
    """Back substitution at ``nodes[lo:hi]`` (their boundaries are known)."""
    for q in range(lo, hi):
        k = nodes[q]
        f0 = ptr[k]
        f = ptr[k + 1] - f0
        ni = nint[k]
        r0 = r_ptr[k]
        if f > _BLAS_FRONT:
            for i in range(ni):
                s = z[cells[f0 + i]]
                row = r0 + i * f
                for j in range(ni, f):
                    s -= r_store[row + j] * x[cells[f0 + j]]
                x[cells[f0 + i]] = s
        else:
            for p in range(ni - 1, -1, -1):
                row = r0 + p * f
                s = z[cells[f0 + p]]
                for j in range(p + 1, f):
                    s -= r_store[row + j] * x[cells[f0 + j]]
                x[cells[f0 + p]] = s / r_store[row + p]


@njit(**_popts)
def _backward_par(nodes, chunks, ptr, cells, nint, r_store, r_ptr, z, x):
    for t in prange(chunks.size - 1):
        _backward_chunk(nodes, chunks[t], chunks[t + 1], ptr, cells, nint, r_store, r_ptr, z, x)


@njit(**_opts)
def goal_depth(unk, seeds):
    """Largest number of steps from a ``seeds`` cell to an unknown reached
    from it through unknowns (4-neighbour breadth-first search); -1 if no
    seed is an unknown."""
    h, w = unk.shape
    dist = np.full(h * w, -1, np.int64)
    queue = np.empty(h * w, np.int64)
    flat_seeds = seeds.ravel()
    flat_unk = unk.ravel()
    n = 0
    for c in range(h * w):
        if flat_seeds[c] and flat_unk[c]:
            dist[c] = 0
            queue[n] = c
            n += 1
    head = 0
    far = -1 if n == 0 else 0
    while head < n:
        c = queue[head]
        head += 1
        i, j = c // w, c % w
        for d in range(4):
            if d == 0:
                ii, jj = i + 1, j
            elif d == 1:
                ii, jj = i - 1, j
            elif d == 2:
                ii, jj = i, j + 1
            else:
                ii, jj = i, j - 1
            if ii < 0 or ii >= h or jj < 0 or jj >= w or not unk[ii, jj]:
                continue
            e = ii * w + jj
            if dist[e] < 0:
                dist[e] = dist[c] + 1
                far = max(far, dist[e])
                queue[n] = e
                n += 1
    return far


def _chunks(nodes, fsize, workers):
    """Chunk bounds of a level's nodes: about equal work (front size cubed)
    per thread."""
    ntask = max(1, min(nodes.size, workers))
    if ntask == 1:
        return np.array([0, nodes.size], dtype=np.int64)
    work = np.cumsum(fsize[nodes].astype(np.float64) ** 3)
    cuts = np.searchsorted(work, work[-1] * np.arange(1, ntask) / ntask)
    return np.concatenate([[0], cuts, [nodes.size]]).astype(np.int64)


def _boundary_offsets(nodes, nb):
    """Offsets of each node's boundary contributions in a level's buffer."""
    dptr = np.zeros(nodes.size + 1, np.int64)
    np.cumsum(nb[nodes], out=dptr[1:])
    return dptr


def _back_substitute(levels, ptr, cells, nint, r_store, r_ptr, z, nt):
    """Back substitution over the levels, root first: the solution over cells."""
    fsize = np.diff(ptr)
    x = np.zeros_like(z)
    for nodes in reversed(levels):
        chunks = _chunks(nodes, fsize, nt)
        if chunks.size > 2:
            _backward_par(nodes, chunks, ptr, cells, nint, r_store, r_ptr, z, x)
        else:
            _backward_chunk(nodes, 0, nodes.size, ptr, cells, nint, r_store, r_ptr, z, x)
    return x


class NDFactor:
    """A nested-dissection factorisation of a 2-D five-point M-matrix.

    Made by :func:`nd_factor`; :meth:`solve` takes and returns vectors over
    the unknowns, in the C order of their cells.

    Attributes
    ----------
    shape : tuple of int
        ``(n, n)``, ``n`` the number of unknowns.
    nbytes : int
        Memory held by the factor.
    levels : int
        Depth of the dissection tree plus one.
    """

    def __init__(self, unk, fronts, r_store, r_ptr, levels, workers):
        self.unknown = unk
        self._fronts = fronts
        self._r = (r_store, r_ptr)
        self._levels = levels
        self._workers = workers
        n = int(unk.sum())
        self.shape = (n, n)
        self.nbytes = int(r_store.nbytes + sum(a.nbytes for a in fronts))
        self.levels = len(levels)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``A^{-1} rhs``."""
        from .solvers._multigrid import thread_budget

        ptr, cells, nint = self._fronts
        r_store, r_ptr = self._r
        flat = self.unknown.ravel()
        b = np.zeros(flat.size)
        b[flat] = rhs
        z = np.zeros_like(b)
        fsize = np.diff(ptr)
        nb = fsize - nint
        with thread_budget(self._workers) as nt:
            for nodes in self._levels:
                dptr = _boundary_offsets(nodes, nb)
                delta = np.empty(dptr[-1])
                fmax = int(fsize[nodes].max())
                chunks = _chunks(nodes, fsize, nt)
                if chunks.size > 2:
                    _forward_par(nodes, chunks, ptr, cells, nint, r_store, r_ptr, b, z, delta,
                                 dptr, fmax)
                else:
                    _forward_chunk(nodes, 0, nodes.size, ptr, cells, nint, r_store, r_ptr, b, z,
                                   delta, dptr, fmax)
                _scatter(nodes, ptr, cells, nint, delta, dptr, b)
            x = _back_substitute(self._levels, ptr, cells, nint, r_store, r_ptr, z, nt)
        return x[flat]


def nd_factor(unk, diag, gx, gy, *, leaf: int = 25, workers: int = 1) -> NDFactor:
    """Factor the five-point system of a 2-D box of cells.

    Parameters
    ----------
    unk : bool array (h, w)
        The unknowns.
    diag : float array (h, w)
        The system's diagonal at the unknowns.
    gx, gy : float arrays (h, w - 1) and (h - 1, w)
        Pair conductances along the rows and down the columns (an entry
        ``-g`` of the system where both cells are unknowns and ``g > 0``).
    leaf : int, keyword-only
        Largest number of cells of a leaf box.
    workers : int, keyword-only
        Threads for the levels of the tree (one in a forked child, or while
        another Python thread runs a threaded solve).

    Returns
    -------
    NDFactor

    Raises
    ------
    ProblemTooLargeError
        If the factor would not fit in memory.

    Notes
    -----
    A front's interior block :math:`F_{II}` is an M-matrix: its inverse is
    non-negative, :math:`Y = F_{II}^{-1} F_{IB} \\le 0` and the Schur
    complement :math:`F_{BB} - F_{BI} Y` has non-positive off-diagonals
    again.  Small fronts are eliminated pivot by pivot (symmetric Gaussian
    elimination, whose pivot rows are kept), large ones with LAPACK's
    inverse and BLAS products; neither needs pivoting, the blocks being
    diagonally dominant.  Per level, the work is cut into one chunk per
    thread; the result does not depend on the number of threads.

    Examples
    --------
    >>> import numpy as np
    >>> from resistgrid._ndfactor import nd_factor
    >>> unk = np.ones((1, 4), bool)                  # a chain tied to 0 V at both ends
    >>> f = nd_factor(unk, np.full((1, 4), 2.0), np.ones((1, 3)), np.ones((0, 4)))
    >>> f.solve(np.array([1.0, 0, 0, 0])).round(12).tolist()
    [0.8, 0.6, 0.4, 0.2]
    """
    return _run(unk, diag, gx, gy, leaf=leaf, workers=workers, rhs=None)[0]


def nd_solve(unk, diag, gx, gy, rhs, *, leaf: int = 25, workers: int = 1) -> np.ndarray:
    """``A^{-1} rhs`` for one right-hand side: :func:`nd_factor` with the
    forward substitution done during the factorisation, and the large
    fronts' interiors solved for ``[Y | z]`` at once instead of inverted
    (about 10 % less work; nothing is kept for another right-hand side).

    Parameters as for :func:`nd_factor`; ``rhs`` over the unknowns.
    """
    return _run(unk, diag, gx, gy, leaf=leaf, workers=workers, rhs=rhs)[1]


def _run(unk, diag, gx, gy, *, leaf, workers, rhs):
    """The factorisation (``rhs`` None) or the fused solve: ``(factor, x)``."""
    from ._validation import check_memory
    from .solvers._direct import direct_memory_estimate
    from .solvers._multigrid import thread_budget

    unk = np.ascontiguousarray(unk, dtype=np.bool_)
    h, w = unk.shape
    # before any allocation: a sparse factor's size and the tree's arrays
    check_memory("a nested-dissection factorisation",
                 direct_memory_estimate(int(unk.sum()), 2) / 3 + 96.0 * h * w)
    colsum = np.zeros((h + 1, w), np.int64)
    np.cumsum(unk, axis=0, out=colsum[1:])
    rowsum_t = np.zeros((w + 1, h), np.int64)
    np.cumsum(unk.T, axis=0, out=rowsum_t[1:])
    y0, x0, hy, hx, axis, cut, kids, depth = _tree(h, w, int(leaf), colsum, rowsum_t)
    ptr, cells, nint = _fronts(unk, y0, x0, hy, hx, axis, cut)
    fsize = np.diff(ptr)
    nb = fsize - nint
    r_ptr = np.zeros(nint.size + 1, np.int64)
    np.cumsum(nint * fsize, out=r_ptr[1:])
    u_most = max(float((nb[depth == d] ** 2).sum()) for d in range(int(depth.max()) + 1))
    check_memory("a nested-dissection factorisation",
                 8.0 * (r_ptr[-1] + 2 * u_most + 6 * float((fsize ** 2).max()) * max(workers, 1))
                 + 40.0 * cells.size)
    eptr, ecount, er, ec, ev, mptr, maps = _links(
        unk, np.ascontiguousarray(diag, dtype=np.float64),
        np.ascontiguousarray(gx, dtype=np.float64), np.ascontiguousarray(gy, dtype=np.float64),
        ptr, cells, nint, kids)
    r_store = np.empty(r_ptr[-1])
    fused = rhs is not None
    b = np.zeros(unk.size)
    if fused:
        b[unk.ravel()] = rhs
    z = np.zeros_like(b)
    child_u = np.zeros(0)
    child_uptr = np.zeros(nint.size, np.int64)
    levels = [np.flatnonzero(depth == d) for d in range(int(depth.max()), -1, -1)]
    # the Schur complements of two consecutive levels, in two buffers used in turn
    u_size = max(int((nb[nodes] ** 2).sum()) for nodes in levels)
    u_bufs = (np.empty(u_size), np.empty(u_size))
    with thread_budget(workers) as nt:
        for lev, nodes in enumerate(levels):
            u_ptr = np.zeros(nint.size, np.int64)
            off = np.zeros(nodes.size + 1, np.int64)
            np.cumsum(nb[nodes] * nb[nodes], out=off[1:])
            u_ptr[nodes] = off[:-1]
            u_out = u_bufs[lev % 2][:off[-1]]
            fmax = int(fsize[nodes].max())
            chunks = _chunks(nodes, fsize, nt)
            dptr = (_boundary_offsets(nodes, nb) if fused
                    else np.zeros(nodes.size + 1, np.int64))
            delta = np.empty(dptr[-1])
            args = (ptr, nint, kids, eptr, ecount, er, ec, ev, mptr, maps, child_u, child_uptr,
                    u_out, u_ptr, r_store, r_ptr, fmax, fused, cells, b, z, delta, dptr)
            if chunks.size > 2:
                _factor_par(nodes, chunks, *args)
            else:
                _factor_chunk(nodes, 0, nodes.size, *args)
            if fused:
                _scatter(nodes, ptr, cells, nint, delta, dptr, b)
            child_u, child_uptr = u_out, u_ptr
    fronts = (ptr, cells, nint)
    if not fused:
        return NDFactor(unk, fronts, r_store, r_ptr, levels, workers), None
    with thread_budget(workers) as nt:
        x = _back_substitute(levels, ptr, cells, nint, r_store, r_ptr, z, nt)
    return None, x[unk.ravel()]


def _network_box(net):
    """The unknowns' bounding box of a 2-D network: its mask, diagonal and
    pair conductances."""
    A, _ = net.reduced_system()
    unk = net.unknown
    rows = np.flatnonzero(unk.any(axis=1))
    cols = np.flatnonzero(unk.any(axis=0))
    if rows.size == 0:
        return np.zeros((1, 1), bool), np.ones((1, 1)), np.zeros((1, 0)), np.zeros((0, 1))
    r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    diag = np.zeros(unk.shape)
    diag[unk] = A.diagonal()
    return (unk[r0:r1, c0:c1], diag[r0:r1, c0:c1], net.g[1][r0:r1, c0:c1 - 1],
            net.g[0][r0:r1 - 1, c0:c1])


def factor_network(net, *, workers: int = 1, leaf: int = 25) -> NDFactor:
    """:func:`nd_factor` of a 2-D network's reduced system (no periodic
    axis), on the box that holds its unknowns; :meth:`NDFactor.solve` works
    in the network's numbering of the unknowns."""
    return nd_factor(*_network_box(net), leaf=leaf, workers=workers)


def solve_network_nd(net, b, *, workers: int = 1, leaf: int = 25) -> np.ndarray:
    """:func:`nd_solve` of a 2-D network's reduced system for ``b`` (over
    its unknowns)."""
    return nd_solve(*_network_box(net), b, leaf=leaf, workers=workers)

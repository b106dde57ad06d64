"""The multifrontal kernels (numba): the factorisation of a level's fronts --
assembly by extend-add, elimination of the interior, the Schur complement
passed up -- and the forward and back substitution through them.

A front of at most ``BLAS_FRONT`` cells keeps its pivot rows (symmetric
Gaussian elimination), a larger one the inverse of its interior block and
``Y = F_II^-1 F_IB``; the substitutions read either layout.  The fused
factorisation runs the forward substitution of one right-hand side as it
goes, and there factors a large front's interior by Cholesky instead of
inverting it (``F_II = L L^T``, ``W = L^-1 F_IB``, the Schur complement
``F_BB - W^T W`` by a symmetric rank-k update: LAPACK and BLAS in place in
the thread's workspace), keeping ``L^T`` and ``W^T`` for the back
substitution.  Only the upper triangles of the fronts and of the Schur
complements are formed.  These kernels share this one file because they
share those layouts and call each other: numba's cache notices a change of
a kernel's own file only, and freezes the globals it reads
(``BLAS_FRONT``) when it compiles.
"""

from __future__ import annotations

import llvmlite.binding as llvm
import numpy as np
from numba import njit, prange, types
from numba.extending import get_cython_function_address

from .._jit import JIT, PARALLEL

__all__ = ["BLAS_FRONT", "backward_chunk", "backward_par", "factor_chunk", "factor_par",
           "forward_chunk", "forward_par", "scatter"]

#: Fronts larger than this use LAPACK and BLAS; smaller ones compiled loops.
BLAS_FRONT = 64

# LAPACK's Cholesky factor and BLAS's triangular solve and symmetric rank-k
# update (for the fused solve's large fronts, in place on our own buffers)
# by symbol names, so the kernels that call them stay cacheable
for _name, _module in (("dpotrf", "cython_lapack"), ("dtrsm", "cython_blas"),
                       ("dsyrk", "cython_blas")):
    llvm.add_symbol("resistgrid_nd_" + _name,
                    get_cython_function_address("scipy.linalg." + _module, _name))
_dpotrf = types.ExternalFunction("resistgrid_nd_dpotrf", types.void(*([types.voidptr] * 5)))
_dtrsm = types.ExternalFunction("resistgrid_nd_dtrsm", types.void(*([types.voidptr] * 11)))
_dsyrk = types.ExternalFunction("resistgrid_nd_dsyrk", types.void(*([types.voidptr] * 10)))


@njit(**JIT)
def _chol_front(A, Mt, U, ni, nb):
    """A large front's interior eliminated by Cholesky, in place: ``A``
    (``F_II``, its upper triangle in C order) becomes ``L^T``, ``Mt`` (``[F_IB |
    b_I]`` transposed, column-major) becomes ``(L^-1 [F_IB | b_I])^T =
    [W | y]^T``, and ``U`` (``F_BB``, its upper triangle) ``F_BB - W^T W``;
    LAPACK's ``info`` of the factorisation (0: positive definite, and the
    rest done)."""
    iv = np.empty(6, np.int32)
    iv[0], iv[1], iv[2], iv[3], iv[4], iv[5] = ni, nb + 1, nb, max(ni, 1), max(nb, 1), 0
    dv = np.empty(2)
    dv[0], dv[1] = 1.0, -1.0
    ch = np.empty(3, np.uint8)
    ch[0], ch[1], ch[2] = 76, 78, 84  # "L", "N", "T"
    lo, no, tr = ch[0:1].ctypes, ch[1:2].ctypes, ch[2:3].ctypes
    _dpotrf(lo, iv[0:1].ctypes, A.ctypes, iv[3:4].ctypes, iv[5:6].ctypes)
    if iv[5] != 0:
        return iv[5]
    # L X = [F_IB | b_I] (column-major L: C order's upper triangle, transposed)
    _dtrsm(lo, lo, no, no, iv[0:1].ctypes, iv[1:2].ctypes, dv[0:1].ctypes, A.ctypes,
           iv[3:4].ctypes, Mt.ctypes, iv[3:4].ctypes)
    if nb > 0:
        # U := U - W^T W on the column-major lower triangle (C order's upper)
        _dsyrk(lo, tr, iv[2:3].ctypes, iv[0:1].ctypes, dv[1:2].ctypes, Mt.ctypes,
               iv[3:4].ctypes, dv[0:1].ctypes, U.ctypes, iv[4:5].ctypes)
    return 0


@njit(inline="always", **JIT)
def _assemble(F, k, ptr, nint, kids, eptr, ecount, er, ec, ev, mptr, maps, child_u, child_uptr):
    """Zero the upper triangle of the front ``F[:f, :f]`` and add to it node
    ``k``'s Kirchhoff entries and its children's Schur complements (each
    symmetric, read from its own upper triangle).  The lower triangle is
    left as it was: nothing reads it."""
    f = ptr[k + 1] - ptr[k]
    for a in range(f):
        Fa = F[a]
        for b in range(a, f):
            Fa[b] = 0.0
    for e in range(eptr[k], eptr[k] + ecount[k]):
        r, c, v = er[e], ec[e], ev[e]
        if r <= c:
            F[r, c] += v
        else:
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
            for b in range(a, nbc):
                pb = maps[m + b]
                if pa <= pb:
                    F[pa, pb] += child_u[row + b]
                else:
                    F[pb, pa] += child_u[row + b]
        m += nbc


@njit(inline="always", **JIT)
def _axpy_tail(F, i, lik, row, f):
    Fi = F[i]
    for j in range(i, f):
        Fi[j] -= lik * row[j]


@njit(inline="always", **JIT)
def _eliminate_small(F, f, ni, R, U):
    """Symmetric elimination of the first ``ni`` unknowns of ``F[:f, :f]``
    (upper triangle): the pivot rows go to ``R`` (``ni x f``), the Schur
    complement's upper triangle to ``U``.

    Four pivots at a time: their own rows first, each final once the ones
    before it are applied, then the rows below them, each entry updated by
    the four in turn (the same operations in the same order as pivot by
    pivot, with a quarter of the passes over the trailing rows)."""
    k0 = 0
    while k0 < ni:
        kb = min(4, ni - k0)
        for p in range(kb):
            k = k0 + p
            Rk = R[k]
            Fk = F[k]
            for j in range(k):
                Rk[j] = 0.0
            for j in range(k, f):
                Rk[j] = Fk[j]
            piv = Rk[k]
            for i in range(k + 1, k0 + kb):
                lik = Rk[i] / piv
                if lik != 0.0:
                    _axpy_tail(F, i, lik, Rk, f)
        if kb == 4:
            r0, r1, r2, r3 = R[k0], R[k0 + 1], R[k0 + 2], R[k0 + 3]
            p0, p1, p2, p3 = r0[k0], r1[k0 + 1], r2[k0 + 2], r3[k0 + 3]
            for i in range(k0 + 4, f):
                l0, l1, l2, l3 = r0[i] / p0, r1[i] / p1, r2[i] / p2, r3[i] / p3
                if l0 == 0.0 and l1 == 0.0 and l2 == 0.0 and l3 == 0.0:
                    continue
                Fi = F[i]
                for j in range(i, f):
                    Fi[j] = (((Fi[j] - l0 * r0[j]) - l1 * r1[j]) - l2 * r2[j]) - l3 * r3[j]
        else:
            for p in range(kb):
                k = k0 + p
                Rk = R[k]
                piv = Rk[k]
                for i in range(k0 + kb, f):
                    lik = Rk[i] / piv
                    if lik != 0.0:
                        _axpy_tail(F, i, lik, Rk, f)
        k0 += kb
    nb = f - ni
    for a in range(nb):
        for b in range(a, nb):
            U[a, b] = F[ni + a, ni + b]


@njit(**JIT)
def _schur_update(U, F, ft, Y, ni, pbuf, ybuf):
    """The upper triangle of ``U = F_BB - F_IB^T Y`` (symmetric; ``ft`` is
    ``F_IB^T``), the blocks on and above the diagonal by BLAS."""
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
                # a block on the diagonal: its upper triangle only
                for j in range(i if b == a else 0, n):
                    U[a0 + i, b0 + j] = F[ni + a0 + i, ni + b0 + j] - P[i, j]


@njit(**JIT)
def factor_chunk(nodes, lo, hi, ptr, nint, kids, eptr, ecount, er, ec, ev, mptr, maps,
                 child_u, child_uptr, u_out, u_ptr, r_store, r_ptr, fmax,
                 fused, cells, b, z, delta, dptr, work):
    """Factor ``nodes[lo:hi]``: their pivot rows (or inverse and ``Y``) go
    to ``r_store``, their Schur complements to ``u_out``.  ``work``: at
    least ``7 fmax^2`` doubles of workspace, ``fmax`` the largest front.

    ``fused``: also run the forward substitution of ``b`` (``z`` at the
    interior cells, the boundary contributions in ``delta``), and for large
    fronts solve for ``[Y | z]`` at once instead of forming the inverse
    (which is then not stored: the factor serves this one right-hand side)."""
    # the workspace (one per thread for the whole factorisation, so its
    # pages are touched once): the front, F_II, F_IB, Y, F_IB^T and two
    # blocks of the Schur product
    fm2 = fmax * fmax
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
        if f <= BLAS_FRONT:
            _eliminate_small(F, f, ni, R, U)
            continue
        # R = [inv(F_II) | inv(F_II) F_IB], U = F_BB - F_BI inv(F_II) F_IB
        if ni == 0:  # a separator of walls only
            for i in range(nb):
                for j in range(i, nb):
                    U[i, j] = F[i, j]
            if fused:
                for j in range(nb):
                    delta[dptr[q] + j] = 0.0
            continue
        A = fii[:ni * ni].reshape((ni, ni))
        for i in range(ni):
            for j in range(i, ni):
                v = F[i, j]
                A[i, j] = v
                A[j, i] = v
        ft = ft_b[:nb * ni].reshape((nb, ni))
        Y = y_b[:ni * nb].reshape((ni, nb))
        f0 = ptr[k]
        if fused:
            # L^-1 [F_IB | b_I] by Cholesky, in place: the right-hand sides
            # transposed (column-major)
            Mt = fib_b[:(nb + 1) * ni].reshape((nb + 1, ni))
            for i in range(ni):
                for j in range(nb):
                    Mt[j, i] = F[i, ni + j]
                Mt[nb, i] = b[cells[f0 + i]]
            for a in range(nb):
                for c in range(a, nb):
                    U[a, c] = F[ni + a, ni + c]
            d0 = dptr[q]
            r0 = r_ptr[k]
            if _chol_front(A, Mt, U, ni, nb) == 0:
                # kept: L^T (ni x ni, C order) and W^T (nb x ni); z holds y
                for i in range(ni):
                    z[cells[f0 + i]] = Mt[nb, i]
                    for j in range(i):
                        r_store[r0 + i * ni + j] = 0.0
                    for j in range(i, ni):
                        r_store[r0 + i * ni + j] = A[i, j]
                w0 = r0 + ni * ni
                for j in range(nb):
                    s_ = 0.0
                    for i in range(ni):
                        v = Mt[j, i]
                        r_store[w0 + j * ni + i] = v
                        s_ -= v * Mt[nb, i]
                    delta[d0 + j] = s_
                continue
            # not positive definite (a front without a path to a fixed node):
            # LU, which reports a singular block as before; kept as L^T = I
            # and W = Y = F_II^-1 F_IB, z = F_II^-1 b_I
            for i in range(ni):
                for j in range(i, ni):
                    v = F[i, j]
                    A[i, j] = v
                    A[j, i] = v
            M = np.empty((ni, nb + 1))
            for i in range(ni):
                for j in range(nb):
                    M[i, j] = F[i, ni + j]
                    ft[j, i] = F[i, ni + j]
                M[i, nb] = b[cells[f0 + i]]
            X = np.linalg.solve(A, M)
            for i in range(ni):
                z[cells[f0 + i]] = X[i, nb]
                for j in range(ni):
                    r_store[r0 + i * ni + j] = 1.0 if i == j else 0.0
                for j in range(nb):
                    Y[i, j] = X[i, j]
                    r_store[r0 + ni * ni + j * ni + i] = X[i, j]
            for j in range(nb):
                s_ = 0.0
                for i in range(ni):
                    s_ -= X[i, j] * b[cells[f0 + i]]
                delta[d0 + j] = s_
            if nb > 0:
                _schur_update(U, F, ft, Y, ni, pbuf, ybuf)
            continue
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
    if fused:
        # the small fronts' forward substitution, in one pass over the chunk
        # (the large ones ran theirs above)
        forward_chunk(nodes, lo, hi, ptr, cells, nint, r_store, r_ptr, b, z, delta, dptr, fmax,
                      True)


@njit(**PARALLEL)
def factor_par(nodes, chunks, ptr, nint, kids, eptr, ecount, er, ec, ev, mptr, maps,
               child_u, child_uptr, u_out, u_ptr, r_store, r_ptr, fmax,
               fused, cells, b, z, delta, dptr, work):
    for t in prange(chunks.size - 1):
        factor_chunk(nodes, chunks[t], chunks[t + 1], ptr, nint, kids, eptr, ecount, er, ec,
                     ev, mptr, maps, child_u, child_uptr, u_out, u_ptr, r_store, r_ptr, fmax,
                     fused, cells, b, z, delta, dptr, work[t])


@njit(**JIT)
def forward_chunk(nodes, lo, hi, ptr, cells, nint, r_store, r_ptr, b, z, delta, dptr, fmax,
                  small_only=False):
    """Forward substitution at ``nodes[lo:hi]``: ``z`` at their interior
    cells, and what each adds to its boundary cells in ``delta``
    (``small_only``: at the fronts of at most ``BLAS_FRONT`` cells only)."""
    loc = np.empty(fmax)
    for q in range(lo, hi):
        k = nodes[q]
        f0 = ptr[k]
        f = ptr[k + 1] - f0
        if small_only and f > BLAS_FRONT:
            continue
        ni = nint[k]
        d0 = dptr[q]
        for a in range(f):
            loc[a] = b[cells[f0 + a]] if a < ni else 0.0
        r0 = r_ptr[k]
        if f > BLAS_FRONT:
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


@njit(**PARALLEL)
def forward_par(nodes, chunks, ptr, cells, nint, r_store, r_ptr, b, z, delta, dptr, fmax):
    for t in prange(chunks.size - 1):
        forward_chunk(nodes, chunks[t], chunks[t + 1], ptr, cells, nint, r_store, r_ptr, b, z,
                      delta, dptr, fmax)


@njit(**JIT)
def scatter(nodes, ptr, cells, nint, delta, dptr, b):
    """Add each node's boundary contributions, in node order."""
    for q in range(nodes.size):
        k = nodes[q]
        f0 = ptr[k] + nint[k]
        for j in range(ptr[k + 1] - f0):
            b[cells[f0 + j]] += delta[dptr[q] + j]


@njit(**JIT)
def backward_chunk(nodes, lo, hi, ptr, cells, nint, r_store, r_ptr, z, x, chol):
    """Back substitution at ``nodes[lo:hi]`` (their boundaries are known).
    ``chol``: the large fronts are kept as the fused solve keeps them
    (``L^T`` and ``W^T``, ``z`` holding ``y = L^-1 b_I``), not as ``Y``.
    Each front's values are gathered first, so the products run over
    contiguous rows."""
    loc = np.empty(BLAS_FRONT + 1)
    for q in range(lo, hi):
        k = nodes[q]
        f0 = ptr[k]
        f = ptr[k + 1] - f0
        ni = nint[k]
        r0 = r_ptr[k]
        if loc.size < f:
            loc = np.empty(f)
        for j in range(ni, f):
            loc[j] = x[cells[f0 + j]]
        if f > BLAS_FRONT and chol:
            # L^T x_I = y - W x_B
            for i in range(ni):
                loc[i] = z[cells[f0 + i]]
            w0 = r0 + ni * ni
            for j in range(f - ni):
                xj = loc[ni + j]
                row = w0 + j * ni
                for i in range(ni):
                    loc[i] -= r_store[row + i] * xj
            for i in range(ni - 1, -1, -1):
                row = r0 + i * ni
                s = loc[i]
                for j in range(i + 1, ni):
                    s -= r_store[row + j] * loc[j]
                loc[i] = s / r_store[row + i]
        elif f > BLAS_FRONT:
            for i in range(ni):
                s = z[cells[f0 + i]]
                row = r0 + i * f
                for j in range(ni, f):
                    s -= r_store[row + j] * loc[j]
                loc[i] = s
        else:
            for p in range(ni - 1, -1, -1):
                row = r0 + p * f
                s = z[cells[f0 + p]]
                for j in range(p + 1, f):
                    s -= r_store[row + j] * loc[j]
                loc[p] = s / r_store[row + p]
        for i in range(ni):
            x[cells[f0 + i]] = loc[i]


@njit(**PARALLEL)
def backward_par(nodes, chunks, ptr, cells, nint, r_store, r_ptr, z, x, chol):
    for t in prange(chunks.size - 1):
        backward_chunk(nodes, chunks[t], chunks[t + 1], ptr, cells, nint, r_store, r_ptr, z, x,
                       chol)

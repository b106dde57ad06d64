"""The streamline kernel: exact cell-by-cell integration of the face field (numba)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._faces import Faces
from ._status import BLOCKED, FLAT, MAXSTEPS, REACHED, TRAPPED

__all__ = ["reach_many", "reach_rows", "reach_rows_par", "run_walk", "trace", "walk"]

#: 1 + a margin far above the exit times' rounding: an axis is passed over
#: only where its exit time exceeds the best one's by more than that.
_PRUNE = 1.0 + 1e-12


@njit(cache=True, nogil=True)
def walk(st, c, s, acc, faces, shape, strides, periodic, spacing, goal, blocked, max_cells,
         substeps, pts, cells):
    """Exact cell-by-cell integration of the face-interpolated descent field.

    The walk state lives in the arguments so that the caller can resume it:
    ``st = [status, flat, n_points, n_cells, steps, kicks]``, ``c`` / ``s`` the
    cell and the position in it, ``acc = [length, world_length]``.  Points and
    cells are written to ``pts`` / ``cells`` (not at all when ``pts`` has one
    row); status -1 means "buffers full, call again".
    """
    nd = shape.shape[0]
    vlo = np.empty(nd)
    vhi = np.empty(nd)
    snew = np.empty(nd)
    sprev = np.empty(nd)
    v0s = np.empty(nd)
    bs = np.empty(nd)
    grow = np.empty(nd)
    q = np.empty(nd)
    ratio = np.empty(nd)
    small = np.empty(nd, dtype=np.bool_)
    inv_h2 = np.empty(nd)
    unit = True  # unit spacing: the world length is the grid length, one root a step
    for a in range(nd):
        inv_h2[a] = 1.0 / (spacing[a] * spacing[a])
        unit = unit and spacing[a] == 1.0
    flat = st[1]
    npts = st[2]
    ncells = st[3]
    steps = st[4]
    kicks = st[5]
    cap_p = pts.shape[0]
    cap_c = cells.shape[0]
    status = -1
    while True:
        if steps >= max_cells and not goal[flat]:
            status = MAXSTEPS
            break
        if cap_p > 1 and (npts + substeps + 2 > cap_p or ncells + 1 > cap_c):
            status = -1
            break
        if goal[flat]:
            seg = 0.0
            wseg = 0.0
            for a in range(nd):
                seg += s[a] * s[a]
                wseg += (s[a] * spacing[a]) ** 2
                s[a] = 0.0
            acc[0] += math.sqrt(seg)
            acc[1] += math.sqrt(wseg)
            if seg > 0.0 and cap_p > 1:
                for a in range(nd):
                    pts[npts, a] = c[a]
                npts += 1
            status = REACHED
            break
        scale = 0.0
        for a in range(nd):
            vlo[a] = faces[flat, a] * inv_h2[a]
            vhi[a] = faces[flat, nd + a] * inv_h2[a]
            scale = max(scale, abs(vlo[a]), abs(vhi[a]))
        if scale == 0.0:
            status = FLAT
            break
        inv = 1.0 / scale
        tmin = np.inf
        axis = -1
        direction = 0
        for a in range(nd):
            lo = vlo[a] * inv
            hi = vhi[a] * inv
            vlo[a] = lo
            vhi[a] = hi
            b = hi - lo
            v0 = lo + b * (s[a] + 0.5)
            if v0 > 0.0 and hi > 0.0:
                d = 0.5 - s[a]
                dr = 1
            elif v0 < 0.0 and lo < 0.0:
                d = -0.5 - s[a]
                dr = -1
            else:
                continue
            # t = ln(v_face / v0) / b = ln(1 + z) / b, z = b d / v0 > -1; t lies
            # beyond w where z < 0 and beyond w / (1 + z) where z > 0, so an
            # axis that cannot beat the best one so far needs no logarithm
            w = d / v0
            z = b * w
            if w > tmin * _PRUNE * (1.0 + z if z > 0.0 else 1.0):
                continue
            if abs(z) < 1e-10:
                t = w * (1.0 - 0.5 * z)
            else:
                t = math.log1p(z) / b
            if t < tmin:
                tmin = t
                axis = a
                direction = dr
        if axis < 0:
            best = 0.0
            for a in range(nd):
                if vhi[a] > best:
                    best = vhi[a]
                    axis = a
                    direction = 1
                if -vlo[a] > best:
                    best = -vlo[a]
                    axis = a
                    direction = -1
            if axis < 0 or kicks > 4 * nd:
                status = TRAPPED
                break
            s[axis] = min(0.5, max(-0.5, s[axis] + direction * 1e-7))
            kicks += 1
            continue
        # s_a(t) = s_a + v0_a (exp(b_a t) - 1) / b_a at t_k = k tmin / K: one
        # expm1 per axis, exp(k y) - 1 = (1 + p)^k - 1 by q_k = q_(k-1) + p (1 + q_(k-1))
        dt = tmin / substeps
        for a in range(nd):
            sprev[a] = s[a]
            b = vhi[a] - vlo[a]
            v0 = vlo[a] + b * (s[a] + 0.5)
            v0s[a] = v0
            bs[a] = b
            y = b * dt
            small[a] = abs(y) < 1e-8
            if small[a]:
                grow[a] = 0.0
                ratio[a] = 0.0
            else:
                grow[a] = math.expm1(y)
                ratio[a] = v0 / b
            q[a] = 0.0
        for k in range(1, substeps + 1):
            t = dt * k
            for a in range(nd):
                if k == substeps and a == axis:
                    snew[a] = 0.5 * direction
                    continue
                if small[a]:
                    move = v0s[a] * t * (1.0 + 0.5 * bs[a] * t)
                else:
                    q[a] += grow[a] * (1.0 + q[a])
                    move = ratio[a] * q[a]
                snew[a] = min(0.5, max(-0.5, s[a] + move))
            seg = 0.0
            wseg = 0.0
            for a in range(nd):
                dd = snew[a] - sprev[a]
                seg += dd * dd
                if not unit:
                    wseg += (dd * spacing[a]) ** 2
                sprev[a] = snew[a]
            root = math.sqrt(seg)
            acc[0] += root
            acc[1] += root if unit else math.sqrt(wseg)
            if cap_p > 1:
                for a in range(nd):
                    pts[npts, a] = c[a] + snew[a]
                npts += 1
        for a in range(nd):
            s[a] = snew[a]
        ci = c[axis] + direction
        if ci < 0 or ci >= shape[axis]:
            if not periodic[axis]:
                status = BLOCKED
                break
            ci = ci % shape[axis]
        nflat = flat + (ci - c[axis]) * strides[axis]
        if blocked[nflat]:
            status = BLOCKED
            break
        wrapped = abs(ci - c[axis]) != 1
        c[axis] = ci
        s[axis] = -0.5 * direction
        flat = nflat
        kicks = 0
        steps += 1
        if cap_p > 1:
            if wrapped:
                for a in range(nd):
                    pts[npts, a] = c[a] + s[a]
                npts += 1
            cells[ncells] = flat
            ncells += 1
    st[0] = status
    st[1] = flat
    st[2] = npts
    st[3] = ncells
    st[4] = steps
    st[5] = kicks


@njit(cache=True, nogil=True)
def trace(x0, faces, shape, strides, periodic, spacing, goal, blocked, max_cells, substeps,
          record):
    """:func:`walk` from the point ``x0`` to its end, its buffers grown as
    needed: (status, points, flat cells, length, world length, the cells'
    coordinates); without ``record``, no points, the first and last cell
    only and no coordinates."""
    nd = shape.shape[0]
    c = np.empty(nd, dtype=np.int64)
    s = np.empty(nd)
    flat = 0
    for a in range(nd):
        ci = math.floor(x0[a] + 0.5)
        c[a] = ci
        s[a] = x0[a] - ci
        flat += ci * strides[a]
    st = np.empty(6, dtype=np.int64)
    st[0] = -1
    st[1] = flat
    st[2] = 1
    st[3] = 1
    st[4] = 0
    st[5] = 0
    acc = np.zeros(2)
    if record:
        pts = np.empty((1024, nd))
        cells = np.empty(256, dtype=np.int64)
        for a in range(nd):
            pts[0, a] = c[a] + s[a]
        cells[0] = flat
    else:
        pts = np.empty((1, nd))
        cells = np.empty(1, dtype=np.int64)
    while True:
        walk(st, c, s, acc, faces, shape, strides, periodic, spacing, goal, blocked, max_cells,
             substeps, pts, cells)
        if st[0] != -1:
            break
        if st[2] + substeps + 2 > pts.shape[0]:
            more = np.empty((2 * pts.shape[0], nd))
            more[: pts.shape[0]] = pts
            pts = more
        if st[3] + 1 > cells.shape[0]:
            longer = np.empty(2 * cells.shape[0], dtype=np.int64)
            longer[: cells.shape[0]] = cells
            cells = longer
    if record:
        n = st[3]
        coords = np.empty((n, nd), dtype=np.int64)
        for i in range(n):
            for a in range(nd):
                coords[i, a] = (cells[i] // strides[a]) % shape[a]
        return st[0], pts[: st[2]].copy(), cells[:n].copy(), acc[0], acc[1], coords
    ends = np.empty(2, dtype=np.int64)
    ends[0] = flat
    ends[1] = st[1]
    return st[0], pts, ends, acc[0], acc[1], np.empty((0, nd), dtype=np.int64)


@njit(cache=True, nogil=True)
def reach_rows(x0s, lo, hi, out, faces, shape, strides, periodic, spacing, goal, blocked,
               max_cells):
    """``out[i]``: the status of :func:`trace` (one substep, nothing
    recorded) from row ``i`` of ``x0s``, for ``lo <= i < hi``."""
    for i in range(lo, hi):
        st = trace(x0s[i], faces, shape, strides, periodic, spacing, goal, blocked, max_cells,
                   1, False)
        out[i] = st[0]


@njit(cache=True, nogil=True, parallel=True)
def reach_rows_par(x0s, out, faces, shape, strides, periodic, spacing, goal, blocked,
                   max_cells, chunks):
    """:func:`reach_rows` over every row, in ``chunks`` contiguous runs, one
    per thread."""
    n = x0s.shape[0]
    for k in prange(chunks):
        reach_rows(x0s, n * k // chunks, n * (k + 1) // chunks, out, faces, shape, strides,
                   periodic, spacing, goal, blocked, max_cells)


def reach_many(fc: Faces, x0s: np.ndarray, max_cells: int, workers: int) -> np.ndarray:
    """The walk's status from each row of ``x0s`` (float64, ``(M, ndim)``),
    on ``workers`` threads (the serial kernel on one: no parallel region)."""
    out = np.empty(x0s.shape[0], dtype=np.int64)
    args = (fc.values, fc.shape, fc.strides, fc.periodic, fc.spacing, fc.goal, fc.blocked,
            max_cells)
    chunks = min(workers, x0s.shape[0])
    if chunks > 1:
        reach_rows_par(x0s, out, *args, chunks)
    else:
        reach_rows(x0s, 0, x0s.shape[0], out, *args)
    return out


def run_walk(fc: Faces, x0: np.ndarray, max_cells: int, substeps: int):
    """Run the walk kernel from point ``x0`` (:func:`trace`), recording it.

    Returns (status, points, flat cells, length, world length, the cells'
    coordinates).
    """
    status, pts, cells, length, wlength, coords = trace(
        x0, fc.values, fc.shape, fc.strides, fc.periodic, fc.spacing, fc.goal, fc.blocked,
        max_cells, substeps, True)
    return int(status), pts, cells, float(length), float(wlength), coords

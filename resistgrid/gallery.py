"""Canonical, seeded problems shared by doctests, tests, benchmarks and notebooks."""

from __future__ import annotations

import numpy as np

from ._validation import check_integer
from .grid import FREE, GOAL, OBSTACLE, SOURCE, Grid

__all__ = ["boxes", "chain", "corridor", "maze", "problem_a", "problem_b", "room", "rooms",
           "u_trap"]


def chain(n: int = 10, *, spacing: float = 1.0) -> Grid:
    """A 1-D chain: a goal at cell 0, a source at cell ``n - 1``.

    Its exact potential is linear, ``phi[i] = i / (n - 1)``.

    >>> import resistgrid as rg
    >>> rg.gallery.chain(5).labels.tolist()
    [2, 0, 0, 0, 3]
    """
    n = check_integer("n", n, minimum=2)
    labels = np.zeros(n, dtype=np.int8)
    labels[0] = GOAL
    labels[-1] = SOURCE
    return Grid(labels, spacing=spacing)


def corridor(length: int = 40, width: int = 1, *, wall: int = 1) -> Grid:
    """A straight corridor ``width`` cells wide, walled by obstacles; goal at its left end."""
    labels = np.full((width + 2 * wall, length + 2 * wall), OBSTACLE, dtype=np.int8)
    labels[wall : wall + width, wall : wall + length] = FREE
    labels[wall : wall + width, wall] = GOAL
    return Grid(labels)


def u_trap(n: int = 32) -> Grid:
    """A square room with a U-shaped obstacle opening away from the goal.

    The classic local-minimum trap of ordinary potential fields; the goal is
    on the far side of the U's closed end.
    """
    labels = np.zeros((n, n), dtype=np.int8)
    a, b = n // 4, 3 * n // 4
    labels[a:b, a] = OBSTACLE  # left arm
    labels[a:b, b] = OBSTACLE  # right arm
    labels[b, a : b + 1] = OBSTACLE  # closed bottom
    labels[n - 3, n // 2] = GOAL if labels[n - 3, n // 2] == FREE else labels[n - 3, n // 2]
    if not (labels == GOAL).any():  # pragma: no cover - tiny n
        labels[-1, -1] = GOAL
    return Grid(labels)


def room(n: int = 16, *, goal=None) -> Grid:
    """An empty ``n x n`` room with one goal (default: near a corner)."""
    labels = np.zeros((n, n), dtype=np.int8)
    g = (n // 4, n // 4) if goal is None else tuple(goal)
    labels[g] = GOAL
    return Grid(labels)


def boxes(
    shape=(256, 256), *, fraction: float = 0.2, box: int | None = None, seed: int = 0
) -> Grid:
    """A box-obstacle field of any dimension (the benchmark problem).

    Random axis-aligned boxes cover about ``fraction`` of the cells; the goal
    is the free cell nearest the centre.  Seeded and deterministic.
    """
    shape = tuple(int(s) for s in shape)
    rng = np.random.default_rng(seed)
    labels = np.zeros(shape, dtype=np.int8)
    box = box or max(2, min(shape) // 16)
    ncell = int(np.prod(shape))
    nbox = max(1, int(fraction * ncell / box ** len(shape)))
    lo = (rng.random((nbox, len(shape))) * np.array(shape)).astype(int)
    for corner in lo:
        sl = tuple(slice(c, c + box) for c in corner)
        labels[sl] = OBSTACLE
    centre = tuple(s // 2 for s in shape)
    free = np.argwhere(labels == FREE)
    g = free[np.argmin(((free - np.array(centre)) ** 2).sum(axis=1))]
    labels[tuple(g)] = GOAL
    return Grid(labels)


def maze(cells: int = 20, *, corridor: int = 1, seed: int = 0, ndim: int = 2) -> Grid:
    """A perfect maze (a random spanning tree) with corridors ``corridor`` wide.

    The grid has ``cells * (corridor + 1) + 1`` cells per side, along each of
    ``ndim`` axes; the goal is the first corridor cell (``(1, 1, ...)``), so
    the farthest cells are reached only along paths of thousands of cells
    for large ``cells``.  Built by a randomised depth-first search
    (iterative, seeded).

    >>> import resistgrid as rg
    >>> g = rg.gallery.maze(4, seed=1)
    >>> g.shape
    (9, 9)
    >>> rg.gallery.maze(10, ndim=3).shape      # a 3-D maze of 1-cell corridors
    (21, 21, 21)
    """
    cells = check_integer("cells", cells, minimum=1)
    corridor = check_integer("corridor", corridor, minimum=1)
    ndim = check_integer("ndim", ndim, minimum=1)
    rng = np.random.default_rng(seed)
    step = corridor + 1
    n = cells * step + 1
    labels = np.full((n,) * ndim, OBSTACLE, dtype=np.int8)
    visited = np.zeros((cells,) * ndim, dtype=bool)
    start = (0,) * ndim
    stack = [start]
    visited[start] = True

    def carve(lo, hi):
        labels[tuple(slice(a, b) for a, b in zip(lo, hi))] = FREE

    def room_box(c):
        lo = [1 + x * step for x in c]
        return lo, [x + corridor for x in lo]

    carve(*room_box(start))
    # the 2-D order of moves (right, down, left, up) kept, so seeds draw the same mazes
    moves = [tuple(s if i == a else 0 for i in range(ndim))
             for s in (1, -1) for a in reversed(range(ndim))]
    while stack:  # one iteration per maze cell, not per grid cell
        c = stack[-1]
        nb = [tuple(x + d for x, d in zip(c, m)) for m in moves]
        nb = [q for q in nb if all(0 <= x < cells for x in q) and not visited[q]]
        if not nb:
            stack.pop()
            continue
        q = nb[int(rng.integers(len(nb)))]
        visited[q] = True
        lo_c, hi_c = room_box(c)
        lo_q, hi_q = room_box(q)
        carve(*room_box(q))
        # open the wall between the two corridor cells
        carve([min(a, b) for a, b in zip(lo_c, lo_q)], [max(a, b) for a, b in zip(hi_c, hi_q)])
        stack.append(q)
    labels[(1,) * ndim] = GOAL
    return Grid(labels)


def rooms(shape=(64, 64, 64), *, room: int = 8, seed: int = 0, goal=None) -> Grid:
    """Rooms joined by 1-cell doors, in any dimension.

    Walls one cell thick split every axis into rooms of ``room`` cells (the
    last room along an axis takes what is left); every wall between two
    neighbouring rooms has exactly one door, a single free cell at a seeded
    random place.  The goal (default: the centre of the first room, in the
    corner of the grid) makes the far rooms the deepest: the potential
    drops by orders of magnitude at every door.

    >>> import resistgrid as rg
    >>> g = rg.gallery.rooms((17, 17, 17), room=8)
    >>> g.shape, int((g.labels == rg.OBSTACLE).sum())     # 3 walls, 12 doors
    ((17, 17, 17), 805)
    """
    shape = tuple(check_integer("shape", s, minimum=1) for s in np.atleast_1d(shape))
    room = check_integer("room", room, minimum=1)
    rng = np.random.default_rng(seed)
    step = room + 1
    labels = np.zeros(shape, dtype=np.int8)
    walls = [np.arange(room, n - 1, step) for n in shape]  # a room after every wall
    for a, w in enumerate(walls):
        sl = [slice(None)] * len(shape)
        sl[a] = w
        labels[tuple(sl)] = OBSTACLE
    counts = [len(w) + 1 for w in walls]
    for a, w in enumerate(walls):
        for r in np.ndindex(*counts):
            if r[a] >= len(w):
                continue
            door = []
            for b, n in enumerate(shape):
                if b == a:
                    door.append(int(w[r[a]]))
                    continue
                lo = r[b] * step
                hi = min(lo + room, n)
                door.append(int(rng.integers(lo, hi)))
            labels[tuple(door)] = FREE
    if goal is None:
        goal = tuple(min(room, n) // 2 for n in shape)
    labels[tuple(goal)] = GOAL
    return Grid(labels)


def problem_a(*, two_goals: bool = False):
    """Problem A of Connolly & Grupen (1992), the two-link arm: see
    :func:`resistgrid.arm.problem_a`.

    >>> import resistgrid as rg
    >>> rg.gallery.problem_a().name
    'A'
    """
    from .arm import problem_a as _problem_a

    return _problem_a(two_goals=two_goals)


def problem_b():
    """Problem B of Connolly & Grupen (1992), two goals and starts with no path: see
    :func:`resistgrid.arm.problem_b`.

    >>> import resistgrid as rg
    >>> len(rg.gallery.problem_b().no_path_starts)
    2
    """
    from .arm import problem_b as _problem_b

    return _problem_b()

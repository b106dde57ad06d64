"""The n-D label grid: which cells are free, obstacles, goals or sources."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ._validation import check_finite_positive, check_per_axis, normalise_cell
from .exceptions import GridError, ParameterError

__all__ = ["FREE", "GOAL", "Grid", "OBSTACLE", "SOURCE", "LABEL_NAMES"]

FREE = 0
OBSTACLE = 1
GOAL = 2
SOURCE = 3
LABEL_NAMES = {FREE: "free", OBSTACLE: "obstacle", GOAL: "goal", SOURCE: "source"}


def check_grid(name: str, value) -> Grid:
    """``value``, or a :class:`~resistgrid.exceptions.ParameterError` naming
    ``name`` where it is not a :class:`Grid`."""
    if not isinstance(value, Grid):
        raise ParameterError(f"{name} must be a resistgrid Grid; got {type(value).__name__}")
    return value


def _as_labels(labels) -> np.ndarray:
    arr = np.asarray(labels)
    if arr.ndim == 0:
        raise GridError("labels must be an array with at least one axis; got a 0-d value")
    if arr.size == 0:
        raise GridError(f"labels must not be empty; got shape {arr.shape}")
    if arr.dtype == bool:
        arr = arr.astype(np.int8)
    elif arr.dtype.kind == "f":
        if not np.isfinite(arr).all():
            raise GridError("labels must be finite integers in {0, 1, 2, 3}; got NaN or inf")
        if not np.array_equal(arr, np.round(arr)):
            raise GridError("labels must be integers in {0, 1, 2, 3}; got non-integral floats")
    elif arr.dtype.kind not in "iu":
        raise GridError(f"labels must be an integer array; got dtype {arr.dtype}")
    bad = (arr < FREE) | (arr > SOURCE)
    if bad.any():
        vals = np.unique(arr[bad])[:5]
        raise GridError(
            "labels must take values in {0 (free), 1 (obstacle), 2 (goal), 3 (source)}; "
            f"got {', '.join(str(v) for v in vals.tolist())}"
        )
    out = arr.astype(np.int8, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Grid:
    """An n-D grid of labelled cells, the domain of a resistive-grid planner.

    Parameters
    ----------
    labels : array_like of int, any dimension >= 1
        ``FREE`` (0), ``OBSTACLE`` (1), ``GOAL`` (2) or ``SOURCE`` (3) per cell.
        Sources are held at the high rail under every boundary condition.
    periodic : bool or sequence of bool, keyword-only
        Whether each axis wraps around (a revolute joint).  One bool applies to
        every axis.
    spacing : float or sequence of float, keyword-only
        Cell size along each axis (metres, radians, ...).
    conductance : float or sequence of arrays, keyword-only
        The nominal conductance in siemens of an edge (scalar), or one array
        per axis with the conductance of every cell pair along that axis:
        shape ``labels.shape`` with axis ``a`` of length ``n_a - 1`` (or
        ``n_a`` if the axis is periodic, the last pair wrapping to cell 0).
        Wall edges take the scalar ``conductance_scale``.
    resolution, origin : optional, keyword-only
        Map metadata: metres per cell, and the world pose ``(x, y, yaw)`` of
        the lower-left corner of the map (ROS map_server's convention).
        :func:`resistgrid.io.cell_to_world` and
        :func:`resistgrid.io.world_to_cell` convert with them.

    Notes
    -----
    Edge conductances are scaled by the spacing like a sheet (2-D) or block
    (3-D) of resistive material: along axis :math:`a`,
    :math:`G_a = g \\prod_b h_b / h_a^2`, so that Kirchhoff's current law at
    a free node is the finite-difference Laplace equation
    :math:`\\sum_a (\\phi_{i+e_a} - 2\\phi_i + \\phi_{i-e_a}) / h_a^2 = 0`.

    Examples
    --------
    >>> import numpy as np
    >>> import resistgrid as rg
    >>> g = rg.Grid(np.zeros((3, 4), dtype=int)).with_goals([(1, 1)])
    >>> g.shape, g.periodic, int((g.labels == rg.GOAL).sum())
    ((3, 4), (False, False), 1)
    """

    labels: np.ndarray
    periodic: tuple[bool, ...] = field(default=False)
    spacing: tuple[float, ...] = field(default=1.0)
    conductance: object = field(default=1.0, repr=False)
    resolution: float | None = None
    origin: tuple[float, ...] | None = None

    def __post_init__(self):
        labels = _as_labels(self.labels)
        object.__setattr__(self, "labels", labels)
        nd = labels.ndim
        per = check_per_axis("periodic", self.periodic, nd, kind=bool)
        object.__setattr__(self, "periodic", per)
        sp = check_per_axis("spacing", self.spacing, nd, kind=float)
        check_finite_positive("spacing", sp)
        object.__setattr__(self, "spacing", sp)
        object.__setattr__(self, "conductance", self._check_conductance(self.conductance))
        if self.resolution is not None:
            check_finite_positive("resolution", self.resolution)

    # -- conductances -------------------------------------------------------
    def pair_shape(self, axis: int) -> tuple[int, ...]:
        """Shape of the per-pair conductance array along ``axis``."""
        n = self.shape[axis]
        m = n if self.periodic[axis] else n - 1
        return self.shape[:axis] + (m,) + self.shape[axis + 1 :]

    def _check_conductance(self, cond):
        if not isinstance(cond, (list, tuple)) and np.ndim(cond) == 0:
            check_finite_positive("conductance", cond)
            return float(cond)
        arrays = list(cond)
        if len(arrays) != self.ndim:
            raise ParameterError(
                f"conductance must be a scalar or one array per axis ({self.ndim}); "
                f"got {len(arrays)} arrays"
            )
        out = []
        for a, arr in enumerate(arrays):
            arr = np.asarray(arr, dtype=np.float64)
            want = self.pair_shape(a)
            if arr.shape != want:
                raise ParameterError(
                    f"conductance[{a}] must have shape {want} (cell pairs along axis {a}); "
                    f"got {arr.shape}"
                )
            arr = check_finite_positive(f"conductance[{a}]", arr).copy()
            arr.setflags(write=False)
            out.append(arr)
        return tuple(out)

    @property
    def conductance_scale(self) -> float:
        """The nominal (scalar) edge conductance in siemens."""
        if isinstance(self.conductance, float):
            return self.conductance
        return 1.0

    def axis_scale(self, axis: int) -> float:
        """Spacing factor of axis ``axis``: prod(h) / h_axis**2."""
        h = np.asarray(self.spacing)
        return float(np.prod(h) / h[axis] ** 2)

    def edge_conductances(self) -> tuple[np.ndarray, ...]:
        """Nominal per-pair conductances along every axis, spacing applied."""
        out = []
        for a in range(self.ndim):
            if isinstance(self.conductance, float):
                g = np.full(self.pair_shape(a), self.conductance * self.axis_scale(a))
            else:
                g = self.conductance[a] * self.axis_scale(a)
            out.append(g)
        return tuple(out)

    # -- basic properties ----------------------------------------------------
    @property
    def shape(self) -> tuple[int, ...]:
        return self.labels.shape

    @property
    def ndim(self) -> int:
        return self.labels.ndim

    @property
    def size(self) -> int:
        return self.labels.size

    @property
    def free(self) -> np.ndarray:
        return self.labels == FREE

    @property
    def obstacles(self) -> np.ndarray:
        return self.labels == OBSTACLE

    @property
    def goals(self) -> np.ndarray:
        return self.labels == GOAL

    @property
    def sources(self) -> np.ndarray:
        return self.labels == SOURCE

    def counts(self) -> dict[str, int]:
        """Number of cells of each label."""
        c = np.bincount(self.labels.ravel(), minlength=4)
        return {LABEL_NAMES[i]: int(c[i]) for i in range(4)}

    def replace(self, **changes) -> Grid:
        """A copy with some fields changed (labels re-validated)."""
        kw = dict(
            labels=self.labels,
            periodic=self.periodic,
            spacing=self.spacing,
            conductance=self.conductance,
            resolution=self.resolution,
            origin=self.origin,
        )
        kw.update(changes)
        labels = kw.pop("labels")
        return Grid(labels, **kw)

    # -- editing -------------------------------------------------------------
    def _set(self, cells: Iterable[Sequence[int]], value: int, name: str) -> Grid:
        cells = list(cells)
        if len(cells) and np.ndim(cells[0]) == 0:
            cells = [cells]  # a single cell given as a flat tuple
        labels = self.labels.copy()
        for c in cells:
            idx = normalise_cell(name, c, self.shape)
            if labels[idx] == OBSTACLE and value in (GOAL, SOURCE):
                raise GridError(f"{name} {idx} lies inside an obstacle")
            labels[idx] = value
        return self.replace(labels=labels)

    def with_goals(self, cells: Iterable[Sequence[int]]) -> Grid:
        """A new Grid with the given array-index cells labelled ``GOAL``.

        A cell inside an obstacle is refused.
        """
        return self._set(cells, GOAL, "goal")

    def with_sources(self, cells: Iterable[Sequence[int]]) -> Grid:
        """A new Grid with the given cells labelled ``SOURCE`` (high rail)."""
        return self._set(cells, SOURCE, "source")

    def with_obstacles(self, mask: npt.ArrayLike) -> Grid:
        """A new Grid with every cell of the boolean ``mask`` an obstacle."""
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != self.shape:
            raise ParameterError(f"mask must have the grid's shape {self.shape}; got {mask.shape}")
        labels = self.labels.copy()
        labels[mask] = OBSTACLE
        return self.replace(labels=labels)

    @classmethod
    def from_masks(
        cls,
        obstacles: npt.ArrayLike,
        goals: npt.ArrayLike | None = None,
        sources: npt.ArrayLike | None = None,
        **kwargs,
    ) -> Grid:
        """Build a Grid from boolean masks (goals and sources override obstacles).

        Examples
        --------
        >>> import numpy as np, resistgrid as rg
        >>> obs = np.zeros((2, 3), bool); obs[0, 0] = True
        >>> goal = np.zeros((2, 3), bool); goal[1, 2] = True
        >>> rg.Grid.from_masks(obs, goal).labels.tolist()
        [[1, 0, 0], [0, 0, 2]]
        """
        obs = np.asarray(obstacles, dtype=bool)
        labels = np.where(obs, OBSTACLE, FREE).astype(np.int8)
        for name, m, val in (("goals", goals, GOAL), ("sources", sources, SOURCE)):
            if m is None:
                continue
            m = np.asarray(m, dtype=bool)
            if m.shape != obs.shape:
                raise ParameterError(f"{name} must have shape {obs.shape}; got {m.shape}")
            labels[m] = val
        return cls(labels, **kwargs)

    @classmethod
    def from_free_mask(cls, free: npt.ArrayLike, **kwargs) -> Grid:
        """Build a Grid whose obstacles are the cells where ``free`` is False."""
        return cls.from_masks(~np.asarray(free, dtype=bool), **kwargs)

    def __repr__(self) -> str:
        c = self.counts()
        return (
            f"Grid(shape={self.shape}, periodic={self.periodic}, spacing={self.spacing}, "
            f"free={c['free']}, obstacle={c['obstacle']}, goal={c['goal']}, "
            f"source={c['source']})"
        )

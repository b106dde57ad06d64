"""The face-interpolated gradient of a field at continuous points."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ..exceptions import GridError, ParameterError
from ._faces import descent_faces
from ._robust import choose_field
from ._sample import sample

if TYPE_CHECKING:  # pragma: no cover
    from ..field import Field

__all__ = ["sample_gradient"]


def sample_gradient(
    field: Field,
    points: npt.ArrayLike,
    *,
    robust: bool | str = False,
) -> np.ndarray:
    """The face-interpolated gradient of a field at continuous points.

    Parameters
    ----------
    field : Field
    points : array_like, shape (ndim,) or (M, ndim)
        Continuous array-index coordinates (cell ``(i, j)`` is centred on
        ``(i, j)``).  Periodic axes wrap; on other axes a point must lie in
        ``[-1/2, n - 1/2)``.
    robust : {False, True, "auto"}, keyword-only
        Whether to use the precision-robust potential (as in
        :func:`streamline`).  A :class:`~resistgrid.precision.RobustField`
        is always sampled in its robust form.

    Returns
    -------
    ndarray, shape (ndim,) or (M, ndim)
        For a plain field, :math:`\\nabla\\phi` in V per unit of ``spacing``:
        the negative of the velocity that :func:`streamline` follows.  For a
        robust field, :math:`\\nabla\\phi / (V_{high} - \\phi)`, i.e. the
        gradient of :math:`-\\ln u`: the same direction, with magnitude of
        order one however close :math:`\\phi` is to the high rail.

    Raises
    ------
    GridError
        If a point lies outside a non-periodic axis.
    ParameterError
        If the points have the wrong shape or are not finite.

    Notes
    -----
    Component :math:`a` inside cell :math:`c` is the linear interpolation
    between the cell's two faces along axis :math:`a` of the difference
    quotients :math:`(\\phi_{c+e_a} - \\phi_c)/h_a` and
    :math:`(\\phi_c - \\phi_{c-e_a})/h_a`, with 0 on open (Neumann) edges: it
    is continuous in the normal component across every face, and its
    normal component points out of a Dirichlet obstacle and vanishes on a
    Neumann one.

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> f = rg.solve(rg.gallery.chain(5), method="direct")   # phi = x / 4
    >>> rg.paths.sample_gradient(f, [[1.0], [2.3]]).ravel().tolist()
    [0.25, 0.25]
    """
    pts = np.asarray(points, dtype=np.float64)
    single = pts.ndim == 1
    pts2 = np.atleast_2d(pts)
    grid = field.grid
    if pts2.ndim != 2 or pts2.shape[1] != grid.ndim:
        raise ParameterError(f"points must have shape (M, {grid.ndim}); got {pts.shape}")
    if not np.isfinite(pts2).all():
        raise ParameterError("points must be finite; got NaN or inf")
    cells = np.floor(pts2 + 0.5)
    for a, n in enumerate(grid.shape):
        if not grid.periodic[a] and ((cells[:, a] < 0) | (cells[:, a] >= n)).any():
            bad = pts2[(cells[:, a] < 0) | (cells[:, a] >= n)][0]
            raise GridError(f"point {tuple(bad.tolist())} lies outside the grid of shape "
                            f"{grid.shape} along axis {a}")
    used = choose_field(field, robust)
    fc = descent_faces(used)
    out = np.empty_like(pts2)
    sample(np.ascontiguousarray(pts2), fc.values, fc.shape, fc.strides, fc.periodic,
           fc.spacing, out)
    if fc.representation == "phi" and used.network.high < used.network.low:
        return out[0] if single else out  # faces descend towards the (higher) goal rail
    out = -out
    return out[0] if single else out

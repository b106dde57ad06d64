"""Joint angles and the cells of the configuration-space torus.

Each joint axis of ``n`` cells covers ``[-pi, pi)``; the centre of cell ``i``
is at ``theta = -pi + (i + 1/2) 2 pi / n``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

__all__ = ["TWO_PI", "angles_to_index", "index_to_angles", "wrap_angle"]

#: One turn (rad).
TWO_PI = 2.0 * np.pi


def wrap_angle(theta: npt.ArrayLike) -> np.ndarray:
    """Angles wrapped into ``[-pi, pi)``.

    >>> import numpy as np
    >>> from resistgrid.arm import wrap_angle
    >>> np.round(wrap_angle([np.pi, -np.pi, 3 * np.pi / 2]), 6).tolist()
    [-3.141593, -3.141593, -1.570796]
    """
    t = np.asarray(theta, dtype=np.float64)
    r = (t + np.pi) % TWO_PI - np.pi
    # just below -pi, (t + pi) % 2 pi rounds up to 2 pi itself: that is -pi
    return r - TWO_PI * (r >= np.pi)


def angles_to_index(q: npt.ArrayLike, n: int | Sequence[int]) -> np.ndarray:
    """Continuous array-index coordinates of configurations (radians).

    The centre of cell ``i`` of an axis with ``n`` cells is at
    ``theta = -pi + (i + 0.5) * 2 pi / n``, so cell centres map to integers.
    Angles are wrapped first; the result lies in ``[-0.5, n - 0.5)``.

    >>> import numpy as np
    >>> from resistgrid.arm import angles_to_index
    >>> angles_to_index([-np.pi + np.pi / 8, 0.0], 8).tolist()
    [0.0, 3.5]
    """
    q = wrap_angle(q)
    nn = np.broadcast_to(np.asarray(n, dtype=np.float64), q.shape[-1:] if q.ndim else ())
    x = (q + np.pi) * nn / TWO_PI - 0.5
    return np.where(x >= nn - 0.5, x - nn, x)


def index_to_angles(idx: npt.ArrayLike, n: int | Sequence[int]) -> np.ndarray:
    """Configurations (radians, wrapped to ``[-pi, pi)``) of array-index coordinates."""
    idx = np.asarray(idx, dtype=np.float64)
    nn = np.broadcast_to(np.asarray(n, dtype=np.float64), idx.shape[-1:] if idx.ndim else ())
    return wrap_angle(-np.pi + (idx + 0.5) * TWO_PI / nn)

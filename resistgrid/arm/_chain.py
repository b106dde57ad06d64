"""The kinematic chain of a planar arm: link lengths, base and joint positions.

Joint ``k`` turns link ``k`` by ``theta_k`` relative to link ``k - 1``; the
absolute angle of link ``k`` is ``phi_k = theta_0 + ... + theta_k``, and each
joint is the previous one plus one link.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._validation import check_positive
from ..exceptions import ParameterError

__all__ = ["chain_joints", "check_base", "check_lengths", "check_point"]


def check_lengths(lengths) -> tuple[float, ...]:
    """Link lengths: a non-empty sequence of finite numbers > 0 (m)."""
    try:
        vals = tuple(lengths)
    except TypeError:
        vals = None
    if not vals or isinstance(lengths, (str, bytes)):
        raise ParameterError(
            f"lengths must be a non-empty sequence of link lengths (m); got {lengths!r}")
    return tuple(check_positive(f"lengths[{i}]", v) for i, v in enumerate(vals))


def check_point(name: str, point) -> tuple[float, float]:
    """A finite workspace point ``(x, y)`` (m)."""
    try:
        b = tuple(float(x) for x in point)
    except (TypeError, ValueError):
        b = ()
    if len(b) != 2 or not np.isfinite(b).all():
        raise ParameterError(f"{name} must be a finite workspace point (x, y); got {point!r}")
    return b


def check_base(base) -> tuple[float, float]:
    """The workspace position of joint 0: a finite point ``(x, y)`` (m)."""
    return check_point("base", base)


def chain_joints(base: Sequence[float], lengths: Sequence[float], q: np.ndarray) -> np.ndarray:
    """Joint positions ``(..., n + 1, 2)`` of a chain at configurations ``q`` ``(..., n)``.

    Row 0 is the base, row ``k + 1`` the distal end of link ``k``; each is
    the previous plus one link, accumulated from the base out.
    """
    phi = np.cumsum(q, axis=-1)
    ell = np.asarray(lengths, dtype=np.float64)
    steps = np.stack([ell * np.cos(phi), ell * np.sin(phi)], axis=-1)
    b = np.broadcast_to(np.asarray(base, dtype=np.float64), steps.shape[:-2] + (1, 2))
    return np.cumsum(np.concatenate([b, steps], axis=-2), axis=-2)

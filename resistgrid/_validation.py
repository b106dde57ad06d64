"""Shared argument checks.  Every message names the parameter, what was
expected and what was given."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence

import numpy as np

from .exceptions import GridError, ParameterError, ProblemTooLargeError

__all__ = [
    "available_memory",
    "check_choice",
    "check_finite_positive",
    "check_integer",
    "check_integer_choice",
    "check_mask",
    "check_memory",
    "check_nonnegative",
    "check_number",
    "check_per_axis",
    "check_positive",
    "check_tol",
    "check_workers",
    "normalise_cell",
]


def check_choice(name: str, value, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise ParameterError."""
    if not isinstance(value, str) or value not in choices:
        valid = ", ".join(repr(c) for c in choices)
        raise ParameterError(f"{name} must be one of {valid}; got {value!r}")
    return value


def check_tol(tol, name: str = "tol") -> float:
    """A strictly positive finite tolerance."""
    try:
        t = float(tol)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a positive number; got {tol!r}") from None
    if not np.isfinite(t) or t <= 0:
        raise ParameterError(f"{name} must be a positive finite number; got {tol!r}")
    return t


def check_workers(workers) -> int:
    """Threads for the multigrid: a positive integer, or None for every
    thread numba has (``NUMBA_NUM_THREADS``, the CPU count by default);
    capped at that."""
    import numba

    most = int(numba.config.NUMBA_NUM_THREADS)
    if workers is None:
        return most
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ParameterError(f"workers must be a positive integer or None; got {workers!r}")
    return min(int(workers), most)


def check_finite_positive(name: str, values) -> np.ndarray:
    """A float64 array whose entries are finite and > 0."""
    arr = np.asarray(values, dtype=np.float64)
    bad = ~np.isfinite(arr) | (arr <= 0)
    if bad.any():
        first = np.argwhere(bad)[0]
        where = tuple(int(i) for i in first) if arr.ndim else ()
        raise ParameterError(
            f"{name} must be finite and > 0 everywhere; got {arr[tuple(first)]!r}"
            + (f" at index {where}" if where else "")
        )
    return arr


def _real(value) -> float | None:
    """``value`` as a finite float, or None (a bool or a string is not a number)."""
    if isinstance(value, (bool, str, bytes)):
        return None
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond float's range
        return None
    return x if math.isfinite(x) else None


def check_positive(name: str, value) -> float:
    """A finite number > 0, as a float."""
    x = _real(value)
    if x is None or x <= 0:
        raise ParameterError(f"{name} must be a finite number > 0; got {value!r}")
    return x


def check_nonnegative(name: str, value) -> float:
    """A finite number >= 0, as a float."""
    x = _real(value)
    if x is None or x < 0:
        raise ParameterError(f"{name} must be a finite number >= 0; got {value!r}")
    return x


def check_integer(name: str, value, *, minimum: int | None = None) -> int:
    """A whole number (``4`` or ``4.0``, not ``True``) of at most 64 bits, at
    least ``minimum`` if given."""
    if type(value) is int:
        whole = value  # exact, however large
    else:
        x = _real(value)
        whole = int(x) if x is not None and x.is_integer() else None
    least = "" if minimum is None else f" >= {minimum}"
    if whole is None or (minimum is not None and whole < minimum):
        raise ParameterError(f"{name} must be an integer{least}; got {value!r}")
    if not -_INT64 <= whole < _INT64:
        raise ParameterError(f"{name} must be an integer{least} of at most 64 bits (below "
                             f"2**63); got {value!r}")
    return whole


#: Integers go to compiled kernels as 64-bit signed values.
_INT64 = 2**63


def check_integer_choice(name: str, value, choices: Sequence[int]) -> int:
    """A whole number (``3`` or ``3.0``, not ``True``) that is one of ``choices``."""
    x = _real(value)
    if x is None or not x.is_integer() or int(x) not in choices:
        valid = ", ".join(str(c) for c in choices)
        raise ParameterError(f"{name} must be one of {valid}; got {value!r}")
    return int(x)


def _interval(low: float, high: float) -> str:
    """``low <= x <= high`` in words, either bound possibly infinite."""
    if np.isfinite(low) and np.isfinite(high):
        return f"a number in [{low:g}, {high:g}]"
    if np.isfinite(low):
        return f"a number >= {low:g}"
    if np.isfinite(high):
        return f"a number <= {high:g}"
    return "a finite number"


def check_number(name: str, value, *, low: float = -np.inf, high: float = np.inf,
                 what: str | None = None) -> float:
    """A finite number in ``[low, high]`` (either bound may be left open), as a
    float; ``what`` names the expected value in the message (``"a finite
    voltage"``), by default the interval."""
    x = _real(value)
    if x is None or not low <= x <= high:
        raise ParameterError(f"{name} must be {what or _interval(low, high)}; got {value!r}")
    return x


def check_mask(name: str, value, shape: tuple[int, ...], of: str = "the network's") -> np.ndarray:
    """A boolean array of ``shape`` (``of`` names whose shape it is)."""
    arr = np.asarray(value)
    if arr.dtype != bool or arr.shape != tuple(shape):
        raise ParameterError(f"{name} must be a boolean mask of {of} shape {tuple(shape)}; "
                             f"got dtype {arr.dtype} and shape {arr.shape}")
    return arr


def check_per_axis(name: str, value, ndim: int, *, kind=float) -> tuple:
    """Broadcast a scalar or a length-``ndim`` sequence to a tuple."""
    if np.ndim(value) == 0:
        return tuple(kind(value) for _ in range(ndim))
    vals = tuple(value)
    if len(vals) != ndim:
        raise GridError(
            f"{name} must be a scalar or have one entry per axis ({ndim}); "
            f"got {len(vals)} entries"
        )
    return tuple(kind(v) for v in vals)


def normalise_cell(name: str, cell: Iterable, shape: tuple[int, ...]) -> tuple[int, ...]:
    """An in-bounds integer array-index tuple."""
    try:
        idx = tuple(int(c) for c in cell)
        if any(float(c) != int(c) for c in cell):
            raise ValueError
    except (TypeError, ValueError):
        raise GridError(
            f"{name} must be a tuple of {len(shape)} integer array indices; got {cell!r}"
        ) from None
    if len(idx) != len(shape):
        raise GridError(
            f"{name} must have {len(shape)} indices for a grid of shape {shape}; "
            f"got {cell!r}"
        )
    for i, n in zip(idx, shape):
        if not 0 <= i < n:
            raise GridError(
                f"{name} {idx} lies outside the grid of shape {shape}"
            )
    return idx


def available_memory() -> int:
    """Bytes of memory available to this process (MemAvailable, else total)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - exotic OS
        return 2**40


def check_memory(what: str, nbytes: float, *, fraction: float = 0.8) -> None:
    """Refuse, before allocating, a job estimated to need ``nbytes``."""
    avail = available_memory()
    if nbytes > fraction * avail:
        raise ProblemTooLargeError(
            f"{what} needs an estimated {nbytes / 2**30:.1f} GiB but only "
            f"{avail / 2**30:.1f} GiB of memory is available; use a smaller grid "
            f"or an iterative method"
        )

"""Shortest round-trip decimal text of many floats at once (compiled).

:func:`format_floats` writes each value exactly as Python's ``repr`` does --
the shortest decimal string that reads back as the same double, the closest
such string when several are as short, in ``repr``'s layout -- so netlists
keep every bit of every resistance whichever path wrote them.  It is about 20
times faster than calling ``repr`` per value, which matters for netlists of
millions of resistors that all differ (a tolerance or mismatch study).
"""

from __future__ import annotations

import functools
import math
from fractions import Fraction

import numpy as np
from numba import njit

__all__ = ["FAST_RANGE", "WIDTH", "format_floats"]

#: Bytes per formatted value (NUL padded); ``repr`` of a double needs at most 24.
WIDTH = 24
#: Values in ``[lo, hi)`` take the compiled path; others (and non-finite or
#: non-positive ones) are passed to ``repr`` one by one.  Inside the range no
#: decimal of 16 or fewer significant digits is a tie between two doubles, so
#: the correctly rounded candidates decide alone.
FAST_RANGE = (1e-280, 1e15)

_K_MIN, _K_MAX = -2, 300  # the exponents the fast range needs


_opts = dict(cache=True, nogil=True)


@functools.cache
def _power_table() -> tuple[np.ndarray, np.ndarray]:
    """``10**k`` for ``k`` in ``[_K_MIN, _K_MAX]`` as unevaluated sums ``hi + lo``
    of two doubles (about 106 correct bits), from exact rationals."""
    ks = range(_K_MIN, _K_MAX + 1)
    hi = np.empty(len(ks))
    lo = np.empty(len(ks))
    for i, k in enumerate(ks):
        exact = Fraction(10) ** k
        h = float(exact)
        hi[i] = h
        lo[i] = float(exact - Fraction(h))
    return hi, lo


@njit(**_opts)
def _two_prod(a, b):
    """``a * b`` as ``p + e`` exactly (Dekker; no fused multiply-add needed)."""
    p = a * b
    c = 134217729.0 * a
    ah = c - (c - a)
    al = a - ah
    c = 134217729.0 * b
    bh = c - (c - b)
    bl = b - bh
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


@njit(**_opts)
def _scaled(v, k, p_hi, p_lo):
    """``v * 10**k`` as a double-double ``(hi, lo)``."""
    th = p_hi[k - _K_MIN]
    tl = p_lo[k - _K_MIN]
    ph, pe = _two_prod(v, th)
    pe += v * tl
    s = ph + pe
    return s, pe - (s - ph)


@njit(**_opts)
def _offset(c, ph, pl):
    """``c - (ph + pl)`` for an integer ``c`` near ``ph`` (exact up to rounding of
    the small result)."""
    f = math.floor(ph)
    return float(c - np.int64(f)) - (ph - f) - pl


@njit(**_opts)
def _round_dd(ph, pl):
    """The integer nearest ``ph + pl`` (``|ph| < 2**62``), ties to even."""
    f = math.floor(ph)
    r = (ph - f) + pl
    t = math.floor(r + 0.5)
    c = np.int64(f) + np.int64(t)
    if t - r == 0.5 and c % 2 == 1:  # an exact tie (v * 10**k a half-integer)
        c -= 1
    return c


@njit(**_opts)
def _digits_of(v, p_hi, p_lo):
    """``(digits, n, decpt)``: the shortest round-trip decimal of ``v`` (in the
    fast range) as an integer of ``n`` digits and the position of the point."""
    e = math.floor(math.log10(v))
    # settle the decimal exponent: 10**e <= v < 10**(e + 1), checked on v * 10**(16 - e)
    for _ in range(3):
        ph, pl = _scaled(v, 16 - e, p_hi, p_lo)
        if ph > 1e17 or (ph == 1e17 and pl >= 0.0):
            e += 1
        elif ph < 1e16 or (ph == 1e16 and pl < 0.0):
            e -= 1
        else:
            break
    f, x = math.frexp(v)
    up = math.ldexp(1.0, x - 54)  # half the gap to the next double above
    down = 0.5 * up if f == 0.5 else up
    for n in (15, 16, 17):
        k = n - 1 - e
        ph, pl = _scaled(v, k, p_hi, p_lo)
        c = _round_dd(ph, pl)
        if n < 17:
            th = p_hi[k - _K_MIN] + p_lo[k - _K_MIN]
            d = _offset(c, ph, pl)
            if not abs(d) < (up if d > 0.0 else down) * th * (1.0 - 1e-12):
                # the neighbour on the other side of v: inside where the
                # interval is lopsided (v a power of two) and c fell short
                c += 1 if d <= 0.0 else -1
                d = _offset(c, ph, pl)
                if not abs(d) < (up if d > 0.0 else down) * th * (1.0 - 1e-12):
                    continue
        decpt = e + 1
        top = np.int64(10) ** n
        if c >= top:  # rounding carried into a new digit
            c //= 10
            decpt += 1
        while c % 10 == 0 and n > 1:
            c //= 10
            n -= 1
        return c, n, decpt
    return np.int64(0), 0, 0  # pragma: no cover - the 17-digit candidate always serves


@njit(**_opts)
def _put_int(out, row, pos, value, width):
    """Write ``value`` as exactly ``width`` decimal digits at ``out[row, pos:]``."""
    for i in range(width - 1, -1, -1):
        out[row, pos + i] = 48 + value % 10
        value //= 10
    return pos + width


@njit(**_opts)
def _format_into(values, out, fast, p_hi, p_lo):
    """Write each fast-range value as ``repr`` would into its row of ``out``."""
    for r in range(values.size):
        if not fast[r]:
            continue
        c, n, decpt = _digits_of(values[r], p_hi, p_lo)
        pos = 0
        if decpt <= -4 or decpt > 16:  # exponent form: d[.ddd]e[+-]XX
            lead = c // np.int64(10) ** (n - 1)
            out[r, 0] = 48 + lead
            pos = 1
            if n > 1:
                out[r, 1] = 46  # '.'
                pos = _put_int(out, r, 2, c - lead * np.int64(10) ** (n - 1), n - 1)
            ex = decpt - 1
            out[r, pos] = 101  # 'e'
            out[r, pos + 1] = 45 if ex < 0 else 43
            ex = abs(ex)
            pos = _put_int(out, r, pos + 2, ex, 3 if ex >= 100 else 2)
        elif decpt <= 0:  # 0.000ddd
            out[r, 0] = 48
            out[r, 1] = 46
            pos = 2
            for _ in range(-decpt):
                out[r, pos] = 48
                pos += 1
            pos = _put_int(out, r, pos, c, n)
        elif decpt >= n:  # ddd000.0
            pos = _put_int(out, r, 0, c, n)
            for _ in range(decpt - n):
                out[r, pos] = 48
                pos += 1
            out[r, pos] = 46
            out[r, pos + 1] = 48
        else:  # ddd.ddd
            scale = np.int64(10) ** (n - decpt)
            pos = _put_int(out, r, 0, c // scale, decpt)
            out[r, pos] = 46
            _put_int(out, r, pos + 1, c % scale, n - decpt)


def format_floats(values) -> np.ndarray:
    """Python's ``repr`` of every value, as a fixed-width bytes array.

    Parameters
    ----------
    values : array_like of float
        Any shape; formatted in C order.

    Returns
    -------
    ndarray of ``S24``
        One entry per value, flat: ``format_floats(v)[i] == repr(float(v.flat[i])).encode()``.

    Notes
    -----
    For :math:`v = m\\,2^{x}` in the fast range the candidates
    :math:`c_n = \\mathrm{round}(v\\,10^{n-1-e})`, :math:`10^e \\le v < 10^{e+1}`,
    are computed for :math:`n = 15, 16, 17` from a double-double product
    (about 106 bits, exact to far below half a unit of :math:`c_n`).  The
    first that lies strictly inside the interval of reals rounding to
    :math:`v` (half the gap to each neighbouring double, the lower one half as
    wide at a power of two) is the answer, trailing zeros dropped.  Below 15
    digits at most one decimal of a given length lies in that interval (the
    doubles are denser than 15-digit decimals), so the 15-digit candidate,
    stripped, is the shortest one when any of 15 or fewer digits exists; at
    16 and 17 digits the correctly rounded candidate is the closest (ties to
    even), and where it falls outside -- below a power of two, whose lower
    half-gap is the narrower -- its neighbour on the other side of
    :math:`v` is the only other one to try.  This is
    the shortest-round-trip rule of ``repr``; its layout (positional for
    decimal points from -3 to 16, else ``d.ddde[+-]XX``) is copied too.

    Examples
    --------
    >>> format_floats([1.0, 0.1, 1e-5, 1 / 3, 2.5e20]).tolist()
    [b'1.0', b'0.1', b'1e-05', b'0.3333333333333333', b'2.5e+20']
    """
    v = np.ascontiguousarray(values, dtype=np.float64).ravel()
    out = np.zeros((v.size, WIDTH), dtype=np.uint8)
    fast = (v >= FAST_RANGE[0]) & (v < FAST_RANGE[1])
    if fast.any():
        _format_into(v, out, fast, *_power_table())
    res = out.view(f"S{WIDTH}").ravel()
    for i in np.flatnonzero(~fast).tolist():
        res[i] = repr(float(v[i])).encode("ascii")
    return res

"""Pieces of untrusted text made fit for an error message: short, ASCII, one line.

The file readers (maps, scenarios, netlists) quote what they refuse; these
helpers keep such quotes readable whatever bytes the file holds.
"""

from __future__ import annotations

import re

__all__ = ["brief_repr", "first_line", "show", "show_name", "show_path"]


def show(text: str, limit: int = 40) -> str:
    """A short ASCII rendering of a piece of a malformed file.

    Examples
    --------
    >>> show("é" * 3), show("x" * 50, 4)
    ("'\\\\xe9\\\\xe9\\\\xe9'", "'xxxx...'")
    """
    return ascii(text if len(text) <= limit else text[:limit] + "...")


def show_name(text: str) -> str:
    """A name or a piece of a file for a message: as written when it is short
    printable ASCII, else quoted, ASCII-escaped and shortened (as :func:`show`).

    Examples
    --------
    >>> show_name("R1"), show_name("R\\t1")
    ('R1', "'R\\\\t1'")
    """
    if len(text) <= 40 and text.isascii() and text.isprintable():
        return text
    return show(text)


def show_path(path) -> str:
    """A file's path for a message: as it is up to 200 characters, else as
    :func:`show` renders its first 120 (a name too long for the file system).

    Examples
    --------
    >>> show_path("maps/a.yaml"), len(show_path("x" * 500))
    ('maps/a.yaml', 125)
    """
    text = str(path)
    return text if len(text) <= 200 else show(text, 120)


def first_line(text: str, limit: int = 120) -> str:
    """Another library's error text made fit for one of ours: its first line, object
    addresses (which change from run to run) removed, ASCII, at most ``limit``
    characters."""
    first = text.strip().split("\n", 1)[0].strip()
    first = re.sub(r" at 0x[0-9a-fA-F]+", "", first)
    if len(first) > limit:
        first = first[:limit] + "..."
    return first.encode("ascii", "backslashreplace").decode("ascii")


def brief_repr(value, limit: int = 40) -> str:
    """``repr(value)`` in ASCII, cut after ``limit`` characters."""
    try:
        text = repr(value)
    except Exception:  # e.g. an int too long to print
        text = f"<a {type(value).__name__}>"
    if len(text) > limit:
        text = text[:limit] + "..."
    return text.encode("ascii", "backslashreplace").decode("ascii")

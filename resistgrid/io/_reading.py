"""Reading map files: the file, its bytes and lines, counts and numbers in them.

Every refusal is a :class:`~resistgrid.exceptions.MapFormatError` that names
the file and, for text formats, the line (:func:`fail`); bad keyword
arguments raise :class:`~resistgrid.exceptions.ParameterError`.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from .._text import show, show_path
from .._validation import check_memory
from ..exceptions import MapFormatError, ParameterError

__all__ = [
    "as_number",
    "drop_trailing_blank",
    "existing_file",
    "fail",
    "parse_count",
    "read_bytes",
    "text_lines",
]

_INT_RE = re.compile(r"[0-9]{1,30}")


def _where(path: Path, line: int | None = None) -> str:
    return f"{path}: line {line}" if line is not None else str(path)


def fail(path: Path, msg: str, line: int | None = None) -> MapFormatError:
    """The error for a malformed file: ``"{path}: line {line}: {msg}"``."""
    return MapFormatError(f"{_where(path, line)}: {msg}")


def existing_file(path, what: str = "map") -> Path:
    """``path`` as a :class:`~pathlib.Path` naming a regular file that exists."""
    try:
        p = Path(path)
    except TypeError:
        raise ParameterError(f"path must be a str or os.PathLike naming a {what} file; "
                        f"got {type(path).__name__}") from None
    try:
        exists, regular = p.exists(), p.is_file()
    except OSError as exc:  # a name too long for the file system, say
        raise MapFormatError(f"{show_path(p)}: cannot be looked up as a {what} file "
                             f"({exc.strerror or type(exc).__name__})") from None
    if not exists:
        raise MapFormatError(f"{p}: no such {what} file")
    if not regular:
        raise MapFormatError(f"{p}: not a regular file (expected a {what} file)")
    return p


def read_bytes(path: Path) -> bytes:
    """The bytes of a file, refused before reading if they would not fit in memory."""
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise fail(path, f"cannot read the file ({exc.strerror or exc})") from None
    check_memory(f"reading {path}", 2 * size)
    try:
        return path.read_bytes()
    except OSError as exc:
        raise fail(path, f"cannot read the file ({exc.strerror or exc})") from None


def text_lines(data: bytes, *, utf8: bool = False) -> list[str]:
    """Lines of a text file with CR/LF stripped.

    Decoded one byte per character (latin-1), so that columns are byte
    offsets, or with ``utf8`` as UTF-8 when it is valid UTF-8.  Splitting on
    ``\\n`` only (not :meth:`str.splitlines`) keeps line numbers those of an
    editor even when stray control bytes are in the file.
    """
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    text = None
    if utf8:
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            text = None
    if text is None:
        text = data.decode("latin-1")
    return [ln.rstrip("\r") for ln in text.split("\n")]


def drop_trailing_blank(lines: list[str]) -> list[str]:
    """``lines`` without the blank lines at its end."""
    n = len(lines)
    while n and not lines[n - 1].strip():
        n -= 1
    return lines[:n]


def parse_count(path: Path, line: int, name: str, token: str) -> int:
    """A positive decimal integer of at most 30 digits, read from line ``line``."""
    if not _INT_RE.fullmatch(token):
        raise fail(path, f"{name} must be a positive integer; got {show(token)}", line)
    value = int(token)
    if value <= 0:
        raise fail(path, f"{name} must be a positive integer; got {value}", line)
    return value


def as_number(name: str, value) -> float:
    """A finite float from a number or a numeric string (a yaml value or a keyword
    argument); booleans and ``None`` are refused."""
    if isinstance(value, bool) or value is None:
        raise ParameterError(f"{name} must be a number; got {value!r}")
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ParameterError(f"{name} must be a number; got {show(value)}") from None
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(f"{name} must be a number; got {value!r}") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be a finite number; got {value!r}")
    return v

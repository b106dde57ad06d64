"""Map readers: MovingAI grids and scenarios, ROS map_server maps, images, label arrays.

Every reader returns a :class:`~resistgrid.grid.Grid` whose labels are
``FREE`` or ``OBSTACLE``, indexed ``(row, col)`` with row 0 at the top of
the file or image.  Malformed input raises
:class:`~resistgrid.exceptions.MapFormatError` naming the file and, for text
formats, the line; a declared size that would not fit in memory raises
:class:`~resistgrid.exceptions.ProblemTooLargeError` before anything of that
size is allocated.

Coordinates
-----------
In the Python API a cell is an array index ``(row, col)``.  MovingAI files
and the command line write cells as ``x, y`` = ``col, row`` (``(0, 0)`` top
left).  ROS maps add a world frame in metres: :func:`cell_to_world` and
:func:`world_to_cell` convert between it and array indices.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ._validation import check_choice, check_memory
from .exceptions import GridError, MapFormatError, ProblemTooLargeError
from .grid import FREE, OBSTACLE, Grid

__all__ = [
    "FORMATS",
    "ROS_MODES",
    "Scenario",
    "cell_to_world",
    "load_map",
    "load_scenarios",
    "world_to_cell",
]

#: Map formats :func:`load_map` reads (the values of its ``format`` argument).
FORMATS = ("movingai", "ros", "image", "npy")

#: Pixel interpretations of ROS map_server (the ``mode`` key of a map yaml).
ROS_MODES = ("trinary", "scale", "raw")

#: MovingAI terrain: passable and blocked characters.
MOVINGAI_PASSABLE = ".GS"
MOVINGAI_BLOCKED = "@OTW"

#: ROS map_server's defaults, used for bare images without a yaml.
ROS_DEFAULTS = {"mode": "trinary", "negate": False, "occupied_thresh": 0.65, "free_thresh": 0.196}

_UNKNOWN_CHOICES = ("obstacle", "free")
_IMAGE_SUFFIXES = frozenset(
    (".pgm", ".pbm", ".ppm", ".pnm", ".png", ".bmp", ".gif", ".tif", ".tiff", ".jpg", ".jpeg",
     ".webp")
)
_ROS_REQUIRED = ("image", "resolution", "origin", "occupied_thresh", "free_thresh")
_MAX_YAML_BYTES = 1 << 20
_INT_RE = re.compile(r"[0-9]{1,30}")

# ---------------------------------------------------------------------------
# shared helpers
# ---------------------------------------------------------------------------
def _where(path: Path, line: int | None = None) -> str:
    return f"{path}: line {line}" if line is not None else str(path)


def _fail(path: Path, msg: str, line: int | None = None) -> MapFormatError:
    return MapFormatError(f"{_where(path, line)}: {msg}")


def _show(text: str, limit: int = 40) -> str:
    """A short ASCII rendering of a piece of a malformed file."""
    return ascii(text if len(text) <= limit else text[:limit] + "...")


def _one_line(text: str, limit: int = 120) -> str:
    """Another library's error text made fit for one of ours: its first line, object
    addresses (which change from run to run) removed, ASCII, at most ``limit``
    characters."""
    first = text.strip().split("\n", 1)[0].strip()
    first = re.sub(r" at 0x[0-9a-fA-F]+", "", first)
    if len(first) > limit:
        first = first[:limit] + "..."
    return first.encode("ascii", "backslashreplace").decode("ascii")


def _existing_file(path, what: str = "map") -> Path:
    try:
        p = Path(path)
    except TypeError:
        raise GridError(f"path must be a str or os.PathLike naming a {what} file; "
                        f"got {type(path).__name__}") from None
    if not p.exists():
        raise MapFormatError(f"{p}: no such {what} file")
    if not p.is_file():
        raise MapFormatError(f"{p}: not a regular file (expected a {what} file)")
    return p


def _read_bytes(path: Path) -> bytes:
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise _fail(path, f"cannot read the file ({exc.strerror or exc})") from None
    check_memory(f"reading {path}", 2 * size)
    try:
        return path.read_bytes()
    except OSError as exc:
        raise _fail(path, f"cannot read the file ({exc.strerror or exc})") from None


def _text_lines(data: bytes, *, utf8: bool = False) -> list[str]:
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


def _drop_trailing_blank(lines: list[str]) -> list[str]:
    n = len(lines)
    while n and not lines[n - 1].strip():
        n -= 1
    return lines[:n]


def _parse_count(path: Path, line: int, name: str, token: str) -> int:
    if not _INT_RE.fullmatch(token):
        raise _fail(path, f"{name} must be a positive integer; got {_show(token)}", line)
    value = int(token)
    if value <= 0:
        raise _fail(path, f"{name} must be a positive integer; got {value}", line)
    return value


# ---------------------------------------------------------------------------
# MovingAI .map
# ---------------------------------------------------------------------------
def _movingai_lut() -> np.ndarray:
    lut = np.full(256, -1, dtype=np.int8)
    for ch in MOVINGAI_PASSABLE:
        lut[ord(ch)] = FREE
    for ch in MOVINGAI_BLOCKED:
        lut[ord(ch)] = OBSTACLE
    return lut


_MOVINGAI_LUT = _movingai_lut()


def _read_movingai(path: Path) -> np.ndarray:
    lines = _text_lines(_read_bytes(path))
    header: dict[str, tuple[str, int]] = {}
    map_line = None
    for i, raw in enumerate(lines):
        lineno = i + 1
        tokens = raw.split()
        if not tokens:
            continue
        key = tokens[0].lower()
        if key == "map" and len(tokens) == 1:
            map_line = lineno
            break
        if key not in ("type", "height", "width") or len(tokens) != 2:
            raise _fail(
                path,
                "expected a MovingAI header line 'type octile', 'height H', 'width W' "
                f"or 'map'; got {_show(raw)}",
                lineno,
            )
        if key in header:
            raise _fail(path, f"duplicate {key!r} line (first on line {header[key][1]})",
                        lineno)
        header[key] = (tokens[1], lineno)
    if map_line is None:
        raise _fail(path, f"the file ends (line {len(lines)}) before the 'map' line that "
                    "starts the grid; is this a MovingAI .map file?")
    for key in ("type", "height", "width"):
        if key not in header:
            raise _fail(path, f"the header has no {key!r} line before 'map'", map_line)
    kind, kind_line = header["type"]
    if kind.lower() != "octile":
        raise _fail(path, f"type must be 'octile'; got {_show(kind)}", kind_line)
    h_tok, h_line = header["height"]
    w_tok, w_line = header["width"]
    height = _parse_count(path, h_line, "height", h_tok)
    width = _parse_count(path, w_line, "width", w_tok)
    check_memory(f"{path}: the {height} x {width} map declared on lines {h_line} and "
                 f"{w_line}", 2 * height * width)

    body = _drop_trailing_blank(lines[map_line:])
    first = map_line + 1  # line number of grid row 0
    if len(body) < height:
        raise _fail(
            path,
            f"expected {height} map rows (height on line {h_line}) after 'map' on line "
            f"{map_line}; the file has only {len(body)}",
            map_line + len(body) + 1,
        )
    if len(body) > height:
        raise _fail(
            path,
            f"more than {height} map rows (height on line {h_line}): unexpected "
            f"{_show(body[height])}",
            first + height,
        )
    lengths = np.fromiter(map(len, body), dtype=np.int64, count=height)
    bad = np.flatnonzero(lengths != width)
    if bad.size:
        r = int(bad[0])
        side = "short" if lengths[r] < width else "long"
        raise _fail(
            path,
            f"map row {r} is too {side}: {int(lengths[r])} characters, expected {width} "
            f"(the width on line {w_line})",
            first + r,
        )
    codes = np.frombuffer("".join(body).encode("latin-1"), dtype=np.uint8)
    labels = _MOVINGAI_LUT[codes].reshape(height, width)
    bad = np.flatnonzero(labels.ravel() < 0)
    if bad.size:
        r, c = divmod(int(bad[0]), width)
        raise _fail(
            path,
            f"column {c + 1}: unknown map character {body[r][c]!a} "
            f"({bad.size} unknown in all); expected one of {MOVINGAI_PASSABLE!r} "
            f"(passable) or {MOVINGAI_BLOCKED!r} (blocked)",
            first + r,
        )
    return labels


# ---------------------------------------------------------------------------
# MovingAI .scen
# ---------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Scenario:
    """One query of a MovingAI scenario file.

    Attributes
    ----------
    bucket : int
        The difficulty bucket (roughly ``optimal_length // 4``).
    map_name : str
        The map file named by the row, as written (often with a folder).
    map_width, map_height : int
        Size of that map, in columns and rows.
    start_xy, goal_xy : tuple of int
        Endpoints as written in the file: ``(x, y)`` = ``(column, row)``.
    optimal_length : float
        Length of a shortest 8-connected path (diagonal steps cost
        :math:`\\sqrt 2`, no corner cutting).
    line : int
        The line of the file this query came from.
    """

    bucket: int
    map_name: str
    map_width: int
    map_height: int
    start_xy: tuple[int, int]
    goal_xy: tuple[int, int]
    optimal_length: float
    line: int

    @property
    def start(self) -> tuple[int, int]:
        """The start as an array index ``(row, col)``."""
        return (self.start_xy[1], self.start_xy[0])

    @property
    def goal(self) -> tuple[int, int]:
        """The goal as an array index ``(row, col)``."""
        return (self.goal_xy[1], self.goal_xy[0])

    @property
    def map_shape(self) -> tuple[int, int]:
        """``(map_height, map_width)``: the shape of the map's label array."""
        return (self.map_height, self.map_width)


_SCEN_FIELDS = ("bucket", "map", "map width", "map height", "start x", "start y",
                "goal x", "goal y", "optimal length")


def _is_count(token: str) -> bool:
    return token.isascii() and token.isdigit() and len(token) <= 30


def _parse_scen_row(path: Path, lineno: int, raw: str) -> Scenario:
    fields = raw.split("\t")
    if len(fields) != 9:
        fields = raw.split()
    if len(fields) != 9:
        raise _fail(
            path,
            f"expected 9 fields ({', '.join(_SCEN_FIELDS)}); got {len(fields)} in "
            f"{_show(raw, 80)}",
            lineno,
        )
    fields = [f.strip() for f in fields]
    ints = [fields[0], *fields[2:8]]
    if not all(map(_is_count, ints)):
        for name, tok in zip(_SCEN_FIELDS[:1] + _SCEN_FIELDS[2:8], ints):
            if not _is_count(tok):
                raise _fail(path, f"{name} must be a non-negative integer; got {_show(tok)}",
                            lineno)
    bucket, w, h, sx, sy, gx, gy = map(int, ints)
    for name, value in (("map width", w), ("map height", h)):
        if value <= 0:
            raise _fail(path, f"{name} must be a positive integer; got {value}", lineno)
    try:
        opt = float(fields[8])
    except ValueError:
        opt = math.nan
    if not math.isfinite(opt) or opt < 0:
        raise _fail(path, "optimal length must be a finite number >= 0; got "
                    f"{_show(fields[8])}", lineno)
    for what, x, y in (("start", sx, sy), ("goal", gx, gy)):
        if x >= w or y >= h:
            raise _fail(path, f"{what} (x={x}, y={y}) lies outside the {w} x {h} map "
                        "(width x height) the row declares", lineno)
    return Scenario(bucket, fields[1], w, h, (sx, sy), (gx, gy), opt, lineno)


def _parse_scen_fast(numbered: list[tuple[int, str]]) -> list[Scenario] | None:
    """Column-wise parse of well-formed tab-separated rows; None if any row is not."""
    if not numbered:
        return []
    rows = [raw.split("\t") for _, raw in numbered]
    if any(len(r) != 9 for r in rows):
        return None
    cols = list(zip(*rows))
    ints = [cols[0], *cols[2:8]]
    for col in ints:
        if not all(col):
            return None
        joined = "".join(col)
        if not (joined.isascii() and joined.isdigit()) or max(map(len, col)) > 30:
            return None
    bucket, w, h, sx, sy, gx, gy = (list(map(int, col)) for col in ints)
    try:
        opt = np.array(cols[8], dtype=np.float64)
    except ValueError:
        return None
    ok = (
        bool(np.isfinite(opt).all() and (opt >= 0).all()) and min(w) > 0 and min(h) > 0
        and all(x < n for x, n in zip(sx, w)) and all(x < n for x, n in zip(gx, w))
        and all(y < n for y, n in zip(sy, h)) and all(y < n for y, n in zip(gy, h))
    )
    if not ok:
        return None
    names = [n.strip() for n in cols[1]]
    return [
        Scenario(*vals)
        for vals in zip(bucket, names, w, h, zip(sx, sy), zip(gx, gy), opt.tolist(),
                        (ln for ln, _ in numbered))
    ]


def load_scenarios(path: str | PathLike[str], *, grid: Grid | None = None) -> list[Scenario]:
    """Read a MovingAI scenario (``.scen``) file.

    Parameters
    ----------
    path : str or path-like
        A ``version 1`` scenario file: one header line ``version 1``, then one
        query per line with nine tab-separated fields ``bucket``, ``map``,
        ``map width``, ``map height``, ``start x``, ``start y``, ``goal x``,
        ``goal y``, ``optimal length``.  CRLF line ends and blank lines are
        accepted.
    grid : Grid, optional, keyword-only
        The map the scenarios belong to.  When given, every row's map size
        must equal ``grid.shape`` and both endpoints must be passable.

    Returns
    -------
    list of Scenario
        In file order.  ``Scenario.start`` / ``.goal`` are array indices
        ``(row, col)``; ``start_xy`` / ``goal_xy`` keep the file's ``(x, y)``.

    Raises
    ------
    MapFormatError
        For a missing header, a row without nine fields, a field that is not a
        number, an endpoint outside the declared map, or (with ``grid``) a
        size mismatch or an endpoint on an obstacle; the message names the
        file and the line.

    Notes
    -----
    In MovingAI files ``x`` is the column and ``y`` the row, with ``(0, 0)``
    the top-left cell, so the array index of ``(x, y)`` is ``(y, x)``.  The
    optimal length counts orthogonal steps as 1 and diagonal steps as
    :math:`\\sqrt 2`, and a diagonal step may not cut the corner of a blocked
    cell.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import resistgrid as rg
    >>> tmp = tempfile.TemporaryDirectory()
    >>> f = pathlib.Path(tmp.name) / "tiny.map.scen"
    >>> _ = f.write_text("version 1\\n0\\ttiny.map\\t3\\t2\\t0\\t1\\t2\\t0\\t2.41421356\\n")
    >>> (s,) = rg.load_scenarios(f)
    >>> s.start_xy, s.start, s.goal, round(s.optimal_length, 3)
    ((0, 1), (1, 0), (0, 2), 2.414)
    >>> tmp.cleanup()
    """
    p = _existing_file(path, "scenario")
    lines = _text_lines(_read_bytes(p), utf8=True)
    header_line = next((i for i, ln in enumerate(lines) if ln.strip()), None)
    if header_line is None:
        raise _fail(p, "empty file; expected a 'version 1' header line", 1)
    tokens = lines[header_line].split()
    version_ok = False
    if len(tokens) == 2 and tokens[0].lower() == "version":
        try:
            version_ok = float(tokens[1]) == 1.0
        except ValueError:
            version_ok = False
    if not version_ok:
        raise _fail(p, f"expected a 'version 1' header; got {_show(lines[header_line])}",
                    header_line + 1)
    numbered = [(i + 1, raw) for i, raw in enumerate(lines[header_line + 1:],
                                                   start=header_line + 1) if raw.strip()]
    out = _parse_scen_fast(numbered)
    if out is None:  # something is off: parse row by row to say where
        out = [_parse_scen_row(p, lineno, raw) for lineno, raw in numbered]
    if grid is not None:
        _check_scenarios_on(p, out, grid)
    return out


def _check_scenarios_on(path: Path, scenarios: list[Scenario], grid: Grid) -> None:
    if not isinstance(grid, Grid) or grid.ndim != 2:
        raise GridError(f"grid must be a 2-D Grid; got {grid!r}")
    labels = grid.labels
    for s in scenarios:
        if s.map_shape != grid.shape:
            raise _fail(path, f"the row's map is {s.map_width} x {s.map_height} (width x "
                        f"height) but the grid has shape {grid.shape} (rows, cols)", s.line)
        for what, xy, cell in (("start", s.start_xy, s.start), ("goal", s.goal_xy, s.goal)):
            if labels[cell] == OBSTACLE:
                raise _fail(path, f"{what} (x={xy[0]}, y={xy[1]}) lies on a blocked cell "
                            "of the map", s.line)


# ---------------------------------------------------------------------------
# value checks shared by yaml keys and keyword arguments
# ---------------------------------------------------------------------------
def _as_number(name: str, value) -> float:
    if isinstance(value, bool) or value is None:
        raise GridError(f"{name} must be a number; got {value!r}")
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise GridError(f"{name} must be a number; got {_show(value)}") from None
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise GridError(f"{name} must be a number; got {value!r}") from None
    if not math.isfinite(v):
        raise GridError(f"{name} must be a finite number; got {value!r}")
    return v


def _check_resolution(value) -> float:
    v = _as_number("resolution", value)
    if v <= 0:
        raise GridError(f"resolution must be a positive number of metres per cell; got {v!r}")
    return v


def _check_threshold(name: str, value) -> float:
    v = _as_number(name, value)
    if not 0.0 <= v <= 1.0:
        raise GridError(f"{name} must lie in [0, 1]; got {v!r}")
    return v


def _check_negate(value) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise GridError(f"negate must be 0, 1, true or false; got {value!r}")


def _check_origin(value) -> tuple[float, float, float]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        if isinstance(value, np.ndarray) and value.ndim == 1:
            value = value.tolist()
        else:
            raise GridError(f"origin must be a list [x, y, yaw] of numbers; got {value!r}")
    if len(value) not in (2, 3):
        raise GridError(f"origin must be a list [x, y, yaw] of 3 numbers; got {len(value)} "
                        f"entries ({value!r})")
    vals = [_as_number(f"origin[{i}]", v) for i, v in enumerate(value)]
    if len(vals) == 2:
        vals.append(0.0)
    return (vals[0], vals[1], vals[2])


def _check_mode(value) -> str:
    if isinstance(value, str):
        value = value.strip().lower()
    return check_choice("mode", value, ROS_MODES)


# ---------------------------------------------------------------------------
# images (PGM/PNG/...) and the map_server pixel rule
# ---------------------------------------------------------------------------
def _read_image(path: Path) -> tuple[np.ndarray, np.ndarray | None, int, float]:
    """Grey level (mean of the colour channels), alpha (or None), the number of
    colour channels and the grey level of white: 255 for 8-bit images, 65535 for
    16-bit ones, the maxval of a Netpbm file (alpha is always 8-bit)."""
    from PIL import Image

    try:
        with open(path, "rb") as fh:
            magic = fh.read(3)
    except OSError as exc:
        raise _fail(path, f"cannot read the file ({exc.strerror or exc})") from None
    if magic[:2] in _PNM_KINDS and (len(magic) == 2 or magic[2] in _PNM_SPACE + b"#"):
        return _read_pnm(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Image.open(path) as im:
                w, h = im.size
                bands = len(im.getbands())
                check_memory(f"{path}: the {w} x {h} image", w * h * (bands + 26))
                im.load()
                mode = im.mode
                if mode == "P":
                    im = im.convert("RGBA" if "transparency" in im.info else "RGB")
                elif mode == "PA":
                    im = im.convert("RGBA")
                elif mode == "1":
                    im = im.convert("L")
                elif mode not in ("L", "LA", "RGB", "RGBA", "I", "F") and not mode.startswith(
                    "I;16"
                ):
                    im = im.convert("RGB")
                mode = im.mode
                arr = np.asarray(im)
    except Image.DecompressionBombError:
        raise ProblemTooLargeError(
            f"{path}: the image header declares more than {2 * Image.MAX_IMAGE_PIXELS} "
            "pixels, too many to read safely"
        ) from None
    except GridError:  # our own refusals (MapFormatError, ProblemTooLargeError)
        raise
    except (MemoryError, RecursionError) as exc:  # pragma: no cover - extreme input
        raise MapFormatError(f"{path}: not a readable image ({type(exc).__name__})") from None
    except Exception as exc:  # Pillow raises many kinds on malformed files
        raise MapFormatError(f"{path}: not a readable image ({exc})") from None
    if mode == "F":
        raise MapFormatError(f"{path}: floating-point images are not supported; save the map "
                             "as an 8-bit grey image")
    if arr.ndim not in (2, 3) or arr.size == 0:
        raise MapFormatError(f"{path}: image has unexpected shape {arr.shape}")
    if mode == "I" or mode.startswith("I;16"):
        arr = arr.astype(np.int64)
        if arr.min() < 0 or arr.max() > 65535:
            raise MapFormatError(f"{path}: integer image values must lie in [0, 65535]; "
                                 f"got [{arr.min()}, {arr.max()}]")
        return arr.astype(np.float64), None, 1, 65535.0
    if arr.ndim == 2:
        return arr.astype(np.float64), None, 1, 255.0
    if mode in ("LA", "RGBA"):
        colour = arr[..., :-1].astype(np.float64)
        return colour.mean(axis=-1), arr[..., -1].astype(np.float64), colour.shape[-1], 255.0
    return arr.astype(np.float64).mean(axis=-1), None, arr.shape[-1], 255.0


#: Netpbm grey and colour maps decoded here: magic -> (name, channels, plain text).
_PNM_KINDS = {b"P2": ("PGM", 1, True), b"P5": ("PGM", 1, False),
              b"P3": ("PPM", 3, True), b"P6": ("PPM", 3, False)}
_PNM_SPACE = b" \t\n\r\x0b\x0c"
_PNM_FIELDS = ("width", "height", "maxval")
#: Whitespace and comments (``#`` to the end of the line) between header fields.
_PNM_SEPARATOR = re.compile(rb"(?:[ \t\n\r\x0b\x0c]+|#[^\r\n]*)*")
_PNM_TOKEN = re.compile(rb"[^ \t\n\r\x0b\x0c#]*")


def _pnm_header(path: Path, data: bytes, name: str) -> tuple[int, int, int, int]:
    """Width, height, maxval and the offset of the raster of a Netpbm file.

    After the two-byte magic number come three decimal integers separated by
    whitespace, with ``#`` comments running to the end of their line, then a
    single whitespace byte and the raster.
    """
    pos = 2
    values = []
    for field in _PNM_FIELDS:
        pos = _PNM_SEPARATOR.match(data, pos).end()
        token = _PNM_TOKEN.match(data, pos).group()
        pos += len(token)
        if not token:
            raise _fail(path, f"the file ends inside the {name} header, before the {field}")
        if not (token.isdigit() and len(token) <= 30):
            raise _fail(path, f"{name} header: the {field} must be a positive integer; got "
                        f"{_show(token.decode('latin-1'))}")
        values.append(int(token))
    width, height, maxval = values
    for field, value in zip(_PNM_FIELDS, values):
        if value <= 0:
            raise _fail(path, f"{name} header: the {field} must be a positive integer; got 0")
    if maxval > 65535:
        raise _fail(path, f"{name} header: maxval must lie in [1, 65535]; got {maxval}")
    if pos < len(data) and data[pos] not in _PNM_SPACE:
        raise _fail(path, f"{name} header: expected whitespace after the maxval {maxval}; got "
                    f"{_show(data[pos : pos + 1].decode('latin-1'))}")
    return width, height, maxval, pos + 1


def _read_pnm(path: Path) -> tuple[np.ndarray, None, int, float]:
    """A binary (P5, P6) or plain (P2, P3) Netpbm grey or colour map, any maxval.

    Decoded here rather than by Pillow, whose decoder for a maxval other than 255
    and 65535 and for the plain formats runs in Python, one sample at a time.
    """
    from PIL import Image

    data = _read_bytes(path)
    if data[:2] not in _PNM_KINDS:  # the file changed since its first bytes were read
        raise _fail(path, "not a readable image (its magic number changed while reading)")
    name, channels, plain = _PNM_KINDS[data[:2]]
    width, height, maxval, offset = _pnm_header(path, data, name)
    pixels = width * height
    limit = Image.MAX_IMAGE_PIXELS  # Pillow's decompression-bomb bound, as for other images
    if limit and pixels > 2 * limit:
        raise ProblemTooLargeError(
            f"{path}: the image header declares more than {2 * limit} pixels, too many to "
            "read safely"
        )
    count = pixels * channels
    wide = maxval > 255
    # samples, grey levels and the classification's temporaries (plus, for a plain
    # file, some 40 bytes per byte of text for its parse)
    check_memory(f"{path}: the {width} x {height} image",
                 pixels * (channels * 9 + 26) + (40 * (len(data) - offset) if plain else 0))
    if plain:
        samples = _pnm_plain_samples(path, data[offset:], count, name)
    else:
        nbytes = count * (2 if wide else 1)
        held = max(len(data) - offset, 0)
        if held < nbytes:
            raise _fail(path, f"truncated: the {name} header declares {width} x {height} "
                        f"pixels, {nbytes} bytes of samples, but the file holds {held}")
        samples = np.frombuffer(data, dtype=">u2" if wide else np.uint8, count=count,
                                offset=offset)
    if plain or maxval < (65535 if wide else 255):
        over = np.flatnonzero(samples > maxval)
        if over.size:
            k = int(over[0])
            r, c = divmod(k // channels, width)
            raise _fail(path, f"sample {int(samples[k])} at row {r}, column {c} exceeds the "
                        f"maxval {maxval} of the {name} header ({over.size} such samples)")
    grey = samples.reshape(height, width, channels).astype(np.float64)
    if channels == 1:
        return grey[..., 0], None, 1, float(maxval)
    return grey.mean(axis=-1), None, channels, float(maxval)


_PNM_SPACE_LUT = np.zeros(256, dtype=bool)
_PNM_SPACE_LUT[list(_PNM_SPACE)] = True
_POW10 = 10 ** np.arange(10, dtype=np.int64)  # leading zeros allowed


def _pnm_plain_samples(path: Path, body: bytes, count: int, name: str) -> np.ndarray:
    """The first ``count`` decimal samples of a plain Netpbm raster, parsed with
    array operations: each sample is the sum of its digits times powers of ten."""
    if b"#" in body:
        body = re.sub(rb"#[^\r\n]*", b" ", body)
    u = np.frombuffer(body, dtype=np.uint8)
    word = ~_PNM_SPACE_LUT[u]
    edge = np.diff(word.view(np.int8), prepend=np.int8(0), append=np.int8(0))
    starts = np.flatnonzero(edge == 1)[:count]
    if starts.size < count:
        raise _fail(path, f"truncated: the {name} header declares {count} samples but the "
                    f"file holds {starts.size}")
    ends = np.flatnonzero(edge == -1)[:count]
    lengths = ends - starts
    stop = int(ends[-1])
    u, word = u[:stop], word[:stop]
    digit = (u >= 0x30) & (u <= 0x39)
    bad = np.flatnonzero(word & ~digit)
    long = np.flatnonzero(lengths > _POW10.size)
    if bad.size or long.size:
        k = min(int(np.searchsorted(starts, bad[0], side="right")) - 1 if bad.size else count,
                int(long[0]) if long.size else count)
        token = body[starts[k] : ends[k]].decode("latin-1")
        raise _fail(path, f"sample {k} of the raster must be a decimal integer of at most "
                    f"{_POW10.size} digits; got {_show(token)}")
    at = np.flatnonzero(word)
    place = np.repeat(ends, lengths) - at - 1
    terms = (u[at] - 0x30).astype(np.int64) * _POW10[place]
    first = np.concatenate(([0], np.cumsum(lengths[:-1])))
    return np.add.reduceat(terms, first)


def _classify(grey: np.ndarray, alpha: np.ndarray | None, ncolour: int, *, mode: str,
              negate: bool, occupied_thresh: float, free_thresh: float,
              white: float = 255.0) -> np.ndarray:
    """map_server's rule: 1 occupied, 0 free, -1 unknown per pixel.

    ``grey`` runs from 0 (black) to ``white``; the occupancy ``(white - v) / white``
    is one division of integers for a grey image, so a level whose occupancy is a
    threshold exactly (804 of 1000 against 0.196) compares as equal to it whatever
    ``white`` is.
    """
    if mode == "trinary" and alpha is not None:
        # map_server averages the alpha channel in with the colour in trinary mode
        grey = (grey * ncolour + alpha * (white / 255.0)) / (ncolour + 1)
    v = white - grey if negate else grey
    if mode == "raw":
        if white != 255.0:
            v = v * (255.0 / white)
        p = v / 100.0
        known = v <= 100.0
    else:
        p = (white - v) / white
        known = np.ones(v.shape, dtype=bool)
        if mode == "scale" and alpha is not None:
            known &= alpha >= 255.0
    out = np.full(v.shape, -1, dtype=np.int8)
    out[known & (p < free_thresh)] = 0
    out[known & (p > occupied_thresh)] = 1
    return out


def _labels_from_occupancy(occ: np.ndarray, unknown: str) -> np.ndarray:
    blocked = occ == 1
    if unknown == "obstacle":
        blocked |= occ == -1
    return np.where(blocked, OBSTACLE, FREE).astype(np.int8)


# ---------------------------------------------------------------------------
# ROS map_server yaml
# ---------------------------------------------------------------------------
def _read_ros_yaml(path: Path) -> tuple[dict, dict[str, int]]:
    """The yaml's mapping and the line of each top-level key."""
    import yaml

    data = _read_bytes(path)
    if len(data) > _MAX_YAML_BYTES:
        raise _fail(path, f"{len(data)} bytes is far too large for a ROS map yaml "
                    f"(limit {_MAX_YAML_BYTES})")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise _fail(path, f"not UTF-8 text (byte 0x{data[exc.start]:02x})", line) from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        line = mark.line + 1 if mark is not None else None
        position = getattr(exc, "position", None)  # a ReaderError (a control character)
        if line is None and isinstance(position, int) and 0 <= position <= len(text):
            line = _yaml_line_of(text, position)
        problem = getattr(exc, "problem", None) or (str(exc).splitlines() or ["?"])[0]
        raise _fail(path, f"not valid YAML: {problem}", line) from None
    except RecursionError:
        raise _fail(path, "not valid YAML: nested too deeply") from None
    except Exception as exc:  # a tagged value PyYAML cannot build, e.g. "!!float abc"
        raise _fail(path, f"not valid YAML: a value cannot be read ({type(exc).__name__}: "
                    f"{exc})", _bad_yaml_value_line(node)) from None
    if not isinstance(node, yaml.MappingNode) or not isinstance(doc, dict):
        got = "an empty file" if doc is None else f"a {type(doc).__name__}"
        raise _fail(path, "expected a mapping with keys " + ", ".join(_ROS_REQUIRED)
                    + f"; got {got}", 1)
    lines: dict[str, int] = {}
    for key_node, _ in node.value:
        if isinstance(key_node, yaml.ScalarNode):
            name = key_node.value
            line = key_node.start_mark.line + 1
            if name in lines:
                raise _fail(path, f"duplicate key {name!r} (first on line {lines[name]})",
                            line)
            lines[name] = line
    return doc, lines


#: Line breaks as YAML counts them (PyYAML's marks): LF, CRLF, a lone CR, NEL, LS, PS.
_YAML_BREAK = re.compile("\r\n|[\n\r\x85\u2028\u2029]")


def _yaml_line_of(text: str, position: int) -> int:
    """The 1-based line of character ``position`` of a yaml text, counted as PyYAML
    counts the lines of its other errors (so a file with LF line ends gives the line
    an editor shows)."""
    return len(_YAML_BREAK.findall(text, 0, position)) + 1


def _bad_yaml_value_line(node) -> int | None:
    """The line of the first top-level entry whose value PyYAML cannot build."""
    import yaml

    if not isinstance(node, yaml.MappingNode):
        return None
    loader = yaml.SafeLoader("")
    try:
        for key_node, value_node in node.value:
            try:
                loader.construct_object(key_node, deep=True)
                loader.construct_object(value_node, deep=True)
            except Exception:
                return key_node.start_mark.line + 1
    finally:
        loader.dispose()
    return None


def _ros_params(path: Path, doc: dict, lines: dict[str, int]) -> dict:
    missing = [k for k in _ROS_REQUIRED if k not in doc]
    if missing:
        raise _fail(path, f"missing required key{'s' if len(missing) > 1 else ''} "
                    + ", ".join(repr(k) for k in missing) + " (a ROS map yaml needs "
                    + ", ".join(_ROS_REQUIRED) + ")")
    checks = {
        "resolution": _check_resolution,
        "origin": _check_origin,
        "occupied_thresh": lambda v: _check_threshold("occupied_thresh", v),
        "free_thresh": lambda v: _check_threshold("free_thresh", v),
        "negate": _check_negate,
        "mode": _check_mode,
    }
    params = {"negate": ROS_DEFAULTS["negate"], "mode": ROS_DEFAULTS["mode"]}
    for key, check in checks.items():
        if key not in doc:
            continue
        try:
            params[key] = check(doc[key])
        except GridError as exc:
            raise _fail(path, str(exc), lines.get(key)) from None
    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise _fail(path, f"image must be the file name of the map image; got {image!r}",
                    lines.get("image"))
    img = Path(image.strip())
    if not img.is_absolute():
        img = path.parent / img
    if not img.is_file():
        why = "is not a regular file" if img.exists() else "does not exist"
        raise _fail(path, f"image {image!r} {why} (looked for {img})", lines.get("image"))
    params["image"] = img
    params["image_line"] = lines.get("image")
    return params


# ---------------------------------------------------------------------------
# .npy label arrays
# ---------------------------------------------------------------------------
def _read_npy(path: Path) -> np.ndarray:
    fmt = np.lib.format
    try:
        with open(path, "rb") as fh, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. numpy's note on Python 2 headers
            try:
                version = fmt.read_magic(fh)
                if version == (1, 0):
                    shape, _fortran, dtype = fmt.read_array_header_1_0(fh)
                else:
                    shape, _fortran, dtype = fmt.read_array_header_2_0(fh)
            except Exception as exc:  # numpy's refusals are of many kinds
                why = _npy_header_problem(path) or _one_line(str(exc))
                raise _fail(path, f"not a valid .npy file ({why})") from None
            offset = fh.tell()
            if dtype.hasobject:
                raise _fail(path, "the array holds Python objects; only plain numeric label "
                            "arrays are read (allow_pickle=False)")
            count = math.prod(int(n) for n in shape)
            nbytes = count * dtype.itemsize
            declared = f"{_brief_repr(shape)} {_one_line(str(dtype), 40)}"
            check_memory(f"{path}: the {declared} array declared in its header", 2 * nbytes)
            size = path.stat().st_size
            if size - offset < nbytes:
                raise _fail(path, f"truncated: the header declares {declared} "
                            f"({nbytes} bytes of data) but the file holds {size - offset}")
            fh.seek(0)
            arr = np.load(fh, allow_pickle=False)
    except OSError as exc:
        raise _fail(path, f"cannot read the file ({exc})") from None
    except GridError:  # our own refusals (MapFormatError, ProblemTooLargeError)
        raise
    except Exception as exc:
        raise _fail(path, f"not a readable .npy array ({_one_line(str(exc))})") from None
    return arr


#: numpy's ``max_header_size``: longer headers are refused as unsafe to parse.
_NPY_MAX_HEADER = 10000
_NPY_KEYS = ("descr", "fortran_order", "shape")


def _brief_repr(value, limit: int = 40) -> str:
    """``repr(value)`` in ASCII, cut after ``limit`` characters."""
    try:
        text = repr(value)
    except Exception:  # e.g. an int too long to print
        text = f"<a {type(value).__name__}>"
    if len(text) > limit:
        text = text[:limit] + "..."
    return text.encode("ascii", "backslashreplace").decode("ascii")


def _npy_header_problem(path: Path) -> str | None:
    """What is wrong with the header of a ``.npy`` file that numpy refused: one
    short line that quotes only the bad part (None if nothing is found, which
    leaves numpy's own text).

    The header is checked the way :func:`numpy.lib.format.read_array_header_1_0`
    checks it: magic string and version, length field, at most
    ``_NPY_MAX_HEADER`` characters, a Python literal dict with exactly the keys
    ``descr``, ``fortran_order`` and ``shape``, and valid values.
    """
    import ast

    try:
        size = path.stat().st_size
        with open(path, "rb") as fh:
            head = fh.read(12)
            if head[:6] != b"\x93NUMPY":
                return ("the file does not start with the .npy magic string '\\x93NUMPY' "
                        f"(it starts {_show(head[:8].decode('latin-1'), 8)})")
            if len(head) < 8:
                return "the file ends inside the magic string"
            version = (head[6], head[7])
            if version not in ((1, 0), (2, 0), (3, 0)):
                return (f"format version {version[0]}.{version[1]} is not one numpy reads "
                        "(1.0, 2.0 or 3.0)")
            width = 2 if version == (1, 0) else 4
            if len(head) < 8 + width:
                return "the file ends inside the header length field"
            length = int.from_bytes(head[8 : 8 + width], "little")
            if length > size - 8 - width:
                return (f"the header length field says {length} bytes but the file ends "
                        f"after {size - 8 - width}")
            if length > 4 * _NPY_MAX_HEADER:
                return (f"the header is {length} bytes long; numpy refuses headers over "
                        f"{_NPY_MAX_HEADER} characters as unsafe to parse")
            fh.seek(8 + width)
            raw = fh.read(length)
    except OSError:
        return None
    try:
        header = raw.decode("utf-8" if version == (3, 0) else "latin-1")
    except UnicodeDecodeError as exc:
        return f"the header is not UTF-8 text (byte 0x{raw[exc.start]:02x} at {exc.start})"
    if len(header) > _NPY_MAX_HEADER:
        return (f"the header is {len(header)} characters long; numpy refuses headers over "
                f"{_NPY_MAX_HEADER} as unsafe to parse")
    if "\x00" in header:
        return f"the header holds a NUL byte (character {header.index(chr(0)) + 1})"
    try:
        d = ast.literal_eval(header)
    except SyntaxError as exc:
        where = ""
        lines = header.split("\n")
        if exc.lineno and exc.offset and 0 < exc.lineno <= len(lines):
            where = f" near {_show(lines[exc.lineno - 1][exc.offset - 1 :], 20)}"
        return (f"the header is not a Python literal: {_one_line(exc.msg or '', 60)}"
                f"{where}")
    except (ValueError, TypeError) as exc:
        bad = _npy_bad_literal(header)
        if bad is None:
            return f"the header is not a Python literal: {_one_line(str(exc), 60)}"
        return f"the header is not a Python literal: {_show(bad, 20)} is not a literal value"
    except (MemoryError, RecursionError):
        return "the header is not a Python literal (nested too deeply)"
    if not isinstance(d, dict):
        return f"the header is a {type(d).__name__}, not a dict: {_brief_repr(d)}"
    for key in _NPY_KEYS:
        if key not in d:
            return f"the header has no {key!r} key"
    for key in d:
        if key not in _NPY_KEYS:
            return (f"the header has an unexpected key {_brief_repr(key)} (expected "
                    + ", ".join(repr(k) for k in _NPY_KEYS) + ")")
    shape = d["shape"]
    if not isinstance(shape, tuple):
        return f"the shape must be a tuple of integers; got {_brief_repr(shape)}"
    for i, n in enumerate(shape):
        if not isinstance(n, int):
            return (f"the shape must be a tuple of integers; entry {i} is "
                    f"{_brief_repr(n)}")
    if not isinstance(d["fortran_order"], bool):
        return f"fortran_order must be True or False; got {_brief_repr(d['fortran_order'])}"
    try:
        np.lib.format.descr_to_dtype(d["descr"])
    except Exception:
        return f"descr {_brief_repr(d['descr'])} is not a data type numpy reads"
    return None


def _npy_bad_literal(header: str) -> str | None:
    """The source text of the innermost part of ``header`` that
    :func:`ast.literal_eval` refuses (a name such as ``inf``, a call...)."""
    import ast

    src = header.lstrip(" \t")
    try:
        node = ast.parse(src, mode="eval").body
    except (SyntaxError, ValueError, MemoryError, RecursionError):
        return None

    def refused(n) -> bool:
        try:
            ast.literal_eval(n)
        except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
            return True
        return False

    if not refused(node):
        return None
    for _ in range(200):  # deeper than the parser nests
        inner = next((c for c in ast.iter_child_nodes(node)
                      if isinstance(c, ast.expr) and refused(c)), None)
        if inner is None:
            break
        node = inner
    return ast.get_source_segment(src, node)


# ---------------------------------------------------------------------------
# the entry point
# ---------------------------------------------------------------------------
def _detect(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix == ".map":
        return "movingai"
    if suffix in (".yaml", ".yml"):
        return "ros"
    if suffix == ".npy":
        return "npy"
    if suffix in _IMAGE_SUFFIXES:
        return "image"
    if suffix == ".scen":
        raise MapFormatError(f"{path}: a MovingAI scenario file, not a map; read it with "
                             "resistgrid.load_scenarios")
    try:
        with open(path, "rb") as fh:
            head = fh.read(4096)
    except OSError as exc:
        raise _fail(path, f"cannot read the file ({exc.strerror or exc})") from None
    if head.startswith(b"\x93NUMPY"):
        return "npy"
    if head.lstrip(b"\xef\xbb\xbf \t\r\n")[:5].lower() == b"type ":
        return "movingai"
    if head.startswith((b"\x89PNG", b"P1", b"P2", b"P3", b"P4", b"P5", b"P6", b"BM",
                        b"GIF8", b"II*\x00", b"MM\x00*", b"\xff\xd8")):
        return "image"
    if re.search(rb"(?m)^\s*image\s*:", head):
        return "ros"
    raise MapFormatError(
        f"{path}: unrecognised map format (extension {suffix or 'none'!r}); expected a "
        "MovingAI .map, a ROS map .yaml, a PGM/PNG image or a .npy label array, or pass "
        f"format= one of {', '.join(repr(f) for f in FORMATS)}"
    )


def load_map(
    path: str | PathLike[str],
    *,
    unknown: str = "obstacle",
    format: str | None = None,
    mode: str | None = None,
    negate: bool | None = None,
    occupied_thresh: float | None = None,
    free_thresh: float | None = None,
    resolution: float | None = None,
    origin: Sequence[float] | None = None,
) -> Grid:
    """Read a map file into a :class:`~resistgrid.grid.Grid`.

    Parameters
    ----------
    path : str or path-like
        The map.  Its format is chosen by extension, else by content:

        - ``.map``: a MovingAI grid (``type octile``, ``height H``,
          ``width W``, ``map``, then ``H`` rows of ``W`` characters);
          ``.`` ``G`` ``S`` are passable, ``@`` ``O`` ``T`` ``W`` blocked.
        - ``.yaml`` / ``.yml``: a ROS map_server map, whose ``image`` (a path
          relative to the yaml) is read with the yaml's ``resolution``,
          ``origin``, ``negate``, ``occupied_thresh``, ``free_thresh`` and
          ``mode``.
        - ``.pgm``, ``.png`` and other images: read like a map_server image
          with its default parameters, so dark pixels are obstacles.
        - ``.npy``: a label array of any dimension (0 free, 1 obstacle,
          2 goal, 3 source), read with ``allow_pickle=False``.
    unknown : {"obstacle", "free"}, keyword-only
        What cells of unknown occupancy (ROS maps and images) become.
    format : {"movingai", "ros", "image", "npy"}, optional, keyword-only
        Force a format instead of detecting it.
    mode : {"trinary", "scale", "raw"}, optional, keyword-only
        How pixels are read (see Notes).
    negate : bool, optional, keyword-only
        Whether white, not black, means occupied.
    occupied_thresh, free_thresh : float in [0, 1], optional, keyword-only
        Occupancy above which a pixel is occupied and below which it is free.
        These four are map_server's pixel parameters: given with a yaml they
        override its values; for a bare image they default to map_server's
        defaults (trinary, no negation, 0.65 and 0.196).
    resolution : float, optional, keyword-only
        Metres per cell, for formats that do not carry one (or to override
        the yaml's).
    origin : sequence of 2 or 3 float, optional, keyword-only
        World pose ``[x, y, yaw]`` of the lower-left corner of the map, as in
        a ROS yaml (a missing yaw is 0).

    Returns
    -------
    Grid
        Labels of shape ``(rows, cols)`` (``(H, W)``; row 0 is the top line
        of the file or image), ``FREE`` and ``OBSTACLE`` only (``.npy`` arrays
        may carry goals and sources).  ``resolution`` and ``origin`` are set
        for ROS maps (``origin`` as the yaml's ``(x, y, yaw)``); spacing stays
        1 cell.

    Raises
    ------
    MapFormatError
        For a missing, unreadable or malformed file; the message names the
        file and, for text formats, the line.  A yaml naming a missing image
        names the yaml, its line and the path looked for.
    ProblemTooLargeError
        When a declared size (MovingAI header, image header, ``.npy`` header)
        would not fit in memory; refused before any allocation of that size.
    GridError
        For a bad keyword argument (``unknown``, ``format``, ...).

    Notes
    -----
    ROS map_server's rule for a pixel of grey level :math:`v \\in [0, 255]`
    (the mean of its colour channels; in trinary mode an alpha channel is
    averaged in too, as map_server does) is, with
    :math:`v \\leftarrow 255 - v` when ``negate`` is set,

    .. math:: p = \\frac{255 - v}{255}, \\qquad
              \\text{occupied if } p > \\text{occupied\\_thresh}, \\quad
              \\text{free if } p < \\text{free\\_thresh},

    and unknown otherwise.  In ``scale`` mode map_server keeps the in-between
    pixels as a graded occupancy, and a pixel that is not fully opaque is
    unknown; a grid has only free and blocked cells, so the in-between cells
    follow ``unknown`` as in trinary mode.  In ``raw`` mode :math:`v` is the
    occupancy in percent: :math:`p = v / 100`, and :math:`v > 100` is unknown.
    Images of another depth read as if scaled to :math:`[0, 255]`: a sample
    :math:`s` of a 16-bit image or of a Netpbm image (PGM ``P2``/``P5``, PPM
    ``P3``/``P6``) of any ``maxval`` :math:`M` (65535 for 16 bits) has
    :math:`v = 255 s / M`, so :math:`p = (M - s) / M` and the thresholds mean
    what they mean for an 8-bit image; :math:`p` is computed as that one
    division, so a level exactly at a threshold (:math:`s = 804` of
    :math:`M = 1000` against 0.196) compares as equal to it.  A sample above
    :math:`M` is an error.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> import resistgrid as rg
    >>> tmp = tempfile.TemporaryDirectory()
    >>> f = pathlib.Path(tmp.name) / "tiny.map"
    >>> _ = f.write_text("type octile\\nheight 2\\nwidth 3\\nmap\\n..@\\nT.G\\n")
    >>> g = rg.load_map(f)
    >>> g.shape, g.labels.tolist()
    ((2, 3), [[0, 0, 1], [1, 0, 0]])

    A ROS map: a 2 x 3 PGM (white free, black occupied, 205 unknown) and its
    yaml.

    >>> d = pathlib.Path(tmp.name)
    >>> _ = (d / "m.pgm").write_bytes(b"P5\\n3 2\\n255\\n" + bytes([254, 0, 205, 254, 254, 0]))
    >>> _ = (d / "m.yaml").write_text(
    ...     "image: m.pgm\\nresolution: 0.05\\norigin: [-1.0, 2.0, 0.0]\\n"
    ...     "negate: 0\\noccupied_thresh: 0.65\\nfree_thresh: 0.196\\n")
    >>> g = rg.load_map(d / "m.yaml")
    >>> g.labels.tolist(), g.resolution, g.origin
    ([[0, 1, 1], [0, 0, 1]], 0.05, (-1.0, 2.0, 0.0))
    >>> rg.load_map(d / "m.yaml", unknown="free").labels.tolist()
    [[0, 1, 0], [0, 0, 1]]
    >>> tmp.cleanup()
    """
    check_choice("unknown", unknown, _UNKNOWN_CHOICES)
    if format is not None:
        check_choice("format", format, FORMATS)
    overrides = {}
    for key, value, check in (
        ("mode", mode, _check_mode),
        ("negate", negate, _check_negate),
        ("occupied_thresh", occupied_thresh, lambda v: _check_threshold("occupied_thresh", v)),
        ("free_thresh", free_thresh, lambda v: _check_threshold("free_thresh", v)),
        ("resolution", resolution, _check_resolution),
        ("origin", origin, _check_origin),
    ):
        if value is not None:
            overrides[key] = check(value)
    p = _existing_file(path)
    fmt = format or _detect(p)

    meta: dict = {}
    if fmt == "movingai":
        labels = _read_movingai(p)
    elif fmt == "npy":
        labels = _read_npy(p)
    else:
        if fmt == "ros":
            doc, lines = _read_ros_yaml(p)
            params = _ros_params(p, doc, lines)
            img, named = params.pop("image"), params.pop("image_line")
            meta = {"resolution": params.pop("resolution"), "origin": params.pop("origin")}
        else:
            params, img, named = dict(ROS_DEFAULTS), p, None
        params.update({k: overrides[k] for k in ROS_DEFAULTS if k in overrides})
        if params["free_thresh"] > params["occupied_thresh"]:
            raise _fail(p, f"free_thresh ({params['free_thresh']}) must not exceed "
                        f"occupied_thresh ({params['occupied_thresh']})")
        try:
            grey, alpha, ncolour, white = _read_image(img)
        except GridError as exc:
            if named is None:
                raise
            raise type(exc)(f"{exc} (the image named on line {named} of {p})") from None
        occ = _classify(grey, alpha, ncolour, white=white, **params)
        labels = _labels_from_occupancy(occ, unknown)
    for key in ("resolution", "origin"):
        if key in overrides:
            meta[key] = overrides[key]
    try:
        return Grid(labels, **meta)
    except GridError as exc:
        raise MapFormatError(f"{p}: {exc}") from None


# ---------------------------------------------------------------------------
# world <-> cell for ROS maps
# ---------------------------------------------------------------------------
def _frame(grid: Grid) -> tuple[float, float, float, float, int]:
    if not isinstance(grid, Grid):
        raise GridError(f"grid must be a resistgrid Grid; got {type(grid).__name__}")
    if grid.ndim != 2:
        raise GridError(f"world coordinates are defined for 2-D maps; got a {grid.ndim}-D grid")
    if grid.resolution is None:
        raise GridError(
            "world coordinates need the map's resolution, but grid.resolution is None; load "
            "a ROS map yaml, or pass resolution= (and origin=) to load_map"
        )
    o = (0.0, 0.0, 0.0) if grid.origin is None else tuple(float(v) for v in grid.origin)
    if len(o) == 2:
        o = (*o, 0.0)
    if len(o) != 3:
        raise GridError(f"grid.origin must be (x, y) or (x, y, yaw) for world coordinates; "
                        f"got {grid.origin!r}")
    return float(grid.resolution), o[0], o[1], o[2], grid.shape[0]


def cell_to_world(grid: Grid, cell: npt.ArrayLike) -> np.ndarray:
    """World position ``(x, y)`` in metres of the centre of a cell of a 2-D map.

    Parameters
    ----------
    grid : Grid
        A 2-D grid with ``resolution`` set (a ROS map, or a map loaded with
        ``resolution=``); ``origin`` defaults to ``(0, 0, 0)``.
    cell : array_like, shape (2,) or (..., 2)
        Array indices ``(row, col)``.  Fractional indices (points of a
        path) are allowed: integer values are cell centres.

    Returns
    -------
    ndarray of float64, shape (2,) or (..., 2)
        ``(x, y)`` in the world frame.

    Raises
    ------
    GridError
        If the grid is not 2-D or has no resolution, or ``cell`` is not a
        sequence of (row, col) pairs.

    Notes
    -----
    ROS map_server's convention: image row 0 is the top of the map (largest
    map-frame y), column 0 the left (smallest x), and ``origin`` =
    :math:`(x_0, y_0, \\theta)` is the world pose of the lower-left corner of
    the lower-left pixel.  For a map of :math:`H` rows at resolution
    :math:`r`, the centre of cell ``(row, col)`` is

    .. math:: \\begin{pmatrix} x \\\\ y \\end{pmatrix} =
              \\begin{pmatrix} x_0 \\\\ y_0 \\end{pmatrix} +
              R(\\theta) \\, r \\begin{pmatrix} \\mathrm{col} + 1/2 \\\\
              H - \\mathrm{row} - 1/2 \\end{pmatrix},

    with :math:`R(\\theta)` the counter-clockwise rotation by the yaw.

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> g = rg.Grid(np.zeros((4, 6), int), resolution=0.5, origin=(-1.0, 2.0, 0.0))
    >>> cell_to_world(g, (3, 0)).tolist()   # the lower-left cell
    [-0.75, 2.25]
    >>> cell_to_world(g, [(0, 5), (3.5, -0.5)]).tolist()   # top-right centre; a corner
    [[1.75, 3.75], [-1.0, 2.0]]
    """
    res, x0, y0, yaw, height = _frame(grid)
    try:
        c = np.asarray(cell, dtype=np.float64)
    except (TypeError, ValueError):
        raise GridError(f"cell must be (row, col) or an array of them; got {cell!r}") from None
    if c.ndim == 0 or c.shape[-1] != 2:
        raise GridError(f"cell must be (row, col) or an array of shape (..., 2); got shape "
                        f"{c.shape}")
    u = (c[..., 1] + 0.5) * res
    v = (height - c[..., 0] - 0.5) * res
    cs, sn = math.cos(yaw), math.sin(yaw)
    return np.stack([x0 + cs * u - sn * v, y0 + sn * u + cs * v], axis=-1)


def world_to_cell(grid: Grid, x: npt.ArrayLike, y: npt.ArrayLike, *,
                  check: bool = True) -> tuple[int, int] | np.ndarray:
    """Array index ``(row, col)`` of the cell that contains world point ``(x, y)``.

    Parameters
    ----------
    grid : Grid
        A 2-D grid with ``resolution`` set (see :func:`cell_to_world`).
    x, y : float or array_like
        World coordinates in metres (broadcast against each other).
    check : bool, keyword-only
        Refuse points outside the map (default).  With ``False`` such points
        get indices outside ``[0, H) x [0, W)``.

    Returns
    -------
    tuple of int, or ndarray of int64 with shape (..., 2)
        ``(row, col)`` for scalar input, else an array of them.

    Raises
    ------
    GridError
        If a point lies outside the map (with ``check``); the message gives
        its coordinates.

    Notes
    -----
    The inverse of :func:`cell_to_world`: with
    :math:`(u, v) = R(-\\theta)(x - x_0, y - y_0) / r`,
    :math:`\\mathrm{col} = \\lfloor u \\rfloor` and
    :math:`\\mathrm{row} = H - 1 - \\lfloor v \\rfloor`.  A point on the
    border between two cells belongs to the one to its right (larger x) or
    below it (smaller y).

    Examples
    --------
    >>> import numpy as np, resistgrid as rg
    >>> g = rg.Grid(np.zeros((4, 6), int), resolution=0.5, origin=(-1.0, 2.0, 0.0))
    >>> world_to_cell(g, -0.75, 2.25)
    (3, 0)
    >>> world_to_cell(g, [1.9, 0.0], [3.9, 2.0]).tolist()
    [[0, 5], [3, 2]]
    """
    res, x0, y0, yaw, height = _frame(grid)
    try:
        px, py = np.broadcast_arrays(np.asarray(x, dtype=np.float64),
                                     np.asarray(y, dtype=np.float64))
    except (TypeError, ValueError):
        raise GridError(f"x and y must be numbers or arrays of one shape; got {x!r}, "
                        f"{y!r}") from None
    dx, dy = px - x0, py - y0
    cs, sn = math.cos(yaw), math.sin(yaw)
    u = (cs * dx + sn * dy) / res
    v = (-sn * dx + cs * dy) / res
    with np.errstate(invalid="ignore"):
        fu, fv = np.floor(u), np.floor(v)
    finite = np.isfinite(fu) & np.isfinite(fv)
    big = float(2**62)
    col = np.clip(np.where(finite, fu, 0.0), -big, big).astype(np.int64)
    row = (height - 1) - np.clip(np.where(finite, fv, 0.0), -big, big).astype(np.int64)
    if check:
        inside = finite & (row >= 0) & (row < height) & (col >= 0) & (col < grid.shape[1])
        if not inside.all():
            i = np.unravel_index(int(np.flatnonzero(~inside.ravel())[0]), inside.shape)
            raise GridError(
                f"world point (x={float(px[i])!r}, y={float(py[i])!r}) lies outside the map: "
                f"{grid.shape[1]} x {height} cells of {res} m from origin "
                f"({x0}, {y0}, yaw {yaw})"
            )
    out = np.stack([row, col], axis=-1)
    if out.ndim == 1:
        return (int(out[0]), int(out[1]))
    return out



"""ROS map_server maps: the yaml, its parameters and the pixel rule.

A map yaml names an image and says how its pixels read (``mode``,
``negate``, ``occupied_thresh``, ``free_thresh``) and where the map lies in
the world (``resolution``, ``origin``); a bare image reads with
map_server's defaults (:data:`ROS_DEFAULTS`).  The checks of those
parameters serve both the yaml's keys and the keyword arguments of
:func:`resistgrid.io.load_map`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._text import show, show_path
from .._validation import check_choice
from ..exceptions import GridError, ParameterError
from ..grid import FREE, OBSTACLE
from ._image import read_image
from ._reading import as_number, fail, read_bytes

__all__ = [
    "ROS_DEFAULTS",
    "ROS_MODES",
    "check_mode",
    "check_negate",
    "check_origin",
    "check_overrides",
    "check_resolution",
    "check_threshold",
    "classify",
    "labels_from_occupancy",
    "read_occupancy",
    "read_ros_yaml",
    "ros_params",
]

#: Pixel interpretations of ROS map_server (the ``mode`` key of a map yaml).
ROS_MODES = ("trinary", "scale", "raw")

#: ROS map_server's defaults, used for bare images without a yaml.
ROS_DEFAULTS = {"mode": "trinary", "negate": False, "occupied_thresh": 0.65, "free_thresh": 0.196}

_ROS_REQUIRED = ("image", "resolution", "origin", "occupied_thresh", "free_thresh")
_MAX_YAML_BYTES = 1 << 20


def check_resolution(value) -> float:
    """Metres per cell: a positive finite number."""
    v = as_number("resolution", value)
    if v <= 0:
        raise ParameterError(f"resolution must be a positive number of metres per cell; got {v!r}")
    return v


def check_threshold(name: str, value) -> float:
    """An occupancy threshold: a number in [0, 1]."""
    v = as_number(name, value)
    if not 0.0 <= v <= 1.0:
        raise ParameterError(f"{name} must lie in [0, 1]; got {v!r}")
    return v


def check_negate(value) -> bool:
    """map_server's ``negate``: 0, 1, True or False."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise ParameterError(f"negate must be 0, 1, true or false; got {value!r}")


def check_origin(value) -> tuple[float, float, float]:
    """The pose ``(x, y, yaw)`` of the lower-left corner (a missing yaw is 0)."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        if isinstance(value, np.ndarray) and value.ndim == 1:
            value = value.tolist()
        else:
            raise ParameterError(f"origin must be a list [x, y, yaw] of numbers; got {value!r}")
    if len(value) not in (2, 3):
        raise ParameterError(f"origin must be a list [x, y, yaw] of 3 numbers; got {len(value)} "
                        f"entries ({value!r})")
    vals = [as_number(f"origin[{i}]", v) for i, v in enumerate(value)]
    if len(vals) == 2:
        vals.append(0.0)
    return (vals[0], vals[1], vals[2])


def check_mode(value) -> str:
    """One of :data:`ROS_MODES`, in any case and with blanks around it."""
    if isinstance(value, str):
        value = value.strip().lower()
    return check_choice("mode", value, ROS_MODES)

#: The check of each parameter, in the order a yaml's keys are checked.
_CHECKS = {
    "resolution": check_resolution,
    "origin": check_origin,
    "occupied_thresh": lambda v: check_threshold("occupied_thresh", v),
    "free_thresh": lambda v: check_threshold("free_thresh", v),
    "negate": check_negate,
    "mode": check_mode,
}


def check_overrides(**values) -> dict:
    """The parameters given as keyword arguments (those not None), checked in the
    order given."""
    return {key: _CHECKS[key](value) for key, value in values.items() if value is not None}


def classify(grey: np.ndarray, alpha: np.ndarray | None, ncolour: int, *, mode: str,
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


def labels_from_occupancy(occ: np.ndarray, unknown: str) -> np.ndarray:
    """``OBSTACLE`` where occupied (and, with ``unknown="obstacle"``, unknown), else ``FREE``."""
    blocked = occ == 1
    if unknown == "obstacle":
        blocked |= occ == -1
    return np.where(blocked, OBSTACLE, FREE).astype(np.int8)


def read_ros_yaml(path: Path) -> tuple[dict, dict[str, int]]:
    """The yaml's mapping and the line of each top-level key."""
    import yaml

    data = read_bytes(path)
    if len(data) > _MAX_YAML_BYTES:
        raise fail(path, f"{len(data)} bytes is far too large for a ROS map yaml "
                   f"(limit {_MAX_YAML_BYTES})")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise fail(path, f"not UTF-8 text (byte 0x{data[exc.start]:02x})", line) from None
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
        raise fail(path, f"not valid YAML: {problem}", line) from None
    except RecursionError:
        raise fail(path, "not valid YAML: nested too deeply") from None
    except Exception as exc:  # a tagged value PyYAML cannot build, e.g. "!!float abc"
        raise fail(path, f"not valid YAML: a value cannot be read ({type(exc).__name__}: "
                   f"{exc})", _bad_yaml_value_line(node)) from None
    if not isinstance(node, yaml.MappingNode) or not isinstance(doc, dict):
        got = "an empty file" if doc is None else f"a {type(doc).__name__}"
        raise fail(path, "expected a mapping with keys " + ", ".join(_ROS_REQUIRED)
                   + f"; got {got}", 1)
    lines: dict[str, int] = {}
    for key_node, _ in node.value:
        if isinstance(key_node, yaml.ScalarNode):
            name = key_node.value
            line = key_node.start_mark.line + 1
            if name in lines:
                raise fail(path, f"duplicate key {name!r} (first on line {lines[name]})",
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


def ros_params(path: Path, doc: dict, lines: dict[str, int]) -> dict:
    """The checked keys of a map yaml, with defaults for ``negate`` and ``mode``, the
    path of its ``image`` and the line that names it (``image_line``)."""
    missing = [k for k in _ROS_REQUIRED if k not in doc]
    if missing:
        raise fail(path, f"missing required key{'s' if len(missing) > 1 else ''} "
                   + ", ".join(repr(k) for k in missing) + " (a ROS map yaml needs "
                   + ", ".join(_ROS_REQUIRED) + ")")
    params = {"negate": ROS_DEFAULTS["negate"], "mode": ROS_DEFAULTS["mode"]}
    for key, check in _CHECKS.items():
        if key not in doc:
            continue
        try:
            params[key] = check(doc[key])
        except GridError as exc:
            raise fail(path, str(exc), lines.get(key)) from None
    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise fail(path, f"image must be the file name of the map image; got {image!r}",
                   lines.get("image"))
    img = Path(image.strip())
    if not img.is_absolute():
        img = path.parent / img
    try:
        found = img.is_file()
        why = "" if found else ("is not a regular file" if img.exists() else "does not exist")
    except OSError as exc:  # a name too long for the file system, say
        found, why = False, f"cannot be looked up ({exc.strerror or type(exc).__name__})"
    if not found:
        raise fail(path, f"image {show(image, 80)} {why} (looked for {show_path(img)})",
                   lines.get("image"))
    params["image"] = img
    params["image_line"] = lines.get("image")
    return params


def read_occupancy(path: Path, *, is_yaml: bool, unknown: str,
                   overrides: dict) -> tuple[np.ndarray, dict]:
    """Labels and world frame of a map yaml and its image (``is_yaml``), or of a
    bare image read with map_server's defaults.

    The pixel parameters in ``overrides`` replace the yaml's (or the defaults);
    the frame (``resolution``, ``origin``) is the yaml's, empty for an image.
    """
    meta: dict = {}
    if is_yaml:
        doc, lines = read_ros_yaml(path)
        params = ros_params(path, doc, lines)
        img, named = params.pop("image"), params.pop("image_line")
        meta = {"resolution": params.pop("resolution"), "origin": params.pop("origin")}
    else:
        params, img, named = dict(ROS_DEFAULTS), path, None
    params.update({k: overrides[k] for k in ROS_DEFAULTS if k in overrides})
    if params["free_thresh"] > params["occupied_thresh"]:
        raise fail(path, f"free_thresh ({params['free_thresh']}) must not exceed "
                   f"occupied_thresh ({params['occupied_thresh']})")
    try:
        grey, alpha, ncolour, white = read_image(img)
    except GridError as exc:
        if named is None:
            raise
        raise type(exc)(f"{exc} (the image named on line {named} of {path})") from None
    occ = classify(grey, alpha, ncolour, white=white, **params)
    return labels_from_occupancy(occ, unknown), meta

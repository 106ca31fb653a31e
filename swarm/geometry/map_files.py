"""Occupancy-grid maps in the ROS ``map_server`` format, as static obstacles.

A map is a YAML file naming an image (``image``, ``resolution``, ``origin [x, y, yaw]``, ``negate``,
``occupied_thresh``, ``free_thresh``, optional ``mode``). Each pixel becomes a square cell, occupied or free; the
image's first row is the map's top (largest y) and ``origin`` is the lower-left corner of the lower-left pixel.
A pixel's occupancy follows nav2's ``map_io`` (ROS 2):

- ``trinary`` (the default) and ``scale``: ``shade`` is the mean of the colour channels over [0, 1] (in trinary mode
  an alpha channel is averaged in, as map_server does; in scale mode a pixel that is not opaque is unknown);
  ``occ = 1 - shade`` (``negate: 0``) or ``shade`` (``negate: 1``); occupied if ``occ > occupied_thresh``, free if
  ``occ < free_thresh``, otherwise unknown (scale's in-between grades count as unknown here: obstacles are binary);
- ``raw``: the pixel value 0..255 *is* the occupancy in percent: occupied if ``value > occupied_thresh * 100``, free
  if ``value < free_thresh * 100``, unknown otherwise and above 100 (``negate`` does not apply, as in nav2).

Unknown cells are occupied or free as the loader's ``unknown`` says ("occupied" by default: a robot should not
plan through what nobody has seen). The area outside the image is free.

The module is pure apart from :func:`load_occupancy_map`, which reads the two files. PyYAML and Pillow are imported
only when a map is loaded: a process that never sees a map does not pay for them. The geometry derived from the
cells is :mod:`swarm.geometry.grid_map`'s.
"""

from __future__ import annotations

import difflib
import math
import re
import reprlib
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from swarm.geometry.grid_map import OccupancyMap

__all__ = ["MAX_SIDE", "MapError", "MapSpec", "load_occupancy_map", "parse_map_yaml", "parse_occupancy_map"]


MAX_SIDE = 8192  # pixels: 67 M cells, ~0.35 GB kept (more while building); real maps are a few thousand a side
MAX_YAML_BYTES = 1 << 20  # a map YAML is a dozen lines; anything this large is not one
MODES = ("trinary", "scale", "raw")
UNKNOWN_AS = ("occupied", "free")
REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
OPTIONAL_KEYS = ("mode",)
YAW_TOLERANCE = 1e-9  # radians: map savers write 0 as 0.0, -0.0 or 1e-17; anything else is a rotated map


class MapError(ValueError):
    """A map file that cannot be used. ``str()`` is one line: ``FILE: field: what is wrong``."""

    def __init__(self, source: str, where: str, message: str):
        self.source = source
        self.where = where
        self.message = message
        text = ": ".join(part for part in (source, where, message) if part)
        super().__init__(" ".join(text.splitlines()))


# -- the YAML file ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MapSpec:
    """The checked contents of a map_server YAML file."""

    image: str  # as written: relative to the YAML file's folder, or absolute
    resolution: float  # metres per pixel
    origin: tuple[float, float]  # the lower-left corner of the lower-left pixel (yaw is always 0)
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str = "trinary"


_REPR = reprlib.Repr()  # bounded: a YAML alias can make a value that is tiny on disk and huge when printed
_REPR.maxlevel, _REPR.maxlist, _REPR.maxdict, _REPR.maxstring, _REPR.maxother = 2, 4, 4, 80, 80


def _show(value: Any) -> str:
    """The type and a bounded repr of a value from the file, for a message."""
    return f"{_type_name(value)} {_REPR.repr(value)}"


def _type_name(value: Any) -> str:
    return {bool: "boolean", int: "integer", float: "number", str: "string", list: "list", dict: "mapping"}.get(
        type(value), type(value).__name__
    )


def _number(value: Any, source: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        hint = ""
        if isinstance(value, str):
            try:
                hint = f" (YAML reads it as text: write {float(value)!r})"
            except ValueError:
                pass
        raise MapError(source, where, f"expected a number, got {_show(value)}{hint}")
    if not math.isfinite(value):
        raise MapError(source, where, f"expected a finite number, got {value!r}")
    return float(value)


def _yaml_problem(error: Exception) -> tuple[str, str]:
    """(where, what) of a YAML error: its line and column when PyYAML knows them."""
    mark = getattr(error, "problem_mark", None) or getattr(error, "context_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    problem = getattr(error, "problem", None)
    if problem is None:  # a ReaderError (bytes that are not text): only its first line is the message
        problem = (str(error).splitlines() or [type(error).__name__])[0]
        if getattr(error, "position", None) is not None:
            where = f"byte {error.position}"
    context = getattr(error, "context", None)  # "while parsing a flow sequence", "expected a single document"
    return where, f"invalid YAML ({context + ', ' if context else ''}{problem})"


def parse_map_yaml(text: str | bytes, source: str = "<memory>") -> MapSpec:
    """The map_server keys of a YAML document, checked; extra keys are ignored (map files often carry some), but
    one that looks like a misspelling of a missing known key is an error that says so."""
    import yaml

    if len(text) > MAX_YAML_BYTES:
        raise MapError(source, "", f"more than {MAX_YAML_BYTES} bytes: too large for a map YAML file")
    try:
        table = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise MapError(source, *_yaml_problem(error)) from None
    except (ValueError, RecursionError) as error:  # e.g. an undecodable byte string, absurd nesting
        raise MapError(source, "", f"invalid YAML ({type(error).__name__}: {str(error)[:120]})") from None
    if table is None:
        raise MapError(source, "", f"empty file: expected the keys {', '.join(REQUIRED_KEYS)}")
    if not isinstance(table, Mapping):
        raise MapError(source, "", f"expected a mapping of map_server keys, got a {_type_name(table)}")
    known = REQUIRED_KEYS + OPTIONAL_KEYS
    extras = [str(key) for key in table if key not in known]
    for key in known:
        close = difflib.get_close_matches(key, extras, n=1) if key not in table else []
        if close:
            raise MapError(source, close[0][:80], f"unknown key; did you mean {key!r}?")
    for key in REQUIRED_KEYS:
        if key not in table:
            raise MapError(source, key, "missing required key")

    image = table["image"]
    if not isinstance(image, str) or not image.strip():
        raise MapError(source, "image", f"expected the image's file name, got {_show(image)}")

    resolution = _number(table["resolution"], source, "resolution")
    if resolution <= 0:
        raise MapError(source, "resolution", f"must be > 0, got {table['resolution']!r}")

    origin = table["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise MapError(source, "origin", f"expected [x, y, yaw], got {_show(origin)}")
    x, y, yaw = (_number(v, source, f"origin[{k}]") for k, v in enumerate(origin))
    if abs(yaw) > YAW_TOLERANCE:
        raise MapError(source, "origin", f"yaw {origin[2]!r} is not supported (rotated maps); use 0")

    negate = table["negate"]
    if isinstance(negate, bool):
        pass
    elif isinstance(negate, int) and negate in (0, 1):
        negate = bool(negate)
    else:
        raise MapError(source, "negate", f"must be 0 or 1, got {_show(negate)}")

    thresholds = {}
    for key in ("occupied_thresh", "free_thresh"):
        value = _number(table[key], source, key)
        if not 0.0 <= value <= 1.0:
            raise MapError(source, key, f"must be in [0, 1], got {table[key]!r}")
        thresholds[key] = value
    if thresholds["free_thresh"] >= thresholds["occupied_thresh"]:
        raise MapError(
            source,
            "free_thresh",
            f"must be < occupied_thresh ({table['occupied_thresh']!r}), got {table['free_thresh']!r}",
        )

    mode = table.get("mode", "trinary")
    if mode not in MODES:
        raise MapError(source, "mode", f"expected one of {', '.join(map(repr, MODES))}, got {_REPR.repr(mode)}")

    return MapSpec(image, resolution, (x, y), negate, thresholds["occupied_thresh"], thresholds["free_thresh"], mode)


# -- the image --------------------------------------------------------------------------------------------------------

_PNM_HEADER = re.compile(rb"P[1-6](?:\s+|#[^\n]*\n)+(\d+)(?:\s+|#[^\n]*\n)+(\d+)")


def _declared_size(head: bytes) -> tuple[int, int] | None:
    """The (width, height) a PNG or PNM header declares, for the files Pillow refuses before saying why."""
    if head.startswith(b"\x89PNG\r\n\x1a\n") and len(head) >= 24:
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    match = _PNM_HEADER.match(head)
    return (int(match[1]), int(match[2])) if match else None


def _size_problem(width: int, height: int) -> str | None:
    if width <= 0 or height <= 0:
        return f"{width} × {height} px has no pixels"
    if max(width, height) > MAX_SIDE:
        return f"{width} × {height} px is too large (at most {MAX_SIDE} px a side)"
    return None


def _channels(image: Any, source: str, name: str) -> tuple[np.ndarray, np.ndarray | None]:
    """(H, W, C) colour channels and (H, W) alpha (or None), as floats over [0, 1], whatever the pixel format."""
    mode = image.mode
    if mode.startswith("I;16"):  # 16-bit grey (PNG, TIFF): full precision, as map_server's image library reads it
        return np.asarray(image).astype(np.float64)[..., None] / 65535.0, None
    if mode == "I":  # 32-bit integers: what Pillow makes of a 16-bit PGM; values beyond 16 bits mean nothing here
        values = np.asarray(image)
        low, high = int(values.min()), int(values.max())
        if low < 0 or high > 65535:
            raise MapError(
                source, "image", f"{name!r}: 32-bit pixel values {low}..{high} are beyond 16 bits; save it as 8-bit"
            )
        return values.astype(np.float64)[..., None] / 65535.0, None
    if mode == "F":
        raise MapError(source, "image", f"{name!r}: floating-point pixels are not supported; save it as 8-bit grey")
    if mode == "1":
        return np.asarray(image, dtype=np.float64)[..., None], None
    if mode == "L":
        return np.asarray(image).astype(np.float64)[..., None] / 255.0, None
    try:
        if mode in ("LA", "La"):
            grey_alpha = np.asarray(image.convert("LA")).astype(np.float64) / 255.0
            return np.repeat(grey_alpha[..., :1], 3, axis=-1), grey_alpha[..., 1]  # alpha weighs 1/4, as RGBA's
        if mode in ("P", "PA"):
            transparent = mode == "PA" or "transparency" in image.info
            image = image.convert("RGBA" if transparent else "RGB")
        elif mode == "RGBa":
            image = image.convert("RGBA")
        elif mode not in ("RGB", "RGBA"):
            image = image.convert("RGB")  # CMYK, YCbCr, LAB, HSV, RGBX
    except (ValueError, OSError):
        raise MapError(source, "image", f"{name!r}: pixel format {mode!r} is not supported") from None
    pixels = np.asarray(image).astype(np.float64) / 255.0
    if image.mode == "RGBA":
        return pixels[..., :3], pixels[..., 3]
    return pixels, None


def _open_pixels(open_image: Callable[[str], BinaryIO], name: str, source: str) -> tuple[np.ndarray, np.ndarray | None]:
    """The image's channels (see :func:`_channels`), every failure a one-line :class:`MapError` on ``image``."""
    from PIL import Image, UnidentifiedImageError

    try:
        stream = open_image(name)
    except (OSError, ValueError) as error:  # ValueError: a NUL in the name
        reason = getattr(error, "strerror", None) or _first_line(error)
        raise MapError(source, "image", f"cannot read {_REPR.repr(name)} ({reason})") from None
    with stream, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Pillow warns about odd files; the user hears of real problems only
        try:
            image = Image.open(stream)
        except (UnidentifiedImageError, Image.DecompressionBombError) as error:
            stream.seek(0)
            size = _declared_size(stream.read(64))
            problem = _size_problem(*size) if size else None
            if problem is None and isinstance(error, Image.DecompressionBombError):
                problem = f"too large (at most {MAX_SIDE} px a side)"
            message = f"{name!r}: {problem}" if problem else f"cannot read {name!r} (cannot identify image file)"
            raise MapError(source, "image", message) from None
        except Exception as error:  # a corrupt file can raise almost anything from the decoder
            raise MapError(source, "image", f"cannot read {name!r} ({_first_line(error)})") from None
        problem = _size_problem(*image.size)
        if problem:
            raise MapError(source, "image", f"{name!r}: {problem}")
        try:
            image.load()
        except Exception as error:
            raise MapError(source, "image", f"cannot read {name!r} ({_first_line(error)})") from None
        return _channels(image, source, name)


def _first_line(error: BaseException) -> str:
    text = (str(error).splitlines() or [""])[0].strip()
    return text[:160] or type(error).__name__


def _occupancy_of(colour: np.ndarray, alpha: np.ndarray | None, spec: MapSpec, unknown: str) -> np.ndarray:
    """(H, W) bool in the image's row order (row 0 at the top): occupied cells, unknown ones per ``unknown``."""
    if spec.mode == "raw":
        percent = np.floor(colour.mean(axis=-1) * 255.0 + 0.5)  # std::round, as nav2
        occupied = (percent > spec.occupied_thresh * 100.0) & (percent <= 100.0)
        free = percent < spec.free_thresh * 100.0
    else:
        if spec.mode == "trinary" and alpha is not None:  # map_server averages alpha in with the colour
            shade = (colour.sum(axis=-1) + alpha) / (colour.shape[-1] + 1)
        else:
            shade = colour.mean(axis=-1)
        occ = shade if spec.negate else 1.0 - shade
        occupied = occ > spec.occupied_thresh
        free = occ < spec.free_thresh
        if spec.mode == "scale" and alpha is not None:
            see_through = alpha < 1.0
            occupied &= ~see_through
            free &= ~see_through
    return occupied | ~free if unknown == "occupied" else occupied


def parse_occupancy_map(
    yaml_text: str | bytes,
    open_image: Callable[[str], BinaryIO],
    source: str = "<memory>",
    *,
    unknown: str = "occupied",
) -> OccupancyMap:
    """The map of a YAML text; ``open_image(name)`` opens the image it names as a binary stream (tests pass
    in-memory images; :func:`load_occupancy_map` opens files next to the YAML file)."""
    if unknown not in UNKNOWN_AS:
        raise ValueError(f"unknown must be one of {UNKNOWN_AS}, got {unknown!r}")
    spec = parse_map_yaml(yaml_text, source)
    colour, alpha = _open_pixels(open_image, spec.image, source)
    occupied = _occupancy_of(colour, alpha, spec, unknown)
    return OccupancyMap(occupied[::-1], spec.resolution, spec.origin, source)


def load_occupancy_map(yaml_path: str | Path, *, unknown: str = "occupied") -> OccupancyMap:
    """The map of a map_server YAML file (its image relative to the YAML file's folder). ``unknown``: what the
    cells between the thresholds are, "occupied" (the default) or "free". Errors: :class:`MapError`, one line."""
    source = str(yaml_path)
    path = Path(yaml_path)
    try:
        with path.open("rb") as stream:
            text = stream.read(MAX_YAML_BYTES + 1)
    except OSError as error:
        raise MapError(source, "", f"cannot read ({error.strerror or error})") from None
    return parse_occupancy_map(text, lambda name: (path.parent / name).open("rb"), source, unknown=unknown)

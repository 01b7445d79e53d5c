"""Occupancy maps in the ROS ``map_server`` format: a YAML file naming an image beside it.

Keys (as map_server reads them): ``image`` (required; relative to the YAML's folder),
``resolution`` (required, m per pixel, > 0), ``origin`` (required, ``[x, y, yaw]``: the map-frame
pose of the image's lower-left pixel; ``yaw`` is ignored, as most ROS consumers do),
``negate`` (0/1, default 0), ``occupied_thresh`` (default 0.65), ``free_thresh`` (default 0.196),
``mode`` (``trinary`` default, ``scale`` or ``raw``).

Per pixel with value ``v`` (colour images are averaged over their colour channels, alpha
ignored, as map_server does): ``p = (255 - v) / 255`` (``v / 255`` with ``negate``); ``p >
occupied_thresh`` is occupied, ``p < free_thresh`` is free, anything else unknown. In ``raw``
mode ``v`` is the occupancy in percent: 0..100 compared as ``v / 100`` with the same thresholds,
above 100 unknown. ``scale`` mode only changes how map_server publishes intermediate values;
for obstacles it is read as ``trinary``.

Occupied cells get ``obstacle_height`` (m); unknown cells are occupied or free by ``unknown``.
Pixels are max-pooled onto the scenario grid (:func:`.grid.resample_max`), so an occupied pixel
makes its whole cell an obstacle. The scenario's ``(0, 0)`` is the map frame's ``origin``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml

from ..errors import ScenarioError
from .grid import HeightGrid, resample_max

__all__ = ["load_occupancy", "classify", "MODES"]

MODES = ("trinary", "scale", "raw")
_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode")
FREE, OCCUPIED, UNKNOWN = 0, 1, 2


def _number(doc: dict, file: str, key: str, default: float | None = None, lo: float = 0.0, hi: float = 1.0,
            strict_lo: bool = False) -> float:
    """``doc[key]`` (else ``default``) as a finite number: ``> lo`` with ``strict_lo``, else in ``[lo, hi]``."""
    v = doc.get(key, default)
    what = "a number" + (f" > {lo:g}" if strict_lo else f" in [{lo:g}, {hi:g}]")
    if v is None:
        raise ScenarioError(file, key, f"missing ({what})")
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(file, key, f"expected {what}, got {v!r}")
    if (strict_lo and not v > lo) or (not strict_lo and not lo <= v <= hi):
        raise ScenarioError(file, key, f"expected {what}, got {v!r}")
    return float(v)


def _read_doc(path: Path) -> dict:
    file = str(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(file, "", "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(file, "", f"cannot read the file ({exc})") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(file, "", f"invalid YAML: {getattr(exc, 'problem', None) or exc}") from None
    if not isinstance(doc, dict):
        raise ScenarioError(file, "", "expected a ROS map_server mapping (image, resolution, origin, ...)")
    unknown = sorted(set(doc) - set(_KEYS))
    if unknown:
        raise ScenarioError(file, str(unknown[0]), f"unknown key; map_server keys are {', '.join(_KEYS)}")
    return doc


def _read_pixels(path: Path, yaml_file: str) -> np.ndarray:
    """``(H, W) float64`` pixel values, colour channels averaged (alpha dropped)."""
    from .heightmap import read_gray_image

    if not path.is_file():
        raise ScenarioError(yaml_file, "image", f"file not found: {path}")
    try:
        from PIL import Image

        with Image.open(path) as im:
            if im.mode in ("RGB", "RGBA", "LA", "P"):
                rgb = np.asarray(im.convert("RGBA" if im.mode != "LA" else "LA"), dtype=np.float64)
                return rgb[..., :-1].mean(axis=2) if rgb.shape[2] > 1 else rgb[..., 0]
    except (OSError, ValueError) as exc:
        raise ScenarioError(str(path), "", f"cannot read the image ({exc})") from None
    return read_gray_image(path)[0]


def classify(pixels: np.ndarray, *, negate: bool, occupied_thresh: float, free_thresh: float,
             mode: str = "trinary") -> np.ndarray:
    """``(H, W) int8`` FREE (0), OCCUPIED (1) or UNKNOWN (2) of pixel values ``(H, W)`` (0..255)."""
    if mode == "raw":
        p = pixels / 100.0
        known = pixels <= 100
    else:
        p = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
        known = np.ones(pixels.shape, dtype=bool)
    out = np.full(pixels.shape, UNKNOWN, dtype=np.int8)
    out[known & (p > occupied_thresh)] = OCCUPIED
    out[known & (p < free_thresh)] = FREE
    return out


def load_occupancy(path: str | Path, grid: float, *, obstacle_height: float = 7.0,
                   unknown: str = "occupied") -> HeightGrid:
    """The :class:`HeightGrid` of the map_server YAML at ``path`` (see the module docstring)."""
    path = Path(path)
    file = str(path)
    doc = _read_doc(path)
    image = doc.get("image")
    if not isinstance(image, str) or not image:
        raise ScenarioError(file, "image", f"expected the image file name, got {image!r}")
    resolution = _number(doc, file, "resolution", lo=0.0, strict_lo=True)
    origin = doc.get("origin")
    if (not isinstance(origin, list) or len(origin) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in origin)):
        raise ScenarioError(file, "origin", f"expected [x, y, yaw] (3 numbers), got {origin!r}")
    occ = _number(doc, file, "occupied_thresh", 0.65, 0.0, 1.0)
    free = _number(doc, file, "free_thresh", 0.196, 0.0, 1.0)
    if free > occ:
        raise ScenarioError(file, "free_thresh", f"must be <= occupied_thresh ({occ:g}), got {free:g}")
    negate = doc.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise ScenarioError(file, "negate", f"expected 0 or 1, got {negate!r}")
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise ScenarioError(file, "mode", f"expected one of {', '.join(MODES)}, got {mode!r}")
    if unknown not in ("free", "occupied"):
        raise ValueError(f"unknown must be 'free' or 'occupied', got {unknown!r}")
    pixels = _read_pixels(path.parent / image, file)
    cls = classify(pixels, negate=bool(negate), occupied_thresh=occ, free_thresh=free, mode=mode)
    blocked = (cls == OCCUPIED) | ((cls == UNKNOWN) if unknown == "occupied" else False)
    heights = np.where(blocked, float(obstacle_height), 0.0)[::-1].T  # row 0 is the top (largest y)
    return HeightGrid(resample_max(heights, resolution, grid), grid, (float(origin[0]), float(origin[1])), file)

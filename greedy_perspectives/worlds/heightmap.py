"""Height maps from a ``.npy`` array or a grayscale PNG/TIFF image.

- ``.npy``: a 2-D real array, ``a[i, j]`` = height (m) of source cell ``(i, j)`` with ``x`` along
  the first axis, exactly as a scenario's ``map.npy``. No pickles.
- Image (``.png``, ``.tif``, ``.tiff``, ``.pgm``; read with Pillow): one channel (Pillow modes ``1``,
  ``L``, ``I;16``, ``I``, ``F``). Row 0 is the top of the picture, the map's largest ``y``, and
  columns run along ``x`` (the convention of ROS map images), so pixel ``(row r, column c)`` of
  an ``H``-row image is source cell ``(c, H - 1 - r)``. Heights: ``value / max_level * max_height``
  (``max_level`` = 1, 255, 65535 or 2^31-1 by the image's bit depth) with ``max_height``, or
  ``value * metres_per_level`` (the only form for float images).

The source cells are ``resolution`` m wide (default: the scenario grid) and are max-pooled onto
the scenario grid (:func:`.grid.resample_max`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from .grid import HeightGrid, resample_max

__all__ = ["load_heightmap", "read_gray_image", "IMAGE_SUFFIXES"]

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".pgm")
#: Pillow mode -> the largest level (``--max-height`` maps it to the given height; None: float image).
_MAX_LEVEL = {"1": 1, "L": 255, "I;16": 65535, "I;16B": 65535, "I;16L": 65535, "I": 2 ** 31 - 1, "F": None}


def read_gray_image(path: Path) -> tuple[np.ndarray, str]:
    """``(H, W)`` pixel values (float64) of a one-channel image and its Pillow mode."""
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - depends on the installation
        raise ScenarioError(str(path), "", "reading images needs Pillow: "
                                           "pip install 'greedy-perspectives[worlds]'") from None
    try:
        with Image.open(path) as im:
            mode = im.mode
            if mode not in _MAX_LEVEL:
                raise ScenarioError(str(path), "", f"not a grayscale image (mode {mode}, {len(im.getbands())} "
                                                   "channels); save it with one channel (mode L)")
            values = np.asarray(im, dtype=np.float64)
    except ScenarioError:
        raise
    except FileNotFoundError:
        raise ScenarioError(str(path), "", "file not found") from None
    except (OSError, ValueError) as exc:
        raise ScenarioError(str(path), "", f"cannot read the image ({exc})") from None
    if values.ndim != 2 or values.size == 0:
        raise ScenarioError(str(path), "", f"expected a 2-D image, got shape {values.shape}")
    return values, mode


def _read_npy(path: Path) -> np.ndarray:
    try:
        a = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise ScenarioError(str(path), "", "file not found") from None
    except (OSError, ValueError) as exc:
        raise ScenarioError(str(path), "", f"not a .npy array ({exc})") from None
    if a.ndim != 2 or a.size == 0 or not np.issubdtype(a.dtype, np.number) or np.iscomplexobj(a):
        raise ScenarioError(str(path), "", f"expected a non-empty 2-D real array, got {a.dtype} {a.shape}")
    return a.astype(np.float64)


def _image_heights(path: Path, max_height: float | None, metres_per_level: float | None) -> np.ndarray:
    values, mode = read_gray_image(path)
    if (max_height is None) == (metres_per_level is None):
        raise ScenarioError(str(path), "", "give exactly one of --max-height M or --metres-per-level M for an image")
    level = _MAX_LEVEL[mode]
    if max_height is not None:
        if level is None:
            raise ScenarioError(str(path), "", "a float image has no top level: use --metres-per-level")
        heights = values / level * max_height
    else:
        heights = values * metres_per_level
    return heights[::-1].T.copy()  # row 0 is the top (largest y); columns run along x


def load_heightmap(path: str | Path, grid: float, *, resolution: float | None = None,
                   max_height: float | None = None, metres_per_level: float | None = None) -> HeightGrid:
    """The :class:`HeightGrid` of a ``.npy`` or grayscale image height map (see the module docstring)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        heights = _read_npy(path)
    elif suffix in IMAGE_SUFFIXES:
        heights = _image_heights(path, max_height, metres_per_level)
    else:
        raise ScenarioError(str(path), "", f"unknown height map type {suffix!r}; expected .npy or an image "
                                           f"({', '.join(IMAGE_SUFFIXES)})")
    if not np.isfinite(heights).all():
        raise ScenarioError(str(path), "", "heights must be finite (found NaN or inf)")
    if (heights < 0).any():
        i, j = np.argwhere(heights < 0)[0]
        raise ScenarioError(str(path), "", f"heights must be >= 0, cell [{i}, {j}] is {heights[i, j]:g}")
    res = grid if resolution is None else resolution
    if not res > 0:
        raise ScenarioError(str(path), "", f"--resolution must be > 0, got {res:g}")
    return HeightGrid(resample_max(heights, res, grid), grid, (0.0, 0.0), str(path))

"""The height-map file of a scenario (``world.height_map``): a NumPy ``.npy`` 2-D array of heights
in m, read without pickles and checked cell by cell (finite, >= 0, <= :data:`~.model.MAX_HEIGHT`).
A file in another format (PNG, TIFF, JPEG, .npz) gets an error that names the accepted one and
what the file is; ``scenario new --heightmap`` converts images (docs/worlds.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from .model import MAX_HEIGHT, _readonly
from .yamlnode import _Node

__all__: list[str] = []

#: Why heights are bounded, for messages (the limit's name and reason).
HEIGHT_WHY = "MAX_HEIGHT: float32 geometry"


#: File signatures of formats people give as a height map, for the error that names the accepted one.
_SIGNATURES = ((b"\x89PNG", "a PNG image"), (b"\xff\xd8\xff", "a JPEG image"), (b"II*\x00", "a TIFF image"),
               (b"MM\x00*", "a TIFF image"), (b"PK\x03\x04", "a zip archive (.npz?)"))


def _not_npy(path: Path, exc: Exception) -> str:
    """The error for a height map that ``np.load`` cannot read: the accepted format, and what it is."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError:
        head = b""
    what = next((name for sig, name in _SIGNATURES if head.startswith(sig)), None)
    found = f"it is {what}" if what else f"numpy says: {str(exc).splitlines()[0][:120]}"
    return (f"cannot read {path}: a height map must be a NumPy .npy file (np.save of a 2-D array of heights "
            f"in m, no pickled objects); {found}")


def _height_map(node: _Node, base: Path) -> tuple[np.ndarray, str]:
    rel = node.string("height_map")
    path = base / rel
    key = node.key("height_map")
    if not path.is_file():
        raise ScenarioError(node.file, key, f"file not found: {path}")
    try:
        hm = np.load(path, allow_pickle=False)
    except Exception as exc:  # numpy raises several types for unreadable files
        raise ScenarioError(node.file, key, _not_npy(path, exc)) from None
    if not isinstance(hm, np.ndarray) or hm.ndim != 2:
        shape = getattr(hm, "shape", None)
        raise ScenarioError(node.file, key, f"{path}: expected a 2-D array, got shape {shape}")
    if hm.size == 0:
        raise ScenarioError(node.file, key, f"{path}: the height map is empty")
    if not np.issubdtype(hm.dtype, np.number) or np.issubdtype(hm.dtype, np.complexfloating):
        raise ScenarioError(node.file, key, f"{path}: expected real numbers, got dtype {hm.dtype}")
    hm = hm.astype(np.float64)
    if not np.isfinite(hm).all():
        i, j = np.argwhere(~np.isfinite(hm))[0]
        raise ScenarioError(node.file, key, f"{path}: heights must be finite, cell [{i}, {j}] is {hm[i, j]}")
    if (hm < 0).any():
        i, j = np.argwhere(hm < 0)[0]
        raise ScenarioError(node.file, key, f"{path}: heights must be >= 0, cell [{i}, {j}] is {hm[i, j]:g}")
    if (hm > MAX_HEIGHT).any():
        i, j = np.argwhere(hm > MAX_HEIGHT)[0]
        raise ScenarioError(node.file, key, f"{path}: heights must be <= {MAX_HEIGHT:g} m ({HEIGHT_WHY}), "
                                            f"cell [{i}, {j}] is {hm[i, j]:g}")
    return _readonly(hm), rel

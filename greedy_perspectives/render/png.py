"""Writing rendered views as PNG files (8-bit RGB, no filter, zlib level 6), with the standard library only."""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np

from ..files import write_bytes_atomic

__all__ = ["write_png", "encode_png"]


def encode_png(rgb: np.ndarray) -> bytes:
    """PNG bytes of an ``(height, width, 3) uint8`` image, top row first."""
    img = np.ascontiguousarray(rgb, dtype=np.uint8)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"expected an (height, width, 3) image, got shape {img.shape}")
    h, w, _ = img.shape
    raw = np.concatenate([np.zeros((h, 1), dtype=np.uint8), img.reshape(h, w * 3)], axis=1).tobytes()

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def write_png(path: str | os.PathLike, rgb: np.ndarray) -> None:
    """Write ``rgb`` to ``path`` atomically (temporary file, then rename)."""
    write_bytes_atomic(path, encode_png(rgb))

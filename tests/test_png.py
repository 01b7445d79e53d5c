"""The PNG writer (render/png.py): a valid PNG whose pixels decode back exactly; atomic writes."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from greedy_perspectives.render import image as old_home
from greedy_perspectives.render.png import encode_png, write_png


def chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    out, k = [], 8
    while k < len(data):
        (n,) = struct.unpack(">I", data[k:k + 4])
        tag, body = data[k + 4:k + 8], data[k + 8:k + 8 + n]
        (crc,) = struct.unpack(">I", data[k + 8 + n:k + 12 + n])
        assert crc == zlib.crc32(tag + body) & 0xFFFFFFFF
        out.append((tag, body))
        k += 12 + n
    return out


def test_png_decodes_back_to_the_same_pixels(tmp_path):
    rgb = np.arange(5 * 7 * 3, dtype=np.uint8).reshape(5, 7, 3)  # height 5, width 7
    data = encode_png(rgb)
    parts = chunks(data)
    assert [t for t, _ in parts] == [b"IHDR", b"IDAT", b"IEND"]
    assert struct.unpack(">IIBBBBB", parts[0][1]) == (7, 5, 8, 2, 0, 0, 0)  # 8-bit RGB
    raw = np.frombuffer(zlib.decompress(parts[1][1]), dtype=np.uint8).reshape(5, 1 + 7 * 3)
    assert (raw[:, 0] == 0).all()  # filter type 0 on every row
    assert np.array_equal(raw[:, 1:].reshape(5, 7, 3), rgb)
    write_png(tmp_path / "a.png", rgb)
    assert (tmp_path / "a.png").read_bytes() == data and list(tmp_path.iterdir()) == [tmp_path / "a.png"]
    assert old_home.encode_png is encode_png and old_home.write_png is write_png


@pytest.mark.parametrize("shape", [(4, 4), (4, 4, 4), (3,)])
def test_png_rejects_anything_but_height_width_3(shape):
    with pytest.raises(ValueError, match="expected an \\(height, width, 3\\) image"):
        encode_png(np.zeros(shape, dtype=np.uint8))

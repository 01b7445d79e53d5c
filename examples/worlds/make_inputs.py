"""Make the example inputs of docs/worlds.md: a ROS occupancy map of a yard and walkers' tracks.

Run from this folder: ``python make_inputs.py``. Writes ``yard.pgm`` + ``yard.yaml`` (map_server
format, 0.1 m pixels, origin (-2, -1) m) and ``walkers.csv`` (three pedestrians at 10 frames per
second, columns ``pedestrian, frame, pos_x, pos_y`` in the map frame). Deterministic.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

HERE = Path(__file__).resolve().parent
RES = 0.1  # m per pixel
W, H = 240, 200  # px: 24 x 20 m
ORIGIN = (-2.0, -1.0)  # m: map-frame position of the lower-left pixel
FREE, OCCUPIED, UNKNOWN = 254, 0, 205  # map_server's trinary grey levels


def occupancy() -> np.ndarray:
    """``(H, W) uint8`` image, row 0 at the top (largest y)."""
    xs = ORIGIN[0] + (np.arange(W) + 0.5) * RES
    ys = ORIGIN[1] + (np.arange(H)[::-1] + 0.5) * RES
    x, y = np.meshgrid(xs, ys)
    img = np.full((H, W), FREE, dtype=np.uint8)
    img[(x > 20.0) & (y > 15.0)] = UNKNOWN  # the scanner never saw this corner
    img[(x >= 6.0) & (x < 11.0) & (y >= 5.0) & (y < 10.0)] = OCCUPIED  # a building
    img[(x >= 14.0) & (x < 14.3) & (y >= 3.0) & (y < 13.0)] = OCCUPIED  # a thin wall, 0.3 m
    img[(np.hypot(x - 3.0, y - 12.0) < 0.4)] = OCCUPIED  # a post
    edge = (x < ORIGIN[0] + 0.2) | (x > ORIGIN[0] + W * RES - 0.2) | (y < ORIGIN[1] + 0.2) | (y > ORIGIN[1] + H * RES - 0.2)
    img[edge] = OCCUPIED  # the fence
    return img


def walkers(rng: np.random.Generator) -> list[tuple[int, int, float, float]]:
    """``(pedestrian, frame, x, y)`` rows along three polylines at about 1.3 m/s, 10 fps."""
    paths = {
        1: [(0.0, 2.0), (18.0, 2.0)],                      # along the bottom
        2: [(2.0, 14.0), (5.0, 11.0), (12.0, 11.5), (16.0, 15.0)],  # round the building's top
        3: [(2.6, 14.5), (5.5, 11.6), (12.4, 12.1), (16.3, 15.6)],  # walking with 2
    }
    rows = []
    for ped, pts in paths.items():
        pts = np.array(pts)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        start = {1: 0, 2: 5, 3: 5}[ped]
        for k in range(int(s[-1] / 1.3 * 10) + 1):
            d = min(k * 0.13, s[-1])
            x, y = np.interp(d, s, pts[:, 0]), np.interp(d, s, pts[:, 1])
            x, y = x + rng.normal(0, 0.02), y + rng.normal(0, 0.02)
            rows.append((ped, start + k, round(float(x), 3), round(float(y), 3)))
    return sorted(rows, key=lambda r: (r[1], r[0]))


def main() -> None:
    Image.fromarray(occupancy(), mode="L").save(HERE / "yard.pgm")
    (HERE / "yard.yaml").write_text(
        "image: yard.pgm\nresolution: 0.1\norigin: [-2.0, -1.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n")
    lines = ["pedestrian,frame,pos_x,pos_y"] + [f"{p},{f},{x},{y}" for p, f, x, y in walkers(np.random.default_rng(7))]
    (HERE / "walkers.csv").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

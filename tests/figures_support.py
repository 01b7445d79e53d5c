"""Helpers of the figure tests: a PNG check and a run's plan as the figures take it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image


def check_png(path: Path, min_px: int = 300, max_px: int = 5000) -> tuple[int, int]:
    """``path`` is a valid PNG over 5 kB with both sides in ``min_px..max_px``; returns its size."""
    path = Path(path)
    assert path.is_file() and path.stat().st_size > 5000
    with Image.open(path) as im:
        assert im.format == "PNG"
        im.verify()
    with Image.open(path) as im:
        w, h = im.size
    assert min_px <= w <= max_px and min_px <= h <= max_px, (w, h)
    return w, h


def plan_of(rec: dict[str, Any], sc: Any) -> tuple[list[np.ndarray], list[Any]]:
    """A run record's ``(T, 4)`` poses per robot and each robot's camera with the run's tilt."""
    poses = [np.asarray(t["poses"]) for t in rec["trajectories"]]
    cams = [replace(sc.robots[i].camera, tilt=t["tilt"]) for i, t in enumerate(rec["trajectories"])]
    return poses, cams


def capture_figures(monkeypatch: Any, *modules: Any) -> list[Any]:
    """The matplotlib figures the figure functions of ``modules`` save, in order, kept for their
    artists' data (lines, images, collections) after the real ``save`` has written the PNG."""
    figs: list[Any] = []
    for m in modules:
        def keep(fig: Any, path: Any, *args: Any, _real: Any = m.save, **kw: Any) -> Any:
            figs.append(fig)
            return _real(fig, path, *args, **kw)

        monkeypatch.setattr(m, "save", keep)
    return figs


def marker_lines(ax: Any, marker: str, color: str | None = None) -> list[Any]:
    """The non-empty lines of ``ax`` drawn with ``marker`` (and colour ``color``), in drawing order."""
    from matplotlib.colors import same_color

    return [ln for ln in ax.get_lines() if ln.get_marker() == marker and len(ln.get_xdata())
            and (color is None or same_color(ln.get_color(), color))]

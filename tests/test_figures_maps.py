"""figures.maps: bird's-eye maps are valid PNGs, and actors are drawn in the renderer's palette."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from PIL import Image

from greedy_perspectives import figures as F
from greedy_perspectives import paper
from greedy_perspectives.render.palette import ACTOR_RGB8
from tests.figures_support import check_png


def test_birdseye_still_writes_a_png_and_without_a_path_returns_the_figure(split, tmp_path):
    check_png(F.birdseye(split, path=tmp_path / "b.png"))
    fig = F.birdseye(split)
    assert isinstance(fig, Figure)
    F.canvas.plt.close(fig)


def test_scenario_maps_of_all_five_scenarios_is_a_valid_png(scenarios, tmp_path):
    w, h = check_png(F.scenario_maps([scenarios(s) for s in paper.SCENARIOS], tmp_path / "maps.png"))
    assert w > h  # a 3 x 2 grid


def test_actor_footprints_are_filled_with_the_palettes_colours(split, tmp_path):
    path = F.scenario_maps([split], tmp_path / "split.png")
    with Image.open(path) as im:
        px = np.asarray(im.convert("RGB")).reshape(-1, 3)
    for a in range(split.n_actors):  # opaque footprint patches: the exact 8-bit palette colour
        assert (px == ACTOR_RGB8[a]).all(axis=1).sum() > 20, a

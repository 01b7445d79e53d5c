"""render.palette: one actor palette, in the forms the renderer and the figures use."""

from __future__ import annotations

import numpy as np

from greedy_perspectives import figures as F
from greedy_perspectives.render import palette as P
from greedy_perspectives.render import renderer


def test_the_derived_forms_round_the_canonical_rgb_half_up_to_8_bits():
    assert P.ACTOR_RGB.shape == (P.N_ACTOR_COLORS, 3) and P.ACTOR_RGB.dtype == np.float64
    assert P.ACTOR_RGB8.dtype == np.uint8
    assert np.array_equal(P.ACTOR_RGB8, np.floor(P.ACTOR_RGB * 255 + 0.5))
    assert P.ACTOR_HEX == ("#e64d40", "#338ce6", "#40bf59", "#f2b326", "#a659d9", "#1abfbf", "#e673b3", "#8c734d")
    assert [int(h[1:3], 16) for h in P.ACTOR_HEX] == list(P.ACTOR_RGB8[:, 0])


def test_colours_cycle_and_cannot_be_changed_in_place():
    assert P.actor_hex(P.N_ACTOR_COLORS + 1) == P.ACTOR_HEX[1]
    assert np.array_equal(P.actor_rgb(P.N_ACTOR_COLORS), P.ACTOR_RGB[0])
    assert not P.ACTOR_RGB.flags.writeable and not P.ACTOR_RGB8.flags.writeable


def test_the_renderer_and_the_figures_draw_actors_in_the_same_palette():
    assert np.array_equal(renderer.ACTOR_COLORS, P.ACTOR_RGB)  # the colours in rendered images
    assert F.ACTOR_COLORS == list(P.ACTOR_HEX) and F.ROBOT_COLORS == list(P.ROBOT_HEX)
    assert [F.actor_color(a) for a in range(10)] == [P.actor_hex(a) for a in range(10)]

"""Independent references pinned: the authors' C++'s explored-state counts for Split (REFERENCE.md,
"Published results") against our MDP, and paper.py's published tables against the paper's LaTeX."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from greedy_perspectives import mdp, paper
from greedy_perspectives import scenario as scenario_mod

#: REFERENCE.md: states the authors' C++ explored per time step t = 0..14, Split, start 0, robot 0.
AUTHORS_EXPLORED = {
    "constraints": [1, 27, 100, 238, 416, 592, 808, 1056, 1336, 1536, 1768, 2032, 2328, 2656, 3032],
    "none": [1, 27, 100, 245, 432, 616, 832, 1080, 1360, 1560, 1792, 2056, 2352, 2680, 3056],
}
PAPER_DIR = Path(__file__).resolve().parents[2] / "shared" / "paper"


@pytest.mark.parametrize("mode", ["constraints", "none"])
def test_split_robot_0_explores_the_authors_cpp_state_counts_per_step(mode):
    sc = scenario_mod.load("split")
    starts = [tuple(int(v) for v in s[:3]) for s in sc.start_states(0)]
    reserved = None
    if mode == "constraints":  # robot 0 plans first: only the other robots' start cells are reserved
        reserved = np.zeros((sc.horizon, *sc.world.shape), dtype=bool)
        for x, y, _h in starts[1:]:
            reserved[:, x, y] = True
    space = mdp.build(sc.world, sc.motion, starts[0], sc.horizon, reserved=reserved)
    per_step = [int(space.reachable[t].sum()) for t in range(sc.horizon)]
    assert per_step == AUTHORS_EXPLORED[mode]
    assert space.n_states == sum(AUTHORS_EXPLORED[mode]) == {"constraints": 17926, "none": 18189}[mode]


def _latex_table_ii() -> dict[str, tuple[float, ...]]:
    files = sorted(PAPER_DIR.glob("*.txt")) if PAPER_DIR.is_dir() else []
    if not files:
        pytest.skip(f"the paper's LaTeX source is not at {PAPER_DIR} (a checkout without ../shared)")
    tex = "\n".join(f.read_text() for f in files)
    body = tex[tex.index(r"\begin{tabular}{lcclc}"):]
    body = body[:body.index(r"\end{tabular}")]
    rows = {}
    for line in body.splitlines():
        m = re.match(r"\s*\\texttt\{(\w+)\}\s*&(.*)\\\\", line)
        if m:
            rows[m.group(1).lower()] = tuple(float(v) for v in re.findall(r"\d+(?:\.\d+)?", m.group(2)))
    return rows


def test_table_ii_equals_the_papers_latex_table():
    rows = _latex_table_ii()
    assert list(rows) == list(paper.SCENARIOS)
    for s, nums in rows.items():
        r = paper.TABLE_II[s]
        # Formation, w/o mean, w/o std, r_c, Sequential mean, Sequential std (in the LaTeX's order)
        assert nums == (r.formation, r.nocol_mean, r.nocol_std, r.collision_rate, r.seq_mean, r.seq_std), s

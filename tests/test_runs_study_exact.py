"""The optimality-gap study: its instances are a pure function of (seed, index), valid and
varied; the command plans them with every planner, never above the exact optimum, and writes its
table, data and figures."""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from greedy_perspectives.cli import cli
from greedy_perspectives.runs.study_exact import COMPARISONS, random_instance


def test_instances_are_a_pure_function_of_seed_and_index(tmp_path):
    a, b = random_instance(3, 7, tmp_path / "a"), random_instance(3, 7, tmp_path / "b")
    assert np.array_equal(a.world.height_map, b.world.height_map) and a.horizon == b.horizon
    assert np.array_equal(a.start_states(0), b.start_states(0)) and len(a.actors) == len(b.actors)
    many = [random_instance(0, i, tmp_path / "m") for i in range(12)]
    assert {sc.horizon for sc in many} <= {4, 5, 6} and len({sc.horizon for sc in many}) > 1
    assert {len(sc.actors) for sc in many} == {1, 2} and {sc.n_robots for sc in many} == {2}
    for sc in many:
        s = sc.start_states(0)
        assert (sc.world.height_map[s[:, 0], s[:, 1]] == 0).all() and tuple(s[0, :2]) != tuple(s[1, :2])
    assert len({sc.world.height_map.tobytes() for sc in many}) == 12


def test_study_command_never_beats_the_optimum_and_writes_its_files(tmp_path):
    out = tmp_path / "study"
    r = CliRunner().invoke(cli, ["study", "exact", "--instances", "2", "--seed", "1", "--out", str(out)])
    assert r.exit_code == 0, r.output
    data = json.loads((out / "study.json").read_text())
    assert [row["planner"] for row in data["summary"]] == [p for p, _ in COMPARISONS]
    for inst in data["instances"]:
        o = inst["objective"]
        for planner, ref in COMPARISONS:
            assert o[planner] <= o[ref] * (1 + 1e-12)
        assert o["exact"] <= o["exact-nocol"] * (1 + 1e-12)  # constraints never help
        assert o["nocol"] >= 0.5 * o["exact-nocol"]  # the 1/2 guarantee
    for row in data["summary"]:
        assert row["instances"] == 2 and row["min"] <= row["mean"] <= 1 + 1e-12 and 0 <= row["optimal"] <= 1
    assert "| sequential | exact | 2 |" in r.output and (out / "table.md").read_text() in r.output
    assert (out / "histogram.png").stat().st_size > 0 and (out / "worst.png").stat().st_size > 0


def test_two_worker_processes_give_the_same_rows_order_and_worst_instance():
    import pytest

    from greedy_perspectives.runs.study_exact import exact_study

    seen: dict[int, list[int]] = {1: [], 2: []}
    res = {w: exact_study(6, seed=2, workers=w, progress=lambda i, n, row, w=w: seen[w].append(row["index"]))
           for w in (1, 2)}

    def rows(r):
        return [{k: v for k, v in row.items() if k != "exact_seconds"} for row in r.instances]

    assert rows(res[1]) == rows(res[2]) and [row["index"] for row in res[2].instances] == list(range(6))
    assert seen[1] == seen[2] == list(range(6))  # progress in instance order
    (sc1, seq1, ex1), (sc2, seq2, ex2) = res[1].worst, res[2].worst
    assert sc1.name == sc2.name and seq1.objective == seq2.objective and ex1.objective == ex2.objective
    with pytest.raises(ValueError, match="workers must be >= 1"):
        exact_study(2, workers=0)

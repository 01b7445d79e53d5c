"""The shipped scenarios and how a scenario argument names a file (scenario/catalog.py)."""

from __future__ import annotations

import os

import pytest

from greedy_perspectives import paper
from greedy_perspectives import scenario as S
from greedy_perspectives.errors import ScenarioError
from greedy_perspectives.scenario.catalog import PAPER_SCENARIOS, SCENARIO_FILE, resolve, shipped_names


def _error(path) -> str:
    with pytest.raises(ScenarioError) as info:
        S.load(path)
    return str(info.value)


def test_unknown_shipped_name_suggests():
    assert _error("spilt") == "spilt: no such file or shipped scenario (did you mean 'split'?)"


def test_the_paper_scenarios_are_one_tuple_in_table_ii_order():
    assert PAPER_SCENARIOS == ("split", "large", "merge", "corridor", "forest")
    assert paper.SCENARIOS is PAPER_SCENARIOS and S.PAPER_SCENARIOS is PAPER_SCENARIOS
    assert list(paper.TABLE_II) == list(PAPER_SCENARIOS)


def test_shipped_names_are_the_paper_five_sorted():
    assert shipped_names() == sorted(PAPER_SCENARIOS)


def test_resolve_takes_a_file_a_folder_or_a_shipped_name(scenario_copy):
    folder, data, write = scenario_copy()
    p = write()
    assert resolve(p) == p
    assert resolve(folder) == folder / SCENARIO_FILE and resolve(str(folder)) == folder / SCENARIO_FILE
    shipped = resolve("split")
    assert shipped.name == SCENARIO_FILE and shipped.parent.name == "split" and shipped.is_file()


def test_resolve_without_a_close_name_lists_the_shipped_ones():
    assert _error("zzzz") == "zzzz: no such file or shipped scenario; shipped scenarios: " + ", ".join(
        sorted(PAPER_SCENARIOS))


@pytest.mark.parametrize("spec", [f"no{os.sep}such{os.sep}folder", "missing.yaml"])
def test_a_missing_path_is_file_not_found(spec):
    with pytest.raises(ScenarioError) as info:
        resolve(spec)
    assert str(info.value) == f"{spec}: file not found"

"""runs.inputs: start lists and index checks, errors that name the argument."""

from __future__ import annotations

import pytest

from greedy_perspectives.errors import GreedyPerspectivesError
from greedy_perspectives.runs.inputs import InputError, check_index, parse_starts


@pytest.mark.parametrize("text,want", [("all", list(range(10))), ("3", [3]), ("0-2", [0, 1, 2]),
                                       ("7,0,4", [7, 0, 4]), (" 1-2,2,9 ", [1, 2, 9]), ((5, 5, 1), [5, 1])])
def test_starts_parse_in_order_without_duplicates(text, want):
    assert parse_starts(text, 10) == want


@pytest.mark.parametrize("text,message", [
    ("12", "start configurations are 0..9; got '12'"),
    ("x", "expected 'all', K, K-L or K,L,...; got 'x'"),
    ("2-a", "expected 'all', K, K-L or K,L,...; got '2-a'"),
    ("3-1", "start configurations are 0..9; got '3-1'"),  # an empty range
    ((4, 10), "start configurations are 0..9; got '4,10'"),
])
def test_bad_starts_raise_an_input_error_naming_starts(text, message):
    with pytest.raises(InputError) as e:
        parse_starts(text, 10)
    assert str(e.value) == message and e.value.param == "starts"
    assert isinstance(e.value, GreedyPerspectivesError) and isinstance(e.value, ValueError)


def test_check_index_names_the_argument_and_its_range():
    assert check_index(3, 4, "robot") == 3
    for bad in (-1, 4):
        with pytest.raises(InputError, match=r"^robot must be in 0\.\.3$") as e:
            check_index(bad, 4, "robot")
        assert e.value.param == "robot"

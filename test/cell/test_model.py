"""The cell model (gmam_planner.cell.model): which arm-set sizes are planned."""
from __future__ import annotations

import pytest

from cell_fixtures import shelves_for_two_arms
from conftest import CONFIG
from gmam_planner.cell.model import PLANNED_K, check_planned_k
from gmam_planner.cell.params import ParameterError
from gmam_planner.cell.parse import load_cell


@pytest.mark.parametrize("name", ["shelves", "table", "six_arms", "eight_arms"])
def test_the_shipped_cells_are_planned(name):
    cell = load_cell(CONFIG / f"{name}.yaml")
    assert cell.k == PLANNED_K
    check_planned_k(cell)


def test_a_cell_of_two_arm_carries_is_refused_naming_k(tmp_path):
    cell = load_cell(shelves_for_two_arms(tmp_path))  # parses: the automaton takes any k
    with pytest.raises(ParameterError) as err:
        check_planned_k(cell)
    assert err.value.name == "k" and err.value.value == 2
    assert "only k = 1 is planned" in str(err.value)

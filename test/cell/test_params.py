"""Cell parameter files read as rcl reads them (gmam_planner.cell.params), so the nodes and the
CLI see one cell: flat dotted names, and errors that name the parameter and value."""
from __future__ import annotations

import pytest

from cell_fixtures import BASE, SHELVES, broken_files, error_of
from conftest import write_params
from gmam_planner.cell.params import ParameterError, load_params_file
from gmam_planner.cell.parse import load_cell


def test_not_a_params_file(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("arms: [a]\n")
    with pytest.raises(ParameterError, match="ros__parameters"):
        load_params_file(path)


def test_nested_maps_flatten_to_dotted_names(tmp_path):
    params = load_params_file(write_params(tmp_path, BASE + "robot:\n  r1:\n    base: [0.0, 1.0, 0.0, 0.0]"))
    assert params["robot.r1.base"] == [0.0, 1.0, 0.0, 0.0]


def test_a_key_written_twice_in_one_map_is_an_error_not_the_last_one_kept(tmp_path):
    with pytest.raises(ParameterError) as info:
        load_params_file(write_params(tmp_path, BASE
                                      + "planner: {timeout: 5.0}\nplanner: {gripper_time: 0.5}"))
    assert info.value.name == "params" and "key 'planner' appears twice" in str(info.value)


@pytest.mark.parametrize("value", ["~", "null", ""])
def test_a_parameter_without_a_value_is_an_error_not_its_default(tmp_path, value):
    # rcl refuses `sig_s: ~`; read as unset it would have meant the complete SIG
    err = error_of(tmp_path, BASE + f"sig_s: {value}")
    assert err.name == "sig_s" and "has no value" in str(err)


def test_numbers_with_an_exponent_but_no_dot_are_floats_as_in_rcl(tmp_path):
    params = load_params_file(write_params(tmp_path, BASE + 'x: 2e-3\ny: 1.5e3\nz: 5\nw: "2e-3"'))
    assert params["x"] == 0.002 and params["y"] == 1500.0
    assert params["z"] == 5 and isinstance(params["z"], int) and params["w"] == "2e-3"


def test_a_section_for_one_node_is_refused(tmp_path):
    path = write_params(tmp_path, BASE)
    path.write_text(path.read_text() + "/planner_node:\n  ros__parameters:\n    k: 2\n")
    with pytest.raises(ParameterError, match="section '/planner_node'.*'/[*][*]' only"):
        load_params_file(path)


@pytest.mark.parametrize("text,fragment", [
    ("/**:\n  ros__parameters: [1, 2]\n", "'ros__parameters' must be a map"),
    (b"\xff\xfe\x00bin", "not a UTF-8 text file"),
])
def test_a_file_that_is_no_parameters_map_says_so(tmp_path, text, fragment):
    path = tmp_path / "cell.yaml"
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    with pytest.raises(ParameterError, match=fragment):
        load_params_file(path)


def test_the_cli_refuses_an_alias_as_the_nodes_do(tmp_path, capsys):
    from gmam_planner.cli.main import main
    path, _ = broken_files(tmp_path)["alias"]
    assert main(["automaton", "--params", str(path)]) == 2
    assert "found the alias '*robot': ROS 2 parameters files take no YAML aliases" in capsys.readouterr().err


def test_an_anchor_without_alias_is_read_by_both(tmp_path, ros_env):
    """rcl ignores anchors; the CLI must not refuse what the nodes read."""
    path = tmp_path / "anchor.yaml"
    path.write_text(SHELVES.read_text().replace("      baxter: {model:", "      baxter: &robot {model:"))
    assert load_cell(path).arms == ("left", "right")


def test_a_yaml_error_is_one_line_that_places_it(tmp_path):
    """PyYAML's multi-line report, caret and all, becomes what was found where."""
    path, _ = broken_files(tmp_path)["missing_bracket"]
    with pytest.raises(ParameterError) as info:
        load_params_file(path)
    message = str(info.value)
    assert "\n" not in message and "^" not in message
    assert message.startswith(f"parameter 'params' = '{path}': not valid YAML: while parsing a flow sequence "
                              "(line 16, column 11): expected ',' or ']', but got ':' (line 17, column 6)")

"""Cells built from their parameters (gmam_planner.cell.parse): the automaton part, the planner,
collision and preprocessing settings, and errors that name the parameter and value."""
from __future__ import annotations

import pytest
import yaml

from cell_fixtures import BASE, SHELVES, cell_with_bag_dir, error_of
from conftest import CONFIG, write_params
from gmam_planner.cell.params import ParameterError, load_params_file
from gmam_planner.cell.parse import load_cell


def test_missing_sigs_mean_complete_graph(tmp_path):
    cell = load_cell(write_params(tmp_path, BASE))
    assert cell.sig_s is None and cell.sig_h is None


def test_empty_marker_means_no_edge(tmp_path):
    cell = load_cell(write_params(tmp_path, BASE + 'sig_s: [""]\nsig_h: ["a:b"]'))
    assert cell.sig_s == () and cell.sig_h == ((("a",), ("b",)),)


def test_literal_empty_list_is_rejected_with_how_to_write_it(tmp_path):
    err = error_of(tmp_path, BASE + "sig_s: []")
    assert err.name == "sig_s" and '[""]' in str(err)


def test_k2_sets_are_parsed_in_arm_order(tmp_path):
    cell = load_cell(write_params(tmp_path, 'arms: [a, b, c]\nk: 2\nsig_h: ["b+a:c+b"]'))
    assert cell.sig_h == ((("a", "b"), ("b", "c")),)


@pytest.mark.parametrize("body,name,fragment", [
    ("arms: [a, b, c]\nk: 0", "k", ">= 1"),
    ("arms: [a, b, c]\nk: 4", "k", "<= 3"),
    ("arms: [a, b, c]\nk: two", "k", "integer"),
    (BASE + 'sig_s: ["a:z"]', "sig_s", "unknown arm 'z'"),
    (BASE + 'sig_h: ["a+a:b"]', "sig_h", "repeated"),
    (BASE + 'sig_h: ["a-b"]', "sig_h", "malformed"),
    (BASE + 'sig_h: ["a:b:c"]', "sig_h", "malformed"),
    (BASE + 'sig_h: [":b"]', "sig_h", "malformed"),
    (BASE + 'sig_s: ["a+b:c"]', "sig_s", "has 2 arms, k = 1"),
    (BASE + 'sig_s: ["a:a"]', "sig_s", "self-loop"),
    (BASE + 'sig_s: ["a:b", "b:a"]', "sig_s", "twice"),
    ("arms: [a, a]\nk: 1", "arms", "unique"),
    ("k: 1", "arms", "missing"),
])
def test_bad_parameters_name_the_field_and_value(tmp_path, body, name, fragment):
    err = error_of(tmp_path, body)
    assert err.name == name
    assert fragment in str(err)
    assert name in str(err)


def test_bad_edge_value_is_quoted(tmp_path):
    err = error_of(tmp_path, BASE + 'sig_s: ["a:zz"]')
    assert "'a:zz'" in str(err)


@pytest.mark.parametrize("name,n,stable,handoffs", [("shelves", 2, 2, 1), ("table", 4, 4, 5),
                                                    ("six_arms", 6, 6, 5), ("eight_arms", 8, 8, 7)])
def test_shipped_cells(name, n, stable, handoffs):
    from gmam_planner.automaton import build_automaton
    cell = load_cell(CONFIG / f"{name}.yaml")
    assert len(cell.arms) == n and cell.k == 1
    s = build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h).summary()
    assert (s["stable_states"], s["handoff_states"]) == (stable, handoffs)
    if name == "shelves":
        assert cell.sig_s == () and s["edges"]["move"] == 0


def test_every_shipped_cell_file_loads_with_its_geometry():
    """Every config/*.yaml is a cell the nodes can plan in: geometry, surfaces and SIGs valid, the
    SIGs never complete by omission (a shipped cell states which pairs interact)."""
    files = sorted(CONFIG.glob("*.yaml"))
    assert {f.stem for f in files} >= {"shelves", "table", "six_arms", "eight_arms"}
    for path in files:
        cell = load_cell(path, require_geometry=True)
        assert cell.name == path.stem, path
        assert cell.sig_s is not None and cell.sig_h is not None, path
        assert set(cell.arm_bindings) == set(cell.arms), path


@pytest.mark.parametrize("name,robots", [("six_arms", 3), ("eight_arms", 4)])
def test_the_line_cells_sigs_join_neighbours_only(name, robots):
    """The six- and eight-arm cells are lines of Baxters: every SIG edge joins a robot's own two
    arms or a robot's left arm and the next one's right arm, and SIG_h chains all of them."""
    cell = load_cell(CONFIG / f"{name}.yaml", require_geometry=True)
    assert len(cell.robots) == robots and len(cell.arms) == 2 * robots
    ys = [r.base[1] for r in cell.robots]
    assert ys == sorted(ys) and all(r.base[3] == 0.0 for r in cell.robots)  # a line, facing +x
    order = {r.name: i for i, r in enumerate(cell.robots)}

    def neighbours(u, v):
        (a,), (b,) = u, v
        ra, rb = cell.arm_bindings[a], cell.arm_bindings[b]
        if ra.robot == rb.robot:
            return True
        (left, right) = (ra, rb) if order[ra.robot] < order[rb.robot] else (rb, ra)
        return order[right.robot] == order[left.robot] + 1 and (left.side, right.side) == ("left", "right")

    assert all(neighbours(u, v) for u, v in cell.sig_s + cell.sig_h)
    assert len(cell.sig_h) == len(cell.arms) - 1  # a path through every arm
    assert cell.start_surfaces == ("start_pad",) and cell.goal_surfaces == ("bin",)


@pytest.mark.parametrize("name", ["shelves", "table", "six_arms", "eight_arms"])
def test_the_shipped_cells_real_arm_settings_load_when_uncommented(tmp_path, name):
    """Each shipped cell carries the README's real-arm settings as comments; uncommented, they are
    parameters the cell reads, with the values shown, and the rest of the cell is unchanged."""
    import re
    text = (CONFIG / f"{name}.yaml").read_text()
    keys = "check_resolution|gripper_time|max_acceleration|velocity_scaling|collision|clearance|arm_clearance"
    uncommented = re.sub(rf"^(\s*)# (\s*(?:{keys}):.*)$", r"\1\2", text, flags=re.M)
    assert uncommented.count("\n") == text.count("\n") and len(uncommented) == len(text) - 2 * 7
    path = tmp_path / f"{name}.yaml"
    path.write_text(uncommented)
    cell, shipped = load_cell(path, require_geometry=True), load_cell(CONFIG / f"{name}.yaml",
                                                                      require_geometry=True)
    assert (cell.clearance, cell.arm_clearance) == (0.01, 0.01) and (shipped.clearance,
                                                                     shipped.arm_clearance) == (0, 0)
    p = cell.planner
    assert (p.check_resolution, p.gripper_time, p.velocity_scaling, p.max_acceleration) == (0.002, 0.5, 0.5,
                                                                                            (1.5,) * 7)
    assert (cell.arms, cell.obstacles, cell.obj) == (shipped.arms, shipped.obstacles, shipped.obj)


def _shelves_with(tmp_path, **planner):
    import yaml
    doc = yaml.safe_load((CONFIG / "shelves.yaml").read_text())
    doc["/**"]["ros__parameters"]["planner"].update(planner)
    path = tmp_path / "shelves.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_planner_warm_up_is_a_runtime_bool(tmp_path):
    shipped = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    assert shipped.planner.warm_up is False  # default: the node starts without it
    on = load_cell(_shelves_with(tmp_path, warm_up=True), require_geometry=True)
    assert on.planner.warm_up is True
    assert on.digest() == shipped.digest()  # run-time setting: same artifacts and warm cache


@pytest.mark.parametrize("value", ["yes", 1, "true"])
def test_planner_warm_up_rejects_non_bools(tmp_path, value):
    with pytest.raises(ParameterError) as info:
        load_cell(_shelves_with(tmp_path, warm_up=value), require_geometry=True)
    assert info.value.name == "planner.warm_up" and "true or false" in str(info.value)


def _shelves_plus(tmp_path, name: str, value):
    """The shipped shelves file with one more (flat, dotted) parameter."""
    import yaml
    doc = yaml.safe_load((CONFIG / "shelves.yaml").read_text())
    node = doc["/**"]["ros__parameters"]
    *parents, leaf = name.split(".")
    for key in parents:
        node = node.setdefault(key, {})
    node[leaf] = value
    path = tmp_path / "shelves.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("name,value,fragment", [
    ("planner.timout", 5.0, "did you mean 'planner.timeout'?"),
    ("preprocessing.seeds", 3, "did you mean 'preprocessing.seed'?"),
    ("obstacle.bin.sise", [0.3, 0.3, 0.7], "did you mean 'obstacle.bin.size'?"),
    ("robot.baxter_b.base", [1.0, 0.0, 0.93, 3.14], "'baxter_b' is not listed in 'robots'"),
    ("obstacle.crate.size", [0.2, 0.2, 0.2], "'crate' is not listed in 'obstacles'"),
    ("arm.middle", "baxter/left", "'middle' is not listed in 'arms'"),
    ("speed", 1.0, "unknown parameter"),
])
def test_a_misspelt_or_unlisted_parameter_is_an_error_not_a_silent_default(tmp_path, name, value, fragment):
    with pytest.raises(ParameterError) as info:
        load_cell(_shelves_plus(tmp_path, name, value), require_geometry=True)
    assert info.value.name == name
    assert "unknown parameter" in str(info.value) and fragment in str(info.value)


def test_unknown_names_are_checked_in_automaton_only_files_too(tmp_path):
    err = error_of(tmp_path, BASE + "sig_hh: [\"a:b\"]")
    assert err.name == "sig_hh" and "did you mean 'sig_h'?" in str(err)


@pytest.mark.parametrize("name,value", [("use_sim_time", True),
                                        ("qos_overrides./parameter_events.publisher.depth", 100)])
def test_parameters_rclpy_owns_are_accepted(tmp_path, name, value):
    params = load_params_file(CONFIG / "shelves.yaml")
    params[name] = value
    from gmam_planner.cell.parse import cell_from_params
    assert cell_from_params(params, require_geometry=True).name == "shelves"


@pytest.mark.parametrize("value,expected", [
    ([4.0], (4.0,) * 7), (6, (6.0,) * 7), ([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], (1.0, 2.0, 3.0, 4.0, 5.0,
                                                                                 6.0, 7.0)),
    ([0.0], None),
])
def test_max_acceleration_is_one_value_or_one_per_joint(tmp_path, value, expected):
    cell = load_cell(_shelves_with(tmp_path, max_acceleration=value), require_geometry=True)
    assert cell.planner.max_acceleration == expected
    assert cell.digest() == load_cell(CONFIG / "shelves.yaml").digest()  # run-time only
    assert load_cell(CONFIG / "shelves.yaml").planner.max_acceleration is None  # default: the paper's


def test_gripper_time_is_a_runtime_setting_off_by_default(tmp_path):
    shipped = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    assert shipped.planner.gripper_time == 0.0  # the paper's timing: grippers act instantly
    cell = load_cell(_shelves_with(tmp_path, gripper_time=0.6), require_geometry=True)
    assert cell.planner.gripper_time == 0.6 and cell.digest() == shipped.digest()


def test_check_resolution_is_the_plan_checkers_step_and_no_preprocessing_setting(tmp_path):
    shipped = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    assert shipped.planner.check_resolution == 0.01
    cell = load_cell(_shelves_with(tmp_path, check_resolution=0.002), require_geometry=True)
    assert cell.planner.check_resolution == 0.002 and cell.digest() == shipped.digest()


def test_planning_time_defaults_to_the_first_plan_and_is_no_preprocessing_setting(tmp_path):
    shipped = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    assert shipped.planner.planning_time == 0.0  # Alg. 2: the first plan, as soon as found
    cell = load_cell(_shelves_with(tmp_path, planning_time=2.5), require_geometry=True)
    assert cell.planner.planning_time == 2.5 and cell.digest() == shipped.digest()


def test_lazy_search_is_on_by_default_a_bool_and_no_preprocessing_setting(tmp_path):
    shipped = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    assert shipped.planner.lazy_search is True
    cell = load_cell(_shelves_with(tmp_path, lazy_search=False), require_geometry=True)
    assert cell.planner.lazy_search is False and cell.digest() == shipped.digest()
    with pytest.raises(ParameterError) as info:
        load_cell(_shelves_with(tmp_path, lazy_search="maybe"), require_geometry=True)
    assert info.value.name == "planner.lazy_search" and "true or false" in str(info.value)


def test_child_candidates_is_one_by_default_a_bounded_integer_and_no_preprocessing_setting(tmp_path):
    shipped = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    assert shipped.planner.child_candidates == 1  # children drawn at random, as Alg. 2
    assert load_cell(CONFIG / "eight_arms.yaml").planner.child_candidates == 3
    cell = load_cell(_shelves_with(tmp_path, child_candidates=4), require_geometry=True)
    assert cell.planner.child_candidates == 4 and cell.digest() == shipped.digest()
    for bad, why in ((0, ">= 1"), (21, "<= 20"), (2.5, "integer"), (True, "integer")):
        with pytest.raises(ParameterError) as info:
            load_cell(_shelves_with(tmp_path, child_candidates=bad), require_geometry=True)
        assert info.value.name == "planner.child_candidates" and why in str(info.value)


def test_overlap_motions_is_off_by_default_a_bool_and_no_preprocessing_setting(tmp_path):
    shipped = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    assert shipped.planner.overlap_motions is False  # the paper's timing: one arm at a time
    cell = load_cell(_shelves_with(tmp_path, overlap_motions=True), require_geometry=True)
    assert cell.planner.overlap_motions is True and cell.digest() == shipped.digest()
    with pytest.raises(ParameterError) as info:
        load_cell(_shelves_with(tmp_path, overlap_motions="sometimes"), require_geometry=True)
    assert info.value.name == "planner.overlap_motions" and "true or false" in str(info.value)


@pytest.mark.parametrize("name,value,fragment", [
    ("planning_time", -1.0, "must be >= 0.0"),
    ("planning_time", 1e5, "must be <= 3600"),
    ("planning_time", "more", "expected a number"),
    ("check_resolution", 0.0, "must be >= 0.0001"),
    ("check_resolution", 0.1, "must be <= 0.05"),  # coarser than the search's own step
    ("check_resolution", "fine", "expected a number"),
    ("max_acceleration", [1.0, 2.0], "expected 1 value or 7"),
    ("max_acceleration", [4.0, -1.0, 4.0, 4.0, 4.0, 4.0, 4.0], "must be >= 0.01"),
    ("max_acceleration", "fast", "list of numbers"),
    ("velocity_scaling", 0.0, "must be >= 0.01"),
    ("velocity_scaling", 1.5, "must be <= 1.0"),
    ("gripper_time", -0.5, "must be >= 0.0"),
    ("gripper_time", 30.0, "must be <= 10.0"),
    ("gripper_time", "slow", "expected a number"),
])
def test_bad_planner_settings_name_the_parameter(tmp_path, name, value, fragment):
    with pytest.raises(ParameterError) as info:
        load_cell(_shelves_with(tmp_path, **{name: value}), require_geometry=True)
    assert info.value.name == f"planner.{name}" and fragment in str(info.value)


def _shelves_with_clearance(tmp_path, value, name="clearance"):
    import yaml
    doc = yaml.safe_load((CONFIG / "shelves.yaml").read_text())
    doc["/**"]["ros__parameters"]["collision"] = {name: value}
    path = tmp_path / "shelves.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_clearance_is_off_by_default_and_part_of_the_preprocessing(tmp_path):
    shipped = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    assert shipped.clearance == 0.0  # the paper's model: touching is not colliding
    cell = load_cell(_shelves_with_clearance(tmp_path, 0.01), require_geometry=True)
    assert cell.clearance == 0.01
    assert cell.digest() != shipped.digest()  # the roadmaps and grasps are built with it


@pytest.mark.parametrize("value,fragment", [(-0.01, "must be >= 0.0"), (0.5, "must be <= 0.1"),
                                            ("1cm", "expected a number")])
def test_bad_clearance_names_the_parameter(tmp_path, value, fragment):
    with pytest.raises(ParameterError) as info:
        load_cell(_shelves_with_clearance(tmp_path, value), require_geometry=True)
    assert info.value.name == "collision.clearance" and fragment in str(info.value)


def test_arm_clearance_is_off_by_default_and_part_of_the_preprocessing(tmp_path):
    shipped = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    assert shipped.arm_clearance == 0.0
    cell = load_cell(_shelves_with_clearance(tmp_path, 0.01, "arm_clearance"), require_geometry=True)
    assert cell.arm_clearance == 0.01 and cell.clearance == 0.0
    assert cell.digest() != shipped.digest()  # handoffs and grasps are checked with it


@pytest.mark.parametrize("value,fragment", [(-0.01, "must be >= 0.0"), (0.06, "must be <= 0.05"),
                                            ("1cm", "expected a number")])
def test_bad_arm_clearance_names_the_parameter(tmp_path, value, fragment):
    with pytest.raises(ParameterError) as info:
        load_cell(_shelves_with_clearance(tmp_path, value, "arm_clearance"), require_geometry=True)
    assert info.value.name == "collision.arm_clearance" and fragment in str(info.value)


@pytest.mark.parametrize("name", ["baxter-a", "2baxter", "bax ter"])
def test_a_robot_name_must_be_a_ros_name_token(tmp_path, name):
    import yaml
    doc = yaml.safe_load((CONFIG / "shelves.yaml").read_text())
    p = doc["/**"]["ros__parameters"]
    p["robots"], p["robot"] = [name], {name: p["robot"]["baxter"]}
    p["arm"] = {"left": f"{name}/left", "right": f"{name}/right"}
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ParameterError) as info:
        load_cell(path, require_geometry=True)
    assert info.value.name == "robots" and "ROS name token" in str(info.value)


@pytest.mark.parametrize("color", [[2.0, 0.5, 0.5, 1.0], [0.5, 0.5, 0.5, -3.0]])
def test_an_obstacle_colour_is_rgba_in_0_1(tmp_path, color):
    with pytest.raises(ParameterError) as info:
        load_cell(_shelves_plus(tmp_path, "obstacle.bin.color", color), require_geometry=True)
    assert info.value.name == "obstacle.bin.color" and "[0, 1]" in str(info.value)


@pytest.mark.parametrize("name", ["planner.bag_dir", "preprocessing.cache_dir"])
@pytest.mark.parametrize("value,fragment", [("~nosuchuser_gmam/x", "cannot expand '~'"), ("",
                                                                                          "must name a "
                                                                                          "directory"),
                                            ("{file}", "exists and is not a directory")])
def test_a_directory_parameter_that_cannot_be_one_is_named_at_start_up(tmp_path, name, value, fragment):
    (tmp_path / "a_file").write_text("")
    value = value.replace("{file}", str(tmp_path / "a_file"))
    with pytest.raises(ParameterError) as info:
        load_cell(_shelves_plus(tmp_path, name, value), require_geometry=True)
    assert info.value.name == name and fragment in str(info.value)


@pytest.mark.parametrize("name,value,fragment", [
    ("planner.velocity_scaling", 1e-9, "must be >= 0.01"),
    ("planner.max_acceleration", [1e-12], "accelerations must be >= 0.01 rad/s^2"),
])
def test_execution_timing_that_would_stretch_a_plan_over_days_is_refused(tmp_path, name, value, fragment):
    with pytest.raises(ParameterError) as info:
        load_cell(_shelves_plus(tmp_path, name, value), require_geometry=True)
    assert info.value.name == name and fragment in str(info.value)


@pytest.mark.parametrize("name", ["planner.bag_dir", "preprocessing.cache_dir"])
def test_reading_a_cell_names_a_directory_under_a_file_and_creates_none(name, tmp_path):
    """The checks every node and the CLI make reading the cell create nothing; a directory
    under a regular file can never be made, and is named."""
    from gmam_planner.cell.params import ParameterError
    from gmam_planner.cell.parse import load_cell
    section, key = name.split(".")
    doc = yaml.safe_load(SHELVES.read_text())
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    doc["/**"]["ros__parameters"].setdefault(section, {})[key] = str(blocker / "deep" / "dir")
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(doc))
    with pytest.raises(ParameterError) as info:
        load_cell(bad)
    assert info.value.name == name
    assert f"cannot write there: {blocker} is a file, not a directory" in str(info.value)
    fresh = tmp_path / "not" / "yet"
    assert load_cell(cell_with_bag_dir(tmp_path, str(fresh))).planner.bag_dir == str(fresh)
    assert not (tmp_path / "not").exists()

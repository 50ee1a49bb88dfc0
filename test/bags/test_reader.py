"""Reading a plan bag back (gmam_planner.bags.reader): with the definitions it carries (a bag
from before start_state existed reads), and a damaged one is a BagError naming it."""

import pytest

from bag_fixtures import JOINTS, OLD_BAG, damaged_copy
from gmam_planner import bags


def test_a_bag_recorded_before_start_state_existed_still_reads():
    """Bags are read with the definitions they carry: one recorded before PlanRequest gained
    start_state (code of 2d246e0) reads, with an empty start_state."""
    request, plan = bags.read_plan_bag(OLD_BAG)
    assert request["method"] == "gmam" and request["seed"] == 7
    assert request["start_joint_names"] == [] and request["start_joint_positions"] == []
    assert plan.trajectory.positions.shape == (4, len(JOINTS))
    assert [t.kind for t in plan.transitions] == ["move", "transfer"]
    assert plan.statistics.found_transitions == 3


@pytest.mark.parametrize("offset,inside", [(1794, OverflowError), (27807, UnicodeDecodeError)])
def test_a_bag_with_damaged_records_raises_a_bag_error_naming_it(tmp_path, offset, inside):
    from gmam_planner.bags import bag_samples
    damaged = damaged_copy(tmp_path, offset)  # a length field overflows; a type name does not decode
    for read in (bags.read_plan_bag, bag_samples):
        with pytest.raises(bags.BagError, match=f"{damaged}: damaged or unreadable bag") as info:
            read(damaged)
        assert isinstance(info.value.__cause__, inside)


@pytest.mark.parametrize("holding,fragment", [("not json", "is not the run-length list"),
                                              ('[["a", 3]]', "has 3 entries for")])
def test_holding_labels_that_do_not_read_are_a_bag_error(tmp_path, holding, fragment):
    """In a bag without checksums (a new bag's edited metadata.yaml is refused as damaged:
    test_bag_integrity), labels that do not read are named."""
    import shutil

    import yaml
    path = tmp_path / "plan"
    shutil.copytree(OLD_BAG, path)
    meta = path / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    doc["rosbag2_bagfile_information"]["custom_data"]["gmam.holding"] = holding
    meta.write_text(yaml.safe_dump(doc))
    with pytest.raises(bags.BagError, match=fragment):
        bags.read_plan_bag(path)


@pytest.mark.parametrize("metadata,reason", [
    ("foo: [\n", "damaged or unreadable bag (ParserError: while parsing a flow node (line 2, column 1): "
                 "expected the node content, but found '<stream end>' (line 2, column 1))"),
    ("", "damaged or unreadable bag (metadata.yaml has no 'rosbag2_bagfile_information' map)"),
    ("- 1\n", "damaged or unreadable bag (metadata.yaml has no 'rosbag2_bagfile_information' map)"),
])
def test_metadata_that_does_not_read_is_one_line_naming_the_bag(tmp_path, metadata, reason):
    """Not a YAML parser's report over several lines, nor what Python met inside the reader."""
    import shutil
    path = tmp_path / "plan"
    shutil.copytree(OLD_BAG, path)
    (path / "metadata.yaml").write_text(metadata)
    with pytest.raises(bags.BagError) as info:
        bags.read_plan_bag(path)
    assert str(info.value) == f"{path}: {reason}"

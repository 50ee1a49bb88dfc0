"""Bag names (gmam_planner.bags.names): client names are made safe and stay inside the bag
directory."""

import pytest

from bag_fixtures import REQUEST, make_plan
from gmam_planner import bags


@pytest.mark.parametrize("name, expected", [
    ("run-1_a.b", "run-1_a.b"),
    ("../evil", "_evil"),
    ("../../etc/passwd", "_.._etc_passwd"),
    ("/abs/path", "_abs_path"),
    ("a/b", "a_b"),
    ("a\\b", "a_b"),
    (".hidden", "hidden"),
    ("sp ace\x00nul", "sp_ace_nul"),
    ("x" * 300, "x" * 128),
])
def test_bag_names_are_sanitized(name, expected):
    assert bags.sanitize_bag_name(name) == expected


@pytest.mark.parametrize("name", ["", "..", ".", "///", " ", "._-"])
def test_sanitize_rejects(name):
    with pytest.raises(ValueError):
        bags.sanitize_bag_name(name)


def test_client_names_stay_inside(tmp_path):
    inner = tmp_path / "bags"
    plan = make_plan(n=3)
    for name in ("../escape", "/tmp/abs", "a/../../b", "..\\x"):
        p = bags.write_plan_bag(inner, name, REQUEST, plan)
        assert p.parent == inner and p.is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bags"]
    assert len(bags.list_bags(inner)) == 4
    with pytest.raises(ValueError):
        bags.write_plan_bag(inner, "..", REQUEST, plan)

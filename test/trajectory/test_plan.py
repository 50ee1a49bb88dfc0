"""Plans (gmam_planner.trajectory.plan): their statistics read from messages of older
definitions."""
from __future__ import annotations


def test_statistics_of_a_message_without_the_shortcut_fields_keep_their_defaults():
    """Bags written before found_transitions / found_path_duration / shortcuts existed."""
    from types import SimpleNamespace

    from gmam_planner.trajectory.plan import statistics_fields, statistics_from

    old = SimpleNamespace(search_time=0.5, expansions=3, transitions=4, path_duration=9.0,
                          collision_checks=100, method="gmam")
    s = statistics_from(old)
    assert (s.search_time, s.expansions, s.transitions, s.path_duration, s.method) == (0.5, 3, 4, 9.0, "gmam")
    assert (s.found_transitions, s.found_path_duration, s.shortcuts) == (0, 0.0, 0)
    assert statistics_fields(s)["found_path_duration"] == 0.0

"""Bounded caches (gmam_planner.util.caches)."""
from __future__ import annotations


def test_the_motion_cache_forgets_its_oldest_entries():
    from gmam_planner.util.caches import BoundedCache

    cache = BoundedCache(3)
    for i in range(5):
        cache[i] = str(i)
    assert list(cache) == [2, 3, 4] and cache[4] == "4"

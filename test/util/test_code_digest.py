"""The caches are keyed by the code that computes what they hold, not only by versions."""
from __future__ import annotations

import shutil

import pytest

from gmam_planner.preprocessing import cache
from gmam_planner.search import warm_cache
from gmam_planner.util import code_digest as cd


@pytest.fixture
def package(tmp_path, monkeypatch):
    """A copy of the package's sources that the digest reads instead of the real ones."""
    copy = tmp_path / "gmam_planner"
    shutil.copytree(cd.PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(cd, "PACKAGE_DIR", copy)
    cd.code_digest.cache_clear()
    yield copy
    cd.code_digest.cache_clear()


def _edit(path, old, new):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    cd.code_digest.cache_clear()


def test_closure_follows_imports_inside_functions():
    modules = cd.module_closure("preprocessing.pipeline")
    # preprocess imports these only inside its functions
    for name in ("world.workcell", "motion.roadmap", "preprocessing.heuristic", "preprocessing.handoffs",
                 "automaton", "cell.model"):
        assert name in modules
    # the online planner and the adapters do not shape the artifacts
    for name in ("search.gmam", "search.expansion", "bench.runner", "planner.planner", "ros.planner_node"):
        assert name not in modules
    assert {"search.expansion", "search.keys", "search.find_path",
            "planner.planner"} <= set(cd.module_closure("planner.planner"))


def test_closure_of_a_missing_module_names_it():
    with pytest.raises(KeyError, match="gmam_planner.no_such_module"):
        cd.module_closure("no_such_module")


def test_comments_and_docstrings_keep_the_key(package):
    before = cd.code_digest("preprocessing.pipeline")
    _edit(package / "preprocessing" / "handoffs.py", "\nAPPROACH_STEP =",
          "\n# a new comment\nAPPROACH_STEP =")
    _edit(package / "motion" / "roadmap.py", '"""', '"""Reworded. ', )
    assert cd.code_digest("preprocessing.pipeline") == before


def test_a_changed_constant_is_a_new_cache_key(package):
    from conftest import CONFIG
    from gmam_planner.cell.parse import load_cell
    cell = load_cell(CONFIG / "shelves.yaml")
    key, warm = cache.cache_key(cell), warm_cache.settings()
    _edit(package / "preprocessing" / "handoffs.py", "\nAPPROACH_STEP = 0.01", "\nAPPROACH_STEP = 0.02")
    assert cache.cache_key(cell) != key
    assert warm_cache.settings()["warm_up_code"] != warm["warm_up_code"]  # warm-up uses primitives too


def test_online_code_changes_the_warm_cache_only(package):
    preprocess, warm = cd.code_digest("preprocessing.pipeline"), cd.code_digest("planner.planner")
    _edit(package / "search" / "expansion.py", "\nclass Expander", "\nEXTRA = 1\n\n\nclass Expander")
    assert cd.code_digest("preprocessing.pipeline") == preprocess
    assert cd.code_digest("planner.planner") != warm


def test_without_sources_the_digest_says_unknown(package):
    (package / "preprocessing" / "heuristic.py").unlink()
    assert cd.code_digest("preprocessing.pipeline") == "unknown"

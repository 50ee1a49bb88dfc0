"""The caches are keyed by the code that computes what they hold, not only by versions."""
from __future__ import annotations

import shutil

import pytest

from gmam_planner import cache, code_digest as cd, warm_cache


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
    modules = cd.module_closure("preprocess")
    # preprocess imports these only inside its functions
    for name in ("workcell", "roadmap", "heuristic", "primitives", "automaton", "cell"):
        assert name in modules
    # the online planner and the adapters do not shape the artifacts
    for name in ("search", "expansion", "bench", "planner", "nodes.planner_node"):
        assert name not in modules
    assert {"expansion", "search_types", "find_path", "planner"} <= set(cd.module_closure("planner"))


def test_closure_of_a_missing_module_names_it():
    with pytest.raises(KeyError, match="gmam_planner.no_such_module"):
        cd.module_closure("no_such_module")


def test_comments_and_docstrings_keep_the_key(package):
    before = cd.code_digest("preprocess")
    _edit(package / "primitives.py", "\nAPPROACH_STEP =", "\n# a new comment\nAPPROACH_STEP =")
    _edit(package / "roadmap.py", '"""', '"""Reworded. ', )
    assert cd.code_digest("preprocess") == before


def test_a_changed_constant_is_a_new_cache_key(package):
    from gmam_planner.cell import load_cell
    from conftest import CONFIG
    cell = load_cell(CONFIG / "shelves.yaml")
    key, warm = cache.cache_key(cell), warm_cache.settings()
    _edit(package / "primitives.py", "\nAPPROACH_STEP = 0.01", "\nAPPROACH_STEP = 0.02")
    assert cache.cache_key(cell) != key
    assert warm_cache.settings()["warm_up_code"] != warm["warm_up_code"]  # warm-up uses primitives too


def test_online_code_changes_the_warm_cache_only(package):
    preprocess, warm = cd.code_digest("preprocess"), cd.code_digest("planner")
    _edit(package / "expansion.py", "\nclass Expander", "\nEXTRA = 1\n\n\nclass Expander")
    assert cd.code_digest("preprocess") == preprocess
    assert cd.code_digest("planner") != warm


def test_without_sources_the_digest_says_unknown(package):
    (package / "heuristic.py").unlink()
    assert cd.code_digest("preprocess") == "unknown"

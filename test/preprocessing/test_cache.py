"""The artifact cache (gmam_planner.preprocessing.cache): round trip, corruption, staleness, crash safety."""
import json
import logging
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from cache_fixtures import assert_artifacts_equal, make_artifacts
from conftest import ROOT
from gmam_planner.cell.parse import cell_from_params
from gmam_planner.preprocessing import cache as cache_mod
from gmam_planner.preprocessing.artifacts import Artifacts
from gmam_planner.preprocessing.cache import ArtifactCache, cache_key


@pytest.fixture
def cell():
    return cell_from_params({"arms": ["a", "b"], "k": 1})


def payload(root: Path, key: str) -> Path:
    return root / json.loads((root / f"{key}.json").read_text())["payload"]


def test_the_key_is_a_sha256_that_differs_between_cells(cell):
    other = cell_from_params({"arms": ["a", "b"], "k": 1, "cell.name": "x"})
    assert cache_key(cell) == cache_key(cell) and len(cache_key(cell)) == 64
    assert cache_key(cell) != cache_key(other)


def test_a_saved_entry_loads_back_equal(tmp_path, cell):
    c = ArtifactCache(tmp_path)
    key = cache_key(cell)
    assert c.load(key) is None
    a = make_artifacts()
    c.save(key, a)
    assert_artifacts_equal(a, c.load(key))
    # empty artifacts too
    e = Artifacts("x", [], [], [], {})
    c.save("e" * 64, e)
    assert_artifacts_equal(e, c.load("e" * 64))
    # overwrite replaces the payload, leaves one payload file
    b = make_artifacts(1)
    c.save(key, b)
    assert_artifacts_equal(b, c.load(key))
    assert len(list(tmp_path.glob(f"{key}.*.npz"))) == 1


def test_the_payload_holds_no_pickled_objects(tmp_path, cell):
    c = ArtifactCache(tmp_path)
    key = cache_key(cell)
    c.save(key, make_artifacts())
    with np.load(payload(tmp_path, key), allow_pickle=False) as z:
        assert all(z[n].dtype != object for n in z.files)


@pytest.mark.parametrize("damage", ["flip", "truncate", "manifest_garbage", "missing_payload"])
def test_corrupted_entry_rebuilds(tmp_path, cell, caplog, damage):
    c = ArtifactCache(tmp_path)
    key = cache_key(cell)
    c.save(key, make_artifacts())
    p = payload(tmp_path, key)
    data = bytearray(p.read_bytes())
    if damage == "flip":
        data[len(data) // 2] ^= 0xFF
        p.write_bytes(bytes(data))
    elif damage == "truncate":
        p.write_bytes(bytes(data[: len(data) // 3]))
    elif damage == "manifest_garbage":
        (tmp_path / f"{key}.json").write_text('{"format": 1, "key"')
    else:
        p.unlink()
    with caplog.at_level(logging.WARNING, logger="gmam_planner.preprocessing.cache"):
        assert c.load(key) is None
    assert "unusable" in caplog.text and "rebuilt" in caplog.text
    # the caller rebuilds and saves: the entry is good again
    a = make_artifacts(2)
    c.save(key, a)
    assert_artifacts_equal(a, c.load(key))


def _edit_text(text: str, change: str) -> str:
    if change == "created":  # a digit of the time it was written
        at = text.index('"created": ') + len('"created": ') + 2
        return text[:at] + ("1" if text[at] != "1" else "2") + text[at + 1:]
    if change == "cell_hash":
        at = text.index('"cell_hash": "') + len('"cell_hash": "')
        return text[:at] + ("a" if text[at] != "a" else "b") + text[at + 1:]
    if change == "key_name":  # a field's name: JSON still parses, the field is then absent
        return text.replace('"created"', '"crexted"')
    if change == "white_space":  # what parsing forgives
        return text.replace('\n "format"', '\n\t"format"')
    raise KeyError(change)


@pytest.mark.parametrize("change", ["created", "cell_hash", "key_name", "white_space"])
def test_a_byte_changed_anywhere_in_the_manifest_is_found(tmp_path, cell, caplog, change):
    """Found by gmam soak: a byte changed in a manifest field that no check reads (created,
    cell_hash), in a field's name or in its layout loaded as if nothing had happened."""
    c = ArtifactCache(tmp_path)
    key = cache_key(cell)
    c.save(key, make_artifacts())
    m = tmp_path / f"{key}.json"
    text = m.read_text()
    edited = _edit_text(text, change)
    assert edited != text and len(edited) <= len(text) + 1
    json.loads(edited)  # still a JSON manifest
    m.write_text(edited)
    with caplog.at_level(logging.WARNING, logger="gmam_planner.preprocessing.cache"):
        assert c.load(key) is None
    assert "manifest checksum mismatch" in caplog.text or "no checksum" in caplog.text
    m.write_text(text)  # put back as written: it loads
    assert_artifacts_equal(make_artifacts(), c.load(key))


def test_a_manifest_without_its_checksum_is_refused(tmp_path, cell, caplog):
    c = ArtifactCache(tmp_path)
    key = cache_key(cell)
    c.save(key, make_artifacts())
    m = tmp_path / f"{key}.json"
    doc = json.loads(m.read_text())
    del doc[cache_mod.MANIFEST_SHA]
    m.write_bytes(cache_mod.manifest_text(doc))
    with caplog.at_level(logging.WARNING, logger="gmam_planner.preprocessing.cache"):
        assert c.load(key) is None
    assert "no checksum" in caplog.text


def test_an_entry_of_other_versions_is_a_miss_and_is_rebuilt(tmp_path, cell, caplog, monkeypatch):
    c = ArtifactCache(tmp_path)
    key = cache_key(cell)
    c.save(key, make_artifacts())
    real = cache_mod.versions()
    monkeypatch.setattr(cache_mod, "versions", lambda: {**real, "ompl": "9.9.9"})
    assert cache_key(cell) != key  # a new version is a new key: a plain miss ...
    with caplog.at_level(logging.WARNING, logger="gmam_planner.preprocessing.cache"):
        assert c.load(key) is None  # ... and the old entry read under it is stale
    assert "stale" in caplog.text
    monkeypatch.undo()
    m = json.loads((tmp_path / f"{key}.json").read_text())
    m["format"] = 0
    (tmp_path / f"{key}.json").write_text(json.dumps(m))
    assert c.load(key) is None


CHILD = textwrap.dedent("""
    import os, sys, time
    sys.path.insert(0, {test_dir!r})
    from cache_fixtures import make_artifacts
    from gmam_planner.preprocessing.cache import ArtifactCache
    block_at = int(sys.argv[1])
    real_fsync, calls = os.fsync, [0]
    def fsync(fd):
        calls[0] += 1
        if calls[0] == block_at:
            open(os.path.join(sys.argv[2], "BLOCKED"), "w").close()
            time.sleep(600)
        real_fsync(fd)
    os.fsync = fsync
    ArtifactCache(sys.argv[2]).save(sys.argv[3], make_artifacts(7))
""")


def wait_for(flag: Path, proc: subprocess.Popen) -> None:
    """Until the child process ``proc`` creates ``flag``."""
    deadline = time.time() + 60
    while not flag.exists():
        assert proc.poll() is None, f"child exited before creating {flag.name}"
        assert time.time() < deadline
        time.sleep(0.02)


def kill_mid_save(root: Path, key: str, block_at: int) -> None:
    script = root.parent / "child.py"
    script.write_text(CHILD.format(test_dir=str(ROOT / "test")))
    root.mkdir(exist_ok=True)
    proc = subprocess.Popen([sys.executable, str(script), str(block_at), str(root), key])
    try:
        wait_for(root / "BLOCKED", proc)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    (root / "BLOCKED").unlink()


def test_crash_mid_write_first_entry(tmp_path, cell):
    root, key = tmp_path / "cache", cache_key(cell)
    kill_mid_save(root, key, block_at=1)  # killed while writing the payload
    assert not (root / f"{key}.json").exists()
    assert not list(root.glob(f"{key}.*.npz"))
    assert ArtifactCache(root).load(key) is None
    a = make_artifacts(3)
    ArtifactCache(root).save(key, a)
    assert_artifacts_equal(a, ArtifactCache(root).load(key))


@pytest.mark.parametrize("block_at", [1, 3])  # during the payload / during the manifest
def test_crash_mid_overwrite_keeps_old_entry(tmp_path, cell, block_at):
    root, key = tmp_path / "cache", cache_key(cell)
    old = make_artifacts(4)
    ArtifactCache(root).save(key, old)
    kill_mid_save(root, key, block_at=block_at)
    assert_artifacts_equal(old, ArtifactCache(root).load(key))


def test_temp_files_of_a_dead_writer_go_when_the_entry_is_next_read_or_written(tmp_path, cell):
    from gmam_planner.preprocessing.cache import STALE_TEMP_S, read_entry, write_entry
    root, key = tmp_path / "cache", cache_key(cell)
    ArtifactCache(root).save(key, make_artifacts(1))
    old = root / f".{key}.abcd.npz.x1.tmp"  # what a writer killed before its rename leaves
    new = root / f".{key}.json.x2.tmp"  # perhaps a writer at work right now: kept
    warm = root / ".warm-1.json.x3.tmp"  # the warm cache's entries, read and written the same way
    for p in (old, new, warm):
        p.write_bytes(b"partial")
    os.utime(old, (time.time() - STALE_TEMP_S - 60,) * 2)
    os.utime(warm, (time.time() - STALE_TEMP_S - 60,) * 2)
    assert ArtifactCache(root).load(key) is not None  # an entry that is only ever loaded
    assert not old.exists() and new.exists() and warm.exists()
    write_entry(root, "warm-1", {"x": np.zeros(1)}, {})
    assert not warm.exists()
    assert not isinstance(read_entry(root / "warm-1.json", "warm-1", [], lambda z: z["x"]), str)


PAUSING_WRITER = textwrap.dedent("""
    import os, sys, time
    sys.path.insert(0, {test_dir!r})
    from cache_fixtures import make_artifacts
    from gmam_planner.preprocessing.cache import ArtifactCache
    real_fsync, calls = os.fsync, [0]
    def fsync(fd):
        calls[0] += 1
        if calls[0] == 4:  # the manifest is in place; its writer has not yet cleaned up
            open(os.path.join(sys.argv[1], "PAUSED"), "w").close()
            time.sleep(2.0)
        real_fsync(fd)
    os.fsync = fsync
    ArtifactCache(sys.argv[1]).save(sys.argv[2], make_artifacts(5))
""")


@pytest.mark.slow
def test_two_writers_of_one_entry_leave_a_readable_entry(tmp_path, cell):
    # Writer A has committed its manifest and is about to delete the payloads it does not
    # name when writer B saves other artifacts: unless B waits, A deletes B's payload and
    # leaves a manifest naming a file that is gone.
    root, key = tmp_path / "cache", cache_key(cell)
    root.mkdir()
    script = tmp_path / "writer.py"
    script.write_text(PAUSING_WRITER.format(test_dir=str(ROOT / "test")))
    proc = subprocess.Popen([sys.executable, str(script), str(root), key])
    try:
        wait_for(root / "PAUSED", proc)
        b = make_artifacts(6)
        ArtifactCache(root).save(key, b)  # waits for A to finish
    finally:
        assert proc.wait(timeout=60) == 0
    assert_artifacts_equal(b, ArtifactCache(root).load(key))
    assert len(list(root.glob(f"{key}.*.npz"))) == 1

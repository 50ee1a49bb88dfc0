"""Output files (gmam_planner.util.files): written atomically and durably, their directories
made and probed before any work."""
from __future__ import annotations

import os
from pathlib import Path

import pytest


def test_an_interrupted_write_keeps_the_previous_file():
    import tempfile

    from gmam_planner.util.files import replace_atomically
    with tempfile.TemporaryDirectory() as d:
        target = Path(d) / "cell.png"
        target.write_bytes(b"the good one")

        def half(tmp):
            tmp.write_bytes(b"half")
            raise KeyboardInterrupt  # Ctrl-C, SIGTERM (cli.Terminated) in the middle
        with pytest.raises(KeyboardInterrupt):
            replace_atomically(target, half)
        assert target.read_bytes() == b"the good one" and os.listdir(d) == ["cell.png"]
        replace_atomically(target, lambda tmp: tmp.write_bytes(b"new"))
        assert target.read_bytes() == b"new" and os.listdir(d) == ["cell.png"]


def test_a_replaced_file_is_on_disk_before_its_name_changes(tmp_path, monkeypatch):
    """Power cut after the rename: the file it names is the new one, never an empty one."""
    from gmam_planner.util import files as outputs
    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(outputs.os, "fsync", lambda fd: (events.append(("fsync",
                                                                        os.readlink(f"/proc/self/fd/{fd}"))),
                                                         real_fsync(fd))[1])
    monkeypatch.setattr(outputs.os, "replace", lambda a, b: (events.append(("replace", str(a))),
                                                             real_replace(a, b))[1])
    outputs.write_bytes_atomically(tmp_path / "results.json", "{}")
    (_, synced), (_, renamed), (_, directory) = events
    assert synced == renamed and Path(renamed).parent == tmp_path  # the temp file, synced first
    assert events[1][0] == "replace" and directory == str(tmp_path)  # then the rename, then its directory
    assert (tmp_path / "results.json").read_text() == "{}"


def test_output_directories_are_made_and_probed_without_leftovers(tmp_path):
    from gmam_planner.cell.params import ParameterError
    from gmam_planner.util.files import writable_dir, writable_file
    target = writable_file("--out", tmp_path / "new" / "deeper" / "cell.png")
    assert target.parent.is_dir() and not target.exists()
    assert list(target.parent.iterdir()) == []  # the probe file is gone
    assert writable_dir("--out", tmp_path / "run").is_dir()
    target.touch()
    with pytest.raises(ParameterError, match="exists and is not a directory"):
        writable_dir("--out", target)
    with pytest.raises(ParameterError, match="is a directory, not a file"):
        writable_file("--out", tmp_path / "run")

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


def test_a_written_file_gets_the_mode_open_would_give_it(tmp_path):
    """Not mkstemp's private 0600: 0666 less the umask for a new file, the old file's mode
    for a replaced one."""
    from gmam_planner.util.files import write_bytes_atomically
    old = os.umask(0o027)
    try:
        new = write_bytes_atomically(tmp_path / "summary.md", "# results\n")
        assert new.stat().st_mode & 0o777 == 0o640
        new.chmod(0o604)
        write_bytes_atomically(new, "# again\n")
        assert new.stat().st_mode & 0o777 == 0o604
    finally:
        os.umask(old)


def test_an_output_dir_made_for_work_that_fails_is_removed(tmp_path):
    """The directories output_dir made go again when the work fails with them empty; one that
    existed, or holds what the work wrote, stays."""
    from gmam_planner.util.files import output_dir
    with pytest.raises(RuntimeError):
        with output_dir("--out", tmp_path / "made" / "out"):
            raise RuntimeError("cell refused")
    assert not (tmp_path / "made").exists()  # and the parent it made for it
    (tmp_path / "kept").mkdir()
    with pytest.raises(RuntimeError):
        with output_dir("--out", tmp_path / "kept"):
            raise RuntimeError("cell refused")
    assert (tmp_path / "kept").is_dir()
    with pytest.raises(RuntimeError):
        with output_dir("--out", tmp_path / "partial") as out:
            (out / "log.txt").write_text("what ran")
            raise RuntimeError("failed later")
    assert (tmp_path / "partial" / "log.txt").read_text() == "what ran"
    with output_dir("--out", tmp_path / "fine") as out:
        pass
    assert out.is_dir()


def test_a_read_only_file_is_replaced_and_stays_read_only(tmp_path):
    """Its mode goes on the new file after the write: while writing, the temporary file is
    the writer's to write (for a user other than root, a 0444 one could not be opened)."""
    from gmam_planner.util.files import replace_atomically
    target = tmp_path / "results.json"
    target.write_text("{}")
    target.chmod(0o444)

    def write(tmp):
        assert tmp.stat().st_mode & 0o200, oct(tmp.stat().st_mode)
        tmp.write_text('{"rows": []}')
    replace_atomically(target, write)
    assert target.read_text() == '{"rows": []}' and target.stat().st_mode & 0o777 == 0o444

"""Output paths given on the command line, checked before the work that fills them.

Why: a benchmark or a render that runs for minutes and then cannot write its result has lost
that time; a path that cannot be written is a bad argument, answered at once with its option.
The directories a path needs are created (as the writers would), then a probe file is made
and removed there.
"""
from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path
from typing import Callable, Iterator

from ..cell.params import ParameterError


def _probe(name: str, given, directory: Path) -> None:
    for above in (directory, *directory.parents):
        if above.exists():
            if not above.is_dir():  # mkdir would say only "File exists"
                raise ParameterError(name, str(given),
                                     f"cannot write there: {above} is a file, not a directory")
            break
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=directory, prefix=".gmam-probe-"):
            pass
    except OSError as exc:
        raise ParameterError(name, str(given), f"cannot write there: {exc.strerror or exc}") from None


def writable_dir(name: str, path: str | os.PathLike[str]) -> Path:
    """``path`` as a directory that exists (created if needed) and can be written in;
    ParameterError naming ``name`` otherwise."""
    directory = Path(path)
    if directory.exists() and not directory.is_dir():
        raise ParameterError(name, str(path), "exists and is not a directory")
    _probe(name, path, directory)
    return directory


def missing_dirs(path: str | os.PathLike[str]) -> list[Path]:
    """``path`` and those of its parents that do not exist yet, ``path`` first."""
    out = []
    for d in (Path(path), *Path(path).parents):
        if d.exists():
            break
        out.append(d)
    return out


@contextlib.contextmanager
def output_dir(name: str, path: str | os.PathLike[str], missing: list[Path] | None = None) -> Iterator[Path]:
    """:func:`writable_dir` for the work that fills it: the directories it makes are removed
    again when the work fails before writing anything there, so a cell refused after the
    arguments were checked leaves no empty output directory behind.  ``missing``: what
    :func:`missing_dirs` said before an argument check made them (default: now)."""
    made = missing_dirs(path) if missing is None else missing
    directory = writable_dir(name, path)
    try:
        yield directory
    except BaseException:
        for d in made:
            try:
                d.rmdir()
            except OSError:  # not empty: what was written stays, and what holds it
                break
        raise


def writable_file(name: str, path: str | os.PathLike[str], suffixes: tuple[str, ...] = ()) -> Path:
    """``path`` as a file that can be written (its directory created if needed; an existing
    file is replaced later), ending in one of ``suffixes`` when given; ParameterError naming
    ``name`` otherwise."""
    file = Path(path)
    if suffixes and file.suffix.lower() not in suffixes:
        raise ParameterError(name, str(path), f"must name a {' or '.join(suffixes)} file")
    if file.is_dir():
        raise ParameterError(name, str(path), "is a directory, not a file")
    _probe(name, path, file.parent)
    if file.exists() and not os.access(file, os.W_OK):
        raise ParameterError(name, str(path), "exists and cannot be written")
    return file


def fsync_file(path: str | os.PathLike[str]) -> None:
    """Flush ``path``'s data to disk (a file another library wrote and closed)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_dir(path: str | os.PathLike[str]) -> None:
    """Flush ``path``'s entries (a rename into it) to disk, where the platform allows."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - file systems that cannot sync a directory
        pass
    finally:
        os.close(fd)


def replace_atomically(path: str | os.PathLike[str], write: Callable[[Path], None],
                       suffix: str | None = None) -> Path:
    """Make ``path`` by ``write(tmp)`` on a temporary file beside it (of the same suffix unless
    ``suffix`` is given, so writers that go by it choose the same format), fsync it, then
    ``os.replace`` and fsync the directory: an interrupted write or a power cut leaves the
    previous file, or none, never a part of one."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix or ".tmp",
                               dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        # mkstemp makes the file private (0600); the result gets the mode a plain open()
        # would give it: the file's own where it exists (after the write: it may be
        # read-only), else 0666 less the umask
        os.chmod(tmp, stat.S_IMODE(os.stat(path).st_mode) if path.exists() else _new_file_mode())
        fsync_file(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    fsync_dir(path.parent)
    return path


def _new_file_mode() -> int:
    try:  # Linux says it without changing it (other threads may be creating files)
        with open("/proc/self/status") as status:
            mask = next(int(line.split()[1], 8) for line in status if line.startswith("Umask:"))
    except (OSError, StopIteration, ValueError):
        mask = os.umask(0o022)  # reading it means setting it: put it back at once
        os.umask(mask)
    return 0o666 & ~mask


def write_bytes_atomically(path: str | os.PathLike[str], data: bytes | str,
                           suffix: str | None = None) -> Path:
    """``path`` holding ``data`` (str as UTF-8), written by :func:`replace_atomically`."""
    payload = data.encode() if isinstance(data, str) else data
    return replace_atomically(path, lambda tmp: tmp.write_bytes(payload), suffix=suffix)


__all__ = ["fsync_dir", "fsync_file", "missing_dirs", "output_dir", "replace_atomically", "writable_dir",
           "writable_file", "write_bytes_atomically"]

"""Whether a bag is as it was written: every checksum its MCAP file carries, verified.

MCAP has three kinds of CRC32: one per chunk (of its uncompressed records), one of the whole
data section (header to the last record before DataEnd: chunks, message indexes, metadata)
and one of the summary section with the footer's offsets.  A CRC of 0 means "not computed",
so :func:`verify_bag` verifies every CRC that is not 0 (and every record's framing on the
way) in a file that carries any: bags written before there were any (``test/data/bag_2d246e0``,
rosbags' own MCAP storage) still read, unverified, their damage left to the reader as before.

A bag written by :mod:`.storage` (known by its header's library, itself inside the data section
CRC) must carry the data section and summary CRCs, and its metadata.yaml, which no CRC covers,
must say what the MCAP file's ``rosbag2`` metadata record (inside the data section) says: so
every byte of such a bag is under a checksum, the topics, counts and ``custom_data`` of its
metadata.yaml included.
"""
from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import IO, Any

from .reader import DAMAGE_ERRORS, BagError, damaged
from .storage import LIBRARY_PREFIX, METADATA_KEY, METADATA_RECORD

MAGIC = b"\x89MCAP0\r\n"
FOOTER_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, record length, summary start, summary offset start, summary CRC
DATA_END_SIZE = 1 + 8 + 4  # opcode, record length, data section CRC
SUMMARY_CRC_END = FOOTER_SIZE - 4  # the summary CRC covers the footer up to its own field


def _yaml(text: str) -> Any:
    from ruamel.yaml import YAML
    return YAML(typ="safe").load(text)


def verify_bag(path: str | Path) -> None:
    """Verify every non-zero CRC of the bag's MCAP files (and, for a bag written with them,
    metadata.yaml against the copy inside); a :class:`~.reader.BagError` naming the bag and
    what does not match otherwise.  A bag with other storage is left to its reader."""
    from mcap.exceptions import McapError
    from ruamel.yaml.error import YAMLError
    path = Path(path)
    try:
        info = _yaml((path / "metadata.yaml").read_text())
        info = info.get("rosbag2_bagfile_information") if isinstance(info, dict) else None
        if not isinstance(info, dict):  # (the reader would say only what Python met in it)
            raise damaged(path, "metadata.yaml has no 'rosbag2_bagfile_information' map")
        if info.get("storage_identifier") != "mcap":
            return  # not MCAP: the reader refuses or reads it
        for name in info.get("relative_file_paths") or []:
            problem = _mcap_problem(path / str(name), info)
            if problem:
                raise BagError(f"{path}: damaged bag: {name}: {problem}")
    except FileNotFoundError:
        return  # the reader names the file that is missing
    except (McapError, YAMLError, *DAMAGE_ERRORS) as exc:
        raise damaged(path, exc) from exc


def _claims_checksums(f: IO[bytes], size: int) -> bool:
    """Whether the file says it carries checksums: written by :mod:`.storage` (its header's
    library), or a data section or summary CRC that is not 0.  Read from the header, the
    footer and the DataEnd record before it, each only where it is whole."""
    f.seek(len(MAGIC))
    head = f.read(min(size, 4096))
    ours = False
    if head[:1] == b"\x01" and len(head) >= 13:
        profile = struct.unpack_from("<I", head, 9)[0]
        at = 13 + profile
        if at + 4 <= len(head):
            length = struct.unpack_from("<I", head, at)[0]
            ours = head[at + 4:at + 4 + length].startswith(LIBRARY_PREFIX.encode())
    f.seek(size - len(MAGIC) - FOOTER_SIZE)
    footer = f.read(FOOTER_SIZE + len(MAGIC))
    if footer[-len(MAGIC):] != MAGIC or footer[:1] != b"\x02":
        return ours
    summary_start, _, summary_crc = struct.unpack_from("<QQI", footer, 9)
    data_crc = 0
    if 2 * len(MAGIC) <= summary_start - DATA_END_SIZE <= size - FOOTER_SIZE:
        f.seek(summary_start - DATA_END_SIZE)
        end = f.read(DATA_END_SIZE)
        if end[:1] == b"\x0f":
            data_crc = struct.unpack_from("<I", end, 9)[0]
    return ours or bool(summary_crc) or bool(data_crc)


def _mcap_problem(file: Path, info: dict) -> str | None:
    """What does not match in one MCAP file of a bag whose metadata.yaml says ``info``; None
    when every checksum it carries does, or when it claims none (then its reader judges it,
    as before there were any)."""
    from mcap.records import Chunk, DataEnd, Footer, Header, Metadata
    from mcap.stream_reader import CRCValidationError, StreamReader, get_chunk_data_stream

    size = file.stat().st_size
    if size < len(MAGIC) * 2 + FOOTER_SIZE:
        return f"{size} bytes, too short for an MCAP file"
    data_crc = summary_crc = summary_start = None
    ours, metadata, unchecked_chunks = False, None, 0
    with file.open("rb") as f:
        if not _claims_checksums(f, size):
            return None
        f.seek(0)
        try:
            for record in StreamReader(f, emit_chunks=True, validate_crcs=True,
                                       record_size_limit=size).records:
                if isinstance(record, Header):
                    ours = record.library.startswith(LIBRARY_PREFIX)
                elif isinstance(record, Chunk):
                    if record.uncompressed_crc:
                        get_chunk_data_stream(record, validate_crc=True)
                    else:
                        unchecked_chunks += 1
                elif isinstance(record, Metadata) and record.name == METADATA_RECORD:
                    metadata = record.metadata.get(METADATA_KEY)
                elif isinstance(record, DataEnd):
                    data_crc = record.data_section_crc
                elif isinstance(record, Footer):
                    summary_crc, summary_start = record.summary_crc, record.summary_start
        except CRCValidationError as exc:
            return f"checksum mismatch: {exc}"
        if summary_crc is None or data_crc is None:
            return "no data end or footer record"
        footer = size - len(MAGIC) - FOOTER_SIZE
        if summary_crc:
            start = summary_start or footer
            if not 0 < start <= footer:
                return f"summary offset {start} outside the file"
            f.seek(start)
            actual = zlib.crc32(f.read(footer + SUMMARY_CRC_END - start))
            if actual != summary_crc:
                return f"checksum mismatch: summary CRC {summary_crc:#010x}, computed {actual:#010x}"
    if not ours:
        return None
    if not data_crc or not summary_crc or unchecked_chunks:
        return "written with checksums, but a chunk, data section or summary CRC is missing"
    if metadata is None:
        return f"written with checksums, but its '{METADATA_RECORD}' metadata record is missing"
    if _yaml(metadata) != info:
        return "metadata.yaml does not say what the recording's own copy of it says (edited or damaged)"
    return None


__all__ = ["verify_bag"]

"""Issue 35, defect 2: a plan bag's MCAP file is chunked with every CRC (chunks, data section,
summary), still reads with rosbags and with mcap + mcap_ros2 as rosbag2 and Foxglove expect, and
any damage to a new bag (one flipped bit anywhere, an edited metadata.yaml) is refused by name
by the readers (gmam_planner.bags.integrity; ``gmam check`` and ``gmam replay``: test/cli/);
bags from before the CRCs still read."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from ruamel.yaml import YAML

from bag_fixtures import JOINTS, OLD_BAG, damage, flip, mcap_file
from gmam_planner import bags
from gmam_planner.bags.integrity import verify_bag


def records(file: Path) -> list:
    from mcap.stream_reader import StreamReader
    with file.open("rb") as f:
        return list(StreamReader(f, emit_chunks=True).records)


def metadata(bag: Path) -> dict:
    return YAML(typ="safe").load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_a_new_bag_is_chunked_with_every_crc(new_bag):
    from mcap.records import Chunk, DataEnd, Footer, Message
    recs = records(mcap_file(new_bag))
    chunks = [r for r in recs if isinstance(r, Chunk)]
    assert chunks and all(c.uncompressed_crc for c in chunks)
    assert not [r for r in recs if isinstance(r, Message)]  # every message inside a chunk
    (end,) = [r for r in recs if isinstance(r, DataEnd)]
    (footer,) = [r for r in recs if isinstance(r, Footer)]
    assert end.data_section_crc and footer.summary_crc
    verify_bag(new_bag)


def test_a_bag_from_before_the_crcs_has_none_and_still_reads():
    from mcap.records import Chunk, DataEnd, Footer
    recs = records(mcap_file(OLD_BAG))
    assert not any(r.uncompressed_crc for r in recs if isinstance(r, Chunk))
    assert not any(r.data_section_crc for r in recs if isinstance(r, DataEnd))
    assert not any(r.summary_crc for r in recs if isinstance(r, Footer))
    verify_bag(OLD_BAG)
    assert bags.read_plan_bag(OLD_BAG)[0]["seed"] == 7


def test_a_new_bag_reads_with_rosbags_and_with_mcap_as_rosbag2_writes_it(new_bag):
    """Same topics, types, counts and stamps through rosbags' Reader, AnyReader and mcap +
    mcap_ros2; ros2msg schemas; each channel's offered_qos_profiles as in metadata.yaml; and
    metadata.yaml's file, counts and duration are the MCAP file's."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    meta = metadata(new_bag)
    file = mcap_file(new_bag)
    assert meta["relative_file_paths"] == [file.name] and meta["files"][0]["path"] == file.name
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in meta["topics_with_message_count"]}

    with file.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        for channel in summary.channels.values():
            assert YAML(typ="safe").load(channel.metadata["offered_qos_profiles"]) == qos[channel.topic]
        (record,) = list(reader.iter_metadata())
        assert record.name == "rosbag2"
        assert YAML(typ="safe").load(record.metadata["serialized_metadata"]) == meta
        by_mcap = [(c.topic, m.log_time, m.publish_time) for _, c, m, _ in reader.iter_decoded_messages()]
    assert summary.statistics.message_count == meta["message_count"] == sum(counts.values())
    assert summary.statistics.message_end_time - summary.statistics.message_start_time == \
        meta["duration"]["nanoseconds"]
    assert summary.statistics.message_start_time == meta["starting_time"]["nanoseconds_since_epoch"]
    assert all(log == pub for _, log, pub in by_mcap)

    with Reader(new_bag) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        assert reader.message_count == meta["message_count"]
        assert reader.duration == meta["duration"]["nanoseconds"] + 1
        by_rosbags = [(c.topic, ns) for c, ns, _ in reader.messages()]
    assert by_rosbags == [(t, ns) for t, ns, _ in by_mcap]
    with AnyReader([new_bag]) as reader:
        js = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()
              if c.topic == "/joint_states"]
    assert len(js) == counts["/joint_states"] == 27 and list(js[0].name) == JOINTS


WHERE = ["message", "message_index", "header", "data_end_crc", "summary", "footer_offset", "metadata_yaml"]


@pytest.mark.parametrize("where", WHERE)
def test_any_damage_to_a_new_bag_is_refused_by_name(new_bag, where):
    fragment = damage(new_bag, where)
    for read in (verify_bag, bags.read_plan_bag, bags.bag_samples, lambda p: list(bags.read_messages(p))):
        with pytest.raises(bags.BagError) as info:
            read(new_bag)
        assert str(info.value).startswith(f"{new_bag}: damaged bag: plan.mcap: "), str(info.value)
        assert fragment in str(info.value), str(info.value)


def test_the_flipped_bit_changes_a_joint_value_that_reads_without_the_check(new_bag):
    """The defect as reported: the damage is a different joint position, not a broken file,
    so only a checksum can tell (mcap read without validating CRCs decodes it)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    def positions():
        with mcap_file(new_bag).open("rb") as f:
            return [list(m.position) for _, _, _, m in make_reader(f, decoder_factories=[DecoderFactory()])
                    .iter_decoded_messages(topics=["/baxter_a/joint_states"])]
    before = positions()
    damage(new_bag, "message")
    after = positions()
    changed = [(i, j) for i, (a, b) in enumerate(zip(before, after)) for j in range(len(a)) if a[j] != b[j]]
    assert changed == [(5, 13)], changed
    assert np.isfinite(after[5]).all() and abs(after[5][13] - before[5][13]) < 1e-3


def test_a_new_bag_with_a_damaged_end_magic_is_refused(new_bag):
    flip(mcap_file(new_bag), mcap_file(new_bag).stat().st_size - 3)
    with pytest.raises(bags.BagError, match=f"{new_bag}: damaged or unreadable bag \\(InvalidMagic"):
        bags.read_plan_bag(new_bag)


def test_a_truncated_new_bag_is_refused(new_bag):
    file = mcap_file(new_bag)
    file.write_bytes(file.read_bytes()[:-40])
    with pytest.raises(bags.BagError, match=f"{new_bag}: "):
        bags.read_plan_bag(new_bag)


def test_a_copy_is_as_good_as_the_original(new_bag, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(new_bag, copy)
    verify_bag(copy)
    assert bags.read_plan_bag(copy)[1].trajectory.joint_names == JOINTS

"""Session storage: the files are what rosbag2 (Jazzy) writes, and every reader opens them."""

from __future__ import annotations

import struct
import zlib

import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import get_types_from_msg
from session_fixtures import ARRAY, DIAG, IMAGE, STRING, TYPESTORE, write_session
from spinner_lab.session import BagMetadata, SessionReader, message_definition, type_hash
from spinner_lab.session.mcap_io import McapScan


def test_rosbags_reads_directory_and_bare_file_byte_identical(tmp_path):
    bag = tmp_path / "run1"
    written = write_session(bag)
    expected = [(name, data) for name, data, _, _ in written]
    for path in (bag, bag / "run1_0.mcap"):
        with RosbagsReader(path) as reader:
            got = [(conn.topic, bytes(raw)) for conn, _, raw in reader.messages()]
            assert got == expected
            assert {c.topic: c.msgtype for c in reader.connections} == {
                "/chatter": STRING, "/camera/image_raw": IMAGE, "/accel": ARRAY}


def test_mcap_ros2_decodes_every_message_and_times_are_kept(tmp_path):
    bag = tmp_path / "s"
    written = write_session(bag, n=12)
    with open(bag / "s_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = list(reader.iter_decoded_messages(log_time_order=False))
    assert len(decoded) == len(written)
    for (_, channel, message, _ros_msg), (name, data, log_ns, pub_ns) in zip(decoded, written, strict=True):
        assert channel.topic == name and message.data == data
        assert (message.log_time, message.publish_time, message.sequence) == (log_ns, pub_ns, 0)
    strings = [m.data for _, c, _, m in decoded if c.topic == "/chatter"]
    assert strings == [f"m{i}" for i in range(12)]


def test_schemas_are_ros2msg_and_parse_with_a_msg_parser(tmp_path):
    bag = tmp_path / "s"
    write_session(bag, n=2)
    with open(bag / "s_0.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert sorted(s.name for s in summary.schemas.values()) == sorted([STRING, IMAGE, ARRAY])
    for schema in summary.schemas.values():
        assert schema.encoding == "ros2msg"
        types = get_types_from_msg(schema.data.decode(), schema.name)
        assert schema.name in types


def test_file_layout_matches_rosbag2_mcap_storage(tmp_path):
    bag = tmp_path / "s"
    write_session(bag, n=40)
    path = bag / "s_0.mcap"
    with open(path, "rb") as f:
        reader = make_reader(f)
        header, summary = reader.get_header(), reader.get_summary()
        metadata = list(reader.iter_metadata())
    assert header.profile == "ros2"
    assert summary.statistics.message_count == 120 and summary.statistics.channel_count == 3
    assert summary.chunk_indexes and all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        profiles = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert len(profiles) == 1 and len(profiles[0]) == 9
        assert profiles[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
    rosbag2 = [m for m in metadata if m.name == "rosbag2"]
    assert len(rosbag2) == 2  # at open and at close
    closing = BagMetadata.from_dict(yaml.safe_load(rosbag2[-1].metadata["serialized_metadata"]))
    assert closing.message_count == 120 and len(closing.topics) == 3
    with open(path, "rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if type(r).__name__ == "Chunk"]
    assert chunks and all(c.uncompressed_crc != 0 for c in chunks)
    with open(path, "rb") as f:  # every chunk CRC checked while reading linearly to the footer
        assert sum(type(r).__name__ == "Message" for r in StreamReader(f, validate_crcs=True).records) == 120


def test_footer_summary_crc_covers_summary_and_footer_head(tmp_path):
    bag = tmp_path / "s"
    write_session(bag, n=10)
    data = (bag / "s_0.mcap").read_bytes()
    footer = data[-8 - 29:-8]
    opcode, length, summary_start, summary_offset_start, crc = struct.unpack("<BQQQI", footer)
    assert (opcode, length) == (0x02, 20) and summary_start < summary_offset_start < len(data)
    assert crc == zlib.crc32(data[summary_start:len(data) - 8 - 4])


def test_indexed_reader_returns_messages_in_log_time_order(tmp_path):
    bag = tmp_path / "s"
    written = write_session(bag, n=25, chunk_size_bytes=1500)
    with open(bag / "s_0.mcap", "rb") as f:
        got = [(c.topic, m.data, m.log_time) for _, c, m in make_reader(f).iter_messages(log_time_order=True)]
    assert sorted(got, key=lambda x: x[2]) == got
    assert sorted(got) == sorted((n, d, t) for n, d, t, _ in written)


def test_metadata_yaml_is_version_9_with_rosbag2_keys(tmp_path):
    bag = tmp_path / "s"
    write_session(bag, n=5, period_ns=1_000_000)
    doc = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert list(doc) == ["version", "storage_identifier", "duration", "starting_time", "message_count",
                         "topics_with_message_count", "compression_format", "compression_mode",
                         "relative_file_paths", "files", "custom_data", "ros_distro"]
    assert doc["version"] == 9 and doc["storage_identifier"] == "mcap" and doc["message_count"] == 15
    assert doc["duration"]["nanoseconds"] == 4_000_000
    assert doc["relative_file_paths"] == ["s_0.mcap"]
    row = doc["topics_with_message_count"][0]
    assert row["message_count"] == 5
    assert set(row["topic_metadata"]) == {"name", "type", "serialization_format", "offered_qos_profiles",
                                          "type_description_hash"}
    assert isinstance(row["topic_metadata"]["offered_qos_profiles"], list)


def test_message_definition_appends_dependencies_depth_first_each_once():
    text = message_definition(DIAG)
    names = [line[5:] for line in text.splitlines() if line.startswith("MSG: ")]
    assert names == ["diagnostic_msgs/DiagnosticStatus", "diagnostic_msgs/KeyValue", "std_msgs/Header",
                     "builtin_interfaces/Time"]
    assert ("\n" + "=" * 80 + "\nMSG: std_msgs/Header\n") in text
    assert "MSG:" not in message_definition(STRING)


def test_type_hash_agrees_with_an_independent_rihs01_computation():
    for type_name in (STRING, IMAGE, ARRAY, DIAG):
        assert type_hash(type_name) == TYPESTORE.hash_rihs01(type_name)


def test_split_by_size_numbers_files_and_keeps_every_message(tmp_path):
    bag = tmp_path / "big"
    written = write_session(bag, n=60, latched=False, max_file_size_bytes=4000)
    files = sorted(p.name for p in bag.glob("*.mcap"))
    assert len(files) > 2 and files[0] == "big_0.mcap" and "big_1.mcap" in files
    got = [(m.topic, m.data) for m in SessionReader(bag).messages()]
    assert got == [(n, d) for n, d, _, _ in written]
    with RosbagsReader(bag) as reader:
        assert reader.message_count == len(written)


def test_split_by_duration(tmp_path):
    bag = tmp_path / "d"
    write_session(bag, n=50, period_ns=100_000_000, latched=False, max_file_duration_s=1.0)
    meta = SessionReader(bag).bag_metadata
    assert len(meta.files) == 5
    assert all(f.duration_ns < 1_000_000_000 for f in meta.files)
    assert sum(f.message_count for f in meta.files) == 150


def test_scan_reads_the_same_as_the_indexed_reader(tmp_path):
    bag = tmp_path / "s"
    write_session(bag, n=20)
    scan = McapScan(bag / "s_0.mcap")
    n = sum(1 for r in scan.records() if type(r).__name__ == "Message")
    assert n == 60 and scan.complete and not scan.warnings


def test_latched_messages_are_repeated_at_the_start_of_each_split_file(tmp_path):
    bag = tmp_path / "latch"
    write_session(bag, n=60, max_file_size_bytes=4000)
    files = SessionReader(bag).files
    assert len(files) > 2
    for path in files:
        topics = [m.topic for m in SessionReader(path).messages()]
        assert "/accel" in topics[:3]  # the latched topic's last message opens every file


def test_latched_repeats_do_not_cascade_duration_splits(tmp_path):
    bag = tmp_path / "latchdur"
    write_session(bag, n=50, period_ns=100_000_000, max_file_duration_s=1.0)
    assert len(SessionReader(bag).files) == 5


def test_a_run_directory_with_one_bag_inside_opens_as_that_bag(tmp_path):
    write_session(tmp_path / "run" / "bag", n=3)
    (tmp_path / "run" / "run.yaml").write_text("duration_s: 1\n")
    reader = SessionReader(tmp_path / "run")
    assert reader.path == tmp_path / "run" / "bag" and sum(reader.message_counts().values()) == 9

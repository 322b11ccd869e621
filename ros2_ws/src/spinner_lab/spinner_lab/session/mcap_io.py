"""The MCAP layout of a rosbag2 (Jazzy) storage file: the only place that knows it.

Writing: profile ``ros2``; one schema per type (name ``pkg/msg/Type``, encoding
``ros2msg``); one channel per topic (encoding ``cdr``, metadata exactly
``offered_qos_profiles`` and ``topic_type_hash``); raw CDR messages; a ``rosbag2``
metadata record; zstd chunks with CRCs, message indexes, summary and statistics.

Reading: a linear scan that needs no footer, checks chunk CRCs, skips a corrupt chunk
and stops at a truncated record, leaving a warning for each; so a killed recording
yields every complete chunk.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import BinaryIO

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema

from .mcap_writer import ChunkedMcapWriter
from .metadata import BagMetadata, TopicInfo
from .qos import qos_list_from_yaml, qos_list_to_yaml

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
ROSBAG2_RECORD = "rosbag2"
ROSBAG2_RECORD_KEY = "serialized_metadata"
MAGIC = b"\x89MCAP0\r\n"
DEFAULT_CHUNK_SIZE_BYTES = 768 * 1024  # rosbag2's default
DEFAULT_ZSTD_LEVEL = 1  # fast; about 5x less CPU than zstd's default 3 on camera frames
_RECORD_PREFIX = struct.Struct("<BQ")


def library_string() -> str:
    """The free-form library field of the MCAP header."""
    from spinner_lab import __version__

    return f"spinner_lab {__version__} (rosbag2-compatible)"


class McapFileWriter:
    """One rosbag2-layout MCAP file on an open binary stream (the caller closes it)."""

    def __init__(self, stream: BinaryIO, *, chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES,
                 compression: str = "zstd", zstd_level: int = DEFAULT_ZSTD_LEVEL) -> None:
        if chunk_size_bytes < 1024:
            raise ValueError(f"chunk_size_bytes: must be >= 1024, got {chunk_size_bytes}")
        if not -7 <= zstd_level <= 22:
            raise ValueError(f"zstd_level: must be in [-7, 22], got {zstd_level}")
        self._writer = ChunkedMcapWriter(stream, chunk_size_bytes=chunk_size_bytes, compression=compression,
                                         zstd_level=zstd_level)
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._writer.start(profile=PROFILE, library=library_string())

    def add_topic(self, topic: TopicInfo, schema_text: str) -> int:
        """Register the topic's channel (and its type's schema once); returns the channel id."""
        if topic.name in self._channel_ids:
            return self._channel_ids[topic.name]
        if topic.type not in self._schema_ids:
            self._schema_ids[topic.type] = self._writer.register_schema(
                name=topic.type, encoding=SCHEMA_ENCODING, data=schema_text.encode("utf-8")
            )
        channel_id = self._writer.register_channel(
            topic=topic.name,
            message_encoding=topic.serialization_format,
            schema_id=self._schema_ids[topic.type],
            metadata={
                "offered_qos_profiles": qos_list_to_yaml(list(topic.offered_qos_profiles)),
                "topic_type_hash": topic.type_description_hash,
            },
        )
        self._channel_ids[topic.name] = channel_id
        return channel_id

    def channel_id(self, topic_name: str) -> int:
        return self._channel_ids[topic_name]

    def has_topic(self, topic_name: str) -> bool:
        return topic_name in self._channel_ids

    def add_message(self, channel_id: int, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        self._writer.add_message(channel_id, log_time_ns, data, publish_time_ns)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def add_bag_metadata(self, metadata: BagMetadata) -> None:
        """The ``rosbag2`` metadata record (rosbag2 writes it at open and at close)."""
        self.add_metadata(ROSBAG2_RECORD, {ROSBAG2_RECORD_KEY: metadata.to_record_yaml()})

    def flush(self) -> None:
        """Close the open chunk and push every byte to the OS (survives SIGKILL, not power loss)."""
        self._writer.flush()

    def finish(self) -> None:
        """Write the data end, summary, summary offsets and footer."""
        self._writer.finish()


def topic_from_records(channel: Channel, schema: Schema | None) -> TopicInfo:
    """The TopicInfo an MCAP channel and its schema describe (ValueError if not rosbag2-like)."""
    if schema is None:
        raise ValueError(f"channel {channel.topic!r} has no schema (rosbag2 requires one)")
    type_name = schema.name
    if type_name.count("/") == 1:
        pkg, name = type_name.split("/")
        type_name = f"{pkg}/msg/{name}"
    try:
        qos = tuple(qos_list_from_yaml(channel.metadata.get("offered_qos_profiles", "")))
    except ValueError:
        qos = ()
    return TopicInfo(
        name=channel.topic,
        type=type_name,
        offered_qos_profiles=qos,
        type_description_hash=channel.metadata.get("topic_type_hash", ""),
        serialization_format=channel.message_encoding or MESSAGE_ENCODING,
    )


@dataclass
class McapScan:
    """A tolerant linear reader of one MCAP file.

    Iterate :meth:`records` for Schema, Channel, Message and Metadata records in file
    order; afterwards ``complete`` tells whether the footer was reached and
    ``warnings`` says what was skipped or cut off.
    """

    path: Path
    warnings: list[str] = field(default_factory=list)
    complete: bool = False
    profile: str = ""
    chunks_read: int = 0
    chunks_skipped: int = 0

    def records(self) -> Iterator[Schema | Channel | Message | Metadata]:
        self.warnings.clear()
        self.complete = False
        with open(self.path, "rb") as stream:
            if stream.read(len(MAGIC)) != MAGIC:
                self.warnings.append(f"{self.path}: not an MCAP file (bad magic)")
                return
            while True:
                offset = stream.tell()
                prefix = stream.read(_RECORD_PREFIX.size)
                if len(prefix) == 0:
                    self.warnings.append(f"{self.path}: truncated at byte {offset} (no footer)")
                    return
                if len(prefix) < _RECORD_PREFIX.size:
                    self.warnings.append(f"{self.path}: truncated record at byte {offset}")
                    return
                opcode, length = _RECORD_PREFIX.unpack(prefix)
                if length > 1 << 34:
                    self.warnings.append(f"{self.path}: corrupt record length {length} at byte {offset}")
                    return
                body = stream.read(length)
                if len(body) < length:
                    self.warnings.append(
                        f"{self.path}: truncated at byte {offset} (record of {length} bytes cut to {len(body)})"
                    )
                    return
                try:
                    yield from self._parse(opcode, body, offset)
                except (struct.error, UnicodeDecodeError, ValueError) as exc:
                    self.warnings.append(f"{self.path}: corrupt record (opcode {opcode}) at byte {offset}: {exc}")
                if opcode == Opcode.FOOTER:
                    self.complete = True
                    return

    def _parse(self, opcode: int, body: bytes, offset: int) -> Iterator[Schema | Channel | Message | Metadata]:
        stream = ReadDataStream(BytesIO(body))
        if opcode == Opcode.HEADER:
            self.profile = Header.read(stream).profile
        elif opcode == Opcode.SCHEMA:
            yield Schema.read(stream)
        elif opcode == Opcode.CHANNEL:
            yield Channel.read(stream)
        elif opcode == Opcode.MESSAGE:
            yield Message.read(stream, len(body))
        elif opcode == Opcode.METADATA:
            yield Metadata.read(stream)
        elif opcode == Opcode.CHUNK:
            chunk = Chunk.read(stream)
            try:
                inner = _chunk_records(chunk)
            except (zstandard.ZstdError, ValueError, struct.error) as exc:
                self.chunks_skipped += 1
                self.warnings.append(f"{self.path}: skipped corrupt chunk at byte {offset}: {exc}")
                return
            self.chunks_read += 1
            yield from inner
        elif opcode == Opcode.FOOTER:
            Footer.read(stream)


def _chunk_records(chunk: Chunk) -> list[Schema | Channel | Message]:
    if chunk.compression == "zstd":
        data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise ValueError(f"unsupported chunk compression {chunk.compression!r}")
    if len(data) != chunk.uncompressed_size:
        raise ValueError(f"chunk size {len(data)} != declared {chunk.uncompressed_size}")
    if chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError("chunk CRC mismatch")
    records: list[Schema | Channel | Message] = []
    view = memoryview(data)
    pos = 0
    while pos < len(data):
        opcode, length = _RECORD_PREFIX.unpack_from(view, pos)
        pos += _RECORD_PREFIX.size
        if pos + length > len(data):
            raise ValueError("record overruns its chunk")
        stream = ReadDataStream(BytesIO(view[pos:pos + length]))
        if opcode == Opcode.SCHEMA:
            records.append(Schema.read(stream))
        elif opcode == Opcode.CHANNEL:
            records.append(Channel.read(stream))
        elif opcode == Opcode.MESSAGE:
            records.append(Message.read(stream, length))
        pos += length
    return records

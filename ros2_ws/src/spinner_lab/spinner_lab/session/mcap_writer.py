"""A chunked MCAP writer with a chosen zstd level (mcap's own Writer fixes level 3).

Same file structure as the MCAP specification's indexed layout: header; data section
of schemas/channels (inside chunks, so every chunk reads on its own), zstd chunks with
CRCs each followed by its message indexes, metadata records; data end; summary
(schemas, channels, statistics, chunk indexes, metadata indexes, summary offsets);
footer with summary CRC. API as ``mcap.writer.Writer``'s, so either can be swapped in.

Why it is kept (bench/bench_recorder.py records the 1280x1024 30 fps + 10 kHz target
with this writer and then with mcap's stock Writer in its place): level 1 compresses
camera frames about four times cheaper than level 3 for a few percent larger files, so
the recorder needs about half the CPU with it. On a loaded 2-core machine (load average
10) it recorded every message at 27 % of one core (139 MiB per CPU-second) while the
stock Writer, at 49 % (60 MiB per CPU-second), fell behind and dropped 30 % of them; on
a quiet machine both kept up (30 % vs 59 % of one core). The Rust writer of
foxglove-sdk 0.30 is as cheap at level 1, but its channels log only a log time: the
publish time (the source timestamp rosbag2 stores) would be lost.
"""

from __future__ import annotations

import struct
import zlib
from collections import defaultdict
from typing import BinaryIO

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
_MESSAGE_PREFIX = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log_time, publish_time
_CHUNK_PREFIX = struct.Struct("<BQQQQI")  # opcode, length, start, end, uncompressed size, crc


def _record_bytes(record) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


class ChunkedMcapWriter:
    """Writes one MCAP file to ``stream`` (the caller owns and closes the stream).

    ``compression`` is "zstd" (at ``zstd_level``) or "none"; chunks are closed when
    they exceed ``chunk_size_bytes`` or on :meth:`flush`.
    """

    def __init__(self, stream: BinaryIO, *, chunk_size_bytes: int, compression: str = "zstd",
                 zstd_level: int = 1) -> None:
        if compression not in ("zstd", "none"):
            raise ValueError(f"compression: {compression!r} is not one of zstd, none")
        self._stream = stream
        self._pos = 0
        self._chunk_size = chunk_size_bytes
        self._compression = "zstd" if compression == "zstd" else ""
        self._compressor = zstandard.ZstdCompressor(level=zstd_level) if compression == "zstd" else None
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk_parts: list[bytes] = []
        self._chunk_bytes = 0
        self._chunk_index: dict[int, list[tuple[int, int]]] = defaultdict(list)
        self._chunk_start = self._chunk_end = 0
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = defaultdict(int)
        self._message_count = 0
        self._start_time = self._end_time = 0

    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._pos += len(data)

    def start(self, profile: str, library: str) -> None:
        self._write(MAGIC)
        self._write(_record_bytes(Header(profile=profile, library=library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas[schema.id] = schema
        self._add_to_chunk(_record_bytes(schema))
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str]) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=dict(metadata))
        self._channels[channel.id] = channel
        self._add_to_chunk(_record_bytes(channel))
        return channel.id

    def _add_to_chunk(self, record: bytes) -> None:
        self._chunk_parts.append(record)
        self._chunk_bytes += len(record)

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int) -> None:
        if self._message_count == 0:
            self._start_time = self._end_time = log_time
        self._start_time = min(self._start_time, log_time)
        self._end_time = max(self._end_time, log_time)
        if not self._chunk_index:
            self._chunk_start = self._chunk_end = log_time
        self._chunk_start = min(self._chunk_start, log_time)
        self._chunk_end = max(self._chunk_end, log_time)
        self._chunk_index[channel_id].append((log_time, self._chunk_bytes))
        self._add_to_chunk(_MESSAGE_PREFIX.pack(Opcode.MESSAGE, 22 + len(data), channel_id, 0, log_time,
                                                publish_time))
        self._add_to_chunk(data)
        self._counts[channel_id] += 1
        self._message_count += 1
        if self._chunk_bytes >= self._chunk_size:
            self._finish_chunk()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        record = _record_bytes(Metadata(name=name, metadata=dict(data)))
        self._metadata_indexes.append(MetadataIndex(offset=self._pos, length=len(record), name=name))
        self._write(record)

    def _finish_chunk(self) -> None:
        if not self._chunk_index:
            return  # schemas/channels alone stay in the open chunk until a message comes
        raw = b"".join(self._chunk_parts)
        body = self._compressor.compress(raw) if self._compressor else raw
        compression = self._compression.encode()
        length = 8 + 8 + 8 + 4 + 4 + len(compression) + 8 + len(body)
        chunk_start = self._pos
        self._write(_CHUNK_PREFIX.pack(Opcode.CHUNK, length, self._chunk_start, self._chunk_end, len(raw),
                                       zlib.crc32(raw)) + struct.pack("<I", len(compression)) + compression
                    + struct.pack("<Q", len(body)))
        self._write(body)
        chunk_length = self._pos - chunk_start
        index_start = self._pos
        offsets = {}
        for channel_id, entries in self._chunk_index.items():
            offsets[channel_id] = self._pos
            self._write(_record_bytes(MessageIndex(channel_id=channel_id, records=entries)))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._chunk_start, message_end_time=self._chunk_end,
            chunk_start_offset=chunk_start, chunk_length=chunk_length, message_index_offsets=offsets,
            message_index_length=self._pos - index_start, compression=self._compression,
            compressed_size=len(body), uncompressed_size=len(raw),
        ))
        self._chunk_parts, self._chunk_bytes = [], 0
        self._chunk_index = defaultdict(list)

    def flush(self) -> None:
        """Close the open chunk (if it holds messages) and flush the stream to the OS."""
        self._finish_chunk()
        self._stream.flush()

    def finish(self) -> None:
        """Write the last chunk, data end, summary, summary offsets and footer."""
        if self._chunk_parts and not self._chunk_index:
            self._write(b"".join(self._chunk_parts))  # declarations without messages: unchunked
            self._chunk_parts, self._chunk_bytes = [], 0
        self._finish_chunk()
        self._write(_record_bytes(DataEnd(data_section_crc=0)))
        summary_start = self._pos
        summary = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: int, records: list) -> None:
            begin = summary.count
            for record in records:
                record.write(summary)
            if records:
                offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + begin,
                                             group_length=summary.count - begin))

        group(Opcode.SCHEMA, list(self._schemas.values()))
        group(Opcode.CHANNEL, list(self._channels.values()))
        group(Opcode.STATISTICS, [Statistics(
            message_count=self._message_count, schema_count=len(self._schemas),
            channel_count=len(self._channels), attachment_count=0, metadata_count=len(self._metadata_indexes),
            chunk_count=len(self._chunk_indexes), message_start_time=self._start_time,
            message_end_time=self._end_time, channel_message_counts=dict(self._counts),
        )])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        summary_bytes = summary.end()
        footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary_bytes))
        self._write(summary_bytes)
        self._write(_record_bytes(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                                         summary_crc=crc)))
        self._write(MAGIC)
        self._stream.flush()

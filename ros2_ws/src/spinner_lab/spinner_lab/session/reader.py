"""Reading a session: a bag directory or a bare ``.mcap``, tolerant of damage.

A complete file is summarised from its MCAP summary; a truncated or corrupt one is
scanned linearly and yields every complete chunk. Whatever was skipped is listed in
``SessionReader.warnings`` (and passed to ``on_warning`` as it happens).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema

from .decoding import DecodedMessage, MessageDecoder
from .mcap_io import PROFILE, ROSBAG2_RECORD, McapScan, topic_from_records
from .metadata import METADATA_FILENAME, BagMetadata, TopicInfo, read_metadata_yaml
from .paths import resolve_bag


@dataclass(frozen=True, slots=True)
class RecordedMessage:
    """One recorded message: raw CDR bytes, receive time and source time (ns)."""

    topic: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


@dataclass
class FileSummary:
    """What one storage file holds."""

    path: Path
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    schemas: dict[str, str] = field(default_factory=dict)
    message_counts: dict[str, int] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    records: dict[str, dict[str, str]] = field(default_factory=dict)
    complete: bool = True
    warnings: list[str] = field(default_factory=list)

    @property
    def message_count(self) -> int:
        return sum(self.message_counts.values())


def _file_index(path: Path) -> int:
    match = re.search(r"_(\d+)\.mcap$", path.name)
    return int(match.group(1)) if match else 0


def storage_files(path: str | Path) -> tuple[list[Path], BagMetadata | None, list[str]]:
    """The storage files of a session in order, its metadata.yaml (if readable), and warnings."""
    path = Path(path)
    warnings: list[str] = []
    if path.is_file():
        if path.suffix != ".mcap":
            raise ValueError(f"{path}: not a session (expected a bag directory or a .mcap file)")
        return [path], None, warnings
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such session directory or .mcap file")
    metadata = None
    if (path / METADATA_FILENAME).exists():
        try:
            metadata = read_metadata_yaml(path)
        except ValueError as exc:
            warnings.append(f"{exc}; using the .mcap files found")
    else:
        warnings.append(f"{path}: no {METADATA_FILENAME} (recording interrupted?); "
                        f"`spinner-lab recover {path}` regenerates it")
    found = sorted(path.glob("*.mcap"), key=lambda p: (_file_index(p), p.name))
    if metadata is not None and metadata.files:
        listed = [path / f.path for f in metadata.files]
        missing = [p.name for p in listed if not p.exists()]
        if missing:
            warnings.append(f"{path}: files listed in {METADATA_FILENAME} are missing: {', '.join(missing)}")
        files = [p for p in listed if p.exists()] + [p for p in found if p not in listed]
    else:
        files = found
    if not files:
        raise FileNotFoundError(f"{path}: no .mcap storage files in this directory")
    return files, metadata, warnings


def _summary_from_index(path: Path) -> FileSummary | None:
    """The summary section of an intact file, or None when it lacks one."""
    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream)
            header = reader.get_header()
            summary = reader.get_summary()
            if summary is None or summary.statistics is None or header.profile != PROFILE:
                return None
            out = FileSummary(path=path)
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                topic = topic_from_records(channel, schema)
                out.topics[topic.name] = topic
                out.schemas[topic.type] = schema.data.decode("utf-8") if schema else ""
                out.message_counts[topic.name] = summary.statistics.channel_message_counts.get(channel.id, 0)
            out.start_ns = summary.statistics.message_start_time
            out.end_ns = summary.statistics.message_end_time
            for record in reader.iter_metadata():
                out.records[record.name] = dict(record.metadata)
            return out
    except Exception:  # McapError, struct.error, EndOfFile, ...: the seeking reader refuses damage
        return None


class _ScanState:
    """Accumulates schemas and channels while scanning one file linearly."""

    def __init__(self, summary: FileSummary) -> None:
        self.summary = summary
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, str] = {}

    def take(self, record: Schema | Channel | Message | Metadata) -> RecordedMessage | None:
        s = self.summary
        if isinstance(record, Message):
            topic = self.channels.get(record.channel_id)
            if topic is None:
                return None
            s.message_counts[topic] = s.message_counts.get(topic, 0) + 1
            s.start_ns = record.log_time if s.message_count == 1 else min(s.start_ns, record.log_time)
            s.end_ns = max(s.end_ns, record.log_time)
            return RecordedMessage(topic, record.data, record.log_time, record.publish_time)
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            try:
                topic_info = topic_from_records(record, self.schemas.get(record.schema_id))
            except ValueError as exc:
                s.warnings.append(f"{s.path}: {exc}; its messages are skipped")
                return None
            self.channels[record.id] = topic_info.name
            s.topics.setdefault(topic_info.name, topic_info)
            s.message_counts.setdefault(topic_info.name, 0)
            schema = self.schemas[record.schema_id]
            s.schemas.setdefault(topic_info.type, schema.data.decode("utf-8"))
        elif isinstance(record, Metadata):
            s.records[record.name] = dict(record.metadata)
        return None


def scan_file(path: Path, topics: set[str] | None = None) -> tuple[FileSummary, Iterator[RecordedMessage]]:
    """Linearly read one file: its summary (filled in while iterating) and its messages.

    After the iterator is exhausted the summary is final (``complete``, ``warnings``).
    """
    summary = FileSummary(path=path, complete=False)

    def messages() -> Iterator[RecordedMessage]:
        state = _ScanState(summary)
        scan = McapScan(path)
        for record in scan.records():
            message = state.take(record)
            if message is not None and (topics is None or message.topic in topics):
                yield message
        summary.complete = scan.complete
        summary.warnings.extend(scan.warnings)
        if scan.profile and scan.profile != PROFILE:
            summary.warnings.append(f"{path}: MCAP profile {scan.profile!r}, not {PROFILE!r}")

    return summary, messages()


def scan_summary(path: Path) -> FileSummary:
    """The summary of one file by reading it all (for files without an intact index)."""
    summary, messages = scan_file(path)
    for _ in messages:
        pass
    return summary


class SessionReader:
    """A recorded session (bag directory or single .mcap), opened for reading."""

    def __init__(self, path: str | Path, on_warning: Callable[[str], None] | None = None) -> None:
        self.path = resolve_bag(path).bag
        self._on_warning = on_warning
        self.warnings: list[str] = []
        self.files, self.bag_metadata, warnings = storage_files(self.path)
        for w in warnings:
            self._warn(w)
        self._summaries: list[FileSummary] | None = None

    def _warn(self, text: str) -> None:
        if text not in self.warnings:
            self.warnings.append(text)
            if self._on_warning:
                self._on_warning(text)

    def file_summaries(self) -> list[FileSummary]:
        """One summary per storage file (from its index, or by scanning a damaged file)."""
        if self._summaries is None:
            summaries = []
            for path in self.files:
                summary = _summary_from_index(path)
                if summary is None:
                    summary = scan_summary(path)
                    for w in summary.warnings:
                        self._warn(w)
                summaries.append(summary)
            self._summaries = summaries
        return self._summaries

    def topics(self) -> dict[str, TopicInfo]:
        out: dict[str, TopicInfo] = {}
        for s in self.file_summaries():
            for name, topic in s.topics.items():
                out.setdefault(name, topic)
        return out

    def schemas(self) -> dict[str, str]:
        out: dict[str, str] = {}
        for s in self.file_summaries():
            for name, text in s.schemas.items():
                out.setdefault(name, text)
        return out

    def message_counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for s in self.file_summaries():
            for name, n in s.message_counts.items():
                out[name] = out.get(name, 0) + n
        return out

    def session_records(self) -> dict[str, dict[str, str]]:
        """MCAP metadata records other than ``rosbag2`` (run description, versions, ...)."""
        out: dict[str, dict[str, str]] = {}
        for s in self.file_summaries():
            for name, data in s.records.items():
                if name != ROSBAG2_RECORD:
                    out.setdefault(name, data)
        return out

    def time_range_ns(self) -> tuple[int, int]:
        used = [s for s in self.file_summaries() if s.message_count]
        if not used:
            return 0, 0
        return min(s.start_ns for s in used), max(s.end_ns for s in used)

    @property
    def complete(self) -> bool:
        """Every file intact and metadata.yaml present (directories) or footer present (files)."""
        files_ok = all(s.complete for s in self.file_summaries())
        return files_ok and (self.path.is_file() or self.bag_metadata is not None)

    def messages(self, topics: set[str] | None = None) -> Iterator[RecordedMessage]:
        """Every readable message, file by file in file order (receive-time order as recorded)."""
        for path in self.files:
            summary, messages = scan_file(path, topics=topics)
            yield from messages
            for w in summary.warnings:
                self._warn(w)

    def decoded_messages(self, topics: set[str] | None = None) -> Iterator[DecodedMessage]:
        """Every readable message of ``topics`` (default all), decoded with the definitions stored in the files.

        A requested topic whose type has no usable definition raises ValueError here,
        before any message is read; without ``topics`` such topics are skipped with a
        warning. Messages that do not decode are skipped and counted in one warning per topic.
        """
        infos = self.topics()
        decoder = MessageDecoder(self.schemas())
        wanted: set[str] = set()
        for name in sorted(infos if topics is None else set(topics) & set(infos)):
            try:
                decoder.check(infos[name].type)
            except ValueError as exc:
                if topics is not None:
                    raise ValueError(f"{self.path}: {name}: {exc}") from None
                self._warn(f"{self.path}: {name}: {exc}; its messages are skipped")
                continue
            wanted.add(name)
        return self._decoded(decoder, {name: infos[name].type for name in wanted})

    def _decoded(self, decoder: MessageDecoder, types: dict[str, str]) -> Iterator[DecodedMessage]:
        bad: dict[str, int] = {}
        try:
            for rec in self.messages(topics=set(types)):
                try:
                    message = decoder.decode(types[rec.topic], rec.data)
                except ValueError:
                    bad[rec.topic] = bad.get(rec.topic, 0) + 1
                    continue
                yield DecodedMessage(rec.topic, types[rec.topic], message, rec.log_time_ns, rec.publish_time_ns)
        finally:
            for name, n in sorted(bad.items()):
                self._warn(f"{name}: {n} message(s) could not be decoded and were skipped")

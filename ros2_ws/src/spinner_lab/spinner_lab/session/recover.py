"""Rewrite an interrupted session into a valid one and regenerate metadata.yaml.

Each storage file without an intact summary is rewritten from every complete chunk
it holds (schemas, channels with their QoS, messages, session records); the damaged
original is kept beside it as ``<name>.damaged`` unless asked otherwise. A session
whose writer still runs is refused (see :mod:`.lock`); a dead writer's lock is removed.
A failed rewrite (a full disk) leaves the original as it was.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .lock import check_not_being_written
from .mcap_io import ROSBAG2_RECORD, ROSBAG2_RECORD_KEY, McapFileWriter
from .metadata import BagMetadata, FileInfo, TopicInfo, read_metadata_yaml, write_metadata_yaml
from .paths import LOCK_FILENAME, resolve_bag
from .reader import FileSummary, _summary_from_index, scan_file, storage_files

RECOVERED_KEY = "spinner_lab.recovered_files"


@dataclass
class RecoverResult:
    """What recover did: the new metadata, the files it rewrote, and what was lost."""

    metadata: BagMetadata
    rewritten: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def _rewrite(path: Path, keep_backup: bool) -> FileSummary:
    """Copy every readable record of ``path`` into a fresh, finished MCAP file in its place."""
    tmp = path.with_name(path.name + ".recovering")
    try:
        summary = _write_recovered(path, tmp)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if keep_backup:
        path.replace(path.with_name(path.name + ".damaged"))
    tmp.replace(path)
    return summary


def _write_recovered(path: Path, tmp: Path) -> FileSummary:
    summary, messages = scan_file(path)
    with open(tmp, "wb") as stream:
        out = McapFileWriter(stream)
        records_written: set[str] = set()

        def copy_declarations() -> None:
            for name, topic in summary.topics.items():
                if not out.has_topic(name):
                    out.add_topic(topic, summary.schemas[topic.type])
            for name, data in summary.records.items():
                if name != ROSBAG2_RECORD and name not in records_written:
                    out.add_metadata(name, data)
                    records_written.add(name)

        for message in messages:
            copy_declarations()
            out.add_message(out.channel_id(message.topic), message.data, message.log_time_ns,
                            message.publish_time_ns)
        copy_declarations()
        out.add_bag_metadata(BagMetadata(
            files=[FileInfo(path=path.name, starting_time_ns=summary.start_ns,
                            duration_ns=max(0, summary.end_ns - summary.start_ns),
                            message_count=summary.message_count)],
            topics=list(summary.topics.values()),
            topic_message_counts=dict(summary.message_counts),
            custom_data=_custom_data_from_records([summary]),
        ))
        out.finish()
    return summary


def _custom_data_from_records(summaries: list[FileSummary]) -> dict[str, str]:
    for summary in reversed(summaries):
        record = summary.records.get(ROSBAG2_RECORD)
        if record and ROSBAG2_RECORD_KEY in record:
            try:
                return BagMetadata.from_dict(yaml.safe_load(record[ROSBAG2_RECORD_KEY])).custom_data
            except (yaml.YAMLError, ValueError, KeyError, TypeError):
                continue
    return {}


def recover(path: str | Path, keep_backup: bool = True) -> RecoverResult:
    """Make a session valid again: a session or bag directory (all its files and metadata.yaml),
    or one ``.mcap`` file; returns what was done.

    SessionLockedError (a ValueError) if its writer still runs; OSError if rewriting fails.
    """
    where = resolve_bag(path)
    bag_dir = where.bag_dir
    stale = check_not_being_written(bag_dir or where.bag.parent)
    if bag_dir is None:  # a lone .mcap file: no directory to describe
        files, warnings = [where.bag], []
    else:
        files, _, warnings = storage_files(bag_dir)
    result = RecoverResult(metadata=BagMetadata(), warnings=[w for w in warnings if "recover" not in w])
    if stale is not None:
        result.warnings.append(f"{bag_dir or where.bag.parent}: its writer ({stale.describe()}) is no longer "
                               f"running; lock removed")
    summaries: list[FileSummary] = []
    for path in files:
        summary = _summary_from_index(path)
        if summary is None:
            summary = _rewrite(path, keep_backup)
            result.rewritten.append(path.name)
            result.warnings.extend(summary.warnings)
        summaries.append(summary)
    try:
        custom_data = read_metadata_yaml(bag_dir).custom_data if bag_dir else _custom_data_from_records(summaries)
    except (ValueError, OSError):
        custom_data = _custom_data_from_records(summaries)
    if result.rewritten:
        custom_data[RECOVERED_KEY] = ",".join(result.rewritten)
    topics: dict[str, TopicInfo] = {}
    counts: dict[str, int] = {}
    file_infos = []
    for s in summaries:
        for name, topic in s.topics.items():
            topics.setdefault(name, topic)
            counts[name] = counts.get(name, 0) + s.message_counts.get(name, 0)
        file_infos.append(FileInfo(path=s.path.name, starting_time_ns=s.start_ns,
                                   duration_ns=max(0, s.end_ns - s.start_ns), message_count=s.message_count))
    result.metadata = BagMetadata(files=file_infos, topics=list(topics.values()), topic_message_counts=counts,
                                  custom_data=custom_data)
    if bag_dir is not None:
        write_metadata_yaml(bag_dir, result.metadata)
    (files[0].parent / LOCK_FILENAME).unlink(missing_ok=True)
    return result

"""A human summary of a session: files, topics, types, counts, duration, run description."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .lock import ALIVE, read_lock
from .reader import SessionReader

RUN_RECORD = "spinner_lab.run"
"""Name of the MCAP metadata record holding the run description, software version and parameters."""


@dataclass
class TopicSummary:
    name: str
    type: str
    message_count: int
    qos: str


@dataclass
class SessionInfo:
    """The facts ``spinner-lab info`` prints."""

    path: Path
    files: list[str]
    size_bytes: int
    start_ns: int
    end_ns: int
    topics: list[TopicSummary]
    records: dict[str, dict[str, str]]
    custom_data: dict[str, str]
    complete: bool
    warnings: list[str] = field(default_factory=list)
    writer: str = ""
    """Who is writing the session now (empty when nobody is)."""

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics)


def session_info(path: str | Path) -> SessionInfo:
    """Summarise a session (bag directory or .mcap), tolerating damage (see ``warnings``)."""
    reader = SessionReader(path)
    counts = reader.message_counts()
    topics = [
        TopicSummary(
            name=t.name,
            type=t.type,
            message_count=counts.get(t.name, 0),
            qos=", ".join(sorted({f"{q.reliability}/{q.durability}" for q in t.offered_qos_profiles})) or "-",
        )
        for t in sorted(reader.topics().values(), key=lambda t: t.name)
    ]
    start_ns, end_ns = reader.time_range_ns()
    lock = read_lock(reader.path if reader.path.is_dir() else reader.path.parent)
    return SessionInfo(
        path=Path(path),
        files=[p.name for p in reader.files],
        size_bytes=sum(p.stat().st_size for p in reader.files),
        start_ns=start_ns,
        end_ns=end_ns,
        topics=topics,
        records=reader.session_records(),
        custom_data=dict(reader.bag_metadata.custom_data) if reader.bag_metadata else {},
        complete=reader.complete,
        warnings=list(reader.warnings),
        writer=lock.describe() if lock is not None and lock.state() == ALIVE else "",
    )


def format_info(info: SessionInfo) -> str:
    """The text block ``spinner-lab info`` prints."""
    lines = [
        f"Session:     {info.path}",
        f"Files:       {', '.join(info.files)}",
        f"Size:        {info.size_bytes / 2**20:.3f} MiB",
        f"Storage:     mcap (rosbag2 metadata version 9){'' if info.complete else ' - INCOMPLETE'}",
        *([f"Recording:   now, by {info.writer}"] if info.writer else []),
        f"Duration:    {info.duration_s:.9f} s",
        f"Start:       {info.start_ns * 1e-9:.9f} s ({info.start_ns} ns)",
        f"End:         {info.end_ns * 1e-9:.9f} s ({info.end_ns} ns)",
        f"Messages:    {info.message_count}",
        "Topics:",
    ]
    width = max((len(t.name) for t in info.topics), default=0)
    for t in info.topics:
        lines.append(f"  {t.name:<{width}}  {t.type}  count={t.message_count}  qos={t.qos}")
    if info.records:
        lines.append("Session records:")
        for name, data in sorted(info.records.items()):
            lines.append(f"  {name}:")
            for key, value in data.items():
                text = str(value).rstrip("\n")
                if "\n" in text:
                    lines.append(f"    {key}: |")
                    lines.extend(f"      {row}" for row in text.splitlines())
                else:
                    lines.append(f"    {key}: {text}")
    if info.custom_data:
        lines.append("Custom data:")
        lines.extend(f"  {k}: {v}" for k, v in sorted(info.custom_data.items()))
    for w in info.warnings:
        lines.append(f"WARNING: {w}")
    return "\n".join(lines)

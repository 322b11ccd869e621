"""ROS-free playback schedule: recorded receive times -> monotonic wall times.

``PlaybackClock`` maps a message's log time to the monotonic instant it is due,
honouring the rate, pause/resume and the start offset.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

from spinner_lab.session import RecordedMessage


@dataclass(frozen=True)
class TopicSelection:
    """--topics / --exclude / --remap as one value."""

    topics: frozenset[str] = frozenset()
    exclude: frozenset[str] = frozenset()
    remap: tuple[tuple[str, str], ...] = ()

    def wants(self, topic: str) -> bool:
        return (not self.topics or topic in self.topics) and topic not in self.exclude

    def target(self, topic: str) -> str:
        return dict(self.remap).get(topic, topic)


def parse_remap(rules: Iterable[str]) -> tuple[tuple[str, str], ...]:
    """``FROM:=TO`` rules (absolute topic names); ValueError naming a bad rule."""
    out = []
    for rule in rules:
        source, sep, target = rule.partition(":=")
        if not sep or not source.startswith("/") or not target.startswith("/"):
            raise ValueError(f"--remap: expected '/from:=/to', got {rule!r}")
        out.append((source, target))
    return tuple(out)


class PlaybackClock:
    """Monotonic schedule of a recording played at ``rate`` from log time ``start_ns``."""

    def __init__(self, start_ns: int, rate: float, now: Callable[[], float] = time.monotonic) -> None:
        if not rate > 0:
            raise ValueError(f"rate: must be > 0, got {rate}")
        self.start_ns = start_ns
        self.rate = rate
        self._now = now
        self._origin_s = now()
        self._paused_at: float | None = None

    @property
    def paused(self) -> bool:
        return self._paused_at is not None

    def pause(self) -> None:
        if self._paused_at is None:
            self._paused_at = self._now()

    def resume(self) -> None:
        if self._paused_at is not None:
            self._origin_s += self._now() - self._paused_at
            self._paused_at = None

    def due_s(self, log_time_ns: int) -> float:
        """The monotonic time at which a message with this log time is due."""
        return self._origin_s + (log_time_ns - self.start_ns) * 1e-9 / self.rate

    def wait_s(self, log_time_ns: int) -> float:
        """Seconds until that message is due (inf while paused)."""
        if self._paused_at is not None:
            return float("inf")
        return self.due_s(log_time_ns) - self._now()

    def playback_time_ns(self) -> int:
        """The recorded time being played now (for the ``clock`` topic)."""
        now = self._paused_at if self._paused_at is not None else self._now()
        return self.start_ns + int((now - self._origin_s) * self.rate * 1e9)


def select(messages: Iterable[RecordedMessage], selection: TopicSelection, start_ns: int,
           latched: frozenset[str] = frozenset()) -> Iterator[RecordedMessage]:
    """Messages of the selected topics with log time >= start_ns.

    The last message before ``start_ns`` of each ``latched`` topic is not skipped but
    played first, at ``start_ns`` (a late start still gets the latched state).
    """
    held: dict[str, RecordedMessage] = {}
    for m in messages:
        if not selection.wants(m.topic):
            continue
        if m.log_time_ns < start_ns:
            if m.topic in latched:
                held[m.topic] = m
            continue
        for kept in held.values():
            yield RecordedMessage(kept.topic, kept.data, start_ns, kept.publish_time_ns)
        held.clear()
        yield m
    for kept in held.values():
        yield RecordedMessage(kept.topic, kept.data, start_ns, kept.publish_time_ns)

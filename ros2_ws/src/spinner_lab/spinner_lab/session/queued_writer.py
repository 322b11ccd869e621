"""A time-bounded queue in front of a SessionWriter, drained by one writer thread.

Callers (subscription callbacks) never block on disk. No message waits in the queue
longer than ``max_queue_s``: when the disk or the compressor cannot keep up, the writer
thread drops each message that has waited longer (it would reach the file too late; at
:meth:`close` everything queued is written), and
while the oldest queued message has waited longer (the writer is stuck), :meth:`QueuedWriter.submit`
drops the new one instead of buffering it; both drops are counted per topic.
``max_queue_bytes`` caps memory as well. The thread flushes at least every
``flush_interval_s``, so a SIGKILL loses at most about ``max_queue_s + flush_interval_s``
(plus the writing of one chunk) of what was received. A write error (a full disk)
stops the thread; ``error`` then says why and the file is left as it is, recoverable up
to its last complete chunk.
"""

from __future__ import annotations

import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass

from .metadata import TopicInfo
from .writer import SessionWriter

DROPPED_KEY = "spinner_lab.dropped_messages"
"""metadata.yaml custom_data key of the total drops; ``<key><topic>`` holds each topic's."""
_STOP = ("stop",)


def check_queue_bounds(max_queue_s: float, max_queue_bytes: int) -> None:
    """ValueError unless 0 < max_queue_s <= 10 (s) and max_queue_bytes > 0."""
    if not 0 < max_queue_s <= 10:
        raise ValueError(f"max_queue_s: must be in (0, 10], got {max_queue_s}")
    if max_queue_bytes <= 0:
        raise ValueError(f"max_queue_bytes: must be > 0, got {max_queue_bytes}")


@dataclass(frozen=True)
class WriterStats:
    """Counters of a QueuedWriter (messages, payload bytes, drops per topic) and its queue now."""

    messages_written: int
    bytes_written: int
    queued_bytes: int
    dropped: dict[str, int]
    error: str
    queued_s: float = 0.0
    """How long the oldest queued message has waited (s)."""
    peak_queued_bytes: int = 0


class QueuedWriter:
    """Thread-safe front of a :class:`SessionWriter` (which it owns and closes)."""

    def __init__(self, writer: SessionWriter, *, max_queue_s: float = 0.5, max_queue_bytes: int = 1 << 30,
                 clock: Callable[[], float] = time.monotonic,
                 on_written: Callable[[str, bytes], None] | None = None) -> None:
        """``on_written(topic, data)`` is called from the writer thread after each message it wrote."""
        check_queue_bounds(max_queue_s, max_queue_bytes)
        self.writer = writer
        self._max_queue_s = max_queue_s
        self._max_queue_bytes = max_queue_bytes
        self._clock = clock
        self._cond = threading.Condition()
        self._items: deque[tuple] = deque()  # (enqueue time, kind, ...) oldest first
        self._queued_bytes = self._peak_queued_bytes = 0
        self._dropped: Counter[str] = Counter()
        self._written = 0
        self._written_by_topic: Counter[str] = Counter()
        self._queued_msgs = 0
        self._on_written = on_written
        self._error = ""
        self._stopping = False
        self._thread = threading.Thread(target=self._run, name="session-writer", daemon=True)
        self._thread.start()

    def _put(self, *item) -> None:
        with self._cond:
            self._items.append((self._clock(), *item))
            self._cond.notify()

    def add_topic(self, topic: TopicInfo, schema_text: str | None = None) -> None:
        """Declare a topic (done in the writer thread, in order with the messages)."""
        self._put("topic", topic, schema_text)

    def add_session_record(self, name: str, data: dict[str, str]) -> None:
        self._put("record", name, data)

    def set_custom_data(self, key: str, value: str) -> None:
        self._put("custom", key, value)

    def submit(self, topic_name: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> bool:
        """Queue one message; False (and one drop counted) if the queue is full or writing failed."""
        size = len(data)
        now = self._clock()
        with self._cond:
            behind = bool(self._items) and now - self._items[0][0] > self._max_queue_s
            if self._error or self._stopping or behind or self._queued_bytes + size > self._max_queue_bytes:
                self._dropped[topic_name] += 1
                return False
            self._queued_bytes += size
            self._queued_msgs += 1
            self._peak_queued_bytes = max(self._peak_queued_bytes, self._queued_bytes)
            self._items.append((now, "msg", topic_name, data, log_time_ns, publish_time_ns))
            self._cond.notify()
        return True

    def count_drop(self, topic_name: str, count: int = 1) -> None:
        """Count messages lost before they reached the recorder (e.g. reported by DDS)."""
        with self._cond:
            self._dropped[topic_name] += count

    @property
    def error(self) -> str:
        return self._error

    def stats(self) -> WriterStats:
        with self._cond:
            return WriterStats(
                messages_written=self._written,
                bytes_written=self.writer.bytes_written,
                queued_bytes=self._queued_bytes,
                dropped=dict(self._dropped),
                error=self._error,
                queued_s=self._clock() - self._items[0][0] if self._items else 0.0,
                peak_queued_bytes=self._peak_queued_bytes,
            )

    def written_by_topic(self) -> tuple[dict[str, int], int]:
        """Messages written per topic, and how many messages wait in the queue."""
        with self._cond:
            return dict(self._written_by_topic), self._queued_msgs

    def close(self, timeout_s: float = 60.0) -> WriterStats:
        """Drain the queue, finish the session (metadata.yaml) unless writing failed."""
        with self._cond:
            self._stopping = True
            self._items.append((self._clock(), *_STOP))
            self._cond.notify()
        self._thread.join(timeout_s)
        return self.stats()

    def _next(self) -> tuple | None:
        """The oldest item, or None when none came within half a flush interval."""
        with self._cond:
            if not self._items:
                self._cond.wait(self.writer.flush_interval_s / 2)
            return self._items.popleft() if self._items else None

    def _run(self) -> None:
        w = self.writer
        try:
            while True:
                item = self._next()
                if item is None:
                    w.maybe_flush()
                    continue
                kind = item[1]
                if kind == "stop":
                    break
                if kind == "msg":
                    queued_at, _, topic_name, data, log_ns, pub_ns = item
                    with self._cond:  # when stopping, everything queued is written: nothing is late then
                        stale = not self._stopping and self._clock() - queued_at > self._max_queue_s
                    if not stale:
                        w.write(topic_name, data, log_ns, pub_ns)
                    with self._cond:
                        self._queued_bytes -= len(data)
                        self._queued_msgs -= 1
                        if stale:
                            self._dropped[topic_name] += 1
                        else:
                            self._written += 1
                            self._written_by_topic[topic_name] += 1
                    if not stale and self._on_written is not None:
                        self._on_written(topic_name, data)
                elif kind == "topic":
                    w.add_topic(item[2], item[3])
                elif kind == "record":
                    w.add_session_record(item[2], item[3])
                elif kind == "custom":
                    w.set_custom_data(item[2], item[3])
                w.maybe_flush()
            with self._cond:
                dropped = dict(self._dropped)
            w.set_custom_data(DROPPED_KEY, str(sum(dropped.values())))
            for topic_name, n in sorted(dropped.items()):
                w.set_custom_data(f"{DROPPED_KEY}{topic_name}", str(n))
            w.close()
        except Exception as exc:  # any failure must stop recording visibly
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            with self._cond:
                self._error = f"writing {w.bag_dir} failed: {reason}"
                self._stopping = True
                self._items.clear()
                self._queued_bytes = self._queued_msgs = 0
            w.abandon()

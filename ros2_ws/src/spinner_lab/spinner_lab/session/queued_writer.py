"""A bounded queue in front of a SessionWriter, drained by one writer thread.

Callers (subscription callbacks) never block on disk: :meth:`QueuedWriter.submit`
returns False and counts a drop when the queue holds more than ``max_queue_bytes``.
The thread flushes at least every ``flush_interval_s`` even when no message comes.
A write error (a full disk) stops the thread; ``error`` then says why and the file
is left as it is, recoverable up to its last complete chunk.
"""

from __future__ import annotations

import queue
import threading
from collections import Counter
from dataclasses import dataclass

from .metadata import TopicInfo
from .writer import SessionWriter

_STOP = object()


@dataclass(frozen=True)
class WriterStats:
    """Counters of a QueuedWriter (messages, payload bytes, drops per topic)."""

    messages_written: int
    bytes_written: int
    queued_bytes: int
    dropped: dict[str, int]
    error: str


class QueuedWriter:
    """Thread-safe front of a :class:`SessionWriter` (which it owns and closes)."""

    def __init__(self, writer: SessionWriter, *, max_queue_bytes: int = 1 << 29) -> None:
        if max_queue_bytes <= 0:
            raise ValueError(f"max_queue_bytes: must be > 0, got {max_queue_bytes}")
        self.writer = writer
        self._max_queue_bytes = max_queue_bytes
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._queued_bytes = 0
        self._dropped: Counter[str] = Counter()
        self._written = 0
        self._error = ""
        self._stopping = False
        self._thread = threading.Thread(target=self._run, name="session-writer", daemon=True)
        self._thread.start()

    def add_topic(self, topic: TopicInfo, schema_text: str | None = None) -> None:
        """Declare a topic (done in the writer thread, in order with the messages)."""
        self._queue.put(("topic", topic, schema_text))

    def add_session_record(self, name: str, data: dict[str, str]) -> None:
        self._queue.put(("record", name, data))

    def set_custom_data(self, key: str, value: str) -> None:
        self._queue.put(("custom", key, value))

    def submit(self, topic_name: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> bool:
        """Queue one message; False (and one drop counted) if the queue is full or writing failed."""
        size = len(data)
        with self._lock:
            if self._error or self._stopping or self._queued_bytes + size > self._max_queue_bytes:
                self._dropped[topic_name] += 1
                return False
            self._queued_bytes += size
        self._queue.put(("msg", topic_name, data, log_time_ns, publish_time_ns))
        return True

    def count_drop(self, topic_name: str, count: int = 1) -> None:
        """Count messages lost before they reached the recorder (e.g. reported by DDS)."""
        with self._lock:
            self._dropped[topic_name] += count

    @property
    def error(self) -> str:
        return self._error

    def stats(self) -> WriterStats:
        with self._lock:
            return WriterStats(
                messages_written=self._written,
                bytes_written=self.writer.bytes_written,
                queued_bytes=self._queued_bytes,
                dropped=dict(self._dropped),
                error=self._error,
            )

    def close(self, timeout_s: float = 60.0) -> WriterStats:
        """Drain the queue, finish the session (metadata.yaml) unless writing failed."""
        with self._lock:
            self._stopping = True
        self._queue.put(_STOP)
        self._thread.join(timeout_s)
        return self.stats()

    def _run(self) -> None:
        w = self.writer
        try:
            while True:
                try:
                    item = self._queue.get(timeout=w.flush_interval_s / 2)
                except queue.Empty:
                    w.maybe_flush()
                    continue
                if item is _STOP:
                    break
                kind = item[0]
                if kind == "msg":
                    _, topic_name, data, log_ns, pub_ns = item
                    w.write(topic_name, data, log_ns, pub_ns)
                    with self._lock:
                        self._queued_bytes -= len(data)
                        self._written += 1
                elif kind == "topic":
                    w.add_topic(item[1], item[2])
                elif kind == "record":
                    w.add_session_record(item[1], item[2])
                elif kind == "custom":
                    w.set_custom_data(item[1], item[2])
                w.maybe_flush()
            with self._lock:
                dropped = dict(self._dropped)
            w.set_custom_data("spinner_lab.dropped_messages", str(sum(dropped.values())))
            for topic_name, n in sorted(dropped.items()):
                w.set_custom_data(f"spinner_lab.dropped_messages{topic_name}", str(n))
            w.close()
        except Exception as exc:  # any failure must stop recording visibly
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            with self._lock:
                self._error = f"writing {w.bag_dir} failed: {reason}"
                self._stopping = True
            w.abandon()

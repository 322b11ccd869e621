"""Interrupted and damaged sessions: what survives, what recover makes of it, full disks."""

from __future__ import annotations

import argparse
import errno
import threading
import time

import pytest
from rosbags.rosbag2 import Reader as RosbagsReader
from session_fixtures import STRING, string_cdr, topic, write_session
from spinner_common.verbs import CliError
from spinner_lab.session import QueuedWriter, SessionReader, SessionWriter, recover, session_info
from spinner_lab.session_cli import InfoVerb, RecoverVerb


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _record_unfinished(bag, n_flushed: int, n_unflushed: int):
    """A session whose writer was 'killed': flushed messages on disk, the rest only in memory."""
    clock = FakeClock()
    w = SessionWriter(bag, flush_interval_s=0.5, clock=clock, custom_data={"operator": "ada"})
    w.add_topic(topic("/chatter", STRING))
    for i in range(n_flushed):
        clock.t += 0.1
        w.write("/chatter", string_cdr(f"m{i}"), 1000 + i, 999 + i)
    clock.t += 1.0
    w.maybe_flush()
    for i in range(n_flushed, n_flushed + n_unflushed):
        w.write("/chatter", string_cdr(f"m{i}"), 1000 + i, 999 + i)
    w.abandon()  # never finished: like SIGKILL, only flushed bytes reach the file (and the lock goes)
    return w


def test_a_killed_writer_leaves_every_flushed_message_readable(tmp_path):
    bag = tmp_path / "killed"
    _record_unfinished(bag, 25, 7)
    warnings = []
    reader = SessionReader(bag, on_warning=warnings.append)
    got = [m.data for m in reader.messages()]
    assert got == [string_cdr(f"m{i}") for i in range(25)]
    assert any("no metadata.yaml" in w for w in warnings)
    assert any("truncated" in w for w in warnings)


def test_truncated_file_yields_each_complete_chunk_then_warns(tmp_path):
    bag = tmp_path / "t"
    write_session(bag, n=40, chunk_size_bytes=2048)
    path = bag / "t_0.mcap"
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    reader = SessionReader(path)
    got = list(reader.messages())
    assert 0 < len(got) < 120
    assert any("truncated" in w for w in reader.warnings)


def test_corrupt_chunk_is_skipped_and_the_rest_is_read(tmp_path):
    bag = tmp_path / "c"
    written = write_session(bag, n=40, chunk_size_bytes=2048, compression="none")
    path = bag / "c_0.mcap"
    data = bytearray(path.read_bytes())
    marker = string_cdr("m20")
    pos = data.find(marker)
    data[pos + len(marker) - 2] ^= 0xFF  # flip a byte inside one chunk's data
    path.write_bytes(bytes(data))
    reader = SessionReader(path)
    got = [(m.topic, m.data) for m in reader.messages()]
    assert any("corrupt chunk" in w for w in reader.warnings)
    assert ("/chatter", marker) not in got
    assert len(written) - 60 < len(got) < len(written)
    assert got[-1] == (written[-1][0], written[-1][1])


def test_recover_makes_a_killed_session_valid_for_rosbags(tmp_path):
    bag = tmp_path / "killed"
    _record_unfinished(bag, 25, 7)
    result = recover(bag)
    assert result.rewritten == ["killed_0.mcap"]
    assert (bag / "metadata.yaml").exists() and (bag / "killed_0.mcap.damaged").exists()
    with RosbagsReader(bag) as reader:
        got = [bytes(raw) for _, _, raw in reader.messages()]
    assert got == [string_cdr(f"m{i}") for i in range(25)]
    assert result.metadata.custom_data["operator"] == "ada"
    assert SessionReader(bag).complete


def test_recover_leaves_intact_sessions_as_they_are(tmp_path):
    bag = tmp_path / "ok"
    write_session(bag, n=5)
    before = (bag / "ok_0.mcap").read_bytes()
    (bag / "metadata.yaml").unlink()
    result = recover(bag)
    assert result.rewritten == []
    assert (bag / "ok_0.mcap").read_bytes() == before
    assert result.metadata.message_count == 15


class DiskFullAfter:
    """A real file that fails with ENOSPC once ``limit`` bytes are written."""

    def __init__(self, path, limit: int) -> None:
        self._f = open(path, "wb")
        self._left = limit

    def write(self, b) -> int:
        if len(b) > self._left:
            self._f.write(bytes(b[: self._left]))
            self._f.flush()
            self._left = 0
            raise OSError(errno.ENOSPC, "No space left on device")
        self._left -= len(b)
        return self._f.write(b)

    def tell(self) -> int:
        return self._f.tell()

    def flush(self) -> None:
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def test_full_disk_stops_the_writer_with_a_clear_error_and_a_recoverable_file(tmp_path):
    bag = tmp_path / "full"
    session = SessionWriter(bag, flush_interval_s=0.05, chunk_size_bytes=1024,
                            opener=lambda p: DiskFullAfter(p, 20_000))
    q = QueuedWriter(session)
    q.add_topic(topic("/chatter", STRING))
    accepted = 0
    for i in range(3000):
        accepted += q.submit("/chatter", string_cdr(f"message number {i}" * 4), 1000 + i, 1000 + i)
        if i % 100 == 0:
            time.sleep(0.01)
    stats = q.close()
    assert "No space left on device" in stats.error
    assert sum(stats.dropped.values()) > 0 and accepted < 3000
    assert not (bag / "metadata.yaml").exists()
    result = recover(bag)
    assert 0 < result.metadata.message_count <= accepted


def test_queued_writer_counts_a_drop_when_the_queue_is_full(tmp_path):
    q = QueuedWriter(SessionWriter(tmp_path / "q"), max_queue_bytes=100)
    q.add_topic(topic("/chatter", STRING))
    assert not q.submit("/chatter", b"\0" * 200, 1, 1)
    assert q.submit("/chatter", string_cdr("ok"), 2, 2)
    stats = q.close()
    assert stats.dropped == {"/chatter": 1} and stats.messages_written == 1
    meta = SessionReader(tmp_path / "q").bag_metadata
    assert meta.custom_data["spinner_lab.dropped_messages"] == "1"


def test_info_verb_reports_a_truncated_session_and_what_it_holds(tmp_path, capsys):
    bag = tmp_path / "killed"
    _record_unfinished(bag, 10, 3)
    parser = argparse.ArgumentParser()
    InfoVerb().add_arguments(parser)
    assert InfoVerb().main(parser.parse_args([str(bag)])) == 0
    out = capsys.readouterr().out
    assert "/chatter" in out and "count=10" in out and "INCOMPLETE" in out and "WARNING" in out


def test_info_and_recover_verbs_refuse_a_missing_session_clearly(tmp_path):
    for verb in (InfoVerb(), RecoverVerb()):
        parser = argparse.ArgumentParser()
        verb.add_arguments(parser)
        with pytest.raises(CliError, match="nope"):
            verb.main(parser.parse_args([str(tmp_path / "nope")]))


def test_info_reads_a_non_mcap_file_with_a_clear_warning(tmp_path):
    bad = tmp_path / "junk.mcap"
    bad.write_bytes(b"this is not an mcap file at all")
    info = session_info(bad)
    assert info.message_count == 0 and any("not an MCAP file" in w for w in info.warnings)


def _wait_drained(q: QueuedWriter) -> None:
    deadline = time.monotonic() + 10
    while q.stats().queued_bytes and time.monotonic() < deadline:
        time.sleep(0.01)


class StalledDisk:
    """A real file whose writes block until ``release`` (a disk that has stopped keeping up)."""

    def __init__(self, path) -> None:
        self._f = open(path, "wb")
        self.stalled = threading.Event()
        self._go = threading.Event()
        self._go.set()

    def stall(self) -> None:
        self._go.clear()

    def release(self) -> None:
        self._go.set()

    def write(self, b) -> int:
        if not self._go.is_set():
            self.stalled.set()
            self._go.wait(30)
        return self._f.write(b)

    def flush(self) -> None:
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def test_a_stalled_writer_drops_per_topic_once_its_queue_holds_max_queue_s_of_data(tmp_path):
    disks = []
    session = SessionWriter(tmp_path / "slow", chunk_size_bytes=1024,
                            opener=lambda p: disks.append(StalledDisk(p)) or disks[-1])
    clock = FakeClock()
    q = QueuedWriter(session, max_queue_s=0.5, clock=clock)
    q.add_topic(topic("/camera", STRING))
    q.add_topic(topic("/chatter", STRING))
    frame = string_cdr("f" * 4000)  # one frame fills a chunk: its write reaches the (stalled) disk
    disks[0].stall()
    assert q.submit("/camera", frame, 0, 0)
    assert disks[0].stalled.wait(10)  # the writer thread is now stuck in the disk
    accepted = {"/camera": [], "/chatter": []}
    for k in range(100):  # 10 s of data at 10 Hz per topic while the disk is stuck
        clock.t = 0.1 * (k + 1)
        for name, data in (("/camera", frame), ("/chatter", string_cdr(f"m{k}"))):
            if q.submit(name, data, k + 1, k + 1):
                accepted[name].append(k)
    stats = q.stats()
    assert accepted == {"/camera": [0, 1, 2, 3, 4], "/chatter": [0, 1, 2, 3, 4]}  # 0.1 .. 0.5 s after the first
    assert stats.dropped == {"/camera": 95, "/chatter": 95}
    # the frame being written plus 0.5 s of both topics, not 10 s of frames
    assert stats.peak_queued_bytes == 6 * len(frame) + 5 * len(string_cdr("m0"))
    assert stats.queued_s == pytest.approx(9.9)
    disks[0].release()  # what waited 9.5 s and more would reach the file too late: dropped, not written
    _wait_drained(q)
    stats = q.close()
    assert stats.messages_written == 1 and not stats.error
    custom = SessionReader(tmp_path / "slow").bag_metadata.custom_data
    assert custom["spinner_lab.dropped_messages"] == "200"
    assert custom["spinner_lab.dropped_messages/camera"] == custom["spinner_lab.dropped_messages/chatter"] == "100"


def test_the_writer_writes_what_waited_up_to_max_queue_s_and_drops_what_waited_longer(tmp_path):
    disks = []
    session = SessionWriter(tmp_path / "late", chunk_size_bytes=1024,
                            opener=lambda p: disks.append(StalledDisk(p)) or disks[-1])
    clock = FakeClock()
    q = QueuedWriter(session, max_queue_s=0.5, clock=clock)
    q.add_topic(topic("/camera", STRING))
    q.add_topic(topic("/chatter", STRING))
    disks[0].stall()
    assert q.submit("/camera", string_cdr("f" * 4000), 0, 0)
    assert disks[0].stalled.wait(10)  # the writer thread is stuck writing the frame
    clock.t = 0.1
    assert q.submit("/chatter", string_cdr("m0"), 1, 1)
    clock.t = 0.2
    assert q.submit("/chatter", string_cdr("m1"), 2, 2)
    clock.t = 0.65  # m0 has waited 0.55 s, m1 0.45 s
    disks[0].release()
    _wait_drained(q)
    stats = q.close()
    assert stats.dropped == {"/chatter": 1} and stats.messages_written == 2
    assert [m.data for m in SessionReader(tmp_path / "late").messages({"/chatter"})] == [string_cdr("m1")]

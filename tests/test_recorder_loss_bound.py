"""A real recorder whose compressor cannot keep up: it drops (counted per topic) instead of buffering,
a SIGKILL loses at most about a second of what it had received, and its lock keeps `recover` off
the live session and lets it take the dead one."""

from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from probe import Probe
from rosbags.rosbag2 import Reader as RosbagsReader
from rosproc import PROCS, start_python, stop
from spinner_common.verbs import run_verb
from spinner_lab.session import SessionLockedError, SessionReader, recover
from spinner_lab.session_cli import RecoverVerb

pytestmark = [pytest.mark.integration, pytest.mark.alone]

SPINNER_LAB = Path(__file__).resolve().parents[1] / "ros2_ws" / "src" / "spinner_lab"
ENV = {"PYTHONPATH": os.pathsep.join([str(SPINNER_LAB), os.environ.get("PYTHONPATH", "")])}
# 34 MiB/s of smooth frames, a chunk each; zstd level 13 compresses them at ~20 MiB per CPU-second (40 ms a
# frame, a few times that on a loaded machine). Few messages per second, so the receiving side keeps up under load.
# What a SIGKILL loses is the queue wait (--max-queue-s) plus up to two chunk writes (the one under way and the
# one before it); with this deliberately slow compressor those can take ~0.5 s on a loaded machine, hence a
# 0.3 s queue for the ~1 s bound (at the default zstd level 1 a chunk takes milliseconds and the default 0.5 s
# queue keeps it). On a machine loaded far beyond its cores the compression of each frame takes long enough in
# wall time to break the 1 s; rerun it alone there.
WIDTH, HEIGHT, FPS, CHATTER_HZ, NOISE = 1024, 768, 45, 20, 0
FRAME_BYTES = WIDTH * HEIGHT


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def _counter(message) -> int:
    return int(bytes(message.data)[8:].rstrip(b"\0").decode()[1:])


def test_a_slow_compressor_drops_per_topic_and_a_sigkill_loses_at_most_a_second(tmp_path, capsys):
    bag = tmp_path / "slow"
    recorder = subprocess.Popen(
        [sys.executable, "-m", "spinner_lab.recorder", "--out", str(bag), "--zstd-level", "13", "--max-queue-s", "0.3",
         "--topics", "/camera/image_raw", "/chatter", "--discovery-period-s", "0.2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, **ENV})
    publisher = start_python(PROCS / "publish_frames.py", str(WIDTH), str(HEIGHT), str(FPS), "14", str(CHATTER_HZ),
                             str(NOISE), env=ENV)
    probe = Probe("loss_probe")
    probe.listen(DiagnosticArray, "/diagnostics")
    try:
        assert publisher.stdout.readline().strip() == "publishing", publisher.communicate()[1]
        time.sleep(2.5)  # frames flow and the writer has fallen behind
        rss = [_rss_mb(recorder.pid)]
        with pytest.raises(SessionLockedError, match=f"still being recorded by pid {recorder.pid}"):
            recover(bag)
        assert run_verb(RecoverVerb, [str(bag)]) == 2
        assert f"kill -INT {recorder.pid}" in capsys.readouterr().err
        for _ in range(8):
            probe.spin_for(0.5)
            rss.append(_rss_mb(recorder.pid))
        assert recorder.poll() is None, recorder.communicate()[1]
        kill_ns = time.time_ns()
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=10)
        pub_out, pub_err = publisher.communicate(timeout=60)
        assert publisher.returncode == 0, pub_err
    finally:
        probe.close()
        stop(publisher)
        stop(recorder)
    published = json.loads(pub_out.strip().splitlines()[-1])
    assert published["t_last_ns"] > kill_ns  # the publisher outlived the recorder
    result = recover(bag)  # the dead recorder's lock no longer stands in the way
    assert result.rewritten == ["slow_0.mcap"]
    assert any("no longer running; lock removed" in w for w in result.warnings)
    messages = list(SessionReader(bag).messages())
    with RosbagsReader(bag) as reader:
        assert reader.message_count == len(messages)
    last_ns = max(m.log_time_ns for m in messages)
    assert kill_ns - last_ns <= 1_000_000_000, f"lost the last {(kill_ns - last_ns) / 1e9:.2f} s before the kill"
    # the writer really was behind: the recorder dropped, per topic, and said so on diagnostics
    statuses = [st for m in probe.msgs["/diagnostics"] for st in m.status if "recorder" in st.name]
    values = {kv.key: kv.value for kv in statuses[-1].values}
    assert statuses[-1].level == DiagnosticStatus.WARN and "dropped" in statuses[-1].message
    assert int(values["dropped/camera/image_raw"]) > 0 and int(values["dropped/chatter"]) > 0, values
    assert int(values["dropped_messages"]) == sum(int(v) for k, v in values.items() if k.startswith("dropped/"))
    chatter = [_counter(m) for m in messages if m.topic == "/chatter"]
    assert any(b > a + 1 for a, b in itertools.pairwise(chatter))  # gaps where it dropped
    # its queue held about 0.3 s of frames, not the backlog: memory stayed flat while it dropped
    frames_per_queue = 2 * 0.3 * FPS * 1.5  # twice the queue's 0.3 s (frames in flight, bursts), +50 %
    assert int(values["peak_queued_bytes"]) <= frames_per_queue * (FRAME_BYTES + 100) + 100_000, values
    assert max(rss) - rss[0] < frames_per_queue * FRAME_BYTES / 2**20, rss

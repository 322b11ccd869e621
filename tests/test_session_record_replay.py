"""Recorder and player over real DDS: byte-identical recording, crash recovery, replay timing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosproc import PROCS, start_python, stop
from spinner_lab.session import QosProfile, SessionReader, SessionWriter, TopicInfo, recover, type_hash

pytestmark = [pytest.mark.integration, pytest.mark.alone]

SPINNER_LAB = Path(__file__).resolve().parents[1] / "ros2_ws" / "src" / "spinner_lab"
ENV = {"PYTHONPATH": os.pathsep.join([str(SPINNER_LAB), os.environ.get("PYTHONPATH", "")])}
TOPICS = ["/chatter", "/camera/image_raw", "/accel", "/latched"]


def start_module(module: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", module, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, **ENV})


def _json_line(out: str) -> dict:
    return json.loads(out.strip().splitlines()[-1])


def test_recording_is_byte_identical_and_opens_in_rosbags_and_mcap(tmp_path):
    bag = tmp_path / "rec"
    recorder = start_module("spinner_lab.recorder", "--out", str(bag), "--topics", *TOPICS,
                            "--discovery-period-s", "0.2")
    witness = start_python(PROCS / "raw_witness.py", "7.0", env=ENV)
    publisher = start_python(PROCS / "publish_std_topics.py", "2", "50", "2.0", env=ENV)
    try:
        pub_out, pub_err = publisher.communicate(timeout=40)
        assert publisher.returncode == 0, pub_err
        assert publisher.returncode == 0, pub_err
        witness_out, witness_err = witness.communicate(timeout=40)
        assert witness.returncode == 0, witness_err
        recorder.send_signal(signal.SIGTERM)  # finishes the session cleanly
        _, rec_err = recorder.communicate(timeout=30)
    finally:
        stop(recorder)
    assert recorder.returncode == 0, rec_err
    assert (bag / "metadata.yaml").exists()
    sent = _json_line(pub_out)["sent"]
    seen = _json_line(witness_out)
    with RosbagsReader(bag) as reader:
        recorded: dict[str, list[str]] = {t: [] for t in TOPICS}
        for conn, _, raw in reader.messages():
            recorded[conn.topic].append(bytes(raw).hex())
    assert len(recorded["/chatter"]) == sent and len(recorded["/accel"]) == sent
    assert len(recorded["/camera/image_raw"]) >= 0.9 * sent  # best effort
    for name in TOPICS:
        assert recorded[name] == seen[name], name  # the same bytes DDS delivered to another subscriber
    with RosbagsReader(bag / "rec_0.mcap") as reader:
        assert reader.message_count == sum(len(v) for v in recorded.values())
    typestore = get_typestore(Stores.EMPTY)
    with open(bag / "rec_0.mcap", "rb") as f:
        mcap = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema in mcap.get_summary().schemas.values():
            typestore.register(get_types_from_msg(schema.data.decode(), schema.name))
        decoded = [(c.topic, m) for _, c, _, m in mcap.iter_decoded_messages()]
    assert [m.data for t, m in decoded if t == "/chatter"] == [f"m{i}" for i in range(sent)]
    first = next(m for t, m in decoded if t == "/accel")
    assert np.allclose(first.data, np.sin(np.arange(200) * 0.01))
    assert [m.data for t, m in decoded if t == "/latched"] == ["run description"]
    latched = SessionReader(bag).topics()["/latched"]
    assert latched.offered_qos_profiles[0].durability == "transient_local"


def _messages_on_disk(bag: Path) -> int:
    """Messages readable from a session being written (0 before its first flush)."""
    try:
        return sum(SessionReader(bag).message_counts().values())
    except (FileNotFoundError, ValueError):
        return 0


def test_sigkill_loses_at_most_the_last_second_and_recover_repairs(tmp_path):
    bag = tmp_path / "killed"
    recorder = start_module("spinner_lab.recorder", "--out", str(bag), "--topics", "/chatter",
                            "--discovery-period-s", "0.2", "--flush-interval-s", "0.5")
    publisher = start_python(PROCS / "publish_std_topics.py", "1", "100", "5.0", "chatter", env=ENV)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and _messages_on_disk(bag) < 100:  # a second of chatter is on disk
            time.sleep(0.2)
        time.sleep(1.0)
        kill_ns = time.time_ns()
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=10)
        pub_out, pub_err = publisher.communicate(timeout=40)
        assert publisher.returncode == 0, pub_err
    finally:
        stop(publisher)
        stop(recorder)
    published = _json_line(pub_out)
    assert published["t_first_ns"] < kill_ns - 1_000_000_000 < kill_ns < published["t_last_ns"], published
    assert not (bag / "metadata.yaml").exists()
    result = recover(bag)
    assert result.rewritten == ["killed_0.mcap"]
    with RosbagsReader(bag) as reader:
        got = [(t, bytes(raw)) for _, t, raw in reader.messages()]
    messages = list(SessionReader(bag).messages())
    indices = [int(bytes(m.data)[8:].rstrip(b"\0").decode()[1:]) for m in messages]
    assert len(got) == len(messages) > 50
    assert indices == list(range(indices[0], indices[0] + len(indices)))  # nothing missing in between
    last_publish_ns = max(m.publish_time_ns for m in messages)
    assert kill_ns - last_publish_ns <= 1_000_000_000


def _write_session(bag: Path, n: int, period_ns: int) -> None:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    t0 = time.time_ns()
    with SessionWriter(bag) as w:
        latched_qos = QosProfile(depth=1, durability="transient_local")
        w.add_topic(TopicInfo("/latched", "std_msgs/msg/String", (latched_qos,), type_hash("std_msgs/msg/String")))
        w.add_topic(TopicInfo("/chatter", "std_msgs/msg/String", (QosProfile(),), type_hash("std_msgs/msg/String")))
        w.write("/latched", serialize_message(String(data="latched")), t0, t0)
        for i in range(n):
            w.write("/chatter", serialize_message(String(data=f"m{i}")), t0 + i * period_ns, t0 + i * period_ns)


def test_replay_keeps_recorded_timing_at_rate_and_latches(tmp_path):
    bag = tmp_path / "play"
    _write_session(bag, n=30, period_ns=100_000_000)
    listener = start_python(PROCS / "timed_listener.py", "7.0", env=ENV)
    time.sleep(1.0)
    player = start_module("spinner_lab.player", str(bag), "--rate", "2", "--delay-s", "0.5",
                          "--wait-for-subscribers", "10")
    try:
        out, err = listener.communicate(timeout=40)
        assert listener.returncode == 0, err
        _, player_err = player.communicate(timeout=40)
    finally:
        stop(player)
    assert player.returncode == 0, player_err
    report = _json_line(out)
    data = [d for _, d in report["chatter"]]
    assert data == [f"m{i}" for i in range(30)]
    times = np.array([t for t, _ in report["chatter"]])
    assert np.median(np.diff(times)) == pytest.approx(0.05, abs=0.01)
    assert times[-1] - times[0] == pytest.approx(29 * 0.05, abs=0.1)
    assert report["latched"] == ["latched"] and report["latched_durability"] == "TRANSIENT_LOCAL"


def test_replay_pauses_and_resumes_on_service_calls(tmp_path):
    bag = tmp_path / "pause"
    _write_session(bag, n=20, period_ns=50_000_000)
    listener = start_python(PROCS / "timed_listener.py", "7.0", "5", env=ENV)
    time.sleep(1.0)
    player = start_module("spinner_lab.player", str(bag), "--delay-s", "0.5", "--wait-for-subscribers", "10")
    try:
        out, err = listener.communicate(timeout=40)
        player.communicate(timeout=40)
        assert listener.returncode == 0, err
    finally:
        stop(player)
    report = _json_line(out)
    assert report["paused"] and [d for _, d in report["chatter"]] == [f"m{i}" for i in range(20)]
    gaps = np.diff([t for t, _ in report["chatter"]])
    assert gaps.max() > 0.8  # the one-second pause
    assert np.sum(gaps > 0.5) == 1


def test_replay_of_a_truncated_session_warns_and_plays_what_is_readable(tmp_path):
    bag = tmp_path / "cut"
    _write_session(bag, n=400, period_ns=1_000_000)
    path = bag / "cut_0.mcap"
    (bag / "metadata.yaml").unlink()
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * 0.7)])
    readable = sum(1 for _ in SessionReader(bag).messages())
    player = start_module("spinner_lab.player", str(bag), "--delay-s", "0", "--rate", "10")
    _, err = player.communicate(timeout=40)
    assert player.returncode == 0, err
    assert "truncated" in err and f"published {readable} messages" in err


def test_record_verb_with_sim_time_logs_sim_time_and_reports_diagnostics(tmp_path):
    bag = tmp_path / "sim"
    publisher = start_python(PROCS / "publish_sim_clock.py", "6.0", env=ENV)
    code = ("import argparse, sys\n"
            "from spinner_lab.session_cli import RecordVerb\n"
            "p = argparse.ArgumentParser(); RecordVerb().add_arguments(p)\n"
            "sys.exit(RecordVerb().main(p.parse_args(sys.argv[1:])))\n")
    verb = subprocess.run([sys.executable, "-c", code, "--out", str(bag), "--use-sim-time", "--duration-s", "3.5",
                           "--discovery-period-s", "0.2"], capture_output=True, text=True, timeout=60,
                          env={**os.environ, **ENV})
    stop(publisher)
    assert verb.returncode == 0, verb.stderr
    assert verb.stdout.strip().splitlines()[-1] == str(bag)
    reader = SessionReader(bag)
    assert reader.complete
    chatter = [m for m in reader.messages({"/chatter"})]
    assert len(chatter) > 10
    # log time is the recorder's sim clock (1000 s + 10 x wall), publish time the wall-clock source stamp
    assert all(1000e9 < m.log_time_ns < 1100e9 for m in chatter)
    assert all(m.publish_time_ns > 1.6e18 for m in chatter)
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    statuses = [s for m in reader.messages({"/diagnostics"})
                for s in deserialize_message(m.data, DiagnosticArray).status if "recorder" in s.name]
    assert statuses and {"dropped_messages", "messages_written"} <= {kv.key for kv in statuses[-1].values}


def test_replay_loops_and_publishes_the_playback_clock(tmp_path):
    bag = tmp_path / "loop"
    _write_session(bag, n=5, period_ns=100_000_000)
    start_ns = SessionReader(bag).time_range_ns()[0]
    listener = start_python(PROCS / "timed_listener.py", "6.0", env=ENV)
    time.sleep(1.0)
    player = start_module("spinner_lab.player", str(bag), "--loop", "--clock", "50", "--delay-s", "0.5",
                          "--wait-for-subscribers", "10")
    try:
        out, err = listener.communicate(timeout=40)
        assert listener.returncode == 0, err
    finally:
        stop(player)
    report = _json_line(out)
    data = [d for _, d in report["chatter"]]
    assert len(data) >= 10 and data[:10] == [f"m{i}" for i in range(5)] * 2
    clock = np.array(report["clock_ns"])
    assert len(clock) > 20 and np.all((clock >= start_ns) & (clock <= start_ns + 600_000_000))

"""The live view of a simulated run: `spinner-lab run` with `view:` on, watched by a protocol client.

One recorded run (every node its own process, real DDS) serves every check: a WebSocket client
written against the protocol (tests/foxglove_client.py, subprotocol foxglove.sdk.v1) lists the
channels, subscribes, decodes the CDR payloads with the advertised schemas and compares them with
a direct ROS subscriber; it sets the shaker's set point (accepted, and refused out of range) and
calls shaker/stop. Afterwards the recording (read with rosbags) holds the sync monitor's states,
which agree with `analyze` of the same session, and no message was dropped.
"""

from __future__ import annotations

import asyncio
import math
import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from foxglove_client import FoxgloveClient
from probe import Probe
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from spinner_common.node_utils import stamp_to_ns
from spinner_lab.run_config import default_run_path
from std_srvs.srv import Trigger

from spinner_interfaces.msg import SpinnerStateArray

pytestmark = [pytest.mark.integration, pytest.mark.slow]
MSG_DIR = Path(__file__).resolve().parents[1] / "spinner_interfaces" / "msg"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _decoder(channel: dict):
    """A CDR decoder built from the channel's advertised ros2msg schema only."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(channel["schema"], channel["schemaName"]))
    return lambda data: store.deserialize_cdr(data, channel["schemaName"])


async def _watch(url: str) -> dict:
    """Everything the client sees and does during the run."""
    out: dict = {}
    deadline = time.monotonic() + 90
    while True:
        try:
            client = await FoxgloveClient(url).__aenter__()
            break
        except OSError:
            assert time.monotonic() < deadline, f"no view server at {url}"
            await asyncio.sleep(0.5)
    try:
        c = client
        wanted = ("/spinners/state", "/sync/state", "/camera/view/compressed", "/camera/view/detections")
        assert await c.pump(lambda r: all(c.channel(t) for t in wanted), 60), sorted(
            ch["topic"] for ch in c.received.channels.values())
        out["server_info"] = c.received.server_info
        subs = {t: await c.subscribe(c.channel(t)["id"]) for t in wanted}
        await c.pump(lambda r: len(c.messages_of(subs["/spinners/state"])) >= 15
                     and c.messages_of(subs["/camera/view/compressed"]), 30)
        await c.set_parameters({"shaker/gamma_g": 9.0}, "too-high")
        await c.pump(lambda r: any(p.get("id") == "too-high" for p in r.parameter_values) and r.statuses, 10)
        await c.set_parameters({"shaker/gamma_g": 1.3}, "ok")
        await c.pump(lambda r: any(p.get("id") == "ok" for p in r.parameter_values), 10)
        await c.pump(timeout_s=2.0)
        stop = c.received.services["/shaker/stop"]
        await c.call_service(stop["id"], 7, b"\x00\x01\x00\x00\x00")  # CDR header + empty Trigger request
        await c.pump(lambda r: r.service_responses or r.service_failures, 10)
        out["received"] = c.received
        out["channels"] = {ch["topic"]: ch for ch in c.received.channels.values()}
        out["subs"] = subs
        return out
    finally:
        await client.__aexit__()


@pytest.fixture(scope="module")
def live(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("live")
    port = _free_port()
    cfg = yaml.safe_load(default_run_path().read_text())
    cfg.update(duration_s=60.0, view={"enabled": True, "host": "127.0.0.1", "port": port},
               ros={"domain_id": int(os.environ["ROS_DOMAIN_ID"])})  # the test's direct subscriber sees the run
    (tmp / "run.yaml").write_text(yaml.safe_dump(cfg))
    session = tmp / "session"
    probe = Probe("test_live_view_probe")
    probe.listen(SpinnerStateArray, "spinners/state", 100)
    stop = threading.Event()
    lock = threading.Lock()

    def spin() -> None:
        while not stop.is_set():
            with lock:
                probe.spin_for(0.05)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    run = subprocess.Popen(["spinner-lab", "run", str(tmp / "run.yaml"), "--out", str(session)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        seen = asyncio.run(_watch(f"ws://127.0.0.1:{port}"))
        stdout, stderr = run.communicate(timeout=240)
    finally:
        if run.poll() is None:  # the run stops its nodes cleanly on SIGINT; the group is killed only if it hangs
            run.send_signal(signal.SIGINT)
            try:
                run.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(run.pid, signal.SIGKILL)
                run.communicate()
        stop.set()
        thread.join(5)
        probe.close()
    assert run.returncode == 0, stderr[-3000:]
    return {"seen": seen, "ros": probe.msgs, "stdout": stdout, "session": session, "port": port}


def test_run_prints_the_view_url_and_the_session_last(live):
    lines = live["stdout"].strip().splitlines()
    assert any(f"ws://127.0.0.1:{live['port']}" in line for line in lines)
    assert lines[-1] == str(live["session"])


def test_client_lists_the_runs_topics_and_decodes_the_values_the_graph_published(live):
    seen = live["seen"]
    channels = seen["channels"]
    for topic in ("/spinners/state", "/shaker/state", "/shaker/accel", "/sim/ground_truth", "/sync/state", "/clock"):
        assert channels[topic]["encoding"] == "cdr" and channels[topic]["schemaEncoding"] == "ros2msg", topic
    assert "/camera/image_raw" not in channels  # offered as JPEG instead
    assert channels["/camera/view/compressed"]["schemaName"] == "sensor_msgs/msg/CompressedImage"
    decode = _decoder(channels["/spinners/state"])
    got = {}
    for _t, data in _messages(seen, "/spinners/state"):
        msg = decode(data)
        got[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = [
            (s.id, s.theta_rad, s.omega_rad_s, s.status) for s in msg.spinners]
    direct = {stamp_to_ns(m.header.stamp): [(s.id, s.theta_rad, s.omega_rad_s, s.status) for s in m.spinners]
              for m in live["ros"]["spinners/state"]}
    common = set(got) & set(direct)
    assert len(common) >= 10, (len(got), len(direct))
    assert [got[k] for k in sorted(common)] == [direct[k] for k in sorted(common)]  # bit-identical values
    jpeg = _messages(seen, "/camera/view/compressed")[0][1]
    image_msg = _decoder(channels["/camera/view/compressed"])(jpeg)
    assert image_msg.format == "jpeg"
    image = cv2.imdecode(np.asarray(image_msg.data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    assert image.shape == (240, 576)
    assert _messages(seen, "/camera/view/detections")
    assert channels["/camera/view/detections"]["schemaEncoding"] == "protobuf"
    times = seen["received"].times_ns  # the run's simulated time: from its start, ahead of the measured frames
    assert times and times == sorted(times) and min(direct) - 5e9 < times[0] and times[-1] < max(direct) + 30e9


def _messages(seen: dict, topic: str) -> list[tuple[int, bytes]]:
    sub = seen["subs"][topic]
    return [(t, d) for s, t, d in seen["received"].messages if s == sub]


def _recorded_targets(session: Path) -> list[float]:
    """gamma_target_g of every recorded shaker/state, read with rosbags."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg((MSG_DIR / "ShakerState.msg").read_text(), "spinner_interfaces/msg/ShakerState"))
    with AnyReader([session / "bag"], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic == "/shaker/state"]
        return [reader.deserialize(raw, c.msgtype).gamma_target_g for c, _t, raw in reader.messages(connections=conns)]


def test_out_of_range_set_point_is_refused_with_the_shakers_reason(live):
    r = live["seen"]["received"]
    refusal = [s for s in r.statuses if s["level"] == 2]
    assert refusal and "ceiling" in refusal[0]["message"], r.statuses
    values = next(p for p in r.parameter_values if p.get("id") == "too-high")["parameters"]
    assert next(v["value"] for v in values if v["name"] == "shaker/gamma_g") != 9.0
    assert all(g < 9.0 for g in _recorded_targets(live["session"]))


def test_setting_the_set_point_parameter_changes_shaker_state(live):
    r = live["seen"]["received"]
    values = next(p for p in r.parameter_values if p.get("id") == "ok")["parameters"]
    assert next(v["value"] for v in values if v["name"] == "shaker/gamma_g") == pytest.approx(1.3)
    targets = _recorded_targets(live["session"])
    assert targets[0] == pytest.approx(1.6) and 1.3 in [round(t, 9) for t in targets]


def test_stop_service_answers_through_the_view(live):
    r = live["seen"]["received"]
    assert not r.service_failures and r.service_responses
    call_id, payload = r.service_responses[0]
    response = r.services["/shaker/stop"]["response"]
    assert response["schemaName"] == "std_srvs/srv/Trigger_Response" and response["encoding"] == "cdr"
    answer = deserialize_message(payload, Trigger.Response)
    assert call_id == 7 and answer.success


def test_recording_has_no_drops_and_the_sync_monitor_agrees_with_analyze(live):
    session = live["session"]
    meta = yaml.safe_load((session / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"]["spinner_lab.dropped_messages"] == "0"
    assert not any(t["topic_metadata"]["name"].startswith("/camera/view") for t in meta["topics_with_message_count"])
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg((MSG_DIR / "SyncState.msg").read_text(), "spinner_interfaces/msg/SyncState"))
    with AnyReader([session / "bag"], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic == "/sync/state"]
        states = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages(connections=conns)]
    summary = yaml.safe_load((session / "analysis" / "summary.yaml").read_text())["pairs"][0]
    last = states[-1]
    assert last.mode_name == summary["mode"]
    assert last.sample_count == summary["n_samples"] == len(states)  # every usable frame, none missed
    assert last.window_samples == summary["window_samples"]
    for key in ("mean_phase_rad", "drift_rate_rad_s", "mean_speed_rad_s"):
        expected = summary[key]
        value = getattr(last, key)
        assert (expected is None and math.isnan(value)) or abs(value - expected) <= 1e-9, key
    phase = np.genfromtxt(session / "analysis" / "phase.csv", delimiter=",", names=True)
    assert np.max(np.abs(np.array([s.phi_rad for s in states]) - phase["phi_rad"])) <= 1e-9
    same_window = [k for k, s in enumerate(states) if s.window_samples == summary["window_samples"]]
    assert same_window
    smooth = np.array([states[k].phi_mean_rad for k in same_window])
    assert np.max(np.abs(smooth - phase["phi_smooth_rad"][same_window])) <= 1e-9

"""`spinner-lab run`: a whole recorded simulated lab run, and its replay into the tracker.

(A dying node, signals and the other ways a run can end: tests/test_chaos_*.py.)

Every node is its own process over real DDS; the recording is read back with rosbags, an
independent reader.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from probe import Probe
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosproc import start_node, stop
from spinner_common.node_utils import stamp_to_ns

from spinner_interfaces.msg import SpinnerStateArray

pytestmark = [pytest.mark.integration, pytest.mark.slow]

MSG_DIR = Path(__file__).resolve().parents[1] / "spinner_interfaces" / "msg"


def _spinner_lab(*args: str) -> subprocess.Popen:
    return subprocess.Popen(["spinner-lab", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _typestore():
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in ("SpinnerState", "SpinnerStateArray", "ShakerState", "AccelBlock"):
        types.update(get_types_from_msg((MSG_DIR / f"{name}.msg").read_text(), f"spinner_interfaces/msg/{name}"))
    store.register(types)
    return store


def _recorded_states(bag: Path) -> dict[int, list[float]]:
    """{header stamp ns: [theta_rad per spinner]} of spinners/state, read with rosbags."""
    out = {}
    with AnyReader([bag], default_typestore=_typestore()) as reader:
        conns = [c for c in reader.connections if c.topic == "/spinners/state"]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            out[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = [s.theta_rad for s in msg.spinners]
    return out


@pytest.fixture(scope="module")
def session(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "session"
    proc = _spinner_lab("run", "--duration-s", "20", "--out", str(out))
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr[-3000:]
    assert stdout.strip().splitlines()[-1] == str(out)  # the last line printed is the session directory
    return out


def test_run_records_every_topic_with_the_run_description_and_analyses_it(session):
    bag = session / "bag"
    assert (bag / "metadata.yaml").is_file() and (bag / "bag_0.mcap").is_file()
    with AnyReader([bag], default_typestore=_typestore()) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    for topic in ("/shaker/state", "/shaker/accel", "/camera/image_raw/compressed", "/camera/camera_info",
                  "/spinners/state", "/sim/ground_truth", "/diagnostics", "/clock"):
        assert counts.get(topic, 0) > 0, topic
    assert counts["/spinners/state"] == counts["/sim/ground_truth"] >= 20 * 3 - 2
    run = yaml.safe_load((session / "run.yaml").read_text())
    assert run["run"]["duration_s"] == 20.0 and run["software_version"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"]["spinner_lab.dropped_messages"] == "0"
    summary = yaml.safe_load((session / "analysis" / "summary.yaml").read_text())
    assert summary["tracking_error"]["branch_slips"] == [0, 0]
    assert summary["pairs"][0]["free_speed_rad_s"] == pytest.approx(0.19)  # from run.yaml, as the run wrote it
    # the default run's frames are the camera realism's lab frames, tracked to the targets
    assert yaml.safe_load((session / "params" / "sim.yaml").read_text())["sim"]["ros__parameters"]["realism"] == "lab"
    assert max(summary["tracking_error"]["rms_rad"]) <= np.radians(0.03)
    assert max(summary["tracking_error"]["max_abs_rad"]) <= np.radians(0.1)
    assert (session / "analysis" / "phase_difference.png").stat().st_size > 10_000


def test_replaying_the_camera_frames_into_the_tracker_reproduces_the_recorded_angles(session):
    recorded = _recorded_states(session / "bag")
    probe = Probe("replay_probe")
    probe.listen(SpinnerStateArray, "spinners/state", 1000)
    tracker = start_node("spinner_tracker", "tracker_node", "-r", "__node:=tracker",
                         "--params-file", str(session / "params" / "tracker.yaml"), "-p", "image_transport:=png")
    player = None
    try:
        assert probe.spin_until(lambda: probe.node.count_publishers("spinners/state") > 0, 30.0)
        player = _spinner_lab("replay", str(session / "bag"), "--topics", "/camera/image_raw/compressed",
                              "--rate", "5", "--wait-for-subscribers", "20")
        assert probe.spin_until(lambda: len(probe.msgs["spinners/state"]) >= len(recorded), 120.0), \
            f"{len(probe.msgs['spinners/state'])} of {len(recorded)}"
        player.wait(timeout=60)
    finally:
        if player is not None and player.poll() is None:
            player.kill()
        stop(tracker)
        probe.close()
    replayed = {stamp_to_ns(m.header.stamp): [s.theta_rad for s in m.spinners] for m in probe.msgs["spinners/state"]}
    assert replayed.keys() == recorded.keys()
    for stamp, thetas in recorded.items():
        assert replayed[stamp] == pytest.approx(thetas, abs=1e-9)

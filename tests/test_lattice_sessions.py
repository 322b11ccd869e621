"""`spinner-lab run` with lattices: seven spinners on a hexagonal lattice through camera, tracker, recording and
analysis, and three on a line; every pair, the order parameter and the bond map, checked against the recording
read back with rosbags (an independent reader) and recomputed here with numpy.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

pytestmark = [pytest.mark.integration, pytest.mark.slow]

MSG_DIR = Path(__file__).resolve().parents[1] / "spinner_interfaces" / "msg"
PERIOD = 2 * math.pi / 3
RUN_TIMEOUT_S = 300  # measured 12-25 s each at load 3-6, 54-79 s at load 11; a hung run fails, not the suite
TRACKING_RMS_RAD = math.radians(0.03)  # the bound: tracker vs truth <= 0.03 deg RMS per spinner
COMMON = {"mode": "sim", "drive": {"frequency_hz": 90.0, "gamma_g": 1.6},
          "record": {"exclude": ["^/camera/image_raw$"]}}
HEX7 = {**COMMON, "name": "hex7", "duration_s": 10.0, "real_time_factor": 5.0,
        "lattice": {"kind": "hexagonal", "n": 7, "spacing_mm": 28.0, "seed": 3},
        "sim": {"output": "camera", "seed": 1}, "camera": {"frame_rate_hz": 3.0, "realism": "lab"}}
LINE3 = {**COMMON, "name": "line3", "duration_s": 20.0, "real_time_factor": 8.0,
         "lattice": {"kind": "line", "n": 3, "spacing_mm": 28.0, "spread_rad_s": 0.01, "seed": 5},
         "sim": {"output": "model", "seed": 1}}


def _run(tmp: Path, description: dict) -> Path:
    path, out = tmp / "run.yaml", tmp / "session"
    path.write_text(yaml.safe_dump(description))
    proc = subprocess.Popen(["spinner-lab", "run", str(path), "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _stdout, stderr = proc.communicate(timeout=RUN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGTERM)  # the run stops every node it started
        try:
            _stdout, stderr = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            _stdout, stderr = proc.communicate()
        pytest.fail(f"spinner-lab run {description['name']} did not end in {RUN_TIMEOUT_S} s: {stderr[-3000:]}")
    assert proc.returncode == 0, stderr[-3000:]
    return out


@pytest.fixture(scope="module")
def hex7(tmp_path_factory) -> Path:
    return _run(tmp_path_factory.mktemp("hex7"), HEX7)


@pytest.fixture(scope="module")
def line3(tmp_path_factory) -> Path:
    return _run(tmp_path_factory.mktemp("line3"), LINE3)


def _read(session: Path) -> dict:
    """{topic: [message]} of the states, truth, sync state and camera info, read with rosbags."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in ("SpinnerState", "SpinnerStateArray", "SyncState"):
        types.update(get_types_from_msg((MSG_DIR / f"{name}.msg").read_text(), f"spinner_interfaces/msg/{name}"))
    store.register(types)
    wanted = ("/spinners/state", "/sim/ground_truth", "/sync/state", "/camera/camera_info")
    out: dict = {t: [] for t in wanted}
    with AnyReader([session / "bag"], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic in wanted]
        for conn, _t, raw in reader.messages(connections=conns):
            out[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    return out


def _angles(msgs: list) -> dict[int, np.ndarray]:
    """{stamp ns: theta (N,) by id 1..N} of the frames holding every spinner, none LOST (status 3)."""
    out = {}
    for m in msgs:
        by_id = {s.id: s for s in m.spinners}
        n = max(by_id)
        if sorted(by_id) == list(range(1, n + 1)) and all(s.status != 3 for s in by_id.values()):
            out[m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec] = np.array(
                [by_id[i].theta_rad for i in range(1, n + 1)])
    return out


def _check_pairs_and_order_parameter(session: Path, n: int) -> dict:
    summary = yaml.safe_load((session / "analysis" / "summary.yaml").read_text())
    assert [tuple(p["spinner_ids"]) for p in summary["spinner_pairs"]] == [(i, j) for i in range(1, n + 1)
                                                                           for j in range(i + 1, n + 1)]
    rec = _read(session)
    states = _angles(rec["/spinners/state"])
    theta = np.array([states[k] for k in sorted(states)])
    assert theta.shape[1] == n and len(theta) >= 25
    r = np.abs(np.mean(np.exp(3j * theta), axis=1))
    assert summary["order_parameter"] == pytest.approx(float(np.mean(r)), abs=1e-9)
    last = rec["/sync/state"][-1]
    assert last.order_parameter_spinners == n
    assert last.order_parameter_mean == pytest.approx(summary["order_parameter"], abs=1e-9)
    assert summary["pairs"][0]["label"]  # the pair analysis keeps its meaning beside the network's
    return summary


def test_seven_spinner_hexagonal_lattice_is_tracked_and_analysed_end_to_end(hex7):
    run = yaml.safe_load((hex7 / "run.yaml").read_text())["run"]
    assert run["lattice"]["kind"] == "hexagonal" and len(run["spinners"]) == 7
    centres = np.array([s["position_mm"] for s in run["spinners"]])
    summary = _check_pairs_and_order_parameter(hex7, 7)
    info = _read(hex7)["/camera/camera_info"][0]
    px_per_mm = 12.0
    half = np.array([info.width, info.height]) / (2 * px_per_mm)
    assert np.all(np.abs(centres) + 6.0 < half)  # the frame holds every spinner's body (reach ~6 mm)
    # tracker vs truth for every spinner, from the recording: identical stamps, offsets modulo 2 pi/3 removed
    rec = _read(hex7)
    tracked, truth = _angles(rec["/spinners/state"]), _angles(rec["/sim/ground_truth"])
    common = sorted(set(tracked) & set(truth))
    assert len(common) >= 25
    d = np.array([tracked[k] - truth[k] for k in common])
    d -= np.angle(np.mean(np.exp(3j * d), axis=0)) / 3
    d -= PERIOD * np.round(d / PERIOD)
    rms = np.sqrt(np.mean(d**2, axis=0))
    assert np.all(rms <= TRACKING_RMS_RAD), np.degrees(rms)
    assert np.all(np.array(summary["spinner_tracking_error"]["rms_rad"]) <= TRACKING_RMS_RAD)
    assert summary["spinner_tracking_error"]["branch_slips"] == [0] * 7
    # the bond map: a centre and its six neighbours have 12 nearest-neighbour bonds
    assert sum(summary["bond_modes"].values()) == 12
    assert sum(p["nearest_neighbour"] for p in summary["spinner_pairs"]) == 12
    assert (hex7 / "analysis" / "bond_map.png").read_bytes()[:4] == b"\x89PNG"
    assert "bond_map.png" in (hex7 / "analysis" / "report.html").read_text()


def test_three_spinners_on_a_line_every_pair_and_the_order_parameter(line3):
    summary = _check_pairs_and_order_parameter(line3, 3)
    assert sum(summary["bond_modes"].values()) == 2  # 1-2 and 2-3
    assert [p["nearest_neighbour"] for p in summary["spinner_pairs"]] == [True, False, True]
    speeds = [s["free_speed_rad_s"] for s in yaml.safe_load((line3 / "run.yaml").read_text())["run"]["spinners"]]
    assert len(set(speeds)) == 3 and all(abs(w - 0.19) < 0.05 for w in speeds)  # drawn from the spread
    for p in summary["spinner_pairs"]:
        assert p["mode"] in ("in-phase", "anti-phase", "intermediate", "drift", "amplitude-death")

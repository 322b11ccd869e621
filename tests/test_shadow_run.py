"""A simulated run with the shadow simulation enabled (matched parameters: the shadow believes the simulated
rig's own parameters): summary.yaml's shadow, the recorded shadow topics (read back with rosbags, an
independent reader), the shadow's diagnostics, and ``spinner-lab analyze --shadow`` on the session."""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import subprocess
from pathlib import Path

import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from spinner_lab.analyze_cli import AnalyzeVerb

pytestmark = [pytest.mark.integration, pytest.mark.slow]

MSG_DIR = Path(__file__).resolve().parents[1] / "spinner_interfaces" / "msg"
FPS = 3.0
REVOLUTION_S = 2 * math.pi / 0.19
DESCRIPTION = {
    "name": "shadow", "mode": "sim", "duration_s": 80.0, "real_time_factor": 8.0,
    "drive": {"frequency_hz": 90.0, "gamma_g": 1.6, "ramp_g_s": 5.0},
    "spinners": [{"design": "main", "chirality": 1, "position_mm": [-14.0, 0.0], "free_speed_rad_s": 0.19,
                  "theta0_rad": 0.0},
                 {"design": "main", "chirality": 1, "position_mm": [14.0, 0.0], "free_speed_rad_s": 0.19,
                  "theta0_rad": 0.8}],
    "sim": {"output": "model"},
    "camera": {"frame_rate_hz": FPS},
    "shadow": {"enabled": True, "horizon_s": 60},
}


@pytest.fixture(scope="module")
def session(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("shadow_run")
    (root / "run.yaml").write_text(yaml.safe_dump(DESCRIPTION))
    proc = subprocess.run(["spinner-lab", "run", str(root / "run.yaml"), "--out", str(root / "session")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return root / "session"


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _recorded(bag: Path) -> dict[str, list]:
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in ("ShadowPrediction", "ShadowError"):
        types.update(get_types_from_msg((MSG_DIR / f"{name}.msg").read_text(), f"spinner_interfaces/msg/{name}"))
    store.register(types)
    out: dict[str, list] = {"/shadow/prediction": [], "/shadow/error": [], "/diagnostics": []}
    with AnyReader([bag], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic in out]
        for conn, _t, raw in reader.messages(connections=conns):
            out[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    return out


def test_matched_shadow_predicts_phi_30_s_ahead_within_0_02_rad_rms(session):
    shadow = yaml.safe_load((session / "analysis" / "summary.yaml").read_text())["shadow"]
    assert shadow["horizon_s"] == 60.0 and shadow["lead_s"] == 30.0
    assert shadow["compared"] >= 30 * FPS  # frames after the first revolution, predicted up to 30 s ahead
    assert shadow["prediction_rms_rad"] <= 0.02
    assert shadow["diverged_frames"] == 0 and shadow["final_mode"] == "anti-phase"  # after the first revolution
    assert shadow["free_speeds_rad_s"] == pytest.approx([0.19, 0.19], rel=0.05)  # fitted from the run
    report = (session / "analysis" / "report.html").read_text()
    assert "shadow_error.png" in report and (session / "analysis" / "shadow_error.png").is_file()


def test_the_recording_carries_the_shadow_topics(session):
    recorded = _recorded(session / "bag")
    predictions = recorded["/shadow/prediction"]
    assert len(predictions) >= 2  # once per revolution (33 s) over 80 s
    for p in predictions:
        assert len(p.phi_rad) == len(p.t_offset_s) == 60 * FPS
        assert p.t_offset_s[0] == pytest.approx(1 / FPS) and p.t_offset_s[-1] == pytest.approx(60.0)
        assert p.mode_name in ("in-phase", "anti-phase") and p.frequency_hz == pytest.approx(90.0)
    errors = recorded["/shadow/error"]
    assert len(errors) >= 60 * FPS and all(len(e.error_rad) == len(e.lead_s) >= 1 for e in errors)
    first_ns = min(_ns(p.header.stamp) for p in predictions)
    statuses = [s for d in recorded["/diagnostics"] for s in d.status if s.hardware_id == "shadow"
                and _ns(d.header.stamp) > first_ns + REVOLUTION_S * 1e9]
    assert statuses and all(s.level == 0 for s in statuses)  # OK after the first revolution: no divergence
    assert any(s.message == "following the model" for s in statuses)


def test_analyze_shadow_predicts_the_session_from_its_first_60_s(session, tmp_path):
    parser = argparse.ArgumentParser()
    AnalyzeVerb().add_arguments(parser)
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert AnalyzeVerb().main(parser.parse_args(["--shadow", str(session), "--out", str(tmp_path)])) == 0
    lines = buffer.getvalue().splitlines()
    assert "predicted anti-phase" in lines[0] and "observed anti-phase" in lines[0]
    assert "predicted 1 of 1" in lines
    doc = yaml.safe_load((tmp_path / "shadow.yaml").read_text())["session"]
    assert doc["trials"][0]["prediction_rms_rad"] <= 0.02  # the offline shadow on the recorded frames

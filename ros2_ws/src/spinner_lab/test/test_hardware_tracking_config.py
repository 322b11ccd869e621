"""A hardware run configures the tracker without any theta(0): outline reference, designs' chirality, calibration."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from shaker_bridge.drive_map import DEFAULT_SIM_MAP
from spinner_common.params import ConfigError
from spinner_lab.run_config import from_dict, load

SPINNERS = [{"design": "main", "chirality": 1, "position_mm": [-14.0, 0.0], "theta0_rad": 0.5},
            {"design": "phase_drift", "chirality": -1, "position_mm": [14.0, 0.0], "theta0_rad": 0.8}]


def _run(mode: str, tracker: dict | None = None, camera: dict | None = None) -> dict:
    raw = load().to_dict()
    raw.update(mode=mode, spinners=SPINNERS)
    if mode == "hardware":
        raw.update(shaker={"drive_map_file": str(DEFAULT_SIM_MAP), "calibration_v_per_g": [0.1, -0.1]},
                   tracker=tracker or {}, camera=camera or {})
    return raw


def _calibration_file(folder: Path, px_per_mm: float) -> Path:
    path = folder / "camera_calibration.yaml"
    path.write_text(yaml.safe_dump({
        "kind": "spinner-lab camera calibration", "format_version": 1, "created_utc": "2026-01-01T00:00:00Z",
        "ok": True, "camera": {"serial_number": "S"},
        "calibration": {"px_per_mm": px_per_mm, "centre_px": [300.0, 120.0], "centre_mm": [0.0, 0.0],
                        "rotation_rad": 0.0, "mirror": False},
        "anchors_px": [[130.0, 120.0], [470.0, 120.0]], "anchors_mm": [[-14.0, 0.0], [14.0, 0.0]]}))
    return path


def test_hardware_tracks_against_the_designs_outlines_and_no_theta0_reaches_the_tracker():
    hardware = from_dict(_run("hardware")).tracker_params
    assert hardware["theta_reference"] == "outline" and hardware["expected_chirality"] == [1, -1]
    assert [Path(p).name for p in hardware["outline_paths"]] == ["main.csv", "phase_drift.csv"]
    assert all(Path(p).is_file() for p in hardware["outline_paths"])
    assert "initial_theta_rad" not in hardware  # the description's theta0_rad is the simulator's, never the rig's
    sim = from_dict(_run("sim")).tracker_params
    assert sim["initial_theta_rad"] == [0.5, 0.8] and "theta_reference" not in sim
    # the simulated camera's lamp is known to its tracker, as a calibration gives the rig's; on the rig it is not
    assert (sim["lamp_known"], sim["lamp_azimuth_deg"]) == (True, 35.0) and "lamp_known" not in hardware
    moved = _run("sim")
    moved["camera"] = {**moved.get("camera", {}), "lamp_azimuth_deg": -20.0}
    assert from_dict(moved).tracker_params["lamp_azimuth_deg"] == -20.0
    moved["tracker"] = {"lamp_known": False}
    assert from_dict(moved).tracker_params["lamp_known"] is False  # the tracker section's own word stands


def test_the_calibration_file_gives_the_scale_and_must_agree_with_a_stated_one(tmp_path):
    path = _calibration_file(tmp_path, 11.7)
    params = from_dict(_run("hardware", {"calibration_file": str(path)})).tracker_params
    assert params["calibration_file"] == str(path) and "px_per_mm" not in params
    with pytest.raises(ConfigError, match=r"camera\.px_per_mm = 12\.0 disagrees with 11\.7000"):
        from_dict(_run("hardware", {"calibration_file": str(path)}, {"px_per_mm": 12.0}))
    with pytest.raises(ConfigError, match=r"tracker\.calibration_file: .*missing\.yaml: cannot read"):
        from_dict(_run("hardware", {"calibration_file": str(tmp_path / "missing.yaml")}))
